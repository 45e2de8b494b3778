#pragma once
/// \file
/// Lane-following proposals: the centerline-sampling family of ego proposals the HYPE paper compares
/// against, and hype's default proposal model until learned weights exist.
///
/// Candidates are (path, speed profile) pairs:
///  - paths: the route's centerline, and, where the map has them, the centerlines of the neighbouring
///    lanes driven in the same direction (lane changes), each continued straight on along successors;
///    the ego's current lateral offset from a path decays to 0 over `lane_change_time` with a quintic
///    smoothstep (so keeping the lane also re-centers a slightly off-center ego), never faster than
///    `max_lateral_slope` meters per meter driven;
///  - speed profiles: IDM towards `speed_fractions` of the speed limit (the limit of the lane the ego is
///    on, or `default_speed_limit`), behind the nearest agent ahead on that path (its speed along the
///    path held constant), integrated over the horizon.
/// Options make it the other simple planners: `ignore_leads` (free flow) with `keep_current_speed` and no
/// lane changes gives "keep lane, keep speed".
/// Safety: a candidate whose ego box (grown by `safety_margin`) meets another agent's box driving on at
/// constant velocity is flagged unsafe. Each candidate's utility is its progress relative to the best
/// candidate's, minus `lane_change_penalty` for a lane change and `unsafe_penalty` when flagged. The k
/// returned are multimodal: the best candidate of each path first (the current lane is always there),
/// then the others by utility; they come sorted by utility with softmax scores (temperature
/// `score_temperature`). A leader is the nearest agent ahead on the path whose box reaches within
/// `lead_margin` of the ego's box laterally.
/// Without a usable route (the ego farther than `max_route_distance` from it) the lane the ego is on is
/// followed; on no lane at all, a straight line along the ego's heading.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/models/concepts.hpp"
#include "hype/models/idm.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

struct lane_following_config {
    std::size_t steps = 30;  ///< future steps per proposal
    double dt = 0.1;         ///< s
    std::vector<double> speed_fractions{1.0, 0.7, 0.4};  ///< of the speed limit
    double default_speed_limit = 13.4;  ///< m/s (30 mph) where the map has none (and traffic_speed is off)
    /// Where the map has no speed limit, the desired speed is the traffic's instead of
    /// default_speed_limit: the median speed of the ego and the other vehicles within traffic_radius of
    /// it that head within 45 degrees of its heading, at least min_traffic_speed. false: the fixed default
    /// (the IDM baseline keeps it).
    bool traffic_speed = true;
    double traffic_radius = 50.0;    ///< m
    double min_traffic_speed = 2.0;  ///< m/s
    bool lane_changes = true;           ///< also propose the same-direction neighbour lanes
    double lane_change_time = 3.0;      ///< s to reach a path's centerline
    /// Largest lateral move per meter driven along the path (tan of the angle to it): the time-based
    /// decay of the offset waits for the ego to move, so a proposal that brakes to a stop does not slide
    /// sideways on the spot (which gives its states a heading across the road).
    double max_lateral_slope = 0.3;
    double lane_change_penalty = 0.15;  ///< utility subtracted from lane changes
    double score_temperature = 0.1;     ///< softmax temperature of the utilities
    double max_route_distance = 5.0;    ///< m: farther from the route, follow the current lane instead
    double lead_margin = 0.3;           ///< m: an agent leads if its box comes within this of the ego's on the path
    double ego_length = default_ego_length;  ///< m, for the IDM gap (the case's ego box is used when known)
    double ego_width = default_ego_width;    ///< m (likewise)
    double safety_margin = 0.3;         ///< m added around both boxes in the constant-velocity safety check
    double unsafe_penalty = 1.0;        ///< utility subtracted from a candidate that the safety check flags
    bool ignore_leads = false;          ///< free-flow speed profiles (no leader): "keep speed" proposals
    bool keep_current_speed = false;    ///< desired speed = the ego's current speed (fractions apply to it)
    idm_config idm{};

