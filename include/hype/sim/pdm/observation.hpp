#pragma once
/// \file
/// PDM-Closed's observation (pdm_observation.py, pdm_object_manager.py; hype/sim/pdm_closed.hpp, step 3
/// of its file comment): the drivable and on-route lanes around the ego, the starting lane's speed
/// limit, and the other agents within the map radius, capped per type, moving at constant velocity, with
/// the episode's collided tracks left out.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "hype/core/geometry.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/problem.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"
#include "hype/sim/controller.hpp"
#include "hype/sim/pdm/config.hpp"

namespace hype::sim {

/// An object of PDM-Closed's observation at time 0 (box center), with its constant velocity.
struct pdm_object {
    std::int64_t id = -1;
    agent_class cls = agent_class::car;
    bool agent = true;  // false: a static object
    pose2 pose;
    double vx = 0.0, vy = 0.0, speed = 0.0;  // speed: |v| (0 for static objects)
    double length = 0.0, width = 0.0, reach = 0.0;  // reach: half the diagonal
    double distance = 0.0;                          // to the ego's center now
};

/// The speed limit of the starting lane, or the fallback.
struct pdm_speed_limit {
    double value = 0.0;     ///< m/s
    bool from_map = false;  ///< false: pdm_closed_config::fallback_target_velocity
};

/// PDM-Closed's observation of one plan, and the episode's collided tracks. Allocation-free after the
/// first plans of an episode.
class pdm_observation {
public:
    /// For the constants `c` (not validated here: pdm_closed_method validates them).
    explicit pdm_observation(pdm_closed_config c) : c_(std::move(c)) {
        objects_.reserve(256);
        collided_.reserve(64);
        on_route_list_.reserve(64);
    }

    /// A new episode: forgets the collided tracks.
    void reset() noexcept { collided_.clear(); }

    // Drivable lanes (polygon within map_radius of the ego's center) and on-route lanes (the route's and
    /// their same-direction neighbours).
    void select_lanes(const lane_map& map, const route& r, const pose2& center) {
        const vec2 c{center.x, center.y};
        in_radius_.assign(map.size(), 0);
        on_route_.assign(map.size(), 0);
        on_route_list_.clear();
        for (std::size_t i = 0; i < map.size(); ++i) {
            const lane& l = map[i];
            if (aabb_distance(l.box, c) <= c_.map_radius && polygon_distance(l.polygon, c) <= c_.map_radius)
                in_radius_[i] = 1;
        }
        const auto add = [&](std::size_t i) {
            if (i < map.size() && !on_route_[i]) {
                on_route_[i] = 1;
                on_route_list_.push_back(i);
            }
        };
        for (std::size_t i : r.lanes) add(i);
        for (std::size_t k = 0; k < on_route_list_.size(); ++k) {
            const lane& l = map[on_route_list_[k]];
            for (const lane_neighbor& nb : {l.left_neighbor, l.right_neighbor})
                if (nb.exists() && nb.same_direction)
                    if (const auto j = map.find(nb.id)) add(*j);
        }
    }

    /// The starting lane's speed limit (see the file comment), or the fallback.
    [[nodiscard]] pdm_speed_limit speed_limit(const lane_map& map, const sim_ego_state& ego, const pose2& center) const {
        std::ptrdiff_t start = -1;
        double best_err = std::numeric_limits<double>::infinity();
        map.for_each_lane_containing({ego.x, ego.y}, [&](std::size_t i) {
            if (!on_route_[i] || !in_radius_[i]) return;
            const lane& l = map[i];
            const double err = std::abs(wrap_angle(l.at(project_onto(l.center, l.center_s, {ego.x, ego.y}).s).heading - ego.heading));
            if (err < best_err) {
                best_err = err;
                start = static_cast<std::ptrdiff_t>(i);
            }
        });
        const vec2 c{center.x, center.y};
        if (start < 0)
            for (std::size_t i : on_route_list_)
                if (map[i].box.contains(c) && contains(map[i].polygon, c)) {
                    start = static_cast<std::ptrdiff_t>(i);
                    break;
                }
        if (start < 0) {
            double best = std::numeric_limits<double>::infinity();
            for (std::size_t i : on_route_list_) {
                const double d = polygon_distance(map[i].polygon, c);
                if (d < best) {
                    best = d;
                    start = static_cast<std::ptrdiff_t>(i);
                }
            }
        }
        const bool from_map = start >= 0 && map[static_cast<std::size_t>(start)].speed_limit.has_value();
        return {from_map ? *map[static_cast<std::size_t>(start)].speed_limit : c_.fallback_target_velocity, from_map};
    }

