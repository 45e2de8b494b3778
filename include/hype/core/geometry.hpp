#pragma once
/// \file
/// Planar geometry on Eigen vectors: 2-D points, rigid frames (to and from the ego frame), and
/// polylines with arc length, projection and interpolation.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <vector>

#include "hype/core/eigen.hpp"
#include "hype/core/error.hpp"
#include "hype/core/types.hpp"

namespace hype {

/// A point or vector in the plane, meters.
using vec2 = Eigen::Vector2d;

/// 2-D cross product (z component).
[[nodiscard]] inline double cross(const vec2& a, const vec2& b) noexcept { return a.x() * b.y() - a.y() * b.x(); }

/// A rigid planar frame given by its origin pose in the world: `to_local` maps world coordinates into
/// the frame (origin at the pose, +x along its heading), `to_world` maps back. The ego frame of a
/// planning cycle is frame2{ego pose}.
class frame2 {
public:
    frame2() = default;
    explicit frame2(const pose2& origin) : origin_(origin), c_(std::cos(origin.heading)), s_(std::sin(origin.heading)) {}

    [[nodiscard]] const pose2& origin() const noexcept { return origin_; }

    [[nodiscard]] vec2 to_local(const vec2& p) const noexcept {
        const double dx = p.x() - origin_.x, dy = p.y() - origin_.y;
        return {c_ * dx + s_ * dy, -s_ * dx + c_ * dy};
    }
    [[nodiscard]] vec2 to_world(const vec2& q) const noexcept {
        return {origin_.x + c_ * q.x() - s_ * q.y(), origin_.y + s_ * q.x() + c_ * q.y()};
    }
    [[nodiscard]] pose2 to_local(const pose2& p) const noexcept {
        const vec2 q = to_local(vec2{p.x, p.y});
        return {q.x(), q.y(), wrap_angle(p.heading - origin_.heading)};
    }
    [[nodiscard]] pose2 to_world(const pose2& p) const noexcept {
        const vec2 q = to_world(vec2{p.x, p.y});
        return {q.x(), q.y(), wrap_angle(p.heading + origin_.heading)};
    }
    /// Rotates a direction (no translation) into the frame.
    [[nodiscard]] vec2 rotate_to_local(const vec2& v) const noexcept { return {c_ * v.x() + s_ * v.y(), -s_ * v.x() + c_ * v.y()}; }

private:
    pose2 origin_{};
    double c_ = 1.0, s_ = 0.0;
};

/// The states of `plan` (in `ego_frame`, e.g. a planner's plan in its case's ego frame) in the world
/// frame: each pose through frame2::to_world (heading wrapped to (-pi, pi]); speed, acceleration and
/// steering as they are (they do not depend on the frame). One state per state of the plan, same order.
[[nodiscard]] inline std::vector<ego_state> world_states(const trajectory& plan, const frame2& ego_frame) {
    std::vector<ego_state> out;
    out.reserve(plan.states.size());
    for (const ego_state& s : plan.states) {
        const pose2 w = ego_frame.to_world(s.pose());
        out.push_back({w.x, w.y, w.heading, s.speed, s.accel, s.steer});
    }
    return out;
}

/// The poses of `states` (in `ego_frame`, e.g. a plan in its case's ego frame) in the world frame, each
/// through frame2::to_world (heading wrapped to (-pi, pi]); one per state, same order. world_states keeps
/// the speeds too.
[[nodiscard]] inline std::vector<pose2> world_poses(std::span<const ego_state> states, const frame2& ego_frame) {
    std::vector<pose2> out;
    out.reserve(states.size());
    for (const ego_state& s : states) out.push_back(ego_frame.to_world(s.pose()));
    return out;
}

/// The poses of the states of `plan` (in `ego_frame`) in the world frame: world_poses(plan.states, ego_frame).
[[nodiscard]] inline std::vector<pose2> world_poses(const trajectory& plan, const frame2& ego_frame) {
    return world_poses(std::span<const ego_state>(plan.states), ego_frame);
}

/// Where a point projects onto a polyline.
struct polyline_projection {
    std::size_t segment = 0;  ///< index of the segment [i, i+1]
    double s = 0.0;           ///< arc length of the projection from the first vertex
    double lateral = 0.0;     ///< signed distance, positive to the left of the direction of travel
    double distance = std::numeric_limits<double>::infinity();  ///< unsigned distance to the polyline
    vec2 point{0.0, 0.0};     ///< the projected point
};

/// Cumulative arc length at each vertex (first = 0).
[[nodiscard]] inline std::vector<double> arc_lengths(std::span<const vec2> pts) {
    std::vector<double> s(pts.size(), 0.0);
    for (std::size_t i = 1; i < pts.size(); ++i) s[i] = s[i - 1] + (pts[i] - pts[i - 1]).norm();
    return s;
}

/// Projects `p` onto the polyline (at least one vertex); ties go to the earlier segment.
[[nodiscard]] inline polyline_projection project_onto(std::span<const vec2> pts, std::span<const double> s,
                                                      const vec2& p) noexcept {
    polyline_projection best;
    if (pts.empty()) return best;
    if (pts.size() == 1) {
        best.point = pts[0];
        best.distance = (p - pts[0]).norm();
        return best;
    }
    for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
        const vec2 a = pts[i], d = pts[i + 1] - pts[i];
        const double len2 = d.squaredNorm();
        const double u = len2 > 0.0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
        const vec2 q = a + u * d;
        const double dist = (p - q).norm();
        if (dist < best.distance) {
            best.distance = dist;
            best.segment = i;
            best.point = q;
            best.s = s[i] + u * std::sqrt(len2);
            const double side = len2 > 0.0 ? cross(d, p - a) : 0.0;
            best.lateral = side >= 0.0 ? dist : -dist;
        }
    }
    return best;
}

