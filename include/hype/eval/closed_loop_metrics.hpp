#pragma once
/// \file
/// nuPlan-style closed-loop metrics as pure functions over a simulated history (closed_loop_history):
/// no_ego_at_fault_collisions, time_to_collision_within_bound, ego_progress_along_expert_route and
/// ego_is_making_progress, drivable_area_compliance, driving_direction_compliance,
/// speed_limit_compliance and ego_is_comfortable. Their definitions and sources are in
/// hype/eval/closed_loop.hpp's file comment; the deviations are listed at each function.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/savgol.hpp"
#include "hype/core/types.hpp"
#include "hype/eval/closed_loop_history.hpp"
#include "hype/eval/collision.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"

namespace hype {

// ---------------------------------------------------------------------------------------------------
// 1. no_ego_at_fault_collisions

/// One track touched by the ego, at its first step of contact.
struct closed_loop_collision {
    std::size_t step = 0;                            ///< 0-based step of first contact
    std::int64_t agent = -1;                         ///< the track's id
    collision_category category = collision_category::vehicle;
    collision_type type = collision_type::active_front;
    bool at_fault = false;
};

/// no_ego_at_fault_collisions: the score and every collision.
struct collision_result {
    double score = 1.0;                          ///< prod over categories max(0, 1 - n / (thr + 1))
    std::vector<closed_loop_collision> collisions;  ///< every track touched, in step order
    std::array<int, 3> at_fault{};               ///< at-fault collisions per collision_category
};

/// no_ego_at_fault_collisions (spec section 2): a track counts once, at its first step of contact
/// (boxes_intersect of the ego box and the track box), classified by classify_collision (nuPlan's
/// _get_collision_type with the ego's rear axle `rear_axle_offset` x length behind the center); at fault
/// are active front, stopped track, and active lateral when the ego is not within connected lanes
/// (ego_within_connected_lanes: lane change or off the map). Score = prod over categories
/// max(0, 1 - n_at_fault / (thr + 1)).
[[nodiscard]] inline collision_result no_ego_at_fault_collisions(const closed_loop_history& h, const lane_map& map,
                                                                 const closed_loop_config& cfg = {}) {
    validate(h);
    const collision_config rule{cfg.stopped_speed, cfg.behind_angle, cfg.rear_axle_offset};
    collision_result r;
    std::vector<std::int64_t> hit;  // ids touched so far, sorted
    const double ego_reach = 0.5 * std::hypot(h.ego_length, h.ego_width);
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        const pose2& e = h.ego[i];
        int lanes_ok = -1;
        for (const closed_loop_agent& a : h.traffic[i]) {
            const auto it = std::lower_bound(hit.begin(), hit.end(), a.id);
            if (it != hit.end() && *it == a.id) continue;
            const double reach = ego_reach + 0.5 * std::hypot(a.length, a.width);
            if (std::abs(a.pose.x - e.x) > reach || std::abs(a.pose.y - e.y) > reach) continue;
            if (!boxes_intersect(e, h.ego_length, h.ego_width, a.pose, a.length, a.width)) continue;
            hit.insert(it, a.id);
            closed_loop_collision c;
            c.step = i;
            c.agent = a.id;
            c.category = collision_category_of(a.cls);
            c.type = classify_collision(e, h.ego_length, h.ego_width, h.ego_speed[i], a.pose, a.length, a.width,
                                        a.speed, rule);
            c.at_fault = collision_at_fault(c.type, [&] {
                if (lanes_ok < 0) lanes_ok = ego_within_connected_lanes(map, e, h.ego_length, h.ego_width) ? 1 : 0;
                return lanes_ok == 0;
            });
            if (c.at_fault) ++r.at_fault[static_cast<std::size_t>(c.category)];
            r.collisions.push_back(c);
        }
    }
    const std::array<int, 3> thr{cfg.max_vehicle_collisions, cfg.max_vru_collisions, cfg.max_object_collisions};
    for (std::size_t k = 0; k < 3; ++k)
        r.score *= std::max(0.0, 1.0 - static_cast<double>(r.at_fault[k]) / static_cast<double>(thr[k] + 1));
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 2. time_to_collision_within_bound

/// time_to_collision_within_bound: the score and the worst step.
struct ttc_result {
    double score = 1.0;                                       ///< 1 iff TTC > least_min_ttc at every step
    double min_ttc = std::numeric_limits<double>::infinity(); ///< s, over the steps (inf: never)
    std::size_t min_step = 0;                                 ///< step of min_ttc (0 if none)
    std::int64_t min_agent = -1;                              ///< the track of min_ttc (-1: none, or a collision)
};

/// time_to_collision_within_bound (spec section 2), given the collisions of the same history. At each
/// step: TTC = 0 if an at-fault collision has its first contact there; the step is skipped (TTC = inf)
/// if the ego speed is <= ttc_stopped_speed; else the candidates are the tracks that have not collided
/// at this or an earlier step and are ahead (center within ahead_angle of the heading, seen from the
/// rear axle) or, when the ego is not within connected lanes (several lanes or off the map), not behind
/// (within behind_angle). The ego and the candidates move at constant speed along their headings, and
/// TTC is the first t in arange(ttc_time_step, ttc_horizon, ttc_time_step) where the boxes intersect.
/// Deviations: no INTERSECTION layer (hype's maps have none); nuPlan's elongated-box prefilter is
/// replaced by an exact reach bound (same result); tracks move along their heading (as the spec says).
[[nodiscard]] inline ttc_result time_to_collision_within_bound(const closed_loop_history& h, const lane_map& map,
                                                               const collision_result& collisions,
                                                               const closed_loop_config& config = {}) {
    validate(h);
    const closed_loop_config cfg = detail::checked(config);
    ttc_result r;
    // numpy.arange(step, horizon, step): ceil((stop - start) / step) values start + k step.
    const double span = (cfg.ttc_horizon - cfg.ttc_time_step) / cfg.ttc_time_step;
    const std::size_t K = span > 0.0 ? static_cast<std::size_t>(std::ceil(span)) : 0;
    const double t_max = cfg.ttc_time_step + (K == 0 ? 0.0 : static_cast<double>(K - 1) * cfg.ttc_time_step);
    std::vector<std::int64_t> collided;  // ids collided at or before the current step, sorted
    std::size_t next = 0;                // next entry of collisions.collisions to absorb
    const double ego_reach = 0.5 * std::hypot(h.ego_length, h.ego_width);
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        bool at_fault_here = false;
        for (; next < collisions.collisions.size() && collisions.collisions[next].step <= i; ++next) {
            const closed_loop_collision& c = collisions.collisions[next];
            collided.insert(std::lower_bound(collided.begin(), collided.end(), c.agent), c.agent);
            at_fault_here = at_fault_here || (c.at_fault && c.step == i);
        }
        double ttc = std::numeric_limits<double>::infinity();
        std::int64_t who = -1;
        const double v = h.ego_speed[i];
        if (at_fault_here) {
            ttc = 0.0;
        } else if (v > cfg.ttc_stopped_speed) {
            const pose2& e = h.ego[i];
            const double ch = std::cos(e.heading), sh = std::sin(e.heading);
            const double back = cfg.rear_axle_offset * h.ego_length;
            const double ax = e.x - back * ch, ay = e.y - back * sh;
            int multi = -1;  // ego not within connected lanes, on demand
            for (const closed_loop_agent& a : h.traffic[i]) {
                if (std::binary_search(collided.begin(), collided.end(), a.id)) continue;
                const double rel = std::abs(wrap_angle(std::atan2(a.pose.y - ay, a.pose.x - ax) - e.heading));
                const bool relevant = ttc_relevant(rel, cfg.ahead_angle, cfg.behind_angle, [&] {
                    if (multi < 0) multi = ego_within_connected_lanes(map, e, h.ego_length, h.ego_width) ? 0 : 1;
                    return multi == 1;
                });
                if (!relevant) continue;
                const double reach = ego_reach + 0.5 * std::hypot(a.length, a.width) +
                                     (std::abs(v) + std::abs(a.speed)) * t_max;
                if (std::hypot(a.pose.x - e.x, a.pose.y - e.y) > reach) continue;
                const double ca = std::cos(a.pose.heading), sa = std::sin(a.pose.heading);
                for (std::size_t k = 0; k < K; ++k) {
                    const double t = cfg.ttc_time_step + static_cast<double>(k) * cfg.ttc_time_step;
                    if (t >= ttc) break;
                    const pose2 pe{e.x + v * t * ch, e.y + v * t * sh, e.heading};
                    const pose2 pa{a.pose.x + a.speed * t * ca, a.pose.y + a.speed * t * sa, a.pose.heading};
                    if (boxes_intersect(pe, h.ego_length, h.ego_width, pa, a.length, a.width)) {
                        ttc = t;
                        who = a.id;
                        break;
                    }
                }
            }
        }
        if (ttc < r.min_ttc) {
            r.min_ttc = ttc;
            r.min_step = i;
            r.min_agent = who;
        }
    }
    r.score = r.min_ttc > cfg.least_min_ttc ? 1.0 : 0.0;
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 3./4. ego_progress_along_expert_route, ego_is_making_progress

/// ego_progress_along_expert_route: the ratio and the distances.
struct progress_result {
    double ratio = 1.0;             ///< the score
    double ego_progress = 0.0;      ///< m along the expert route
    double expert_progress = 0.0;   ///< m along the expert route
    bool route_found = false;       ///< false: no expert pose on a lane (ratio 1)
};

/// ego_progress_along_expert_route, simplified (spec section 2): the expert route is
/// route_through(map, expert, cfg.expert_route_min_length) (the lanes the expert's poses lie on, heading-aware lane_of, joined by
/// route::along, lane changes as diagonals) instead of nuPlan's roadblock linked list; a progress is the
/// arc length of the last pose's projection onto that route's centerline minus the first's (progress_along;
/// the sum of per-step changes telescopes to it). ratio = 0 if ego < -score_progress_threshold, else
/// min(1, max(ego, thr) / max(expert, thr)); 1 if no route is found (or the expert is empty).
[[nodiscard]] inline progress_result ego_progress_along_expert_route(const closed_loop_history& h, const lane_map& map,
                                                                     const closed_loop_config& cfg = {}) {
    validate(h);
    progress_result r;
    if (h.expert.empty()) return r;
    const route rt = route_through(map, h.expert, cfg.expert_route_min_length);
    if (rt.empty()) return r;
    r.route_found = true;
    const auto progress = [&rt](const pose2& from, const pose2& to) {
        return progress_along(rt.centerline, rt.s, {from.x, from.y}, {to.x, to.y});
    };
    r.ego_progress = progress(h.ego.front(), h.ego.back());
    r.expert_progress = progress(h.expert.front(), h.expert.back());
    const double thr = cfg.score_progress_threshold;
    r.ratio = r.ego_progress < -thr ? 0.0 : std::min(1.0, std::max(r.ego_progress, thr) / std::max(r.expert_progress, thr));
    return r;
}

/// ego_is_making_progress: 1 if the progress ratio >= min_progress_ratio, else 0.
[[nodiscard]] inline double ego_is_making_progress(const progress_result& p, const closed_loop_config& cfg = {}) noexcept {
    return p.ratio >= cfg.min_progress_ratio ? 1.0 : 0.0;
}

// ---------------------------------------------------------------------------------------------------
// 5. drivable_area_compliance

/// drivable_area_compliance: the score and the worst corner.
struct drivable_area_result {
    double score = 1.0;              ///< 0 if a corner is ever far outside
    double max_distance = 0.0;       ///< m: the largest distance of a corner to the drivable area
    std::size_t outside_steps = 0;   ///< steps with a corner in no lane
    std::size_t far_steps = 0;       ///< steps with a far corner
    std::ptrdiff_t first_far_step = -1;  ///< -1: none
};

/// drivable_area_compliance (spec section 2): a corner of the ego box is outside when it lies in no lane
/// (hype's drivable area is the union of the lane polygons: no separate DRIVABLE_AREA layer, no
/// connectors); it is far when its distance to the lane(s) containing the ego center (infinite if none)
/// and its distance to every lane polygon are both >= max_violation_threshold. Score 0 if any corner
/// is ever far, else 1.
[[nodiscard]] inline drivable_area_result drivable_area_compliance(const closed_loop_history& h, const lane_map& map,
                                                                   const closed_loop_config& cfg = {}) {
    validate(h);
    drivable_area_result r;
    const double thr = cfg.max_violation_threshold;
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        const pose2& e = h.ego[i];
        const auto corners = box_corners(e, h.ego_length, h.ego_width);
        bool outside = false, far = false;
        for (const vec2& c : corners) {
            if (map.is_drivable(c)) continue;
            outside = true;
            double d_center = std::numeric_limits<double>::infinity();
            map.for_each_lane_containing({e.x, e.y}, [&](std::size_t li) {
                d_center = std::min(d_center, polygon_distance(map[li].polygon, c));
            });
            double d_all = std::numeric_limits<double>::infinity();
            for (const lane& l : map.lanes())
                if (aabb_distance(l.box, c) < d_all) d_all = std::min(d_all, polygon_distance(l.polygon, c));
            if (std::isfinite(d_all)) r.max_distance = std::max(r.max_distance, d_all);
            else r.max_distance = std::numeric_limits<double>::infinity();
            if (d_center >= thr && d_all >= thr) far = true;
        }
        if (outside) ++r.outside_steps;
        if (far) {
            if (r.first_far_step < 0) r.first_far_step = static_cast<std::ptrdiff_t>(i);
            ++r.far_steps;
        }
    }
    r.score = r.far_steps > 0 ? 0.0 : 1.0;
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 6. driving_direction_compliance

/// driving_direction_compliance: the score and the worst window.
struct driving_direction_result {
    double score = 1.0;                 ///< 1 if worst < 2 m, 0.5 if < 6 m, else 0
    double worst_backwards = 0.0;       ///< m: |min over i of the window sums| (>= 0)
    std::size_t worst_step = 0;         ///< the step i whose window [i - n, i] is the worst
    std::size_t window = 0;             ///< n = int(direction_time_horizon / dt)
};

/// driving_direction_compliance (spec section 2; nuPlan's _extract_metric state machine): each sample
/// is in the lane containing the ego center (heading closest to the ego's, any heading, so a wrong-way
/// pose keeps its lane). Its progress is the change of the center's projection onto that lane's
/// centerline since the previous sample in the same lane; the first sample, the first two samples after
/// entering a new lane and samples in no lane contribute 0 (a no-lane sample does not reset the lane, as
/// in nuPlan). Window sums over samples [max(0, i - n), i], n = int(horizon / dt); m = |min| (the first
/// window sum is 0, so min <= 0). Deviation: nuPlan's quirk that a sample whose distance to the
/// baseline's start is exactly 0 contributes 0 is not reproduced.
[[nodiscard]] inline driving_direction_result driving_direction_compliance(const closed_loop_history& h, const lane_map& map,
                                                                           const closed_loop_config& cfg = {}) {
    validate(h);
    driving_direction_result r;
    const std::size_t n = h.ego.size();
    r.window = static_cast<std::size_t>(cfg.direction_time_horizon / h.dt);
    std::vector<double> progress(n, 0.0);
    std::optional<std::size_t> prev_lane;
    std::optional<double> prev_s;
    if (const auto m0 = detail::containing_lane(map, h.ego[0])) prev_lane = m0->lane;
    for (std::size_t i = 0; i < n; ++i) {
        const auto m = detail::containing_lane(map, h.ego[i]);
        if (!m) continue;
        if (prev_lane && m->lane == *prev_lane) {
            const double s = m->projection.s;
            if (prev_s) progress[i] = s - *prev_s;
            prev_s = s;
        } else {
            prev_s.reset();
            prev_lane = m->lane;
        }
    }
    double sum = 0.0, worst = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        sum += progress[i];
        if (i > r.window) sum -= progress[i - r.window - 1];
        if (sum < worst) {
            worst = sum;
            r.worst_step = i;
        }
    }
    r.worst_backwards = -worst;
    r.score = r.worst_backwards < cfg.direction_compliance_threshold
                  ? 1.0
                  : (r.worst_backwards < cfg.direction_violation_threshold ? 0.5 : 0.0);
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 7. speed_limit_compliance

/// speed_limit_compliance: the score and the violation.
struct speed_limit_result {
    double score = 1.0;
    double violation = 0.0;        ///< m: sum of overspeed_i x dt
    double max_overspeed = 0.0;    ///< m/s
    std::size_t violation_steps = 0;
};

/// speed_limit_compliance (spec section 2): overspeed_i = max(0, v_i - the speed limit of the lane
/// containing the ego center) (no lane or no limit: 0; no connectors in hype's maps). Score 1 without
/// violation, else max(0, 1 - sum(overspeed_i dt) / (max_overspeed_value_threshold x T)), T = (n - 1) dt;
/// with a violation and T = 0 (a single step) the score is 0.
[[nodiscard]] inline speed_limit_result speed_limit_compliance(const closed_loop_history& h, const lane_map& map,
                                                               const closed_loop_config& cfg = {}) {
    validate(h);
    speed_limit_result r;
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        const auto m = detail::containing_lane(map, h.ego[i]);
        if (!m || !map[m->lane].speed_limit) continue;
        const double over = std::max(0.0, h.ego_speed[i] - *map[m->lane].speed_limit);
        if (over <= 0.0) continue;
        ++r.violation_steps;
        r.violation += over * h.dt;
        r.max_overspeed = std::max(r.max_overspeed, over);
    }
    if (r.violation_steps == 0) return r;
    const double T = static_cast<double>(h.ego.size() - 1) * h.dt;
    const double denom = cfg.max_overspeed_value_threshold * T;
    r.score = denom > 0.0 ? std::max(0.0, 1.0 - r.violation / denom) : 0.0;
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 8. ego_is_comfortable

/// ego_is_comfortable: the filtered signals, their extremes and the six checks.
struct comfort_result {
    double score = 1.0;  ///< 1 iff all six checks pass
    std::vector<double> lon_accel, lat_accel, jerk, lon_jerk, yaw_rate, yaw_accel;  ///< filtered, per step
    double min_lon_accel = 0.0, max_lon_accel = 0.0;  ///< extremes of lon_accel
    double max_abs_lat_accel = 0.0, max_abs_jerk = 0.0, max_abs_lon_jerk = 0.0, max_abs_yaw_rate = 0.0,
           max_abs_yaw_accel = 0.0;
    bool lon_accel_ok = true, lat_accel_ok = true, jerk_ok = true, lon_jerk_ok = true, yaw_rate_ok = true,
         yaw_accel_ok = true;
};

/// savgol_filter with the window shrunk to the number of samples and the degree to window - 1 where the
/// history is shorter (nuPlan shrinks the window with min(window, n) and raises when the degree is not
/// below it; here the degree shrinks instead, so one- and two-step histories are scored).
[[nodiscard]] inline std::vector<double> savgol_shrunk(std::span<const double> x, int window, int poly, int deriv,
                                                       double delta) {
    const int w = std::max(1, std::min(window, static_cast<int>(x.size())));
    return savgol_filter(x, w, std::min(poly, w - 1), deriv, delta);
}

/// ego_is_comfortable (spec section 2): the AND of six strict bounds over the whole history, on signals
/// filtered as nuPlan's state_extractors do:
///  - lon acc = savgol(ego_accel, accel_window, accel_poly) in (min_lon_accel, max_lon_accel);
///  - lat acc = savgol(raw lateral, accel_window, accel_poly), |.| < max_abs_lat_accel, where the raw
///    lateral acceleration is 0 (nuPlan's quirk for simulated states) or, with lateral_from_yaw_rate,
///    v_i x yaw_rate_i;
///  - jerk = savgol derivative (jerk_window, jerk_poly, delta dt) of savgol(|(raw lon, raw lat)|,
///    accel_window, accel_poly), |.| < max_abs_jerk;
///  - lon jerk = savgol derivative (jerk_window, jerk_poly) of lon acc, |.| < max_abs_lon_jerk;
///  - yaw rate / yaw acc = first / second savgol derivative of the unwrapped heading (yaw_window,
///    yaw_rate_poly / yaw_accel_poly), |.| < max_abs_yaw_rate / max_abs_yaw_accel.
/// Windows longer than the history shrink (savgol_shrunk). The acceleration is taken as the box
/// center's (nuPlan filters center_acceleration_2d).
[[nodiscard]] inline comfort_result ego_is_comfortable(const closed_loop_history& h, const closed_loop_config& cfg = {}) {
    validate(h);
    const std::size_t n = h.ego.size();
    comfort_result r;
    std::vector<double> heading(n);
    heading[0] = h.ego[0].heading;
    for (std::size_t i = 1; i < n; ++i) heading[i] = heading[i - 1] + wrap_angle(h.ego[i].heading - h.ego[i - 1].heading);
    r.yaw_rate = savgol_shrunk(heading, cfg.yaw_window, cfg.yaw_rate_poly, 1, h.dt);
    r.yaw_accel = savgol_shrunk(heading, cfg.yaw_window, cfg.yaw_accel_poly, 2, h.dt);
    std::vector<double> lat_raw(n, 0.0), mag_raw(n);
    if (cfg.lateral_from_yaw_rate)
        for (std::size_t i = 0; i < n; ++i) lat_raw[i] = h.ego_speed[i] * r.yaw_rate[i];
    for (std::size_t i = 0; i < n; ++i) mag_raw[i] = std::hypot(h.ego_accel[i], lat_raw[i]);
    r.lon_accel = savgol_shrunk(h.ego_accel, cfg.accel_window, cfg.accel_poly, 0, h.dt);
    r.lat_accel = savgol_shrunk(lat_raw, cfg.accel_window, cfg.accel_poly, 0, h.dt);
    const std::vector<double> mag = savgol_shrunk(mag_raw, cfg.accel_window, cfg.accel_poly, 0, h.dt);
    r.jerk = savgol_shrunk(mag, cfg.jerk_window, cfg.jerk_poly, 1, h.dt);
    r.lon_jerk = savgol_shrunk(r.lon_accel, cfg.jerk_window, cfg.jerk_poly, 1, h.dt);
    const auto max_abs = [](const std::vector<double>& v) {
        double m = 0.0;
        for (double x : v) m = std::max(m, std::abs(x));
        return m;
    };
    r.min_lon_accel = *std::min_element(r.lon_accel.begin(), r.lon_accel.end());
    r.max_lon_accel = *std::max_element(r.lon_accel.begin(), r.lon_accel.end());
    r.max_abs_lat_accel = max_abs(r.lat_accel);
    r.max_abs_jerk = max_abs(r.jerk);
    r.max_abs_lon_jerk = max_abs(r.lon_jerk);
    r.max_abs_yaw_rate = max_abs(r.yaw_rate);
    r.max_abs_yaw_accel = max_abs(r.yaw_accel);
    r.lon_accel_ok = cfg.comfort.min_lon_accel < r.min_lon_accel && r.max_lon_accel < cfg.comfort.max_lon_accel;
    r.lat_accel_ok = r.max_abs_lat_accel < cfg.comfort.max_abs_lat_accel;
    r.jerk_ok = r.max_abs_jerk < cfg.comfort.max_abs_jerk;
    r.lon_jerk_ok = r.max_abs_lon_jerk < cfg.comfort.max_abs_lon_jerk;
    r.yaw_rate_ok = r.max_abs_yaw_rate < cfg.comfort.max_abs_yaw_rate;
    r.yaw_accel_ok = r.max_abs_yaw_accel < cfg.comfort.max_abs_yaw_accel;
    const bool ok = r.lon_accel_ok && r.lat_accel_ok && r.jerk_ok && r.lon_jerk_ok && r.yaw_rate_ok && r.yaw_accel_ok;
    r.score = ok ? 1.0 : 0.0;
    return r;
}

}  // namespace hype
