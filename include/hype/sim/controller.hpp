#pragma once
/// \file
/// nuPlan's two-stage controller for closed-loop simulation: an LQR tracker turns the planner's
/// trajectory into an acceleration and a steering-rate command, and a kinematic bicycle with first-order
/// lags on both commands moves the ego by one step (0.1 s).
///
/// Sources (motional/nuplan-devkit): `controller/tracker/lqr.py` (LQRTracker), `controller/tracker/
/// tracker_utils.py` (the velocity and curvature fits), `config/simulation/ego_controller/tracker/
/// lqr_tracker.yaml` (the weights), `controller/motion_model/kinematic_bicycle.py` (KinematicBicycleModel),
/// `config/.../two_stage_controller.yaml`, `common/actor_state/vehicle_parameters.py` (the Pacifica).
///
/// The tracker, as nuPlan's:
/// - Profiles. From the reference poses p_0..p_M (p_k at k dt from now, rear axle) it fits by regularized
///   least squares an initial speed v_0 and accelerations a_0..a_{M-2} with (p_{i+1} - p_i) ~ v_i dt
///   (cos h_i, sin h_i), v_i = v_0 + dt sum_{j<i} a_j, penalizing jerk_penalty sum (a_{j+1} - a_j)^2
///   (nuPlan's "jerk" is the difference of consecutive accelerations, not divided by dt); then an initial
///   curvature kappa_0 and curvature rates r_j with wrap(h_{i+1} - h_i) ~ kappa_i v_i dt,
///   kappa_i = kappa_0 + dt sum_{j<i} r_j, penalizing curvature_rate_penalty sum r_j^2 and
///   initial_curvature_penalty kappa_0^2 (1e-10, nuPlan's INITIAL_CURVATURE_PENALTY). Both are solved from
///   their normal equations in closed form (the Gram matrices have the entries f_j f_k sum_{i >= max(j,k)}
///   w_i; a Cholesky factorization in preallocated storage).
/// - Longitudinal: one step of LQR on v_N = v_0 + N dt a towards the profile's speed at N dt (np.interp:
///   clamped to the profile's last value): a = q N dt (v_ref - v_0) / (q (N dt)^2 + r).
/// - Lateral: the state [e_lat, e_psi, delta], with e_lat' = v e_psi, e_psi' = v (delta / L - kappa),
///   delta' = u (small-angle linearization, as nuPlan), discretized by forward Euler at dt with the speeds
///   v_k = v_0 + k dt a of the longitudinal command and the fitted curvature at k dt, k = 0..N-1. As in
///   nuPlan the steering rate u is held over the N steps and only the state after N steps is weighted
///   (`_solve_one_step_lqr`: x_N = A x_0 + B u + g, u = -(B^T Q B + r)^-1 B^T Q (A x_0 + g), with the
///   angle components of A x_0 + g wrapped): the batch least squares of nuPlan, not a Riccati recursion.
/// - Stopping: when the reference speed and the ego's speed are both <= stopping_velocity, a P controller
///   a = -k (v - v_ref) and steering rate 0 (nuPlan's `_stopping_controller`).
///
/// Deviations from nuPlan, each documented where it is made:
/// - the errors e_lat, e_psi are measured, by default, at the point of the reference path nearest to the
///   ego's rear axle (`tracker_config::errors_at_nearest_point`); nuPlan measures them against the
///   reference state at the current time (the first pose here; `errors_at_nearest_point = false`). The
///   formula is nuPlan's in both cases: e_lat = -dx sin h + dy cos h, e_psi = wrap(psi - h).
/// - the poses are fitted at their own dt, and the profiles are read at multiples of the tracker's
///   discretization time by linear interpolation; nuPlan first resamples the trajectory at 0.1 s. With
///   dt = 0.1 s the two agree.
/// - the bicycle never reverses: the speed is clipped at 0 (nuPlan integrates the speed unclipped).
///
/// The bicycle (nuPlan's KinematicBicycleModel.propagate_state): per step of dt, first the lags
///   accel' = accel + dt / (dt + tau_acc) (a_cmd - accel),
///   delta_target = delta + u dt,  delta' = delta + dt / (dt + tau_steer) (delta_target - delta),
/// (a backward-Euler first-order lag: after k steps of a constant a_cmd from 0, accel = a_cmd (1 -
/// (tau / (tau + dt))^k); a forward-Euler lag, factor dt / tau, would be unstable for tau_steer = 0.05 s
/// < dt), then forward Euler from the current pose and speed: x += v cos(psi) dt, y += v sin(psi) dt,
/// psi += v tan(delta) / L dt with the steering angle *before* the update, v += accel' dt; the new steering
/// angle is clipped to |delta'| <= max_steer.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "hype/core/eigen.hpp"
#include "hype/core/error.hpp"
#include "hype/core/types.hpp"

