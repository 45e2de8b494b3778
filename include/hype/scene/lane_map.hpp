#pragma once
/// \file
/// The road map: lanes with bounds, derived centerlines, topology, speed limits and line markings,
/// the drivable area as the union of lane polygons, and the spatial queries planning needs (which
/// lane a pose is on, the nearest centerline point, is a point drivable), served from a uniform grid
/// index over the lanes' bounding boxes.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"

namespace hype {

enum class line_marking : std::uint8_t { unknown, none, dashed, solid, broad_dashed, broad_solid };

[[nodiscard]] inline std::string_view to_string(line_marking m) noexcept {
    switch (m) {
        case line_marking::none: return "no_marking";
        case line_marking::dashed: return "dashed";
        case line_marking::solid: return "solid";
        case line_marking::broad_dashed: return "broad_dashed";
        case line_marking::broad_solid: return "broad_solid";
        default: return "unknown";
    }
}

/// A lane's neighbour on one side: its id and whether it is driven in the same direction.
struct lane_neighbor {
    std::int64_t id = -1;  ///< -1: none
    bool same_direction = true;
    [[nodiscard]] bool exists() const noexcept { return id >= 0; }
};

/// One lane (a CommonRoad lanelet). Bounds run in the driving direction and have the same number of
/// points; the centerline is their pointwise mean.
struct lane {
    std::int64_t id = 0;
    std::vector<vec2> left, right;  ///< bounds
    std::vector<std::int64_t> predecessors, successors;
    lane_neighbor left_neighbor, right_neighbor;
    std::optional<double> speed_limit;  ///< m/s, if the map has one
    line_marking left_marking = line_marking::unknown, right_marking = line_marking::unknown;
    std::string type;  ///< lanelet type(s) where the file has them (e.g. "urban"), else empty

    // Derived by lane_map::add.
    std::vector<vec2> center;       ///< centerline
    std::vector<double> center_s;   ///< arc length along the centerline
    std::vector<vec2> polygon;      ///< left bound, then the right bound reversed
    aabb box;                       ///< bounding box of the polygon

    [[nodiscard]] double length() const noexcept { return center_s.empty() ? 0.0 : center_s.back(); }
    /// Pose on the centerline at arc length s (clamped).
    [[nodiscard]] pose2 at(double s) const noexcept { return interpolate(center, center_s, s); }
};

/// A point matched to a lane.
struct lane_match {
    std::size_t lane = 0;            ///< index into lane_map::lanes()
    polyline_projection projection;  ///< onto the lane's centerline
    double heading_error = 0.0;      ///< |wrap(pose heading - centerline heading)|, 0 for point queries
};

class lane_map {
public:
    /// Largest coordinate magnitude of a bound point, m (so centerlines, lengths and the index stay finite).
    static constexpr double max_coordinate = 1e8;
    /// Bound on the spatial index: at most this many cells, and this many (lane, cell) entries. The
    /// index's cells are 10 m square unless the map is too large or its lanes too long for that, when
    /// the side doubles until both counts fit.
    static constexpr double max_index_entries = 4'194'304.0;

    /// Adds a lane, validating it (at least two points per bound, equal counts, finite coordinates
    /// within +-max_coordinate) and deriving its centerline, polygon and box. Throws
    /// hype::invalid_argument naming the lane.
    void add(lane l) {
        const std::string name = "lane " + std::to_string(l.id);
        if (index_.count(l.id)) throw invalid_argument(name + ": duplicate id");
        if (l.left.size() < 2 || l.right.size() < 2)
            throw invalid_argument(name + ": a bound has fewer than two points");
        if (l.left.size() != l.right.size())
            throw invalid_argument(name + ": left bound has " + std::to_string(l.left.size()) +
                                   " points, right bound " + std::to_string(l.right.size()));
        for (const auto* b : {&l.left, &l.right})
            for (const vec2& p : *b) {
                if (!p.allFinite()) throw invalid_argument(name + ": a bound point is NaN or infinite");
                if (std::abs(p.x()) > max_coordinate || std::abs(p.y()) > max_coordinate)
                    throw invalid_argument(name + ": a bound point is more than 1e8 m from the origin");
            }
        if (l.speed_limit && !(std::isfinite(*l.speed_limit) && *l.speed_limit > 0.0))
            throw invalid_argument(name + ": speed limit must be positive and finite");
        l.center.resize(l.left.size());
        for (std::size_t i = 0; i < l.left.size(); ++i) l.center[i] = 0.5 * (l.left[i] + l.right[i]);
        l.center_s = arc_lengths(l.center);
        l.polygon.assign(l.left.begin(), l.left.end());
        l.polygon.insert(l.polygon.end(), l.right.rbegin(), l.right.rend());
        l.box = {};
        for (const vec2& p : l.polygon) l.box.extend(p);
        index_.emplace(l.id, lanes_.size());
        lanes_.push_back(std::move(l));
        grid_ready_ = false;
    }

