#pragma once
/// \file
/// The Intelligent Driver Model (Treiber, Hennecke and Helbing, 2000), a car-following acceleration
/// law, in its two forms: hype's (idm_accel: the desired gap floored at s0, used by the non-learned
/// plug-ins, lane-following proposals and ego-conditioned occupancy) and nuPlan's (nuplan_idm_accel:
/// unfloored, used by the simulator's IDM traffic and by PDM-Closed's proposals).

#include <algorithm>
#include <cmath>
#include <limits>

#include "hype/core/error.hpp"

namespace hype {

/// The constants of hype's form (idm_accel).
struct idm_config {
    double max_accel = 1.5;     ///< a, m/s^2
    double comfort_decel = 2.0; ///< b, m/s^2
    double time_headway = 1.5;  ///< T, s
    double min_gap = 2.0;       ///< s0, m (bumper to bumper at standstill)
    double exponent = 4.0;      ///< delta
    double max_decel = 8.0;     ///< the acceleration is never below -max_decel, m/s^2

    void validate() const {
        require_positive(max_accel, "idm_config.max_accel");
        require_positive(comfort_decel, "idm_config.comfort_decel");
        require_non_negative(time_headway, "idm_config.time_headway");
        require_non_negative(min_gap, "idm_config.min_gap");
        require_positive(exponent, "idm_config.exponent");
        require_positive(max_decel, "idm_config.max_decel");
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

/// The constants of nuPlan's form (nuplan_idm_accel).
struct nuplan_idm_params {
    double min_gap = 1.0;    ///< s0, m (also the gap's lower clamp)
    double headway = 1.5;    ///< T, s
    double accel_max = 1.0;  ///< a, m/s^2 (also the upper clip)
    double decel_max = 2.0;  ///< b, m/s^2 (also the lower clip, as -decel_max)
    double exponent = 4.0;   ///< delta
};

/// nuPlan's IDM acceleration (observation/idm/idm_policy.py; tuplan_garage's batch_idm_policy.py is the
/// same) at speed v towards `target` behind a leader at bumper-to-bumper gap `gap` moving at
/// `lead_speed`: a (1 - (v / target)^delta - (s* / max(gap, s0))^2) with s* = s0 + v T + v (v -
/// lead_speed) / (2 sqrt(a b)), clipped to [-b, a]. Unlike idm_accel, s* is not floored at s0, v is not
/// clipped at 0 and there is no "no leader" case (pass a far gap).
[[nodiscard]] inline double nuplan_idm_accel(const nuplan_idm_params& p, double v, double target, double gap,
                                             double lead_speed) noexcept {
    const double s_star = p.min_gap + v * p.headway + v * (v - lead_speed) / (2.0 * std::sqrt(p.accel_max * p.decel_max));
    const double s = std::max(gap, p.min_gap);
    const double a = p.accel_max * (1.0 - std::pow(v / target, p.exponent) - (s_star / s) * (s_star / s));
    return std::clamp(a, -p.decel_max, p.accel_max);
}

}  // namespace hype