namespace hype {

/// nuPlan's ego, a Chrysler Pacifica (nuplan/common/actor_state/vehicle_parameters.py,
/// get_pacifica_parameters): wheelbase, m.
inline constexpr double pacifica_wheelbase = 3.089;
/// The Pacifica's rear axle to box center distance, m (the rear axle lies behind the center).
inline constexpr double pacifica_rear_axle_to_center = 1.461;
/// The Pacifica's box length, m.
inline constexpr double pacifica_length = 5.176;
/// The Pacifica's box width, m.
inline constexpr double pacifica_width = 2.297;

/// The geometry the controller needs: wheelbase, where the rear axle lies, and the box.
struct vehicle_geometry {
    double wheelbase = pacifica_wheelbase;               ///< L, m
    double rear_to_center = pacifica_rear_axle_to_center; ///< rear axle to box center along the axis, m
    double length = pacifica_length;                     ///< box length, m
    double width = pacifica_width;                       ///< box width, m

    /// nuPlan's Pacifica (the defaults).
    [[nodiscard]] static vehicle_geometry pacifica() noexcept { return {}; }

    /// The Pacifica scaled to a box of `length` x `width` (hype's egos are recorded NGSIM vehicles with
    /// their own boxes): wheelbase = 3.089 / 5.176 length, rear_to_center = 1.461 / 5.176 length (the
    /// Pacifica's proportions along the axis; the width does not change them). Throws
    /// hype::invalid_argument unless both are positive and finite.
    [[nodiscard]] static vehicle_geometry scaled_for_box(double length, double width) {
        require_positive(length, "vehicle_geometry::scaled_for_box: length");
        require_positive(width, "vehicle_geometry::scaled_for_box: width");
        vehicle_geometry g;
        g.wheelbase = pacifica_wheelbase / pacifica_length * length;
        g.rear_to_center = pacifica_rear_axle_to_center / pacifica_length * length;
        g.length = length;
        g.width = width;
        return g;
    }

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        require_positive(wheelbase, "vehicle_geometry.wheelbase");
        require_finite(rear_to_center, "vehicle_geometry.rear_to_center");
        require_positive(length, "vehicle_geometry.length");
        require_positive(width, "vehicle_geometry.width");
    }
};

/// The ego state of the simulation, at the rear axle (nuPlan's reference point).
struct sim_ego_state {
    double x = 0.0;        ///< m, rear axle
    double y = 0.0;        ///< m, rear axle
    double heading = 0.0;  ///< rad, body heading
    double speed = 0.0;    ///< m/s, rear-axle speed along the body, never negative
    double accel = 0.0;    ///< m/s^2, the lagged acceleration (state of the first-order lag)
    double steer = 0.0;    ///< rad, front-wheel steering angle (state of the steering lag)

    /// The rear-axle pose.
    [[nodiscard]] pose2 rear_axle() const noexcept { return {x, y, heading}; }

    /// The box center, `rear_to_center` ahead of the rear axle along the heading.
    [[nodiscard]] pose2 center(double rear_to_center) const noexcept {
        return {x + rear_to_center * std::cos(heading), y + rear_to_center * std::sin(heading), heading};
    }

    /// The state at the box center as hype's ego_state (speed, acceleration and steering copied: the
    /// planner applies the rear-axle model at the center, docs/architecture.md).
    [[nodiscard]] ego_state to_ego_state(double rear_to_center) const noexcept {
        const pose2 c = center(rear_to_center);
        return {c.x, c.y, c.heading, speed, accel, steer};
    }

    /// The state whose box center is `center` (the inverse of `center`).
    [[nodiscard]] static sim_ego_state from_center(const pose2& center, double speed, double accel, double steer,
                                                   double rear_to_center) noexcept {
        return {center.x - rear_to_center * std::cos(center.heading),
                center.y - rear_to_center * std::sin(center.heading),
                center.heading,
                speed,
                accel,
                steer};
    }

