#pragma once
/// \file
/// PDM-Closed (Dauner et al., "Parting with Misconceptions about Learning-based Vehicle Motion
/// Planning", CoRL 2023) re-implemented as a closed-loop planning method for hype's simulator
/// (issue 12). Read from autonomousvision/tuplan_garage @ b51d5d0, tuplan_garage/planning/simulation/
/// planner/pdm_planner/: abstract_pdm_closed_planner.py, proposal/{pdm_generator,batch_idm_policy}.py,
/// observation/{pdm_observation,pdm_object_manager}.py, simulation/pdm_simulator.py,
/// scoring/{pdm_scorer,pdm_scorer_utils,pdm_comfort_metrics}.py, utils/{pdm_path,pdm_emergency_brake}.py;
/// constants from config/simulation/planner/pdm_closed_planner.yaml (project spec
/// docs: ../shared/specs/closed-loop.md, sections 3 and 4).
///
/// Each plan() (every 0.1 s in closed loop):
///  1. Paths. The route's centerline, as a discrete path (its vertices, each with the heading of the
///     segment that starts there, unwrapped), and one copy per lateral offset, every vertex moved by the
///     offset along its left normal (PDM's parallel_discrete_path). Poses on a path interpolate x, y and
///     heading linearly in arc length, clipped to [1e-5, length] (PDMPath.interpolate).
///  2. Target speeds. speed_limit_fraction x the speed limit of the starting lane (fallback 15 m/s
///     without one).
///  3. Observation. The other agents of the case's current step within map_radius of the ego's box
///     centre, the nearest max_vehicles vehicles / max_pedestrians pedestrians / max_bicycles bicycles
///     / max_static_objects static objects; agents move at constant velocity along their box heading
///     (the box does not turn), static objects stand. Time index k reads the forecast at
///     (k / observation_sample_interval) x observation_sample_interval x dt (PDM's 2-step resolution).
///     Tracks the ego's box touches now join a per-episode "collided" list and are ignored from then on.
///  4. Proposals: every (path, fraction) pair, path-major (proposal index = path x fractions + fraction).
///     The rear axle follows the path with an IDM profile: progress x_0 = the rear axle's projection onto
///     the path, v_0 = the ego's speed; per step x' = x + dt v, v' = v + dt clip(a_max (1 - (v/v_t)^10 -
///     (s*/s)^2), -b, a_max) with s* = s0 + v T + v (v - v_l) / (2 sqrt(a_max b)) and s = max(x_l - x -
///     r_l, s0); v is not clipped at 0 (as PDM). The leader is recomputed every leader_update_interval
///     steps: among the objects whose box at that time meets the path's corridor (the path from x_0 over
///     max target speed x trajectory horizon, widened by the ego's half width with square ends), those
///     whose centre projects ahead of the proposal's progress, the nearest to the ego's box by polygon
///     distance: x_l = x + distance, v_l = its speed projected on the ego heading (0 for static objects),
///     r_l = 0; with none, the path's end is a stopped leader with r_l = ego length / 2.
///  5. Simulation: each proposal's first proposal_poses steps are tracked from the ego's current state
///     (pose, speed, acceleration from the case; steering atan(L kappa) of the last second, as the
///     simulator's initial state) by hype's two_stage_controller (nuPlan's LQR + lagged bicycle, the
///     configured constants): at step k the reference is the proposal's rear-axle poses k..proposal_poses.
///  6. Scoring (PDMScorer) of the simulated states 0..proposal_poses:
///     - ego areas per state: in multiple lanes (corners in more than one drivable lane and no lane holds
///       all four), in non-drivable area (a corner in no drivable lane), in oncoming traffic (the centre
///       in no on-route drivable lane);
///     - multipliers: no at-fault collision (1; 0 for an agent, static_object_collision_score for a
///       static object; at fault: active front, stopped track, or active lateral while in multiple lanes
///       or non-drivable area; classify_collision of eval/metrics.hpp), drivable area (0 if any state has
///       a corner outside), driving direction (the largest distance driven in one contiguous stretch of
///       oncoming-traffic states: < 2 m -> 1, < 6 m -> 0.5, else 0);
///     - weighted: progress (the box centre's projection onto the centreline, last minus first state,
///       clipped at 0, times the multipliers, over the best proposal's; all 1 (0 where the multipliers
///       are 0) when the best is <= 0.1 m), TTC (0 if the ego box moved on at its speed for 0, 0.3, 0.6,
///       0.9 s meets an object at that time that is ahead (< 30 deg) or, in multiple lanes or
///       non-drivable area, not behind (<= 150 deg); states below 5e-3 m/s are skipped; an object met
///       but not relevant is ignored for the rest of that proposal), comfort (PDM's six bounds on
///       Savitzky-Golay filtered signals of the simulated states, see pdm_comfort);
///     - score = multipliers x (5 progress + 5 TTC + 2 comfort) / 12. The best is the first maximum.
///  7. Emergency brake: if the best proposal's time to an at-fault collision is <= 2 s and the ego's
///     speed <= 5 m/s, a braking trajectory (pdm_emergency_brake_velocity) replaces it.
///  8. Output: the best proposal unrolled by the same IDM to trajectory_poses steps.
///
/// plan_with() scores extra candidates (trajectories of another planner, such as HYPE's refined ones:
/// sim/scored_hybrid.hpp) with the same controller and rules beside PDM's 15 proposals, and returns the
/// chosen one as given when it is one of them.
///
/// What plan() returns: method_output::plan with dt = 0.1 s and trajectory_poses + 1 = 81 states (0 to
/// 8 s) in the case's ego frame, each the box centre of the proposal's rear-axle pose (states[0] is the
/// rear axle's projection onto the chosen path, moved to the box centre: not the ego's own pose),
/// speed max(0, IDM speed), accel the IDM acceleration of the step that starts there (the last repeats
/// the one before), steer 0. The emergency trajectory has the same 81 states, at k dt the box centre
/// moved by u k dt straight along the current heading, u = pdm_emergency_brake_velocity (negative u
/// goes backwards: the tracker then brakes), speed max(0, u), accel 0. method_output::cost is 1 - the
/// best score.
///
/// State across calls: the collided-track list, as PDM's observation. It is cleared when a case is not
/// the continuation of the previous one (another scene or ego, or a step that is not the previous + 1).
///
/// Deviations from tuplan_garage (the scenes force the first ones):
///  - No traffic lights (no red-light obstacles), no INTERSECTION layer (the TTC's lateral branch fires
///    only in multiple lanes or non-drivable area), no carparks, no lane connectors or roadblocks. The
///    drivable lanes are those whose polygon comes within map_radius of the ego's centre (PDM: every
///    lane of a roadblock or connector within the radius); on-route lanes are the route's lanes and
///    their same-direction neighbours, transitively (PDM: the lanes of the route's roadblocks).
///  - Object types: hype's `other` class is a static object; pedestrian and bicycle are agents with
///    their caps; every other class (unknown and motorcycle included) is a vehicle.
///  - The centreline is the route passed in (PDM: a Dijkstra search over the route's roadblocks from the
///    starting lane at the first iteration). Its discrete path is the route's vertices with the heading
///    of their outgoing segment (PDM: the map's baseline paths, densely sampled).
///  - The starting lane (speed limit): the on-route drivable lane containing the rear axle with the least
///    heading error (its centerline heading at the projection; PDM: at the nearest baseline vertex),
///    else the first on-route lane containing the box centre, else the on-route lane whose polygon is
///    nearest to the box centre (PDM: to the ego's footprint).
///  - The corridor is the exact substring [x_0, x_0 + reach] (PDM's fast path keeps only the vertices
///    inside it, which is the same for dense baselines) and is the union of one rectangle per segment,
///    each extended by half the width at both ends (shapely's buffer has square caps and round joins).
///  - The in-planner simulation is hype's two_stage_controller, refitting its profiles to the remaining
///    poses at every step (PDM's batch LQR fits them once over the 41 poses and reads them at k + 10),
///    with the configured tracker (hype's default measures errors at the nearest reference point), a
///    bicycle that does not reverse, and the ego's vehicle (vehicle_geometry::scaled_for_box by default,
///    as the simulator; PDM: the Pacifica).
///  - Comfort: no rounding to 8 decimals. The simulated lateral acceleration is 0 (kinematic bicycle),
///    as in PDM, so the lateral-acceleration bound always holds and is not filtered.
///  - The output states carry the IDM speed and acceleration (PDM's carry none; trackers read the poses).
/// Kept on purpose (tuplan_garage's behaviour): the IDM exponent 10; the first IDM step sees a leader at
/// progress 0 with speed 0 and so brakes at decel_max when moving (the leader array's step 0 is never
/// filled; first_step_leader_quirk = false fills it); ties go to the first proposal (the centreline at
/// 0.2 of the limit), which is what is chosen when every score is 0 (e.g. the ego's box is already
/// partly off the lanes).
///
/// Cost: allocation-free after the first plan of an episode with a given map and route size; every
/// buffer is a member, reserved in the constructor or grown once (the returned trajectory is the one
/// allocation per call). Deterministic.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/eval/closed_loop.hpp"
#include "hype/eval/metrics.hpp"
#include "hype/planner/methods.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"
#include "hype/sim/controller.hpp"
#include "hype/sim/traffic.hpp"

