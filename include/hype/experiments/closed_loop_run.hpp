#pragma once
/// \file
/// The closed-loop run that hype_simulate drives and the Python module's hype.simulate binds: the
/// simulator's configuration from a run's lengths in seconds (closed_loop_setup), the values of an
/// episode's row (episode_score, episode_at_fault, simulated_steps), and the totals of a table cell
/// (closed_loop_totals). The episodes themselves are sim::find_episodes', run by sim::simulator.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/eval/closed_loop.hpp"
#include "hype/sim/simulator.hpp"

namespace hype {

/// The lengths of a closed-loop run, in seconds (hype_simulate's --history, --min-episode,
/// --max-episode, --step-deadline).
struct closed_loop_run_options {
    double history_s = 2.0;      ///< logged history before an episode
    double min_episode_s = 5.0;  ///< the shortest episode
    double max_episode_s = 15.0; ///< the longest episode
    double step_deadline_s = 0.0;  ///< a planner step longer than this fails its episode (0: no deadline)
    bool record_plans = false;   ///< keep every step's plan (for pictures)
};

/// The simulator's configuration of a run at time step `dt` (the simulation's 0.1 s): the episode rule
/// in steps (rounded), the planner's history at most the episode's. Throws hype::invalid_argument naming
/// the first bad length (not finite, negative, over an hour, the shortest episode over the longest).
[[nodiscard]] inline sim::simulation_config closed_loop_setup(const closed_loop_run_options& o, double dt = 0.1) {
    for (const double s : {o.history_s, o.min_episode_s, o.max_episode_s, o.step_deadline_s})
        require(std::isfinite(s) && s >= 0.0 && s <= 3600.0, "closed-loop run: every length must be in [0, 3600] s");
    require(o.min_episode_s <= o.max_episode_s, "closed-loop run: the shortest episode must not exceed the longest");
    sim::simulation_config c;
    c.rule.history_steps = static_cast<int>(std::lround(o.history_s / dt));
    c.rule.min_steps = static_cast<int>(std::lround(o.min_episode_s / dt));
    c.rule.max_steps = static_cast<int>(std::lround(o.max_episode_s / dt));
    c.planner_history_steps = std::min(c.planner_history_steps, c.rule.history_steps);
    c.record_plans = o.record_plans;
    c.step_deadline_s = o.step_deadline_s;
    return c;
}

/// An episode's score in the tables: its nuPlan-style score, 0 when it failed.
[[nodiscard]] inline double episode_score(const sim::episode_result& r) noexcept { return r.failed ? 0.0 : r.report.score; }

/// Whether an episode that did not fail had an at-fault collision (its collision multiplier below 1).
[[nodiscard]] inline bool episode_at_fault(const sim::episode_result& r) noexcept {
    return !r.failed && r.report.collisions.score < 1.0;
}

/// The steps an episode simulated (the ego's history less its first state; 0 for none).
[[nodiscard]] inline std::size_t simulated_steps(const sim::episode_result& r) noexcept {
    return r.history.ego.empty() ? 0 : r.history.ego.size() - 1;
}

/// A cell of the closed-loop tables (one mode, group of episodes and method): the reports of the
/// episodes that ran to the end, the failed ones, and the time spent.
struct closed_loop_totals {
    std::vector<closed_loop_report> reports;
    std::size_t failed = 0;
    double planner_s = 0.0, simulator_s = 0.0;  ///< sums over the episodes
    std::size_t steps = 0;                      ///< simulated steps, summed

    void add(const sim::episode_result& r) {
        if (r.failed)
            ++failed;
        else
            reports.push_back(r.report);
        planner_s += r.planner_s;
        simulator_s += r.simulator_s;
        steps += simulated_steps(r);
    }
    /// Episodes, failed ones included.
    [[nodiscard]] std::size_t episodes() const noexcept { return reports.size() + failed; }
    /// The share of the episodes that ran to the end with an at-fault collision (0 when none ran).
    [[nodiscard]] double at_fault_share() const noexcept {
        if (reports.empty()) return 0.0;
        double n = 0.0;
        for (const auto& r : reports) n += r.collisions.score < 1.0 ? 1.0 : 0.0;
        return n / static_cast<double>(reports.size());
    }
    /// Planner and simulator time per simulated step, ms.
    [[nodiscard]] double planner_ms_per_step() const noexcept { return 1e3 * planner_s / (steps ? static_cast<double>(steps) : 1.0); }
    [[nodiscard]] double simulator_ms_per_step() const noexcept {
        return 1e3 * simulator_s / (steps ? static_cast<double>(steps) : 1.0);
    }
};

}  // namespace hype