    /// The state of a box-center ego_state (the inverse of `to_ego_state`).
    [[nodiscard]] static sim_ego_state from_ego_state(const ego_state& s, double rear_to_center) noexcept {
        return from_center(s.pose(), s.speed, s.accel, s.steer, rear_to_center);
    }

    /// True when every field is finite.
    [[nodiscard]] bool is_finite() const noexcept {
        return std::isfinite(x) && std::isfinite(y) && std::isfinite(heading) && std::isfinite(speed) &&
               std::isfinite(accel) && std::isfinite(steer);
    }
    friend bool operator==(const sim_ego_state&, const sim_ego_state&) = default;
};

/// Throws hype::invalid_argument if a field of `s` is NaN or infinite, or its speed is negative.
inline void validate(const sim_ego_state& s, const char* what = "sim_ego_state") {
    if (!s.is_finite()) throw invalid_argument(std::string(what) + " has a NaN or infinite field");
    if (s.speed < 0.0) throw invalid_argument(std::string(what) + " has a negative speed");
}

/// The reference the tracker follows: rear-axle poses, `poses[k]` at time k dt from now (poses[0] is
/// the reference now), at least 2 of them. The span is not copied: it must outlive the call.
struct reference_poses {
    std::span<const pose2> poses;  ///< rear-axle poses at 0, dt, 2 dt, ... from now
    double dt = 0.1;               ///< s, their spacing, > 0

    /// Throws hype::invalid_argument: fewer than 2 poses, a NaN or infinite pose, dt not positive.
    void validate(const char* what = "reference_poses") const {
        if (poses.size() < 2)
            throw invalid_argument(std::string(what) + ": need at least 2 poses, got " + std::to_string(poses.size()));
        if (!(std::isfinite(dt) && dt > 0.0))
            throw invalid_argument(std::string(what) + ": dt must be positive and finite, got " + std::to_string(dt));
        for (const pose2& p : poses)
            if (!p.is_finite()) throw invalid_argument(std::string(what) + ": a pose is NaN or infinite");
    }
};

/// The LQR tracker's constants; the defaults are nuPlan's (lqr_tracker.yaml; the Pacifica's wheelbase).
struct tracker_config {
    double q_longitudinal = 10.0;     ///< weight of the speed error after the horizon (q_longitudinal [10.0])
    double r_longitudinal = 1.0;      ///< weight of the acceleration (r_longitudinal [1.0])
    double q_lateral_error = 1.0;     ///< weight of the lateral error, 1/m^2 (q_lateral[0] = 1.0)
    double q_heading_error = 10.0;    ///< weight of the heading error, 1/rad^2 (q_lateral[1] = 10.0)
    double q_steering_angle = 0.0;    ///< weight of the steering angle (q_lateral[2] = 0.0)
    double r_lateral = 1.0;           ///< weight of the steering rate (r_lateral [1.0])
    double discretization_time = 0.1; ///< s, step of the linearized models (discretization_time 0.1)
    int tracking_horizon = 10;        ///< N, steps of the one-step LQR problems (tracking_horizon 10, 1 s)
    double jerk_penalty = 1e-4;       ///< speed fit: weight of squared acceleration differences (1e-4)
    double curvature_rate_penalty = 1e-2;     ///< curvature fit: weight of squared curvature rates (1e-2)
    double initial_curvature_penalty = 1e-10; ///< curvature fit: weight of kappa_0^2 (tracker_utils.py)
    double stopping_proportional_gain = 0.5;  ///< k of the stopping P controller, 1/s (0.5)
    double stopping_velocity = 0.2;   ///< m/s, stop when reference and ego speed are both <= this (0.2)
    double wheelbase = pacifica_wheelbase;    ///< L, m, of the lateral model
    /// true (hype): errors at the reference path's point nearest to the rear axle; false (nuPlan):
    /// against the reference now, poses[0].
    bool errors_at_nearest_point = true;

