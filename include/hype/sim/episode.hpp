#pragma once
/// \file
/// Closed-loop episodes of a recorded scene: which logged vehicles can be the ego, from which step and
/// for how long.
///
/// The ego of an episode is one logged vehicle, removed from the traffic; its logged track is the
/// expert. nuPlan's scenarios give the planner 2 s of history and run 15 s; NGSIM tracks are shorter, so
/// an episode runs as long as the ego's track allows after its history, up to `max_steps`, and a vehicle
/// whose track leaves fewer than `min_steps` is not an ego (the rule of issue 12: 2 s of history and at
/// least 5 s of episode).

#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/scene.hpp"

namespace hype::sim {

/// The rule that picks episodes (steps of the scene's dt, 0.1 s in the NGSIM scenes).
struct episode_rule {
    int history_steps = 20;  ///< logged steps before the start (2 s)
    int min_steps = 50;      ///< simulated steps at least (5 s)
    int max_steps = 150;     ///< simulated steps at most (15 s, nuPlan's scenario length)

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        require(history_steps >= 1 && history_steps <= 1000, "episode_rule.history_steps must be in [1, 1000]");
        require(min_steps >= 1 && min_steps <= max_steps, "episode_rule: need 1 <= min_steps <= max_steps");
        require(max_steps <= 100000, "episode_rule.max_steps must be at most 100000");
    }
};

/// One episode: the ego (an index into scene::agents), the step the simulation starts at (the ego has
/// `history_steps` logged steps before it) and the number of simulated steps.
struct episode {
    std::size_t ego = 0;
    int start_step = 0;
    int steps = 0;
};

/// The episodes of a scene under `rule`, one per vehicle whose track holds history_steps + min_steps
/// steps after its first: it starts history_steps after the track's first step and runs until the track
/// ends, at most max_steps. In agent order.
[[nodiscard]] inline std::vector<episode> find_episodes(const scene& sc, const episode_rule& rule = {}) {
    rule.validate();
    std::vector<episode> out;
    for (std::size_t i = 0; i < sc.agents.size(); ++i) {
        const agent& a = sc.agents[i];
        if (!hype::can_be_ego(a)) continue;  // a vehicle with a track, not a static obstacle
        const long long start = static_cast<long long>(a.first_step()) + rule.history_steps;
        const long long left = static_cast<long long>(a.last_step()) - start;
        if (left < rule.min_steps) continue;
        out.push_back({i, static_cast<int>(start), static_cast<int>(std::min<long long>(left, rule.max_steps))});
    }
    return out;
}

}  // namespace hype::sim
