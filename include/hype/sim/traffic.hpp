#pragma once
/// \file
/// Reactive traffic for the closed loop (issue 12, CL-R): the vehicles present when an episode starts are
/// driven by the Intelligent Driver Model along lanes, with nuPlan's constants and leader rules
/// (nuplan-devkit's IDM agents; ../shared/specs/closed-loop.md section 3). The other road users replay
/// their logs.
///
/// What each IDM agent does, as nuPlan's does:
/// - **Start.** A vehicle present at the start step is snapped to the lane containing its center whose
///   centerline heading is closest to its own: its position becomes the projection onto that centerline,
///   its heading the centerline's, its speed the logged one. Its path is that lane's centerline.
/// - **Route.** Before each step the path is extended while the path left ahead of the agent is shorter
///   than `minimum_path_length` + target speed x headway: the last lane's successor whose centerline has
///   the lowest |curvature| at its start is appended. There are no lane changes.
/// - **Target speed.** The speed limit of the path's last lane where it has one; else `target_velocity`,
///   or with `target_from_log` (the default) the larger of `target_velocity` and the agent's logged speed
///   at the start (see the deviations).
/// - **Leader.** The obstacles whose footprint intersects the path ahead of the agent buffered by half its
///   width (flat ends): the ego's box, the other IDM agents' projected footprints (their box joined to
///   their path from half a length behind the center to half a length plus speed x headway ahead of it),
///   and the boxes of the road users that replay. The leader is the nearest of them to the agent's own
///   projected footprint; the gap is that distance. Its speed is projected on the agent's heading: the
///   ego's rear-axle speed, an IDM agent's speed, a replaying road user's logged speed (see the
///   deviations). No leader: the path's end is a stopped leader at the distance left to it less half
///   the agent's length (unless the path ends at the map's edge and `open_map_ends`, see the deviations).
/// - **Motion.** IDM with nuPlan's form (s* = s0 + v T + v (v - v_lead) / (2 sqrt(a b)), the gap floored
///   at s0), the acceleration clipped to [-decel_max, accel_max], one forward-Euler step of dt, the speed
///   floored at 0. The agents move one after the other in scene order, each seeing the footprints the
///   earlier ones have after their move, and the ego's state at the step's start.
/// - **Range.** An agent whose center is more than `radius` from the ego's center leaves for good.
///
/// Where this deviates from nuPlan, forced by the scenes or chosen (each documented in docs/closed-loop.md):
/// - nuPlan drops a vehicle it cannot snap (no lane contains it within a heading error of pi/2, or its
///   snapped box overlaps the ego or an agent taken before it); here it replays its log instead
///   (`replay_unsnapped`).
/// - nuPlan's open-loop objects are pedestrians, cones and the like, so it gives them speed 0 as leaders;
///   here the road users that replay are vehicles that appear after the start, so their logged speed is
///   projected (`replayed_leader_speed`).
/// - nuPlan's path end is always a stopped leader. The NGSIM maps are excerpts a few hundred metres long,
///   so within an episode most agents reach the map's edge and would pile up there, in front of the ego.
///   With `open_map_ends` (the default) a path that ends at the map's edge has no stopped leader there,
///   and an agent that passes it leaves, as recorded vehicles leave the recorded area.
/// - nuPlan's lanes have speed limits; the NGSIM US-101 files have none, and 10 m/s on a freeway makes
///   every agent a slow obstacle. With `target_from_log` a lane without a limit gets the agent's logged
///   speed at the start (at least `target_velocity`).
/// - The paths are the lanelets' centerlines; there are no traffic lights or stop lines in these scenes.
/// - The buffered paths are unions of one rectangle per centerline segment (shapely joins the segments
///   with round joins; the difference is a sliver at the outside of a bend).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/models/idm.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/scene.hpp"
#include "hype/sim/episode.hpp"