    /// Throws hype::invalid_argument naming the first bad field (nuPlan's asserts: q >= 0, r > 0,
    /// dt > 0, horizon > 1, penalties > 0, gain and stopping velocity > 0).
    void validate() const {
        require_non_negative(q_longitudinal, "tracker.q_longitudinal");
        require_positive(r_longitudinal, "tracker.r_longitudinal");
        require_non_negative(q_lateral_error, "tracker.q_lateral_error");
        require_non_negative(q_heading_error, "tracker.q_heading_error");
        require_non_negative(q_steering_angle, "tracker.q_steering_angle");
        require_positive(r_lateral, "tracker.r_lateral");
        require_positive(discretization_time, "tracker.discretization_time");
        require(tracking_horizon > 1 && tracking_horizon <= 1000,
                "tracker.tracking_horizon must be in [2, 1000] (nuPlan: > 1)");
        require_positive(jerk_penalty, "tracker.jerk_penalty");
        require_positive(curvature_rate_penalty, "tracker.curvature_rate_penalty");
        require_positive(initial_curvature_penalty, "tracker.initial_curvature_penalty");
        require_positive(stopping_proportional_gain, "tracker.stopping_proportional_gain");
        require_positive(stopping_velocity, "tracker.stopping_velocity");
        require_positive(wheelbase, "tracker.wheelbase");
    }
};

/// The lagged bicycle's constants; the defaults are nuPlan's (two_stage_controller.yaml and
/// KinematicBicycleModel's defaults; the Pacifica's wheelbase; the simulation step 0.1 s).
struct bicycle_lag_config {
    double tau_acc = 0.2;                     ///< s, time constant of the acceleration lag (0.2)
    double tau_steer = 0.05;                  ///< s, time constant of the steering-angle lag (0.05)
    double max_steer = std::numbers::pi / 3;  ///< rad, |steering angle| limit (pi / 3)
    double wheelbase = pacifica_wheelbase;    ///< L, m
    double dt = 0.1;                          ///< s, the step of two_stage_controller::step

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        require_positive(tau_acc, "bicycle_lag.tau_acc");
        require_positive(tau_steer, "bicycle_lag.tau_steer");
        require(max_steer > 0.0 && max_steer < std::numbers::pi / 2,
                "bicycle_lag.max_steer must be in (0, pi/2) rad");
        require_positive(wheelbase, "bicycle_lag.wheelbase");
        require_positive(dt, "bicycle_lag.dt");
    }
};

/// The tracker and the bicycle together (nuPlan's TwoStageController).
struct two_stage_controller_config {
    tracker_config tracker;      ///< the LQR tracker
    bicycle_lag_config bicycle;  ///< the lagged bicycle

    /// nuPlan's configuration with the wheelbase of `g` in both stages.
    [[nodiscard]] static two_stage_controller_config for_vehicle(const vehicle_geometry& g) {
        g.validate();
        two_stage_controller_config c;
        c.tracker.wheelbase = g.wheelbase;
        c.bicycle.wheelbase = g.wheelbase;
        return c;
    }

    /// Validates both stages (their wheelbases may differ: a mismatched model, on purpose).
    void validate() const {
        tracker.validate();
        bicycle.validate();
    }
};

/// The tracker's output: nuPlan's ideal dynamic state (acceleration and steering rate).
struct tracker_command {
    double accel = 0.0;       ///< m/s^2
    double steer_rate = 0.0;  ///< rad/s
    friend bool operator==(const tracker_command&, const tracker_command&) = default;
};

/// The ego's errors with respect to the reference (rear axle).
struct tracking_errors {
    double lateral = 0.0;  ///< m, positive when the ego is left of the reference
    double heading = 0.0;  ///< rad, wrap(ego heading - reference heading)
};

/// What the last `lqr_tracker::command` computed, for diagnosis and tests.
struct tracker_diagnostics {
    double reference_velocity = 0.0;  ///< m/s, the fitted speed at N dt from now
    tracking_errors errors;           ///< the initial lateral state's errors
    bool stopping = false;            ///< whether the stopping P controller answered
};

