#pragma once
/// \file
/// Rasterization primitives on a grid_spec: polygons (scanline fill), oriented boxes, polylines with a
/// width, and lanes (a polygon split into the quads between consecutive bound points), each either as
/// a stream of row spans `fn(row, col_begin, col_end)` or written into a row-major float image.
///
/// Coordinates are in the grid's frame (the ego frame for the planner's grids), meters. Every primitive
/// decides cell by cell from the cell *center* (x_min + (c + 0.5) res, y_min + (r + 0.5) res):
///
/// - polygons and lanes: a center is inside iff it is inside the polygon by the even-odd rule, with a
///   center lying exactly on an edge decided by a half-open convention: an edge counts for a scanline
///   at height y iff y_low <= y < y_high (its lower end is included, its upper end is not; horizontal
///   edges never count), and on a scanline the covered x are the half-open intervals [x_0, x_1),
///   [x_2, x_3), ... between the sorted crossings (left end included, right end excluded). Two polygons
///   sharing an edge therefore never both cover a center on it, and a tiling of the plane by polygons
///   covers every center exactly once.
/// - boxes: the closed box (centers on the boundary are inside), as hype::for_each_box_row.
/// - polylines with width w: the closed set of points within w/2 of the polyline, i.e. the union of the
///   segments' w-wide rectangles with round joins and round end caps (a capsule per segment).
///
/// Spans are clipped to the grid: rows in [0, rows), columns in [0, cols), never empty, and nothing
/// outside the grid is ever written. The cost of a primitive is proportional to the rows it covers and
/// the spans it emits (plus its vertex count), never to the size of the grid.
///
/// Inputs are checked: NaN or infinite coordinates, coordinates farther than max_raster_distance from
/// the grid origin, polygons with fewer than three vertices, empty polylines, negative or NaN widths,
/// images whose size is not grid.cells() and NaN values throw hype::invalid_argument.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/math.hpp"
#include "hype/core/types.hpp"
#include "hype/grid/box_scan.hpp"

namespace hype {

/// How a primitive combines its value with a cell's current value.
enum class raster_op : std::uint8_t {
    assign,  ///< cell = value
    max,     ///< cell = max(cell, value)
    add,     ///< cell = cell + value (each primitive adds at most once per cell: its spans are disjoint)
};

/// Largest distance (m) between a vertex and the grid's lower-left corner (x_min, y_min), per axis, that
/// the primitives accept; farther (or NaN) vertices throw hype::invalid_argument. It keeps every cell
/// index computation far from integer overflow.
inline constexpr double max_raster_distance = 1e9;

namespace detail {

/// One polygon edge prepared for the scanline: rows [r_begin, r_end) are those whose center lies in
/// [y_low, y_high); at row r the crossing is at column coordinate col0 + (r - r_begin) * dcol, where the
/// column coordinate of x is (x - x_min) / res - 0.5 (so column c's center is at c).
struct scan_edge {
    double col0 = 0.0;
    double dcol = 0.0;
    int r_begin = 0, r_end = 0;
    std::int32_t quad_a = -1, quad_b = -1;  ///< lane quads the edge bounds (-1: none)
    bool parity = true;                     ///< the edge bounds the polygon (flips even-odd parity)
};

struct scan_crossing {
    double col;
    std::uint32_t edge;
};

struct row_span {
    int row, c0, c1;
};

/// Converts a column or row coordinate to an int, clamped to [lo, hi] first (the value is finite).
[[nodiscard]] inline int ceil_clamped(double v, int lo, int hi) noexcept {
    return ceil_to_int(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi)));
}
[[nodiscard]] inline int floor_clamped(double v, int lo, int hi) noexcept {
    return floor_to_int(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi)));
}

/// Applies `op` with `value` to n consecutive cells starting at p.
inline void write_run(float* p, int n, float value, raster_op op) noexcept {
    switch (op) {
        case raster_op::assign: std::fill_n(p, n, value); break;
        case raster_op::max:
            for (int i = 0; i < n; ++i) p[i] = std::max(p[i], value);
            break;
        case raster_op::add:
            for (int i = 0; i < n; ++i) p[i] += value;
            break;
    }
}

