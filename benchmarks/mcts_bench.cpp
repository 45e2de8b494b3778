// MCTS throughput at the paper's settings (200 iterations, 30 steps of 0.1 s, 400 x 400 grid at
// 0.25 m) for each cost policy, and the cost of one footprint evaluation per policy.
//
//   BM_Mcts/<policy>            one search of one proposal; counters iters_per_s, rollouts_per_s
//   BM_MctsThreeProposals/<policy>  three searches (K = 3), the paper's MCTS row (0.396 s)
//   BM_Footprint/<policy>       one footprint cost evaluation
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>
#include <vector>

#include <hype/hype.hpp>

namespace {

using hype::control;
using hype::ego_state;

// A synthetic urban-like scene in the ego frame: the ego at 10 m/s behind a slower lead vehicle (the
// straight proposal runs into it near the end of the horizon, so the search has to brake or swerve),
// traffic in the neighbouring lanes both ways and crossing agents, as moving disks of occupancy that
// grow with time like a prediction would.
struct bench_scene {
    hype::kinematic_bicycle bicycle;
    hype::mcts_config cfg;  // paper defaults: 200 iterations, horizon 30, dt 0.1
    ego_state start{0.0, 0.0, 0.0, 10.0, 0.0, 0.0};
    hype::occupancy_volume occ;
    std::vector<std::vector<control>> nominal;     // K = 3 proposals: straight, gentle left, gentle right
    std::vector<std::vector<ego_state>> proposal;  // their states
    std::vector<hype::perturbation_heuristic<control>> heuristics;

    bench_scene() {
        occ.reset(hype::grid_spec{}, cfg.horizon);
        struct agent {
            double x, y, vx, vy;
        };
        const agent agents[] = {{16, 0, 5, 0},    {40, 3.5, -10, 0}, {25, 3.5, -9, 0}, {-15, -3.5, 11, 0},
                                {30, -12, 0, 5},  {12, 15, 1, -6},   {-8, 3.5, 8, 0},  {45, -3.5, 7, 0},
                                {-30, 0, 12, 0},  {20, 20, -3, -3}};
        for (std::size_t t = 1; t <= cfg.horizon; ++t) {
            const double time = 0.1 * static_cast<double>(t);
            for (const agent& a : agents)
                occ.add_disk(t, a.x + a.vx * time, a.y + a.vy * time, 1.4 + 0.1 * time, 0.9f);
        }
        for (double steer : {0.0, 0.03, -0.03}) {
            nominal.emplace_back(cfg.horizon, control{0.0, steer});
            proposal.push_back(hype::simulate(bicycle, start, std::span<const control>(nominal.back()), cfg.dt));
        }
        const auto offsets = hype::control_perturbations();
        for (const auto& n : nominal) heuristics.emplace_back(offsets, n);
    }
};

const bench_scene& scene() {
    static const bench_scene s;
    return s;
}

template <class Cost>
void run_searches(benchmark::State& state, std::size_t proposals) {
    const bench_scene& s = scene();
    std::vector<Cost> costs(proposals);
    for (std::size_t k = 0; k < proposals; ++k) {
        costs[k].set_occupancy(s.occ.view());
        costs[k].set_reference(s.proposal[k]);
    }
    hype::mcts search(s.bicycle, s.cfg);
    hype::search_result<ego_state, control> result;
    hype::rng g(1);
    std::size_t iterations = 0, rollouts = 0;
    double cost_sum = 0.0;
    for (auto _ : state) {
        for (std::size_t k = 0; k < proposals; ++k) {
            costs[k].set_occupancy(s.occ.view());  // a new occupancy every cycle: caches start cold
            const hype::structured_rollout rollout(s.heuristics[k], hype::gaussian_control_noise{});
            search.search_into(s.start, s.heuristics[k], costs[k], rollout, g, result);
            iterations += result.stats.iterations;
            rollouts += result.stats.rollouts;
            cost_sum += result.cost;
        }
        benchmark::DoNotOptimize(result.cost);
    }
    state.counters["iters_per_s"] = benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kIsRate);
    state.counters["rollouts_per_s"] = benchmark::Counter(static_cast<double>(rollouts), benchmark::Counter::kIsRate);
    state.counters["mean_cost"] =
        benchmark::Counter(cost_sum / static_cast<double>(state.iterations() * proposals));
}

template <class Cost>
void BM_Mcts(benchmark::State& state) {
    run_searches<Cost>(state, 1);
}

template <class Cost>
void BM_MctsThreeProposals(benchmark::State& state) {
    run_searches<Cost>(state, 3);
}

template <class Cost>
void BM_Footprint(benchmark::State& state) {
    const bench_scene& s = scene();
    Cost cost;
    cost.set_occupancy(s.occ.view());
    cost.set_reference(s.proposal[0]);
    hype::rng g(2);
    std::vector<hype::pose2> poses(4096);
    std::vector<std::size_t> steps(poses.size());
    for (std::size_t i = 0; i < poses.size(); ++i) {
        steps[i] = 1 + g.below(s.cfg.horizon);
        const double x = static_cast<double>(steps[i]);  // roughly where the ego is at that step
        poses[i] = {x + g.uniform(-3, 3), g.uniform(-3, 3), g.uniform(-0.4, 0.4)};
    }
    for (std::size_t i = 0; i < poses.size(); ++i) benchmark::DoNotOptimize(cost.footprint_cost(poses[i], steps[i]));
    std::size_t i = 0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(cost.footprint_cost(poses[i], steps[i]));
        i = (i + 1) & (poses.size() - 1);
    }
    state.counters["evals_per_s"] =
        benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_Mcts<hype::exact_grid_cost>)->Name("BM_Mcts/exact")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Mcts<hype::fast_grid_cost>)->Name("BM_Mcts/fast")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MctsThreeProposals<hype::exact_grid_cost>)->Name("BM_MctsThreeProposals/exact")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MctsThreeProposals<hype::fast_grid_cost>)->Name("BM_MctsThreeProposals/fast")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Footprint<hype::exact_grid_cost>)->Name("BM_Footprint/exact");
BENCHMARK(BM_Footprint<hype::fast_grid_cost>)->Name("BM_Footprint/fast");

}  // namespace