namespace hype::sim {

/// Every constant of PDM-Closed; the defaults are tuplan_garage's (pdm_closed_planner.yaml and the
/// constants of the files named in the file comment).
struct pdm_closed_config {
    // --- proposals (pdm_closed_planner.yaml)
    /// m, signed lateral offsets of the paths from the centreline, in PDM's order: the centreline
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
    double map_radius = 50.0;            ///< m, map_radius: objects and drivable lanes around the ego's centre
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
    double min_lon_accel = -4.05;     ///< m/s^2, strict lower bound
    double max_lon_accel = 2.40;      ///< m/s^2, strict upper bound
    double max_abs_lat_accel = 4.89;  ///< m/s^2 (the simulated lateral acceleration is 0)
    double max_abs_jerk = 8.37;       ///< m/s^3
    double max_abs_lon_jerk = 4.13;   ///< m/s^3
    double max_abs_yaw_rate = 0.95;   ///< rad/s
    double max_abs_yaw_accel = 1.93;  ///< rad/s^2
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

    /// Number of proposals: paths x speed fractions.
    [[nodiscard]] std::size_t proposals() const noexcept { return lateral_offsets.size() * speed_limit_fractions.size(); }

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        detail::require(!lateral_offsets.empty() && lateral_offsets.size() <= 64,
                        "pdm_closed_config.lateral_offsets must hold 1 to 64 offsets");
        for (double o : lateral_offsets) detail::require_finite(o, "pdm_closed_config.lateral_offsets[i]");
        detail::require(!speed_limit_fractions.empty() && speed_limit_fractions.size() <= 64,
                        "pdm_closed_config.speed_limit_fractions must hold 1 to 64 fractions");
        for (double f : speed_limit_fractions) detail::require_positive(f, "pdm_closed_config.speed_limit_fractions[i]");
        detail::require_positive(fallback_target_velocity, "pdm_closed_config.fallback_target_velocity");
        detail::require_positive(idm_min_gap, "pdm_closed_config.idm_min_gap");
        detail::require_non_negative(idm_headway, "pdm_closed_config.idm_headway");
        detail::require_positive(idm_accel_max, "pdm_closed_config.idm_accel_max");
        detail::require_positive(idm_decel_max, "pdm_closed_config.idm_decel_max");
        detail::require_positive(idm_exponent, "pdm_closed_config.idm_exponent");
        detail::require(leader_update_interval >= 1 && leader_update_interval <= 1000,
                        "pdm_closed_config.leader_update_interval must be in [1, 1000]");
        detail::require_positive(dt, "pdm_closed_config.dt");
        detail::require(proposal_poses >= 4 && proposal_poses <= 1000, "pdm_closed_config.proposal_poses must be in [4, 1000]");
        detail::require(trajectory_poses >= proposal_poses && trajectory_poses <= 10000,
                        "pdm_closed_config.trajectory_poses must be in [proposal_poses, 10000]");
        detail::require_positive(map_radius, "pdm_closed_config.map_radius");
        detail::require(observation_sample_interval >= 1 && observation_sample_interval <= 1000,
                        "pdm_closed_config.observation_sample_interval must be in [1, 1000]");
        detail::require(max_vehicles >= 0 && max_vehicles <= 100000, "pdm_closed_config.max_vehicles must be in [0, 100000]");
        detail::require(max_pedestrians >= 0 && max_pedestrians <= 100000,
                        "pdm_closed_config.max_pedestrians must be in [0, 100000]");
        detail::require(max_bicycles >= 0 && max_bicycles <= 100000, "pdm_closed_config.max_bicycles must be in [0, 100000]");
        detail::require(max_static_objects >= 0 && max_static_objects <= 100000,
                        "pdm_closed_config.max_static_objects must be in [0, 100000]");
        detail::require_non_negative(weight_progress, "pdm_closed_config.weight_progress");
        detail::require_non_negative(weight_ttc, "pdm_closed_config.weight_ttc");
        detail::require_non_negative(weight_comfort, "pdm_closed_config.weight_comfort");
        detail::require(weight_progress + weight_ttc + weight_comfort > 0.0,
                        "pdm_closed_config: weight_progress + weight_ttc + weight_comfort must be positive");
        detail::require(std::isfinite(static_object_collision_score) && static_object_collision_score >= 0.0 &&
                            static_object_collision_score <= 1.0,
                        "pdm_closed_config.static_object_collision_score must be in [0, 1]");
        detail::require_non_negative(stopped_speed, "pdm_closed_config.stopped_speed");
        detail::require_non_negative(ttc_stopped_speed, "pdm_closed_config.ttc_stopped_speed");
        detail::require(ttc_future_stride >= 1 && ttc_future_stride <= 1000, "pdm_closed_config.ttc_future_stride must be in [1, 1000]");
        detail::require(ttc_future_count >= 1 && ttc_future_count <= 1000, "pdm_closed_config.ttc_future_count must be in [1, 1000]");
        detail::require(ahead_angle > 0.0 && ahead_angle <= std::numbers::pi, "pdm_closed_config.ahead_angle must be in (0, pi]");
        detail::require(behind_angle > 0.0 && behind_angle <= std::numbers::pi, "pdm_closed_config.behind_angle must be in (0, pi]");
        detail::require_positive(direction_compliance_threshold, "pdm_closed_config.direction_compliance_threshold");
        detail::require(std::isfinite(direction_violation_threshold) && direction_violation_threshold >= direction_compliance_threshold,
                        "pdm_closed_config.direction_violation_threshold must be finite and >= direction_compliance_threshold");
        detail::require_non_negative(progress_distance_threshold, "pdm_closed_config.progress_distance_threshold");
        detail::require_finite(min_lon_accel, "pdm_closed_config.min_lon_accel");
        detail::require_finite(max_lon_accel, "pdm_closed_config.max_lon_accel");
        detail::require(min_lon_accel < max_lon_accel, "pdm_closed_config.min_lon_accel must be below max_lon_accel");
        detail::require_positive(max_abs_lat_accel, "pdm_closed_config.max_abs_lat_accel");
        detail::require_positive(max_abs_jerk, "pdm_closed_config.max_abs_jerk");
        detail::require_positive(max_abs_lon_jerk, "pdm_closed_config.max_abs_lon_jerk");
        detail::require_positive(max_abs_yaw_rate, "pdm_closed_config.max_abs_yaw_rate");
        detail::require_positive(max_abs_yaw_accel, "pdm_closed_config.max_abs_yaw_accel");
        detail::require(accel_window >= 1 && accel_window <= 1000, "pdm_closed_config.accel_window must be in [1, 1000]");
        detail::require(yaw_window >= 1 && yaw_window <= 1000, "pdm_closed_config.yaw_window must be in [1, 1000]");
        const int n = proposal_poses + 1;
        detail::require(accel_poly >= 0 && accel_poly < std::min(accel_window, n),
                        "pdm_closed_config.accel_poly must be in [0, min(accel_window, proposal_poses + 1))");
        detail::require(jerk_poly >= 0 && jerk_poly < n, "pdm_closed_config.jerk_poly must be in [0, proposal_poses + 1)");
        detail::require(yaw_rate_poly >= 0 && yaw_rate_poly < std::min(yaw_window, n),
                        "pdm_closed_config.yaw_rate_poly must be in [0, min(yaw_window, proposal_poses + 1))");
        detail::require(yaw_accel_poly >= 0 && yaw_accel_poly < std::min(yaw_window, n),
                        "pdm_closed_config.yaw_accel_poly must be in [0, min(yaw_window, proposal_poses + 1))");
        detail::require_non_negative(emergency_time_to_collision, "pdm_closed_config.emergency_time_to_collision");
        detail::require_non_negative(emergency_max_speed, "pdm_closed_config.emergency_max_speed");
        detail::require_finite(emergency_min_accel, "pdm_closed_config.emergency_min_accel");
        detail::require_finite(emergency_max_accel, "pdm_closed_config.emergency_max_accel");
        detail::require(emergency_min_accel < emergency_max_accel,
                        "pdm_closed_config.emergency_min_accel must be below emergency_max_accel");
        detail::require_non_negative(emergency_low_speed, "pdm_closed_config.emergency_low_speed");
        detail::require_non_negative(emergency_kp, "pdm_closed_config.emergency_kp");
        detail::require_non_negative(emergency_low_kp, "pdm_closed_config.emergency_low_kp");
        detail::require_non_negative(emergency_low_kd, "pdm_closed_config.emergency_low_kd");
        detail::require_positive(emergency_velocity_gain, "pdm_closed_config.emergency_velocity_gain");
        controller.validate();
        detail::require(std::abs(controller.bicycle.dt - dt) <= 1e-12,
                        "pdm_closed_config.dt must equal controller.bicycle.dt (the simulated proposals step at the proposals' dt)");
    }
};

