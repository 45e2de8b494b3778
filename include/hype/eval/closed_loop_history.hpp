#pragma once
/// \file
/// The data of nuPlan-style closed-loop metrics: a simulated episode sampled at every step
/// (hype::closed_loop_history) and the metrics' constants (hype::closed_loop_config, nuPlan's values by
/// default). The metrics are in hype/eval/closed_loop_metrics.hpp, the score in hype/eval/closed_loop.hpp.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/eval/comfort.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"

namespace hype {

/// Another road user at one step of a closed-loop history.
struct closed_loop_agent {
    std::int64_t id = -1;                 ///< the track's id (stable over the steps)
    agent_class cls = agent_class::car;   ///< its class (see collision_category_of)
    pose2 pose;                           ///< box center and heading
    double length = 4.5;                  ///< m
    double width = 1.8;                   ///< m
    double speed = 0.0;                   ///< m/s, along the heading
};

/// A simulated episode: one sample per step, every per-step vector of the same length.
struct closed_loop_history {
    double dt = 0.1;                  ///< s between samples (nuPlan-style: 0.1 s, spec section 3)
    double ego_length = 5.176;        ///< m (default: nuPlan's Pacifica, spec section 3)
    double ego_width = 2.297;         ///< m (default: nuPlan's Pacifica, spec section 3)
    std::vector<pose2> ego;           ///< ego box center poses, one per step
    std::vector<double> ego_speed;    ///< m/s, one per step
    std::vector<double> ego_accel;    ///< longitudinal acceleration, m/s^2, one per step
    std::vector<std::vector<closed_loop_agent>> traffic;  ///< the other road users, per step
    std::vector<pose2> expert;        ///< the logged ego's center poses over the same steps (may be empty)
};

/// The constants of the nuPlan-style closed-loop metrics; the defaults are nuPlan's (spec section 1-2).
struct closed_loop_config {
    // --- shared geometry
    /// Rear axle behind the box center, as a share of the ego length. Default: the Pacifica's
    /// rear-axle-to-center 1.461 m over its length 5.176 m (nuplan_vehicle_parameters.yaml, spec section 3).
    double rear_axle_offset = 1.461 / 5.176;
    /// rad: a track whose center is farther than this off the ego's rear-axle heading is behind
    /// (is_agent_behind, 150 deg; collision_utils.py and time_to_collision_within_bound.py).
    double behind_angle = 150.0 * std::numbers::pi / 180.0;

    // --- no_ego_at_fault_collisions (no_ego_at_fault_collisions.py, utils/collision_utils.py)
    double stopped_speed = 5e-2;      ///< m/s: ego / track "stopped" at or below (_get_collision_type)
    int max_vehicle_collisions = 0;   ///< thr_vehicle (no_ego_at_fault_collisions_statistics.yaml)
    int max_vru_collisions = 0;       ///< thr_vru: pedestrian, bicycle
    int max_object_collisions = 1;    ///< thr_object: cones, barriers, signs, generic objects

    // --- time_to_collision_within_bound (time_to_collision_within_bound_statistics.yaml)
    double ttc_time_step = 0.1;       ///< s, time_step_size
    double ttc_horizon = 3.0;         ///< s, time_horizon: t in arange(time_step, horizon, time_step)
    double least_min_ttc = 0.95;      ///< s: score 1 iff TTC > this at every step
    double ttc_stopped_speed = 5e-3;  ///< m/s: steps with ego speed at or below are skipped
    /// rad: a track whose center is within this of the ego's rear-axle heading is ahead (is_agent_ahead, 30 deg)
    double ahead_angle = 30.0 * std::numbers::pi / 180.0;

    // --- ego_progress_along_expert_route / ego_is_making_progress
    double score_progress_threshold = 2.0;  ///< m (ego_progress_along_expert_route_statistics.yaml)
    double min_progress_ratio = 0.2;        ///< min_progress_threshold (ego_is_making_progress_statistics.yaml)
    /// m: the expert route is extended straight on to at least this (route_through's min_length). 0, so
    /// that the route ends with the expert's lanes; the simulator plans along routes of
    /// simulation_config::route_min_length (120 m), which it does not pass here.
    double expert_route_min_length = 0.0;

    // --- drivable_area_compliance
    double max_violation_threshold = 0.3;   ///< m (drivable_area_compliance_statistics.yaml)

    // --- driving_direction_compliance (driving_direction_compliance_statistics.yaml)
    double direction_compliance_threshold = 2.0;  ///< m: worst backwards progress below -> 1
    double direction_violation_threshold = 6.0;   ///< m: below -> 0.5, else 0
    double direction_time_horizon = 1.0;          ///< s: window n = int(horizon / dt) samples back

