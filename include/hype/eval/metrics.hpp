#pragma once
/// \file
/// Open-loop planning metrics as the HYPE paper defines them for DeepUrban, computed against the
/// logged future of a planning case:
///  - collision: the ego's box (the ego agent's length and width, centred on the planned position with
///    the planned heading) intersects another agent's logged box at any future step (agents absent at a
///    step are not there to hit);
///  - off-road: the share of the planned future points (box centres, steps 1..T) outside the drivable
///    area (the union of the lane polygons);
///  - progress ratio: the distance travelled along the closest lane centerlines by the plan over the same
///    distance for the logged trajectory, capped at 1. Each point is projected onto the centerline of the
///    lane it is on (heading-aware lane_of, else the nearest centerline within 5 m, else the point itself),
///    and the distance is the sum of the projections' displacements along the lane direction, so lateral
///    moves (lane changes, wiggles) add nothing. When the logged trajectory progresses less than
///    `min_logged_progress` (a standing ego) the ratio is 1.
/// Also reported: the average and final displacement from the logged positions (ADE, FDE).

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

struct open_loop_options {
    double min_logged_progress = 1.0;  ///< m: below, the progress ratio is 1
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
};

/// The metrics of a plan given in the world frame as poses for steps 0..T (plan[0] = now) against the
/// logged future of case c (T = c.future.size()). Throws hype::invalid_argument if the plan is shorter
/// than the logged future or has a NaN pose.
[[nodiscard]] inline open_loop_metrics evaluate_open_loop(const planning_case& c, std::span<const pose2> plan,
                                                          const open_loop_options& opt = {}) {
    if (!c.source) throw invalid_argument("evaluate_open_loop: empty planning case");
    const std::size_t T = c.future.size();
    if (plan.size() < T + 1)
        throw invalid_argument("evaluate_open_loop: the plan has " + std::to_string(plan.size()) + " poses, need " +
                               std::to_string(T + 1));
    for (const pose2& p : plan)
        if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.heading)))
            throw invalid_argument("evaluate_open_loop: the plan has a NaN or infinite pose");
    const scene& sc = *c.source;
    const agent& ego = c.ego_agent();
    open_loop_metrics m;
    int off = 0;
    for (std::size_t t = 1; t <= T; ++t) {
        const pose2& p = plan[t];
        if (!sc.map.is_drivable({p.x, p.y})) ++off;
        const double d = std::hypot(p.x - c.future[t - 1].x, p.y - c.future[t - 1].y);
        m.ade += d;
        if (t == T) m.fde = d;
        if (m.collision) continue;
        const int step = c.step + static_cast<int>(t);
        for (std::size_t i = 0; i < sc.agents.size(); ++i) {
            if (i == c.ego) continue;
            const agent& a = sc.agents[i];
            const agent_state* s = a.state_at(step);
            if (!s) continue;
            // Cheap rejection by centre distance before the separating axis test.
            const double reach = 0.5 * (std::hypot(ego.length, ego.width) + std::hypot(a.length, a.width));
            if (std::abs(s->x - p.x) > reach || std::abs(s->y - p.y) > reach) continue;
            if (boxes_intersect(p, ego.length, ego.width, s->pose(), a.length, a.width)) {
                m.collision = true;
                m.first_collision_step = static_cast<int>(t);
                m.collided_with = a.id;
                break;
            }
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
    void add(const open_loop_metrics& m) {
        ++cases;
        collisions += m.collision ? 1.0 : 0.0;
        off_road += m.off_road;
        progress += m.progress;
        ade += m.ade;
        fde += m.fde;
    }
    [[nodiscard]] double collision_rate() const noexcept { return cases ? collisions / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double mean_off_road() const noexcept { return cases ? off_road / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double mean_progress() const noexcept { return cases ? progress / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double mean_ade() const noexcept { return cases ? ade / static_cast<double>(cases) : 0.0; }
    [[nodiscard]] double mean_fde() const noexcept { return cases ? fde / static_cast<double>(cases) : 0.0; }
};

}  // namespace hype
