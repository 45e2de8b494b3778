#pragma once
/// \file
/// PDM-Closed's constants (hype::sim::pdm_closed_config), tuplan_garage's values by default; the
/// algorithm is described in hype/sim/pdm_closed.hpp.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <span>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/eval/comfort.hpp"
#include "hype/models/idm.hpp"
#include "hype/sim/controller.hpp"

namespace hype::sim {

/// Every constant of PDM-Closed; the defaults are tuplan_garage's (pdm_closed_planner.yaml and the
/// constants of the files named in the file comment).
struct pdm_closed_config {
    // --- proposals (pdm_closed_planner.yaml)
    /// m, signed lateral offsets of the paths from the centerline, in PDM's order: the centerline
    /// first, then lateral_offsets [-1.0, 1.0]. The order decides ties.
    std::vector<double> lateral_offsets{0.0, -1.0, 1.0};
    /// Target speeds as fractions of the speed limit (speed_limit_fraction).
    std::vector<double> speed_limit_fractions{0.2, 0.4, 0.6, 0.8, 1.0};
    double fallback_target_velocity = 15.0;  ///< m/s, the limit where the starting lane has none
    double idm_min_gap = 1.0;                ///< m, min_gap_to_lead_agent (also the gap's lower clamp)
    double idm_headway = 1.5;                ///< s, headway_time
    double idm_accel_max = 1.5;              ///< m/s^2, accel_max
    double idm_decel_max = 3.0;              ///< m/s^2, decel_max (positive)
    double idm_exponent = 10.0;              ///< acceleration exponent (batch_idm_policy.py: 10)
    int leader_update_interval = 2;          ///< steps, leading_agent_update_rate (pdm_generator.py)
    /// true (tuplan_garage): the first IDM step reads the never-filled leader of step 0 (progress 0,
    /// speed 0, so the gap is clamped to idm_min_gap); false: the leader is searched at step 1 too.
    bool first_step_leader_quirk = true;

    // --- sampling
    double dt = 0.1;            ///< s, interval_length of proposals and trajectory
    int proposal_poses = 40;    ///< proposal_sampling.num_poses (4 s)
    int trajectory_poses = 80;  ///< trajectory_sampling.num_poses (8 s)

    // --- observation (pdm_observation.py, pdm_object_manager.py)
    double map_radius = 50.0;            ///< m, map_radius: objects and drivable lanes around the ego's center
    int observation_sample_interval = 2; ///< steps, observation_sample_res
    int max_vehicles = 50;               ///< MAX_DYNAMIC_OBJECTS[VEHICLE]
    int max_pedestrians = 25;            ///< MAX_DYNAMIC_OBJECTS[PEDESTRIAN]
    int max_bicycles = 10;               ///< MAX_DYNAMIC_OBJECTS[BICYCLE]
    int max_static_objects = 50;         ///< MAX_STATIC_OBJECTS

    // --- scorer (pdm_scorer.py, pdm_scorer_utils.py)
    double weight_progress = 5.0;  ///< WEIGHTED_METRICS_WEIGHTS[PROGRESS]
    double weight_ttc = 5.0;       ///< WEIGHTED_METRICS_WEIGHTS[TTC]
    double weight_comfort = 2.0;   ///< WEIGHTED_METRICS_WEIGHTS[COMFORTABLE]
    double static_object_collision_score = 0.5;  ///< at-fault collision with a non-agent (agents: 0)
    double stopped_speed = 5e-2;   ///< m/s, ego / track "stopped" at or below (get_collision_type)
    double ttc_stopped_speed = 5e-3;  ///< m/s, TTC skips states slower than this (STOPPED_SPEED_THRESHOLD)
    int ttc_future_stride = 3;     ///< steps between the TTC projections (np.arange(0, 10, 3))
    int ttc_future_count = 4;      ///< number of TTC projections: 0, 3, 6, 9 steps
    double ahead_angle = 30.0 * std::numbers::pi / 180.0;    ///< rad, is_agent_ahead
    double behind_angle = 150.0 * std::numbers::pi / 180.0;  ///< rad, is_agent_behind
    double direction_compliance_threshold = 2.0;  ///< m, DRIVING_DIRECTION_COMPLIANCE_THRESHOLD
    double direction_violation_threshold = 6.0;   ///< m, DRIVING_DIRECTION_VIOLATION_THRESHOLD
    double progress_distance_threshold = 0.1;     ///< m, PROGRESS_DISTANCE_THRESHOLD

