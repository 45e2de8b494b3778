// The ego proposal network (include/hype/nn/proposal_net.hpp), one forward pass on a synthetic
// dense urban scene (the same scene tools/nn/bench_proposal_torch.py builds for PyTorch):
//
//   BM_ProposalNet/paper/threads:{1,2}     E = 128, 8 heads, 4 temporal + 3 global layers, K = 3,
//                                          50 agents, 100 lane segments, 20 route waypoints
//   BM_ProposalNet/realtime/threads:{1,2}  E = 64, 4 heads, 2 temporal + 1 global layers, K = 3,
//                                          32 agents, 60 lane segments, 20 route waypoints
//
// Scene: agents on 5 parallel lanes 3.5 m apart (two driven towards -x), spread over x in [-50, 50] m,
// 4 to 13 m/s, every ninth agent with only 5 observed history positions; lane segments of equal length
// along the 5 lanes over x in [-50, 50] m; route waypoints every 2.5 m along +x. About two thirds of the
// agent pairs and lane segments lie within the 50 m radius.
//
// Weights: random (proposal_net::init_random) unless HYPE_PROPOSAL_BENCH_DIR names the directory where
// tools/nn/bench_proposal_torch.py --export wrote proposal_bench_<config>.safetensors (the weights it
// timed) and proposal_bench_<config>_out.safetensors (PyTorch's output): then those weights are timed and
// the counter max_abs_diff_vs_torch reports the largest difference from PyTorch's trajectories and logits.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <numbers>
#include <string>

#include <hype/core/thread_pool.hpp>
#include <hype/nn/proposal_net.hpp>

namespace {

using hype::nn::proposal_net;
using hype::nn::proposal_net_config;
using hype::nn::proposal_net_input;
using hype::nn::proposal_net_output;

struct bench_config {
    proposal_net_config net;
    std::size_t agents, lanes;
};

bench_config config_named(const std::string& name) {
    bench_config c{proposal_net_config{}, 50, 100};
    if (name == "realtime") {
        c.net.embed = 64;
        c.net.heads = 4;
        c.net.temporal_layers = 2;
        c.net.global_layers = 1;
        c.agents = 32;
        c.lanes = 60;
    }
    return c;
}

// The synthetic scene; tools/nn/bench_proposal_torch.py's synthetic_scene() computes the same values.
proposal_net_input synthetic_scene(const bench_config& c) {
    const std::size_t T = c.net.history_steps, T1 = T + 1, N = c.agents, M = c.lanes, per_lane = M / 5;
    proposal_net_input in;
    in.resize(c.net, N, per_lane * 5);
    for (std::size_t i = 0; i < N; ++i) {
        const std::size_t lane = (i + 2) % 5;
        const double dir = lane >= 2 ? 1.0 : -1.0;
        const double y = (static_cast<double>(lane) - 2.0) * 3.5;
        const double x_now = i == 0 ? 0.0 : static_cast<double>((i * 37) % 101) - 50.0;
        const double v = 4.0 + 1.5 * static_cast<double>(i % 7);
        for (std::size_t t = 0; t < T1; ++t) {
            const double back = static_cast<double>(T - t) * 0.1;
            in.positions[(i * T1 + t) * 2] = static_cast<float>(x_now - dir * v * back);
            in.positions[(i * T1 + t) * 2 + 1] = static_cast<float>(y);
            in.headings[i * T1 + t] = static_cast<float>(dir > 0.0 ? 0.0 : std::numbers::pi);
            in.valid[i * T1 + t] = (i % 9 == 8 && t + 5 < T1) ? 0 : 1;
        }
    }
    const double len = 100.0 / static_cast<double>(per_lane);
    for (std::size_t k = 0; k < 5; ++k) {
        const double dir = k >= 2 ? 1.0 : -1.0, y = (static_cast<double>(k) - 2.0) * 3.5;
        for (std::size_t q = 0; q < per_lane; ++q) {
            const double a = -50.0 + len * static_cast<double>(q), b = a + len;
            float* s = in.lanes.data() + 4 * (k * per_lane + q);
            s[0] = static_cast<float>(dir > 0.0 ? a : b);
            s[1] = static_cast<float>(y);
            s[2] = static_cast<float>(dir > 0.0 ? b : a);
            s[3] = static_cast<float>(y);
        }
    }
    for (std::size_t k = 0; k < c.net.route_waypoints; ++k) {
        in.route[3 * k] = static_cast<float>(2.5 * static_cast<double>(k));
        in.route[3 * k + 1] = 0.0f;
        in.route[3 * k + 2] = 0.0f;
    }
    return in;
}

void BM_ProposalNet(benchmark::State& state, const std::string& name) {
    const bench_config c = config_named(name);
    const unsigned threads = static_cast<unsigned>(state.range(0));
    proposal_net net(c.net);
    const char* dir = std::getenv("HYPE_PROPOSAL_BENCH_DIR");
    const std::filesystem::path weights = dir ? std::filesystem::path(dir) / ("proposal_bench_" + name + ".safetensors") : "";
    const bool from_torch = dir && std::filesystem::exists(weights);
    if (from_torch)
        net.load(hype::nn::safetensors_file::read(weights));
    else
        net.init_random(42);
    const proposal_net_input in = synthetic_scene(c);
    std::unique_ptr<hype::thread_pool> pool = threads > 1 ? std::make_unique<hype::thread_pool>(threads) : nullptr;
    proposal_net_output out;
    net.forward(in, out, pool.get());  // warm-up: workspaces reach their sizes
    for (auto _ : state) {
        net.forward(in, out, pool.get());
        benchmark::DoNotOptimize(out.positions.data());
    }
    const auto& st = net.last_stats();
    state.counters["agents"] = static_cast<double>(st.agents);
    state.counters["lanes"] = static_cast<double>(in.lane_segments);
    state.counters["aa_pairs"] = static_cast<double>(st.agent_pairs);
    state.counters["lane_pairs"] = static_cast<double>(st.lane_pairs);
    if (from_torch) {
        const auto ref = hype::nn::safetensors_file::read(std::filesystem::path(dir) / ("proposal_bench_" + name + "_out.safetensors"));
        const auto traj = ref.get("traj"), logits = ref.get("logits");
        double worst = 0.0;
        for (std::size_t i = 0; i < traj.size(); ++i) worst = std::max(worst, static_cast<double>(std::abs(traj[i] - out.positions[i])));
        for (std::size_t i = 0; i < logits.size(); ++i) worst = std::max(worst, static_cast<double>(std::abs(logits[i] - out.logits[i])));
        state.counters["max_abs_diff_vs_torch"] = worst;
    }
    state.SetLabel(from_torch ? "weights from PyTorch" : "random weights");
}

BENCHMARK_CAPTURE(BM_ProposalNet, paper, std::string("paper"))
    ->Name("BM_ProposalNet/paper")->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ProposalNet, realtime, std::string("realtime"))
    ->Name("BM_ProposalNet/realtime")->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
