// The ego-conditioned occupancy U-Net (hype/nn/unet.hpp) as the planner runs it: the occupancy
// stage of one planning cycle through hype::unet_occupancy, i.e. encode(X) once and, per proposal, clear
// its occupancy volume and decode(E) into it (30 steps on the 400 x 400 grid of 0.25 m, nearest
// upsampling for downsampled networks). Random weights (He-normal, fixed seed) and random inputs: the
// timing does not depend on the values.
//
//   BM_OccupancyUNet/paper/k1/threads:N      the paper's network: 4 levels of 16-32-64-128 channels at
//                                            400 x 400, one encoder + one decoder (a full forward)
//   BM_OccupancyUNet/paper/k3/threads:N      the same, one encoder + three decoders (K = 3)
//   BM_OccupancyUNet/realtime/k1/threads:N   the CPU real-time configuration: the network on X and E
//                                            max-pooled by 4 (100 x 100 cells of 1 m), 3 levels of
//                                            16-32-64 channels, conditioned, output upsampled to the grid
//   BM_OccupancyUNet/realtime/k3/threads:N   the same, K = 3 (the real-time target: < 50 ms on 2 cores)
//   BM_OccupancyUNet/half/k1|k3/threads:N    a middle ground: downsample 2 (200 x 200, 0.5 m), 4 levels of
//                                            8-16-32-64
//
// N is the size of the network's thread_pool (1 or 2). Counters: GFLOP (multiply-adds x 2 of the
// convolutions per iteration) and GFLOP/s. tools/nn/bench_unet_torch.py times the same architectures in
// PyTorch; docs/networks.md has both tables and how to re-run them.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <hype/nn/unet.hpp>
#include <hype/models/unet_occupancy.hpp>

namespace {

hype::nn::unet_config paper_config() { return hype::nn::unet_config{}; }
hype::nn::unet_config realtime_config() {
    hype::nn::unet_config c;
    c.widths = {16, 32, 64};
    c.downsample = 4;
    return c;
}
hype::nn::unet_config half_config() {
    hype::nn::unet_config c;
    c.widths = {8, 16, 32, 64};
    c.downsample = 2;
    return c;
}

// Untrained weights (hype::nn::random_unet_parameters: He-normal, fixed seed), written to a temporary
// file and read back (the loader's ordinary path).
hype::nn::safetensors_file random_weights(const hype::nn::unet_config& cfg, std::uint64_t seed) {
    const auto path = std::filesystem::temp_directory_path() / ("hype_unet_bench_" + std::to_string(seed) + ".safetensors");
    hype::nn::save_unet(path, cfg, hype::nn::random_unet_parameters(cfg, seed));
    auto f = hype::nn::safetensors_file::read(path);
    std::filesystem::remove(path);
    return f;
}

// Multiply-adds x 2 of the convolutions of one encode and of one decode.
std::pair<double, double> flops(const hype::nn::unet_config& c, std::size_t H, std::size_t W) {
    double enc = 0.0, dec = 0.0;
    const std::size_t e = c.conditioned ? c.ego_channels : 0;
    for (std::size_t l = 0; l < c.depth(); ++l) {
        const double px = static_cast<double>((H / c.downsample) >> l) * static_cast<double>((W / c.downsample) >> l);
        const double w = static_cast<double>(c.widths[l]);
        const double cin = l == 0 ? static_cast<double>(c.in_channels) : static_cast<double>(c.widths[l - 1]);
        enc += 2.0 * px * w * 9.0 * (cin + w);
        if (l + 1 < c.depth()) {
            const double wu = static_cast<double>(c.widths[l + 1]);
            dec += 2.0 * px * w * wu;                                              // transposed convolution
            dec += 2.0 * px * w * 9.0 * (2.0 * w + static_cast<double>(e) + w);  // double convolution
        }
        if (l == 0) dec += 2.0 * px * static_cast<double>(c.out_channels) * w;  // head
    }
    return {enc, dec};
}

// The weights of configuration `name`: DIR/unet_bench_<name>.safetensors when the environment variable
// HYPE_UNET_BENCH_WEIGHTS=DIR names a folder written by tools/nn/bench_unet_torch.py --export-dir (the
// very weights PyTorch timed), else random ones.
hype::nn::safetensors_file bench_weights(const std::string& name, const hype::nn::unet_config& cfg) {
    if (const char* dir = std::getenv("HYPE_UNET_BENCH_WEIGHTS")) {
        const auto path = std::filesystem::path(dir) / ("unet_bench_" + name + ".safetensors");
        if (std::filesystem::exists(path)) return hype::nn::safetensors_file::read(path);
    }
    return random_weights(cfg, 7);
}

void BM_OccupancyUNet(benchmark::State& state, const std::string& name, hype::nn::unet_config cfg, std::size_t k) {
    const unsigned threads = static_cast<unsigned>(state.range(0));
    const hype::input_layout layout;  // the paper's grid: 400 x 400 of 0.25 m; 26 + 30 channels
    hype::unet_occupancy model(cfg, bench_weights(name, cfg), threads);
    hype::raster_tensor x = hype::make_input_tensor(layout);
    std::vector<hype::raster_tensor> e(k, hype::make_proposal_tensor(layout));
    std::mt19937 g(3);
    std::bernoulli_distribution bit(0.1);
    for (float& v : x.mutable_data()) v = bit(g) ? 1.0f : 0.0f;
    for (auto& ei : e)
        for (float& v : ei.mutable_data()) v = bit(g) ? 1.0f : 0.0f;
    hype::occupancy_context ctx;
    ctx.inputs = &x;
    ctx.grid = layout.grid;
    ctx.steps = 30;
    std::vector<hype::occupancy_volume> out(k, hype::occupancy_volume(ctx.grid, ctx.steps));
    const hype::proposal p;
    auto cycle = [&] {
        model.encode(ctx);
        for (std::size_t i = 0; i < k; ++i) {
            out[i].clear();
            model.decode(ctx, p, &e[i], out[i]);
        }
    };
    cycle();  // warm-up: the workspaces grow to their sizes (and their pages are touched) once
    for (auto _ : state) {
        cycle();
        benchmark::DoNotOptimize(out[k - 1].data().data());
    }
    const auto [enc, dec] = flops(cfg, static_cast<std::size_t>(layout.grid.rows), static_cast<std::size_t>(layout.grid.cols));
    const double total = enc + static_cast<double>(k) * dec;
    state.counters["GFLOP"] = total * 1e-9;
    state.counters["GFLOP/s"] = benchmark::Counter(total * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["p_mean_t30"] = out[0].mass(30) / (layout.grid.cell_area() * static_cast<double>(ctx.grid.cells()));
}

void register_benchmarks() {
    const std::pair<const char*, hype::nn::unet_config> configs[] = {
        {"paper", paper_config()}, {"realtime", realtime_config()}, {"half", half_config()}};
    for (const auto& [name, cfg] : configs)
        for (std::size_t k : {std::size_t{1}, std::size_t{3}}) {
            const std::string full = std::string("BM_OccupancyUNet/") + name + "/k" + std::to_string(k);
            benchmark::RegisterBenchmark(full.c_str(), BM_OccupancyUNet, std::string(name), cfg, k)
                ->ArgName("threads")
                ->Arg(1)
                ->Arg(2)
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime()
                ->MeasureProcessCPUTime();
        }
}

const int registered = (register_benchmarks(), 0);

}  // namespace