[[noreturn, gnu::cold, gnu::noinline]] inline void bad_vertex(const char* what, const vec2& p) {
    throw invalid_argument(std::string(what) + ": vertex (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) +
                           ") is NaN, infinite or farther than max_raster_distance from the grid");
}

/// Throws unless p is finite and within max_raster_distance of the grid origin.
inline void check_vertex(const grid_spec& g, const vec2& p, const char* what) {
    if (!(std::abs(p.x() - g.x_min) < max_raster_distance && std::abs(p.y() - g.y_min) < max_raster_distance))
        [[unlikely]]
        bad_vertex(what, p);
}

inline void check_image(const grid_spec& g, std::span<const float> image, const char* what) {
    if (image.size() != g.cells()) [[unlikely]]
        throw invalid_argument(std::string(what) + ": the image has " + std::to_string(image.size()) +
                               " cells, the grid " + std::to_string(g.cells()));
}

inline void check_value(float value, const char* what) {
    if (!std::isfinite(value)) [[unlikely]]
        throw invalid_argument(std::string(what) + ": the value must be finite");
}

}  // namespace detail

/// Reusable buffers of the scanline and polyline rasterizers. Passing the same scratch to every call
/// makes the primitives allocation-free once the buffers have grown to the largest input seen. The
/// overloads without a scratch use one per thread (and a temporary one when a callback of such a call
/// rasterizes again). A scratch must not be shared by nested calls or by threads at the same time. Its
/// members are implementation details.
struct scanline_scratch {
    std::vector<detail::scan_edge> edges;
    std::vector<std::uint32_t> order;
    std::vector<std::uint32_t> active;
    std::vector<detail::scan_crossing> crossings;
    std::vector<std::uint8_t> quad_parity;
    std::vector<std::int32_t> odd_quads;
    std::vector<detail::row_span> spans;
};

