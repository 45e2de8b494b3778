// The HYPE planner with the reference networks as its plug-ins, weights read from safetensors files:
// a full cycle on a bundled real scene, the plug-ins' outputs are exactly the networks' outputs, the
// save / load round trip, determinism, and clear errors for configurations that do not fit.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <hype/io/commonroad.hpp>
#include <hype/planner/network_planner.hpp>

#include "../support/replay.hpp"

namespace {

namespace fs = std::filesystem;

hype::nn::proposal_net_config small_proposal_config() {
    hype::nn::proposal_net_config c;
    c.embed = 16;
    c.heads = 2;
    c.temporal_layers = 1;
    c.global_layers = 1;
    c.route_waypoints = 8;
    return c;
}

hype::nn::unet_config small_unet_config() {
    hype::nn::unet_config c;
    c.widths = {4, 8};
    c.downsample = 4;
    return c;
}

struct weight_files {
    fs::path proposal, unet;
    weight_files() {
        const fs::path dir = fs::temp_directory_path();
        // One pair of files per test: ctest runs the tests of this executable as parallel processes.
        const std::string tag = ::testing::UnitTest::GetInstance()->current_test_info()->name();
        proposal = dir / ("hype_networks_test_p" + tag + ".safetensors");
        unet = dir / ("hype_networks_test_u" + tag + ".safetensors");
        hype::nn::proposal_net net(small_proposal_config());
        net.init_random(5);
        net.save(proposal);
        hype::nn::save_unet(unet, small_unet_config(), hype::nn::random_unet_parameters(small_unet_config(), 5));
    }
    ~weight_files() {
        std::error_code ec;
        fs::remove(proposal, ec);
        fs::remove(unet, ec);
    }
    weight_files(const weight_files&) = delete;
    weight_files& operator=(const weight_files&) = delete;
};

struct real_case {
    hype::scene sc;
    hype::planning_case c;
    hype::route r;
    real_case() {
        sc = hype::io::read_commonroad(fs::path(HYPE_TEST_DATA_DIR) / "commonroad/USA_Lanker-1_1_T-1.xml");
        c = hype::make_case(sc, hype::choose_ego(sc), 10);
        r = hype::logged_route(c);
    }
};

TEST(NetworkPlanner, SavedWeightsLoadBackBitForBit) {
    const weight_files w;
    hype::nn::proposal_net a(small_proposal_config());
    a.init_random(5);
    const hype::nn::proposal_net b = hype::nn::proposal_net::from_file(w.proposal);
    EXPECT_EQ(b.config().embed, 16u);
    EXPECT_EQ(b.config().route_waypoints, 8u);
    EXPECT_EQ(b.config().radius, 50.0);
    const real_case rc;
    hype::proposal_net_model ma{std::move(a)};
    hype::proposal_net_model mb{hype::nn::proposal_net(b)};
    const auto pa = ma.propose(rc.c, rc.r, 3);
    const auto pb = mb.propose(rc.c, rc.r, 3);
    ASSERT_EQ(pa.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
        ASSERT_EQ(pa[k].traj.states.size(), 31u);
        for (std::size_t t = 0; t < 31; ++t) {
            EXPECT_EQ(pa[k].traj.states[t].x, pb[k].traj.states[t].x);
            EXPECT_EQ(pa[k].traj.states[t].y, pb[k].traj.states[t].y);
        }
        EXPECT_EQ(pa[k].score, pb[k].score);
    }
    const auto uf = hype::nn::safetensors_file::read(w.unet);
    EXPECT_EQ(hype::nn::unet_config::from_metadata(uf), small_unet_config());
    const auto params = hype::nn::random_unet_parameters(small_unet_config(), 5);
    for (const auto& [name, t] : params) {
        const hype::nn::tensor& u = uf.get(name);
        ASSERT_TRUE(u.dims() == t.dims()) << name;
        for (std::size_t i = 0; i < t.size(); ++i) ASSERT_EQ(u.values()[i], t.values()[i]) << name;
    }
}

TEST(NetworkPlanner, PlansARealSceneWithBothNetworks) {
    const weight_files w;
    const real_case rc;
    hype::network_planner p = hype::make_network_planner(w.proposal, w.unet);
    const hype::plan_result r = p.plan(rc.c, rc.r);
    ASSERT_EQ(r.candidates.size(), 3u);
    ASSERT_EQ(r.plan.states.size(), 31u);
    EXPECT_EQ(r.cost, r.candidates[r.best].refined.cost);
    for (const auto& cand : r.candidates) {
        EXPECT_EQ(cand.refined.stats.iterations, 200u);
        if (!cand.stopped)
            hype_test::expect_replays(p.bicycle(), cand.refined.states, cand.refined.controls, 0.1, cand.prop.label);
        EXPECT_NE(cand.prop.label.find("proposal net"), std::string::npos);
    }
    EXPECT_GT(r.timings.proposal, 0.0);
    EXPECT_GT(r.timings.occupancy, 0.0);

    // The proposals are the proposal network's, unchanged.
    hype::proposal_net_model direct(hype::nn::proposal_net::from_file(w.proposal));
    const auto props = direct.propose(rc.c, rc.r, 3);
    for (std::size_t k = 0; k < 3; ++k)
        for (std::size_t t = 0; t < 31; ++t) {
            EXPECT_EQ(r.candidates[k].prop.traj.states[t].x, props[k].traj.states[t].x);
            EXPECT_EQ(r.candidates[k].prop.traj.states[t].y, props[k].traj.states[t].y);
        }

    // Each occupancy volume is the U-Net's output for the planner's X and that proposal's E, cell for cell;
    // proposals with different E get different occupancy (the conditioning reaches the output).
    hype::nn::ego_unet net(small_unet_config());
    net.load(hype::nn::safetensors_file::read(w.unet));
    net.encode(p.inputs());
    const auto& layout = p.config().layout;
    hype::raster_tensor e = hype::make_proposal_tensor(layout);
    double max_diff = 0.0, differs = 0.0;
    for (std::size_t k = 0; k < 3; ++k) {
        std::vector<hype::pose2> poses;
        for (int j = 1; j <= layout.future_steps; ++j) poses.push_back(r.candidates[k].prop.traj.states[static_cast<std::size_t>(j)].pose());
        const hype::agent& ego = rc.c.ego_agent();
        hype::build_ego_proposal(poses, ego.length, ego.width, layout, e);
        const hype::nn::tensor& y = net.decode(e.data().data());
        const hype::occupancy_volume& occ = p.occupancy(k);
        const std::size_t f = 4, h = y.dim(1), wd = y.dim(2);
        for (std::size_t t = 1; t <= 30; t += 7)
            for (int row = 0; row < layout.grid.rows; row += 13)
                for (int col = 0; col < layout.grid.cols; col += 11) {
                    const float expect = y.data()[((t - 1) * h + static_cast<std::size_t>(row) / f) * wd + static_cast<std::size_t>(col) / f];
                    max_diff = std::max(max_diff, std::abs(static_cast<double>(occ.at(t, row, col) - expect)));
                    if (k > 0) differs = std::max(differs, std::abs(static_cast<double>(occ.at(t, row, col) - p.occupancy(0).at(t, row, col))));
                }
    }
    EXPECT_EQ(max_diff, 0.0);
    EXPECT_GT(differs, 1e-4);
}

TEST(NetworkPlanner, SameSeedSameResult) {
    const weight_files w;
    const real_case rc;
    hype::network_planner a = hype::make_network_planner(w.proposal, w.unet);
    hype::network_planner b = hype::make_network_planner(w.proposal, w.unet, {}, {}, {2, 2});
    const auto ra = a.plan(rc.c, rc.r), rb = b.plan(rc.c, rc.r), ra2 = a.plan(rc.c, rc.r);
    EXPECT_EQ(ra.best, ra2.best);
    EXPECT_EQ(ra.cost, ra2.cost);
    for (std::size_t t = 0; t < ra.plan.states.size(); ++t) EXPECT_EQ(ra.plan.states[t].x, ra2.plan.states[t].x);
    // Two threads per network: the same plan up to float rounding of the matrix products.
    EXPECT_EQ(ra.best, rb.best);
    EXPECT_NEAR(ra.cost, rb.cost, 1e-3);
}

TEST(NetworkPlanner, ConfigurationsThatDoNotFitAreClearErrors) {
    const weight_files w;
    auto error_of = [&](const hype::planner_config& cfg) -> std::string {
        try {
            (void)hype::make_network_planner(w.proposal, w.unet, cfg);
        } catch (const hype::invalid_argument& e) {
            return e.what();
        }
        return "";
    };
    hype::planner_config cfg;
    cfg.proposals = 4;
    EXPECT_NE(error_of(cfg).find("modes"), std::string::npos);
    cfg = {};
    cfg.rasterize = false;
    EXPECT_NE(error_of(cfg).find("rasterize"), std::string::npos);
    cfg = {};
    cfg.layout.history_steps = 5;
    EXPECT_NE(error_of(cfg).find("input channels"), std::string::npos);
    cfg = {};
    cfg.layout.grid.rows = 398;
    EXPECT_NE(error_of(cfg).find("multiples of 8"), std::string::npos);
    EXPECT_THROW((void)hype::make_network_planner(w.unet, w.proposal), hype::parse_error);  // swapped files
    EXPECT_THROW((void)hype::make_network_planner(w.proposal, fs::path(HYPE_TEST_DATA_DIR) / "nope.safetensors"), hype::parse_error);
}

// The one loader of a U-Net file (the network planners', the Python module's and hype_predict's): the file
// and its configuration, and the proposal network at the planner's time step.
TEST(NetworkPlanner, TheLoadersReadTheFilesConfigurations) {
    const weight_files w;
    const hype::unet_weights u = hype::read_unet_weights(w.unet);
    EXPECT_EQ(u.config, small_unet_config());
    EXPECT_EQ(u.config.widths, (std::vector<std::size_t>{4, 8}));
    EXPECT_NO_THROW((void)u.file.get(hype::nn::random_unet_parameters(small_unet_config(), 5).begin()->first));
    EXPECT_EQ(u.occupancy().config(), small_unet_config());
    EXPECT_THROW((void)hype::read_unet_weights(fs::path(HYPE_TEST_DATA_DIR) / "nope.safetensors"), hype::parse_error);
    EXPECT_THROW((void)hype::read_unet_weights(w.proposal), hype::parse_error);  // no U-Net metadata
    hype::planner_config cfg;
    cfg.search.dt = 0.2;
    const hype::proposal_net_model m = hype::make_proposal_net_model(w.proposal, cfg);
    EXPECT_EQ(m.config().dt, 0.2);
    EXPECT_EQ(m.network().config().modes, small_proposal_config().modes);
}

}  // namespace
