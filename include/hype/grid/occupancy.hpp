#pragma once
/// \file
/// Occupancy volumes: T grids of occupancy probabilities in [0, 1], one per future step t = 1..T.
///
/// `occupancy_view` is the non-owning view that cost volumes and pictures read; `occupancy_volume` is
/// the owning, write-tracked volume that occupancy models write into. Both are a grid_stack (view) whose
/// layer t - 1 holds step t.

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <utility>

#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"
#include "hype/grid/grid_stack.hpp"

namespace hype {

/// A non-owning view of an occupancy volume: `steps()` grids of `grid()`, step-major then row-major:
/// cell (r, c) of future step t is at data()[((t - 1) * rows + r) * cols + c]. The data must outlive
/// the view and its copies (e.g. one bound to a grid cost).
class occupancy_view {
public:
    occupancy_view() = default;
    occupancy_view(const float* data, std::size_t steps, const grid_spec& grid) noexcept : v_{data, steps, grid} {}
    explicit occupancy_view(const grid_stack_view& layers) noexcept : v_(layers) {}

    [[nodiscard]] const float* data() const noexcept { return v_.data; }
    [[nodiscard]] std::size_t steps() const noexcept { return v_.layers; }
    [[nodiscard]] const grid_spec& grid() const noexcept { return v_.grid; }
    [[nodiscard]] std::size_t size() const noexcept { return v_.size(); }
    /// The grid of future step t (1-based), unchecked.
    [[nodiscard]] std::span<const float> step(std::size_t t) const noexcept { return v_.layer(t - 1); }
    /// Occupancy at future step t (1-based), row r, column c (all inside), unchecked.
    [[nodiscard]] float at(std::size_t t, int r, int c) const noexcept { return v_.at(t - 1, r, c); }
    /// The same data as layers numbered from 0.
    [[nodiscard]] const grid_stack_view& layers() const noexcept { return v_; }

private:
    grid_stack_view v_{};
};

/// An owning occupancy volume. Occupancy models write into it (row() span by span, or whole steps with
/// mutable_step()); cost volumes read it through view(). clear() zeroes only what was written (see
/// grid_stack).
class occupancy_volume {
public:
    occupancy_volume() = default;
    occupancy_volume(const grid_spec& grid, std::size_t steps) { reset(grid, steps); }

    /// Resizes to `steps` grids of `grid` and zeroes them (keeps the capacity).
    void reset(const grid_spec& grid, std::size_t steps) { s_.reset(steps, grid); }
    /// Zeroes every cell written since the last clear (or reset), and only those.
    void clear() noexcept { s_.clear(); }
    /// Makes this volume equal to `other` (same grid and steps required), copying only what either has
    /// written since its last clear.
    void assign(const occupancy_volume& other) {
        if (other.grid() != grid() || other.steps() != steps())
            throw invalid_argument("occupancy_volume::assign: grids or step counts differ");
        s_.assign(other.s_);
    }

    [[nodiscard]] const grid_spec& grid() const noexcept { return s_.grid(); }
    [[nodiscard]] std::size_t steps() const noexcept { return s_.layers(); }
    [[nodiscard]] occupancy_view view() const noexcept { return occupancy_view(s_.view()); }
    /// Everything, read-only (step-major).
    [[nodiscard]] std::span<const float> data() const noexcept { return s_.data(); }
    /// Everything, writable: marks the whole volume as written.
    [[nodiscard]] std::span<float> mutable_data() noexcept { return s_.mutable_data(); }
    /// The grid of future step t (1-based), read-only. Throws if t is outside [1, steps()].
    [[nodiscard]] std::span<const float> step(std::size_t t) const {
        check(t);
        return s_.layer(t - 1);
    }
    /// The grid of future step t, writable: marks the whole step as written.
    [[nodiscard]] std::span<float> mutable_step(std::size_t t) {
        check(t);
        return s_.mutable_layer(t - 1);
    }
    /// Occupancy at step t, row r, column c (checked step, unchecked cell).
    [[nodiscard]] float at(std::size_t t, int r, int c) const { return step(t)[grid().index(r, c)]; }

    /// Pointer to cell (t, r, 0) for writing columns [c0, c1) of row r at step t, which it records.
    /// Unchecked: all inside the grid (the caller clips). Different rows may be written concurrently.
    [[nodiscard]] float* row(std::size_t t, int r, int c0, int c1) noexcept { return s_.row(t - 1, r, c0, c1); }

    /// Raises the occupancy of every cell whose center lies within `radius` of (x, y) at step t to at
    /// least `p` (cells off the grid are ignored). A simple way to build synthetic scenes.
    void add_disk(std::size_t t, double x, double y, double radius, float p) {
        check(t);
        const grid_spec& g = grid();
        const int r0 = std::max(0, g.row_of(y - radius)), r1 = std::min(g.rows - 1, g.row_of(y + radius));
        const int c0 = std::max(0, g.col_of(x - radius)), c1 = std::min(g.cols - 1, g.col_of(x + radius));
        for (int r = r0; r <= r1; ++r) {
            float* rowp = row(t, r, c0, c1 + 1);
            for (int c = c0; c <= c1; ++c) {
                const double dx = g.col_center(c) - x, dy = g.row_center(r) - y;
                if (dx * dx + dy * dy <= radius * radius) rowp[c] = std::max(rowp[c], p);
            }
        }
    }

    /// Sum of the occupancy of step t times the cell area: the expected occupied area in m^2.
    [[nodiscard]] double mass(std::size_t t) const {
        double m = 0.0;
        for (float v : step(t)) m += v;
        return m * grid().cell_area();
    }

    /// Number of cells currently marked as written (for diagnostics and tests).
    [[nodiscard]] std::size_t written_cells() const noexcept { return s_.written_cells(); }
    /// Columns [first, last) of row r of step t that may hold written cells (first >= last: none);
    /// unchecked: 1 <= t <= steps() and r must lie inside the grid.
    [[nodiscard]] std::pair<int, int> written_columns(std::size_t t, int r) const noexcept { return s_.written_columns(t - 1, r); }

private:
    void check(std::size_t t) const {
        if (t < 1 || t > steps())
            throw invalid_argument("occupancy_volume: step " + std::to_string(t) + " outside [1, " +
                                   std::to_string(steps()) + "]");
    }
    grid_stack s_;
};

}  // namespace hype
