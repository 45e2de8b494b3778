#pragma once
/// \file
/// SVG pictures of planning scenes: a small canvas in metric coordinates (y up, as in the ego and world
/// frames), and helpers that draw lanes, agents, trajectories and occupancy (embedded as a PNG heat map)
/// in the ego frame of a planning case.

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <ranges>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "hype/core/concepts.hpp"
#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/types.hpp"
#include "hype/grid/occupancy.hpp"
#include "hype/scene/scene.hpp"
#include "hype/viz/png.hpp"

namespace hype::viz {

/// Text with XML's special characters escaped; control characters (which XML 1.0 mostly forbids)
/// become spaces.
[[nodiscard]] inline std::string xml_escape(std::string_view s) {
    std::string o;
    for (char ch : s) {
        switch (ch) {
            case '<': o += "&lt;"; break;
            case '>': o += "&gt;"; break;
            case '&': o += "&amp;"; break;
            case '"': o += "&quot;"; break;
            default: o += static_cast<unsigned char>(ch) < 0x20 ? ' ' : ch;
        }
    }
    return o;
}

/// Style of a shape: SVG color strings ("#rrggbb", "none", ...), stroke width in pixels, opacity.
struct style {
    std::string fill = "none";
    std::string stroke = "#000000";
    double stroke_width = 1.0;
    double opacity = 1.0;
    std::string dash;  ///< e.g. "4,3"; empty: solid
};

/// An SVG drawing of the metric rectangle `view` at `pixels_per_meter`.
class svg_canvas {
public:
    svg_canvas(const aabb& view, double pixels_per_meter = 8.0) : view_(view), scale_(pixels_per_meter) {
        if (view.empty()) throw invalid_argument("svg_canvas: empty view");
        detail_require_positive(pixels_per_meter);
        width_ = (view.max.x() - view.min.x()) * scale_;
        height_ = (view.max.y() - view.min.y()) * scale_;
        body_ << "<rect x=\"0\" y=\"0\" width=\"" << width_ << "\" height=\"" << height_ << "\" fill=\"#ffffff\"/>\n";
    }

    void polygon(std::span<const vec2> pts, const style& s) { shape("polygon", pts, s); }
    void polyline(std::span<const vec2> pts, const style& s) { shape("polyline", pts, s); }
    void box(const pose2& center, double length, double width, const style& s) {
        const auto c = box_corners(center, length, width);
        polygon(c, s);
    }
    void circle(const vec2& c, double radius_m, const style& s) {
        body_ << "<circle cx=\"" << px(c.x()) << "\" cy=\"" << py(c.y()) << "\" r=\"" << radius_m * scale_ << "\"";
        attrs(s);
        body_ << "/>\n";
    }
    void text(const vec2& at, const std::string& content, double size_px = 12.0, const std::string& color = "#000000") {
        body_ << "<text x=\"" << px(at.x()) << "\" y=\"" << py(at.y()) << "\" font-family=\"sans-serif\" font-size=\""
              << size_px << "\" fill=\"" << color << "\">" << xml_escape(content) << "</text>\n";
    }
    /// An RGBA image covering the metric rectangle `where` (row 0 of the image at the top, i.e. at where.max.y).
    void image(std::span<const std::uint8_t> rgba, int w, int h, const aabb& where, double opacity = 1.0) {
        const auto png = encode_png(rgba, w, h, 4);
        body_ << "<image x=\"" << px(where.min.x()) << "\" y=\"" << py(where.max.y()) << "\" width=\""
              << (where.max.x() - where.min.x()) * scale_ << "\" height=\"" << (where.max.y() - where.min.y()) * scale_
              << "\" opacity=\"" << opacity << "\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" "
              << "href=\"data:image/png;base64," << base64(png) << "\"/>\n";
    }

    [[nodiscard]] std::string str() const {
        std::ostringstream out;
        out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width_ << "\" height=\"" << height_
            << "\" viewBox=\"0 0 " << width_ << " " << height_ << "\">\n"
            << body_.str() << "</svg>\n";
        return out.str();
    }
    void save(const std::filesystem::path& path) const {
        std::ofstream f(path);
        if (!f) throw invalid_argument("cannot open " + path.string() + " for writing");
        f << str();
        if (!f) throw invalid_argument("cannot write " + path.string());
    }