namespace hype::sim {

/// The IDM agents' constants; the defaults are nuPlan's (observation/idm_agents_observation.yaml).
struct idm_traffic_config {
    double target_velocity = 10.0;      ///< m/s, where the lane has no speed limit
    double min_gap = 1.0;               ///< s0, m
    double headway = 1.5;               ///< T, s
    double accel_max = 1.0;             ///< a, m/s^2 (also the upper clip)
    double decel_max = 2.0;             ///< b, m/s^2 (also the lower clip, as -decel_max)
    double exponent = 4.0;              ///< delta
    double minimum_path_length = 20.0;  ///< m: the path ahead is kept at least this + target speed x headway
    double radius = 100.0;              ///< m: agents farther from the ego leave
    bool use_speed_limit = true;        ///< the last lane's speed limit as the target speed (nuPlan: yes)
    /// Where the lane has no speed limit, the target is the agent's logged speed at the start, at least
    /// target_velocity (nuPlan: target_velocity; its maps have limits, the NGSIM US-101 files have none).
    bool target_from_log = true;
    bool replay_unsnapped = true;       ///< a vehicle that cannot be snapped replays (nuPlan: dropped)
    bool replayed_leader_speed = true;  ///< a replaying leader's logged speed counts (nuPlan: 0)
    /// Where a path ends at the map's edge (its last lane has no successor), the end is no stopped leader
    /// and an agent that passes it leaves, as the recorded vehicles leave the recorded area. nuPlan: false
    /// (its city maps are large against a 15 s scenario; the NGSIM excerpts are a few hundred metres).
    bool open_map_ends = true;
    double max_heading_error = std::numbers::pi / 2;  ///< rad: a vehicle more across its lane is not snapped

    /// The IDM's constants (nuPlan's form: hype::nuplan_idm_accel).
    [[nodiscard]] nuplan_idm_params idm() const noexcept { return {min_gap, headway, accel_max, decel_max, exponent}; }

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        require_positive(target_velocity, "idm_traffic_config.target_velocity");
        require_non_negative(min_gap, "idm_traffic_config.min_gap");
        require_non_negative(headway, "idm_traffic_config.headway");
        require_positive(accel_max, "idm_traffic_config.accel_max");
        require_positive(decel_max, "idm_traffic_config.decel_max");
        require_positive(exponent, "idm_traffic_config.exponent");
        require_non_negative(minimum_path_length, "idm_traffic_config.minimum_path_length");
        require_positive(radius, "idm_traffic_config.radius");
        require(std::isfinite(max_heading_error) && max_heading_error >= 0.0 && max_heading_error <= std::numbers::pi,
                "idm_traffic_config.max_heading_error must be in [0, pi]");
        require(min_gap > 0.0, "idm_traffic_config.min_gap must be positive (it floors the gap IDM divides by)");
    }
};

/// The ego as the IDM agents see it: its box and its rear-axle speed and heading.
struct traffic_ego {
    pose2 center;          ///< box center
    double length = 4.5;   ///< m
    double width = 1.8;    ///< m
    double speed = 0.0;    ///< rear-axle speed, m/s
};

/// One IDM agent.
struct idm_agent {
    std::size_t index = 0;            ///< into scene::agents
    std::int64_t id = 0;              ///< the track's id
    double length = 0.0, width = 0.0;  ///< m
    std::vector<std::size_t> lanes;   ///< the path's lanes, in order
    std::vector<vec2> path;           ///< their centerlines joined
    std::vector<double> path_s;       ///< arc length along `path`
    double progress = 0.0;            ///< m along `path` (its center)
    double speed = 0.0;               ///< m/s, along the path
    double logged_speed = 0.0;        ///< m/s, its logged speed at the start
    double accel = 0.0;               ///< m/s^2, of the last step
    bool active = true;               ///< false once it left the ego's radius

    /// Arc length of the path's end.
    [[nodiscard]] double path_end() const noexcept { return path_s.empty() ? 0.0 : path_s.back(); }
    /// Its box center pose (the progress clamped to the path).
    [[nodiscard]] pose2 pose() const noexcept { return interpolate(path, path_s, std::clamp(progress, 0.0, path_end())); }
};

/// The IDM agents of one episode.
class idm_traffic {
public:
    explicit idm_traffic(idm_traffic_config cfg = {}) : cfg_(cfg) { cfg_.validate(); }

    [[nodiscard]] const idm_traffic_config& config() const noexcept { return cfg_; }
    /// The agents (active or not), in scene order.
    [[nodiscard]] const std::vector<idm_agent>& agents() const noexcept { return agents_; }
    /// How many vehicles present at the start could not be snapped (they replay when replay_unsnapped).
    [[nodiscard]] std::size_t unsnapped() const noexcept { return unsnapped_; }