namespace detail {

/// Calls f(scratch) with this thread's scratch, or, if that one is in use further up the stack (a
/// callback rasterizing again), with a temporary one.
template <class F>
decltype(auto) with_thread_scratch(F&& f) {
    thread_local scanline_scratch shared;
    thread_local bool busy = false;
    if (busy) {
        scanline_scratch local;
        return f(local);
    }
    struct release {
        bool& flag;
        ~release() { flag = false; }
    } guard{busy};
    busy = true;
    return f(shared);
}

/// Adds the edge a-b (any orientation) to the scratch, clipped to the grid's rows.
inline void add_scan_edge(const grid_spec& g, scanline_scratch& s, const vec2& a, const vec2& b, std::int32_t quad_a,
                          std::int32_t quad_b, bool parity) {
    if (a.y() == b.y()) return;  // horizontal edges never cross a scanline
    // Canonical orientation (from the lower end) so that an edge shared by two primitives gives
    // bit-identical crossings in both.
    const vec2& lo = a.y() < b.y() ? a : b;
    const vec2& hi = a.y() < b.y() ? b : a;
    const double inv = 1.0 / g.resolution;
    const int rb = ceil_clamped((lo.y() - g.y_min) * inv - 0.5, -1, g.rows + 1);
    const int re = ceil_clamped((hi.y() - g.y_min) * inv - 0.5, -1, g.rows + 1);
    const int r_begin = std::max(rb, 0), r_end = std::min(re, g.rows);
    if (r_begin >= r_end) return;
    const double slope = (hi.x() - lo.x()) / (hi.y() - lo.y());  // dx/dy
    scan_edge e;
    e.r_begin = r_begin;
    e.r_end = r_end;
    e.dcol = slope;  // columns per row (res cancels)
    e.col0 = ((lo.x() - g.x_min) + (g.row_center(r_begin) - lo.y()) * slope) * inv - 0.5;
    if (!(std::isfinite(e.col0) && std::isfinite(e.dcol))) {
        // Nearly horizontal edge whose slope overflows: it spans at most a row or two; cross at its middle.
        e.dcol = 0.0;
        e.col0 = (0.5 * (lo.x() + hi.x()) - g.x_min) * inv - 0.5;
    }
    e.quad_a = quad_a;
    e.quad_b = quad_b;
    e.parity = parity;
    s.edges.push_back(e);
}

/// Runs the scanline over the edges in the scratch: for every row with active edges, calls
/// row_fn(row, crossings) with the crossings sorted by column.
template <class RowFn>
void scan_edges(scanline_scratch& s, RowFn&& row_fn) {
    const std::size_t n = s.edges.size();
    if (n == 0) return;
    s.order.resize(n);
    for (std::size_t i = 0; i < n; ++i) s.order[i] = static_cast<std::uint32_t>(i);
    std::sort(s.order.begin(), s.order.end(),
              [&](std::uint32_t a, std::uint32_t b) { return s.edges[a].r_begin < s.edges[b].r_begin; });
    s.active.clear();
    std::size_t next = 0;
    int r = s.edges[s.order[0]].r_begin;
    for (;;) {
        if (s.active.empty()) {
            if (next == n) break;
            r = std::max(r, s.edges[s.order[next]].r_begin);
        }
        while (next < n && s.edges[s.order[next]].r_begin <= r) s.active.push_back(s.order[next++]);
        // Drop the edges that ended above this row.
        std::size_t keep = 0;
        for (std::uint32_t e : s.active)
            if (s.edges[e].r_end > r) s.active[keep++] = e;
        s.active.resize(keep);
        if (s.active.empty()) continue;
        s.crossings.clear();
        for (std::uint32_t e : s.active) {
            const scan_edge& ed = s.edges[e];
            s.crossings.push_back({ed.col0 + static_cast<double>(r - ed.r_begin) * ed.dcol, e});
        }
        auto& xs = s.crossings;
        if (xs.size() <= 16) {  // insertion sort: rows cross a handful of edges
            for (std::size_t i = 1; i < xs.size(); ++i) {
                const scan_crossing v = xs[i];
                std::size_t j = i;
                for (; j > 0 && xs[j - 1].col > v.col; --j) xs[j] = xs[j - 1];
                xs[j] = v;
            }
        } else {
            std::sort(xs.begin(), xs.end(), [](const scan_crossing& a, const scan_crossing& b) { return a.col < b.col; });
        }
        row_fn(r, std::span<const scan_crossing>(xs));
        ++r;
    }
}

/// Half-open column range [ceil(a), ceil(b)) of the centers in [a, b) (column coordinates), clipped.
inline bool interval_cols(double a, double b, int cols, int& c0, int& c1) noexcept {
    c0 = ceil_clamped(a, 0, cols);
    c1 = ceil_clamped(b, 0, cols);
    return c0 < c1;
}

/// Calls fn(row, c0, c1), clipped to the grid, for the cells whose centers lie within `rad` of the
/// segment a-b (closed set; a and b in the grid frame, m). Per row, the covered x form one interval: the
/// union of the slices of the two end disks and of the segment's rectangle (the capsule is convex).
template <class Fn>
void capsule_rows(const grid_spec& g, const vec2& a, const vec2& b, double rad, Fn&& fn) {
    const double inv = 1.0 / g.resolution;
    const double ylo = std::min(a.y(), b.y()) - rad, yhi = std::max(a.y(), b.y()) + rad;
    const int r0 = std::max(0, ceil_clamped((ylo - g.y_min) * inv - 0.5, -1, g.rows + 1));
    const int r1 = std::min(g.rows - 1, floor_clamped((yhi - g.y_min) * inv - 0.5, -2, g.rows + 1));
    if (r1 < r0) return;
    const vec2 d = b - a;
    const double len = d.norm();
    const double ux = len > 0.0 ? d.x() / len : 0.0, uy = len > 0.0 ? d.y() / len : 0.0;
    constexpr double tiny = 1e-12;
    const double r2 = rad * rad;
    constexpr double inf = std::numeric_limits<double>::infinity();
    for (int r = r0; r <= r1; ++r) {
        const double yc = g.row_center(r);
        double lo = inf, hi = -inf;
        for (const vec2* p : {&a, &b}) {
            const double dy = yc - p->y();
            const double q = r2 - dy * dy;
            if (q >= 0.0) {
                const double h = std::sqrt(q);
                lo = std::min(lo, p->x() - h);
                hi = std::max(hi, p->x() + h);
            }
        }
        if (len > 0.0) {
            // The rectangle: t = (x - ax) ux + ty uy in [0, len], s = -(x - ax) uy + ty ux in [-rad, rad].
            const double ty = yc - a.y();
            double rlo = -inf, rhi = inf;
            bool ok = true;
            if (std::abs(ux) > tiny) {
                const double e0 = (-ty * uy) / ux, e1 = (len - ty * uy) / ux;
                rlo = std::max(rlo, std::min(e0, e1));
                rhi = std::min(rhi, std::max(e0, e1));
            } else if (ty * uy < 0.0 || ty * uy > len) {
                ok = false;
            }
            if (std::abs(uy) > tiny) {
                const double e0 = (ty * ux - rad) / uy, e1 = (ty * ux + rad) / uy;
                rlo = std::max(rlo, std::min(e0, e1));
                rhi = std::min(rhi, std::max(e0, e1));
            } else if (std::abs(ty * ux) > rad) {
                ok = false;
            }
            if (ok && rlo <= rhi) {
                lo = std::min(lo, a.x() + rlo);
                hi = std::max(hi, a.x() + rhi);
            }
        }
        if (!(lo <= hi)) continue;
        const int c0 = std::max(0, ceil_clamped((lo - g.x_min) * inv - 0.5, -1, g.cols + 1));
        const int c1 = std::min(g.cols, floor_clamped((hi - g.x_min) * inv - 0.5, -2, g.cols + 1) + 1);
        if (c0 < c1) fn(r, c0, c1);
    }
}

}  // namespace detail