    void validate() const {
        require(steps >= 1 && steps <= 10000, "lane_following_config.steps must be in [1, 10000]");
        require_positive(dt, "lane_following_config.dt");
        require(!speed_fractions.empty(), "lane_following_config.speed_fractions is empty");
        for (double f : speed_fractions)
            require(std::isfinite(f) && f >= 0.0 && f <= 2.0,
                    "lane_following_config.speed_fractions must be in [0, 2]");
        require_positive(default_speed_limit, "lane_following_config.default_speed_limit");
        require(std::isfinite(traffic_radius) && traffic_radius > 0.0 && traffic_radius <= 1000.0,
                "lane_following_config.traffic_radius must be in (0, 1000] m");
        require(std::isfinite(min_traffic_speed) && min_traffic_speed > 0.0 && min_traffic_speed <= 100.0,
                "lane_following_config.min_traffic_speed must be in (0, 100] m/s");
        require_positive(lane_change_time, "lane_following_config.lane_change_time");
        require_positive(max_lateral_slope, "lane_following_config.max_lateral_slope");
        require_non_negative(lane_change_penalty, "lane_following_config.lane_change_penalty");
        require_positive(score_temperature, "lane_following_config.score_temperature");
        require_non_negative(max_route_distance, "lane_following_config.max_route_distance");
        require_non_negative(lead_margin, "lane_following_config.lead_margin");
        require_positive(ego_length, "lane_following_config.ego_length");
        require_positive(ego_width, "lane_following_config.ego_width");
        require_non_negative(safety_margin, "lane_following_config.safety_margin");
        require_non_negative(unsafe_penalty, "lane_following_config.unsafe_penalty");
        idm.validate();
    }
};

class lane_following_proposals {
public:
    lane_following_proposals() : lane_following_proposals(lane_following_config{}) {}
    explicit lane_following_proposals(lane_following_config p) : p_(std::move(p)) { p_.validate(); }

    [[nodiscard]] const lane_following_config& config() const noexcept { return p_; }

    /// k proposals (k >= 1) for case c along route r (world frame; may be empty), best first, in the
    /// ego frame. Throws hype::invalid_argument for k = 0 or a NaN ego state.
    [[nodiscard]] std::vector<proposal> propose(const planning_case& c, const route& r, std::size_t k) const {
        if (k == 0) throw invalid_argument("lane_following_proposals: k must be at least 1");
        if (!c.source || c.history.empty()) throw invalid_argument("lane_following_proposals: empty planning case");
        const agent_state& e = c.current();
        if (!e.is_finite())
            throw invalid_argument("lane_following_proposals: the ego state is NaN or infinite");
        const lane_map& map = c.source->map;
        const vec2 ego_pos = e.position();
        const double horizon_len = std::max(e.speed, 1.0) * p_.dt * static_cast<double>(p_.steps) * 1.6 + 30.0;
        const double fallback = p_.traffic_speed ? traffic_speed_of(c) : p_.default_speed_limit;

        // Paths.
        std::vector<path> paths;
        const auto here = map.lane_of(e.pose());
        if (!r.empty() && r.project(ego_pos).distance <= p_.max_route_distance) {
            paths.push_back({r.centerline, r.s, false, "route", speed_limit_at(map, here, fallback)});
        } else if (here) {
            const route own = straight_route(map, here->lane, horizon_len + here->projection.s);
            paths.push_back({own.centerline, own.s, false, "lane", speed_limit_at(map, here, fallback)});
        } else {
            std::vector<vec2> line{ego_pos, ego_pos + horizon_len * vec2{std::cos(e.heading), std::sin(e.heading)}};
            paths.push_back({line, arc_lengths(line), false, "straight", fallback});
        }
        if (p_.lane_changes && here) {
            const lane& cur = map[here->lane];
            for (const lane_neighbor* nb : {&cur.left_neighbor, &cur.right_neighbor}) {
                if (!nb->exists() || !nb->same_direction) continue;
                const auto ni = map.find(nb->id);
                if (!ni) continue;
                const route side = straight_route(map, *ni, horizon_len + here->projection.s);
                if (side.empty()) continue;
                paths.push_back({side.centerline, side.s, true, nb == &cur.left_neighbor ? "left lane" : "right lane",
                                 map[*ni].speed_limit.value_or(fallback)});
            }
        }

        // Candidates: every path with every speed fraction (more fractions if k asks for more).
        std::vector<double> fractions = p_.speed_fractions;
        while (fractions.size() * paths.size() < k) fractions.push_back(fractions.back() * 0.5);
        std::vector<candidate> cands;
        for (std::size_t pi = 0; pi < paths.size(); ++pi)
            for (double f : fractions) {
                cands.push_back(rollout(c, paths[pi], f));
                cands.back().path = pi;
            }
        double best_progress = 1e-6;
        for (const candidate& cd : cands) best_progress = std::max(best_progress, cd.progress);
        for (candidate& cd : cands)
            cd.utility = cd.progress / best_progress - (cd.lane_change ? p_.lane_change_penalty : 0.0) -
                         (cd.unsafe ? p_.unsafe_penalty : 0.0);
        // Multimodal selection: the best candidate of every path first (so keeping the lane is always among
        // them), by utility; then the remaining candidates by utility.
        std::vector<candidate> chosen;
        std::vector<bool> taken(cands.size(), false);
        for (std::size_t pi = 0; pi < paths.size() && chosen.size() < k; ++pi) {
            std::size_t best = cands.size();
            for (std::size_t i = 0; i < cands.size(); ++i)
                if (cands[i].path == pi && (best == cands.size() || cands[i].utility > cands[best].utility)) best = i;
            if (best < cands.size()) {
                taken[best] = true;
                chosen.push_back(cands[best]);
            }
        }
        while (chosen.size() < k) {
            std::size_t best = cands.size();
            for (std::size_t i = 0; i < cands.size(); ++i)
                if (!taken[i] && (best == cands.size() || cands[i].utility > cands[best].utility)) best = i;
            if (best == cands.size()) break;
            taken[best] = true;
            chosen.push_back(cands[best]);
        }
        std::stable_sort(chosen.begin(), chosen.end(),
                         [](const candidate& a, const candidate& b) { return a.utility > b.utility; });
        cands = std::move(chosen);

        // Softmax scores over the returned proposals.
        double zsum = 0.0;
        for (candidate& cd : cands) zsum += (cd.weight = std::exp((cd.utility - cands.front().utility) / p_.score_temperature));
        std::vector<proposal> out;
        out.reserve(cands.size());
        for (candidate& cd : cands) {
            cd.prop.score = cd.weight / zsum;
            out.push_back(std::move(cd.prop));
        }
        return out;
    }

private:
    struct path {
        std::vector<vec2> pts;
        std::vector<double> s;
        bool lane_change;
        std::string name;
        double speed_limit;
    };
    struct candidate {
        proposal prop;
        double progress = 0.0;
        double utility = 0.0;
        double weight = 0.0;
        bool lane_change = false;
        bool unsafe = false;
        std::size_t path = 0;
    };

