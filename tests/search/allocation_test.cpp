// The search allocates nothing per iteration in steady state: after a first call has sized the
// buffers, further searches into the same result object perform no heap allocation at all.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include <hype/hype.hpp>

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

// Counting replacements of the global allocation functions (for this test executable only). They
// pair malloc with free, which GCC's mismatched-new-delete heuristic cannot see through.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t n) {
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
    if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
    return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace {

using hype::control;
using hype::ego_state;
using heuristic_t = hype::bicycle_heuristic;
using rollout_t = hype::bicycle_rollout;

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
    cost.set_reference(std::span<const ego_state>(proposal));
    const auto offsets = hype::control_perturbations();
    heuristic_t heuristic(offsets, nominal);
    const rollout_t rollout(heuristic, {});
    hype::bicycle_mcts<Cost> search(bicycle, cfg);
    hype::bicycle_search_result result;
    hype::rng g(1);
    search.search_into(start, heuristic, cost, rollout, g, result);  // sizes every buffer

    g_allocations = 0;
    g_counting = true;
    for (int i = 0; i < 5; ++i) {
        cost.set_occupancy(occ.view());             // a new planning cycle: re-bind the volume
        heuristic.set_nominal(nominal);             // and re-guide the heuristic
        cost.set_reference(std::span<const ego_state>(proposal));
        search.search_into(start, heuristic, cost, rollout, g, result);
    }
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0);
    EXPECT_EQ(result.stats.iterations, cfg.iterations);
    EXPECT_LT(result.cost, result.nominal_cost);
}

TEST(MctsAllocation, NoHeapAllocationInSteadyStateExact) { expect_no_allocation_in_steady_state<hype::exact_grid_cost>(); }
TEST(MctsAllocation, NoHeapAllocationInSteadyStateFast) { expect_no_allocation_in_steady_state<hype::fast_grid_cost>(); }

TEST(MctsAllocation, TheCounterSeesAllocations) {
    // Guards the test above against a counter that cannot fail.
    g_allocations = 0;
    g_counting = true;
    auto* v = new std::vector<int>(100);
    g_counting = false;
    delete v;
    EXPECT_GE(g_allocations.load(), 2);
}

}  // namespace