/// Calls `fn(row, col_begin, col_end)` (half-open, clipped to the grid, never empty) for the cells whose
/// center lies inside the simple or self-intersecting polygon `polygon` (vertices in the grid frame, m;
/// implicitly closed; either orientation) by the even-odd rule with the half-open edge convention of
/// this file. Rows are visited in increasing order and the spans of a row from left to right, disjoint.
///
/// Cost: O(n log n) for n vertices, plus O(active edges) per covered row, plus one call per span.
/// Throws hype::invalid_argument for fewer than 3 vertices or a NaN, infinite or too distant vertex (see
/// max_raster_distance). A polygon of zero area covers nothing.
template <class Fn>
void for_each_polygon_span(const grid_spec& g, std::span<const vec2> polygon, Fn&& fn, scanline_scratch& s) {
    g.validate();
    if (polygon.size() < 3)
        throw invalid_argument("for_each_polygon_span: a polygon needs at least 3 vertices, got " +
                               std::to_string(polygon.size()));
    for (const vec2& p : polygon) detail::check_vertex(g, p, "for_each_polygon_span");
    s.edges.clear();
    for (std::size_t i = 0, n = polygon.size(); i < n; ++i)
        detail::add_scan_edge(g, s, polygon[i], polygon[(i + 1) % n], -1, -1, true);
    detail::scan_edges(s, [&](int r, std::span<const detail::scan_crossing> xs) {
        for (std::size_t i = 0; i + 1 < xs.size(); i += 2) {
            int c0, c1;
            if (detail::interval_cols(xs[i].col, xs[i + 1].col, g.cols, c0, c1)) fn(r, c0, c1);
        }
    });
}

/// for_each_polygon_span with this thread's scratch.
template <class Fn>
void for_each_polygon_span(const grid_spec& g, std::span<const vec2> polygon, Fn&& fn) {
    detail::with_thread_scratch([&](scanline_scratch& s) { for_each_polygon_span(g, polygon, fn, s); });
}

