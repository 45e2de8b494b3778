#pragma once
/// \file
/// A raster (PNG) canvas with the drawing interface of viz::svg_canvas: polygons, polylines, boxes,
/// circles and RGBA images in metric coordinates (y up), alpha-blended into an RGB image, so that the
/// scene helpers of viz/svg.hpp draw into either (they are templates over the canvas). Shapes are filled
/// by the rasterization primitives of hype/raster (a pixel is covered when its center is); strokes are
/// polylines `stroke_width` pixels wide, solid (dash patterns are drawn solid). Text is not rendered: a
/// PNG is for looking at, the SVG twin carries the labels.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/grid.hpp"
#include "hype/raster/rasterize.hpp"
#include "hype/viz/png.hpp"
#include "hype/viz/svg.hpp"

namespace hype::viz {

class raster_canvas {
public:
    /// An image of the metric rectangle `view` at `pixels_per_meter`, white (at most 4096 pixels a side).
    explicit raster_canvas(const aabb& view, double pixels_per_meter = 8.0) : view_(view) {
        if (view.empty()) throw invalid_argument("raster_canvas: empty view");
        hype::require_positive(pixels_per_meter, "raster_canvas: pixels_per_meter");
        const double w = std::ceil((view.max.x() - view.min.x()) * pixels_per_meter);
        const double h = std::ceil((view.max.y() - view.min.y()) * pixels_per_meter);
        if (!(w >= 1.0 && h >= 1.0 && w <= 4096.0 && h <= 4096.0))
            throw invalid_argument("raster_canvas: the image would be " + std::to_string(w) + " x " + std::to_string(h) +
                                   " pixels (at most 4096 a side)");
        grid_.cols = static_cast<int>(w);
        grid_.rows = static_cast<int>(h);
        grid_.resolution = 1.0 / pixels_per_meter;
        grid_.x_min = view.min.x();
        grid_.y_min = view.min.y();
        rgb_.assign(grid_.cells() * 3, 255);
    }

    void polygon(std::span<const vec2> pts, const style& s) {
        std::uint8_t c[3];
        if (pts.size() >= 3 && detail::parse_color(s.fill, c))
            for_each_polygon_span(grid_, pts, [&](int r, int c0, int c1) { blend_span(r, c0, c1, c, s.opacity); });
        if (!pts.empty()) {
            closed_.assign(pts.begin(), pts.end());
            closed_.push_back(pts.front());
            stroke(closed_, s);
        }
    }
    void polyline(std::span<const vec2> pts, const style& s) {
        std::uint8_t c[3];
        if (pts.size() >= 3 && detail::parse_color(s.fill, c))
            for_each_polygon_span(grid_, pts, [&](int r, int c0, int c1) { blend_span(r, c0, c1, c, s.opacity); });
        stroke(pts, s);
    }
    void box(const pose2& center, double length, double width, const style& s) {
        const auto c = box_corners(center, length, width);
        polygon(c, s);
    }
    void circle(const vec2& c, double radius_m, const style& s) {
        std::uint8_t col[3];
        if (detail::parse_color(s.fill, col)) {
            const vec2 one[1] = {c};
            for_each_polyline_span(grid_, one, 2.0 * radius_m, [&](int r, int c0, int c1) { blend_span(r, c0, c1, col, s.opacity); });
        }
    }
    /// Text is not rendered in a PNG (see the file comment).
    void text(const vec2&, const std::string&, double = 12.0, const std::string& = "#000000") {}
    /// An RGBA image covering the metric rectangle `where` (row 0 at the top), blended pixel by pixel
    /// (nearest sample) with `opacity` times its alpha.
    void image(std::span<const std::uint8_t> rgba, int w, int h, const aabb& where, double opacity = 1.0) {
        if (w <= 0 || h <= 0 || rgba.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4)
            throw invalid_argument("raster_canvas::image: the pixel buffer does not match its size");
        const double sx = static_cast<double>(w) / (where.max.x() - where.min.x());
        const double sy = static_cast<double>(h) / (where.max.y() - where.min.y());
        for (int r = 0; r < grid_.rows; ++r) {
            const double y = grid_.row_center(r);
            const int ir = static_cast<int>(std::floor((where.max.y() - y) * sy));
            if (ir < 0 || ir >= h) continue;
            for (int col = 0; col < grid_.cols; ++col) {
                const double x = grid_.col_center(col);
                const int ic = static_cast<int>(std::floor((x - where.min.x()) * sx));
                if (ic < 0 || ic >= w) continue;
                const std::uint8_t* p = &rgba[(static_cast<std::size_t>(ir) * static_cast<std::size_t>(w) + static_cast<std::size_t>(ic)) * 4];
                if (p[3] == 0) continue;
                blend(r, col, p, opacity * p[3] / 255.0);
            }
        }
    }

    [[nodiscard]] const aabb& view() const noexcept { return view_; }
    [[nodiscard]] int width() const noexcept { return grid_.cols; }
    [[nodiscard]] int height() const noexcept { return grid_.rows; }
    /// RGB pixels, rows top to bottom.
    [[nodiscard]] std::span<const std::uint8_t> pixels() const noexcept { return rgb_; }
    [[nodiscard]] std::vector<std::uint8_t> png() const { return encode_png(rgb_, grid_.cols, grid_.rows, 3); }
    void save(const std::filesystem::path& path) const { write_file(path, png()); }

private:
    void stroke(std::span<const vec2> pts, const style& s) {
        std::uint8_t c[3];
        if (pts.empty() || s.stroke_width <= 0.0 || !detail::parse_color(s.stroke, c)) return;
        // A stroke of w pixels is w pixel sizes wide; thinner ones are drawn one pixel wide.
        const double w = std::max(1.0, s.stroke_width) * grid_.resolution;
        for_each_polyline_span(grid_, pts, w, [&](int r, int c0, int c1) { blend_span(r, c0, c1, c, s.opacity); });
    }
    void blend_span(int r, int c0, int c1, const std::uint8_t c[3], double a) {
        for (int col = c0; col < c1; ++col) blend(r, col, c, a);
    }
    // Grid row r is y-up; image rows are top to bottom.
    void blend(int r, int col, const std::uint8_t c[3], double a) {
        a = std::clamp(a, 0.0, 1.0);
        std::uint8_t* p = &rgb_[(static_cast<std::size_t>(grid_.rows - 1 - r) * static_cast<std::size_t>(grid_.cols) +
                                 static_cast<std::size_t>(col)) * 3];
        for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::lround((1.0 - a) * p[k] + a * c[k]));
    }

    aabb view_;
    grid_spec grid_{};
    std::vector<std::uint8_t> rgb_;
    std::vector<vec2> closed_;
};

}  // namespace hype::viz
