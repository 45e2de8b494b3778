// The prior U-Net (nn::unet_config::prior): its configuration in the metadata, its errors, and
// hype::unet_occupancy's grid-resolution output against the formula computed cell by cell in double, on a
// real bundled scene with the constant-velocity prior; its max pool equals the network's coarse output.
// PyTorch parity of the shipped prior weights is in tests/planner/learned_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <hype/core/rng.hpp>
#include <hype/models/constant_velocity.hpp>
#include <hype/nn/unet.hpp>
#include <hype/data/training_sample.hpp>
#include <hype/models/unet_occupancy.hpp>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_PRIOR_TEST_IO 1
#endif

namespace {

using hype::nn::ego_unet;
using hype::nn::safetensors_file;
using hype::nn::tensor;
using hype::nn::unet_config;

unet_config prior_config(bool conditioned) {
    unet_config c;
    c.widths = {4, 8, 16};
    c.downsample = 4;
    c.conditioned = conditioned;
    c.prior = true;
    return c;
}

std::filesystem::path saved(const unet_config& cfg, const std::string& name) {
    const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / name;
    hype::nn::save_unet(p, cfg, hype::nn::random_unet_parameters(cfg, 7));
    return p;
}

TEST(PriorUNet, TheMetadataRecordsThePrior) {
    const unet_config cfg = prior_config(true);
    EXPECT_EQ(cfg.metadata().at("prior"), "constant-velocity");
    EXPECT_EQ(unet_config{}.metadata().count("prior"), 0u);  // the paper's network's metadata is unchanged
    const safetensors_file f = safetensors_file::read(saved(cfg, "prior_meta.safetensors"));
    EXPECT_EQ(unet_config::from_metadata(f), cfg);
    // The prior adds no parameter: the same tensors as the network without it.
    unet_config plain = cfg;
    plain.prior = false;
    EXPECT_EQ(hype::nn::unet_parameter_shapes(cfg), hype::nn::unet_parameter_shapes(plain));
}

TEST(PriorUNet, AnUnknownPriorIsAParseError) {
    const unet_config cfg = prior_config(true);
    std::map<std::string, std::string> md = cfg.metadata();
    md["prior"] = "lane-following";
    const auto params = hype::nn::random_unet_parameters(cfg, 7);
    std::map<std::string, const tensor*> refs;
    for (const auto& [k, v] : params) refs.emplace(k, &v);
    const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / "prior_bad.safetensors";
    hype::nn::write_safetensors(p, refs, md);
    const safetensors_file f = safetensors_file::read(p);
    try {
        (void)unet_config::from_metadata(f);
        FAIL() << "no error";
    } catch (const hype::parse_error& e) {
        EXPECT_NE(std::string(e.what()).find("'prior'"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("lane-following"), std::string::npos) << e.what();
    }
}

TEST(PriorUNet, DecodeNeedsThePriorAndOnlyAPriorNetworkTakesOne) {
    const unet_config cfg = prior_config(false);
    ego_unet net(cfg);
    net.load(safetensors_file::read(saved(cfg, "prior_decode.safetensors")));
    std::vector<float> x(cfg.in_channels * 64 * 64, 0.0f), prior(cfg.out_channels * 64 * 64, 0.5f);
    net.encode(x.data(), 64, 64);
    EXPECT_THROW((void)net.decode(nullptr), hype::invalid_argument);
    EXPECT_THROW((void)net.decode(nullptr, nullptr), hype::invalid_argument);
    const tensor& y = net.decode(nullptr, prior.data());
    ASSERT_EQ(y.dim(1), 16u);
    unet_config plain = cfg;
    plain.prior = false;
    ego_unet other(plain);
    other.load(safetensors_file::read(saved(cfg, "prior_decode.safetensors")));
    other.encode(x.data(), 64, 64);
    EXPECT_THROW((void)other.decode(nullptr, prior.data()), hype::invalid_argument);
    // With a prior of 0.5 (logit 0) the output is the sigmoid of the head alone.
    const tensor h = other.decode(nullptr);
    for (std::size_t i = 0; i < h.size(); ++i) ASSERT_NEAR(y.data()[i], h.data()[i], 1e-6) << i;
}

TEST(PriorUNet, CombinationOfOneCell) {
    // sigmoid(head + logit(clamp(p))) in double, against the float form q / (1 + q).
    for (float head : {-9.0f, -2.5f, 0.0f, 1.25f, 6.0f})
        for (float p : {0.0f, 5e-4f, 1e-3f, 0.02f, 0.5f, 0.97f, 1.0f}) {
            const double pc = std::clamp(p, ego_unet::prior_eps, 1.0f - ego_unet::prior_eps);  // the float clamp
            const double want = 1.0 / (1.0 + std::exp(-(head + std::log(pc / (1.0 - pc)))));
            EXPECT_NEAR(ego_unet::prior_probability(ego_unet::head_odds(head), p), want, 1e-6) << head << " " << p;
        }
    // Huge logits saturate instead of overflowing.
    EXPECT_FLOAT_EQ(ego_unet::prior_probability(ego_unet::head_odds(1e30f), 0.5f), 1.0f);
    EXPECT_LT(ego_unet::prior_probability(ego_unet::head_odds(-1e30f), 0.5f), 1e-15f);
}

#ifdef HYPE_PRIOR_TEST_IO
TEST(PriorUNet, OccupancyIsTheCellwiseCombinationAndPoolsToTheCoarseOutput) {
    const hype::scene sc = hype::io::read_commonroad(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad/USA_US101-4_1_T-1.xml");
    const std::size_t ego = hype::choose_ego(sc);
    const hype::planning_case pc = hype::make_case(sc, ego, hype::planning_steps(sc, ego).front());
    // X and E (the logged future) at full resolution, as the planner rasterizes them.
    hype::training_sample_config tc;
    hype::training_sample_builder b(tc);
    (void)b.build(pc, hype::logged_route(pc));
    hype::proposal logged;
    logged.traj.dt = 0.1;
    logged.traj.states.push_back({0.0, 0.0, 0.0, pc.current().speed, 0.0, 0.0});
    for (std::size_t t = 0; t < 30; ++t) {
        const hype::pose2 q = pc.ego_frame.to_local(pc.future[t].pose());
        logged.traj.states.push_back({q.x, q.y, q.heading, pc.future[t].speed, 0.0, 0.0});
    }
    hype::occupancy_context ctx;
    ctx.scene_case = &pc;
    ctx.inputs = &b.inputs();
    ctx.grid = tc.layout.grid;
    ctx.steps = 30;
    for (bool conditioned : {true, false}) {
        const unet_config cfg = prior_config(conditioned);
        const std::filesystem::path file = saved(cfg, "prior_occ.safetensors");
        for (unsigned threads : {1u, 2u}) {
            hype::unet_occupancy model(file, threads);
            hype::occupancy_volume out;
            model.predict(ctx, logged, &b.proposal_raster(), out);
            // The reference: the prior model alone, and the network's head logits.
            hype::constant_velocity_occupancy cv(hype::unet_prior_config(conditioned));
            hype::occupancy_volume prior(ctx.grid, 30);
            cv.predict(ctx, logged, nullptr, prior);
            ego_unet net(cfg);
            net.load(safetensors_file::read(file));
            net.encode(b.inputs());
            const float* e = conditioned ? b.proposal_raster().data().data() : nullptr;
            const tensor logits = net.head_logits(e);
            const std::size_t H = 400, W = 400, f = 4, h = 100, w = 100;
            double worst = 0.0;
            std::size_t informative = 0;
            for (std::size_t t = 1; t <= 30; ++t)
                for (std::size_t r = 0; r < H; ++r)
                    for (std::size_t c = 0; c < W; ++c) {
                        const float pf = prior.at(t, static_cast<int>(r), static_cast<int>(c));
                        const double p = std::clamp(pf, ego_unet::prior_eps, 1.0f - ego_unet::prior_eps);
                        informative += pf > ego_unet::prior_eps;
                        const double z = logits.data()[((t - 1) * h + r / f) * w + c / f] + std::log(p / (1.0 - p));
                        worst = std::max(worst, std::abs(1.0 / (1.0 + std::exp(-z)) - out.at(t, static_cast<int>(r), static_cast<int>(c))));
                    }
            EXPECT_LT(worst, 2e-6) << conditioned << " " << threads;
            EXPECT_GT(informative, 10000u);  // the scene's traffic is in the prior
            // Max-pooled by f, the output is the network's coarse output on the pooled prior.
            const tensor& coarse = net.decode(e, prior.data().data());
            std::vector<float> pooled(30 * h * w);
            hype::nn::max_pool2d(out.data().data(), 30, H, W, f, pooled.data());
            double worst_coarse = 0.0;
            for (std::size_t i = 0; i < pooled.size(); ++i)
                worst_coarse = std::max(worst_coarse, static_cast<double>(std::abs(pooled[i] - coarse.data()[i])));
            EXPECT_LT(worst_coarse, 2e-6) << conditioned << " " << threads;
            // Raise only: the head's logit floored at 0, so never below the full correction nor the
            // clamped prior, and above the full one where the head would have lowered the prior.
            model.set_prior_correction(hype::prior_correction::raise_only);
            hype::occupancy_volume raised;
            model.predict(ctx, logged, &b.proposal_raster(), raised);
            double worst_raised = 0.0;
            std::size_t below = 0, lowered = 0;
            for (std::size_t t = 1; t <= 30; ++t)
                for (std::size_t r = 0; r < H; ++r)
                    for (std::size_t c = 0; c < W; ++c) {
                        const int ri = static_cast<int>(r), ci = static_cast<int>(c);
                        const double p = std::clamp(prior.at(t, ri, ci), ego_unet::prior_eps, 1.0f - ego_unet::prior_eps);
                        const double head = logits.data()[((t - 1) * h + r / f) * w + c / f];
                        const double z = std::max(head, 0.0) + std::log(p / (1.0 - p));
                        const float got = raised.at(t, ri, ci);
                        worst_raised = std::max(worst_raised, std::abs(1.0 / (1.0 + std::exp(-z)) - got));
                        below += got < out.at(t, ri, ci) || got < p - 1e-6;
                        lowered += head < -0.1 && prior.at(t, ri, ci) > 0.1f;
                    }
            EXPECT_LT(worst_raised, 2e-6) << conditioned << " " << threads;
            EXPECT_EQ(below, 0u) << conditioned << " " << threads;
            EXPECT_GT(lowered, 100u);  // the random head lowers the prior somewhere: raise only is not a no-op here
        }
    }
}

TEST(PriorUNet, RaiseOnlyNeedsAPriorNetwork) {
    unet_config plain = prior_config(true);
    plain.prior = false;
    hype::unet_occupancy model(saved(plain, "plain_raise.safetensors"));
    EXPECT_THROW(model.set_prior_correction(hype::prior_correction::raise_only), hype::invalid_argument);
    EXPECT_NO_THROW(model.set_prior_correction(hype::prior_correction::full));
    hype::unet_occupancy with_prior(saved(prior_config(true), "prior_raise.safetensors"));
    EXPECT_EQ(with_prior.correction(), hype::prior_correction::full);
    with_prior.set_prior_correction(hype::prior_correction::raise_only);
    EXPECT_EQ(with_prior.correction(), hype::prior_correction::raise_only);
}

TEST(PriorUNet, ARaiseOnlyNetworkSaysSoInItsMetadata) {
    unet_config cfg = prior_config(true);
    EXPECT_EQ(cfg.metadata().count("prior_correction"), 0u);  // absent for the full correction
    cfg.raise_only = true;
    EXPECT_EQ(cfg.metadata().at("prior_correction"), "raise_only");
    EXPECT_EQ(unet_config::from_metadata(safetensors_file::read(saved(cfg, "raise_meta.safetensors"))), cfg);
    const auto params = hype::nn::random_unet_parameters(cfg, 7);
    std::map<std::string, const tensor*> refs;
    for (const auto& [k, v] : params) refs.emplace(k, &v);
    auto read_with = [&](const std::string& key, const std::string& value) {
        std::map<std::string, std::string> md = cfg.metadata();
        md[key] = value;
        const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / "raise_md.safetensors";
        hype::nn::write_safetensors(p, refs, md);
        return unet_config::from_metadata(safetensors_file::read(p));
    };
    EXPECT_FALSE(read_with("prior_correction", "full").raise_only);
    try {
        (void)read_with("prior_correction", "lower_only");
        FAIL() << "no error";
    } catch (const hype::parse_error& e) {
        EXPECT_NE(std::string(e.what()).find("'prior_correction'"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("lower_only"), std::string::npos) << e.what();
    }
    // Raising only is a prior network's: without one it is an invalid configuration.
    unet_config plain = cfg;
    plain.prior = false;
    EXPECT_THROW(plain.validate(), hype::invalid_argument);
    EXPECT_THROW((void)ego_unet(plain), hype::invalid_argument);
    std::map<std::string, std::string> md = cfg.metadata();
    md.erase("prior");
    const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / "raise_noprior.safetensors";
    hype::nn::write_safetensors(p, refs, md);
    EXPECT_THROW((void)unet_config::from_metadata(safetensors_file::read(p)), hype::parse_error);
}

TEST(PriorUNet, ARaiseOnlyNetworkFloorsItsHeadAndPlansSo) {
    // The same weights as a full and as a raise-only network: the coarse decode of the second is
    // sigmoid(max(head, 0) + logit(clamp(max_pool(P)))), and unet_occupancy starts raising only.
    unet_config full = prior_config(true), raise = full;
    raise.raise_only = true;
    const auto params = hype::nn::random_unet_parameters(full, 11);
    hype::nn::save_unet(std::filesystem::path(testing::TempDir()) / "raise_full.safetensors", full, params);
    hype::nn::save_unet(std::filesystem::path(testing::TempDir()) / "raise_raise.safetensors", raise, params);
    const safetensors_file ff = safetensors_file::read(std::filesystem::path(testing::TempDir()) / "raise_full.safetensors");
    const safetensors_file fr = safetensors_file::read(std::filesystem::path(testing::TempDir()) / "raise_raise.safetensors");
    const std::size_t H = 64, W = 64, f = 4, n = (H / f) * (W / f);
    std::vector<float> x(full.in_channels * H * W), e(full.ego_channels * H * W), prior(full.out_channels * H * W);
    hype::rng gen(3);
    for (float& v : x) v = gen.uniform() < 0.1 ? 1.0f : 0.0f;
    for (float& v : e) v = gen.uniform() < 0.05 ? 1.0f : 0.0f;
    for (float& v : prior) v = static_cast<float>(gen.uniform());
    ego_unet a(full), b(raise);
    a.load(ff);
    b.load(fr);
    a.encode(x.data(), H, W);
    b.encode(x.data(), H, W);
    const tensor head = a.head_logits(e.data());
    std::vector<float> pooled(full.out_channels * n);
    hype::nn::max_pool2d(prior.data(), full.out_channels, H, W, f, pooled.data());
    const tensor& y = b.decode(e.data(), prior.data());
    ASSERT_EQ(y.size(), pooled.size());
    std::size_t negative = 0;
    for (std::size_t i = 0; i < y.size(); ++i) {
        const double p = std::clamp(pooled[i], ego_unet::prior_eps, 1.0f - ego_unet::prior_eps);
        const double z = std::max(static_cast<double>(head.data()[i]), 0.0) + std::log(p / (1.0 - p));
        ASSERT_NEAR(y.data()[i], 1.0 / (1.0 + std::exp(-z)), 2e-6) << i;
        negative += head.data()[i] < -0.1f;
    }
    EXPECT_GT(negative, y.size() / 10);  // the floor was exercised
    EXPECT_EQ(hype::unet_occupancy(fr).correction(), hype::prior_correction::raise_only);
    EXPECT_EQ(hype::unet_occupancy(ff).correction(), hype::prior_correction::full);
}

TEST(PriorUNet, TheOccupancyModelNeedsTheCase) {
    const unet_config cfg = prior_config(true);
    hype::unet_occupancy model(saved(cfg, "prior_case.safetensors"));
    hype::input_layout layout;
    const hype::raster_tensor x = hype::make_input_tensor(layout);
    hype::occupancy_context ctx;
    ctx.inputs = &x;
    ctx.grid = layout.grid;
    EXPECT_THROW(model.encode(ctx), hype::invalid_argument);
}
#else
TEST(UnetPriorOnARealScene, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
