// One full HYPE planning cycle on a real urban scene (BM_PlanningCycle/<configuration>): proposals,
// rasterization, occupancy per proposal, one MCTS of 200 iterations per proposal, plan selection.
// Counters: the mean time of each stage in ms.
//
//   BM_PlanningCycle/k3_fast_conditioned     the default: K = 3, fast cost, ego-conditioned occupancy, hype's preset
//   BM_PlanningCycle/k3_fast_conditioned_paper      the same with planner_config::paper() (no extensions)
//   BM_PlanningCycle/k3_fast_conditioned_off_road   hype's preset plus the drivable-area term
//   BM_PlanningCycle/k3_exact_conditioned    the exact cost policy
//   BM_PlanningCycle/k3_fast_unconditioned   occupancy not conditioned on the proposal
//   BM_PlanningCycle/k1_fast_conditioned     one proposal
//   BM_PlanningCycle/k3_scored_hybrid        hype's preset with its candidates and PDM-Closed's chosen by PDM's
//                                            scorer (hype-scored, sim::scored_hybrid_method)
//   BM_PlanningCycle/pdm_closed              PDM-Closed alone (sim::pdm_closed_method)
//   BM_PlanningCycle/k3_fast_conditioned_2threads   the three searches on two threads (not one core)
//   BM_PlanningCycle/networks_realtime       the reference networks as plug-ins (untrained weights read
//                                            from files), the CPU real-time configurations of
//                                            docs/networks.md: proposal net E = 64, U-Net 16-32-64 at 1 m
//   BM_PlanningCycle/networks_realtime_2threads   the same, each network on two threads (wall clock)
//   BM_PlanningCycle/networks_shipped        the trained weights shipped in models/ngsim-realtime (one core;
//                                            the proposal input limited to what it was trained with)
//   BM_PlanningCycle/networks_shipped_prior  the same with the U-Net that corrects the constant-velocity
//                                            prior (unet-realtime-prior: the prior model runs too)
//   BM_PlanningCycle/networks_shipped_mixed_prior   the same prior U-Net raising only, with the network's 3
//                                            modes and 3 lane-following proposals in one search (K = 6;
//                                            hype-learned-mixed-raise, make_mixed_network_planner)
//   BM_PlanningCycle/networks_paper          the paper's configurations: E = 128, U-Net 16-32-64-128 at 0.25 m
#include <benchmark/benchmark.h>

#include <filesystem>

#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>

#include "urban_case.hpp"
#include <hype/planner/network_planner.hpp>
#include <hype/planner/planner.hpp>
#include <hype/sim/pdm_closed.hpp>
#include <hype/sim/scored_hybrid.hpp>

namespace {

using hype_bench::urban;

// Plans the urban case once (sizing the buffers, building the footprint table), then once per iteration;
// counters: the mean time of each stage in ms, the plan's cost, the number of other agents.
template <class Planner>
void run_cycles(benchmark::State& state, Planner& planner) {
    const auto& u = urban();
    (void)planner.plan(u.pc, u.rt);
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

template <class Cost>
void BM_PlanningCycle(benchmark::State& state, std::size_t k, bool conditioned, unsigned threads, bool paper = false) {
    hype::planner_config cfg = paper ? hype::planner_config::paper() : hype::planner_config{};
    cfg.proposals = k;
    cfg.threads = threads;
    hype::constant_velocity_config cv;
    cv.ego_conditioned = conditioned;
    hype::planner<hype::lane_following_proposals, hype::constant_velocity_occupancy, Cost> planner(
        cfg, hype::lane_following_proposals{}, hype::constant_velocity_occupancy(cv));
    run_cycles(state, planner);
}

// The reference networks with untrained weights (the timing does not depend on the values), written to
// files and read back through make_network_planner.
void BM_NetworkCycle(benchmark::State& state, bool realtime, unsigned threads) {
    hype::nn::proposal_net_config pn;
    hype::nn::unet_config un;
    if (realtime) {
        pn.embed = 64;
        pn.heads = 4;
        pn.temporal_layers = 2;
        pn.global_layers = 1;
        un.widths = {16, 32, 64};
        un.downsample = 4;
    }
    const auto dir = std::filesystem::temp_directory_path();
    const auto pf = dir / "hype_bench_cycle_proposal.safetensors", uf = dir / "hype_bench_cycle_unet.safetensors";
    {
        hype::nn::proposal_net net(pn);
        net.init_random(42);
        net.save(pf);
        hype::nn::save_unet(uf, un, hype::nn::random_unet_parameters(un, 42));
    }
    hype::network_planner planner = hype::make_network_planner(pf, uf, {}, {}, {threads, threads});
    std::filesystem::remove(pf);
    std::filesystem::remove(uf);
    run_cycles(state, planner);
}

void k3_fast_conditioned(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 3, true, 1); }
void k3_exact_conditioned(benchmark::State& s) { BM_PlanningCycle<hype::exact_grid_cost>(s, 3, true, 1); }
void k3_fast_unconditioned(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 3, false, 1); }
void k1_fast_conditioned(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 1, true, 1); }
void k3_fast_conditioned_2threads(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 3, true, 2); }
void k3_fast_conditioned_paper(benchmark::State& s) { BM_PlanningCycle<hype::fast_grid_cost>(s, 3, true, 1, true); }
void k3_fast_conditioned_off_road(benchmark::State& s) {
    // hype's preset plus the drivable-area term (the cost reads the drivable channel of S).
    hype::planner_config cfg;
    cfg.cost.off_road_weight = 10.0;
    hype::hype_planner planner(cfg);
    run_cycles(s, planner);
}