/// pdm_proposal_score::path of an extra candidate (pdm_closed_method::plan_with).
inline constexpr std::size_t extra_path = std::numeric_limits<std::size_t>::max();

/// The score of one proposal and its parts (PDMScorer's arrays for one proposal).
struct pdm_proposal_score {
    std::size_t path = 0;          ///< index into pdm_closed_config::lateral_offsets (extra_path: an extra candidate)
    std::size_t fraction = 0;      ///< index into pdm_closed_config::speed_limit_fractions
    double target_velocity = 0.0;  ///< m/s, the IDM's desired speed
    double no_collision = 1.0;     ///< multiplier: 1, 0 (agent) or static_object_collision_score
    double drivable_area = 1.0;    ///< multiplier: 0 if a corner leaves the drivable lanes
    double driving_direction = 1.0;  ///< multiplier: 1, 0.5 or 0
    /// multiplier of an extra candidate only (pdm_preference::max_end_offset): 0 when it ends off its
    /// lane's centerline by more than the limit; 1 for PDM's own proposals
    double in_lane = 1.0;
    double multiplier = 1.0;       ///< the product of the three (set by pdm_aggregate_scores)
    double progress_raw = 0.0;     ///< m along the centreline, clipped at 0, before the multipliers
    double progress = 0.0;         ///< normalized progress (set by pdm_aggregate_scores)
    double ttc = 1.0;              ///< 1 or 0
    double comfort = 1.0;          ///< 1 or 0
    double score = 0.0;            ///< the final score (set by pdm_aggregate_scores)
    /// s, time of the first at-fault collision (step x dt; infinity: none).
    double time_to_collision = std::numeric_limits<double>::infinity();
    /// s, time of the first TTC infraction (step x dt; infinity: none).
    double time_to_ttc_infraction = std::numeric_limits<double>::infinity();
    std::int64_t collision_track = -1;  ///< the track of the first at-fault collision (-1: none)
    std::int64_t ttc_track = -1;        ///< the track of the first TTC infraction (-1: none)
};

/// PDMScorer._aggregate_scores over all proposals: multiplier = no_collision x drivable_area x
/// driving_direction (x in_lane, 1 but for extra candidates); progress = progress_raw x multiplier / max
/// over proposals of that product when the max exceeds progress_distance_threshold, else 1 (0 where the
/// multiplier is 0); score = multiplier x
/// (weight_progress progress + weight_ttc ttc + weight_comfort comfort) / (sum of the weights). Sets
/// multiplier, progress and score of every entry.
inline void pdm_aggregate_scores(std::span<pdm_proposal_score> proposals, const pdm_closed_config& c) {
    double best = -std::numeric_limits<double>::infinity();
    for (pdm_proposal_score& p : proposals) {
        p.multiplier = p.no_collision * p.drivable_area * p.driving_direction * p.in_lane;
        best = std::max(best, p.progress_raw * p.multiplier);
    }
    const double wsum = c.weight_progress + c.weight_ttc + c.weight_comfort;
    for (pdm_proposal_score& p : proposals) {
        if (best > c.progress_distance_threshold)
            p.progress = p.progress_raw * p.multiplier / best;
        else
            p.progress = p.multiplier == 0.0 ? 0.0 : 1.0;
        p.score = p.multiplier * (c.weight_progress * p.progress + c.weight_ttc * p.ttc + c.weight_comfort * p.comfort) / wsum;
    }
}

/// The index of the best proposal: the first maximum of the scores (np.argmax). Throws
/// hype::invalid_argument when there is none.
[[nodiscard]] inline std::size_t pdm_best_proposal(std::span<const pdm_proposal_score> proposals) {
    if (proposals.empty()) throw invalid_argument("pdm_best_proposal: no proposals");
    std::size_t best = 0;
    for (std::size_t i = 1; i < proposals.size(); ++i)
        if (proposals[i].score > proposals[best].score) best = i;
    return best;
}

/// PDM's driving direction compliance of one proposal: `step_distance[t]` is the distance its box
/// centre moved from state t - 1 to t (state 0: 0) and `oncoming[t]` is nonzero where the centre is in
/// no on-route lane. The states split into contiguous stretches of equal `oncoming`; m is the largest
/// sum of step_distance over an oncoming stretch (0 if none). 1 if m < direction_compliance_threshold,
/// 0.5 if m < direction_violation_threshold, else 0. Throws hype::invalid_argument for spans of
/// different lengths.
[[nodiscard]] inline double pdm_driving_direction_score(std::span<const double> step_distance,
                                                        std::span<const unsigned char> oncoming, const pdm_closed_config& c) {
    if (step_distance.size() != oncoming.size())
        throw invalid_argument("pdm_driving_direction_score: step_distance and oncoming differ in length");
    double worst = 0.0, run = 0.0;
    for (std::size_t t = 0; t < oncoming.size(); ++t) {
        if (t > 0 && (oncoming[t] != 0) != (oncoming[t - 1] != 0)) run = 0.0;
        if (oncoming[t]) run += step_distance[t];
        worst = std::max(worst, run);
    }
    if (worst < c.direction_compliance_threshold) return 1.0;
    return worst < c.direction_violation_threshold ? 0.5 : 0.0;
}

/// PDM's at-fault collision factor of an object class: 0 for agents (vehicles, pedestrians, bicycles:
/// every class but `other`), static_object_collision_score for static objects (`other`).
[[nodiscard]] inline double pdm_collision_factor(agent_class cls, const pdm_closed_config& c) noexcept {
    return cls == agent_class::other ? c.static_object_collision_score : 0.0;
}

/// Whether PDM's emergency brake engages: the best proposal's time to an at-fault collision (s,
/// infinity: none) is <= emergency_time_to_collision and the ego's speed is <= emergency_max_speed.
[[nodiscard]] inline bool pdm_emergency_brake_engages(double time_to_collision, double ego_speed, const pdm_closed_config& c) noexcept {
    return time_to_collision <= c.emergency_time_to_collision && ego_speed <= c.emergency_max_speed;
}

/// The constant velocity of PDM's braking trajectory (PDMEmergencyBrake._generate_trajectory), from the
/// ego's speed v and acceleration a: above emergency_low_speed, emergency_velocity_gain x (v +
/// clip(-emergency_kp v, emergency_min_accel, emergency_max_accel)); else clip(emergency_low_kp (0 - v)
/// - emergency_low_kd a, emergency_min_accel, emergency_max_accel). (PDM mixes an acceleration into a
/// velocity here; this reproduces it.)
[[nodiscard]] inline double pdm_emergency_brake_velocity(double v, double a, const pdm_closed_config& c) noexcept {
    if (v > c.emergency_low_speed) {
        const double u = std::clamp(-c.emergency_kp * v, c.emergency_min_accel, c.emergency_max_accel);
        return c.emergency_velocity_gain * (v + u);
    }
    return std::clamp(c.emergency_low_kp * (0.0 - v) - c.emergency_low_kd * a, c.emergency_min_accel, c.emergency_max_accel);
}