    [[nodiscard]] const std::vector<lane>& lanes() const noexcept { return lanes_; }
    [[nodiscard]] std::size_t size() const noexcept { return lanes_.size(); }
    [[nodiscard]] bool empty() const noexcept { return lanes_.empty(); }
    [[nodiscard]] const lane& operator[](std::size_t i) const noexcept { return lanes_[i]; }

    /// Index of the lane with this id, if any.
    [[nodiscard]] std::optional<std::size_t> find(std::int64_t id) const {
        const auto it = index_.find(id);
        if (it == index_.end()) return std::nullopt;
        return it->second;
    }
    /// The lane with this id; throws hype::invalid_argument if there is none.
    [[nodiscard]] const lane& by_id(std::int64_t id) const {
        const auto i = find(id);
        if (!i) throw invalid_argument("lane_map: no lane with id " + std::to_string(id));
        return lanes_[*i];
    }

    /// Bounding box of all lanes.
    [[nodiscard]] aabb bounds() const noexcept {
        aabb b;
        for (const lane& l : lanes_) {
            if (l.box.empty()) continue;
            b.extend(l.box.min);
            b.extend(l.box.max);
        }
        return b;
    }

    /// Calls fn(lane index) for every lane whose polygon contains p.
    template <class Fn>
    void for_each_lane_containing(const vec2& p, Fn&& fn) const {
        ensure_grid();
        const auto* cell = cell_at(p);
        if (!cell) return;
        for (std::uint32_t i : *cell)
            if (lanes_[i].box.contains(p) && contains(lanes_[i].polygon, p)) fn(static_cast<std::size_t>(i));
    }

    /// Indices of the lanes whose polygon contains p.
    [[nodiscard]] std::vector<std::size_t> lanes_containing(const vec2& p) const {
        std::vector<std::size_t> out;
        for_each_lane_containing(p, [&](std::size_t i) { out.push_back(i); });
        return out;
    }

    /// True if p lies in the drivable area (the union of the lane polygons).
    [[nodiscard]] bool is_drivable(const vec2& p) const {
        bool found = false;
        ensure_grid();
        const auto* cell = cell_at(p);
        if (!cell) return false;
        for (std::uint32_t i : *cell)
            if (lanes_[i].box.contains(p) && contains(lanes_[i].polygon, p)) {
                found = true;
                break;
            }
        return found;
    }

