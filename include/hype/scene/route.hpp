#pragma once
/// \file
/// Routes: a sequence of connected lanes and its centerline polyline with arc length.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

struct route {
    std::vector<std::size_t> lanes;  ///< lane indices into lane_map::lanes(), in driving order
    std::vector<vec2> centerline;    ///< the lanes' centerlines joined (shared junction points once)
    std::vector<double> s;           ///< arc length at each centerline point

    [[nodiscard]] bool empty() const noexcept { return centerline.size() < 2; }
    [[nodiscard]] double length() const noexcept { return s.empty() ? 0.0 : s.back(); }
    /// Pose on the centerline at arc length `at` (clamped to the route).
    [[nodiscard]] pose2 at(double at) const noexcept { return interpolate(centerline, s, at); }
    /// Projection of p onto the centerline.
    [[nodiscard]] polyline_projection project(const vec2& p) const noexcept { return project_onto(centerline, s, p); }

    /// The route along `lane_sequence` (lane indices). Each lane must succeed the previous one or be its
    /// left or right neighbour (a lane change); a successor's centerline is appended whole. At a lane
    /// change the route leaves the previous lane's centerline at the projection of a change point and
    /// joins the new lane's centerline ahead of that point's projection by the distance between the two
    /// projections (a diagonal across the lanes, never a step backwards). The change point of
    /// lane_sequence[k] is change_points[k] where change_points has an entry k with finite coordinates,
    /// else the start of that lane's centerline. Throws hype::invalid_argument if an index is out of range.
    [[nodiscard]] static route along(const lane_map& map, std::vector<std::size_t> lane_sequence,
                                     std::span<const vec2> change_points = {}) {
        route r;
        r.lanes = std::move(lane_sequence);
        std::size_t prev_begin = 0;  // first centerline point that belongs to the previous lane
        for (std::size_t k = 0; k < r.lanes.size(); ++k) {
            const std::size_t li = r.lanes[k];
            if (li >= map.size()) throw invalid_argument("route: lane index out of range");
            const lane& cur = map[li];
            std::size_t from = 0;  // first point of cur's centerline to append
            if (k > 0 && r.centerline.size() >= 2) {
                const lane& prev = map[r.lanes[k - 1]];
                const bool successor = std::find(prev.successors.begin(), prev.successors.end(), cur.id) != prev.successors.end();
                const bool neighbour = prev.left_neighbor.id == cur.id || prev.right_neighbor.id == cur.id;
                if (!successor && neighbour) {
                    const vec2 q = k < change_points.size() && change_points[k].allFinite() ? change_points[k] : cur.center.front();
                    // Leave the previous lane at q's projection onto its part of the route.
                    const std::span<const vec2> part(r.centerline.data() + prev_begin, r.centerline.size() - prev_begin);
                    const std::vector<double> part_s = arc_lengths(part);
                    const polyline_projection a = project_onto(part, part_s, q);
                    r.centerline.resize(prev_begin + a.segment + 1);
                    if ((a.point - r.centerline.back()).norm() >= 1e-6) r.centerline.push_back(a.point);
                    // Join the new lane ahead of q's projection onto it.
                    const polyline_projection b = project_onto(cur.center, cur.center_s, q);
                    const double join = std::min(b.s + (b.point - a.point).norm(), cur.length());
                    const pose2 j = cur.at(join);
                    prev_begin = r.centerline.size() - 1;
                    r.centerline.emplace_back(j.x, j.y);
                    from = static_cast<std::size_t>(std::upper_bound(cur.center_s.begin(), cur.center_s.end(), join) -
                                                    cur.center_s.begin());
                    for (std::size_t i = from; i < cur.center.size(); ++i)
                        if ((cur.center[i] - r.centerline.back()).norm() >= 1e-6) r.centerline.push_back(cur.center[i]);
                    continue;
                }
            }
            prev_begin = r.centerline.empty() ? 0 : r.centerline.size() - 1;
            for (std::size_t i = from; i < cur.center.size(); ++i) {
                const vec2& p = cur.center[i];
                if (!r.centerline.empty() && (p - r.centerline.back()).norm() < 1e-6) continue;
                r.centerline.push_back(p);
            }
        }
        r.s = arc_lengths(r.centerline);
        return r;
    }
};