namespace pdm_detail {

/// scipy.signal.savgol_filter(mode='interp') for a fixed number of samples, with its coefficients
/// (hype::savgol_coefficients) computed once: apply() gives what hype::savgol_filter gives, without
/// allocating. The window shrinks to the number of samples (PDM's min(window, n)).
class savgol_kernel {
public:
    /// Kernel for `n` samples (n >= 1). Throws as savgol_coefficients does.
    savgol_kernel(std::size_t n, int window, int poly, int deriv, double delta) : n_(n) {
        if (n == 0) throw invalid_argument("savgol_kernel: no samples");
        const int w = std::max(1, std::min(window, static_cast<int>(n)));
        w_ = static_cast<std::size_t>(w);
        half_ = w_ / 2;
        a_ = (w_ - 1) / 2;
        const double pos = static_cast<double>(a_) + (w_ % 2 == 0 ? 0.5 : 0.0);
        inner_ = savgol_coefficients(w, poly, deriv, delta, pos);
        lo_.reserve(half_ * w_);
        hi_.reserve(half_ * w_);
        for (std::size_t j = 0; j < half_; ++j) {
            const std::vector<double> e = savgol_coefficients(w, poly, deriv, delta, static_cast<double>(j));
            lo_.insert(lo_.end(), e.begin(), e.end());
            const std::vector<double> f = savgol_coefficients(w, poly, deriv, delta, static_cast<double>(w_ - half_ + j));
            hi_.insert(hi_.end(), f.begin(), f.end());
        }
    }
    /// The number of samples.
    [[nodiscard]] std::size_t samples() const noexcept { return n_; }
    /// y = the filtered x (both of samples() entries).
    void apply(std::span<const double> x, std::span<double> y) const noexcept {
        for (std::size_t i = half_; i + half_ < n_; ++i) {
            double v = 0.0;
            for (std::size_t k = 0; k < w_; ++k) v += inner_[k] * x[i - a_ + k];
            y[i] = v;
        }
        for (std::size_t j = 0; j < half_; ++j) {
            double lo = 0.0, hi = 0.0;
            for (std::size_t k = 0; k < w_; ++k) {
                lo += lo_[j * w_ + k] * x[k];
                hi += hi_[j * w_ + k] * x[n_ - w_ + k];
            }
            y[j] = lo;
            y[n_ - half_ + j] = hi;
        }
    }

private:
    std::size_t n_ = 0, w_ = 1, half_ = 0, a_ = 0;
    std::vector<double> inner_, lo_, hi_;
};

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

/// PDM's comfort check of simulated states (pdm_comfort_metrics.ego_is_comfortable) for a fixed number
/// of samples n = proposal_poses + 1, at dt. All bounds strict:
///  - lon acc = savgol(accel, window n, accel_poly) in (min_lon_accel, max_lon_accel);
///  - lat acc: 0 (the bicycle has no lateral acceleration), |0| < max_abs_lat_accel;
///  - jerk = savgol derivative (window n, jerk_poly, delta dt) of savgol(|accel|, accel_window,
///    accel_poly), |.| < max_abs_jerk;
///  - lon jerk = the same of savgol(accel, accel_window, accel_poly), |.| < max_abs_lon_jerk;
///  - yaw rate / yaw acc = first / second savgol derivative of the unwrapped heading (yaw_window,
///    yaw_rate_poly / yaw_accel_poly, delta dt), |.| < max_abs_yaw_rate / max_abs_yaw_accel.
/// Windows longer than n shrink to n. evaluate() allocates nothing.
class pdm_comfort {
public:
    /// The six checks of one evaluation.
    struct result {
        bool lon_accel = true;  ///< the longitudinal acceleration stays within its bounds
        bool lat_accel = true;  ///< the lateral acceleration (0) stays within its bound
        bool jerk = true;       ///< the jerk of the acceleration magnitude stays within its bound
        bool lon_jerk = true;   ///< the longitudinal jerk stays within its bound
        bool yaw_rate = true;   ///< the yaw rate stays within its bound
        bool yaw_accel = true;  ///< the yaw acceleration stays within its bound
        /// All six hold.
        [[nodiscard]] bool all() const noexcept { return lon_accel && lat_accel && jerk && lon_jerk && yaw_rate && yaw_accel; }
    };

    /// The kernels for `c` (validated: hype::invalid_argument).
    explicit pdm_comfort(const pdm_closed_config& c)
        : c_((c.validate(), c)),
          n_(static_cast<std::size_t>(c.proposal_poses) + 1),
          lon_(n_, static_cast<int>(n_), c.accel_poly, 0, c.dt),
          acc_(n_, c.accel_window, c.accel_poly, 0, c.dt),
          jerk_(n_, static_cast<int>(n_), c.jerk_poly, 1, c.dt),
          yaw_rate_(n_, c.yaw_window, c.yaw_rate_poly, 1, c.dt),
          yaw_accel_(n_, c.yaw_window, c.yaw_accel_poly, 2, c.dt),
          a_(n_), b_(n_), h_(n_) {}

    /// The number of samples it checks.
    [[nodiscard]] std::size_t samples() const noexcept { return n_; }

    /// The checks of the longitudinal accelerations `accel` (m/s^2) and headings `heading` (rad), both
    /// of samples() entries. Throws hype::invalid_argument for another length.
    [[nodiscard]] result evaluate(std::span<const double> accel, std::span<const double> heading) {
        if (accel.size() != n_ || heading.size() != n_)
            throw invalid_argument("pdm_comfort::evaluate: expected " + std::to_string(n_) + " samples");
        result r;
        const std::span<double> a(a_), b(b_), h(h_);
        lon_.apply(accel, a);
        r.lon_accel = std::all_of(a.begin(), a.end(), [&](double v) { return c_.min_lon_accel < v && v < c_.max_lon_accel; });
        r.lat_accel = 0.0 < c_.max_abs_lat_accel;
        // |(a_x, 0)| = |a_x|: the magnitude's jerk.
        for (std::size_t i = 0; i < n_; ++i) h[i] = std::abs(accel[i]);
        acc_.apply(h, a);
        jerk_.apply(a, b);
        r.jerk = pdm_detail::max_abs(b) < c_.max_abs_jerk;
        acc_.apply(accel, a);
        jerk_.apply(a, b);
        r.lon_jerk = pdm_detail::max_abs(b) < c_.max_abs_lon_jerk;
        h[0] = heading[0];
        for (std::size_t i = 1; i < n_; ++i) h[i] = h[i - 1] + wrap_angle(heading[i] - heading[i - 1]);
        yaw_rate_.apply(h, a);
        r.yaw_rate = pdm_detail::max_abs(a) < c_.max_abs_yaw_rate;
        yaw_accel_.apply(h, a);
        r.yaw_accel = pdm_detail::max_abs(a) < c_.max_abs_yaw_accel;
        return r;
    }

private:
    pdm_closed_config c_;
    std::size_t n_;
    pdm_detail::savgol_kernel lon_, acc_, jerk_, yaw_rate_, yaw_accel_;
    std::vector<double> a_, b_, h_;
};

/// What the last pdm_closed_method::plan saw and chose.
struct pdm_closed_diagnostics {
    std::vector<pdm_proposal_score> proposals;  ///< every proposal's score, in proposal order
    std::size_t best = 0;                       ///< the chosen proposal
    bool emergency_brake = false;               ///< the braking trajectory replaced it
    double speed_limit = 0.0;                   ///< m/s, the starting lane's (or the fallback)
    bool speed_limit_from_map = false;          ///< false: the fallback
    std::size_t objects = 0;                    ///< objects in the observation
    std::size_t collided_tracks = 0;            ///< tracks on the episode's collided list
};

/// An extra candidate that pdm_closed_method::plan_with() keeps unless the best score beats its score by
/// more than `margin` (candidate: an index into the extra candidates; npos: none, the best score wins).
/// With a finite `max_end_offset` (m), an extra candidate whose simulated box centre ends farther than
/// this from the centerline of the lane it is on (lane_map::lane_of), or on no lane, gets in_lane = 0:
/// one that ends straddling two lanes is not chosen. PDM's own proposals are never so checked.
struct pdm_preference {
    static constexpr std::size_t npos = std::numeric_limits<std::size_t>::max();
    std::size_t candidate = npos;
    double margin = 0.0;
    double max_end_offset = std::numeric_limits<double>::infinity();
};

/// PDM-Closed as a planning method (see the file comment), named "pdm-closed".
class pdm_closed_method final : public planning_method {
public:
    /// Validates `cfg` (hype::invalid_argument naming the field) and reserves every buffer.
    explicit pdm_closed_method(pdm_closed_config cfg = {})
        : c_((cfg.validate(), std::move(cfg))),
          np_(c_.proposals()),
          cap_(np_ + max_extra_candidates),
          nt_(static_cast<std::size_t>(c_.trajectory_poses) + 1),
          ns_(static_cast<std::size_t>(c_.proposal_poses) + 1),
          comfort_(c_),
          controller_(c_.controller) {
        const std::size_t paths = c_.lateral_offsets.size();
        paths_.resize(paths);
        corridors_.resize(paths);
        for (auto& cor : corridors_) cor.reserve(256);
        progress_.resize(np_ * nt_);
        velocity_.resize(np_ * nt_);
        accel_.resize(np_ * nt_);
        lead_x_.resize(np_ * nt_);
        lead_v_.resize(np_ * nt_);
        lead_r_.resize(np_ * nt_);
        poses_.resize(cap_ * nt_);
        sim_.resize(cap_ * ns_);
        multi_.resize(cap_ * ns_);
        offroad_.resize(cap_ * ns_);
        oncoming_.resize(cap_ * ns_);
        reference_.reserve(nt_);
        series_a_.resize(ns_);
        series_h_.resize(ns_);
        step_dist_.resize(ns_);
        onc_row_.resize(ns_);
        diag_.proposals.reserve(cap_);
        diag_.proposals.resize(np_);
        objects_.reserve(256);
        candidates_.reserve(256);
        skip_.reserve(256);
        collided_.reserve(64);
        on_route_list_.reserve(64);
        for (auto& v : corner_lanes_) v.reserve(16);
        distinct_.reserve(16);
    }

    /// "pdm-closed".
    [[nodiscard]] std::string name() const override { return "pdm-closed"; }