    /// Takes over the vehicles of `sim` other than `ego` present at `start_step`: each one that snaps to a
    /// lane becomes an IDM agent, and its track in `sim` ends at start_step with the snapped state. Without
    /// replay_unsnapped, a vehicle that does not snap loses its track after start_step (nuPlan drops it).
    /// Throws hype::invalid_argument if `ego` is not an agent of `sim` or a state is not finite.
    void reset(scene& sim, std::size_t ego, int start_step, const traffic_ego& ego_now) {
        if (ego >= sim.agents.size()) throw invalid_argument("idm_traffic: ego index out of range");
        check(ego_now);
        agents_.clear();
        unsnapped_ = 0;
        managed_.assign(sim.agents.size(), false);
        managed_[ego] = true;  // not an obstacle the traffic reads from the scene: the ego comes in ego_now
        for (std::size_t i = 0; i < sim.agents.size(); ++i) {
            if (i == ego) continue;
            agent& a = sim.agents[i];
            const agent_state* s = a.state_at(start_step);
            if (!s || !is_vehicle(a.cls) || a.is_static) continue;
            if (!std::isfinite(s->x) || !std::isfinite(s->y) || !std::isfinite(s->heading) || !std::isfinite(s->speed))
                throw invalid_argument("idm_traffic: agent " + std::to_string(a.id) + " has a non-finite state at step " +
                                       std::to_string(start_step));
            std::optional<idm_agent> g = snap(sim.map, a, *s, i, ego_now);
            if (!g) {
                ++unsnapped_;
                if (!cfg_.replay_unsnapped) {
                    cut(a, start_step);
                    managed_[i] = true;  // gone after the start
                }
                continue;
            }
            agents_.push_back(std::move(*g));
            managed_[i] = true;
            cut(a, start_step);
            agent_state& st = a.track.back();
            const pose2 p = agents_.back().pose();
            st.x = p.x;
            st.y = p.y;
            st.heading = p.heading;
            st.speed = agents_.back().speed;
            st.accel = 0.0;
            st.has_accel = false;
        }
        footprints_.assign(agents_.size(), {});
        footprint_box_.assign(agents_.size(), {});
        for (std::size_t k = 0; k < agents_.size(); ++k) {
            footprints_[k].reserve(64);
            footprint(agents_[k], footprints_[k]);
            footprint_box_[k] = bounds(footprints_[k]);
        }
        fixed_.reserve(sim.agents.size() + 1);
        corridor_.reserve(256);
    }

    /// Moves every active agent from `step` to step + 1 and appends its state at step + 1 to its track
    /// in `sim`; agents beyond the radius of the ego leave first. `ego_now` is the ego at `step`; the road
    /// users that replay are read from `sim` at `step`. Throws hype::invalid_argument for a non-finite ego,
    /// a bad time step or a scene with another agent count than reset()'s.
    void step(scene& sim, int step, const traffic_ego& ego_now) {
        check(ego_now);
        const double dt = sim.dt;
        if (!(dt > 0.0) || !std::isfinite(dt)) throw invalid_argument("idm_traffic: the scene's time step must be positive and finite");
        if (managed_.size() != sim.agents.size()) throw invalid_argument("idm_traffic: step() on another scene than reset()'s");
        // Leave the radius.
        for (std::size_t k = 0; k < agents_.size(); ++k) {
            idm_agent& g = agents_[k];
            if (!g.active) continue;
            const pose2 p = g.pose();
            if (std::hypot(p.x - ego_now.center.x, p.y - ego_now.center.y) > cfg_.radius) {
                g.active = false;
                footprints_[k].clear();
                footprint_box_[k] = {};
            }
        }
        // The obstacles that do not move with IDM: the ego and the road users that replay.
        fixed_.clear();
        fixed_.push_back({oriented_box::of(ego_now.center, ego_now.length, ego_now.width), ego_now.speed});
        for (std::size_t i = 0; i < sim.agents.size(); ++i) {
            if (managed_[i]) continue;
            const agent& a = sim.agents[i];
            const agent_state* s = a.state_at(step);
            if (!s) continue;
            fixed_.push_back({oriented_box::of(s->pose(), a.length, a.width), cfg_.replayed_leader_speed ? std::max(0.0, s->speed) : 0.0});
        }

        for (std::size_t k = 0; k < agents_.size(); ++k) {
            idm_agent& g = agents_[k];
            if (!g.active) continue;
            const double target = target_speed(sim.map, g);
            extend(sim.map, g, target);
            const double target_after = target_speed(sim.map, g);
            // The corridor: the path ahead buffered by half the width.
            corridor_.clear();
            const double from = std::clamp(g.progress, 0.0, g.path_end());
            segments(g, from, g.path_end(), corridor_);
            const aabb cbox = bounds(corridor_);
            const pose2 here = g.pose();
            double gap = std::numeric_limits<double>::infinity();
            double lead = 0.0;
            auto consider = [&](std::span<const oriented_box> parts, const aabb& box, double heading, double speed) {
                if (!aabbs_overlap(cbox, box) || !intersects(corridor_, parts)) return;
                const double d = distance(footprints_[k], parts);
                if (d < gap) {
                    gap = d;
                    lead = speed * std::cos(wrap_angle(heading - here.heading));
                }
            };
            for (const obstacle& o : fixed_) consider(std::span<const oriented_box>(&o.part, 1), o.part.box, o.part.heading, o.speed);
            for (std::size_t j = 0; j < agents_.size(); ++j) {
                if (j == k || !agents_[j].active) continue;
                consider(footprints_[j], footprint_box_[j], agents_[j].pose().heading, agents_[j].speed);
            }
            const bool open_end = cfg_.open_map_ends && at_map_edge(sim.map, g);
            if (!std::isfinite(gap) && !open_end) {  // free road: the path's end is a stopped leader
                gap = g.path_end() - g.progress - 0.5 * g.length;
                lead = 0.0;
            }
            const double a = nuplan_idm_accel(cfg_.idm(), g.speed, target_after, gap, lead);
            g.progress += dt * g.speed;
            const double v = std::max(0.0, g.speed + dt * a);
            g.accel = (v - g.speed) / dt;
            g.speed = v;
            if (open_end && g.progress > g.path_end()) {  // off the map's edge: gone, as in the log
                g.active = false;
                footprints_[k].clear();
                footprint_box_[k] = {};
                continue;
            }
            footprint(g, footprints_[k]);
            footprint_box_[k] = bounds(footprints_[k]);
        }
        // Their states at step + 1.
        for (const idm_agent& g : agents_) {
            if (!g.active) continue;
            agent& a = sim.agents[g.index];
            const pose2 p = g.pose();
            if (a.empty() || a.last_step() == step) a.track.push_back({step + 1, p.x, p.y, p.heading, g.speed, g.accel, true});
        }
    }

private:
    struct obstacle {
        oriented_box part;           // its box
        double speed = 0.0;  // as a leader, along its heading
    };

