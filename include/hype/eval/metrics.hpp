#pragma once
/// \file
/// Open-loop planning metrics as the HYPE paper defines them for DeepUrban, computed against the
/// logged future of a planning case:
///  - collision: the ego's box (the ego agent's length and width, centered on the planned position with
///    the planned heading) intersects another agent's logged box at any future step (agents absent at a
///    step are not there to hit);
///  - off-road: the share of the planned future points (box centers, steps 1..T) outside the drivable
///    area (the union of the lane polygons);
///  - progress ratio: the distance travelled along the closest lane centerlines by the plan over the same
///    distance for the logged trajectory, capped at 1. Each point is projected onto the centerline of the
///    lane it is on (heading-aware lane_of, else the nearest centerline within 5 m, else the point itself),
///    and the distance is the sum of the projections' displacements along the lane direction, so lateral
///    moves (lane changes, wiggles) add nothing. When the logged trajectory progresses less than
///    `min_logged_progress` (a standing ego) the ratio is 1.
/// Also reported: the average and final displacement from the logged positions (ADE, FDE).
///
/// Collision classes (nuPlan's no_ego_at_fault_collisions, see classify_collision). Every agent the ego
/// touches is one collision_event, at the first step of contact, classified in this order:
///  - stopped ego: the ego's speed (from the plan's positions) is at most `stopped_speed`;
///  - stopped track: the agent's logged speed is at most `stopped_speed`;
///  - active rear: the agent's center lies more than `rear_angle` from the ego's heading, seen from the
///    ego's rear axle (`rear_axle_offset` x length behind the box center);
///  - active front: the ego's front edge (front-left to front-right corner) meets the agent's box;
///  - active lateral: otherwise.
/// At fault: active front, stopped track, and active lateral when the ego is not within one lane or a
/// chain of connected lanes (predecessor / successor) at that step: a corner in no lane (off the map),
/// or corners in lanes that are not connected (changing lanes). Stopped-ego and rear collisions are not
/// the ego's fault. A collision that the recording itself has (the logged ego box overlaps the same
/// agent at the same step: NGSIM boxes overlap now and then) is flagged `in_recording` and not charged
/// to the plan: `at_fault_collision` counts only at-fault events that are not in the recording.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/eval/collision.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// Distance travelled along the closest lane centerlines by a sequence of poses (see the file comment).
[[nodiscard]] inline double centerline_progress(const lane_map& map, std::span<const pose2> poses) {
    if (poses.size() < 2) return 0.0;
    std::vector<vec2> q(poses.size()), tangent(poses.size());
    for (std::size_t k = 0; k < poses.size(); ++k) {
        const pose2& p = poses[k];
        std::optional<lane_match> m = map.lane_of(p, std::numbers::pi / 2, 5.0);
        if (!m) m = map.nearest_centerline({p.x, p.y}, 5.0);
        if (m) {
            const lane& l = map[m->lane];
            const pose2 on = l.at(m->projection.s);
            q[k] = {on.x, on.y};
            tangent[k] = {std::cos(on.heading), std::sin(on.heading)};
        } else {
            q[k] = {p.x, p.y};
            tangent[k] = {std::cos(p.heading), std::sin(p.heading)};
        }
    }
    double total = 0.0;
    for (std::size_t k = 0; k + 1 < poses.size(); ++k) total += (q[k + 1] - q[k]).dot(tangent[k]);
    return std::max(0.0, total);
}

struct open_loop_config {
    double min_logged_progress = 1.0;  ///< m: below, the progress ratio is 1
    double stopped_speed = 5e-2;       ///< m/s: nuPlan's "stopped" threshold for the ego and the agents
    double rear_angle = 150.0 * std::numbers::pi / 180.0;  ///< rad: an agent farther off the heading is behind
    double rear_axle_offset = 0.28;    ///< rear axle behind the box center, as a share of the ego length
    /// The collision classification's part.
    [[nodiscard]] collision_config collision() const noexcept { return {stopped_speed, rear_angle, rear_axle_offset}; }
};

/// One agent touched by the plan, at the first step of contact.
struct collision_event {
    int step = 0;                 ///< 1-based future step
    std::int64_t agent = -1;      ///< the agent's id
    collision_type type = collision_type::active_front;
    bool at_fault = false;        ///< by the class (and, for lateral ones, the ego's lane situation)
    bool in_recording = false;    ///< the logged ego overlaps the same agent at the same step
    [[nodiscard]] bool charged() const noexcept { return at_fault && !in_recording; }
};

struct open_loop_metrics {
    bool collision = false;
    int first_collision_step = -1;   ///< 1-based future step of the first collision, -1 if none
    std::int64_t collided_with = -1; ///< id of the agent hit first
    double off_road = 0.0;           ///< share of planned future points off the drivable area
    double progress = 1.0;           ///< progress ratio, capped at 1
    double planned_progress = 0.0;   ///< m along the centerlines
    double logged_progress = 0.0;    ///< m along the centerlines
    double ade = 0.0;                ///< m, mean distance to the logged positions over steps 1..T
    double fde = 0.0;                ///< m, at step T
    std::vector<collision_event> collisions;  ///< every agent touched, at its first step of contact, in step order
    bool at_fault_collision = false;  ///< some collision is at fault and not in the recording
    bool recorded_collision = false;  ///< some collision is one the recording has too
    int first_at_fault_step = -1;     ///< step of the first charged collision, -1 if none

    /// Number of collisions of class t.
    [[nodiscard]] std::size_t count(collision_type t) const noexcept {
        return static_cast<std::size_t>(
            std::count_if(collisions.begin(), collisions.end(), [t](const collision_event& e) { return e.type == t; }));
    }
};

