#pragma once
/// \file
/// The kinematic bicycle model used by HYPE to propagate tree nodes and rollouts, its actuation
/// limits, and the inverse that recovers the controls of a sampled trajectory.
///
/// Model. The reference point sits `rear_to_reference` (l_r) meters ahead of the rear axle on the
/// vehicle's axis (l_r = 0: the rear axle, the classic model). With steering angle delta the slip
/// angle is beta = atan(l_r tan(delta) / L) and the reference point moves on a circle of curvature
/// kappa = tan(delta) cos(beta) / L, in the direction heading + beta; the body heading turns by kappa
/// per meter travelled. For l_r = 0 the radius is L / tan(delta).
///
/// Exactness. For controls held constant over a step the path is exactly a circular arc (or a
/// segment), and the distance travelled follows from the constant acceleration, so `step` is the
/// closed-form solution, not a numerical integration: x1 = x0 + chord cos(phi), y1 = y0 + chord sin(phi),
/// with chord = d sin(k d / 2) / (k d / 2) and phi = heading + beta + k d / 2. The speed saturates at 0
/// (no reversing) and at `max_speed` within the step, exactly.
///
/// Limits. `constrain` clips a requested control: acceleration to [accel_min, accel_max] and to
/// |a - a_prev| <= max_jerk dt; steering to |delta| <= max_steer and |delta - delta_prev| <= max_steer_rate dt,
/// where a_prev, delta_prev are the controls stored in the state. `step` applies `constrain` first,
/// so the state always records the control that was really applied.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "hype/core/concepts.hpp"
#include "hype/core/error.hpp"
#include "hype/core/math.hpp"
#include "hype/core/types.hpp"

namespace hype {

/// Geometry and limits of the kinematic bicycle.
struct kinematic_bicycle_config {
    double wheelbase = 2.7;          ///< L, m
    double rear_to_reference = 0.0;  ///< l_r in [0, L]: reference point ahead of the rear axle, m
    double accel_min = -6.0;         ///< m/s^2 (braking)
    double accel_max = 3.0;          ///< m/s^2
    double max_steer = 0.6;          ///< rad
    double max_steer_rate = 1.0;     ///< rad/s
    double max_jerk = 6.0;           ///< m/s^3
    double max_speed = 50.0;         ///< m/s

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        require_positive(wheelbase, "kinematic_bicycle.wheelbase");
        require_non_negative(rear_to_reference, "kinematic_bicycle.rear_to_reference");
        require(rear_to_reference <= wheelbase,
                "kinematic_bicycle.rear_to_reference must not exceed the wheelbase");
        require_finite(accel_min, "kinematic_bicycle.accel_min");
        require_finite(accel_max, "kinematic_bicycle.accel_max");
        require(accel_min <= 0.0 && accel_max >= 0.0,
                "kinematic_bicycle: need accel_min <= 0 <= accel_max");
        require(max_steer > 0.0 && max_steer < 1.5,
                "kinematic_bicycle.max_steer must be in (0, 1.5) rad");
        require_positive(max_steer_rate, "kinematic_bicycle.max_steer_rate");
        require_positive(max_jerk, "kinematic_bicycle.max_jerk");
        require_positive(max_speed, "kinematic_bicycle.max_speed");
    }
};

class kinematic_bicycle {
public:
    using state_type = ego_state;
    using action_type = control;

    using config_type = kinematic_bicycle_config;

    kinematic_bicycle() : kinematic_bicycle(kinematic_bicycle_config{}) {}
    explicit kinematic_bicycle(const kinematic_bicycle_config& p) : p_(p) {
        p_.validate();
    }

    [[nodiscard]] const kinematic_bicycle_config& config() const noexcept { return p_; }

    /// The control actually applied when `requested` is asked for in state `s` over `dt`.
    [[nodiscard]] control constrain(const ego_state& s, const control& requested, double dt) const noexcept {
        const double jerk_step = p_.max_jerk * dt;
        const double rate_step = p_.max_steer_rate * dt;
        double a = std::clamp(requested.accel, s.accel - jerk_step, s.accel + jerk_step);
        a = std::clamp(a, p_.accel_min, p_.accel_max);
        double d = std::clamp(requested.steer, s.steer - rate_step, s.steer + rate_step);
        d = std::clamp(d, -p_.max_steer, p_.max_steer);
        return {a, d};
    }

    /// Advances `s` by `dt` holding `requested` (after `constrain`) constant: the exact solution.
    [[nodiscard]] ego_state step(const ego_state& s, const control& requested, double dt) const noexcept {
        const control u = constrain(s, requested, dt);
        return integrate(s, u, dt);
    }