    static void check(const traffic_ego& e) {
        if (!std::isfinite(e.center.x) || !std::isfinite(e.center.y) || !std::isfinite(e.center.heading) || !std::isfinite(e.speed) ||
            !(e.length > 0.0) || !(e.width > 0.0) || !std::isfinite(e.length) || !std::isfinite(e.width))
            throw invalid_argument("idm_traffic: the ego's state is not finite or its box not positive");
    }

    static void cut(agent& a, int step) {
        if (a.present_at(step)) a.track.erase(a.track.begin() + (step - a.first_step() + 1), a.track.end());
    }

    static aabb bounds(std::span<const oriented_box> parts) noexcept {
        aabb b;
        for (const oriented_box& r : parts) {
            b.extend(r.box.min);
            b.extend(r.box.max);
        }
        return b;
    }

    static bool intersects(std::span<const oriented_box> a, std::span<const oriented_box> b) noexcept {
        for (const oriented_box& p : a)
            for (const oriented_box& q : b)
                if (boxes_intersect(p, q)) return true;
        return false;
    }

    static double distance(std::span<const oriented_box> a, std::span<const oriented_box> b) noexcept {
        double d = std::numeric_limits<double>::infinity();
        for (const oriented_box& p : a)
            for (const oriented_box& q : b) d = std::min(d, box_distance(p, q));
        return d;
    }

    // One rectangle per path segment between arc lengths lo and hi, as wide as the agent.
    static void segments(const idm_agent& g, double lo, double hi, std::vector<oriented_box>& out) {
        if (g.path.size() < 2 || hi <= lo) return;
        auto at = [&](double s) {
            const pose2 p = interpolate(g.path, g.path_s, s);
            return vec2{p.x, p.y};
        };
        const auto first = static_cast<std::size_t>(std::upper_bound(g.path_s.begin(), g.path_s.end(), lo) - g.path_s.begin());
        vec2 prev = at(lo);
        auto add = [&](const vec2& next) {
            const vec2 d = next - prev;
            const double len = d.norm();
            if (len < 1e-6) return;
            const vec2 mid = 0.5 * (prev + next);
            out.push_back(oriented_box::of({mid.x(), mid.y(), std::atan2(d.y(), d.x())}, len, g.width));
            prev = next;
        };
        for (std::size_t i = first; i < g.path.size() && g.path_s[i] < hi; ++i) add(g.path[i]);
        add(at(hi));
    }

