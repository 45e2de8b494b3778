// The search allocates nothing per iteration in steady state: after a first call has sized the
// buffers, further searches into the same result object perform no heap allocation at all.
#include <gtest/gtest.h>

#include <vector>

#include <hype/hype.hpp>

#include "../support/allocation_counter.hpp"

namespace {

using hype::control;
using hype::ego_state;

template <class Cost>
void expect_no_allocation_in_steady_state() {
    hype::kinematic_bicycle bicycle;
    hype::mcts_config cfg;
    const ego_state start{0.0, 0.0, 0.0, 10.0, 0.0, 0.0};
    const std::vector<control> nominal(cfg.horizon, control{});
    const auto proposal = hype::simulate(bicycle, start, std::span<const control>(nominal), cfg.dt);
    hype::occupancy_volume occ(hype::grid_spec{}, cfg.horizon);
    for (std::size_t t = 1; t <= cfg.horizon; ++t) occ.add_disk(t, 15.0, 0.0, 1.5, 1.0f);
    Cost cost;
    cost.set_occupancy(occ.view());
    cost.set_reference(proposal);
    const auto offsets = hype::control_perturbations();
    hype::perturbation_heuristic<control> heuristic(offsets, nominal);
    const hype::structured_rollout rollout(heuristic, hype::gaussian_control_noise{});
    hype::mcts search(bicycle, cfg);
    hype::search_result<ego_state, control> result;
    hype::rng g(1);
    search.search_into(start, heuristic, cost, rollout, g, result);  // sizes every buffer

    long allocations = 0;
    {
    const hype_test::allocation_scope scope;
    for (int i = 0; i < 5; ++i) {
        cost.set_occupancy(occ.view());             // a new planning cycle: re-bind the volume
        heuristic.set_nominal(nominal);             // and re-guide the heuristic
        cost.set_reference(proposal);
        search.search_into(start, heuristic, cost, rollout, g, result);
    }
    allocations = scope.count();
    }
    EXPECT_EQ(allocations, 0);
    EXPECT_EQ(result.stats.iterations, cfg.iterations);
    EXPECT_LT(result.cost, result.nominal_cost);
}

TEST(MctsAllocation, NoHeapAllocationInSteadyStateExact) { expect_no_allocation_in_steady_state<hype::exact_grid_cost>(); }
TEST(MctsAllocation, NoHeapAllocationInSteadyStateFast) { expect_no_allocation_in_steady_state<hype::fast_grid_cost>(); }

TEST(MctsAllocation, TheCounterSeesAllocations) {
    // Guards the test above against a counter that cannot fail.
    long n = 0;
    {
        const hype_test::allocation_scope scope;
        auto* v = new std::vector<int>(100);
        n = scope.count();
        delete v;
    }
    EXPECT_GE(n, 2);
}

}  // namespace