    /// The lane centerline nearest to p (within max_distance), if any.
    [[nodiscard]] std::optional<lane_match> nearest_centerline(const vec2& p,
                                                               double max_distance = std::numeric_limits<double>::infinity()) const {
        ensure_grid();
        std::optional<lane_match> best;
        auto consider = [&](std::size_t i) {
            const lane& l = lanes_[i];
            const polyline_projection pr = project_onto(l.center, l.center_s, p);
            if (pr.distance <= max_distance && (!best || pr.distance < best->projection.distance))
                best = lane_match{i, pr, 0.0};
        };
        if (lanes_.empty() || !p.allFinite()) return best;
        // Search rings of grid cells around p until no unvisited cell can hold a closer lane. A lane is
        // listed in every cell its box overlaps, so its nearest centerline point lies in a visited cell
        // once the ring's inner distance exceeds the best distance. Rings start at the first one that
        // reaches the grid and only their cells inside the grid are visited, so a point far outside the
        // map costs no more than one inside it.
        const int cx = cell_x(p.x()), cy = cell_y(p.y());
        auto gap = [](int c, int n) { return c < 0 ? -c : (c >= n ? c - (n - 1) : 0); };
        const int first_ring = std::max(gap(cx, nx_), gap(cy, ny_));
        const int last_ring = std::max({std::abs(cx), std::abs(cx - (nx_ - 1)), std::abs(cy), std::abs(cy - (ny_ - 1))});
        std::vector<bool> seen(lanes_.size(), false);
        auto visit = [&](int x, int y) {
            for (std::uint32_t i : cells_[static_cast<std::size_t>(y) * nx_ + x])
                if (!seen[i]) {
                    seen[i] = true;
                    consider(i);
                }
        };
        for (int ring = first_ring; ring <= last_ring; ++ring) {
            const double inner = (ring - 1) * cell_;
            if (best && inner > best->projection.distance) break;
            if (inner > max_distance) break;
            if (ring == 0) {
                visit(cx, cy);  // inside the grid: first_ring is 0 only then
                continue;
            }
            const int x_lo = std::max(0, cx - ring), x_hi = std::min(nx_ - 1, cx + ring);
            for (const int y : {cy - ring, cy + ring})  // top and bottom rows of the ring
                if (y >= 0 && y < ny_)
                    for (int x = x_lo; x <= x_hi; ++x) visit(x, y);
            const int y_lo = std::max(0, cy - ring + 1), y_hi = std::min(ny_ - 1, cy + ring - 1);
            for (const int x : {cx - ring, cx + ring})  // left and right columns, without the corners
                if (x >= 0 && x < nx_)
                    for (int y = y_lo; y <= y_hi; ++y) visit(x, y);
        }
        return best;
    }

    /// The lane a pose is on: among the lanes containing the position, the one whose centerline heading
    /// is closest to the pose's heading (within max_heading_error); if no lane contains it, the nearest
    /// centerline within `max_distance` whose heading matches. Empty if nothing qualifies.
    [[nodiscard]] std::optional<lane_match> lane_of(const pose2& pose, double max_heading_error = std::numbers::pi / 2,
                                                    double max_distance = 3.0) const {
        const vec2 p{pose.x, pose.y};
        std::optional<lane_match> best;
        if (!p.allFinite()) return best;
        auto score = [&](std::size_t i) {
            const lane& l = lanes_[i];
            const polyline_projection pr = project_onto(l.center, l.center_s, p);
            const double h = l.at(pr.s).heading;
            const double err = std::abs(wrap_angle(pose.heading - h));
            if (err > max_heading_error) return;
            if (!best || err < best->heading_error - 1e-9 ||
                (std::abs(err - best->heading_error) <= 1e-9 && pr.distance < best->projection.distance))
                best = lane_match{i, pr, err};
        };
        for_each_lane_containing(p, score);
        if (best) return best;
        // Fall back to the nearest matching centerline.
        ensure_grid();
        const int cx = cell_x(p.x()), cy = cell_y(p.y());
        // Cells within reach of p, clipped to the grid (in double: max_distance may be infinite).
        const double reach = std::ceil(max_distance / cell_) + 1.0;
        const int x_lo = static_cast<int>(std::max(0.0, cx - reach));
        const int x_hi = static_cast<int>(std::min(static_cast<double>(nx_ - 1), cx + reach));
        const int y_lo = static_cast<int>(std::max(0.0, cy - reach));
        const int y_hi = static_cast<int>(std::min(static_cast<double>(ny_ - 1), cy + reach));
        std::optional<lane_match> near;
        for (int y = y_lo; y <= y_hi; ++y)
            for (int x = x_lo; x <= x_hi; ++x) {
                for (std::uint32_t i : cells_[static_cast<std::size_t>(y) * nx_ + x]) {
                    const lane& l = lanes_[i];
                    const polyline_projection pr = project_onto(l.center, l.center_s, p);
                    if (pr.distance > max_distance) continue;
                    const double err = std::abs(wrap_angle(pose.heading - l.at(pr.s).heading));
                    if (err > max_heading_error) continue;
                    if (!near || pr.distance < near->projection.distance) near = lane_match{i, pr, err};
                }
            }
        return near;
    }