/// Calls `fn(row, col_begin, col_end, segment)` for the cells of a lane: the polygon made of the left
/// bound, then the right bound reversed (as hype::lane::polygon), with `segment` the index i of the quad
/// (left[i], left[i+1], right[i+1], right[i]) that the cells belong to. Both bounds are in the grid
/// frame (m) and have the same number (>= 2) of points.
///
/// The cell set is exactly that of for_each_polygon_span on the lane polygon (same crossings, same
/// rule). The quads are separated by the "rungs" left[i]-right[i]; a cell gets the quad whose even-odd
/// parity is odd at its center (the most recently entered one, scanning from the left, if several
/// are: quads of a sharply curving lane may overlap). Spans are disjoint; a row may hold several spans
/// of different segments. Throws hype::invalid_argument for unequal or too short bounds and for NaN,
/// infinite or too distant points.
template <class Fn>
void for_each_lane_span(const grid_spec& g, std::span<const vec2> left, std::span<const vec2> right, Fn&& fn,
                        scanline_scratch& s) {
    g.validate();
    if (left.size() != right.size() || left.size() < 2)
        throw invalid_argument("for_each_lane_span: bounds need the same number (>= 2) of points, got " +
                               std::to_string(left.size()) + " and " + std::to_string(right.size()));
    for (const vec2& p : left) detail::check_vertex(g, p, "for_each_lane_span");
    for (const vec2& p : right) detail::check_vertex(g, p, "for_each_lane_span");
    const std::size_t n = left.size();
    const auto quads = static_cast<std::int32_t>(n - 1);
    s.edges.clear();
    for (std::size_t i = 0; i + 1 < n; ++i) {
        const auto q = static_cast<std::int32_t>(i);
        detail::add_scan_edge(g, s, left[i], left[i + 1], q, -1, true);
        detail::add_scan_edge(g, s, right[i], right[i + 1], q, -1, true);
    }
    for (std::size_t k = 0; k < n; ++k) {
        const auto kk = static_cast<std::int32_t>(k);
        if (k == 0) detail::add_scan_edge(g, s, left[k], right[k], 0, -1, true);
        else if (k == n - 1) detail::add_scan_edge(g, s, left[k], right[k], quads - 1, -1, true);
        else detail::add_scan_edge(g, s, left[k], right[k], kk - 1, kk, false);
    }
    s.quad_parity.assign(n - 1, 0);
    auto toggle = [&](std::int32_t q) {
        if (q < 0) return;
        auto& p = s.quad_parity[static_cast<std::size_t>(q)];
        p ^= 1;
        if (p) {
            s.odd_quads.push_back(q);
        } else {
            const auto it = std::find(s.odd_quads.begin(), s.odd_quads.end(), q);
            if (it != s.odd_quads.end()) s.odd_quads.erase(it);
        }
    };
    detail::scan_edges(s, [&](int r, std::span<const detail::scan_crossing> xs) {
        bool inside = false;
        s.odd_quads.clear();
        int pend_c0 = 0, pend_c1 = 0;
        std::int32_t pend_q = -1;
        for (std::size_t i = 0; i < xs.size(); ++i) {
            const detail::scan_edge& e = s.edges[xs[i].edge];
            if (e.parity) inside = !inside;
            toggle(e.quad_a);
            toggle(e.quad_b);
            if (!inside || i + 1 == xs.size()) continue;
            int c0, c1;
            if (!detail::interval_cols(xs[i].col, xs[i + 1].col, g.cols, c0, c1)) continue;
            // Parity of the lane = xor of the quads' parities, so some quad is odd here.
            const std::int32_t q = s.odd_quads.empty() ? 0 : s.odd_quads.back();
            if (pend_q == q && pend_c1 == c0) {
                pend_c1 = c1;
                continue;
            }
            if (pend_q >= 0) fn(r, pend_c0, pend_c1, static_cast<std::size_t>(pend_q));
            pend_c0 = c0;
            pend_c1 = c1;
            pend_q = q;
        }
        if (pend_q >= 0) fn(r, pend_c0, pend_c1, static_cast<std::size_t>(pend_q));
        for (std::int32_t q : s.odd_quads) s.quad_parity[static_cast<std::size_t>(q)] = 0;  // (only if unbalanced)
        s.odd_quads.clear();
    });
}

