#pragma once
/// \file
/// PDM-Closed's emergency brake (pdm_emergency_brake.py; hype/sim/pdm_closed.hpp, step 7 of its file
/// comment): when it engages, and the velocity of its braking trajectory.

#include <algorithm>

#include "hype/sim/pdm/config.hpp"

namespace hype::sim {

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

}  // namespace hype::sim
