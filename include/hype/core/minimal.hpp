#pragma once
/// \file
/// Minimal conforming types, one per concept of hype/core/concepts.hpp. They document the
/// smallest thing a user has to write, and the tests use them to show that the search is generic.

#include <cmath>
#include <cstddef>

#include "hype/core/concepts.hpp"

namespace hype::minimal {

/// A point on a line driven by its velocity: the smallest Dynamics.
struct line_dynamics {
    using state_type = double;   // position
    using action_type = double;  // velocity
    [[nodiscard]] double step(double x, double v, double dt) const noexcept { return x + v * dt; }
};

/// Three candidates per level: keep the nominal velocity 1, or change it by -1 / +1.
struct three_way_heuristic {
    [[nodiscard]] std::size_t candidate_count(std::size_t /*level*/) const noexcept { return 3; }
    [[nodiscard]] double candidate(std::size_t index, std::size_t step) const noexcept {
        constexpr double offsets[3] = {0.0, -1.0, 1.0};
        return nominal(step) + offsets[index];
    }
    [[nodiscard]] double nominal(std::size_t /*step*/) const noexcept { return 1.0; }
};

/// Cost grows with the distance from a target position.
struct distance_cost {
    double target = 0.0;
    std::size_t horizon = 10;
    [[nodiscard]] double step_cost(double x, std::size_t /*step*/) const noexcept { return std::abs(x - target); }
    [[nodiscard]] std::size_t steps() const noexcept { return horizon; }
};

/// Follows the heuristic's nominal action, with no noise.
struct nominal_rollout {
    [[nodiscard]] double action(double /*x*/, std::size_t /*step*/, rng& /*g*/) const noexcept { return 1.0; }
};

static_assert(Dynamics<line_dynamics>);
static_assert(ProposalHeuristic<three_way_heuristic, line_dynamics>);
static_assert(CostVolume<distance_cost, double>);
static_assert(RolloutPolicy<nominal_rollout, line_dynamics>);

}  // namespace hype::minimal