/// for_each_lane_span with this thread's scratch.
template <class Fn>
void for_each_lane_span(const grid_spec& g, std::span<const vec2> left, std::span<const vec2> right, Fn&& fn) {
    detail::with_thread_scratch([&](scanline_scratch& s) { for_each_lane_span(g, left, right, fn, s); });
}

/// Calls `fn(row, col_begin, col_end)` (clipped, never empty) for the cells whose center lies in the
/// closed oriented box of `length` x `width` (m) centered at `center` (grid frame; heading along the
/// length). A box entirely off the grid costs O(1), however far it is. Throws hype::invalid_argument if
/// the pose is NaN or infinite, or a size is negative or NaN (and, as hype::for_each_box_row, for a box
/// that reaches the grid from a center farther than max_footprint_distance).
template <class Fn>
void for_each_box_span(const grid_spec& g, const pose2& center, double length, double width, Fn&& fn) {
    if (!center.is_finite()) [[unlikely]]
        throw invalid_argument("for_each_box_span: the pose (" + std::to_string(center.x) + ", " +
                               std::to_string(center.y) + ", " + std::to_string(center.heading) + ") is not finite");
    require_non_negative(length, "for_each_box_span: length");
    require_non_negative(width, "for_each_box_span: width");
    const double rad = 0.5 * std::sqrt(length * length + width * width);  // may be inf: no cull then
    if (center.x + rad < g.x_min || center.x - rad > g.x_max() || center.y + rad < g.y_min ||
        center.y - rad > g.y_max())
        return;
    for_each_box_row(g, center, length, width, 0, g.rows, [&](int r, int c0, int c1) {  // the grid's rows only
        c0 = std::max(c0, 0);
        c1 = std::min(c1, g.cols);
        if (c0 < c1) fn(r, c0, c1);
    });
}

/// Calls `fn(row, col_begin, col_end)` for the cells whose center lies within width/2 of the polyline
/// `points` (grid frame, m): the union of each segment's width-wide rectangle, with round joins and
/// round caps (one point: a disk of diameter `width`). The spans are disjoint, sorted by row then
/// column, and cover each cell once, so raster_op::add adds once per cell.
///
/// Throws hype::invalid_argument if `points` is empty, a point is NaN, infinite or too distant, or the
/// width is negative or NaN.
template <class Fn>
void for_each_polyline_span(const grid_spec& g, std::span<const vec2> points, double width, Fn&& fn,
                            scanline_scratch& s) {
    g.validate();
    if (points.empty()) throw invalid_argument("for_each_polyline_span: the polyline has no points");
    require_non_negative(width, "for_each_polyline_span: width");
    for (const vec2& p : points) detail::check_vertex(g, p, "for_each_polyline_span");
    const double rad = 0.5 * width;
    s.spans.clear();
    auto collect = [&](int r, int c0, int c1) { s.spans.push_back({r, c0, c1}); };
    if (points.size() == 1) detail::capsule_rows(g, points[0], points[0], rad, collect);
    for (std::size_t i = 0; i + 1 < points.size(); ++i) detail::capsule_rows(g, points[i], points[i + 1], rad, collect);
    std::sort(s.spans.begin(), s.spans.end(), [](const detail::row_span& a, const detail::row_span& b) {
        return a.row != b.row ? a.row < b.row : a.c0 < b.c0;
    });
    std::size_t i = 0;
    while (i < s.spans.size()) {
        detail::row_span cur = s.spans[i++];
        while (i < s.spans.size() && s.spans[i].row == cur.row && s.spans[i].c0 <= cur.c1)
            cur.c1 = std::max(cur.c1, s.spans[i++].c1);
        fn(cur.row, cur.c0, cur.c1);
    }
}

/// for_each_polyline_span with this thread's scratch.
template <class Fn>
void for_each_polyline_span(const grid_spec& g, std::span<const vec2> points, double width, Fn&& fn) {
    detail::with_thread_scratch([&](scanline_scratch& s) { for_each_polyline_span(g, points, width, fn, s); });
}

