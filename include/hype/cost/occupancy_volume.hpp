#pragma once
/// \file
/// An owning occupancy volume: T grids of occupancy probabilities in the layout of occupancy_view
/// (step-major, then row-major). Occupancy models write into it; cost volumes read it through view().
///
/// The volume remembers, for every step and row, the range of columns written since the last clear,
/// so that clear() zeroes only those cells: a 30 x 400 x 400 volume is 19 MB, and zeroing all of it
/// every planning cycle would cost milliseconds, while predictions touch a small part of it. Writes
/// through row() are tracked span by span; the mutable step() and data() accessors mark the whole
/// step (or volume) as written.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"
#include "hype/cost/grid_cost.hpp"

namespace hype {

class occupancy_volume {
public:
    occupancy_volume() = default;
    occupancy_volume(const grid_spec& grid, std::size_t steps) { reset(grid, steps); }

    /// Resizes to `steps` grids of `grid` and zeroes them (keeps the capacity).
    void reset(const grid_spec& grid, std::size_t steps) {
        grid.validate();
        grid_ = grid;
        steps_ = steps;
        data_.assign(steps * grid.cells(), 0.0f);
        dirty_lo_.assign(steps * static_cast<std::size_t>(grid.rows), grid.cols);
        dirty_hi_.assign(steps * static_cast<std::size_t>(grid.rows), 0);
    }

    /// Zeroes every cell written since the last clear (or reset), and only those.
    void clear() noexcept {
        const std::size_t cols = static_cast<std::size_t>(grid_.cols);
        for (std::size_t k = 0; k < dirty_lo_.size(); ++k) {
            const int lo = dirty_lo_[k], hi = dirty_hi_[k];
            if (hi > lo) std::memset(data_.data() + k * cols + static_cast<std::size_t>(lo), 0, sizeof(float) * static_cast<std::size_t>(hi - lo));
            dirty_lo_[k] = grid_.cols;
            dirty_hi_[k] = 0;
        }
    }

    /// Makes this volume equal to `other` (same grid and steps required), copying only what either has
    /// written since its last clear.
    void assign(const occupancy_volume& other) {
        if (other.grid_ != grid_ || other.steps_ != steps_)
            throw invalid_argument("occupancy_volume::assign: grids or step counts differ");
        clear();
        const std::size_t cols = static_cast<std::size_t>(grid_.cols);
        for (std::size_t k = 0; k < dirty_lo_.size(); ++k) {
            const int lo = other.dirty_lo_[k], hi = other.dirty_hi_[k];
            if (hi <= lo) continue;
            std::memcpy(data_.data() + k * cols + static_cast<std::size_t>(lo),
                        other.data_.data() + k * cols + static_cast<std::size_t>(lo),
                        sizeof(float) * static_cast<std::size_t>(hi - lo));
            dirty_lo_[k] = lo;
            dirty_hi_[k] = hi;
        }
    }

    [[nodiscard]] const grid_spec& grid() const noexcept { return grid_; }
    [[nodiscard]] std::size_t steps() const noexcept { return steps_; }
    [[nodiscard]] occupancy_view view() const noexcept { return {data_.data(), steps_, grid_}; }
    [[nodiscard]] std::span<const float> data() const noexcept { return data_; }
    /// Mutable access to everything: marks the whole volume as written.
    [[nodiscard]] std::span<float> data() noexcept {
        std::fill(dirty_lo_.begin(), dirty_lo_.end(), 0);
        std::fill(dirty_hi_.begin(), dirty_hi_.end(), grid_.cols);
        return data_;
    }

    /// The grid of future step t (1-based). The mutable overload marks the whole step as written.
    [[nodiscard]] std::span<float> step(std::size_t t) {
        check(t);
        const std::size_t rows = static_cast<std::size_t>(grid_.rows);
        std::fill(dirty_lo_.begin() + static_cast<std::ptrdiff_t>((t - 1) * rows),
                  dirty_lo_.begin() + static_cast<std::ptrdiff_t>(t * rows), 0);
        std::fill(dirty_hi_.begin() + static_cast<std::ptrdiff_t>((t - 1) * rows),
                  dirty_hi_.begin() + static_cast<std::ptrdiff_t>(t * rows), grid_.cols);
        return std::span<float>(data_).subspan((t - 1) * grid_.cells(), grid_.cells());
    }
    [[nodiscard]] std::span<const float> step(std::size_t t) const {
        check(t);
        return std::span<const float>(data_).subspan((t - 1) * grid_.cells(), grid_.cells());
    }
    [[nodiscard]] float at(std::size_t t, int r, int c) const { return step(t)[grid_.index(r, c)]; }

    /// Pointer to cell (t, r, 0) for writing columns [c0, c1) of row r at step t (all inside the grid);
    /// records the span as written. Unchecked beyond debug assertions: the caller clips to the grid.
    [[nodiscard]] float* row(std::size_t t, int r, int c0, int c1) noexcept {
        const std::size_t k = (t - 1) * static_cast<std::size_t>(grid_.rows) + static_cast<std::size_t>(r);
        dirty_lo_[k] = std::min(dirty_lo_[k], c0);
        dirty_hi_[k] = std::max(dirty_hi_[k], c1);
        return data_.data() + k * static_cast<std::size_t>(grid_.cols);
    }

    /// Raises the occupancy of every cell whose centre lies within `radius` of (x, y) at step t to at
    /// least `p` (cells off the grid are ignored). A simple way to build synthetic scenes.
    void add_disk(std::size_t t, double x, double y, double radius, float p) {
        check(t);
        const int r0 = std::max(0, grid_.row_of(y - radius)), r1 = std::min(grid_.rows - 1, grid_.row_of(y + radius));
        const int c0 = std::max(0, grid_.col_of(x - radius)), c1 = std::min(grid_.cols - 1, grid_.col_of(x + radius));
        for (int r = r0; r <= r1; ++r) {
            float* rowp = row(t, r, c0, c1 + 1);
            for (int c = c0; c <= c1; ++c) {
                const double dx = grid_.col_center(c) - x, dy = grid_.row_center(r) - y;
                if (dx * dx + dy * dy <= radius * radius) rowp[c] = std::max(rowp[c], p);
            }
        }
    }

    /// Sum of the occupancy of step t times the cell area: the expected occupied area in m^2.
    [[nodiscard]] double mass(std::size_t t) const {
        double m = 0.0;
        for (float v : step(t)) m += v;
        return m * grid_.cell_area();
    }

    /// Number of cells currently marked as written (for diagnostics and tests).
    [[nodiscard]] std::size_t written_cells() const noexcept {
        std::size_t n = 0;
        for (std::size_t k = 0; k < dirty_lo_.size(); ++k)
            if (dirty_hi_[k] > dirty_lo_[k]) n += static_cast<std::size_t>(dirty_hi_[k] - dirty_lo_[k]);
        return n;
    }

private:
    void check(std::size_t t) const {
        if (t < 1 || t > steps_)
            throw invalid_argument("occupancy_volume: step " + std::to_string(t) + " outside [1, " +
                                   std::to_string(steps_) + "]");
    }
    grid_spec grid_{};
    std::size_t steps_ = 0;
    std::vector<float> data_;
    std::vector<int> dirty_lo_, dirty_hi_;  // per (step, row): written columns [lo, hi)
};

}  // namespace hype