    [[nodiscard]] const aabb& view() const noexcept { return view_; }

private:
    static void detail_require_positive(double v) { hype::require_positive(v, "svg_canvas: pixels_per_meter"); }
    [[nodiscard]] double px(double x) const noexcept { return (x - view_.min.x()) * scale_; }
    [[nodiscard]] double py(double y) const noexcept { return (view_.max.y() - y) * scale_; }
    void shape(const char* tag, std::span<const vec2> pts, const style& s) {
        body_ << "<" << tag << " points=\"";
        char buf[64];
        for (const vec2& p : pts) {
            std::snprintf(buf, sizeof buf, "%.2f,%.2f ", px(p.x()), py(p.y()));
            body_ << buf;
        }
        body_ << "\"";
        attrs(s);
        body_ << "/>\n";
    }
    void attrs(const style& s) {
        body_ << " fill=\"" << s.fill << "\" stroke=\"" << s.stroke << "\" stroke-width=\"" << s.stroke_width << "\"";
        if (s.opacity < 1.0) body_ << " opacity=\"" << s.opacity << "\"";
        if (!s.dash.empty()) body_ << " stroke-dasharray=\"" << s.dash << "\"";
        body_ << " stroke-linejoin=\"round\"";
    }

    aabb view_;
    double scale_;
    double width_ = 0.0, height_ = 0.0;
    std::ostringstream body_;
};

/// The grid's area as a metric rectangle.
[[nodiscard]] inline aabb grid_area(const grid_spec& g) {
    aabb b;
    b.extend({g.x_min, g.y_min});
    b.extend({g.x_max(), g.y_max()});
    return b;
}

namespace detail {

/// Parses "#rrggbb"; false for anything else ("none" included).
[[nodiscard]] inline bool parse_color(const std::string& s, std::uint8_t rgb[3]) noexcept {
    if (s.size() != 7 || s[0] != '#') return false;
    auto hex = [](char ch) -> int {
        if (ch >= '0' && ch <= '9') return ch - '0';
        if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
        if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
        return -1;
    };
    for (int k = 0; k < 3; ++k) {
        const int hi = hex(s[1 + 2 * k]), lo = hex(s[2 + 2 * k]);
        if (hi < 0 || lo < 0) return false;
        rgb[k] = static_cast<std::uint8_t>(16 * hi + lo);
    }
    return true;
}

}  // namespace detail

/// What the scene helpers below draw on: a canvas in metric coordinates with a view and the five
/// primitives (svg_canvas here, raster_canvas in hype/viz/raster_canvas.hpp for PNG pictures).
template <class C>
concept Canvas = requires(C& c, std::span<const vec2> pts, const style& s, const vec2& p, const pose2& b, double d,
                          std::span<const std::uint8_t> rgba, int n, const aabb& where, const std::string& str) {
    { c.view() } -> std::convertible_to<const aabb&>;
    c.polygon(pts, s);
    c.polyline(pts, s);
    c.box(b, d, d, s);
    c.circle(p, d, s);
    c.text(p, str, d, str);
    c.image(rgba, n, n, where, d);
};

/// The scene helpers below are templates over the canvas.

/// Draws the lanes of the map in the ego frame: drivable area, bounds (solid where marked solid or
/// where a bound has no neighbour, dashed otherwise), skipping lanes far from the view.
template <Canvas C>
void draw_lanes(C& canvas, const lane_map& map, const frame2& ego_frame) {
    const aabb& v = canvas.view();
    std::vector<vec2> pts;
    for (const lane& l : map.lanes()) {
        // Cull by the lane's box corners transformed into the ego frame.
        aabb lb;
        for (const vec2& corner : {l.box.min, l.box.max, vec2{l.box.min.x(), l.box.max.y()}, vec2{l.box.max.x(), l.box.min.y()}})
            lb.extend(ego_frame.to_local(corner));
        if (!lb.intersects(v)) continue;
        pts.clear();
        for (const vec2& p : l.polygon) pts.push_back(ego_frame.to_local(p));
        canvas.polygon(pts, {"#e4e4e4", "none", 0.0, 1.0, ""});
    }
    for (const lane& l : map.lanes()) {
        aabb lb;
        for (const vec2& corner : {l.box.min, l.box.max, vec2{l.box.min.x(), l.box.max.y()}, vec2{l.box.max.x(), l.box.min.y()}})
            lb.extend(ego_frame.to_local(corner));
        if (!lb.intersects(v)) continue;
        for (int side = 0; side < 2; ++side) {
            const auto& bound = side == 0 ? l.left : l.right;
            const line_marking m = side == 0 ? l.left_marking : l.right_marking;
            const bool edge = !(side == 0 ? l.left_neighbor : l.right_neighbor).exists();
            pts.clear();
            for (const vec2& p : bound) pts.push_back(ego_frame.to_local(p));
            const bool dashed = m == line_marking::dashed || m == line_marking::broad_dashed || (!edge && m == line_marking::unknown);
            canvas.polyline(pts, {"none", edge ? "#505050" : "#9a9a9a", edge ? 1.5 : 1.0, 1.0, dashed ? "6,5" : ""});
        }
    }
}

/// Draws the agents of the case at its current step (boxes) and the ego (highlighted).
template <Canvas C>
void draw_agents(C& canvas, const planning_case& c) {
    for (std::size_t i : c.others) {
        const agent& a = c.source->agents[i];
        const agent_state* st = a.state_at(c.step);
        if (!st) continue;
        canvas.box(c.ego_frame.to_local(st->pose()), a.length, a.width, {"#6f8fd8", "#1f3f88", 1.0, 0.9, ""});
    }
    const agent& e = c.ego_agent();
    canvas.box({0.0, 0.0, 0.0}, e.length, e.width, {"#f2c230", "#8a6a00", 1.5, 1.0, ""});
}

/// Draws a trajectory given in the ego frame as a polyline with dots at every `mark_every` states.
template <Canvas C, std::ranges::input_range R>
    requires PlanarState<std::ranges::range_value_t<R>>
void draw_trajectory(C& canvas, const R& states, const std::string& color, double width_px = 2.0, int mark_every = 10) {
    std::vector<vec2> pts;
    for (const auto& s : states) pts.push_back({s.x, s.y});
    canvas.polyline(pts, {"none", color, width_px, 1.0, ""});
    for (std::size_t k = 0; k < pts.size(); k += static_cast<std::size_t>(std::max(1, mark_every)))
        canvas.circle(pts[k], 0.25, {color, "none", 0.0, 1.0, ""});
}

/// Draws the occupancy of steps 1..T as one heat map: each cell's color encodes when it is most
/// likely occupied (red early, green mid, blue late) and its opacity the largest probability.
template <Canvas C>
void draw_occupancy(C& canvas, const occupancy_view& occ) {
    const grid_spec& g = occ.grid();
    std::vector<std::uint8_t> rgba(g.cells() * 4, 0);
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            float best = 0.0f;
            std::size_t when = 0;
            for (std::size_t t = 1; t <= occ.steps(); ++t) {
                const float v = occ.at(t, r, c);
                if (v > best) {
                    best = v;
                    when = t;
                }
            }
            if (best <= 0.0f) continue;
            const double f = occ.steps() > 1 ? static_cast<double>(when - 1) / static_cast<double>(occ.steps() - 1) : 0.0;
            const double red = std::max(0.0, 1.0 - 2.0 * f), green = 1.0 - std::abs(2.0 * f - 1.0), blue = std::max(0.0, 2.0 * f - 1.0);
            const std::size_t o = (static_cast<std::size_t>(g.rows - 1 - r) * static_cast<std::size_t>(g.cols) + static_cast<std::size_t>(c)) * 4;
            rgba[o + 0] = static_cast<std::uint8_t>(255.0 * red);
            rgba[o + 1] = static_cast<std::uint8_t>(255.0 * green);
            rgba[o + 2] = static_cast<std::uint8_t>(255.0 * blue);
            rgba[o + 3] = static_cast<std::uint8_t>(std::lround(255.0 * std::min(1.0f, best)));
        }
    canvas.image(rgba, g.cols, g.rows, grid_area(g), 0.85);
}

