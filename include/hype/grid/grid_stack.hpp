#pragma once
/// \file
/// A stack of float grids that remembers what was written, and a non-owning view of one.
///
/// `grid_stack` holds `layers()` grids of one grid_spec in one contiguous array, layer-major then
/// row-major ([layer][row][col], layers numbered from 0). It remembers, for every (layer, row), the range
/// of columns written since the last clear, so that clear() zeroes only those cells: a 30 x 400 x 400
/// occupancy volume is 19 MB and a 56-channel raster stack 36 MB, and zeroing either every planning
/// cycle would cost milliseconds while a cycle writes a small part of it. occupancy_volume (future steps,
/// numbered from 1) and raster_tensor (channels) are built on it.
///
/// Writing. `row()` and `mark_written()` record one row's column span (calls for different rows may run
/// on different threads at once); `mutable_layer()` and `mutable_data()` record whole layers. Reading
/// goes through the const accessors only (`layer()`, `data()`, `at()`), which record nothing, so reading
/// a non-const stack never marks it written.

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"

namespace hype {

/// A read-only view of a stack of grids: `layers` grids of `grid`, layer-major then row-major. It does
/// not own `data`, which must outlive it.
struct grid_stack_view {
    const float* data = nullptr;
    std::size_t layers = 0;
    grid_spec grid{};

    [[nodiscard]] std::size_t size() const noexcept { return layers * grid.cells(); }
    /// Layer k (0-based), unchecked.
    [[nodiscard]] std::span<const float> layer(std::size_t k) const noexcept {
        return {data + k * grid.cells(), grid.cells()};
    }
    /// Cell (k, r, c), unchecked.
    [[nodiscard]] float at(std::size_t k, int r, int c) const noexcept { return data[k * grid.cells() + grid.index(r, c)]; }
};

class grid_stack {
public:
    /// Most layers a stack may have (a bound on hostile sizes, far above any model's).
    static constexpr std::size_t max_layers = 100'000;

    grid_stack() = default;
    /// `layers` zeroed grids of `grid`. Throws hype::invalid_argument for a bad grid or count.
    grid_stack(std::size_t layers, const grid_spec& grid) { reset(layers, grid); }

    /// Resizes to `layers` grids of `grid` and zeroes everything (keeps the capacity). 0 layers is an
    /// empty stack.
    void reset(std::size_t layers, const grid_spec& grid) {
        grid.validate();
        if (layers > max_layers)
            throw invalid_argument("grid_stack: " + std::to_string(layers) + " layers, at most " +
                                   std::to_string(max_layers));
        grid_ = grid;
        layers_ = layers;
        plane_ = grid.cells();
        data_.assign(layers * plane_, 0.0f);
        col_lo_.assign(layers * static_cast<std::size_t>(grid.rows), grid.cols);
        col_hi_.assign(col_lo_.size(), 0);
    }

    [[nodiscard]] std::size_t layers() const noexcept { return layers_; }
    [[nodiscard]] const grid_spec& grid() const noexcept { return grid_; }
    /// Floats per layer, rows * cols.
    [[nodiscard]] std::size_t layer_size() const noexcept { return plane_; }
    /// Total number of floats.
    [[nodiscard]] std::size_t size() const noexcept { return data_.size(); }
    [[nodiscard]] bool empty() const noexcept { return data_.empty(); }
    [[nodiscard]] grid_stack_view view() const noexcept { return {data_.data(), layers_, grid_}; }

    /// Everything, read-only.
    [[nodiscard]] std::span<const float> data() const noexcept { return data_; }
    /// Layer k, read-only. Throws if k is out of range.
    [[nodiscard]] std::span<const float> layer(std::size_t k) const {
        check(k);
        return {data_.data() + k * plane_, plane_};
    }
    /// Cell (k, r, c), unchecked.
    [[nodiscard]] float at(std::size_t k, int r, int c) const noexcept { return data_[k * plane_ + grid_.index(r, c)]; }

    /// Everything, writable: marks every layer as written.
    [[nodiscard]] std::span<float> mutable_data() noexcept {
        std::fill(col_lo_.begin(), col_lo_.end(), 0);
        std::fill(col_hi_.begin(), col_hi_.end(), grid_.cols);
        return data_;
    }
    /// Layer k, writable: marks it as written. Throws if k is out of range.
    [[nodiscard]] std::span<float> mutable_layer(std::size_t k) {
        check(k);
        const auto rows = static_cast<std::ptrdiff_t>(grid_.rows);
        const auto first = static_cast<std::ptrdiff_t>(k) * rows;
        std::fill(col_lo_.begin() + first, col_lo_.begin() + first + rows, 0);
        std::fill(col_hi_.begin() + first, col_hi_.begin() + first + rows, grid_.cols);
        return {data_.data() + k * plane_, plane_};
    }
    /// Layer k (unchecked), writable, marking nothing: report what you write with mark_written().
    [[nodiscard]] float* raw_layer(std::size_t k) noexcept { return data_.data() + k * plane_; }

