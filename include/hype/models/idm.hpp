#pragma once
/// \file
/// The Intelligent Driver Model (Treiber, Hennecke and Helbing, 2000): a car-following acceleration
/// law used by the non-learned plug-ins (lane-following proposals, ego-conditioned occupancy).

#include <algorithm>
#include <cmath>
#include <limits>

#include "hype/core/error.hpp"

namespace hype {

struct idm_config {
    double max_accel = 1.5;     ///< a, m/s^2
    double comfort_decel = 2.0; ///< b, m/s^2
    double time_headway = 1.5;  ///< T, s
    double min_gap = 2.0;       ///< s0, m (bumper to bumper at standstill)
    double exponent = 4.0;      ///< delta
    double max_decel = 8.0;     ///< the acceleration is never below -max_decel, m/s^2

    void validate() const {
        detail::require_positive(max_accel, "idm_config.max_accel");
        detail::require_positive(comfort_decel, "idm_config.comfort_decel");
        detail::require_non_negative(time_headway, "idm_config.time_headway");
        detail::require_non_negative(min_gap, "idm_config.min_gap");
        detail::require_positive(exponent, "idm_config.exponent");
        detail::require_positive(max_decel, "idm_config.max_decel");
    }
};

/// IDM acceleration at speed v (m/s) towards desired speed v_desired, behind a leader at bumper-to-bumper
/// distance `gap` (m) moving at `lead_speed` (m/s); without a leader pass gap = +infinity.
/// a = a_max (1 - (v / v_des)^delta - (s* / gap)^2), s* = s0 + v T + v (v - v_lead) / (2 sqrt(a_max b)),
/// clamped to [-max_decel, max_accel].
[[nodiscard]] inline double idm_accel(const idm_config& p, double v, double v_desired, double gap,
                                      double lead_speed = 0.0) noexcept {
    const double v_des = std::max(v_desired, 0.1);
    double a = 1.0 - std::pow(std::max(v, 0.0) / v_des, p.exponent);
    if (std::isfinite(gap)) {
        const double s_star = p.min_gap + std::max(0.0, v * p.time_headway +
                                                             v * (v - lead_speed) / (2.0 * std::sqrt(p.max_accel * p.comfort_decel)));
        const double g = std::max(gap, 0.1);
        a -= (s_star / g) * (s_star / g);
    }
    return std::clamp(p.max_accel * a, -p.max_decel, p.max_accel);
}

}  // namespace hype
