#pragma once
/// \file
/// Scan conversion of an oriented box on a grid: the exact set of cells whose centers it covers,
/// enumerated row by row as column spans. The primitive under the cost's footprints, the rasterizer's
/// boxes and the occupancy models' agents.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/math.hpp"
#include "hype/core/types.hpp"

namespace hype {


/// Largest distance (m) between a box center and the grid origin that the footprint functions accept;
/// farther poses (or NaN) are rejected with hype::invalid_argument instead of overflowing cell indices.
inline constexpr double max_footprint_distance = 1e7;
/// Largest distance, in cells, between the grid's corner and a cell of a box the footprint functions
/// accept (so that every cell index fits an int).
inline constexpr double max_footprint_cells = 1e9;

/// Calls `fn(row, col_begin, col_end)` (half-open column range, never empty) for every grid row that
/// has cell centers inside the closed oriented box of size `length` x `width` centered at `c`.
///
/// The spans are the exact cell set {cells whose center (x, y) satisfies |u| <= length/2 and
/// |v| <= width/2} where (u, v) are the center's coordinates in the box frame, up to floating-point
/// rounding for centers lying exactly on an edge. Rows and columns are *not* clipped to the grid:
/// they may be negative or beyond rows/cols, so that the caller decides how off-grid cells count.
/// Throws hype::invalid_argument if the center is NaN or farther than max_footprint_distance, if the
/// box's length or width is NaN, negative or above max_footprint_distance, or if a cell of the box would
/// lie more than max_footprint_cells from the grid's corner.
///
/// Implementation: in column units, each of the box's two slab constraints bounds a row's span by two
/// lines in the row index, so a row costs a few multiply-adds, a min, a max and two roundings.
///
/// The overload with `row_begin` and `row_end` visits only the rows in [row_begin, row_end) (the same
/// spans for them, to the bit), so a caller that keeps grid rows only pays for those: a box far longer
/// than the grid costs the grid's rows, not its own.
template <class Fn>
void for_each_box_row(const grid_spec& g, const pose2& c, double length, double width, int row_begin, int row_end, Fn&& fn) {
    const double rel_x = c.x - g.x_min, rel_y = c.y - g.y_min;
    if (!(std::abs(rel_x) < max_footprint_distance && std::abs(rel_y) < max_footprint_distance &&
          std::isfinite(c.heading)))
        throw invalid_argument("footprint: pose (" + std::to_string(c.x) + ", " + std::to_string(c.y) + ", " +
                               std::to_string(c.heading) + ") is NaN or too far from the grid");
    if (!(length >= 0.0 && width >= 0.0 && length <= max_footprint_distance && width <= max_footprint_distance))
        throw invalid_argument("footprint: box " + std::to_string(length) + " x " + std::to_string(width) +
                               " m is NaN, negative or larger than 1e7 m");
    const double hl = 0.5 * length, hw = 0.5 * width;
    double sn, cs;
    sin_cos(c.heading, sn, cs);
    const double acs = std::abs(cs), asn = std::abs(sn);
    const double ey = hl * asn + hw * acs;  // half extent of the box along y
    const double inv_res = 1.0 / g.resolution;
    // Cell indices must fit an int with room to spare (a grid of tiny cells far from the box).
    if (!(std::abs(rel_y) + ey < max_footprint_cells * g.resolution && std::abs(rel_x) + hl + hw < max_footprint_cells * g.resolution))
        throw invalid_argument("footprint: the box lies more than 1e9 cells from the grid's corner");
    // Rows whose center y_r = y_min + (r + 0.5) res lies in [c.y - ey, c.y + ey].
    const int r0 = ceil_to_int((rel_y - ey) * inv_res - 0.5);
    const int r1 = floor_to_int((rel_y + ey) * inv_res - 0.5);
    if (r1 < r0) return;
    // dy(k) = dy0 + k res for row r0 + k. Column position of x: (x - x_min) / res - 0.5.
    const double dy0 = g.row_center(r0) - c.y;
    const double col0 = rel_x * inv_res - 0.5;
    constexpr double tiny = 1e-12;
    constexpr double big = 1e9;  // "unbounded" in column units, still convertible to int
    // Constraint 1: |dx cs + dy sn| <= hl  ->  dx in [(-hl - dy sn) / cs, (hl - dy sn) / cs] (ordered by sign).
    // Constraint 2: |-dx sn + dy cs| <= hw ->  dx in [(dy cs - hw) / sn, (dy cs + hw) / sn].
    double lo1 = -big, hi1 = big, s1 = 0.0, lo2 = -big, hi2 = big, s2 = 0.0;
    const bool use1 = acs > tiny, use2 = asn > tiny;
    if (use1) {
        const double a = (-hl - dy0 * sn) / cs * inv_res, b = (hl - dy0 * sn) / cs * inv_res;
        lo1 = col0 + std::min(a, b);
        hi1 = col0 + std::max(a, b);
        s1 = -sn / cs;  // d(dx)/d(dy) in cells per cell
    }
    if (use2) {
        const double a = (dy0 * cs - hw) / sn * inv_res, b = (dy0 * cs + hw) / sn * inv_res;
        lo2 = col0 + std::min(a, b);
        hi2 = col0 + std::max(a, b);
        s2 = cs / sn;
    }
    const int first = std::max(r0, row_begin), last = std::min(r1, row_end - 1);
    for (int r = first; r <= last; ++r) {
        const double k = static_cast<double>(r - r0);
        if (!use1 && std::abs((dy0 + k * g.resolution) * sn) > hl) continue;
        if (!use2 && std::abs((dy0 + k * g.resolution) * cs) > hw) continue;
        const double lo = std::max(lo1 + k * s1, lo2 + k * s2);
        const double hi = std::min(hi1 + k * s1, hi2 + k * s2);
        if (lo > hi) continue;
        const int c0 = ceil_to_int(std::max(lo, -big));
        const int c1 = floor_to_int(std::min(hi, big));
        if (c1 >= c0) fn(r, c0, c1 + 1);
    }
}

/// for_each_box_row over every row of the box (none clipped).
template <class Fn>
void for_each_box_row(const grid_spec& g, const pose2& c, double length, double width, Fn&& fn) {
    for_each_box_row(g, c, length, width, std::numeric_limits<int>::min(), std::numeric_limits<int>::max(), std::forward<Fn>(fn));
}

}  // namespace hype