    /// Pointer to cell (k, r, 0) for writing columns [c0, c1) of row r, which it records. Unchecked:
    /// k, r, c0 <= c1 must lie inside the stack (the caller clips to the grid).
    [[nodiscard]] float* row(std::size_t k, int r, int c0, int c1) noexcept {
        const std::size_t i = k * static_cast<std::size_t>(grid_.rows) + static_cast<std::size_t>(r);
        col_lo_[i] = std::min(col_lo_[i], c0);
        col_hi_[i] = std::max(col_hi_[i], c1);
        return data_.data() + i * static_cast<std::size_t>(grid_.cols);
    }
    /// Records that cells [c0, c1) of row r of layer k were written. Rows outside the grid and empty
    /// ranges are ignored, columns are clamped to the grid; k must be a valid layer (unchecked).
    void mark_written(std::size_t k, int r, int c0, int c1) noexcept {
        if (r < 0 || r >= grid_.rows || c1 <= c0) return;
        const std::size_t i = k * static_cast<std::size_t>(grid_.rows) + static_cast<std::size_t>(r);
        col_lo_[i] = std::min(col_lo_[i], std::max(c0, 0));
        col_hi_[i] = std::max(col_hi_[i], std::min(c1, grid_.cols));
    }

    /// Rows [first, last) of layer k that hold the written cells (first >= last: none).
    [[nodiscard]] std::pair<int, int> written_rows(std::size_t k) const {
        check(k);
        int first = grid_.rows, last = 0;
        for (int r = 0; r < grid_.rows; ++r) {
            const std::size_t i = k * static_cast<std::size_t>(grid_.rows) + static_cast<std::size_t>(r);
            if (col_hi_[i] > col_lo_[i]) {
                first = std::min(first, r);
                last = r + 1;
            }
        }
        return {first, last};
    }
    /// Columns [first, last) of row r of layer k that may hold written cells (first >= last: none);
    /// unchecked: k and r must lie inside the stack.
    [[nodiscard]] std::pair<int, int> written_columns(std::size_t k, int r) const noexcept {
        const std::size_t i = k * static_cast<std::size_t>(grid_.rows) + static_cast<std::size_t>(r);
        return {col_lo_[i], col_hi_[i]};
    }
    /// Number of cells the next clear() will zero (the tracked extent: at least every cell written).
    [[nodiscard]] std::size_t written_cells() const noexcept {
        std::size_t n = 0;
        for (std::size_t i = 0; i < col_lo_.size(); ++i)
            if (col_hi_[i] > col_lo_[i]) n += static_cast<std::size_t>(col_hi_[i] - col_lo_[i]);
        return n;
    }

    /// Zeroes every cell written since the last clear (or reset), and only those.
    void clear() noexcept { clear_unchecked(0, layers_); }
    /// Zeroes the written cells of layers [first, first + count). Throws if the range is outside the stack.
    void clear_layers(std::size_t first, std::size_t count) {
        if (first > layers_ || count > layers_ - first)
            throw invalid_argument("grid_stack::clear_layers: layers [" + std::to_string(first) + ", " +
                                   std::to_string(first + count) + ") are outside [0, " + std::to_string(layers_) + ")");
        clear_unchecked(first, count);
    }

    /// Makes this stack equal to `other` (same grid and layer count required), copying only what either
    /// has written since its last clear.
    void assign(const grid_stack& other) {
        if (other.grid_ != grid_ || other.layers_ != layers_)
            throw invalid_argument("grid_stack::assign: grids or layer counts differ");
        clear();
        const auto cols = static_cast<std::size_t>(grid_.cols);
        for (std::size_t i = 0; i < col_lo_.size(); ++i) {
            const int lo = other.col_lo_[i], hi = other.col_hi_[i];
            if (hi <= lo) continue;
            std::memcpy(data_.data() + i * cols + static_cast<std::size_t>(lo),
                        other.data_.data() + i * cols + static_cast<std::size_t>(lo),
                        sizeof(float) * static_cast<std::size_t>(hi - lo));
            col_lo_[i] = lo;
            col_hi_[i] = hi;
        }
    }

private:
    void check(std::size_t k) const {
        if (k >= layers_)
            throw invalid_argument("grid_stack: layer " + std::to_string(k) + " is outside [0, " +
                                   std::to_string(layers_) + ")");
    }
    void clear_unchecked(std::size_t first, std::size_t count) noexcept {
        const auto cols = static_cast<std::size_t>(grid_.cols);
        const std::size_t end = (first + count) * static_cast<std::size_t>(grid_.rows);
        for (std::size_t i = first * static_cast<std::size_t>(grid_.rows); i < end; ++i) {
            const int lo = col_lo_[i], hi = col_hi_[i];
            if (hi <= lo) continue;  // untouched rows keep lo = cols, hi = 0
            std::memset(data_.data() + i * cols + static_cast<std::size_t>(lo), 0, sizeof(float) * static_cast<std::size_t>(hi - lo));
            col_lo_[i] = grid_.cols;
            col_hi_[i] = 0;
        }
    }

    grid_spec grid_{};
    std::size_t layers_ = 0;
    std::size_t plane_ = 0;
    std::vector<float> data_;
    std::vector<int> col_lo_, col_hi_;  // per (layer, row): written columns [lo, hi)
};

}  // namespace hype