    /// Side of the index's square cells, m (10 unless the map needs larger cells; see max_index_entries).
    [[nodiscard]] double index_cell_size() const noexcept { return cell_; }

    /// Builds the spatial index now. Queries build it on first use otherwise; call this before sharing
    /// the map between threads (queries on a built index are read-only and thread-safe).
    void build_index() const { ensure_grid(); }

private:
    void ensure_grid() const {
        if (grid_ready_) return;
        const aabb b = bounds();
        origin_ = b.empty() ? vec2{0.0, 0.0} : b.min;
        const vec2 ext = b.empty() ? vec2{1.0, 1.0} : vec2(b.max - b.min);
        // The cell side: 10 m, doubled until the cells and the (lane, cell) entries fit the bound
        // (counted in double: no overflow whatever the extents).
        cell_ = base_cell;
        auto too_many = [&] {
            const double cells = (std::ceil(ext.x() / cell_) + 1.0) * (std::ceil(ext.y() / cell_) + 1.0);
            if (cells > max_index_entries) return true;
            double entries = 0.0;
            for (const lane& l : lanes_) {
                entries += (std::floor((l.box.max.x() - origin_.x()) / cell_) - std::floor((l.box.min.x() - origin_.x()) / cell_) + 1.0) *
                           (std::floor((l.box.max.y() - origin_.y()) / cell_) - std::floor((l.box.min.y() - origin_.y()) / cell_) + 1.0);
                if (entries > max_index_entries) return true;
            }
            return false;
        };
        const double widest = std::max({ext.x(), ext.y(), base_cell});
        while (cell_ < 2.0 * widest && too_many()) cell_ *= 2.0;  // one cell holds everything at worst
        nx_ = std::max(1, static_cast<int>(std::ceil(ext.x() / cell_)) + 1);
        ny_ = std::max(1, static_cast<int>(std::ceil(ext.y() / cell_)) + 1);
        cells_.assign(static_cast<std::size_t>(nx_) * ny_, {});
        for (std::size_t i = 0; i < lanes_.size(); ++i) {
            const aabb& lb = lanes_[i].box;
            for (int y = cell_y(lb.min.y()); y <= cell_y(lb.max.y()); ++y)
                for (int x = cell_x(lb.min.x()); x <= cell_x(lb.max.x()); ++x)
                    if (x >= 0 && y >= 0 && x < nx_ && y < ny_)
                        cells_[static_cast<std::size_t>(y) * nx_ + x].push_back(static_cast<std::uint32_t>(i));
        }
        grid_ready_ = true;
    }
    int cell_x(double x) const noexcept {
        return static_cast<int>(std::floor(std::clamp((x - origin_.x()) / cell_, -1e8, 1e8)));
    }
    int cell_y(double y) const noexcept {
        return static_cast<int>(std::floor(std::clamp((y - origin_.y()) / cell_, -1e8, 1e8)));
    }
    const std::vector<std::uint32_t>* cell_at(const vec2& p) const noexcept {
        if (!p.allFinite()) return nullptr;
        const int x = cell_x(p.x()), y = cell_y(p.y());
        if (x < 0 || y < 0 || x >= nx_ || y >= ny_) return nullptr;
        return &cells_[static_cast<std::size_t>(y) * nx_ + x];
    }
    std::vector<lane> lanes_;
    std::unordered_map<std::int64_t, std::size_t> index_;
    static constexpr double base_cell = 10.0;
    mutable double cell_ = base_cell;
    mutable bool grid_ready_ = false;
    mutable vec2 origin_{0.0, 0.0};
    mutable int nx_ = 0, ny_ = 0;
    mutable std::vector<std::vector<std::uint32_t>> cells_;
};

}  // namespace hype