    // The agent's box and its path from half a length behind its center to half a length plus speed x
    // headway ahead of it (nuPlan's projected footprint).
    void footprint(const idm_agent& g, std::vector<oriented_box>& out) const {
        out.clear();
        if (!g.active) return;
        out.push_back(oriented_box::of(g.pose(), g.length, g.width));
        const double lo = std::clamp(g.progress - 0.5 * g.length, 0.0, g.path_end());
        const double hi = std::clamp(g.progress + 0.5 * g.length + g.speed * cfg_.headway, 0.0, g.path_end());
        segments(g, lo, hi, out);
    }

    double target_speed(const lane_map& map, const idm_agent& g) const {
        const lane& last = map[g.lanes.back()];
        if (cfg_.use_speed_limit && last.speed_limit) return *last.speed_limit;
        return cfg_.target_from_log ? std::max(cfg_.target_velocity, g.logged_speed) : cfg_.target_velocity;
    }

    // Whether the path's last lane has no successor in the map.
    static bool at_map_edge(const lane_map& map, const idm_agent& g) {
        for (std::int64_t sid : map[g.lanes.back()].successors)
            if (map.find(sid)) return false;
        return true;
    }

    // |curvature| at the start of a lane's centerline: the turn between its first two segments over
    // their mean length (0 for a straight two-point centerline).
    static double start_curvature(const lane& l) noexcept {
        if (l.center.size() < 3) return 0.0;
        const vec2 a = l.center[1] - l.center[0], b = l.center[2] - l.center[1];
        const double la = a.norm(), lb = b.norm();
        if (la < 1e-9 || lb < 1e-9) return 0.0;
        return std::abs(wrap_angle(std::atan2(b.y(), b.x()) - std::atan2(a.y(), a.x()))) / (0.5 * (la + lb));
    }

    void extend(const lane_map& map, idm_agent& g, double target) const {
        // At most as many lanes as the map has: a cyclic lane graph cannot loop for ever.
        for (std::size_t guard = 0; guard < map.size(); ++guard) {
            if (g.path_end() - g.progress >= cfg_.minimum_path_length + target * cfg_.headway) return;
            const lane& last = map[g.lanes.back()];
            std::optional<std::size_t> best;
            double best_k = std::numeric_limits<double>::infinity();
            for (std::int64_t sid : last.successors) {
                const auto si = map.find(sid);
                if (!si) continue;
                const double k = start_curvature(map[*si]);
                if (k < best_k) {
                    best_k = k;
                    best = si;
                }
            }
            if (!best) return;
            g.lanes.push_back(*best);
            append(g, map[*best]);
        }
    }

    static void append(idm_agent& g, const lane& l) {
        for (const vec2& p : l.center) {
            if (!g.path.empty() && (p - g.path.back()).norm() < 1e-6) continue;
            const double s = g.path.empty() ? 0.0 : g.path_s.back() + (p - g.path.back()).norm();
            g.path.push_back(p);
            g.path_s.push_back(s);
        }
    }

    std::optional<idm_agent> snap(const lane_map& map, const agent& a, const agent_state& s, std::size_t index,
                                  const traffic_ego& ego_now) const {
        const std::optional<lane_match> m = map.lane_of(s.pose(), cfg_.max_heading_error, 0.0);
        if (!m || !contains(map[m->lane].polygon, vec2{s.x, s.y})) return std::nullopt;
        idm_agent g;
        g.index = index;
        g.id = a.id;
        g.length = a.length;
        g.width = a.width;
        g.lanes.push_back(m->lane);
        append(g, map[m->lane]);
        g.progress = m->projection.s;
        g.speed = std::max(0.0, s.speed);
        g.logged_speed = g.speed;
        const pose2 p = g.pose();
        if (boxes_intersect(p, g.length, g.width, ego_now.center, ego_now.length, ego_now.width)) return std::nullopt;
        for (const idm_agent& o : agents_)
            if (boxes_intersect(p, g.length, g.width, o.pose(), o.length, o.width)) return std::nullopt;
        return g;
    }

    idm_traffic_config cfg_;
    std::vector<idm_agent> agents_;
    std::vector<bool> managed_;                  // per scene agent: moved by IDM (or dropped), not replayed
    std::vector<std::vector<oriented_box>> footprints_;  // per IDM agent: its projected footprint
    std::vector<aabb> footprint_box_;            // and its bounds
    std::vector<obstacle> fixed_;                // the ego and the replaying road users at this step
    std::vector<oriented_box> corridor_;                 // scratch
    std::size_t unsnapped_ = 0;
};

}  // namespace hype::sim