/// Follows successors from lane `start` until the route is at least `min_length` long (or the map ends).
/// At a fork it takes the successor whose initial heading is closest to the current lane's final heading
/// (straight on), ties to the lower id; a lane is never visited twice.
/// Throws hype::invalid_argument if `start` is not a lane index of the map.
[[nodiscard]] inline route straight_route(const lane_map& map, std::size_t start, double min_length) {
    if (start >= map.size()) throw invalid_argument("straight_route: start lane index out of range");
    std::vector<std::size_t> seq{start};
    std::vector<bool> used(map.size(), false);
    used[start] = true;
    double len = map[start].length();
    while (len < min_length) {
        const lane& cur = map[seq.back()];
        const double h_end = cur.at(cur.length()).heading;
        std::optional<std::size_t> next;
        double best_err = std::numeric_limits<double>::infinity();
        std::int64_t best_id = 0;
        for (std::int64_t sid : cur.successors) {
            const auto si = map.find(sid);
            if (!si || used[*si]) continue;
            const double err = std::abs(wrap_angle(map[*si].at(0.0).heading - h_end));
            if (err < best_err - 1e-9 || (std::abs(err - best_err) <= 1e-9 && sid < best_id)) {
                best_err = err;
                best_id = sid;
                next = *si;
            }
        }
        if (!next) break;
        used[*next] = true;
        seq.push_back(*next);
        len += map[*next].length();
    }
    return route::along(map, std::move(seq));
}

/// route::along(map, seq, change_points) (seq not empty), continued by straight_route from its last lane
/// until it is at least `min_length` meters long, or as long as the map allows.
[[nodiscard]] inline route route_at_least(const lane_map& map, std::vector<std::size_t> seq, std::span<const vec2> change_points,
                                          double min_length) {
    route r = route::along(map, seq, change_points);
    if (r.length() < min_length) {
        const route tail = straight_route(map, seq.back(), min_length - r.length() + map[seq.back()].length());
        for (std::size_t k = 1; k < tail.lanes.size(); ++k) seq.push_back(tail.lanes[k]);
        r = route::along(map, std::move(seq), change_points);
    }
    return r;
}

/// The route a recorded trajectory drives: the lanes its positions are on, in order (via lane_of with
/// the positions' headings), completed by straight_route to at least `min_length`. A lane change (to a
/// neighbour of the current lane) happens where the first position matched to the new lane is (see
/// route::along). Positions on no lane, or on a lane not connected to the current one (successor or
/// neighbour), are skipped. Empty if no position is on a lane.
[[nodiscard]] inline route route_through(const lane_map& map, std::span<const pose2> poses, double min_length) {
    std::vector<std::size_t> seq;
    std::vector<vec2> change_points;  // per entry of seq: the first position matched to that lane
    for (const pose2& p : poses) {
        const auto m = map.lane_of(p);
        if (!m) continue;
        if (seq.empty() || seq.back() != m->lane) {
            // Accept only lanes connected to the previous one (successor or neighbour), to ignore
            // momentary matches on crossing lanes.
            if (!seq.empty()) {
                const lane& prev = map[seq.back()];
                const std::int64_t id = map[m->lane].id;
                const bool connected = std::find(prev.successors.begin(), prev.successors.end(), id) != prev.successors.end() ||
                                       prev.left_neighbor.id == id || prev.right_neighbor.id == id;
                if (!connected) continue;
            }
            seq.push_back(m->lane);
            change_points.emplace_back(p.x, p.y);
        }
    }
    if (seq.empty()) return {};
    return route_at_least(map, std::move(seq), change_points, min_length);
}

/// The route of a planning case for evaluation: the lanes its ego's logged history and future drive
/// through (route_through), at least `min_length` meters long.
[[nodiscard]] inline route logged_route(const planning_case& c, double min_length = 120.0) {
    if (!c.source) throw invalid_argument("logged_route: empty planning case");
    std::vector<pose2> driven;
    driven.reserve(c.history.size() + c.future.size());
    for (const agent_state& s : c.history) driven.push_back(s.pose());
    for (const agent_state& s : c.future) driven.push_back(s.pose());
    return route_through(c.source->map, driven, min_length);
}

}  // namespace hype
