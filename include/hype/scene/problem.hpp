#pragma once
/// \file
/// Planning for a planning problem of a scenario file (CommonRoad's `<planningProblem>`), whose ego is
/// not among the recorded agents: the file gives only the ego's initial state and a goal.
///
/// hype plans for an agent of the scene with a second of history (hype::make_case). add_problem_agent
/// makes such an agent out of a planning problem: its initial state, extrapolated at constant velocity
/// and heading backwards over the history and forwards over the future. problem_route gives the
/// planner a route for it: through the goal lanes where the problem has reachable ones, else straight
/// on along the lane the initial pose is on.
///
/// The extrapolated "future" is not a recording: it is only there so that make_case finds the agent
/// over the whole case. Open-loop metrics against it (hype::evaluate_open_loop: ADE, FDE, progress
/// ratio, collisions "in the recording") measure nothing. The extrapolated history is what a vehicle
/// that had held its initial speed and heading would have driven; it may overlap recorded agents.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <queue>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// Options of add_problem_agent.
struct problem_agent_options {
    int history_steps = 10;  ///< extrapolated states before the initial step (make_case's default: 1 s at 10 Hz)
    int future_steps = 30;   ///< extrapolated states after it (make_case's default: 3 s at 10 Hz)
    /// The agent's box, m. The defaults are CommonRoad's vehicle type 2 (BMW 320i), the default vehicle
    /// of the solution writer; hype::io::commonroad_vehicle_parameters(type) (hype/io/commonroad_solution.hpp)
    /// has the box of each vehicle type.
    double length = 4.508;
    double width = 1.610;
    agent_class cls = agent_class::car;

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        require(history_steps >= 0 && history_steps <= 1'000'000,
                "problem_agent_options.history_steps must be in [0, 1e6]");
        require(future_steps >= 0 && future_steps <= 1'000'000,
                "problem_agent_options.future_steps must be in [0, 1e6]");
        require_positive(length, "problem_agent_options.length");
        require_positive(width, "problem_agent_options.width");
    }
};

/// Appends to `sc.agents` an agent for planning problem `problem` (an index into sc.problems) and returns
/// its index, so that hype::make_case(sc, index, initial step, history_steps, future_steps) plans for it.
///
/// Its track runs from the initial step - history_steps to the initial step + future_steps (steps before
/// 0 included: agent::present_at and state_at take negative steps). The state at the initial step is the
/// problem's initial state as read (its acceleration where the file gives one); every other state holds
/// the initial speed and heading at the position x0 + v t (cos h, sin h), t = (step - initial step) *
/// sc.dt, with acceleration 0 (has_accel = true). The box is options.length x options.width; the id is
/// the planning problem's id where no agent of the scene has it, else one not used by any agent (the
/// largest id + 1, or the smallest free non-negative id if that overflows).
///
/// Appending may reallocate sc.agents: references to its agents are invalidated (indices stay valid).
/// See the file comment: the extrapolated future is not a log.
/// \throws hype::invalid_argument if `problem` is out of range, the options are invalid, the initial
///         state is not finite, or the steps would leave the range of int.
[[nodiscard]] inline std::size_t add_problem_agent(scene& sc, std::size_t problem, const problem_agent_options& options = {}) {
    options.validate();
    if (problem >= sc.problems.size())
        throw invalid_argument("add_problem_agent: planning problem index " + std::to_string(problem) + " is out of range (the scene has " +
                               std::to_string(sc.problems.size()) + ")");
    const planning_problem& pp = sc.problems[problem];
    const agent_state& s0 = pp.initial;
    if (!s0.is_finite())
        throw invalid_argument("add_problem_agent: planning problem " + std::to_string(pp.id) + ": the initial state is not finite");
    require_positive(sc.dt, "add_problem_agent: scene dt");
    const long long first = static_cast<long long>(s0.step) - options.history_steps;
    const long long last = static_cast<long long>(s0.step) + options.future_steps;
    if (first < std::numeric_limits<int>::min() || last > std::numeric_limits<int>::max())
        throw invalid_argument("add_problem_agent: planning problem " + std::to_string(pp.id) + ": steps [" + std::to_string(first) +
                               ", " + std::to_string(last) + "] leave the range of int");

    agent a;
    a.id = pp.id;
    bool taken = false;
    std::int64_t largest = -1;
    for (const agent& o : sc.agents) {
        taken = taken || o.id == pp.id;
        largest = std::max(largest, o.id);
    }
    if (taken) {
        if (largest < std::numeric_limits<std::int64_t>::max()) {
            a.id = largest + 1;
        } else {  // the smallest non-negative id no agent has
            std::vector<std::int64_t> ids;
            ids.reserve(sc.agents.size());
            for (const agent& o : sc.agents) ids.push_back(o.id);
            std::sort(ids.begin(), ids.end());
            a.id = 0;
            for (std::int64_t id : ids)
                if (id == a.id) ++a.id;
                else if (id > a.id) break;
        }
    }
    a.cls = options.cls;
    a.length = options.length;
    a.width = options.width;
    const double c = std::cos(s0.heading), s = std::sin(s0.heading);
    a.track.reserve(static_cast<std::size_t>(last - first + 1));
    for (long long k = first; k <= last; ++k) {
        if (k == s0.step) {
            a.track.push_back(s0);
            continue;
        }
        agent_state st = s0;
        st.step = static_cast<int>(k);
        const double d = s0.speed * static_cast<double>(k - s0.step) * sc.dt;
        st.x = s0.x + d * c;
        st.y = s0.y + d * s;
        st.accel = 0.0;
        st.has_accel = true;
        a.track.push_back(st);
    }
    sc.agents.push_back(std::move(a));
    return sc.agents.size() - 1;
}