// The shipped trained weights (models/ngsim-realtime, docs/training.md), one core.
void shipped(benchmark::State& s, const char* unet) {
    const std::filesystem::path dir = HYPE_MODELS_DIR "/ngsim-realtime";
    hype::network_planner planner = hype::make_network_planner(dir / hype::network_files::proposal_file, dir / unet);
    run_cycles(s, planner);
}
void networks_shipped(benchmark::State& s) { shipped(s, hype::network_files::unet_file); }
void networks_shipped_prior(benchmark::State& s) { shipped(s, hype::network_files::unet_prior_file); }
void networks_shipped_mixed_prior(benchmark::State& s) {
    const std::filesystem::path dir = HYPE_MODELS_DIR "/ngsim-realtime";
    hype::mixed_network_planner planner = hype::make_mixed_network_planner(dir / hype::network_files::proposal_file,
                                                                           dir / hype::network_files::unet_prior_file);
    planner.occupancy_model().set_prior_correction(hype::prior_correction::raise_only);
    run_cycles(s, planner);
}

// HYPE's candidates and PDM-Closed's proposals chosen by PDM's scorer (sim::scored_hybrid_method, the
// closed-loop method hype-scored): the whole method, its stages as HYPE's, and PDM-Closed alone.
void k3_scored_hybrid(benchmark::State& state) {
    const auto& u = urban();
    hype::sim::scored_hybrid_method<hype::hype_planner> m("hype-scored", hype::hype_planner{});
    (void)m.plan(u.pc, u.rt);
    for (auto _ : state) benchmark::DoNotOptimize(m.plan(u.pc, u.rt));
    state.counters["chose_hype"] = m.chose_hype() ? 1.0 : 0.0;
    state.SetLabel(u.sc.id);
}
void pdm_closed_alone(benchmark::State& state) {
    const auto& u = urban();
    hype::sim::pdm_closed_method m;
    (void)m.plan(u.pc, u.rt);
    for (auto _ : state) benchmark::DoNotOptimize(m.plan(u.pc, u.rt));
    state.SetLabel(u.sc.id);
}

void networks_realtime(benchmark::State& s) { BM_NetworkCycle(s, true, 1); }
void networks_realtime_2threads(benchmark::State& s) { BM_NetworkCycle(s, true, 2); }
void networks_paper(benchmark::State& s) { BM_NetworkCycle(s, false, 1); }

BENCHMARK(k3_fast_conditioned)->Name("BM_PlanningCycle/k3_fast_conditioned")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_fast_conditioned_paper)->Name("BM_PlanningCycle/k3_fast_conditioned_paper")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_fast_conditioned_off_road)->Name("BM_PlanningCycle/k3_fast_conditioned_off_road")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_exact_conditioned)->Name("BM_PlanningCycle/k3_exact_conditioned")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_fast_unconditioned)->Name("BM_PlanningCycle/k3_fast_unconditioned")->Unit(benchmark::kMillisecond);
BENCHMARK(k1_fast_conditioned)->Name("BM_PlanningCycle/k1_fast_conditioned")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_scored_hybrid)->Name("BM_PlanningCycle/k3_scored_hybrid")->Unit(benchmark::kMillisecond);
BENCHMARK(pdm_closed_alone)->Name("BM_PlanningCycle/pdm_closed")->Unit(benchmark::kMillisecond);
BENCHMARK(k3_fast_conditioned_2threads)->Name("BM_PlanningCycle/k3_fast_conditioned_2threads")->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK(networks_realtime)->Name("BM_PlanningCycle/networks_realtime")->Unit(benchmark::kMillisecond);
BENCHMARK(networks_shipped)->Name("BM_PlanningCycle/networks_shipped")->Unit(benchmark::kMillisecond);
BENCHMARK(networks_shipped_prior)->Name("BM_PlanningCycle/networks_shipped_prior")->Unit(benchmark::kMillisecond);
BENCHMARK(networks_shipped_mixed_prior)->Name("BM_PlanningCycle/networks_shipped_mixed_prior")->Unit(benchmark::kMillisecond);
BENCHMARK(networks_realtime_2threads)->Name("BM_PlanningCycle/networks_realtime_2threads")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(networks_paper)->Name("BM_PlanningCycle/networks_paper")->Unit(benchmark::kMillisecond);

}  // namespace
