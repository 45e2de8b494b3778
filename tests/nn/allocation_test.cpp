// Steady-state allocation checks of the nn module. This is the ONE translation unit of the tests/nn
// executable that includes the allocation counter (it replaces the global operator new): put every
// allocation test of tests/nn here.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <hype/core/thread_pool.hpp>
#include <hype/nn/unet.hpp>
#include <hype/models/unet_occupancy.hpp>

#include "../support/allocation_counter.hpp"

namespace {

std::filesystem::path alloc_data(const std::string& name) { return std::filesystem::path(HYPE_TEST_DATA_DIR) / "nn" / name; }

TEST(NnAllocation, UNetEncodeAndDecodeAllocateNothingOnceWarm) {
    for (const char* name : {"depth4", "f4"}) {
        const auto weights = hype::nn::safetensors_file::read(alloc_data(std::string("unet_") + name + ".safetensors"));
        const auto io = hype::nn::safetensors_file::read(alloc_data(std::string("unet_") + name + "_io.safetensors"));
        const hype::nn::tensor x = io.get("x"), e0 = io.get("e0"), e1 = io.get("e1");
        const std::size_t H = x.dim(1), W = x.dim(2);
        for (unsigned threads : {1u, 2u}) {
            hype::thread_pool pool(threads);
            hype::nn::ego_unet net(hype::nn::unet_config::from_metadata(weights));
            net.load(weights);
            net.set_thread_pool(&pool);
            hype::nn::tensor y;
            net.encode(x.data(), H, W);  // warm-up: the workspaces grow to their sizes
            net.decode(e0.data(), y);
            net.decode(e1.data(), y);
            hype_test::allocation_scope scope;
            for (int cycle = 0; cycle < 2; ++cycle) {
                net.encode(x.data(), H, W);
                net.decode(e0.data(), y);
                net.decode(e1.data(), y);
            }
            EXPECT_EQ(scope.count(), 0) << name << ", " << threads << " threads";
        }
    }
}

TEST(NnAllocation, UNetOccupancyAllocatesNothingOnceWarm) {
    const auto weights = hype::nn::safetensors_file::read(alloc_data("unet_f4.safetensors"));
    const auto io = hype::nn::safetensors_file::read(alloc_data("unet_f4_io.safetensors"));
    const hype::nn::tensor x = io.get("x"), e = io.get("e0");
    hype::grid_spec g;
    g.rows = static_cast<int>(x.dim(1));
    g.cols = static_cast<int>(x.dim(2));
    hype::raster_tensor xr(static_cast<int>(x.dim(0)), g), er(static_cast<int>(e.dim(0)), g);
    std::copy(x.values().begin(), x.values().end(), xr.mutable_data().begin());
    std::copy(e.values().begin(), e.values().end(), er.mutable_data().begin());
    hype::unet_occupancy model(weights, 2);
    hype::occupancy_context ctx;
    ctx.inputs = &xr;
    ctx.grid = g;
    ctx.steps = 4;
    const hype::proposal p;
    hype::occupancy_volume out(g, ctx.steps);
    model.encode(ctx);
    model.decode(ctx, p, &er, out);
    hype_test::allocation_scope scope;
    for (int cycle = 0; cycle < 2; ++cycle) {
        model.encode(ctx);
        for (int k = 0; k < 3; ++k) {
            out.clear();
            model.decode(ctx, p, &er, out);
        }
    }
    EXPECT_EQ(scope.count(), 0);
}

}  // namespace