/// Progress along a polyline (vertices `pts`, cumulative arc lengths `s`) from `from` to `to`: the arc
/// length of to's projection (project_onto) minus from's; negative when `to` projects behind `from`.
/// E.g. along (0, 0) -> (10, 0), from (2, 1) to (7, -3): 5.
[[nodiscard]] inline double progress_along(std::span<const vec2> pts, std::span<const double> s, const vec2& from,
                                           const vec2& to) noexcept {
    return project_onto(pts, s, to).s - project_onto(pts, s, from).s;
}

/// Point and heading at arc length `at` along the polyline (clamped to its ends). Needs two vertices.
[[nodiscard]] inline pose2 interpolate(std::span<const vec2> pts, std::span<const double> s, double at) noexcept {
    if (pts.size() < 2) return pts.empty() ? pose2{} : pose2{pts[0].x(), pts[0].y(), 0.0};
    at = std::clamp(at, 0.0, s.back());
    std::size_t i = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), at) - s.begin());
    i = std::clamp<std::size_t>(i, 1, pts.size() - 1) - 1;
    // Skip zero-length segments when choosing the heading: the next segment with a length, else (at the
    // end of a polyline that ends with repeated points) the previous one.
    std::size_t j = i;
    while (j + 1 < pts.size() - 1 && s[j + 1] - s[j] <= 0.0) ++j;
    if (s[j + 1] - s[j] <= 0.0) {
        j = i;
        while (j > 0 && s[j + 1] - s[j] <= 0.0) --j;
    }
    const double seg = s[i + 1] - s[i];
    const double u = seg > 0.0 ? (at - s[i]) / seg : 0.0;
    const vec2 p = pts[i] + u * (pts[i + 1] - pts[i]);
    const vec2 d = pts[j + 1] - pts[j];
    return {p.x(), p.y(), std::atan2(d.y(), d.x())};
}

/// Signed area of a simple polygon (positive if counter-clockwise).
[[nodiscard]] inline double signed_area(std::span<const vec2> poly) noexcept {
    double a = 0.0;
    for (std::size_t i = 0, n = poly.size(); i < n; ++i) a += cross(poly[i], poly[(i + 1) % n]);
    return 0.5 * a;
}

/// Even-odd point-in-polygon test (points exactly on an edge may go either way).
[[nodiscard]] inline bool contains(std::span<const vec2> poly, const vec2& p) noexcept {
    bool inside = false;
    for (std::size_t i = 0, n = poly.size(), j = n - 1; i < n; j = i++) {
        const vec2& a = poly[i];
        const vec2& b = poly[j];
        if ((a.y() > p.y()) != (b.y() > p.y())) {
            const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
            if (p.x() < x) inside = !inside;
        }
    }
    return inside;
}

/// The four corners of an oriented box (counter-clockwise, starting rear-right).
[[nodiscard]] inline std::array<vec2, 4> box_corners(const pose2& center, double length, double width) noexcept {
    const double c = std::cos(center.heading), s = std::sin(center.heading);
    const vec2 u{c * 0.5 * length, s * 0.5 * length}, v{-s * 0.5 * width, c * 0.5 * width};
    const vec2 o{center.x, center.y};
    return {o - u - v, o + u - v, o + u + v, o - u + v};
}

namespace detail {
/// Whether the corners of two rectangles overlap in their projections onto each of the four axes (the
/// separating axis test: false when one of the axes separates them).
[[nodiscard]] inline bool overlap_on_axes(const std::array<vec2, 4>& ca, const std::array<vec2, 4>& cb,
                                          const std::array<vec2, 4>& axes) noexcept {
    for (const vec2& ax : axes) {
        double amin = std::numeric_limits<double>::infinity(), amax = -amin, bmin = amin, bmax = -amin;
        for (const vec2& p : ca) {
            const double d = p.dot(ax);
            amin = std::min(amin, d);
            amax = std::max(amax, d);
        }
        for (const vec2& p : cb) {
            const double d = p.dot(ax);
            bmin = std::min(bmin, d);
            bmax = std::max(bmax, d);
        }
        if (amax < bmin || bmax < amin) return false;
    }
    return true;
}
}  // namespace detail

