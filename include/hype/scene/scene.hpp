#pragma once
/// \file
/// A recorded scene (map, agents, planning problems) and the helpers that turn it into planning cases
/// for evaluation: choose as ego an agent present for the whole scene, take its logged history and
/// future, and treat every other agent as traffic.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <cmath>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"

namespace hype {

/// A planning problem of the file (CommonRoad): the initial state of the removed recorded vehicle and
/// its goal, where given.
struct planning_problem {
    std::int64_t id = 0;
    agent_state initial;
    std::optional<int> goal_time_start, goal_time_end;  ///< steps
    std::vector<std::int64_t> goal_lanes;              ///< goal lanelet ids, if the goal is lane-based
};

struct scene {
    std::string id;      ///< benchmark id
    std::string source;  ///< file the scene was read from, if any
    /// The file format's version where the scene was read from a file: CommonRoad's commonRoadVersion
    /// ("2018b" or "2020a"). Empty for scenes built in code (e.g. the synthetic town).
    std::string format_version;
    double dt = 0.1;     ///< s per step
    lane_map map;
    std::vector<agent> agents;
    std::vector<planning_problem> problems;

    /// Number of steps covered by the agents' tracks: 1 + the largest last step (0 without agents).
    [[nodiscard]] int steps() const noexcept {
        int n = 0;
        for (const agent& a : agents) n = std::max(n, a.last_step() + 1);
        return n;
    }
    [[nodiscard]] const agent* find_agent(std::int64_t id) const noexcept {
        for (const agent& a : agents)
            if (a.id == id) return &a;
        return nullptr;
    }
};

/// Indices of the agents present at every step of [first, last].
[[nodiscard]] inline std::vector<std::size_t> agents_present_between(const scene& sc, int first, int last) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < sc.agents.size(); ++i)
        if (sc.agents[i].present_at(first) && sc.agents[i].present_at(last)) out.push_back(i);
    return out;
}

/// Candidate egos: the agents present for the whole scene (step 0 to steps() - 1).
[[nodiscard]] inline std::vector<std::size_t> ego_candidates(const scene& sc) {
    return sc.steps() == 0 ? std::vector<std::size_t>{} : agents_present_between(sc, 0, sc.steps() - 1);
}

/// The default ego: the candidate that travels farthest over the scene (ties: lower id). Throws if no
/// agent lasts the whole scene.
[[nodiscard]] inline std::size_t choose_ego(const scene& sc) {
    const auto cands = ego_candidates(sc);
    if (cands.empty()) throw invalid_argument("scene " + sc.id + ": no agent is present for the whole scene");
    std::size_t best = cands.front();
    double best_dist = -1.0;
    for (std::size_t i : cands) {
        const agent& a = sc.agents[i];
        double d = 0.0;
        for (std::size_t k = 1; k < a.track.size(); ++k)
            d += std::hypot(a.track[k].x - a.track[k - 1].x, a.track[k].y - a.track[k - 1].y);
        if (d > best_dist + 1e-9 || (std::abs(d - best_dist) <= 1e-9 && a.id < sc.agents[best].id)) {
            best_dist = d;
            best = i;
        }
    }
    return best;
}

/// One planning problem taken from a recording: the ego agent at step `step`, its logged history
/// (oldest first, ending with the current state) and logged future, and the other agents as traffic.
struct planning_case {
    const scene* source = nullptr;  ///< the recording (not owned: it must outlive the case; see make_case)
    std::size_t ego = 0;  ///< index into source->agents
    int step = 0;         ///< the current step
    std::vector<agent_state> history;  ///< history_steps + 1 states, history.back() is the current state
    std::vector<agent_state> future;   ///< future_steps logged states after the current one
    std::vector<std::size_t> others;   ///< agents (not the ego) present at the current step
    frame2 ego_frame;                  ///< the ego frame: origin at the current ego pose

    [[nodiscard]] const agent& ego_agent() const { return source->agents[ego]; }
    [[nodiscard]] const agent_state& current() const { return history.back(); }
};

