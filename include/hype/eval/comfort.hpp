#pragma once
/// \file
/// The comfort bounds of nuPlan's ego_is_comfortable, shared by the closed-loop metric
/// (eval/closed_loop_metrics.hpp) and PDM-Closed's comfort check (sim/pdm/scorer.hpp): both hold every
/// signal strictly within them.

#include <string>

#include "hype/core/error.hpp"

namespace hype {

/// nuPlan's six comfort bounds (the low-level metric yamls ego_{lon,lat}_acceleration, ego_jerk,
/// ego_lon_jerk, ego_yaw_rate and ego_yaw_acceleration_statistics.yaml; PDM-Closed's
/// pdm_comfort_metrics.py has the same values). Every bound is strict.
struct comfort_bounds {
    double min_lon_accel = -4.05;     ///< m/s^2, lower bound of the longitudinal acceleration
    double max_lon_accel = 2.40;      ///< m/s^2, upper bound of the longitudinal acceleration
    double max_abs_lat_accel = 4.89;  ///< m/s^2, bound of |lateral acceleration|
    double max_abs_jerk = 8.37;       ///< m/s^3, bound of |jerk of the acceleration's magnitude|
    double max_abs_lon_jerk = 4.13;   ///< m/s^3, bound of |longitudinal jerk|
    double max_abs_yaw_rate = 0.95;   ///< rad/s, bound of |yaw rate|
    double max_abs_yaw_accel = 1.93;  ///< rad/s^2, bound of |yaw acceleration|

    /// Throws hype::invalid_argument naming the first bad field as `owner`.field (`owner`: the
    /// configuration holding the bounds, such as "pdm_closed_config.comfort").
    void validate(const std::string& owner) const {
        require_finite(min_lon_accel, (owner + ".min_lon_accel").c_str());
        require_finite(max_lon_accel, (owner + ".max_lon_accel").c_str());
        require(min_lon_accel < max_lon_accel, (owner + ".min_lon_accel must be below max_lon_accel").c_str());
        require_positive(max_abs_lat_accel, (owner + ".max_abs_lat_accel").c_str());
        require_positive(max_abs_jerk, (owner + ".max_abs_jerk").c_str());
        require_positive(max_abs_lon_jerk, (owner + ".max_abs_lon_jerk").c_str());
        require_positive(max_abs_yaw_rate, (owner + ".max_abs_yaw_rate").c_str());
        require_positive(max_abs_yaw_accel, (owner + ".max_abs_yaw_accel").c_str());
    }
};

}  // namespace hype