/// True if the closed oriented boxes intersect (separating axis test on the four edge normals).
[[nodiscard]] inline bool boxes_intersect(const pose2& a, double la, double wa, const pose2& b, double lb,
                                          double wb) noexcept {
    return detail::overlap_on_axes(box_corners(a, la, wa), box_corners(b, lb, wb),
                                   {vec2{std::cos(a.heading), std::sin(a.heading)}, vec2{-std::sin(a.heading), std::cos(a.heading)},
                                    vec2{std::cos(b.heading), std::sin(b.heading)}, vec2{-std::sin(b.heading), std::cos(b.heading)}});
}

/// The squared distance from p to the segment u-v (to u when the segment is a point).
[[nodiscard]] inline double point_segment_distance_squared(const vec2& p, const vec2& u, const vec2& v) noexcept {
    const vec2 d = v - u;
    const double l2 = d.squaredNorm();
    const double t = l2 > 0.0 ? std::clamp((p - u).dot(d) / l2, 0.0, 1.0) : 0.0;
    return (p - (u + t * d)).squaredNorm();
}

/// Distance from p to the closed polygon's boundary (0 inside).
[[nodiscard]] inline double polygon_distance(std::span<const vec2> poly, const vec2& p) noexcept {
    if (contains(poly, p)) return 0.0;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < poly.size(); ++i)
        best = std::min(best, point_segment_distance_squared(p, poly[i], poly[(i + 1) % poly.size()]));
    return std::sqrt(best);
}

/// Axis-aligned bounding box.
struct aabb {
    vec2 min{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    vec2 max{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    void extend(const vec2& p) noexcept {
        min = min.cwiseMin(p);
        max = max.cwiseMax(p);
    }
    [[nodiscard]] bool empty() const noexcept { return !(min.x() <= max.x() && min.y() <= max.y()); }
    [[nodiscard]] bool contains(const vec2& p) const noexcept {
        return p.x() >= min.x() && p.x() <= max.x() && p.y() >= min.y() && p.y() <= max.y();
    }
    [[nodiscard]] bool intersects(const aabb& o) const noexcept {
        return !(o.min.x() > max.x() || o.max.x() < min.x() || o.min.y() > max.y() || o.max.y() < min.y());
    }
};

/// Whether two aabbs overlap (closed; false if either is empty).
[[nodiscard]] inline bool aabbs_overlap(const aabb& a, const aabb& b) noexcept {
    return !a.empty() && !b.empty() && a.min.x() <= b.max.x() && b.min.x() <= a.max.x() && a.min.y() <= b.max.y() &&
           b.min.y() <= a.max.y();
}

/// Distance from p to an axis-aligned box (0 inside).
[[nodiscard]] inline double aabb_distance(const aabb& b, const vec2& p) noexcept {
    const double dx = std::max({b.min.x() - p.x(), 0.0, p.x() - b.max.x()});
    const double dy = std::max({b.min.y() - p.y(), 0.0, p.y() - b.max.y()});
    return std::hypot(dx, dy);
}

/// An oriented box with its corners, axes and bounds computed once, for repeated tests against others.
struct oriented_box {
    std::array<vec2, 4> corners{};           ///< counter-clockwise, from rear right (box_corners)
    vec2 along{1.0, 0.0}, across{0.0, 1.0};  ///< unit vectors along the length and the width
    aabb box{};                              ///< bounds of the corners
    double heading = 0.0;                    ///< rad

    /// The box centered at `center`, `length` along its heading and `width` across.
    [[nodiscard]] static oriented_box of(const pose2& center, double length, double width) noexcept {
        oriented_box r;
        r.corners = box_corners(center, length, width);
        r.along = {std::cos(center.heading), std::sin(center.heading)};
        r.across = {-r.along.y(), r.along.x()};
        for (const vec2& c : r.corners) r.box.extend(c);
        r.heading = center.heading;
        return r;
    }
};

/// Whether two closed oriented boxes intersect: their bounds first, then the separating axis test on
/// the four edge directions.
[[nodiscard]] inline bool boxes_intersect(const oriented_box& a, const oriented_box& b) noexcept {
    return aabbs_overlap(a.box, b.box) && detail::overlap_on_axes(a.corners, b.corners, {a.along, a.across, b.along, b.across});
}

/// Distance between two closed oriented boxes: 0 when they intersect, else the least distance between a
/// corner of one and an edge of the other.
[[nodiscard]] inline double box_distance(const oriented_box& a, const oriented_box& b) noexcept {
    if (boxes_intersect(a, b)) return 0.0;
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 4; ++k)
        for (int e = 0; e < 4; ++e) {
            best = std::min(best, point_segment_distance_squared(a.corners[k], b.corners[e], b.corners[(e + 1) % 4]));
            best = std::min(best, point_segment_distance_squared(b.corners[k], a.corners[e], a.corners[(e + 1) % 4]));
        }
    return std::sqrt(best);
}

}  // namespace hype