    /// The exact constant-control solution without applying the limits (except speed saturation).
    [[nodiscard]] ego_state integrate(const ego_state& s, const control& u, double dt) const noexcept {
        const double a = u.accel;
        const double v0 = s.speed;
        double v1 = v0 + a * dt;
        double dist;
        if (v1 < 0.0) {  // stops inside the step (a < 0 here)
            dist = (a < 0.0) ? v0 * v0 / (-2.0 * a) : 0.0;
            v1 = 0.0;
        } else if (v1 > p_.max_speed) {  // a > 0 here
            if (v0 < p_.max_speed) {       // reaches the limit inside the step, then holds it
                const double th = (p_.max_speed - v0) / a;
                dist = v0 * th + 0.5 * a * th * th + p_.max_speed * (dt - th);
                v1 = p_.max_speed;
            } else {  // already at or above the limit: no further acceleration
                dist = v0 * dt;
                v1 = v0;
            }
        } else {
            dist = (v0 + 0.5 * a * dt) * dt;
        }
        const double tan_d = std::tan(u.steer);
        double beta = 0.0;
        double kappa;
        if (p_.rear_to_reference > 0.0) {
            beta = std::atan(p_.rear_to_reference * tan_d / p_.wheelbase);
            kappa = tan_d * std::cos(beta) / p_.wheelbase;
        } else {
            kappa = tan_d / p_.wheelbase;
        }
        const double dtheta = kappa * dist;
        const double half = 0.5 * dtheta;
        const double chord = dist * sinc(half);
        const double phi = s.heading + beta + half;
        double sin_phi, cos_phi;
        sin_cos(phi, sin_phi, cos_phi);
        ego_state n;
        n.x = s.x + chord * cos_phi;
        n.y = s.y + chord * sin_phi;
        n.heading = wrap_angle(s.heading + dtheta);
        n.speed = v1;
        n.accel = a;
        n.steer = u.steer;
        return n;
    }

    /// Curvature of the reference point's path for steering angle `delta`.
    [[nodiscard]] double curvature(double delta) const noexcept {
        const double t = std::tan(delta);
        if (p_.rear_to_reference <= 0.0) return t / p_.wheelbase;
        const double beta = std::atan(p_.rear_to_reference * t / p_.wheelbase);
        return t * std::cos(beta) / p_.wheelbase;
    }

    /// Steering angle whose path curvature is `kappa` (inverse of `curvature`; not clipped).
    [[nodiscard]] double steer_for_curvature(double kappa) const noexcept {
        const double lr = p_.rear_to_reference;
        const double q = 1.0 - kappa * kappa * lr * lr;
        if (q <= 1e-12) return std::copysign(std::numbers::pi / 2 - 1e-6, kappa);
        return std::atan(kappa * p_.wheelbase / std::sqrt(q));
    }

    /// Slip angle of the reference point for steering angle `delta`.
    [[nodiscard]] double slip_angle(double delta) const noexcept {
        if (p_.rear_to_reference <= 0.0) return 0.0;
        return std::atan(p_.rear_to_reference * std::tan(delta) / p_.wheelbase);
    }

    /// sin(h) / h; a Taylor polynomial for |h| < 0.3 (truncation error below 2e-13), which covers the
    /// half turn of almost every step.
    [[nodiscard]] static double sinc(double h) noexcept {
        if (std::abs(h) < 0.3) {
            const double h2 = h * h;
            return 1.0 + h2 * (-1.0 / 6.0 + h2 * (1.0 / 120.0 + h2 * (-1.0 / 5040.0 + h2 * (1.0 / 362880.0))));
        }
        return std::sin(h) / h;
    }

private:
    kinematic_bicycle_config p_;
};

static_assert(ConstrainedDynamics<kinematic_bicycle>);

/// Forward simulation: the states reached from `initial` by applying `controls` (through `step`,
/// hence constrained), one per `dt`. Returns controls.size() + 1 states, the first being `initial`.
template <Dynamics D>
[[nodiscard]] std::vector<typename D::state_type> simulate(const D& dynamics, const typename D::state_type& initial,
                                                           std::span<const typename D::action_type> controls,
                                                           double dt) {
    std::vector<typename D::state_type> out;
    out.reserve(controls.size() + 1);
    out.push_back(initial);
    for (const auto& u : controls) out.push_back(dynamics.step(out.back(), u, dt));
    return out;
}

