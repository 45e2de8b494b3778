#pragma once
/// \file
/// The ego-shaped kernel W_ego: the vehicle's oriented box, and the exact set of grid cells whose
/// centres it covers, enumerated row by row as column spans.

#include <algorithm>
#include <cmath>
#include <limits>

#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/types.hpp"

namespace hype {

/// The vehicle's box. Its centre lies `center_offset` metres ahead of the state's reference point along
/// the heading (e.g. half the wheelbase plus the rear overhang difference when the state is the rear
/// axle; 0 when states already describe the box centre).
struct vehicle_footprint {
    double length = 4.5;         ///< m, along the heading
    double width = 1.8;          ///< m
    double center_offset = 0.0;  ///< m, box centre ahead of the reference point

    void validate() const {
        detail::require_positive(length, "vehicle_footprint.length");
        detail::require_positive(width, "vehicle_footprint.width");
        detail::require_finite(center_offset, "vehicle_footprint.center_offset");
    }

    /// Pose of the box centre for a reference pose.
    [[nodiscard]] pose2 center(const pose2& reference) const noexcept {
        return {reference.x + center_offset * std::cos(reference.heading),
                reference.y + center_offset * std::sin(reference.heading), reference.heading};
    }
    [[nodiscard]] double area() const noexcept { return length * width; }
};

/// Calls `fn(row, col_begin, col_end)` (half-open column range, never empty) for every grid row that
/// has cell centres inside the closed oriented box of size `length` x `width` centred at `c`.
///
/// The spans are the exact cell set {cells whose centre (x, y) satisfies |u| <= length/2 and
/// |v| <= width/2} where (u, v) are the centre's coordinates in the box frame, up to floating-point
/// rounding for centres lying exactly on an edge. Rows and columns are *not* clipped to the grid:
/// they may be negative or beyond rows/cols, so that the caller decides how off-grid cells count.
template <class Fn>
void for_each_box_row(const grid_spec& g, const pose2& c, double length, double width, Fn&& fn) {
    const double hl = 0.5 * length, hw = 0.5 * width;
    const double cs = std::cos(c.heading), sn = std::sin(c.heading);
    const double acs = std::abs(cs), asn = std::abs(sn);
    const double ey = hl * asn + hw * acs;  // half extent of the box along y
    const double inv_res = 1.0 / g.resolution;
    // Rows whose centre y_r = y_min + (r + 0.5) res lies in [c.y - ey, c.y + ey].
    const int r0 = static_cast<int>(std::ceil((c.y - ey - g.y_min) * inv_res - 0.5));
    const int r1 = static_cast<int>(std::floor((c.y + ey - g.y_min) * inv_res - 0.5));
    constexpr double tiny = 1e-12;
    const double inv_cs = acs > tiny ? 1.0 / cs : 0.0;
    const double inv_sn = asn > tiny ? 1.0 / sn : 0.0;
    const double x_rel0 = c.x - g.x_min;
    for (int r = r0; r <= r1; ++r) {
        const double dy = g.row_center(r) - c.y;
        // |dx cs + dy sn| <= hl  and  |-dx sn + dy cs| <= hw, solved for dx.
        double lo = -std::numeric_limits<double>::infinity();
        double hi = std::numeric_limits<double>::infinity();
        if (acs > tiny) {
            double a = (-hl - dy * sn) * inv_cs, b = (hl - dy * sn) * inv_cs;
            if (a > b) std::swap(a, b);
            lo = a;
            hi = b;
        } else if (std::abs(dy * sn) > hl) {
            continue;
        }
        if (asn > tiny) {
            double a = (dy * cs - hw) * inv_sn, b = (dy * cs + hw) * inv_sn;
            if (a > b) std::swap(a, b);
            lo = std::max(lo, a);
            hi = std::min(hi, b);
        } else if (std::abs(dy * cs) > hw) {
            continue;
        }
        if (lo > hi) continue;
        // Columns whose centre x_c = x_min + (c + 0.5) res lies in [c.x + lo, c.x + hi].
        const int c0 = static_cast<int>(std::ceil((x_rel0 + lo) * inv_res - 0.5));
        const int c1 = static_cast<int>(std::floor((x_rel0 + hi) * inv_res - 0.5));
        if (c1 >= c0) fn(r, c0, c1 + 1);
    }
}

}  // namespace hype