/// Draws the occupancy of one future step t (1-based) as a heat map in `rgb` ("#rrggbb"), each cell's
/// opacity its probability.
template <Canvas C>
void draw_occupancy_step(C& canvas, const occupancy_view& occ, std::size_t t, const std::string& rgb = "#d62728") {
    if (t < 1 || t > occ.steps()) throw invalid_argument("draw_occupancy_step: step " + std::to_string(t) + " outside the volume");
    std::uint8_t color[3];
    if (!detail::parse_color(rgb, color))
        throw invalid_argument("draw_occupancy_step: color '" + rgb + "' is not #rrggbb");
    const grid_spec& g = occ.grid();
    std::vector<std::uint8_t> rgba(g.cells() * 4, 0);
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const float v = occ.at(t, r, c);
            if (!(v > 0.0f)) continue;
            const std::size_t o = (static_cast<std::size_t>(g.rows - 1 - r) * static_cast<std::size_t>(g.cols) + static_cast<std::size_t>(c)) * 4;
            rgba[o + 0] = color[0];
            rgba[o + 1] = color[1];
            rgba[o + 2] = color[2];
            rgba[o + 3] = static_cast<std::uint8_t>(std::lround(255.0 * std::min(1.0f, v)));
        }
    canvas.image(rgba, g.cols, g.rows, grid_area(g), 0.8);
}

}  // namespace hype::viz
