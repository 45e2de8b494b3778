// The non-learned plug-ins on a real urban scene: lane-following proposals (K = 3) and the
// constant-velocity occupancy (30 steps on the 400 x 400 grid), plain and ego-conditioned.
//
//   BM_Proposals/lane_following       K = 3 proposals for one planning case
//   BM_Occupancy/constant_velocity    encode + decode of one proposal (the unconditioned model)
//   BM_Occupancy/ego_conditioned_k3   encode once + decode three proposals (the paper's K = 3)
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>

#include "urban_case.hpp"
#include <hype/models/constant_velocity.hpp>
#include <hype/models/lane_following.hpp>

namespace {

using hype_bench::urban;

void label(benchmark::State& state) {
    const auto& u = urban();
    state.counters["agents"] = static_cast<double>(u.pc.others.size());
    state.counters["lanes"] = static_cast<double>(u.sc.map.size());
    state.SetLabel(u.sc.id);
}

void BM_Proposals_lane_following(benchmark::State& state) {
    const auto& u = urban();
    hype::lane_following_proposals model;
    for (auto _ : state) benchmark::DoNotOptimize(model.propose(u.pc, u.rt, 3));
    label(state);
}

void BM_Occupancy(benchmark::State& state, bool conditioned, std::size_t k) {
    const auto& u = urban();
    hype::lane_following_proposals proposer;
    const auto props = proposer.propose(u.pc, u.rt, k);
    hype::constant_velocity_config p;
    p.ego_conditioned = conditioned;
    hype::constant_velocity_occupancy model(p);
    hype::occupancy_context ctx;
    ctx.scene_case = &u.pc;
    std::vector<hype::occupancy_volume> out(k);
    for (auto& o : out) o.reset(ctx.grid, ctx.steps);
    for (auto _ : state) {
        model.encode(ctx);
        for (std::size_t i = 0; i < k; ++i) {
            out[i].clear();
            model.decode(ctx, props[i % props.size()], nullptr, out[i]);
        }
        benchmark::DoNotOptimize(out[0].data().data());
    }
    label(state);
    state.counters["mass_t30_m2"] = out[0].mass(30);
}

BENCHMARK(BM_Proposals_lane_following)->Name("BM_Proposals/lane_following")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Occupancy, cv, false, 1)->Name("BM_Occupancy/constant_velocity")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Occupancy, cond3, true, 3)->Name("BM_Occupancy/ego_conditioned_k3")->Unit(benchmark::kMillisecond);

}  // namespace