    /// The constants.
    [[nodiscard]] const pdm_closed_config& config() const noexcept { return c_; }

    /// What the last plan() saw and chose.
    [[nodiscard]] const pdm_closed_diagnostics& last() const noexcept { return diag_; }

    /// Forgets the episode's collided tracks (plan() does so itself when a case does not continue the
    /// previous one).
    void reset() noexcept {
        collided_.clear();
        last_source_ = nullptr;
    }

    /// One PDM-Closed cycle (see the file comment for the algorithm and the returned states). Throws
    /// hype::invalid_argument for an empty case, an empty route, or a NaN or infinite state, pose, box
    /// or route point.
    [[nodiscard]] method_output plan(const planning_case& c, const route& r) override { return plan_with(c, r, {}); }

    /// At most this many extra candidates per plan_with().
    static constexpr std::size_t max_extra_candidates = 32;

    /// One PDM-Closed cycle whose scorer also weighs `extra` candidates beside PDM's own proposals: each
    /// is a trajectory in the case's ego frame (box centre states from the ego's pose at state 0, at the
    /// proposals' dt), tracked by the same controller and scored by the same rules. A candidate shorter
    /// than proposal_poses + 1 states is continued straight on at its last speed and heading for the
    /// scorer. They come after PDM's proposals, so a tie goes to PDM's proposal (with no extra candidate
    /// this is plan()). With a `prefer`red candidate, that one is chosen instead of the best whenever its
    /// score is at least the best score less prefer.margin. last().proposals then holds PDM's proposals
    /// followed by the extra candidates (path = extra_path, fraction = the candidate's index); when an
    /// extra one is chosen and the emergency brake does not engage, the plan is that candidate's states as
    /// given. Throws hype::invalid_argument for more than max_extra_candidates, a candidate with fewer than
    /// 2 states, another dt, or a NaN or infinite state, a preferred index out of range, a negative or
    /// NaN margin, or a max_end_offset that is not > 0 (and plan()'s errors).
    [[nodiscard]] method_output plan_with(const planning_case& c, const route& r, std::span<const trajectory> extra,
                                          pdm_preference prefer = {}) {
        const auto t0 = std::chrono::steady_clock::now();
        check_input(c, r);
        check_extra(extra);
        if (prefer.candidate != pdm_preference::npos && prefer.candidate >= extra.size())
            throw invalid_argument("pdm-closed: the preferred candidate " + std::to_string(prefer.candidate) + " is not among the " +
                                   std::to_string(extra.size()) + " extra candidates");
        if (!(prefer.margin >= 0.0)) throw invalid_argument("pdm-closed: the preference margin must be >= 0");
        if (!(prefer.max_end_offset > 0.0)) throw invalid_argument("pdm-closed: max_end_offset must be > 0");
        const scene& sc = *c.source;
        const lane_map& map = sc.map;
        if (c.source != last_source_ || c.ego != last_ego_ || c.step != last_step_ + 1) collided_.clear();
        last_source_ = c.source;
        last_ego_ = c.ego;
        last_step_ = c.step;

        // The vehicle, the controller and the ego's state.
        const agent& me = c.ego_agent();
        geo_ = c_.scale_vehicle_to_ego ? vehicle_geometry::scaled_for_box(me.length, me.width) : vehicle_geometry::pacifica();
        if (!(controller_.config().tracker.wheelbase == geo_.wheelbase && controller_.config().bicycle.wheelbase == geo_.wheelbase)) {
            two_stage_controller_config cc = c_.controller;
            cc.tracker.wheelbase = geo_.wheelbase;
            cc.bicycle.wheelbase = geo_.wheelbase;
            controller_ = two_stage_controller(cc);
        }
        const sim_ego_state ego = current_state(c);
        const pose2 ego_centre = ego.centre(geo_.rear_to_centre);

        // Paths, lanes, speed limit, observation.
        centreline_.build(r, 0.0);
        for (std::size_t p = 0; p < paths_.size(); ++p) paths_[p].build(r, c_.lateral_offsets[p]);
        select_lanes(map, r, ego_centre);
        const double limit = speed_limit(map, ego, ego_centre);
        observe(c, ego_centre);

        // Proposals.
        double max_target = 0.0;
        for (std::size_t p = 0; p < paths_.size(); ++p)
            for (std::size_t f = 0; f < c_.speed_limit_fractions.size(); ++f) {
                pdm_proposal_score& s = diag_.proposals[p * c_.speed_limit_fractions.size() + f];
                s = {};
                s.path = p;
                s.fraction = f;
                s.target_velocity = c_.speed_limit_fractions[f] * limit;
                max_target = std::max(max_target, s.target_velocity);
            }
        const vec2 rear{ego.x, ego.y};
        for (std::size_t p = 0; p < paths_.size(); ++p) {
            const double x0 = paths_[p].project(rear);
            build_corridor(p, x0, x0 + std::abs(max_target) * static_cast<double>(c_.trajectory_poses) * c_.dt);
            for (std::size_t f = 0; f < c_.speed_limit_fractions.size(); ++f) {
                const std::size_t k = p * c_.speed_limit_fractions.size() + f;
                progress_[k * nt_] = x0;
                velocity_[k * nt_] = ego.speed;
                lead_x_[k * nt_] = lead_v_[k * nt_] = lead_r_[k * nt_] = 0.0;
                poses_[k * nt_] = paths_[p].at(x0);
            }
            unroll(p, 0, c_.speed_limit_fractions.size(), 1, static_cast<std::size_t>(c_.proposal_poses));
        }

        // The extra candidates, as rear-axle reference poses.
        diag_.proposals.resize(np_ + extra.size());
        for (std::size_t e = 0; e < extra.size(); ++e) add_extra(np_ + e, e, extra[e], c);

        // Simulate and score.
        for (std::size_t k = 0; k < diag_.proposals.size(); ++k) simulate(k, ego);
        for (std::size_t k = 0; k < diag_.proposals.size(); ++k) score(k, map);
        if (std::isfinite(prefer.max_end_offset))
            for (std::size_t k = np_; k < diag_.proposals.size(); ++k) {
                const auto m = map.lane_of(sim_[k * ns_ + ns_ - 1].centre(geo_.rear_to_centre));
                if (!m || std::abs(m->projection.lateral) > prefer.max_end_offset) diag_.proposals[k].in_lane = 0.0;
            }
        pdm_aggregate_scores(diag_.proposals, c_);
        std::size_t best = pdm_best_proposal(diag_.proposals);
        if (prefer.candidate != pdm_preference::npos &&
            diag_.proposals[np_ + prefer.candidate].score >= diag_.proposals[best].score - prefer.margin)
            best = np_ + prefer.candidate;
        diag_.best = best;
        diag_.speed_limit = limit;
        diag_.objects = objects_.size();
        diag_.collided_tracks = collided_.size();

        method_output out;
        out.plan.dt = c_.dt;
        out.plan.states.reserve(nt_);
        out.cost = 1.0 - diag_.proposals[best].score;
        diag_.emergency_brake = pdm_emergency_brake_engages(diag_.proposals[best].time_to_collision, ego.speed, c_);
        if (diag_.emergency_brake) {
            const double u = pdm_emergency_brake_velocity(ego.speed, ego.accel, c_);
            for (std::size_t t = 0; t < nt_; ++t)
                out.plan.states.push_back({u * c_.dt * static_cast<double>(t), 0.0, 0.0, std::max(0.0, u), 0.0, 0.0});
        } else if (best >= np_) {
            out.plan.states.assign(extra[best - np_].states.begin(), extra[best - np_].states.end());
        } else {
            const std::size_t p = diag_.proposals[best].path, f = diag_.proposals[best].fraction;
            if (nt_ > ns_) unroll(p, f, f + 1, ns_, nt_ - 1);
            for (std::size_t t = 0; t < nt_; ++t) {
                const pose2& q = poses_[best * nt_ + t];
                const pose2 w{q.x + geo_.rear_to_centre * std::cos(q.heading), q.y + geo_.rear_to_centre * std::sin(q.heading), q.heading};
                const pose2 l = c.ego_frame.to_local(w);
                const double a = accel_[best * nt_ + std::min(t, nt_ - 2)];
                out.plan.states.push_back({l.x, l.y, l.heading, std::max(0.0, velocity_[best * nt_ + t]), a, 0.0});
            }
        }
        out.timings.total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return out;
    }

private:
    // A path: vertices, arc lengths, unwrapped headings (PDMPath).
    struct path_buffer {
        std::vector<vec2> pts;
        std::vector<double> s, h;

