// Rasterization of the occupancy model's inputs on a real urban scene (HYPE "Ego-Conditioned Occupancy
// Prediction"; the paper's rasterization takes 115-136 ms per cycle):
//
//   BM_Raster/full_input    the complete input of one planning cycle: pose history P and static world S
//                           into X (26 x 400 x 400), and the ego proposal E (30 x 400 x 400) for one
//                           proposal, each builder zeroing what it wrote the cycle before
//   BM_Raster/static_world  S alone (drivable area, lane directions, markings)
//   BM_Raster/pose_history  P alone (11 ego + 11 other-agent channels)
//   BM_Raster/ego_proposal  E alone
//
// Scene: the shared data set's USA_Lanker-2_4_T-1 (54 agents, 112 lanelets) when present, else the
// bundled USA_Lanker-1_1_T-1; the default ego (hype::choose_ego) at its middle planning step, and its
// logged future as the proposal. Without the hype::io reader, a synthetic grid of streets stands in.
// Counters: the scene's agents and lanes, the agents and lanes drawn, the drivable fraction of the grid.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <vector>

#include <hype/raster/inputs.hpp>
#include <hype/scene/synthetic.hpp>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_RASTER_BENCH_HAS_IO 1
#endif

namespace {

#ifndef HYPE_SHARED_DIR
#define HYPE_SHARED_DIR ""
#endif
#ifndef HYPE_TEST_DATA_DIR
#define HYPE_TEST_DATA_DIR ""
#endif

struct bench_cycle {
    hype::scene sc;
    hype::planning_case c;
    hype::input_layout layout;  // the paper's: 400 x 400 x 0.25 m, T_pose = 11, T_future = 30
    std::vector<hype::pose2> proposal;
    double length = 0.0, width = 0.0;
    std::size_t lanes_drawn = 0, agents_drawn = 0;
    double drivable_fraction = 0.0;

    bench_cycle() {
        bool loaded = false;
#ifdef HYPE_RASTER_BENCH_HAS_IO
        for (const std::filesystem::path& p :
             {std::filesystem::path(HYPE_SHARED_DIR) / "data" / "commonroad-ngsim" / "USA_Lanker-2_4_T-1.xml",
              std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad" / "USA_Lanker-1_1_T-1.xml"}) {
            std::error_code ec;
            if (!std::filesystem::exists(p, ec)) continue;
            sc = hype::io::read_commonroad(p);
            loaded = true;
            break;
        }
#endif
        if (!loaded) sc = hype::synthetic_town(3, 50, 30.0, 3.0);
        const std::size_t ego = hype::choose_ego(sc);
        const auto steps = hype::planning_steps(sc, ego);
        c = hype::make_case(sc, ego, steps.empty() ? 10 : steps[steps.size() / 2]);
        for (const auto& s : c.future) proposal.push_back(c.ego_frame.to_local(s.pose()));
        length = c.ego_agent().length;
        width = c.ego_agent().width;
        // What a cycle draws, for the counters.
        const hype::grid_spec& g = layout.grid;
        hype::aabb area;
        for (const hype::vec2& corner : {hype::vec2{g.x_min, g.y_min}, hype::vec2{g.x_max(), g.y_min},
                                         hype::vec2{g.x_max(), g.y_max()}, hype::vec2{g.x_min, g.y_max()}})
            area.extend(c.ego_frame.to_world(corner));
        for (const hype::lane& l : sc.map.lanes()) lanes_drawn += l.box.intersects(area);
        for (std::size_t i : c.others) {
            const hype::vec2 p = c.ego_frame.to_local(sc.agents[i].state_at(c.step)->position());
            agents_drawn += g.contains_point(p.x(), p.y());
        }
        hype::raster_tensor x = hype::make_input_tensor(layout);
        hype::build_input(c, layout, x);
        std::size_t n = 0;
        for (float v : x.channel(layout.drivable_channel())) n += v != 0.0f;
        drivable_fraction = static_cast<double>(n) / static_cast<double>(g.cells());
    }
};

const bench_cycle& cycle() {
    static const bench_cycle b;
    return b;
}

enum class part { full_input, static_world, pose_history, ego_proposal };

void BM_Raster(benchmark::State& state, part what) {
    const bench_cycle& b = cycle();
    hype::raster_tensor x = hype::make_input_tensor(b.layout), e = hype::make_proposal_tensor(b.layout);
    hype::raster_workspace ws;
    auto run = [&] {
        switch (what) {
            case part::full_input:
                hype::build_input(b.c, b.layout, x, ws);
                hype::build_ego_proposal(b.proposal, b.length, b.width, b.layout, e);
                break;
            case part::static_world: hype::build_static_world(b.sc.map, b.c.ego_frame, b.layout, x, ws); break;
            case part::pose_history: hype::build_pose_history(b.c, b.layout, x); break;
            case part::ego_proposal: hype::build_ego_proposal(b.proposal, b.length, b.width, b.layout, e); break;
        }
    };
    run();  // the first cycle sizes the buffers; every timed one starts with the previous cycle's writes
    for (auto _ : state) {
        run();
        benchmark::DoNotOptimize(x.data().data());
        benchmark::DoNotOptimize(e.data().data());
        benchmark::ClobberMemory();
    }
    state.SetLabel(b.sc.id);
    state.counters["agents"] = static_cast<double>(b.sc.agents.size());
    state.counters["lanes"] = static_cast<double>(b.sc.map.size());
    state.counters["agents_in_grid"] = static_cast<double>(b.agents_drawn);
    state.counters["lanes_drawn"] = static_cast<double>(b.lanes_drawn);
    state.counters["drivable_frac"] = b.drivable_fraction;
}

BENCHMARK_CAPTURE(BM_Raster, full_input, part::full_input)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Raster, static_world, part::static_world)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Raster, pose_history, part::pose_history)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Raster, ego_proposal, part::ego_proposal)->Unit(benchmark::kMillisecond);

}  // namespace