    // --- comfort (pdm_comfort_metrics.py)
    comfort_bounds comfort{};  ///< the six bounds (pdm_comfort_metrics.py; nuPlan's values)
    int accel_window = 8;             ///< _extract_ego_acceleration's default window (inside the jerks)
    int accel_poly = 2;               ///< its poly_order (also of the whole-horizon lon acceleration)
    int jerk_poly = 2;                ///< _extract_ego_jerk poly_order (its window is the horizon)
    int yaw_window = 5;               ///< _approximate_derivatives' default window (yaw rate and acceleration)
    int yaw_rate_poly = 2;            ///< yaw rate poly_order
    int yaw_accel_poly = 3;           ///< yaw acceleration poly_order

    // --- emergency brake (pdm_emergency_brake.py)
    double emergency_time_to_collision = 2.0;  ///< s, time_to_infraction_threshold
    double emergency_max_speed = 5.0;          ///< m/s, max_ego_speed
    double emergency_min_accel = -4.05;        ///< m/s^2, min_long_accel
    double emergency_max_accel = 2.40;         ///< m/s^2, max_long_accel
    double emergency_low_speed = 0.2;          ///< m/s, below: the PD branch
    double emergency_kp = 10.0;                ///< 1/s, P gain above emergency_low_speed
    double emergency_low_kp = 4.0;             ///< P gain of the low-speed branch
    double emergency_low_kd = 1.0;             ///< D gain of the low-speed branch
    double emergency_velocity_gain = 1.1;      ///< 11 / 10, on the corrected velocity

    // --- vehicle and controller
    /// true (as the simulator's default): the Pacifica scaled to the ego's logged box; false: the Pacifica.
    bool scale_vehicle_to_ego = true;
    /// The in-planner tracker and bicycle (nuPlan's constants); their wheelbases are replaced by the
    /// vehicle's at every plan.
    two_stage_controller_config controller{};

    /// The proposals' IDM constants (nuPlan's form: hype::nuplan_idm_accel).
    [[nodiscard]] nuplan_idm_params idm() const noexcept {
        return {idm_min_gap, idm_headway, idm_accel_max, idm_decel_max, idm_exponent};
    }