    // --- speed_limit_compliance
    double max_overspeed_value_threshold = 2.23;  ///< m/s (speed_limit_compliance_statistics.yaml)

    // --- ego_is_comfortable (ego_is_comfortable.py and six low-level yamls; state_extractors.py)
    comfort_bounds comfort{};          ///< the six bounds (nuPlan's low-level yamls: comfort_bounds)
    int accel_window = 8;              ///< extract_ego_acceleration window_length
    int accel_poly = 2;                ///< extract_ego_acceleration poly_order
    int jerk_window = 15;              ///< extract_ego_jerk window_length
    int jerk_poly = 2;                 ///< extract_ego_jerk poly_order
    int yaw_window = 5;                ///< approximate_derivatives' default (extract_ego_yaw_rate does not pass its 15)
    int yaw_rate_poly = 2;             ///< ego_yaw_rate poly_order
    int yaw_accel_poly = 3;            ///< ego_yaw_acceleration poly_order
    /// false (nuPlan's quirk, spec section 2): the simulated lateral acceleration is identically 0;
    /// true: the physical lateral acceleration v x yaw rate.
    bool lateral_from_yaw_rate = false;

    // --- score weights (closed_loop_*_weighted_average.yaml)
    double weight_progress = 5.0;      ///< ego_progress_along_expert_route
    double weight_ttc = 5.0;           ///< time_to_collision_within_bound
    double weight_speed_limit = 4.0;   ///< speed_limit_compliance
    double weight_comfort = 2.0;       ///< ego_is_comfortable
};

/// Throws hype::invalid_argument unless the history is well formed: dt > 0 and finite, ego box sizes
/// > 0, at least one step, ego_speed / ego_accel / traffic of ego.size() entries, expert empty or of
/// ego.size() entries, and every sample (poses, speeds, accelerations, agent boxes) finite.
inline void validate(const closed_loop_history& h) {
    require_positive(h.dt, "closed_loop_history.dt");
    require_positive(h.ego_length, "closed_loop_history.ego_length");
    require_positive(h.ego_width, "closed_loop_history.ego_width");
    const std::size_t n = h.ego.size();
    if (n == 0) throw invalid_argument("closed_loop_history: empty history (no ego pose)");
    const auto same = [n](std::size_t m, const char* name) {
        if (m != n)
            throw invalid_argument(std::string("closed_loop_history.") + name + " has " + std::to_string(m) +
                                   " entries, ego has " + std::to_string(n));
    };
    same(h.ego_speed.size(), "ego_speed");
    same(h.ego_accel.size(), "ego_accel");
    same(h.traffic.size(), "traffic");
    if (!h.expert.empty()) same(h.expert.size(), "expert");
    for (std::size_t i = 0; i < n; ++i) {
        const auto bad = [i](const char* what) {
            throw invalid_argument(std::string("closed_loop_history: ") + what + " at step " + std::to_string(i) +
                                   " is NaN or infinite");
        };
        if (!h.ego[i].is_finite()) bad("ego pose");
        if (!std::isfinite(h.ego_speed[i])) bad("ego_speed");
        if (!std::isfinite(h.ego_accel[i])) bad("ego_accel");
        if (!h.expert.empty() && !h.expert[i].is_finite()) bad("expert pose");
        for (const closed_loop_agent& a : h.traffic[i])
            if (!a.pose.is_finite() || !std::isfinite(a.speed) || !(std::isfinite(a.length) && a.length > 0.0) ||
                !(std::isfinite(a.width) && a.width > 0.0))
                throw invalid_argument("closed_loop_history: agent " + std::to_string(a.id) + " at step " +
                                       std::to_string(i) + " has a NaN pose or speed or a non-positive box");
    }
}

namespace detail {

/// The lane a pose's center is in: among the lanes containing it, the one whose centerline heading is
/// closest to the pose's (any heading: a wrong-way pose still has its lane). Empty in no lane.
[[nodiscard]] inline std::optional<lane_match> containing_lane(const lane_map& map, const pose2& p) {
    return map.lane_of(p, std::numbers::pi, 0.0);
}

/// The configuration, checked where the metrics need it (hype::invalid_argument naming the field).
inline closed_loop_config checked(const closed_loop_config& c) {
    require_positive(c.ttc_time_step, "closed_loop_config.ttc_time_step");
    require_positive(c.ttc_horizon, "closed_loop_config.ttc_horizon");
    require_non_negative(c.max_overspeed_value_threshold, "closed_loop_config.max_overspeed_value_threshold");
    const double wsum = c.weight_progress + c.weight_ttc + c.weight_speed_limit + c.weight_comfort;
    require_positive(wsum, "closed_loop_config: the sum of the weights");
    return c;
}

}  // namespace detail

}  // namespace hype