namespace controller_detail {

/// Factors H = L L^T in place (H: n x n row-major, symmetric positive definite; only its lower triangle
/// is read, and it is overwritten by L). False if H is not positive definite.
inline bool cholesky_factor_in_place(double* h, std::size_t n) noexcept {
    for (std::size_t j = 0; j < n; ++j) {
        double d = h[j * n + j];
        for (std::size_t k = 0; k < j; ++k) d -= h[j * n + k] * h[j * n + k];
        if (!(d > 0.0)) return false;
        d = std::sqrt(d);
        h[j * n + j] = d;
        for (std::size_t i = j + 1; i < n; ++i) {
            double s = h[i * n + j];
            for (std::size_t k = 0; k < j; ++k) s -= h[i * n + k] * h[j * n + k];
            h[i * n + j] = s / d;
        }
    }
    return true;
}

/// Solves L L^T x = b in place for the factor `l` of cholesky_factor_in_place (b becomes x).
inline void cholesky_substitute(const double* l, double* b, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; ++i) {
        double s = b[i];
        for (std::size_t k = 0; k < i; ++k) s -= l[i * n + k] * b[k];
        b[i] = s / l[i * n + i];
    }
    for (std::size_t i = n; i-- > 0;) {
        double s = b[i];
        for (std::size_t k = i + 1; k < n; ++k) s -= l[k * n + i] * b[k];
        b[i] = s / l[i * n + i];
    }
}

/// Solves H x = b in place (H: n x n row-major, symmetric positive definite; only its lower triangle is
/// read, and it is overwritten by its Cholesky factor; b becomes x). False if H is not positive definite.
inline bool cholesky_solve_in_place(double* h, double* b, std::size_t n) noexcept {
    if (!cholesky_factor_in_place(h, n)) return false;
    cholesky_substitute(h, b, n);
    return true;
}

/// np.interp of a profile sampled at 0, dt, 2 dt, ...: linear inside, clamped outside.
[[nodiscard]] inline double interp_profile(std::span<const double> v, double dt, double t) noexcept {
    const double u = t / dt;
    if (!(u > 0.0)) return v.front();
    const std::size_t last = v.size() - 1;
    if (u >= static_cast<double>(last)) return v[last];
    const auto i = static_cast<std::size_t>(u);
    const double w = u - static_cast<double>(i);
    return v[i] + w * (v[i + 1] - v[i]);
}

}  // namespace controller_detail

/// nuPlan's LQR tracker (see the file comment): from the ego's state and a reference trajectory, the
/// acceleration and steering-rate command. Holds preallocated storage for the profile fits: `command`
/// allocates nothing for references of up to `pose_capacity` poses (a longer one grows it once).
class lqr_tracker {
public:
    /// nuPlan's tracker with the Pacifica.
    lqr_tracker() : lqr_tracker(tracker_config{}) {}

    /// Validates `c` (hype::invalid_argument) and reserves storage for references of `pose_capacity` poses.
    explicit lqr_tracker(const tracker_config& c, std::size_t pose_capacity = 81) : c_(c) {
        c_.validate();
        reserve(std::max<std::size_t>(pose_capacity, 2));
    }

    /// The constants.
    [[nodiscard]] const tracker_config& config() const noexcept { return c_; }

    /// The command for `s` following `ref`. Throws hype::invalid_argument for a bad state (NaN, negative
    /// speed) or reference (fewer than 2 poses, NaN, dt <= 0).
    [[nodiscard]] tracker_command command(const sim_ego_state& s, const reference_poses& ref) {
        validate(s, "lqr_tracker::command: state");
        ref.validate("lqr_tracker::command: reference");
        fit_profiles(ref);
        const double dt = c_.discretization_time;
        const int n_steps = c_.tracking_horizon;
        const double horizon_t = static_cast<double>(n_steps) * dt;
        const std::span<const double> vel(vel_.data(), m_), kap(kappa_.data(), m_);
        const double v_ref = controller_detail::interp_profile(vel, ref.dt, horizon_t);
        const tracking_errors e = errors(s, ref);
        last_ = {v_ref, e, false};
        const double v0 = s.speed;
        if (v_ref <= c_.stopping_velocity && v0 <= c_.stopping_velocity) {
            last_.stopping = true;
            return {-c_.stopping_proportional_gain * (v0 - v_ref), 0.0};
        }
        // Longitudinal: x_N = v_0 + (N dt) a, one-step LQR towards v_ref.
        const double b_lon = horizon_t;
        const double accel =
            -(b_lon * c_.q_longitudinal * (v0 - v_ref)) / (b_lon * c_.q_longitudinal * b_lon + c_.r_longitudinal);
        // Lateral: x_N = A x_0 + B u + g over the N steps, u held constant.
        Eigen::Matrix3d a_tot = Eigen::Matrix3d::Identity();
        Eigen::Vector3d b_tot = Eigen::Vector3d::Zero();
        Eigen::Vector3d g_tot = Eigen::Vector3d::Zero();
        const Eigen::Vector3d b_in(0.0, 0.0, dt);
        for (int k = 0; k < n_steps; ++k) {
            const double v = v0 + static_cast<double>(k) * dt * accel;
            const double kappa = controller_detail::interp_profile(kap, ref.dt, static_cast<double>(k) * dt);
            Eigen::Matrix3d a_k = Eigen::Matrix3d::Identity();
            a_k(0, 1) = v * dt;
            a_k(1, 2) = v * dt / c_.wheelbase;
            Eigen::Vector3d g_k = Eigen::Vector3d::Zero();
            g_k(1) = -v * kappa * dt;
            a_tot = (a_k * a_tot).eval();
            b_tot = (a_k * b_tot + b_in).eval();
            g_tot = (a_k * g_tot + g_k).eval();
        }
        const Eigen::Vector3d x0(e.lateral, e.heading, s.steer);
        Eigen::Vector3d err = a_tot * x0 + g_tot;
        err(1) = wrap_angle(err(1));
        err(2) = wrap_angle(err(2));
        const Eigen::Vector3d q(c_.q_lateral_error, c_.q_heading_error, c_.q_steering_angle);
        const Eigen::Vector3d qb = q.cwiseProduct(b_tot);
        const double steer_rate = -qb.dot(err) / (qb.dot(b_tot) + c_.r_lateral);
        return {accel, steer_rate};
    }

