// One full HYPE planning cycle on a real urban scene (BM_PlanningCycle/<configuration>): proposals,
// rasterization, occupancy per proposal, one MCTS of 200 iterations per proposal, plan selection.
// Counters: the mean time of each stage in ms.
//
//   BM_PlanningCycle/k3_fast_conditioned     the default: K = 3, fast cost, ego-conditioned occupancy
//   BM_PlanningCycle/k3_exact_conditioned    the exact cost policy
//   BM_PlanningCycle/k3_fast_unconditioned   occupancy not conditioned on the proposal
//   BM_PlanningCycle/k1_fast_conditioned     one proposal
//   BM_PlanningCycle/k3_fast_conditioned_2threads   the three searches on two threads (not one core)
#include <benchmark/benchmark.h>

#include <filesystem>

#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>

#include "urban_case.hpp"
#include <hype/planner/planner.hpp>

namespace {

using hype_bench::urban;

template <class Cost>
void BM_PlanningCycle(benchmark::State& state, std::size_t k, bool conditioned, unsigned threads) {
    const auto& u = urban();
    hype::planner_config cfg;
    cfg.proposals = k;
    cfg.threads = threads;
    hype::constant_velocity_params cv;
    cv.ego_conditioned = conditioned;
    hype::planner<hype::lane_following_proposals, hype::constant_velocity_occupancy, Cost> planner(
        cfg, hype::lane_following_proposals{}, hype::constant_velocity_occupancy(cv));
    (void)planner.plan(u.pc, u.rt);  // sizes the buffers and builds the footprint table
    hype::stage_timings sum;
    double cost = 0.0;
    for (auto _ : state) {
        const auto r = planner.plan(u.pc, u.rt);
        sum.proposal += r.timings.proposal;
        sum.rasterization += r.timings.rasterization;
        sum.occupancy += r.timings.occupancy;
        sum.mcts += r.timings.mcts;
        cost = r.cost;
        benchmark::DoNotOptimize(r.plan.states.data());
    }
    const double n = static_cast<double>(state.iterations());
    state.counters["proposal_ms"] = 1e3 * sum.proposal / n;
    state.counters["raster_ms"] = 1e3 * sum.rasterization / n;
    state.counters["occupancy_ms"] = 1e3 * sum.occupancy / n;
    state.counters["mcts_ms"] = 1e3 * sum.mcts / n;
    state.counters["plan_cost"] = cost;
    state.counters["agents"] = static_cast<double>(u.pc.others.size());
    state.SetLabel(u.sc.id);
}

void k3_fast_conditioned(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 3, true, 1); }
void k3_exact_conditioned(benchmark::State& s) { BM_PlanningCycle<hype::exact_grid_cost>(s, 3, true, 1); }
void k3_fast_unconditioned(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 3, false, 1); }
void k1_fast_conditioned(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 1, true, 1); }
void k3_fast_conditioned_2threads(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 3, true, 2); }

BENCHMARK(k3_fast_conditioned)->Name("BM_PlanningCycle/k3_fast_conditioned")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_exact_conditioned)->Name("BM_PlanningCycle/k3_exact_conditioned")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_fast_unconditioned)->Name("BM_PlanningCycle/k3_fast_unconditioned")->Unit(benchmark::kMillisecond);
BENCHMARK(k1_fast_conditioned)->Name("BM_PlanningCycle/k1_fast_conditioned")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_fast_conditioned_2threads)->Name("BM_PlanningCycle/k3_fast_conditioned_2threads")->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