/// Builds the planning case of agent `ego` at `step`, with `history_steps` past and `future_steps`
/// future states (1 s and 3 s at 10 Hz by default). Throws hype::invalid_argument if the ego is not
/// present over [step - history_steps, step + future_steps]. The case refers to `sc`, which must
/// outlive it.
[[nodiscard]] inline planning_case make_case(const scene& sc, std::size_t ego, int step, int history_steps = 10,
                                             int future_steps = 30) {
    if (ego >= sc.agents.size()) throw invalid_argument("make_case: ego index out of range");
    if (history_steps < 0 || future_steps < 0) throw invalid_argument("make_case: negative history or future");
    const agent& a = sc.agents[ego];
    if (!a.present_at(step - history_steps) || !a.present_at(step + future_steps))
        throw invalid_argument("make_case: agent " + std::to_string(a.id) + " is not present over steps [" +
                               std::to_string(step - history_steps) + ", " + std::to_string(step + future_steps) + "]");
    planning_case c;
    c.source = &sc;
    c.ego = ego;
    c.step = step;
    for (int k = step - history_steps; k <= step; ++k) c.history.push_back(*a.state_at(k));
    for (int k = step + 1; k <= step + future_steps; ++k) c.future.push_back(*a.state_at(k));
    for (std::size_t i = 0; i < sc.agents.size(); ++i)
        if (i != ego && sc.agents[i].present_at(step)) c.others.push_back(i);
    c.ego_frame = frame2(c.current().pose());
    return c;
}
/// A case points at its scene: building one from a temporary scene would dangle, so it does not compile.
planning_case make_case(const scene&& sc, std::size_t ego, int step, int history_steps = 10, int future_steps = 30) = delete;

/// How logged_future_trajectory turns a case's logged future into a trajectory.
struct logged_future_options {
    /// Future states taken (clipped to those the case has): the trajectory has steps + 1 states.
    std::size_t steps = std::numeric_limits<std::size_t>::max();
    double dt = 0.1;                ///< s, the trajectory's time step
    bool nonnegative_speed = true;  ///< speeds (the current one too) clipped at 0, max(0, v); else as logged
};

/// The logged ego future of `c` as a trajectory in the ego frame, as a proposal model returns one (e.g.
/// the truth that proposals are scored against, or the proposal an occupancy model is conditioned on):
/// states[0] is the ego now (origin, heading 0, the current speed), states[t] the future state t's pose
/// through c.ego_frame.to_local with its speed; acceleration and steering 0; t0 0 and no controls. Writes
/// into `out`, keeping its capacity.
inline void logged_future_trajectory(const planning_case& c, const logged_future_options& opt, trajectory& out) {
    const auto speed = [&opt](double v) { return opt.nonnegative_speed ? std::max(0.0, v) : v; };
    const std::size_t steps = std::min(opt.steps, c.future.size());
    out.t0 = 0.0;
    out.dt = opt.dt;
    out.controls.clear();
    out.states.assign(1, ego_state{0.0, 0.0, 0.0, speed(c.current().speed), 0.0, 0.0});
    for (std::size_t t = 0; t < steps; ++t) {
        const pose2 q = c.ego_frame.to_local(c.future[t].pose());
        out.states.push_back({q.x, q.y, q.heading, speed(c.future[t].speed), 0.0, 0.0});
    }
}

/// logged_future_trajectory into a new trajectory.
[[nodiscard]] inline trajectory logged_future_trajectory(const planning_case& c, const logged_future_options& opt = {}) {
    trajectory out;
    logged_future_trajectory(c, opt, out);
    return out;
}

/// The steps at which agent `ego` can be planned for with the given history and future, every `stride`.
[[nodiscard]] inline std::vector<int> planning_steps(const scene& sc, std::size_t ego, int history_steps = 10,
                                                     int future_steps = 30, int stride = 10) {
    if (stride < 1) throw invalid_argument("planning_steps: stride must be >= 1");
    if (ego >= sc.agents.size()) throw invalid_argument("planning_steps: ego index out of range");
    std::vector<int> out;
    const agent& a = sc.agents[ego];
    for (int k = a.first_step() + history_steps; k + future_steps <= a.last_step(); k += stride) out.push_back(k);
    return out;
}

/// How far a scene's tracks move against their stated speeds: the median, over every pair of
/// consecutive states of an agent whose stated speeds both exceed `min_speed` (m/s), of the distance
/// between the two positions over dt, divided by the mean of the two stated speeds. About 1 for a
/// consistent recording; 2 when the positions move twice as far as the speeds say. Empty with fewer than
/// `min_samples` such pairs (a scene of parked or slow vehicles says nothing).
[[nodiscard]] inline std::optional<double> speed_position_factor(const scene& sc, double min_speed = 2.0, std::size_t min_samples = 20) {
    std::vector<double> ratios;
    if (!(sc.dt > 0.0) || !std::isfinite(sc.dt)) return std::nullopt;
    for (const agent& a : sc.agents)
        for (std::size_t k = 1; k < a.track.size(); ++k) {
            const agent_state &p = a.track[k - 1], &q = a.track[k];
            if (q.step != p.step + 1 || !(p.speed > min_speed) || !(q.speed > min_speed)) continue;
            const double moved = std::hypot(q.x - p.x, q.y - p.y) / sc.dt;
            const double r = moved / (0.5 * (p.speed + q.speed));
            if (std::isfinite(r)) ratios.push_back(r);
        }
    if (ratios.size() < std::max<std::size_t>(1, min_samples)) return std::nullopt;
    const auto mid = ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2);
    std::nth_element(ratios.begin(), mid, ratios.end());
    return *mid;
}

}  // namespace hype