/// Inverse of the bicycle: the controls that take states[k] to states[k+1] over `dt`.
///
/// Uses the positions, headings and speeds of the states: acceleration a_k = (v_{k+1} - v_k) / dt,
/// and the steering whose circular arc turns the heading by wrap(theta_{k+1} - theta_k) over the arc
/// length d_k = chord_k / sinc(dtheta_k / 2). For states produced by `kinematic_bicycle::integrate`
/// (no speed saturation inside a step) this is exact: re-simulating the controls reproduces the states
/// to rounding (tests pin 1e-9 m). Segments shorter than 1 mm keep the previous steering angle. The
/// controls are not clipped to the limits: pass them through `constrain` (or `step`) for that.
[[nodiscard]] inline std::vector<control> controls_from_states(const kinematic_bicycle& model,
                                                               std::span<const ego_state> states, double dt) {
    require_positive(dt, "controls_from_states: dt");
    std::vector<control> out;
    if (states.size() < 2) return out;
    out.reserve(states.size() - 1);
    double prev_steer = states.front().steer;
    for (std::size_t k = 0; k + 1 < states.size(); ++k) {
        const ego_state& s0 = states[k];
        const ego_state& s1 = states[k + 1];
        validate(s0, "controls_from_states: state");
        validate(s1, "controls_from_states: state");
        const double accel = (s1.speed - s0.speed) / dt;
        const double dx = s1.x - s0.x, dy = s1.y - s0.y;
        const double chord = std::hypot(dx, dy);
        double steer = prev_steer;
        if (chord > 1e-3) {
            const double dtheta = wrap_angle(s1.heading - s0.heading);
            const double dist = chord / kinematic_bicycle::sinc(0.5 * dtheta);
            steer = model.steer_for_curvature(dtheta / dist);
        }
        out.push_back({accel, steer});
        prev_steer = steer;
    }
    return out;
}

/// Completes a trajectory given only as positions into bicycle states, so that
/// `controls_from_states` can recover its controls (e.g. a proposal from a network or a lane).
///
/// Headings: on a circular arc the chord between two samples points along the mean of the two
/// headings of motion, so the turn between two consecutive chords splits between the two segments
/// in proportion to their lengths; this gives the heading at every interior sample. The first heading
/// is `initial.heading` and the last one continues the final arc.
/// Speeds: the arc length of each segment (chord / sinc(dtheta / 2)) over dt is the mean speed of the
/// segment; at an interior sample the two adjacent mean speeds are averaged, which is exact for a
/// constant acceleration; the first speed is `initial.speed`. Samples closer than 1 mm keep the previous
/// heading. The headings are those of the direction of motion, i.e. of the body for the rear-axle model
/// (rear_to_reference = 0); with a reference point ahead of the rear axle they differ by the slip angle.
/// For a constant-curvature path at constant speed sampled from the model the result is exact up to
/// rounding; with acceleration or varying curvature it is second-order accurate in dt (the tests pin
/// the re-simulated position error).
[[nodiscard]] inline std::vector<ego_state> states_from_positions(std::span<const pose2> positions,
                                                                  const ego_state& initial, double dt) {
    require_positive(dt, "states_from_positions: dt");
    validate(initial, "states_from_positions: initial");
    const std::size_t n = positions.size();
    std::vector<ego_state> out(n);
    if (n == 0) return out;
    for (const auto& p : positions)
        if (!std::isfinite(p.x) || !std::isfinite(p.y))
            throw invalid_argument("states_from_positions: a position is NaN or infinite");
    out[0] = initial;
    out[0].x = positions[0].x;
    out[0].y = positions[0].y;
    if (n == 1) return out;
    const std::size_t m = n - 1;  // segments
    std::vector<double> dir(m), chord(m);
    double last_dir = initial.heading;
    for (std::size_t k = 0; k < m; ++k) {
        const double dx = positions[k + 1].x - positions[k].x, dy = positions[k + 1].y - positions[k].y;
        chord[k] = std::hypot(dx, dy);
        if (chord[k] > 1e-3) last_dir = std::atan2(dy, dx);
        dir[k] = last_dir;
    }
    // Headings.
    for (std::size_t k = 1; k < n; ++k) {
        ego_state& s = out[k];
        s.x = positions[k].x;
        s.y = positions[k].y;
        if (k < m) {
            // On one circle the turn between consecutive chords splits in proportion to the arc lengths.
            const double w = (chord[k - 1] + chord[k] > 0.0) ? chord[k - 1] / (chord[k - 1] + chord[k]) : 0.5;
            s.heading = wrap_angle(dir[k - 1] + w * wrap_angle(dir[k] - dir[k - 1]));
        } else {
            s.heading = wrap_angle(dir[k - 1] + wrap_angle(dir[k - 1] - out[k - 1].heading));
        }
        s.accel = 0.0;
        s.steer = 0.0;
    }
    // Speeds from arc lengths.
    std::vector<double> mean_speed(m);
    for (std::size_t k = 0; k < m; ++k) {
        const double dtheta = wrap_angle(out[k + 1].heading - out[k].heading);
        mean_speed[k] = chord[k] / kinematic_bicycle::sinc(0.5 * dtheta) / dt;
    }
    for (std::size_t k = 1; k < n; ++k) {
        if (k < m)
            out[k].speed = 0.5 * (mean_speed[k - 1] + mean_speed[k]);
        else
            out[k].speed = std::max(0.0, 2.0 * mean_speed[k - 1] - out[k - 1].speed);
    }
    return out;
}

}  // namespace hype
