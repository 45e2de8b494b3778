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

    /// The route along `lane_sequence` (each lane must succeed the previous one or be its neighbour).
    [[nodiscard]] static route along(const lane_map& map, std::vector<std::size_t> lane_sequence) {
        route r;
        r.lanes = std::move(lane_sequence);
        for (std::size_t li : r.lanes) {
            if (li >= map.size()) throw invalid_argument("route: lane index out of range");
            for (const vec2& p : map[li].center) {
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
[[nodiscard]] inline route straight_route(const lane_map& map, std::size_t start, double min_length) {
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

/// The route a recorded trajectory drives: the lanes its positions are on, in order (via lane_of with
/// the positions' headings), completed by straight_route to at least `min_length`. Empty if the first
/// position is on no lane.
[[nodiscard]] inline route route_through(const lane_map& map, std::span<const pose2> poses, double min_length) {
    std::vector<std::size_t> seq;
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
        }
    }
    if (seq.empty()) return {};
    route r = route::along(map, seq);
    if (r.length() < min_length) {
        const route tail = straight_route(map, seq.back(), min_length - r.length() + map[seq.back()].length());
        for (std::size_t k = 1; k < tail.lanes.size(); ++k) seq.push_back(tail.lanes[k]);
        r = route::along(map, std::move(seq));
    }
    return r;
}

}  // namespace hype
