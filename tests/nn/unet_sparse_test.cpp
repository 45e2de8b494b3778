// The conditioned U-Net's sparse path (ego_unet::set_sparse_ego): on a real scene's rasters, E's part
// of each decoder level's first convolution added from E's nonzero cells equals the dense convolution
// over the concatenation, at every downsample factor and thread count; a dense E takes the dense path.
// And the pooling of tracked rasters (hype::raster_tensor: only the written cells) gives the same bits.
// PyTorch parity on real rasters (which take the sparse path) is in tests/planner/learned_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include <hype/core/thread_pool.hpp>
#include <hype/nn/unet.hpp>
#include <hype/data/training_sample.hpp>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>

namespace {

using hype::nn::ego_unet;
using hype::nn::tensor;
using hype::nn::unet_config;

double worst(const tensor& a, const tensor& b) {
    double w = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) w = std::max(w, static_cast<double>(std::abs(a.data()[i] - b.data()[i])));
    return w;
}

ego_unet loaded(const unet_config& cfg) {
    const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / "sparse_unet.safetensors";
    hype::nn::save_unet(p, cfg, hype::nn::random_unet_parameters(cfg, 11));
    ego_unet net(cfg);
    net.load(hype::nn::safetensors_file::read(p));
    return net;
}

// The training sample (X, and E of the logged future) of the first planning case of the chosen ego of a
// bundled scene; b keeps its rasters.
void build_first_case(const char* file, hype::training_sample_builder& b) {
    const hype::scene sc = hype::io::read_commonroad(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad" / file);
    const std::size_t ego = hype::choose_ego(sc);
    const hype::planning_case pc = hype::make_case(sc, ego, hype::planning_steps(sc, ego).front());
    (void)b.build(pc, hype::logged_route(pc));
}

TEST(UNetSparseEgo, SparseAndDensePathsAgreeOnARealProposal) {
    hype::training_sample_builder b;
    build_first_case("USA_Lanker-1_1_T-1.xml", b);
    const float* x = b.inputs().data().data();
    const float* e = b.proposal_raster().data().data();
    std::size_t nonzero = 0;
    for (float v : b.proposal_raster().data()) nonzero += v != 0.0f;
    ASSERT_GT(nonzero, 100u);  // the logged future's boxes
    hype::thread_pool pool(2);
    for (std::size_t f : {std::size_t{1}, std::size_t{4}}) {
        unet_config cfg;
        cfg.widths = {4, 8, 16};
        cfg.downsample = f;
        for (bool prior : {false, true}) {
            cfg.prior = prior;
            ego_unet net = loaded(cfg);
            std::vector<float> p(cfg.out_channels * 400 * 400, 0.25f);
            for (hype::thread_pool* tp : {static_cast<hype::thread_pool*>(nullptr), &pool}) {
                net.set_thread_pool(tp);
                net.encode(x, 400, 400);
                net.set_sparse_ego(false);
                const tensor dense = prior ? net.decode(e, p.data()) : net.decode(e);
                net.set_sparse_ego(true);
                const tensor sparse = prior ? net.decode(e, p.data()) : net.decode(e);
                ASSERT_EQ(dense.dims(), sparse.dims());
                EXPECT_LT(worst(dense, sparse), 1e-6) << "f " << f << " prior " << prior;
                const auto [lo, hi] = std::minmax_element(dense.data(), dense.data() + dense.size());
                EXPECT_GT(*hi - *lo, 1e-3f);  // not a constant output
            }
        }
    }
}

TEST(UNetTrackedRasters, PoolingOnlyTheWrittenCellsGivesTheSameBits) {
    // encode / decode / head_logits of hype::raster_tensor pool only the blocks its written cells touch;
    // the same network on the same floats through pointers pools everything.
    hype::training_sample_builder b;
    build_first_case("USA_US101-4_1_T-1.xml", b);
    const hype::raster_tensor &x = b.inputs(), &e = b.proposal_raster();
    ASSERT_LT(e.written_columns(0, 0).second, 1);  // E's first row is empty: the tracking is exercised
    for (std::size_t f : {std::size_t{2}, std::size_t{4}}) {
        unet_config cfg;
        cfg.widths = {4, 8, 16};
        cfg.downsample = f;
        ego_unet net = loaded(cfg);
        net.encode(x);
        const tensor tracked = net.decode(e), tracked_logits = net.head_logits(e);
        const tensor f0 = net.features(0);
        net.encode(x.data().data(), 400, 400);
        EXPECT_EQ(worst(f0, net.features(0)), 0.0) << f;
        EXPECT_EQ(worst(tracked, net.decode(e.data().data())), 0.0) << f;
        EXPECT_EQ(worst(tracked_logits, net.head_logits(e.data().data())), 0.0) << f;
    }
}

TEST(UNetSparseEgo, ADenseProposalTakesTheDensePathAndAgrees) {
    unet_config cfg;
    cfg.in_channels = 3;
    cfg.ego_channels = 2;
    cfg.out_channels = 2;
    cfg.widths = {4, 8};
    ego_unet net = loaded(cfg);
    std::vector<float> x(3 * 16 * 16), e(2 * 16 * 16);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.37f * static_cast<float>(i));
    for (std::size_t i = 0; i < e.size(); ++i) e[i] = i % 3 == 0 ? 0.0f : std::cos(0.11f * static_cast<float>(i));  // 2/3 nonzero
    net.encode(x.data(), 16, 16);
    const tensor a = net.decode(e.data());
    net.set_sparse_ego(false);
    const tensor b2 = net.decode(e.data());
    EXPECT_EQ(worst(a, b2), 0.0);  // the same (dense) path, bit for bit
}

}  // namespace
#else
TEST(UnetSparse, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif
