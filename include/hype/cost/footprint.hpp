#pragma once
/// \file
/// The ego-shaped kernel W_ego: the vehicle's oriented box, and precomputed tables of the grid cells
/// whose centers it covers (the exact scan conversion is hype::for_each_box_row, grid/box_scan.hpp).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/math.hpp"
#include "hype/core/types.hpp"
#include "hype/grid/box_scan.hpp"

namespace hype {

/// The vehicle's box. Its center lies `center_offset` meters ahead of the state's reference point along
/// the heading (e.g. half the wheelbase plus the rear overhang difference when the state is the rear
/// axle; 0 when states already describe the box center).
struct vehicle_footprint {
    double length = default_ego_length;  ///< m, along the heading
    double width = default_ego_width;    ///< m
    double center_offset = 0.0;  ///< m, box center ahead of the reference point

    void validate() const {
        require_positive(length, "vehicle_footprint.length");
        require_positive(width, "vehicle_footprint.width");
        require_finite(center_offset, "vehicle_footprint.center_offset");
    }

    /// Pose of the box center for a reference pose.
    [[nodiscard]] pose2 center(const pose2& reference) const noexcept {
        if (center_offset == 0.0) return reference;
        return {reference.x + center_offset * std::cos(reference.heading),
                reference.y + center_offset * std::sin(reference.heading), reference.heading};
    }
    [[nodiscard]] double area() const noexcept { return length * width; }
};

/// Precomputed footprint patterns: the cell set of the box for quantized poses.
///
/// The box center is quantized to 1/`subcells` of a cell in x and y and the heading to one of
/// `heading_bins` bins; for each combination the table stores the row spans of the covered cells
/// relative to the cell containing the center (the anchor), and the moments of those cells about the
/// quantized center (count, first and second moments), which give quadratic terms in closed form.
/// A table may also hold, per pattern, the spans of an inner box (the footprint shrunk by `inner_inset`
/// on each side, for the contact term of the grid cost). `heading_bins` and `subcells` must be powers of two. Defaults: 256 heading bins (1.4 degrees) and 4 x 4 sub-cell offsets (a quarter cell), i.e. the
/// pattern's center is within res / 8 of the true one in x and y and its heading within 0.7 degrees.
class footprint_table {
public:
    struct span {
        std::int16_t dr;      ///< row relative to the anchor
        std::int16_t c0, c1;  ///< half-open column range relative to the anchor
    };
    struct pattern {
        std::uint32_t first = 0;  ///< index of the first span
        std::uint32_t count = 0;  ///< number of spans
        std::uint32_t inner_first = 0;  ///< index of the first span of the inner box (see inner_inset)
        std::uint32_t inner_count = 0;  ///< number of spans of the inner box (0 without one)
        double n = 0.0;           ///< number of cells
        double sx = 0.0, sy = 0.0;  ///< sum of (cell center - quantized center), m
        double s2 = 0.0;            ///< sum of |cell center - quantized center|^2, m^2
        int dr_min = 0, dr_max = -1;  ///< rows covered, relative to the anchor (inclusive)
        int dc_min = 0, dc_max = -1;  ///< columns covered, relative to the anchor (inclusive)
    };
    /// A pose resolved against the table: the anchor cell, the pattern and the quantized center (m).
    struct lookup {
        int row, col;
        const pattern* pat;
        double qx, qy;
    };

    footprint_table() = default;
    /// `inner_inset` >= 0 also stores, for each pattern, the spans of the box shrunk by that much on each
    /// side (same quantized center and heading, so its cells are a subset of the pattern's); < 0: none.
    footprint_table(double length, double width, double resolution, int heading_bins = 256, int subcells = 4,
                    double inner_inset = -1.0) {
        require_positive(length, "footprint_table: length");
        require_positive(width, "footprint_table: width");
        require_positive(resolution, "footprint_table: resolution");
        require(std::hypot(length, width) / resolution < 16000.0,
                "footprint_table: the footprint spans too many cells");
        require(heading_bins >= 4 && heading_bins <= 4096 && (heading_bins & (heading_bins - 1)) == 0,
                "footprint_table: heading_bins must be a power of two in [4, 4096]");
        require(subcells >= 1 && subcells <= 16 && (subcells & (subcells - 1)) == 0,
                "footprint_table: subcells must be a power of two in [1, 16]");
        require(std::isfinite(inner_inset) && (inner_inset < 0.0 || (length - 2.0 * inner_inset > 0.0 &&
                                                                             width - 2.0 * inner_inset > 0.0)),
                "footprint_table: inner_inset must leave a box");
        inner_inset_ = inner_inset < 0.0 ? -1.0 : inner_inset;
        res_ = resolution;
        inv_res_ = 1.0 / resolution;
        max_cells_ = max_footprint_distance / resolution;
        bins_ = heading_bins;
        while ((1 << log2_sub_) < subcells) ++log2_sub_;
        bins_per_radian_ = heading_bins / (2.0 * std::numbers::pi);
        sub_ = subcells;
        length_ = length;
        width_ = width;
        grid_spec unit;  // anchor cell (0, 0) has its lower-left corner at the origin
        unit.resolution = resolution;
        unit.x_min = 0.0;
        unit.y_min = 0.0;
        patterns_.resize(static_cast<std::size_t>(bins_) * sub_ * sub_);
        for (int h = 0; h < bins_; ++h)
            for (int sy = 0; sy < sub_; ++sy)
                for (int sx = 0; sx < sub_; ++sx) {
                    pattern& p = patterns_[index(h, sx, sy)];
                    p.first = static_cast<std::uint32_t>(spans_.size());
                    const double qx = (sx + 0.5) / sub_ * res_, qy = (sy + 0.5) / sub_ * res_;
                    for_each_box_row(unit, {qx, qy, h * (2.0 * std::numbers::pi / bins_)}, length, width,
                                     [&](int r, int c0, int c1) {
                                         if (p.dr_max < p.dr_min) {
                                             p.dr_min = p.dr_max = r;
                                             p.dc_min = c0;
                                             p.dc_max = c1 - 1;
                                         }
                                         p.dr_min = std::min(p.dr_min, r);
                                         p.dr_max = std::max(p.dr_max, r);
                                         p.dc_min = std::min(p.dc_min, c0);
                                         p.dc_max = std::max(p.dc_max, c1 - 1);
                                         spans_.push_back({static_cast<std::int16_t>(r), static_cast<std::int16_t>(c0),
                                                           static_cast<std::int16_t>(c1)});
                                         const double dy = unit.row_center(r) - qy;
                                         for (int c = c0; c < c1; ++c) {
                                             const double dx = unit.col_center(c) - qx;
                                             p.n += 1.0;
                                             p.sx += dx;
                                             p.sy += dy;
                                             p.s2 += dx * dx + dy * dy;
                                         }
                                     });
                    p.count = static_cast<std::uint32_t>(spans_.size()) - p.first;
                    p.inner_first = static_cast<std::uint32_t>(spans_.size());
                    if (inner_inset_ >= 0.0)
                        for_each_box_row(unit, {qx, qy, h * (2.0 * std::numbers::pi / bins_)}, length - 2.0 * inner_inset_,
                                         width - 2.0 * inner_inset_, [&](int r, int c0, int c1) {
                                             spans_.push_back({static_cast<std::int16_t>(r), static_cast<std::int16_t>(c0),
                                                               static_cast<std::int16_t>(c1)});
                                         });
                    p.inner_count = static_cast<std::uint32_t>(spans_.size()) - p.inner_first;
                }
    }

    [[nodiscard]] bool empty() const noexcept { return patterns_.empty(); }
    [[nodiscard]] double resolution() const noexcept { return res_; }
    [[nodiscard]] double length() const noexcept { return length_; }
    [[nodiscard]] double width() const noexcept { return width_; }
    [[nodiscard]] int heading_bins() const noexcept { return bins_; }
    [[nodiscard]] int subcells() const noexcept { return sub_; }
    /// The inset of the inner box whose spans the patterns hold (-1: none).
    [[nodiscard]] double inner_inset() const noexcept { return inner_inset_; }
    [[nodiscard]] const span* spans() const noexcept { return spans_.data(); }

    /// Resolves the box center `c` on grid `g` (whose resolution must equal the table's). Throws
    /// hype::invalid_argument for NaN or poses farther than max_footprint_distance.
    [[nodiscard]] lookup find(const grid_spec& g, const pose2& c) const {
        const double fx = (c.x - g.x_min) * inv_res_, fy = (c.y - g.y_min) * inv_res_;
        const double hb = c.heading * bins_per_radian_;
        if (!(std::abs(fx) < max_cells_ && std::abs(fy) < max_cells_ && std::abs(hb) < 1e9)) [[unlikely]]
            bad_pose(c);
        // Quarter cells (for subcells = 4): one floor gives the anchor cell and the sub-cell offset.
        const int qx = floor_to_int(fx * sub_), qy = floor_to_int(fy * sub_);
        const int col = qx >> log2_sub_, row = qy >> log2_sub_;  // arithmetic shift: floor for negatives too
        const int sx = qx & (sub_ - 1), sy = qy & (sub_ - 1);
        const int h = floor_to_int(hb + 0.5) & (bins_ - 1);  // bins_ is a power of two
        lookup out;
        out.row = row;
        out.col = col;
        out.pat = &patterns_[index(h, sx, sy)];
        out.qx = g.x_min + (col + (sx + 0.5) / sub_) * res_;
        out.qy = g.y_min + (row + (sy + 0.5) / sub_) * res_;
        return out;
    }

private:
    [[noreturn, gnu::noinline, gnu::cold]] static void bad_pose(const pose2& c) {
        throw invalid_argument("footprint_table: pose (" + std::to_string(c.x) + ", " + std::to_string(c.y) + ", " +
                               std::to_string(c.heading) + ") is NaN or too far from the grid");
    }

    [[nodiscard]] std::size_t index(int h, int sx, int sy) const noexcept {
        return (static_cast<std::size_t>(h) * sub_ + static_cast<std::size_t>(sy)) * sub_ + static_cast<std::size_t>(sx);
    }

    double res_ = 0.0, inv_res_ = 0.0, max_cells_ = 0.0, bins_per_radian_ = 0.0, length_ = 0.0, width_ = 0.0;
    double inner_inset_ = -1.0;
    int bins_ = 0, sub_ = 0, log2_sub_ = 0;
    std::vector<pattern> patterns_;
    std::vector<span> spans_;
};

}  // namespace hype
