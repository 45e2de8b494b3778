// The closed-loop simulator's own cost per 0.1 s step (issue 12: under 1 ms beyond the planner): the
// controller (LQR tracker + lagged bicycle), the traffic, the planner's case and the bookkeeping, and the
// nuPlan-style metrics at the episode's end, spread over its steps. The planner is log replay, whose own
// time is tiny and subtracted: the counter sim_ms_per_step is episode_result::simulator_s per step.
//
//   BM_SimulationStep/non_reactive   the log replays
//   BM_SimulationStep/reactive       the vehicles present at the start are IDM agents
//
// The scene is US-101 (the densest traffic): the shared set's USA_US101-4_1_T-1.xml where ../shared is
// present (episodes of 5 to 15 s after 2 s of history), else the bundled 4 s excerpt of it (2 to 3 s
// after 1 s). The label says which; compare figures of the same label only.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <hype/io/commonroad.hpp>
#include <hype/sim/episode.hpp>
#include <hype/sim/simulator.hpp>

namespace {

struct sim_case {
    hype::scene sc;
    hype::sim::simulation_config cfg;
    std::vector<hype::sim::episode> episodes;
    std::string label;
};

const sim_case& us101() {
    static const sim_case c = [] {
        sim_case s;
        const std::filesystem::path shared = std::filesystem::path(HYPE_SHARED_DIR) / "data/commonroad-ngsim/USA_US101-4_1_T-1.xml";
        if (std::filesystem::exists(shared)) {
            s.sc = hype::io::read_commonroad(shared);
            s.label = "shared US101-4_1, 2 s history, 5-15 s episodes";
        } else {
            s.sc = hype::io::read_commonroad(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad/USA_US101-4_1_T-1.xml");
            s.cfg.rule.history_steps = 10;
            s.cfg.rule.min_steps = 20;
            s.cfg.rule.max_steps = 30;
            s.cfg.planner_history_steps = 10;
            s.label = "bundled US101-4_1 excerpt, 1 s history, 2-3 s episodes";
        }
        s.episodes = hype::sim::find_episodes(s.sc, s.cfg.rule);
        if (s.episodes.size() > 8) s.episodes.resize(8);
        return s;
    }();
    return c;
}

void BM_SimulationStep(benchmark::State& state, hype::sim::traffic_mode mode) {
    const sim_case& c = us101();
    if (c.episodes.empty()) {
        state.SkipWithError("no episode in the scene");
        return;
    }
    hype::sim::simulator sim(c.cfg);
    hype::sim::log_replay_method replay;
    double sim_s = 0.0;
    std::size_t steps = 0, k = 0;
    for (auto _ : state) {
        const hype::sim::episode& ep = c.episodes[k++ % c.episodes.size()];
        const hype::sim::episode_result r = sim.run(c.sc, ep, replay, mode);
        if (r.failed) {
            state.SkipWithError(r.error.c_str());
            return;
        }
        sim_s += r.simulator_s;
        steps += static_cast<std::size_t>(ep.steps);
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(steps));
    state.counters["sim_ms_per_step"] = steps ? 1e3 * sim_s / static_cast<double>(steps) : 0.0;
    state.counters["agents"] = static_cast<double>(c.sc.agents.size());
    state.SetLabel(c.label);
}

}  // namespace

BENCHMARK_CAPTURE(BM_SimulationStep, non_reactive, hype::sim::traffic_mode::non_reactive)
    ->Name("BM_SimulationStep/non_reactive")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SimulationStep, reactive, hype::sim::traffic_mode::reactive)
    ->Name("BM_SimulationStep/reactive")
    ->Unit(benchmark::kMillisecond);
