#pragma once
/// \file
/// The ego-centric raster grid shared by rasterization, occupancy and cost volumes.
///
/// Geometry: the grid lives in the ego frame (ego at the origin, heading +x). Cell (row r, col c)
/// covers x in [x_min + c*res, x_min + (c+1)*res) and y in [y_min + r*res, y_min + (r+1)*res);
/// its center is at (x_min + (c + 0.5) res, y_min + (r + 0.5) res). Rows therefore grow with +y
/// (to the ego's left) and columns with +x (ahead). Grids are stored row-major: index r*cols + c.
/// The paper's default is 400 x 400 cells of 0.25 m with the ego at the center.

#include <cmath>
#include <cstddef>
#include <string>

#include "hype/core/error.hpp"

namespace hype {

struct grid_spec {
    int rows = 400;            ///< cells along y
    int cols = 400;            ///< cells along x
    double resolution = 0.25;  ///< m per cell (square cells)
    double x_min = -50.0;      ///< m, x of the left edge of column 0
    double y_min = -50.0;      ///< m, y of the lower edge of row 0

    /// Throws hype::invalid_argument unless the spec is usable.
    void validate() const {
        if (rows <= 0 || cols <= 0)
            throw invalid_argument("grid_spec: rows and cols must be positive, got " + std::to_string(rows) + " x " +
                                   std::to_string(cols));
        require_positive(resolution, "grid_spec.resolution");
        require_finite(x_min, "grid_spec.x_min");
        require_finite(y_min, "grid_spec.y_min");
    }

    [[nodiscard]] std::size_t cells() const noexcept {
        return static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
    }
    [[nodiscard]] double x_max() const noexcept { return x_min + cols * resolution; }
    [[nodiscard]] double y_max() const noexcept { return y_min + rows * resolution; }
    [[nodiscard]] double cell_area() const noexcept { return resolution * resolution; }
    /// x of the center of column c (c may lie outside the grid).
    [[nodiscard]] double col_center(int c) const noexcept { return x_min + (c + 0.5) * resolution; }
    /// y of the center of row r (r may lie outside the grid).
    [[nodiscard]] double row_center(int r) const noexcept { return y_min + (r + 0.5) * resolution; }
    /// Column containing x (may be outside [0, cols)).
    [[nodiscard]] int col_of(double x) const noexcept {
        return static_cast<int>(std::floor((x - x_min) / resolution));
    }
    /// Row containing y (may be outside [0, rows)).
    [[nodiscard]] int row_of(double y) const noexcept {
        return static_cast<int>(std::floor((y - y_min) / resolution));
    }
    [[nodiscard]] bool contains_cell(int r, int c) const noexcept { return r >= 0 && r < rows && c >= 0 && c < cols; }
    [[nodiscard]] bool contains_point(double x, double y) const noexcept {
        return x >= x_min && x < x_max() && y >= y_min && y < y_max();
    }
    [[nodiscard]] std::size_t index(int r, int c) const noexcept {
        return static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c);
    }

    friend bool operator==(const grid_spec&, const grid_spec&) = default;
};

}  // namespace hype