    /// The observation: objects within the radius, capped per type, nearest first; the ones the ego's box
    /// touches now join the collided list; collided tracks are left out.
    void observe(const planning_case& c, const pose2& center, const vehicle_geometry& geo) {
        objects_.clear();
        for (std::size_t i : c.others) {
            const agent& a = c.source->agents[i];
            const agent_state* s = a.state_at(c.step);
            if (!s || std::binary_search(collided_.begin(), collided_.end(), a.id)) continue;
            pdm_object o;
            o.id = a.id;
            o.cls = a.cls;
            o.agent = a.cls != agent_class::other;
            o.pose = s->pose();
            if (o.agent) {
                o.vx = s->speed * std::cos(s->heading);
                o.vy = s->speed * std::sin(s->heading);
                o.speed = std::abs(s->speed);
            }
            o.length = a.length;
            o.width = a.width;
            o.reach = 0.5 * std::hypot(a.length, a.width);
            o.distance = std::hypot(s->x - center.x, s->y - center.y);
            if (o.distance > c_.map_radius) continue;
            objects_.push_back(o);
        }
        std::sort(objects_.begin(), objects_.end(),
                  [](const pdm_object& a, const pdm_object& b) { return a.distance < b.distance || (a.distance == b.distance && a.id < b.id); });
        int vehicles = 0, pedestrians = 0, bicycles = 0, statics = 0;
        std::size_t kept = 0;
        for (std::size_t i = 0; i < objects_.size(); ++i) {
            const pdm_object& o = objects_[i];
            int* count = &vehicles;
            int cap = c_.max_vehicles;
            if (!o.agent) {
                count = &statics;
                cap = c_.max_static_objects;
            } else if (o.cls == agent_class::pedestrian) {
                count = &pedestrians;
                cap = c_.max_pedestrians;
            } else if (o.cls == agent_class::bicycle) {
                count = &bicycles;
                cap = c_.max_bicycles;
            }
            if (*count >= cap) continue;
            ++*count;
            if (boxes_intersect(center, geo.length, geo.width, o.pose, o.length, o.width)) {
                collided_.insert(std::lower_bound(collided_.begin(), collided_.end(), o.id), o.id);
                continue;
            }
            objects_[kept++] = o;
        }
        objects_.resize(kept);
    }

    /// The object's box center at time index k (the observation's sample of k).
    [[nodiscard]] pose2 at_index(const pdm_object& o, std::size_t k) const noexcept {
        const auto res = static_cast<std::size_t>(c_.observation_sample_interval);
        const double t = static_cast<double>((k / res) * res) * c_.dt;
        return {o.pose.x + o.vx * t, o.pose.y + o.vy * t, o.pose.heading};
    }

    /// The objects of the last observe(), nearest first.
    [[nodiscard]] const std::vector<pdm_object>& objects() const noexcept { return objects_; }
    /// The episode's collided tracks (sorted ids).
    [[nodiscard]] std::size_t collided_tracks() const noexcept { return collided_.size(); }
    /// Whether lane i is drivable (its polygon within the map radius) in the last select_lanes().
    [[nodiscard]] bool drivable(std::size_t i) const noexcept { return in_radius_[i] != 0; }
    /// Whether lane i is on the route in the last select_lanes().
    [[nodiscard]] bool on_route(std::size_t i) const noexcept { return on_route_[i] != 0; }

private:
    pdm_closed_config c_;
    std::vector<pdm_object> objects_;
    std::vector<unsigned char> in_radius_, on_route_;
    std::vector<std::size_t> on_route_list_;
    std::vector<std::int64_t> collided_;  // sorted
};

}  // namespace hype::sim