    /// The lateral and heading errors of `s` with respect to `ref` (see errors_at_nearest_point): nuPlan's
    /// e_lat = -dx sin h + dy cos h, e_psi = wrap(psi - h), with (dx, dy) from the reference point to the
    /// rear axle and h the reference heading there. At the nearest point the heading is interpolated
    /// between the segment's two poses; segments shorter than 1e-9 m are skipped (all of them: poses[0]).
    [[nodiscard]] tracking_errors errors(const sim_ego_state& s, const reference_poses& ref) const {
        validate(s, "lqr_tracker::errors: state");
        ref.validate("lqr_tracker::errors: reference");
        pose2 at = ref.poses.front();
        if (c_.errors_at_nearest_point) {
            double best = (s.x - at.x) * (s.x - at.x) + (s.y - at.y) * (s.y - at.y);
            for (std::size_t i = 0; i + 1 < ref.poses.size(); ++i) {
                const pose2& p = ref.poses[i];
                const pose2& q = ref.poses[i + 1];
                const double ex = q.x - p.x, ey = q.y - p.y;
                const double len2 = ex * ex + ey * ey;
                if (len2 < 1e-18) continue;
                const double u = std::clamp(((s.x - p.x) * ex + (s.y - p.y) * ey) / len2, 0.0, 1.0);
                const double px = p.x + u * ex, py = p.y + u * ey;
                const double d2 = (s.x - px) * (s.x - px) + (s.y - py) * (s.y - py);
                if (d2 < best) {
                    best = d2;
                    at = {px, py, p.heading + u * wrap_angle(q.heading - p.heading)};
                }
            }
        }
        const double dx = s.x - at.x, dy = s.y - at.y;
        return {-dx * std::sin(at.heading) + dy * std::cos(at.heading), wrap_angle(s.heading - at.heading)};
    }

    /// What the last `command` computed.
    [[nodiscard]] const tracker_diagnostics& last() const noexcept { return last_; }

    /// The speed profile of the last fit: v_i at i dt of the reference, one per displacement.
    [[nodiscard]] std::span<const double> velocity_profile() const noexcept { return {vel_.data(), m_}; }