/// Like for_each_polyline_span but without merging: the spans of consecutive segments may overlap
/// (a cell may be reported more than once), in no particular order. Cheaper; for idempotent writes
/// (raster_op::assign, raster_op::max). Same checks.
template <class Fn>
void for_each_polyline_span_overlapping(const grid_spec& g, std::span<const vec2> points, double width, Fn&& fn) {
    g.validate();
    if (points.empty()) throw invalid_argument("for_each_polyline_span: the polyline has no points");
    require_non_negative(width, "for_each_polyline_span: width");
    for (const vec2& p : points) detail::check_vertex(g, p, "for_each_polyline_span");
    const double rad = 0.5 * width;
    if (points.size() == 1) detail::capsule_rows(g, points[0], points[0], rad, fn);
    for (std::size_t i = 0; i + 1 < points.size(); ++i) detail::capsule_rows(g, points[i], points[i + 1], rad, fn);
}

// ---------------------------------------------------------------------------------------------------
// Writing into images: `image` is a row-major H x W float image of the grid (index r * cols + c) and
// must have exactly grid.cells() elements. Each function returns the number of cells it wrote.

/// Fills the polygon (see for_each_polygon_span) with `value` combined by `op`.
inline std::size_t fill_polygon(const grid_spec& g, std::span<const vec2> polygon, std::span<float> image, float value,
                                raster_op op, scanline_scratch& s) {
    detail::check_image(g, image, "fill_polygon");
    detail::check_value(value, "fill_polygon");
    std::size_t n = 0;
    for_each_polygon_span(
        g, polygon,
        [&](int r, int c0, int c1) {
            detail::write_run(image.data() + g.index(r, c0), c1 - c0, value, op);
            n += static_cast<std::size_t>(c1 - c0);
        },
        s);
    return n;
}

/// fill_polygon with this thread's scratch.
inline std::size_t fill_polygon(const grid_spec& g, std::span<const vec2> polygon, std::span<float> image, float value,
                                raster_op op = raster_op::assign) {
    return detail::with_thread_scratch([&](scanline_scratch& s) { return fill_polygon(g, polygon, image, value, op, s); });
}

/// Fills the closed oriented box (see for_each_box_span) with `value` combined by `op`.
inline std::size_t fill_box(const grid_spec& g, const pose2& center, double length, double width,
                            std::span<float> image, float value, raster_op op = raster_op::assign) {
    g.validate();
    detail::check_image(g, image, "fill_box");
    detail::check_value(value, "fill_box");
    std::size_t n = 0;
    for_each_box_span(g, center, length, width, [&](int r, int c0, int c1) {
        detail::write_run(image.data() + g.index(r, c0), c1 - c0, value, op);
        n += static_cast<std::size_t>(c1 - c0);
    });
    return n;
}

/// Draws the polyline of the given width (see for_each_polyline_span) with `value` combined by `op`.
/// For assign and max the (cheaper) overlapping spans are used; add merges them so each cell is
/// added once. The count is of distinct cells for add, of cell writes otherwise.
inline std::size_t draw_polyline(const grid_spec& g, std::span<const vec2> points, double width,
                                 std::span<float> image, float value, raster_op op, scanline_scratch& s) {
    detail::check_image(g, image, "draw_polyline");
    detail::check_value(value, "draw_polyline");
    std::size_t n = 0;
    auto write = [&](int r, int c0, int c1) {
        detail::write_run(image.data() + g.index(r, c0), c1 - c0, value, op);
        n += static_cast<std::size_t>(c1 - c0);
    };
    if (op == raster_op::add) for_each_polyline_span(g, points, width, write, s);
    else for_each_polyline_span_overlapping(g, points, width, write);
    return n;
}

/// draw_polyline with this thread's scratch.
inline std::size_t draw_polyline(const grid_spec& g, std::span<const vec2> points, double width,
                                 std::span<float> image, float value, raster_op op = raster_op::assign) {
    return detail::with_thread_scratch(
        [&](scanline_scratch& s) { return draw_polyline(g, points, width, image, value, op, s); });
}

}  // namespace hype