/// The planning case of planning problem `problem` (an index into sc.problems): its agent appended by
/// add_problem_agent(sc, problem, options) and hype::make_case at the initial step with the options'
/// history and future. The case points into `sc`, which must outlive it; see add_problem_agent for what
/// appending invalidates.
/// \throws hype::invalid_argument as add_problem_agent does.
[[nodiscard]] inline planning_case make_problem_case(scene& sc, std::size_t problem, const problem_agent_options& options = {}) {
    const std::size_t ego = add_problem_agent(sc, problem, options);
    return make_case(sc, ego, sc.problems[problem].initial.step, options.history_steps, options.future_steps);
}

/// A route for planning problem `problem` (an index into sc.problems), starting on a lane of its initial
/// pose.
///
/// Where the problem has goal lanes (planning_problem::goal_lanes) and one is reachable, the route follows
/// the fewest lanes to the nearest reachable goal lane, breadth-first over successors and same-direction
/// left and right neighbours (a neighbour is a lane change, see route::along), from any start lane: the
/// lane of the initial pose (lane_map::lane_of) and every other lane containing the initial position whose
/// centerline heading there is within pi/4 of the initial heading (at an intersection, the turning lanes
/// that begin beside the straight one; on ties the lane of the initial pose wins, then the smaller heading
/// error). Otherwise, and past the goal lane, it goes straight on (straight_route) from the lane of the
/// initial pose, or, if no lane matches the pose, from the nearest centerline. Either way it is at least
/// `min_length` meters long beyond the projection of the initial position onto its first lane, or as long
/// as the map allows. Empty when the map has no lanes.
/// \throws hype::invalid_argument if `problem` is out of range or its initial pose is not finite.
[[nodiscard]] inline route problem_route(const scene& sc, std::size_t problem, double min_length = 120.0) {
    if (problem >= sc.problems.size())
        throw invalid_argument("problem_route: planning problem index " + std::to_string(problem) + " is out of range (the scene has " +
                               std::to_string(sc.problems.size()) + ")");
    const planning_problem& pp = sc.problems[problem];
    const pose2 pose = pp.initial.pose();
    if (!pose.is_finite())
        throw invalid_argument("problem_route: planning problem " + std::to_string(pp.id) + ": the initial pose is not finite");
    const lane_map& map = sc.map;
    if (map.empty()) return {};
    std::optional<lane_match> m = map.lane_of(pose);
    if (!m) m = map.nearest_centerline(pp.initial.position());
    if (!m) return {};
    const vec2 p0 = pp.initial.position();
    auto along_from = [&](std::size_t lane_index) {  // arc length of the initial position on that lane
        const lane& l = map[lane_index];
        return project_onto(l.center, l.center_s, p0).s;
    };
    const double extra = std::max(0.0, min_length);

    // Breadth-first from the start lanes to the nearest goal lane.
    std::vector<bool> goal(map.size(), false);
    bool any_goal = false;
    for (std::int64_t id : pp.goal_lanes)
        if (const auto gi = map.find(id)) {
            goal[*gi] = true;
            any_goal = true;
        }
    std::vector<std::size_t> seq;
    if (any_goal) {
        // The start lanes: the lane of the pose, then the other lanes containing the position in the pose's
        // direction, by heading error.
        std::vector<std::pair<double, std::size_t>> others;
        for (std::size_t i : map.lanes_containing(p0)) {
            if (i == m->lane) continue;
            const lane& l = map[i];
            const double err = std::abs(wrap_angle(l.at(along_from(i)).heading - pose.heading));
            if (err <= std::numbers::pi / 4) others.emplace_back(err, i);
        }
        std::sort(others.begin(), others.end());
        constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
        std::vector<std::size_t> parent(map.size(), none);
        std::queue<std::size_t> open;
        parent[m->lane] = m->lane;
        open.push(m->lane);
        for (const auto& [err, i] : others) {
            parent[i] = i;
            open.push(i);
        }
        std::optional<std::size_t> reached;
        while (!open.empty()) {
            const std::size_t i = open.front();
            open.pop();
            if (goal[i]) {
                reached = i;
                break;
            }
            const lane& l = map[i];
            auto visit = [&](std::int64_t id) {
                const auto j = map.find(id);
                if (!j || parent[*j] != none) return;
                parent[*j] = i;
                open.push(*j);
            };
            for (std::int64_t id : l.successors) visit(id);
            if (l.left_neighbor.exists() && l.left_neighbor.same_direction) visit(l.left_neighbor.id);
            if (l.right_neighbor.exists() && l.right_neighbor.same_direction) visit(l.right_neighbor.id);
        }
        if (reached) {
            std::size_t i = *reached;
            for (; parent[i] != i; i = parent[i]) seq.push_back(i);
            seq.push_back(i);
            std::reverse(seq.begin(), seq.end());
        }
    }
    if (seq.empty()) return straight_route(map, m->lane, along_from(m->lane) + extra);
    const double need = along_from(seq.front()) + extra;
    return route_at_least(map, std::move(seq), {}, need);
}

}  // namespace hype