    /// The curvature profile of the last fit: kappa_i at i dt of the reference, 1/m.
    [[nodiscard]] std::span<const double> curvature_profile() const noexcept { return {kappa_.data(), m_}; }

private:
    // The Cholesky factor of the speed fit's normal matrix for m displacements at spacing dt (see
    // fit_profiles): (A^T A)_jk = f_j f_k (m - max(j, k)) plus the jerk penalty. Kept per m up to
    // max_cached_speed_factor (the factors of a longer reference are recomputed each call, in h_).
    static constexpr std::size_t max_cached_speed_factor = 128;
    const double* speed_factor(std::size_t m, double dt) {
        if (dt != speed_factor_dt_) {
            for (std::vector<double>& f : speed_factors_) f.clear();
            speed_factor_dt_ = dt;
        }
        const bool cached = m <= max_cached_speed_factor;
        if (cached && speed_factors_.size() > m && !speed_factors_[m].empty()) return speed_factors_[m].data();
        std::vector<double>& h = cached ? factor_slot(m) : h_;
        h.assign(m * m, 0.0);
        const auto f = [dt](std::size_t j) { return j == 0 ? dt : dt * dt; };
        for (std::size_t j = 0; j < m; ++j)
            for (std::size_t k = 0; k <= j; ++k) h[j * m + k] = f(j) * f(k) * static_cast<double>(m - j);
        // Jerk: jerk_penalty (a_{r+1} - a_r)^2 on the variables r + 1, r + 2.
        for (std::size_t r = 0; r + 2 < m; ++r) {
            const std::size_t p = r + 1, q = r + 2;
            h[p * m + p] += c_.jerk_penalty;
            h[q * m + q] += c_.jerk_penalty;
            h[q * m + p] -= c_.jerk_penalty;
        }
        if (!controller_detail::cholesky_factor_in_place(h.data(), m)) {
            h.clear();
            throw invalid_argument("lqr_tracker: the speed fit of the reference is singular");
        }
        return h.data();
    }
    std::vector<double>& factor_slot(std::size_t m) {
        if (speed_factors_.size() <= m) speed_factors_.resize(m + 1);
        return speed_factors_[m];
    }

    void reserve(std::size_t poses) {
        const std::size_t m = poses - 1;
        h_.reserve(m * m);
        b_.reserve(m);
        w_.reserve(m);
        vel_.reserve(m);
        kappa_.reserve(m);
    }

    // nuPlan's get_velocity_curvature_profiles_with_derivatives_from_poses at the poses' dt.
    void fit_profiles(const reference_poses& ref) {
        const std::size_t m = ref.poses.size() - 1;  // displacements
        h_.resize(m * m);
        b_.resize(m);
        w_.resize(m);
        vel_.resize(m);
        kappa_.resize(m);
        m_ = m;
        const double dt = ref.dt;
        const auto f = [dt](std::size_t j) { return j == 0 ? dt : dt * dt; };
        // Speed: columns [v_0, a_0..a_{m-2}]; column j is f_j (cos h_i, sin h_i) on displacements i >= j, so
        // (A^T A)_jk = f_j f_k (m - max(j, k)) and (A^T y)_j = f_j sum_{i >= j} (cos h_i dx_i + sin h_i dy_i).
        double suffix = 0.0;
        for (std::size_t i = m; i-- > 0;) {
            const pose2& p = ref.poses[i];
            const pose2& q = ref.poses[i + 1];
            suffix += std::cos(p.heading) * (q.x - p.x) + std::sin(p.heading) * (q.y - p.y);
            b_[i] = f(i) * suffix;
        }
        // The speed fit's matrix depends on m, dt and the jerk penalty only, not on the poses: its factor
        // is computed once per m (for this dt) and kept, so a reference of m + 1 poses costs two
        // substitutions, O(m^2), after the first.
        controller_detail::cholesky_substitute(speed_factor(m, dt), b_.data(), m);
        vel_[0] = b_[0];
        for (std::size_t i = 1; i < m; ++i) vel_[i] = vel_[i - 1] + dt * b_[i];
        // Curvature: columns [kappa_0, r_0..r_{m-2}]; column j is f_j v_i on displacements i >= j, so
        // (A^T A)_jk = f_j f_k sum_{i >= max(j,k)} v_i^2, (A^T y)_j = f_j sum_{i >= j} v_i wrap(dh_i).
        double suffix_vv = 0.0, suffix_vh = 0.0;
        for (std::size_t i = m; i-- > 0;) {
            const double dh = wrap_angle(ref.poses[i + 1].heading - ref.poses[i].heading);
            suffix_vv += vel_[i] * vel_[i];
            suffix_vh += vel_[i] * dh;
            w_[i] = suffix_vv;
            b_[i] = f(i) * suffix_vh;
        }
        for (std::size_t j = 0; j < m; ++j)
            for (std::size_t k = 0; k <= j; ++k) h_[j * m + k] = f(j) * f(k) * w_[j];
        h_[0] += c_.initial_curvature_penalty;
        for (std::size_t j = 1; j < m; ++j) h_[j * m + j] += c_.curvature_rate_penalty;
        if (!controller_detail::cholesky_solve_in_place(h_.data(), b_.data(), m))
            throw invalid_argument("lqr_tracker: the curvature fit of the reference is singular");
        kappa_[0] = b_[0];
        for (std::size_t i = 1; i < m; ++i) kappa_[i] = kappa_[i - 1] + dt * b_[i];
    }

