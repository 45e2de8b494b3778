#pragma once
/// \file
/// An owning occupancy volume: T grids of occupancy probabilities in the layout of occupancy_view
/// (step-major, then row-major). Occupancy models write into it; cost volumes read it through view().

#include <algorithm>
#include <cmath>
#include <cstddef>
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
    }

    [[nodiscard]] const grid_spec& grid() const noexcept { return grid_; }
    [[nodiscard]] std::size_t steps() const noexcept { return steps_; }
    [[nodiscard]] occupancy_view view() const noexcept { return {data_.data(), steps_, grid_}; }
    [[nodiscard]] std::span<float> data() noexcept { return data_; }
    [[nodiscard]] std::span<const float> data() const noexcept { return data_; }

    /// The grid of future step t (1-based).
    [[nodiscard]] std::span<float> step(std::size_t t) {
        check(t);
        return std::span<float>(data_).subspan((t - 1) * grid_.cells(), grid_.cells());
    }
    [[nodiscard]] std::span<const float> step(std::size_t t) const {
        check(t);
        return std::span<const float>(data_).subspan((t - 1) * grid_.cells(), grid_.cells());
    }
    [[nodiscard]] float at(std::size_t t, int r, int c) const { return step(t)[grid_.index(r, c)]; }

    /// Raises the occupancy of every cell whose centre lies within `radius` of (x, y) at step t to at
    /// least `p` (cells off the grid are ignored). A simple way to build synthetic scenes.
    void add_disk(std::size_t t, double x, double y, double radius, float p) {
        auto s = step(t);
        const int r0 = std::max(0, grid_.row_of(y - radius)), r1 = std::min(grid_.rows - 1, grid_.row_of(y + radius));
        const int c0 = std::max(0, grid_.col_of(x - radius)), c1 = std::min(grid_.cols - 1, grid_.col_of(x + radius));
        for (int r = r0; r <= r1; ++r)
            for (int c = c0; c <= c1; ++c) {
                const double dx = grid_.col_center(c) - x, dy = grid_.row_center(r) - y;
                if (dx * dx + dy * dy <= radius * radius) {
                    float& v = s[grid_.index(r, c)];
                    v = std::max(v, p);
                }
            }
    }

    /// Sum of the occupancy of step t times the cell area: the occupied area in m^2.
    [[nodiscard]] double mass(std::size_t t) const {
        double m = 0.0;
        for (float v : step(t)) m += v;
        return m * grid_.cell_area();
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
};

}  // namespace hype
