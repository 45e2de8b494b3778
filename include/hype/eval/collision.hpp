#pragma once
/// \file
/// nuPlan's collision rules, shared by the open-loop metrics (eval/metrics.hpp), the closed-loop
/// metrics (eval/closed_loop_metrics.hpp) and PDM-Closed's scorer (sim/pdm/scorer.hpp): the class of a
/// collision (_get_collision_type), who is at fault, the collision groups of the closed-loop thresholds,
/// the lane situation that makes a lateral collision the ego's fault, and which tracks the
/// time-to-collision check considers.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <vector>

#include "hype/core/geometry.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"

namespace hype {

/// The constants of collision_type's classification.
struct collision_config {
    double stopped_speed = 5e-2;  ///< m/s: nuPlan's "stopped" threshold for the ego and the agents
    double rear_angle = 150.0 * std::numbers::pi / 180.0;  ///< rad: an agent farther off the heading is behind
    double rear_axle_offset = 0.28;  ///< rear axle behind the box center, as a share of the ego length
};

/// nuPlan's collision classes (no_ego_at_fault_collisions).
enum class collision_type { stopped_ego, stopped_track, active_rear, active_front, active_lateral };

[[nodiscard]] inline const char* to_string(collision_type t) noexcept {
    switch (t) {
        case collision_type::stopped_ego: return "stopped_ego";
        case collision_type::stopped_track: return "stopped_track";
        case collision_type::active_rear: return "active_rear";
        case collision_type::active_front: return "active_front";
        case collision_type::active_lateral: return "active_lateral";
    }
    return "unknown";
}

/// nuPlan's three collision thresholds' groups.
enum class collision_category { vehicle, vru, object };

/// The group of a hype agent class: pedestrian and bicycle are VRUs; `other` (CommonRoad's static
/// obstacles: construction zones, road boundaries, buildings, pillars, median strips, and also
/// priorityVehicle and train, which hype's reader maps there) counts as an object (nuPlan's
/// GENERIC_OBJECT, threshold 1); every other class, `unknown` and motorcycle included, is a vehicle
/// (the conservative choice of spec section 5: threshold 0).
[[nodiscard]] inline collision_category collision_category_of(agent_class c) noexcept {
    switch (c) {
        case agent_class::pedestrian:
        case agent_class::bicycle: return collision_category::vru;
        case agent_class::other: return collision_category::object;
        default: return collision_category::vehicle;
    }
}

/// True if the segment a-b meets the closed oriented box: the separating axis test of a box of zero
/// width along the segment.
[[nodiscard]] inline bool segment_meets_box(const vec2& a, const vec2& b, const pose2& box, double length,
                                            double width) noexcept {
    const vec2 d = b - a, mid = 0.5 * (a + b);
    return boxes_intersect({mid.x(), mid.y(), std::atan2(d.y(), d.x())}, d.norm(), 0.0, box, length, width);
}

/// True if the ego box lies within one lane or a chain of connected lanes (every corner in some lane,
/// and the lanes of every two corners equal or predecessor / successor of each other). False when a
/// corner is off the lanes or the corners straddle lanes that are not connected (a lane change).
[[nodiscard]] inline bool ego_within_connected_lanes(const lane_map& map, const pose2& ego, double length,
                                                     double width) {
    const auto corners = box_corners(ego, length, width);
    std::array<std::vector<std::size_t>, 4> in;
    for (std::size_t k = 0; k < 4; ++k) {
        in[k] = map.lanes_containing(corners[k]);
        if (in[k].empty()) return false;
    }
    const auto linked = [&](std::size_t i, std::size_t j) {
        if (i == j) return true;
        const lane& a = map[i];
        const std::int64_t bid = map[j].id;
        return std::find(a.successors.begin(), a.successors.end(), bid) != a.successors.end() ||
               std::find(a.predecessors.begin(), a.predecessors.end(), bid) != a.predecessors.end();
    };
    for (std::size_t k = 0; k < 4; ++k)
        for (std::size_t m = k + 1; m < 4; ++m) {
            bool ok = false;
            for (std::size_t i : in[k])
                for (std::size_t j : in[m]) ok = ok || linked(i, j);
            if (!ok) return false;
        }
    return true;
}

/// The class of a collision between the ego (box `ego`, `ego_length` x `ego_width`, speed `ego_speed`)
/// and an agent (box `other`, logged speed `other_speed`), as nuPlan's _get_collision_type.
[[nodiscard]] inline collision_type classify_collision(const pose2& ego, double ego_length, double ego_width,
                                                       double ego_speed, const pose2& other, double other_length,
                                                       double other_width, double other_speed,
                                                       const collision_config& opt = {}) noexcept {
    if (ego_speed <= opt.stopped_speed) return collision_type::stopped_ego;
    if (other_speed <= opt.stopped_speed) return collision_type::stopped_track;
    const double ch = std::cos(ego.heading), sh = std::sin(ego.heading);
    const double back = opt.rear_axle_offset * ego_length;
    const double ax = ego.x - back * ch, ay = ego.y - back * sh;
    const double bearing = std::atan2(other.y - ay, other.x - ax);
    if (std::abs(wrap_angle(bearing - ego.heading)) > opt.rear_angle) return collision_type::active_rear;
    const auto corners = box_corners(ego, ego_length, ego_width);  // rear-right, front-right, front-left, rear-left
    if (segment_meets_box(corners[1], corners[2], other, other_length, other_width)) return collision_type::active_front;
    return collision_type::active_lateral;
}

/// nuPlan's at-fault rule: active front and stopped-track collisions are the ego's fault, an active
/// lateral one when `lateral_at_fault()` says so (the ego in several lanes that are not connected, or
/// off the lanes: called only for a lateral collision, so a caller can compute it on demand), the others
/// (stopped ego, active rear) are not.
template <class LateralAtFault>
[[nodiscard]] bool collision_at_fault(collision_type t, LateralAtFault&& lateral_at_fault) {
    if (t == collision_type::active_lateral) return static_cast<bool>(lateral_at_fault());
    return t == collision_type::active_front || t == collision_type::stopped_track;
}

/// Whether a track whose center lies `angle` (rad, absolute, from the ego's rear axle off its heading)
/// counts in the time-to-collision check (nuPlan's and PDM's): it is ahead (angle < ahead_angle), or the
/// ego is in several lanes or off them (`lateral()`, called only when needed) and the track is not
/// behind (angle <= behind_angle).
template <class Lateral>
[[nodiscard]] bool ttc_relevant(double angle, double ahead_angle, double behind_angle, Lateral&& lateral) {
    if (angle < ahead_angle) return true;
    return angle <= behind_angle && static_cast<bool>(lateral());
}

}  // namespace hype