    tracker_config c_;
    std::vector<double> h_, b_, w_, vel_, kappa_;
    std::vector<std::vector<double>> speed_factors_;  // [m]: the speed fit's factor (empty: not yet)
    double speed_factor_dt_ = 0.0;                    // the dt of speed_factors_
    std::size_t m_ = 0;
    tracker_diagnostics last_;
};

/// nuPlan's KinematicBicycleModel: rear-axle kinematic bicycle with first-order lags on the acceleration
/// and the steering angle, integrated by forward Euler (see the file comment for the exact update).
class lagged_bicycle {
public:
    /// nuPlan's model with the Pacifica.
    lagged_bicycle() : lagged_bicycle(bicycle_lag_config{}) {}

    /// Validates `c` (hype::invalid_argument).
    explicit lagged_bicycle(const bicycle_lag_config& c) : c_(c) { c_.validate(); }

    /// The constants.
    [[nodiscard]] const bicycle_lag_config& config() const noexcept { return c_; }

    /// The state after `dt` under command `u` (nuPlan's propagate_state; the speed is clipped at 0, so
    /// the vehicle stops instead of reversing, and the acceleration lag keeps its value). Throws
    /// hype::invalid_argument for a bad state, a NaN command or dt <= 0.
    [[nodiscard]] sim_ego_state step(const sim_ego_state& s, const tracker_command& u, double dt) const {
        validate(s, "lagged_bicycle::step: state");
        require_finite(u.accel, "lagged_bicycle::step: command accel");
        require_finite(u.steer_rate, "lagged_bicycle::step: command steer_rate");
        require_positive(dt, "lagged_bicycle::step: dt");
        const double accel = s.accel + dt / (dt + c_.tau_acc) * (u.accel - s.accel);
        const double target = s.steer + u.steer_rate * dt;
        const double steer = s.steer + dt / (dt + c_.tau_steer) * (target - s.steer);
        sim_ego_state n;
        n.x = s.x + s.speed * std::cos(s.heading) * dt;
        n.y = s.y + s.speed * std::sin(s.heading) * dt;
        n.heading = wrap_angle(s.heading + s.speed * std::tan(s.steer) / c_.wheelbase * dt);
        n.speed = std::max(0.0, s.speed + accel * dt);
        n.accel = accel;
        n.steer = std::clamp(steer, -c_.max_steer, c_.max_steer);
        return n;
    }

private:
    bicycle_lag_config c_;
};

/// nuPlan's TwoStageController: the LQR tracker's command applied by the lagged bicycle over one step of
/// `bicycle.dt`.
class two_stage_controller {
public:
    /// nuPlan's controller with the Pacifica.
    two_stage_controller() : two_stage_controller(two_stage_controller_config{}) {}

    /// Validates `c` (hype::invalid_argument).
    explicit two_stage_controller(const two_stage_controller_config& c)
        : c_((c.validate(), c)), tracker_(c.tracker), bicycle_(c.bicycle) {}

    /// The constants.
    [[nodiscard]] const two_stage_controller_config& config() const noexcept { return c_; }

    /// The state after one step from `s` following `reference` (hype::invalid_argument as
    /// lqr_tracker::command).
    [[nodiscard]] sim_ego_state step(const sim_ego_state& s, const reference_poses& reference) {
        last_command_ = tracker_.command(s, reference);
        return bicycle_.step(s, last_command_, c_.bicycle.dt);
    }

    /// The command of the last step.
    [[nodiscard]] const tracker_command& last_command() const noexcept { return last_command_; }

    /// The tracker (its diagnostics and profiles).
    [[nodiscard]] const lqr_tracker& tracker() const noexcept { return tracker_; }

    /// The bicycle.
    [[nodiscard]] const lagged_bicycle& bicycle() const noexcept { return bicycle_; }

private:
    two_stage_controller_config c_;
    lqr_tracker tracker_;
    lagged_bicycle bicycle_;
    tracker_command last_command_;
};

}  // namespace hype
