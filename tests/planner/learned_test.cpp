// The shipped trained weights (models/ngsim-realtime, docs/training.md): they load through hype's
// readers, compute what PyTorch computed on two real samples (models/ngsim-realtime/parity.safetensors,
// written by tools/train/export_parity.py), and plan a bundled scene deterministically.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <hype/cost/grid_cost.hpp>
#include <hype/models/lane_following.hpp>
#include <hype/nn/proposal_net.hpp>
#include <hype/nn/safetensors.hpp>
#include <hype/nn/unet.hpp>
#include <hype/models/unet_occupancy.hpp>
#include <hype/experiments/methods.hpp>
#include <hype/planner/network_planner.hpp>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_LEARNED_TEST_IO 1
#endif

namespace {

const std::filesystem::path models = std::filesystem::path(HYPE_MODELS_DIR) / "ngsim-realtime";

const hype::nn::safetensors_file& parity() {
    static const hype::nn::safetensors_file f = hype::nn::safetensors_file::read(models / "parity.safetensors");
    return f;
}

// Largest |a - b| / max(1, |b|).
double worst(std::span<const float> a, std::span<const float> b) {
    EXPECT_EQ(a.size(), b.size());
    double w = 0.0;
    for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
        w = std::max(w, std::abs(static_cast<double>(a[i]) - b[i]) / std::max(1.0, std::abs(static_cast<double>(b[i]))));
    return w;
}

TEST(LearnedModels, TheShippedFilesAreThere) {
    for (const char* f : {hype::network_files::proposal_file, hype::network_files::unet_file, hype::network_files::proposal_noroute_file,
                          hype::network_files::unet_unconditioned_file, "parity.safetensors", "README.md"})
        EXPECT_TRUE(std::filesystem::exists(models / f)) << f;
}

// method_set::learned builds every method whose files are there, or the one named alone.
TEST(LearnedModels, TheMethodSetBuildsAllOrTheOneNamed) {
    const hype::planner_config cfg;
    const hype::method_set all = hype::method_set::learned(cfg, models);
    std::vector<std::string> names;
    for (const auto& m : all.methods) names.push_back(m->name());
    EXPECT_EQ(names.size(), 13u);  // every file is shipped
    for (const std::string& name : names) {
        const hype::method_set one = hype::method_set::learned(cfg, models, name);
        ASSERT_EQ(one.methods.size(), 1u) << name;
        EXPECT_EQ(one.methods.front()->name(), name);
    }
    EXPECT_TRUE(hype::method_set::learned(cfg, models, "hype-learned-nothing").methods.empty());
}

// A prior U-Net's correction combines as the network was trained, except in the -raise methods, which
// floor it: the shipped networks were trained with the full correction; in a folder whose prior U-Net
// was trained raising only (random weights with the shipped configuration), every method raises only.
TEST(LearnedModels, TheMethodSetCombinesThePriorAsTheNetworkWasTrained) {
    const hype::planner_config cfg;
    auto correction = [&](const std::filesystem::path& dir, const std::string& name) {
        const hype::method_set one = hype::method_set::learned(cfg, dir, name);
        EXPECT_EQ(one.methods.size(), 1u) << name;
        if (one.methods.empty()) return hype::prior_correction::full;
        hype::planning_method* m = one.methods.front().get();
        using L = hype::planner<hype::lane_following_proposals, hype::unet_occupancy, hype::fast_grid_cost>;
        if (auto* p = dynamic_cast<hype::planner_method<hype::network_planner>*>(m))
            return p->inner().occupancy_model().correction();
        if (auto* p = dynamic_cast<hype::planner_method<L>*>(m)) return p->inner().occupancy_model().correction();
        if (auto* p = dynamic_cast<hype::planner_method<hype::mixed_network_planner>*>(m))
            return p->inner().occupancy_model().correction();
        ADD_FAILURE() << name << ": not a planner with a U-Net";
        return hype::prior_correction::full;
    };
    using hype::prior_correction;
    EXPECT_EQ(correction(models, "hype-learned-prior"), prior_correction::full);
    EXPECT_EQ(correction(models, "hype-learned-prior-occupancy"), prior_correction::full);
    EXPECT_EQ(correction(models, "hype-learned-raise"), prior_correction::raise_only);
    EXPECT_EQ(correction(models, "hype-learned-raise-occupancy"), prior_correction::raise_only);
    EXPECT_EQ(correction(models, "hype-learned-mixed-raise"), prior_correction::raise_only);

    const std::filesystem::path dir = std::filesystem::path(testing::TempDir()) / "hype_raise_trained";
    std::filesystem::create_directories(dir);
    std::filesystem::copy_file(models / hype::network_files::proposal_file, dir / hype::network_files::proposal_file,
                               std::filesystem::copy_options::overwrite_existing);
    hype::nn::unet_config raise = hype::nn::unet_config::from_metadata(
        hype::nn::safetensors_file::read(models / hype::network_files::unet_prior_file));
    raise.raise_only = true;
    hype::nn::save_unet(dir / hype::network_files::unet_prior_file, raise, hype::nn::random_unet_parameters(raise, 5));
    for (const char* name : {"hype-learned-prior", "hype-learned-prior-occupancy", "hype-learned-raise", "hype-learned-raise-occupancy"})
        EXPECT_EQ(correction(dir, name), prior_correction::raise_only) << name;
}

// The mixed planner searches the network's three modes and cfg.proposals lane-following proposals.
TEST(LearnedModels, TheMixedPlannerSearchesBothKindsOfProposals) {
    hype::planner_config cfg;
    cfg.proposals = 2;
    hype::mixed_network_planner p = hype::make_mixed_network_planner(models / hype::network_files::proposal_file,
                                                                     models / hype::network_files::unet_file, cfg);
    EXPECT_EQ(p.config().proposals, 5u);
    EXPECT_EQ(p.proposal_model().first_count(), 3u);
    EXPECT_THROW((void)hype::make_mixed_network_planner(models / hype::network_files::proposal_file,
                                                        models / hype::network_files::unet_file, cfg, 62),
                 hype::invalid_argument);
}

TEST(LearnedModels, TheProposalModelUsesTheLimitsItWasTrainedWith) {
    const hype::proposal_net_model m = hype::make_proposal_net_model(models / hype::network_files::proposal_file);
    EXPECT_EQ(m.config().max_agents, 24u);
    EXPECT_EQ(m.config().max_lane_segments, 60u);
    hype::proposal_net_model_config base;
    base.max_agents = 7;
    EXPECT_EQ(hype::with_trained_limits(base, {}).max_agents, 7u);  // no metadata: unchanged
    EXPECT_EQ(hype::with_trained_limits(base, {{"max_agents", "31"}}).max_agents, 31u);
    for (const char* bad : {"0", "-3", "2.5", "", "100001", "12x"})
        EXPECT_THROW((void)hype::with_trained_limits(base, {{"max_lane_segments", bad}}), hype::parse_error) << bad;
}

TEST(LearnedModels, ProposalNetworksMatchPyTorch) {
    for (const char* file : {hype::network_files::proposal_file, hype::network_files::proposal_noroute_file}) {
        const std::string stem = std::filesystem::path(file).stem().string();
        hype::nn::proposal_net net = hype::nn::proposal_net::from_file(models / file);
        const auto& cfg = net.config();
        EXPECT_EQ(cfg.embed, 64u);
        EXPECT_EQ(cfg.modes, 3u);
        EXPECT_TRUE(cfg.velocity_prior);  // the shipped networks predict residuals on constant velocity
        for (int i = 0; i < 2; ++i) {
            const std::string p = stem + "." + std::to_string(i) + ".";
            const auto pos = parity().get(p + "pos"), heading = parity().get(p + "heading"), valid = parity().get(p + "valid");
            const auto lanes = parity().get(p + "lanes"), route = parity().get(p + "route");
            hype::nn::proposal_net_input in;
            in.resize(cfg, pos.dim(0), lanes.dim(0));
            std::copy(pos.values().begin(), pos.values().end(), in.positions.begin());
            std::copy(heading.values().begin(), heading.values().end(), in.headings.begin());
            for (std::size_t k = 0; k < valid.size(); ++k) in.valid[k] = valid.values()[k] != 0.0f;
            std::copy(lanes.values().begin(), lanes.values().end(), in.lanes.begin());
            if (cfg.route_embedding) std::copy(route.values().begin(), route.values().end(), in.route.begin());
            in.ego_step = parity().get(p + "ego_step").values()[0];
            hype::nn::proposal_net_output out;
            net.forward(in, out);
            EXPECT_LT(worst(out.positions, parity().get(p + "traj").values()), 1e-4) << p;
            EXPECT_LT(worst(out.logits, parity().get(p + "logits").values()), 1e-4) << p;
        }
    }
}

TEST(LearnedModels, UNetsMatchPyTorch) {
    for (const char* file : {hype::network_files::unet_file, hype::network_files::unet_unconditioned_file, hype::network_files::unet_prior_file,
                             hype::network_files::unet_prior_unconditioned_file}) {
        const std::string stem = std::filesystem::path(file).stem().string();
        const auto weights = hype::nn::safetensors_file::read(models / file);
        hype::nn::unet_config cfg = hype::nn::unet_config::from_metadata(weights);
        EXPECT_EQ(cfg.downsample, 4u);  // it pools the planner's 0.25 m rasters to 1 m itself
        EXPECT_EQ(cfg.widths, (std::vector<std::size_t>{16, 32, 64}));
        cfg.downsample = 1;  // the fixture holds pooled rasters: the same function
        hype::nn::ego_unet net(cfg);
        net.load(weights);
        for (int i = 0; i < 2; ++i) {
            const std::string p = stem + "." + std::to_string(i) + ".";
            const auto x = parity().get(p + "x"), e = parity().get(p + "e"), want = parity().get(p + "y");
            net.encode(x.data(), x.dim(1), x.dim(2));
            const float* ep = cfg.conditioned ? e.data() : nullptr;
            if (cfg.prior) {
                const auto prior = parity().get(p + "prior");
                EXPECT_LT(worst(net.decode(ep, prior.data()).values(), want.values()), 1e-4) << p;
            } else {
                hype::nn::tensor y;
                net.decode(ep, y);
                EXPECT_LT(worst(y.values(), want.values()), 1e-4) << p;
            }
        }
    }
}

#ifdef HYPE_LEARNED_TEST_IO
TEST(LearnedModels, PlanABundledSceneDeterministically) {
    const hype::scene sc = hype::io::read_commonroad(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad/USA_US101-4_1_T-1.xml");
    const std::size_t ego = hype::choose_ego(sc);
    const hype::planning_case pc = hype::make_case(sc, ego, hype::planning_steps(sc, ego).front());
    const hype::route rt = hype::logged_route(pc);
    auto plan = [&] {
        hype::network_planner p = hype::make_network_planner(models / hype::network_files::proposal_file, models / hype::network_files::unet_file);
        return p.plan(pc, rt);
    };
    const hype::plan_result a = plan(), b = plan();
    ASSERT_EQ(a.candidates.size(), 3u);
    ASSERT_EQ(a.plan.states.size(), 31u);
    EXPECT_EQ(a.best, b.best);
    for (std::size_t t = 0; t < a.plan.states.size(); ++t) {
        ASSERT_TRUE(a.plan.states[t].is_finite());
        EXPECT_EQ(a.plan.states[t], b.plan.states[t]) << t;
    }
    // The learned proposals drive ahead on the freeway, not off into the grid's corner.
    EXPECT_GT(a.candidates[a.best].prop.traj.states.back().x, 10.0);
    EXPECT_LT(std::abs(a.candidates[a.best].prop.traj.states.back().y), 10.0);
}
#else
TEST(LearnedPlannerOnARealScene, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
