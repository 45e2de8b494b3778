#pragma once
/// \file
/// Vocabulary types shared by every module: planar poses, the ego state of the kinematic
/// bicycle, controls and time-indexed trajectories.
///
/// Conventions: SI units (meters, seconds, radians); angles counter-clockwise from +x; the
/// heading of a state is the heading of the vehicle body.

#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

#include "hype/core/error.hpp"

namespace hype {

/// Wraps an angle to (-pi, pi].
[[nodiscard]] inline double wrap_angle(double a) noexcept {
    constexpr double two_pi = 2.0 * std::numbers::pi;
    if (a > -std::numbers::pi && a <= std::numbers::pi) return a;
    a = std::fmod(a + std::numbers::pi, two_pi);
    if (a <= 0.0) a += two_pi;
    return a - std::numbers::pi;
}

/// The ego box assumed where a planning case does not give one (the ego agent's own box is used
/// wherever a case is known): the one place these numbers are written.
inline constexpr double default_ego_length = 4.5;  ///< m
inline constexpr double default_ego_width = 1.8;   ///< m

/// A position and heading in a plane.
struct pose2 {
    double x = 0.0;        ///< m
    double y = 0.0;        ///< m
    double heading = 0.0;  ///< rad, counter-clockwise from +x

    [[nodiscard]] bool is_finite() const noexcept { return std::isfinite(x) && std::isfinite(y) && std::isfinite(heading); }
    friend bool operator==(const pose2&, const pose2&) = default;
};

/// Control input of the kinematic bicycle: longitudinal acceleration and front-wheel steering angle.
/// Controls form a vector space (component-wise + and -) so perturbations and noise can be added.
struct control {
    double accel = 0.0;  ///< m/s^2
    double steer = 0.0;  ///< rad, positive turns left

    friend bool operator==(const control&, const control&) = default;
    friend control operator+(control a, const control& b) noexcept { return {a.accel + b.accel, a.steer + b.steer}; }
    friend control operator-(control a, const control& b) noexcept { return {a.accel - b.accel, a.steer - b.steer}; }
};

/// State of the ego vehicle: reference-point pose, speed, and the controls currently applied
/// (acceleration and steering are state so that jerk and steering-rate limits can be enforced).
struct ego_state {
    double x = 0.0;        ///< m, reference point (see kinematic_bicycle_config::rear_to_reference)
    double y = 0.0;        ///< m
    double heading = 0.0;  ///< rad, body heading
    double speed = 0.0;    ///< m/s, along the direction of motion, never negative
    double accel = 0.0;    ///< m/s^2, acceleration applied over the last step
    double steer = 0.0;    ///< rad, steering angle applied over the last step

    [[nodiscard]] pose2 pose() const noexcept { return {x, y, heading}; }
    [[nodiscard]] bool is_finite() const noexcept {
        return std::isfinite(x) && std::isfinite(y) && std::isfinite(heading) && std::isfinite(speed) &&
               std::isfinite(accel) && std::isfinite(steer);
    }
    friend bool operator==(const ego_state&, const ego_state&) = default;
};

/// Throws hype::invalid_argument if any field of `s` is NaN or infinite, or the speed is negative.
inline void validate(const ego_state& s, const char* what = "ego_state") {
    if (!s.is_finite()) throw invalid_argument(std::string(what) + " has a NaN or infinite field");
    if (s.speed < 0.0) throw invalid_argument(std::string(what) + " has a negative speed");
}

/// A uniformly sampled trajectory: `states[i]` is the state at time `t0 + i * dt`.
/// `controls[i]`, when present, is the control held over [t0 + i dt, t0 + (i+1) dt), so a
/// trajectory with n states has n-1 controls (or none, if only the states are known).
template <class State = ego_state, class Action = control>
struct basic_trajectory {
    double t0 = 0.0;  ///< s, time of states[0]
    double dt = 0.1;  ///< s, sampling interval
    std::vector<State> states;
    std::vector<Action> controls;

    [[nodiscard]] std::size_t size() const noexcept { return states.size(); }
    [[nodiscard]] bool empty() const noexcept { return states.empty(); }
    [[nodiscard]] double time(std::size_t i) const noexcept { return t0 + static_cast<double>(i) * dt; }
    /// Duration covered by the samples, (size()-1) * dt.
    [[nodiscard]] double duration() const noexcept {
        return states.empty() ? 0.0 : static_cast<double>(states.size() - 1) * dt;
    }
};

/// The ego trajectory type used throughout hype.
using trajectory = basic_trajectory<ego_state, control>;

}  // namespace hype