    static double speed_limit_at(const lane_map& map, const std::optional<lane_match>& m, double fallback) {
        if (m && map[m->lane].speed_limit) return *map[m->lane].speed_limit;
        return fallback;
    }

    // The traffic's speed around the ego (lane_following_config::traffic_speed).
    double traffic_speed_of(const planning_case& c) const {
        const agent_state& e = c.current();
        std::vector<double> v{std::max(0.0, e.speed)};
        for (std::size_t i : c.others) {
            const agent& a = c.source->agents[i];
            if (a.cls == agent_class::pedestrian || a.cls == agent_class::bicycle || a.cls == agent_class::other) continue;
            const agent_state* st = a.state_at(c.step);
            if (!st || !std::isfinite(st->speed)) continue;
            if (std::hypot(st->x - e.x, st->y - e.y) > p_.traffic_radius) continue;
            if (std::abs(wrap_angle(st->heading - e.heading)) > 0.25 * std::numbers::pi) continue;
            v.push_back(std::max(0.0, st->speed));
        }
        const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
        std::nth_element(v.begin(), mid, v.end());
        return std::max(p_.min_traffic_speed, *mid);
    }

    candidate rollout(const planning_case& c, const path& pa, double fraction) const {
        const agent_state& e = c.current();
        const vec2 ego_pos = e.position();
        const polyline_projection ep = project_onto(pa.pts, pa.s, ego_pos);
        const double d0 = ep.lateral;
        const double ego_len = c.ego_agent().length > 0.0 ? c.ego_agent().length : p_.ego_length;
        const double ego_wid = c.ego_agent().width > 0.0 ? c.ego_agent().width : p_.ego_width;
        // The nearest agent ahead on this path whose box reaches into the ego's corridor along it.
        double lead_s = std::numeric_limits<double>::infinity(), lead_v = 0.0, lead_len = 0.0;
        for (std::size_t i : c.others) {
            if (p_.ignore_leads) break;
            const agent& a = c.source->agents[i];
            const agent_state* st = a.state_at(c.step);
            if (!st) continue;
            const polyline_projection ap = project_onto(pa.pts, pa.s, st->position());
            if (ap.s <= ep.s || std::abs(ap.lateral) > 0.5 * (a.width + ego_wid) + p_.lead_margin) continue;
            if (ap.s < lead_s) {
                const double path_heading = interpolate(pa.pts, pa.s, ap.s).heading;
                lead_s = ap.s;
                lead_v = std::max(0.0, st->speed * std::cos(wrap_angle(st->heading - path_heading)));
                lead_len = a.length;
            }
        }
        const double v_des = fraction * (p_.keep_current_speed ? std::max(e.speed, 0.1) : pa.speed_limit);
        std::vector<pose2> positions;
        positions.reserve(p_.steps + 1);
        double s = ep.s, v = e.speed;
        double ls = lead_s;
        const double t_lc = p_.lane_change_time;
        double d = d0, s_prev = s;
        for (std::size_t t = 0; t <= p_.steps; ++t) {
            const double time = static_cast<double>(t) * p_.dt;
            const double u = std::min(1.0, time / t_lc);
            const double blend = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);  // quintic smoothstep
            const double reach = p_.max_lateral_slope * (s - s_prev);
            d += std::clamp(d0 * (1.0 - blend) - d, -reach, reach);
            s_prev = s;
            const pose2 on = interpolate(pa.pts, pa.s, s);
            const vec2 normal{-std::sin(on.heading), std::cos(on.heading)};
            const vec2 w = vec2{on.x, on.y} + d * normal;
            positions.push_back(c.ego_frame.to_local(pose2{w.x(), w.y(), on.heading}));
            if (t == p_.steps) break;
            const double gap = std::isfinite(ls) ? ls - s - 0.5 * (lead_len + ego_len) : ls;
            const double a = idm_accel(p_.idm, v, v_des, gap, lead_v);
            const double v_next = std::max(0.0, v + a * p_.dt);
            s += 0.5 * (v + v_next) * p_.dt;
            v = v_next;
            if (std::isfinite(ls)) ls += lead_v * p_.dt;
        }
        positions.front() = {0.0, 0.0, 0.0};  // exactly the ego (the projection may round a corner)
        candidate cd;
        cd.lane_change = pa.lane_change;
        cd.prop.lane_change = pa.lane_change;
        cd.unsafe = !p_.ignore_leads && conflicts(c, positions, ego_len, ego_wid);
        cd.progress = s - ep.s;
        ego_state start{0.0, 0.0, 0.0, std::max(0.0, e.speed), e.has_accel ? e.accel : 0.0, 0.0};
        cd.prop.traj.dt = p_.dt;
        cd.prop.traj.states = states_from_positions(positions, start, p_.dt);
        char buf[96];
        std::snprintf(buf, sizeof buf, "%s, %.2f x %.1f m/s", pa.name.c_str(), fraction,
                      p_.keep_current_speed ? e.speed : pa.speed_limit);
        cd.prop.label = buf;
        return cd;
    }

    // Safety check: does the candidate (ego-frame positions at steps 0..T, headings from consecutive
    // points) come within safety_margin of another agent driving on at constant velocity along its
    // heading, at any step after the first?
    bool conflicts(const planning_case& c, const std::vector<pose2>& positions, double ego_len, double ego_wid) const {
        const double m = 2.0 * p_.safety_margin;
        for (std::size_t i : c.others) {
            const agent& a = c.source->agents[i];
            const agent_state* st = a.state_at(c.step);
            if (!st) continue;
            const pose2 a0 = c.ego_frame.to_local(st->pose());
            const double v = std::max(0.0, st->speed);
            const double reach = 0.5 * (std::hypot(ego_len, ego_wid) + std::hypot(a.length, a.width)) + m;
            for (std::size_t t = 1; t < positions.size(); ++t) {
                const double time = static_cast<double>(t) * p_.dt;
                const pose2 ap{a0.x + v * time * std::cos(a0.heading), a0.y + v * time * std::sin(a0.heading), a0.heading};
                const pose2& q = positions[t];
                if (std::abs(ap.x - q.x) > reach || std::abs(ap.y - q.y) > reach) continue;
                const double h = std::atan2(q.y - positions[t - 1].y, q.x - positions[t - 1].x);
                const double heading = std::hypot(q.y - positions[t - 1].y, q.x - positions[t - 1].x) > 1e-3 ? h : a0.heading * 0.0 + q.heading;
                if (boxes_intersect({q.x, q.y, heading}, ego_len + m, ego_wid + m, ap, a.length + m, a.width + m)) return true;
            }
        }
        return false;
    }

    lane_following_config p_;
};

static_assert(ProposalModel<lane_following_proposals>);

}  // namespace hype
