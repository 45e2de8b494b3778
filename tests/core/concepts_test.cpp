// The shipped types satisfy the concepts; wrong types do not.
#include <gtest/gtest.h>

#include <hype/hype.hpp>

namespace {

using hype::control;
using hype::ego_state;
using heuristic = hype::perturbation_heuristic<control>;
using rollout = hype::structured_rollout<heuristic, hype::gaussian_control_noise>;

// Positive: everything hype ships.
static_assert(hype::Dynamics<hype::kinematic_bicycle>);
static_assert(hype::ConstrainedDynamics<hype::kinematic_bicycle>);
static_assert(hype::ProposalHeuristic<heuristic, hype::kinematic_bicycle>);
static_assert(hype::RolloutPolicy<rollout, hype::kinematic_bicycle>);
static_assert(hype::CostVolume<hype::exact_grid_cost, ego_state>);
static_assert(hype::CostVolume<hype::fast_grid_cost, ego_state>);
static_assert(hype::Dynamics<hype::minimal::line_dynamics>);
static_assert(!hype::ConstrainedDynamics<hype::minimal::line_dynamics>);
static_assert(hype::ProposalHeuristic<hype::minimal::three_way_heuristic, hype::minimal::line_dynamics>);
static_assert(hype::CostVolume<hype::minimal::distance_cost, double>);
static_assert(hype::RolloutPolicy<hype::minimal::nominal_rollout, hype::minimal::line_dynamics>);

// Negative: types missing a piece, or with the wrong signature.
struct no_action_type {
    using state_type = double;
    double step(double x, double, double) const { return x; }
};
struct step_returns_void {
    using state_type = double;
    using action_type = double;
    void step(double, double, double) const {}
};
struct step_not_const {
    using state_type = double;
    using action_type = double;
    double step(double x, double, double) { return x; }
};
static_assert(!hype::Dynamics<no_action_type>);
static_assert(!hype::Dynamics<step_returns_void>);
static_assert(!hype::Dynamics<step_not_const>);
static_assert(!hype::Dynamics<int>);

struct heuristic_without_nominal {
    std::size_t candidate_count(std::size_t) const { return 1; }
    double candidate(std::size_t, std::size_t) const { return 0.0; }
};
struct heuristic_wrong_action {
    std::size_t candidate_count(std::size_t) const { return 1; }
    std::string candidate(std::size_t, std::size_t) const { return {}; }
    double nominal(std::size_t) const { return 0.0; }
};
static_assert(!hype::ProposalHeuristic<heuristic_without_nominal, hype::minimal::line_dynamics>);
static_assert(!hype::ProposalHeuristic<heuristic_wrong_action, hype::minimal::line_dynamics>);
// The bicycle's heuristic does not fit a system whose action is a double.
static_assert(!hype::ProposalHeuristic<heuristic, hype::minimal::line_dynamics>);

struct cost_without_steps {
    double step_cost(double, std::size_t) const { return 0.0; }
};
static_assert(!hype::CostVolume<cost_without_steps, double>);
// A grid cost needs a pose: a bare double is not a state it can price.
static_assert(!hype::CostVolume<hype::exact_grid_cost, double>);

struct rollout_without_rng {
    double action(double, std::size_t) const { return 0.0; }
};
static_assert(!hype::RolloutPolicy<rollout_without_rng, hype::minimal::line_dynamics>);

TEST(Concepts, MinimalTypesDriveTheGenericSearch) {
    // The generic search on a 1-D toy: reach target 5 from 0 within 10 steps of 0.5 s with velocities
    // 0, 1 or 2. The nominal (velocity 1) ends at 5 but passes far from it before; the cost is the max
    // distance over the steps, so the best plans go fast early.
    hype::mcts_config cfg;
    cfg.iterations = 300;
    cfg.horizon = 10;
    cfg.dt = 0.5;
    cfg.steps_per_level = 2;
    hype::mcts search(hype::minimal::line_dynamics{}, cfg);
    hype::rng g(3);
    const auto r = search.search(0.0, hype::minimal::three_way_heuristic{}, hype::minimal::distance_cost{5.0, 10},
                                 hype::minimal::nominal_rollout{}, g);
    EXPECT_DOUBLE_EQ(r.nominal_cost, 4.5);  // first step: x = 0.5
    EXPECT_DOUBLE_EQ(r.cost, 4.0);          // velocity 2 first: x = 1.0 after one step
    EXPECT_EQ(r.states.size(), 11u);
    EXPECT_DOUBLE_EQ(r.controls[0], 2.0);
}

}  // namespace