/// The metrics of a plan given in the world frame as poses for steps 0..T (plan[0] = now) against the
/// logged future of case c (T = c.future.size()). Throws hype::invalid_argument if the plan is shorter
/// than the logged future or has a NaN pose.
[[nodiscard]] inline open_loop_metrics evaluate_open_loop(const planning_case& c, std::span<const pose2> plan,
                                                          const open_loop_config& opt = {}) {
    if (!c.source) throw invalid_argument("evaluate_open_loop: empty planning case");
    const std::size_t T = c.future.size();
    if (plan.size() < T + 1)
        throw invalid_argument("evaluate_open_loop: the plan has " + std::to_string(plan.size()) + " poses, need " +
                               std::to_string(T + 1));
    for (const pose2& p : plan)
        if (!p.is_finite())
            throw invalid_argument("evaluate_open_loop: the plan has a NaN or infinite pose");
    const scene& sc = *c.source;
    const agent& ego = c.ego_agent();
    open_loop_metrics m;
    int off = 0;
    std::vector<bool> hit(sc.agents.size(), false);
    for (std::size_t t = 1; t <= T; ++t) {
        const pose2& p = plan[t];
        if (!sc.map.is_drivable({p.x, p.y})) ++off;
        const double d = std::hypot(p.x - c.future[t - 1].x, p.y - c.future[t - 1].y);
        m.ade += d;
        if (t == T) m.fde = d;
        const int step = c.step + static_cast<int>(t);
        const double ego_speed = std::hypot(p.x - plan[t - 1].x, p.y - plan[t - 1].y) / sc.dt;
        const pose2 logged_ego = c.future[t - 1].pose();
        int lanes_ok = -1;  // the ego's lane situation at this step, computed on demand
        for (std::size_t i = 0; i < sc.agents.size(); ++i) {
            if (i == c.ego || hit[i]) continue;
            const agent& a = sc.agents[i];
            const agent_state* s = a.state_at(step);
            if (!s) continue;
            // Cheap rejection by center distance before the separating axis test.
            const double reach = 0.5 * (std::hypot(ego.length, ego.width) + std::hypot(a.length, a.width));
            if (std::abs(s->x - p.x) > reach || std::abs(s->y - p.y) > reach) continue;
            if (!boxes_intersect(p, ego.length, ego.width, s->pose(), a.length, a.width)) continue;
            hit[i] = true;
            collision_event e;
            e.step = static_cast<int>(t);
            e.agent = a.id;
            e.type = classify_collision(p, ego.length, ego.width, ego_speed, s->pose(), a.length, a.width, s->speed, opt.collision());
            e.at_fault = collision_at_fault(e.type, [&] {
                if (lanes_ok < 0) lanes_ok = ego_within_connected_lanes(sc.map, p, ego.length, ego.width) ? 1 : 0;
                return lanes_ok == 0;
            });
            e.in_recording = boxes_intersect(logged_ego, ego.length, ego.width, s->pose(), a.length, a.width);
            if (!m.collision) {
                m.collision = true;
                m.first_collision_step = e.step;
                m.collided_with = e.agent;
            }
            m.recorded_collision = m.recorded_collision || e.in_recording;
            if (e.charged() && !m.at_fault_collision) {
                m.at_fault_collision = true;
                m.first_at_fault_step = e.step;
            }
            m.collisions.push_back(e);
        }
    }
    m.off_road = T ? static_cast<double>(off) / static_cast<double>(T) : 0.0;
    m.ade = T ? m.ade / static_cast<double>(T) : 0.0;
    std::vector<pose2> logged;
    logged.reserve(T + 1);
    logged.push_back(c.current().pose());
    for (const agent_state& s : c.future) logged.push_back(s.pose());
    m.planned_progress = centerline_progress(sc.map, plan.first(T + 1));
    m.logged_progress = centerline_progress(sc.map, logged);
    m.progress = m.logged_progress < opt.min_logged_progress ? 1.0 : std::min(1.0, m.planned_progress / m.logged_progress);
    return m;
}

/// Running means of open-loop metrics over cases (the paper's table: collision rate, off-road, progress).
struct metric_summary {
    std::size_t cases = 0;
    double collisions = 0.0, off_road = 0.0, progress = 0.0, ade = 0.0, fde = 0.0;
    double at_fault = 0.0;  ///< cases with a charged collision
    double recorded = 0.0;  ///< cases with a collision the recording has too
    std::array<std::size_t, 5> by_type{};  ///< collision events per collision_type
    void add(const open_loop_metrics& m) {
        ++cases;
        collisions += m.collision ? 1.0 : 0.0;
        at_fault += m.at_fault_collision ? 1.0 : 0.0;
        recorded += m.recorded_collision ? 1.0 : 0.0;
        for (const collision_event& e : m.collisions) ++by_type[static_cast<std::size_t>(e.type)];
        off_road += m.off_road;
        progress += m.progress;
        ade += m.ade;
        fde += m.fde;
    }
    [[nodiscard]] double collision_rate() const noexcept { return cases ? collisions / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double at_fault_rate() const noexcept { return cases ? at_fault / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double recorded_rate() const noexcept { return cases ? recorded / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double mean_off_road() const noexcept { return cases ? off_road / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double mean_progress() const noexcept { return cases ? progress / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double mean_ade() const noexcept { return cases ? ade / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double mean_fde() const noexcept { return cases ? fde / static_cast<double>(cases) : 0.0; }
};

}  // namespace hype