    /// Number of proposals: paths x speed fractions.
    [[nodiscard]] std::size_t proposals() const noexcept { return lateral_offsets.size() * speed_limit_fractions.size(); }

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        require(!lateral_offsets.empty() && lateral_offsets.size() <= 64,
                        "pdm_closed_config.lateral_offsets must hold 1 to 64 offsets");
        for (double o : lateral_offsets) require_finite(o, "pdm_closed_config.lateral_offsets[i]");
        require(!speed_limit_fractions.empty() && speed_limit_fractions.size() <= 64,
                        "pdm_closed_config.speed_limit_fractions must hold 1 to 64 fractions");
        for (double f : speed_limit_fractions) require_positive(f, "pdm_closed_config.speed_limit_fractions[i]");
        require_positive(fallback_target_velocity, "pdm_closed_config.fallback_target_velocity");
        require_positive(idm_min_gap, "pdm_closed_config.idm_min_gap");
        require_non_negative(idm_headway, "pdm_closed_config.idm_headway");
        require_positive(idm_accel_max, "pdm_closed_config.idm_accel_max");
        require_positive(idm_decel_max, "pdm_closed_config.idm_decel_max");
        require_positive(idm_exponent, "pdm_closed_config.idm_exponent");
        require(leader_update_interval >= 1 && leader_update_interval <= 1000,
                        "pdm_closed_config.leader_update_interval must be in [1, 1000]");
        require_positive(dt, "pdm_closed_config.dt");
        require(proposal_poses >= 4 && proposal_poses <= 1000, "pdm_closed_config.proposal_poses must be in [4, 1000]");
        require(trajectory_poses >= proposal_poses && trajectory_poses <= 10000,
                        "pdm_closed_config.trajectory_poses must be in [proposal_poses, 10000]");
        require_positive(map_radius, "pdm_closed_config.map_radius");
        require(observation_sample_interval >= 1 && observation_sample_interval <= 1000,
                        "pdm_closed_config.observation_sample_interval must be in [1, 1000]");
        require(max_vehicles >= 0 && max_vehicles <= 100000, "pdm_closed_config.max_vehicles must be in [0, 100000]");
        require(max_pedestrians >= 0 && max_pedestrians <= 100000,
                        "pdm_closed_config.max_pedestrians must be in [0, 100000]");
        require(max_bicycles >= 0 && max_bicycles <= 100000, "pdm_closed_config.max_bicycles must be in [0, 100000]");
        require(max_static_objects >= 0 && max_static_objects <= 100000,
                        "pdm_closed_config.max_static_objects must be in [0, 100000]");
        require_non_negative(weight_progress, "pdm_closed_config.weight_progress");
        require_non_negative(weight_ttc, "pdm_closed_config.weight_ttc");
        require_non_negative(weight_comfort, "pdm_closed_config.weight_comfort");
        require(weight_progress + weight_ttc + weight_comfort > 0.0,
                        "pdm_closed_config: weight_progress + weight_ttc + weight_comfort must be positive");
        require(std::isfinite(static_object_collision_score) && static_object_collision_score >= 0.0 &&
                            static_object_collision_score <= 1.0,
                        "pdm_closed_config.static_object_collision_score must be in [0, 1]");
        require_non_negative(stopped_speed, "pdm_closed_config.stopped_speed");
        require_non_negative(ttc_stopped_speed, "pdm_closed_config.ttc_stopped_speed");
        require(ttc_future_stride >= 1 && ttc_future_stride <= 1000, "pdm_closed_config.ttc_future_stride must be in [1, 1000]");
        require(ttc_future_count >= 1 && ttc_future_count <= 1000, "pdm_closed_config.ttc_future_count must be in [1, 1000]");
        require(ahead_angle > 0.0 && ahead_angle <= std::numbers::pi, "pdm_closed_config.ahead_angle must be in (0, pi]");
        require(behind_angle > 0.0 && behind_angle <= std::numbers::pi, "pdm_closed_config.behind_angle must be in (0, pi]");
        require_positive(direction_compliance_threshold, "pdm_closed_config.direction_compliance_threshold");
        require(std::isfinite(direction_violation_threshold) && direction_violation_threshold >= direction_compliance_threshold,
                        "pdm_closed_config.direction_violation_threshold must be finite and >= direction_compliance_threshold");
        require_non_negative(progress_distance_threshold, "pdm_closed_config.progress_distance_threshold");
        comfort.validate("pdm_closed_config.comfort");
        require(accel_window >= 1 && accel_window <= 1000, "pdm_closed_config.accel_window must be in [1, 1000]");
        require(yaw_window >= 1 && yaw_window <= 1000, "pdm_closed_config.yaw_window must be in [1, 1000]");
        const int n = proposal_poses + 1;
        require(accel_poly >= 0 && accel_poly < std::min(accel_window, n),
                        "pdm_closed_config.accel_poly must be in [0, min(accel_window, proposal_poses + 1))");
        require(jerk_poly >= 0 && jerk_poly < n, "pdm_closed_config.jerk_poly must be in [0, proposal_poses + 1)");
        require(yaw_rate_poly >= 0 && yaw_rate_poly < std::min(yaw_window, n),
                        "pdm_closed_config.yaw_rate_poly must be in [0, min(yaw_window, proposal_poses + 1))");
        require(yaw_accel_poly >= 0 && yaw_accel_poly < std::min(yaw_window, n),
                        "pdm_closed_config.yaw_accel_poly must be in [0, min(yaw_window, proposal_poses + 1))");
        require_non_negative(emergency_time_to_collision, "pdm_closed_config.emergency_time_to_collision");
        require_non_negative(emergency_max_speed, "pdm_closed_config.emergency_max_speed");
        require_finite(emergency_min_accel, "pdm_closed_config.emergency_min_accel");
        require_finite(emergency_max_accel, "pdm_closed_config.emergency_max_accel");
        require(emergency_min_accel < emergency_max_accel,
                        "pdm_closed_config.emergency_min_accel must be below emergency_max_accel");
        require_non_negative(emergency_low_speed, "pdm_closed_config.emergency_low_speed");
        require_non_negative(emergency_kp, "pdm_closed_config.emergency_kp");
        require_non_negative(emergency_low_kp, "pdm_closed_config.emergency_low_kp");
        require_non_negative(emergency_low_kd, "pdm_closed_config.emergency_low_kd");
        require_positive(emergency_velocity_gain, "pdm_closed_config.emergency_velocity_gain");
        controller.validate();
        require(std::abs(controller.bicycle.dt - dt) <= 1e-12,
                        "pdm_closed_config.dt must equal controller.bicycle.dt (the simulated proposals step at the proposals' dt)");
    }
};

namespace pdm_detail {

/// Whether |(dx, dy)| > r (a conservative prefilter: squared, with a relative slack of 1e-9).
[[nodiscard]] inline bool farther_than(double dx, double dy, double r) noexcept {
    const double rr = r * (1.0 + 1e-9);
    return dx * dx + dy * dy > rr * rr;
}

/// The largest |v|.
[[nodiscard]] inline double max_abs(std::span<const double> v) noexcept {
    double m = 0.0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
}

}  // namespace pdm_detail

}  // namespace hype::sim
