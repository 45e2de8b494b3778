#pragma once
/// \file
/// Small numeric helpers used in hot loops.

#include <cmath>

namespace hype {

/// floor / ceil for |x| < 2^31 without a libm call (std::floor is a call on baseline x86-64).
[[nodiscard]] inline int floor_to_int(double x) noexcept {
    const int i = static_cast<int>(x);
    return i - (static_cast<double>(i) > x);
}
/// See floor_to_int.
[[nodiscard]] inline int ceil_to_int(double x) noexcept {
    const int i = static_cast<int>(x);
    return i + (static_cast<double>(i) < x);
}

/// sin and cos of x together, accurate to a few units in the last place.
///
/// For |x| < 1e4 the argument is reduced by the nearest multiple k of pi/2, with pi/2 split in three
/// parts whose first two have 33 significant bits (so k times them is exact: Cody and Waite's method),
/// and sin, cos of the remainder
/// r in [-pi/4, pi/4] come from their Taylor series to degree 17 and 18, whose truncation error is below
/// 1e-19 there. Larger arguments use std::sin and std::cos. About half the cost of the C library's sincos
/// on the hot path of the bicycle model.
inline void sin_cos(double x, double& s, double& c) noexcept {
    if (!(std::abs(x) < 1e4)) {
        s = std::sin(x);
        c = std::cos(x);
        return;
    }
    constexpr double two_over_pi = 0.63661977236758134308;
    constexpr double pio2_1 = 1.5707963267341256;     // pi/2 to 33 bits
    constexpr double pio2_2 = 6.077100506303966e-11;  // the next 33 bits
    constexpr double pio2_3 = 2.0222662487959506e-21; // the rest, to double
    const double kd = std::nearbyint(x * two_over_pi);
    const double r = ((x - kd * pio2_1) - kd * pio2_2) - kd * pio2_3;
    const double r2 = r * r;
    // sin r = r (1 - r^2/3! + r^4/5! - ...), cos r = 1 - r^2/2! + r^4/4! - ...
    const double sr =
        r + r * r2 *
                (-1.0 / 6 +
                 r2 * (1.0 / 120 +
                       r2 * (-1.0 / 5040 +
                             r2 * (1.0 / 362880 +
                                   r2 * (-1.0 / 39916800 +
                                         r2 * (1.0 / 6227020800.0 +
                                               r2 * (-1.0 / 1307674368000.0 + r2 * (1.0 / 355687428096000.0))))))));
    const double cr =
        1.0 + r2 * (-0.5 +
                    r2 * (1.0 / 24 +
                          r2 * (-1.0 / 720 +
                                r2 * (1.0 / 40320 +
                                      r2 * (-1.0 / 3628800 +
                                            r2 * (1.0 / 479001600.0 +
                                                  r2 * (-1.0 / 87178291200.0 +
                                                        r2 * (1.0 / 20922789888000.0 +
                                                              r2 * (-1.0 / 6402373705728000.0)))))))));
    switch (static_cast<long long>(kd) & 3) {
        case 0: s = sr; c = cr; break;
        case 1: s = cr; c = -sr; break;
        case 2: s = -sr; c = -cr; break;
        default: s = -cr; c = sr; break;
    }
}

}  // namespace hype