        void build(const route& r, double offset) {
            const std::size_t n = r.centerline.size();
            pts.clear();
            s.clear();
            h.clear();
            for (std::size_t i = 0; i < n; ++i) {
                const vec2 d = r.centerline[i + 1 < n ? i + 1 : i] - r.centerline[i + 1 < n ? i : i - 1];
                const double hi = std::atan2(d.y(), d.x());
                h.push_back(h.empty() ? hi : h.back() + wrap_angle(hi - h.back()));
                const double th = h.back();
                pts.emplace_back(r.centerline[i].x() - offset * std::sin(th), r.centerline[i].y() + offset * std::cos(th));
                s.push_back(i == 0 ? 0.0 : s.back() + (pts[i] - pts[i - 1]).norm());
            }
        }
        [[nodiscard]] double length() const noexcept { return s.back(); }
        [[nodiscard]] double project(const vec2& p) const noexcept { return project_onto(pts, s, p).s; }
        // PDMPath.interpolate: clipped to [1e-5, length], linear in x, y and the unwrapped heading.
        [[nodiscard]] pose2 at(double at) const noexcept {
            at = std::clamp(at, 1e-5, length());
            std::size_t i = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), at) - s.begin());
            i = std::clamp<std::size_t>(i, 1, pts.size() - 1) - 1;
            const double seg = s[i + 1] - s[i];
            const double u = seg > 0.0 ? (at - s[i]) / seg : 0.0;
            const vec2 p = pts[i] + u * (pts[i + 1] - pts[i]);
            return {p.x(), p.y(), wrap_angle(h[i] + u * (h[i + 1] - h[i]))};
        }
    };

    // An object of the observation at time 0 (box centre), with its constant velocity.
    struct object {
        std::int64_t id = -1;
        agent_class cls = agent_class::car;
        bool agent = true;  // false: a static object
        pose2 pose;
        double vx = 0.0, vy = 0.0, speed = 0.0;  // speed: |v| (0 for static objects)
        double length = 0.0, width = 0.0, reach = 0.0;  // reach: half the diagonal
        double distance = 0.0;                          // to the ego's centre now
    };

    // One rectangle of a corridor.
    struct rect {
        pose2 pose;
        double length = 0.0, width = 0.0, reach = 0.0;
    };

    void check_input(const planning_case& c, const route& r) const {
        if (!c.source) throw invalid_argument("pdm-closed: empty planning case (no scene)");
        if (c.history.empty()) throw invalid_argument("pdm-closed: the planning case has no ego history");
        if (c.ego >= c.source->agents.size()) throw invalid_argument("pdm-closed: the case's ego index is out of range");
        for (const agent_state& s : c.history)
            if (!s.is_finite()) throw invalid_argument("pdm-closed: an ego history state is NaN or infinite");
        const agent& me = c.ego_agent();
        if (!(std::isfinite(me.length) && me.length > 0.0 && std::isfinite(me.width) && me.width > 0.0))
            throw invalid_argument("pdm-closed: the ego's box must have a positive, finite length and width");
        if (r.empty() || r.s.size() != r.centerline.size())
            throw invalid_argument("pdm-closed: the route is empty (fewer than 2 centerline points)");
        for (const vec2& p : r.centerline)
            if (!p.allFinite()) throw invalid_argument("pdm-closed: a route centerline point is NaN or infinite");
        if (!(r.length() > 0.0) || !std::isfinite(r.length())) throw invalid_argument("pdm-closed: the route has no length");
        for (std::size_t i : c.others) {
            if (i >= c.source->agents.size()) throw invalid_argument("pdm-closed: an agent index of the case is out of range");
            const agent& a = c.source->agents[i];
            const agent_state* s = a.state_at(c.step);
            if (!s) continue;
            if (!s->is_finite())
                throw invalid_argument("pdm-closed: agent " + std::to_string(a.id) + " has a NaN or infinite state");
            if (!(std::isfinite(a.length) && a.length > 0.0 && std::isfinite(a.width) && a.width > 0.0))
                throw invalid_argument("pdm-closed: agent " + std::to_string(a.id) + " has a non-positive or NaN box");
        }
    }

    void check_extra(std::span<const trajectory> extra) const {
        if (extra.size() > max_extra_candidates)
            throw invalid_argument("pdm-closed: " + std::to_string(extra.size()) + " extra candidates, at most " +
                                   std::to_string(max_extra_candidates));
        for (std::size_t e = 0; e < extra.size(); ++e) {
            const trajectory& t = extra[e];
            if (t.states.size() < 2)
                throw invalid_argument("pdm-closed: extra candidate " + std::to_string(e) + " has fewer than 2 states");
            if (!(std::abs(t.dt - c_.dt) <= 1e-9))
                throw invalid_argument("pdm-closed: extra candidate " + std::to_string(e) + " has dt " + std::to_string(t.dt) +
                                       " s, the proposals' is " + std::to_string(c_.dt) + " s");
            for (std::size_t i = 0; i < t.states.size(); ++i)
                if (!t.states[i].is_finite())
                    throw invalid_argument("pdm-closed: extra candidate " + std::to_string(e) + " has a NaN or infinite state " +
                                           std::to_string(i));
        }
    }

    // Extra candidate e as proposal slot k: its first proposal_poses + 1 states as rear-axle world poses,
    // continued straight on at the last state's speed and heading.
    void add_extra(std::size_t k, std::size_t e, const trajectory& t, const planning_case& c) {
        pdm_proposal_score& s = diag_.proposals[k];
        s = {};
        s.path = extra_path;
        s.fraction = e;
        s.target_velocity = std::numeric_limits<double>::quiet_NaN();
        const ego_state& last = t.states.back();
        const double v = std::max(0.0, last.speed);
        for (std::size_t j = 0; j < ns_; ++j) {
            pose2 l;
            if (j < t.states.size()) {
                l = t.states[j].pose();
            } else {
                const double d = v * c_.dt * static_cast<double>(j + 1 - t.states.size());
                l = {last.x + d * std::cos(last.heading), last.y + d * std::sin(last.heading), last.heading};
            }
            poses_[k * nt_ + j] = sim_ego_state::from_centre(c.ego_frame.to_world(l), 0.0, 0.0, 0.0, geo_.rear_to_centre).rear_axle();
        }
    }

    // The simulator's initial state of the case's current state: rear axle, speed, acceleration (from the
    // last two speeds when the state has none), steering atan(L kappa) over the last second.
    [[nodiscard]] sim_ego_state current_state(const planning_case& c) const {
        const agent_state& now = c.current();
        sim_ego_state s = sim_ego_state::from_centre(now.pose(), std::max(0.0, now.speed), 0.0, 0.0, geo_.rear_to_centre);
        const std::size_t n = c.history.size();
        const agent_state* prev = n >= 2 ? &c.history[n - 2] : nullptr;
        s.accel = now.has_accel ? now.accel : (prev ? (now.speed - prev->speed) / c.source->dt : 0.0);
        if (!std::isfinite(s.accel)) s.accel = 0.0;
        const std::size_t back = std::min<std::size_t>(10, n - 1);
        double dist = 0.0;
        for (std::size_t k = n - 1 - back; k + 1 < n; ++k)
            dist += std::hypot(c.history[k + 1].x - c.history[k].x, c.history[k + 1].y - c.history[k].y);
        if (back > 0 && dist > 1.0)
            s.steer = std::atan(geo_.wheelbase * wrap_angle(now.heading - c.history[n - 1 - back].heading) / dist);
        return s;
    }

    // Drivable lanes (polygon within map_radius of the ego's centre) and on-route lanes (the route's and
    // their same-direction neighbours).
    void select_lanes(const lane_map& map, const route& r, const pose2& centre) {
        const vec2 c{centre.x, centre.y};
        in_radius_.assign(map.size(), 0);
        on_route_.assign(map.size(), 0);
        on_route_list_.clear();
        for (std::size_t i = 0; i < map.size(); ++i) {
            const lane& l = map[i];
            if (hype::detail::box_distance(l.box, c) <= c_.map_radius && hype::detail::polygon_distance(l.polygon, c) <= c_.map_radius)
                in_radius_[i] = 1;
        }
        const auto add = [&](std::size_t i) {
            if (i < map.size() && !on_route_[i]) {
                on_route_[i] = 1;
                on_route_list_.push_back(i);
            }
        };
        for (std::size_t i : r.lanes) add(i);
        for (std::size_t k = 0; k < on_route_list_.size(); ++k) {
            const lane& l = map[on_route_list_[k]];
            for (const lane_neighbor& nb : {l.left_neighbor, l.right_neighbor})
                if (nb.exists() && nb.same_direction)
                    if (const auto j = map.find(nb.id)) add(*j);
        }
    }

    // The starting lane's speed limit (see the file comment), or the fallback.
    [[nodiscard]] double speed_limit(const lane_map& map, const sim_ego_state& ego, const pose2& centre) {
        std::ptrdiff_t start = -1;
        double best_err = std::numeric_limits<double>::infinity();
        map.for_each_lane_containing({ego.x, ego.y}, [&](std::size_t i) {
            if (!on_route_[i] || !in_radius_[i]) return;
            const lane& l = map[i];
            const double err = std::abs(wrap_angle(l.at(project_onto(l.center, l.center_s, {ego.x, ego.y}).s).heading - ego.heading));
            if (err < best_err) {
                best_err = err;
                start = static_cast<std::ptrdiff_t>(i);
            }
        });
        const vec2 c{centre.x, centre.y};
        if (start < 0)
            for (std::size_t i : on_route_list_)
                if (map[i].box.contains(c) && contains(map[i].polygon, c)) {
                    start = static_cast<std::ptrdiff_t>(i);
                    break;
                }
        if (start < 0) {
            double best = std::numeric_limits<double>::infinity();
            for (std::size_t i : on_route_list_) {
                const double d = hype::detail::polygon_distance(map[i].polygon, c);
                if (d < best) {
                    best = d;
                    start = static_cast<std::ptrdiff_t>(i);
                }
            }
        }
        diag_.speed_limit_from_map = start >= 0 && map[static_cast<std::size_t>(start)].speed_limit.has_value();
        return diag_.speed_limit_from_map ? *map[static_cast<std::size_t>(start)].speed_limit : c_.fallback_target_velocity;
    }

    // The observation: objects within the radius, capped per type, nearest first; the ones the ego's box
    // touches now join the collided list; collided tracks are left out.
    void observe(const planning_case& c, const pose2& centre) {
        objects_.clear();
        for (std::size_t i : c.others) {
            const agent& a = c.source->agents[i];
            const agent_state* s = a.state_at(c.step);
            if (!s || std::binary_search(collided_.begin(), collided_.end(), a.id)) continue;
            object o;
            o.id = a.id;
            o.cls = a.cls;
            o.agent = a.cls != agent_class::other;
            o.pose = s->pose();
            if (o.agent) {
                o.vx = s->speed * std::cos(s->heading);
                o.vy = s->speed * std::sin(s->heading);
                o.speed = std::abs(s->speed);
            }
            o.length = a.length;
            o.width = a.width;
            o.reach = 0.5 * std::hypot(a.length, a.width);
            o.distance = std::hypot(s->x - centre.x, s->y - centre.y);
            if (o.distance > c_.map_radius) continue;
            objects_.push_back(o);
        }
        std::sort(objects_.begin(), objects_.end(),
                  [](const object& a, const object& b) { return a.distance < b.distance || (a.distance == b.distance && a.id < b.id); });
        int vehicles = 0, pedestrians = 0, bicycles = 0, statics = 0;
        std::size_t kept = 0;
        for (std::size_t i = 0; i < objects_.size(); ++i) {
            const object& o = objects_[i];
            int* count = &vehicles;
            int cap = c_.max_vehicles;
            if (!o.agent) {
                count = &statics;
                cap = c_.max_static_objects;
            } else if (o.cls == agent_class::pedestrian) {
                count = &pedestrians;
                cap = c_.max_pedestrians;
            } else if (o.cls == agent_class::bicycle) {
                count = &bicycles;
                cap = c_.max_bicycles;
            }
            if (*count >= cap) continue;
            ++*count;
            if (boxes_intersect(centre, geo_.length, geo_.width, o.pose, o.length, o.width)) {
                collided_.insert(std::lower_bound(collided_.begin(), collided_.end(), o.id), o.id);
                continue;
            }
            objects_[kept++] = o;
        }
        objects_.resize(kept);
    }

    // The object's box centre at time index k (the observation's sample of k).
    [[nodiscard]] pose2 at_index(const object& o, std::size_t k) const noexcept {
        const auto res = static_cast<std::size_t>(c_.observation_sample_interval);
        const double t = static_cast<double>((k / res) * res) * c_.dt;
        return {o.pose.x + o.vx * t, o.pose.y + o.vy * t, o.pose.heading};
    }

    // The corridor of path p over [from, to] of its arc length.
    void build_corridor(std::size_t p, double from, double to) {
        const path_buffer& path = paths_[p];
        std::vector<rect>& cor = corridors_[p];
        cor.clear();
        from = std::clamp(from, 0.0, path.length());
        to = std::clamp(to, from, path.length());
        const double w = geo_.width;
        auto add = [&](const vec2& a, const vec2& b, double heading) {
            const vec2 m = 0.5 * (a + b);
            const double len = (b - a).norm() + w;
            cor.push_back({{m.x(), m.y(), heading}, len, w, 0.5 * std::hypot(len, w)});
        };
        const pose2 s0 = path.at(from);
        vec2 prev{s0.x, s0.y};
        if (!(to > from)) {
            add(prev, prev, s0.heading);
            return;
        }
        const auto first = static_cast<std::size_t>(std::upper_bound(path.s.begin(), path.s.end(), from) - path.s.begin());
        for (std::size_t i = first; i < path.pts.size() && path.s[i] < to; ++i) {
            const vec2 d = path.pts[i] - prev;
            if (d.norm() > 1e-9) add(prev, path.pts[i], std::atan2(d.y(), d.x()));
            prev = path.pts[i];
        }
        const pose2 e = path.at(to);
        const vec2 end{e.x, e.y};
        const vec2 d = end - prev;
        if (d.norm() > 1e-9) add(prev, end, std::atan2(d.y(), d.x()));
        if (cor.empty()) add(prev, prev, s0.heading);
    }

    [[nodiscard]] bool meets_corridor(std::size_t p, const pose2& box, double length, double width, double reach) const noexcept {
        for (const rect& q : corridors_[p]) {
            if (pdm_detail::farther_than(q.pose.x - box.x, q.pose.y - box.y, q.reach + reach)) continue;
            if (boxes_intersect(q.pose, q.length, q.width, box, length, width)) return true;
        }
        return false;
    }

    // IDM unrolling of the proposals [f0, f1) of path p over the steps t0..t1 (PDMGenerator).
    void unroll(std::size_t p, std::size_t f0, std::size_t f1, std::size_t t0, std::size_t t1) {
        const path_buffer& path = paths_[p];
        const std::size_t nf = c_.speed_limit_fractions.size();
        const auto every = static_cast<std::size_t>(c_.leader_update_interval);
        const double sqrt_ab = 2.0 * std::sqrt(c_.idm_accel_max * c_.idm_decel_max);
        for (std::size_t t = t0; t <= t1; ++t) {
            const bool update = t % every == 0 || (t == 1 && !c_.first_step_leader_quirk);
            if (update) {
                // Objects in the corridor at t, with their progress along the path.
                candidates_.clear();
                for (std::size_t i = 0; i < objects_.size(); ++i) {
                    const object& o = objects_[i];
                    const pose2 b = at_index(o, t);
                    if (!meets_corridor(p, b, o.length, o.width, o.reach)) continue;
                    candidates_.push_back({i, path.project({b.x, b.y})});
                }
            }
            for (std::size_t f = f0; f < f1; ++f) {
                const std::size_t k = p * nf + f, at = k * nt_ + t;
                if (!update) {
                    lead_x_[at] = lead_x_[at - 1];
                    lead_v_[at] = lead_v_[at - 1];
                    lead_r_[at] = lead_r_[at - 1];
                } else {
                    const double x = progress_[at - 1];
                    const pose2& rear = poses_[at - 1];
                    const pose2 ego{rear.x + geo_.rear_to_centre * std::cos(rear.heading),
                                    rear.y + geo_.rear_to_centre * std::sin(rear.heading), rear.heading};
                    const sim::rect ego_box = sim::rect::of(ego, geo_.length, geo_.width);
                    double best = std::numeric_limits<double>::infinity();
                    std::ptrdiff_t lead = -1;
                    for (const auto& [i, s] : candidates_) {
                        if (!(s > x)) continue;
                        const object& o = objects_[i];
                        const double d = sim::rect_distance(ego_box, sim::rect::of(at_index(o, t), o.length, o.width));
                        if (d < best) {
                            best = d;
                            lead = static_cast<std::ptrdiff_t>(i);
                        }
                    }
                    if (lead >= 0) {
                        const object& o = objects_[static_cast<std::size_t>(lead)];
                        lead_x_[at] = x + best;
                        lead_v_[at] = o.agent ? o.speed * std::cos(wrap_angle(o.pose.heading - rear.heading)) : 0.0;
                        lead_r_[at] = 0.0;
                    } else {
                        lead_x_[at] = path.length();
                        lead_v_[at] = 0.0;
                        lead_r_[at] = 0.5 * geo_.length;
                    }
                }
                // BatchIDMPolicy.propagate.
                const double x = progress_[at - 1], v = velocity_[at - 1];
                const double vt = diag_.proposals[k].target_velocity;
                const double s_star = c_.idm_min_gap + v * c_.idm_headway + v * (v - lead_v_[at]) / sqrt_ab;
                const double gap = std::max(lead_x_[at] - x - lead_r_[at], c_.idm_min_gap);
                double a = c_.idm_accel_max * (1.0 - std::pow(v / vt, c_.idm_exponent) - (s_star / gap) * (s_star / gap));
                a = std::clamp(a, -c_.idm_decel_max, c_.idm_accel_max);
                accel_[at - 1] = a;
                progress_[at] = x + c_.dt * v;
                velocity_[at] = v + c_.dt * a;
                poses_[at] = path.at(progress_[at]);
            }
        }
    }

    // Proposal k's first proposal_poses steps tracked by the two-stage controller from the ego's state.
    void simulate(std::size_t k, const sim_ego_state& ego) {
        sim_[k * ns_] = ego;
        for (std::size_t t = 0; t + 1 < ns_; ++t) {
            reference_.clear();
            for (std::size_t j = t; j < ns_; ++j) reference_.push_back(poses_[k * nt_ + j]);
            sim_[k * ns_ + t + 1] = controller_.step(sim_[k * ns_ + t], reference_poses{reference_, c_.dt});
        }
    }

    // The ego areas of one box (PDMScorer._calculate_ego_area).
    void ego_area(const lane_map& map, const pose2& centre, unsigned char& multi, unsigned char& offroad, unsigned char& oncoming) {
        const auto corners = box_corners(centre, geo_.length, geo_.width);
        offroad = 0;
        distinct_.clear();
        for (std::size_t q = 0; q < 4; ++q) {
            std::vector<std::size_t>& in = corner_lanes_[q];
            in.clear();
            map.for_each_lane_containing(corners[q], [&](std::size_t i) {
                if (in_radius_[i]) in.push_back(i);
            });
            if (in.empty()) offroad = 1;
            for (std::size_t i : in)
                if (std::find(distinct_.begin(), distinct_.end(), i) == distinct_.end()) distinct_.push_back(i);
        }
        bool all_four = false;
        for (std::size_t i : distinct_) {
            bool every = true;
            for (const auto& in : corner_lanes_) every = every && std::find(in.begin(), in.end(), i) != in.end();
            all_four = all_four || every;
        }
        multi = distinct_.size() > 1 && !all_four ? 1 : 0;
        bool route = false;
        map.for_each_lane_containing({centre.x, centre.y}, [&](std::size_t i) { route = route || (in_radius_[i] && on_route_[i]); });
        oncoming = route ? 0 : 1;
    }

    // PDMScorer's metrics of proposal k (pdm_aggregate_scores combines them).
    void score(std::size_t k, const lane_map& map) {
        pdm_proposal_score& sc = diag_.proposals[k];
        const sim_ego_state* st = &sim_[k * ns_];
        unsigned char* multi = &multi_[k * ns_];
        unsigned char* off = &offroad_[k * ns_];
        unsigned char* onc = &oncoming_[k * ns_];
        for (std::size_t t = 0; t < ns_; ++t) ego_area(map, st[t].centre(geo_.rear_to_centre), multi[t], off[t], onc[t]);
        const double L = geo_.length, W = geo_.width, ego_reach = 0.5 * std::hypot(L, W);
        open_loop_config ol;
        ol.stopped_speed = c_.stopped_speed;
        ol.rear_angle = c_.behind_angle;
        ol.rear_axle_offset = geo_.rear_to_centre / geo_.length;

        // No at-fault collision.
        skip_.assign(objects_.size(), 0);
        for (std::size_t t = 0; t < ns_ && sc.no_collision > 0.0; ++t) {
            const pose2 e = st[t].centre(geo_.rear_to_centre);
            for (std::size_t i = 0; i < objects_.size(); ++i) {
                if (skip_[i]) continue;
                const object& o = objects_[i];
                const pose2 b = at_index(o, t);
                if (pdm_detail::farther_than(b.x - e.x, b.y - e.y, ego_reach + o.reach)) continue;
                if (!boxes_intersect(e, L, W, b, o.length, o.width)) continue;
                const collision_type type = classify_collision(e, L, W, st[t].speed, b, o.length, o.width, o.agent ? o.speed : 0.0, ol);
                const bool at_fault = type == collision_type::active_front || type == collision_type::stopped_track ||
                                      (type == collision_type::active_lateral && (multi[t] || off[t]));
                if (at_fault) {
                    sc.no_collision = std::min(sc.no_collision, o.agent ? 0.0 : c_.static_object_collision_score);
                    if (sc.collision_track < 0) sc.collision_track = o.id;
                    sc.time_to_collision = std::min(sc.time_to_collision, static_cast<double>(t) * c_.dt);
                } else {
                    skip_[i] = 1;
                }
            }
        }

        // Drivable area, driving direction.
        sc.drivable_area = std::any_of(off, off + ns_, [](unsigned char v) { return v != 0; }) ? 0.0 : 1.0;
        for (std::size_t t = 0; t < ns_; ++t) {
            const pose2 a = st[t].centre(geo_.rear_to_centre);
            const pose2 b = st[t > 0 ? t - 1 : 0].centre(geo_.rear_to_centre);
            step_dist_[t] = t > 0 ? std::hypot(a.x - b.x, a.y - b.y) : 0.0;
            onc_row_[t] = onc[t];
        }
        sc.driving_direction = pdm_driving_direction_score(step_dist_, onc_row_, c_);

        // Progress along the centreline.
        const pose2 first = st[0].centre(geo_.rear_to_centre), last = st[ns_ - 1].centre(geo_.rear_to_centre);
        sc.progress_raw = std::max(0.0, centreline_.project({last.x, last.y}) - centreline_.project({first.x, first.y}));

        // TTC.
        skip_.assign(objects_.size(), 0);
        bool hit = false;
        for (std::size_t t = 0; t < ns_ && !hit; ++t) {
            const double v = st[t].speed;
            if (v < c_.ttc_stopped_speed) continue;
            const pose2 e = st[t].centre(geo_.rear_to_centre);
            const double ch = std::cos(e.heading), sh = std::sin(e.heading);
            for (int j = 0; j < c_.ttc_future_count && !hit; ++j) {
                const auto f = static_cast<std::size_t>(j * c_.ttc_future_stride);
                const double dt = static_cast<double>(f) * c_.dt;
                const pose2 pe{e.x + v * dt * ch, e.y + v * dt * sh, e.heading};
                for (std::size_t i = 0; i < objects_.size() && !hit; ++i) {
                    if (skip_[i]) continue;
                    const object& o = objects_[i];
                    const pose2 b = at_index(o, t + f);
                    if (pdm_detail::farther_than(b.x - pe.x, b.y - pe.y, ego_reach + o.reach)) continue;
                    if (!boxes_intersect(pe, L, W, b, o.length, o.width)) continue;
                    const double rel = std::abs(wrap_angle(std::atan2(b.y - st[t].y, b.x - st[t].x) - st[t].heading));
                    if (rel < c_.ahead_angle || ((multi[t] || off[t]) && rel <= c_.behind_angle)) {
                        hit = true;
                        sc.ttc = 0.0;
                        sc.time_to_ttc_infraction = static_cast<double>(t) * c_.dt;
                        sc.ttc_track = o.id;
                    } else {
                        skip_[i] = 1;
                    }
                }
            }
        }

        // Comfort.
        for (std::size_t t = 0; t < ns_; ++t) {
            series_a_[t] = st[t].accel;
            series_h_[t] = st[t].heading;
        }
        sc.comfort = comfort_.evaluate(series_a_, series_h_).all() ? 1.0 : 0.0;
    }

    pdm_closed_config c_;
    std::size_t np_, cap_, nt_, ns_;  // PDM's proposals, with the extra candidates' room, trajectory states, simulated states
    pdm_comfort comfort_;
    two_stage_controller controller_;
    vehicle_geometry geo_{};
    path_buffer centreline_;
    std::vector<path_buffer> paths_;
    std::vector<std::vector<rect>> corridors_;
    std::vector<double> progress_, velocity_, accel_, lead_x_, lead_v_, lead_r_;  // [proposal][trajectory state]
    std::vector<pose2> poses_;                                                   // rear axle, [proposal][trajectory state]
    std::vector<sim_ego_state> sim_;                                             // [proposal][simulated state]
    std::vector<unsigned char> multi_, offroad_, oncoming_;                      // [proposal][simulated state]
    std::vector<pose2> reference_;
    std::vector<double> series_a_, series_h_, step_dist_;
    std::vector<unsigned char> onc_row_;
    std::vector<object> objects_;
    std::vector<std::pair<std::size_t, double>> candidates_;
    std::vector<unsigned char> skip_, in_radius_, on_route_;
    std::vector<std::size_t> on_route_list_;
    std::array<std::vector<std::size_t>, 4> corner_lanes_;
    std::vector<std::size_t> distinct_;
    std::vector<std::int64_t> collided_;  // sorted
    const scene* last_source_ = nullptr;
    std::size_t last_ego_ = 0;
    int last_step_ = 0;
    pdm_closed_diagnostics diag_;
};

}  // namespace hype::sim
