// The planning cycle: composition, determinism (sequential = parallel), input errors, and behaviour.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <hype/eval/metrics.hpp>
#include <hype/planner/methods.hpp>
#include <hype/planner/planner.hpp>

#include "../support/scenes.hpp"

namespace {

hype::scene road(int lanes = 2) { return hype_test::straight_road(lanes); }

hype::agent mover(std::int64_t id, double x0, double y0, double v, int steps = 60) {
    return hype_test::constant_speed_agent(id, x0, y0, v, steps);
}

hype::route route_of(const hype::planning_case& c) { return hype::logged_route(c); }

TEST(Planner, PlansACycleWithEveryStageAndKeepsEveryCandidate) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    sc.agents.push_back(mover(2, 60.0, 0.0, 4.0));   // a slow car ahead in the ego's lane
    sc.agents.push_back(mover(3, -20.0, 3.5, 12.0)); // traffic in the left lane
    const auto c = hype::make_case(sc, 0, 10);
    hype::hype_planner planner;
    const hype::plan_result r = planner.plan(c, route_of(c));
    ASSERT_EQ(r.candidates.size(), 3u);
    ASSERT_EQ(r.plan.states.size(), 31u);
    ASSERT_EQ(r.plan.controls.size(), 30u);
    EXPECT_LT(r.best, 3u);
    EXPECT_EQ(r.cost, r.candidates[r.best].refined.cost);
    for (const auto& cand : r.candidates) {
        EXPECT_LE(cand.refined.cost, cand.refined.nominal_cost);  // refinement never worsens a proposal
        EXPECT_EQ(cand.refined.stats.iterations, 200u);
        EXPECT_EQ(cand.nominal.size(), 30u);
    }
    // The plan's cost is the lowest, up to the tie margin.
    for (const auto& cand : r.candidates) EXPECT_LE(r.cost, cand.refined.cost + planner.config().tie_margin);
    EXPECT_GE(r.timings.proposal, 0.0);
    EXPECT_GT(r.timings.rasterization, 0.0);
    EXPECT_GT(r.timings.occupancy, 0.0);
    EXPECT_GT(r.timings.mcts, 0.0);
    EXPECT_GE(r.timings.total, r.timings.mcts);
    // The raster inputs were built (the ego is drawn at the current step).
    std::size_t ego_cells = 0;
    for (float v : planner.inputs().channel(planner.config().layout.ego_channel(0))) ego_cells += v > 0.0f;
    EXPECT_GT(ego_cells, 100u);
    // The plan starts at the ego and respects the bicycle's limits.
    EXPECT_EQ(r.plan.states[0].x, 0.0);
    EXPECT_NEAR(r.plan.states[0].speed, 10.0, 1e-9);
}

TEST(Planner, SameSeedSameResultAndParallelEqualsSequential) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    sc.agents.push_back(mover(2, 40.0, 0.0, 3.0));
    sc.agents.push_back(mover(3, 5.0, 3.5, 11.0));
    const auto c = hype::make_case(sc, 0, 10);
    const auto rt = route_of(c);
    hype::planner_config seq;
    seq.seed = 7;
    hype::planner_config par = seq;
    par.threads = 3;
    hype::hype_planner a(seq), b(seq), p(par);
    const auto ra = a.plan(c, rt), rb = b.plan(c, rt), rp = p.plan(c, rt);
    EXPECT_EQ(ra.plan.states, rb.plan.states);
    EXPECT_EQ(ra.plan.states, rp.plan.states);
    for (std::size_t i = 0; i < ra.candidates.size(); ++i) {
        EXPECT_EQ(ra.candidates[i].refined.states, rp.candidates[i].refined.states);
        EXPECT_EQ(ra.candidates[i].refined.cost, rp.candidates[i].refined.cost);
    }
    // A second cycle of the same planner object gives the same answer again.
    EXPECT_EQ(a.plan(c, rt).plan.states, ra.plan.states);
}

TEST(Planner, AvoidsACollisionThatTheTopProposalMakes) {
    // A car merges from a side street on the right: it turns left on a circle of radius 9 m at 5 m/s
    // (yaw rate 0.56 rad/s), from (25, 8) heading down the side street into the ego's lane ahead, then
    // drives on along +x at 5 m/s. The proposal model's safety check extrapolates agents straight along
    // their heading, so it misses the merge and its best proposal speeds up into the car; the
    // occupancy follows the yaw rate, and the refined plan does not hit it.
    hype::scene sc = road(1);
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    hype::agent merge;
    merge.id = 2;
    merge.length = 4.5;
    merge.width = 1.8;
    const double R = 9.0, v = 5.0, w = v / R;
    for (int k = 0; k < 60; ++k) {
        const double phi = w * 0.1 * (k - 10);
        hype::agent_state st{k, 0, 0, 0, v, 0.0, true};
        if (phi < std::numbers::pi / 2) {
            st.x = 34.0 - R * std::cos(phi);
            st.y = 8.0 - R * std::sin(phi);
            st.heading = -std::numbers::pi / 2 + phi;
        } else {
            st.x = 34.0 + v * 0.1 * (k - 10) - R * std::numbers::pi / 2;
            st.y = -1.0;
            st.heading = 0.0;
        }
        merge.track.push_back(st);
    }
    sc.agents.push_back(merge);
    const auto c = hype::make_case(sc, 0, 10);
    const auto rt = route_of(c);
    // The top proposal, unrefined, hits the car.
    hype::proposal_only_method proposal_only;
    const auto top = proposal_only.plan(c, rt);
    std::vector<hype::pose2> top_world;
    for (const auto& s : top.plan.states) top_world.push_back(c.ego_frame.to_world(s.pose()));
    ASSERT_TRUE(hype::evaluate_open_loop(c, top_world).collision);
    // The refined plan does not.
    hype::hype_planner planner;
    const auto r = planner.plan(c, rt);
    const auto m = hype::evaluate_open_loop(c, r.world_poses(c));
    EXPECT_FALSE(m.collision) << "first collision at step " << m.first_collision_step;
    EXPECT_LT(r.cost, 5.0);
}

TEST(Planner, RejectsBadInputAndPlansAnEmptyScene) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    const auto c = hype::make_case(sc, 0, 10);
    hype::hype_planner planner;
    // No other agents: valid, plans straight on.
    const auto r = planner.plan(c, route_of(c));
    EXPECT_NEAR(r.plan.states.back().y, 0.0, 0.5);
    EXPECT_GT(r.plan.states.back().x, 25.0);
    // NaN ego.
    hype::scene bad = road();
    bad.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    bad.agents[0].track[10].heading = std::numeric_limits<double>::quiet_NaN();
    const auto cb = hype::make_case(bad, 0, 10);
    EXPECT_THROW((void)planner.plan(cb, hype::route{}), hype::invalid_argument);
    // An ego off the map (100 m beside the road).
    hype::scene off = road();
    off.agents.push_back(mover(1, 0.0, 100.0, 10.0));
    const auto co = hype::make_case(off, 0, 10);
    EXPECT_THROW((void)planner.plan(co, hype::route{}), hype::invalid_argument);
    // A proposal model that proposes nothing.
    struct nothing {
        std::vector<hype::proposal> propose(const hype::planning_case&, const hype::route&, std::size_t) { return {}; }
    };
    hype::planner<nothing, hype::constant_velocity_occupancy> empty_model;
    EXPECT_THROW((void)empty_model.plan(c, route_of(c)), hype::invalid_argument);
    // Bad configuration.
    hype::planner_config cfg;
    cfg.proposals = 0;
    EXPECT_THROW(hype::hype_planner{cfg}, hype::invalid_argument);
}

TEST(Methods, EveryBaselinePlansTheHorizon) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    sc.agents.push_back(mover(2, 50.0, 0.0, 5.0));
    const auto c = hype::make_case(sc, 0, 10);
    const auto rt = route_of(c);
    auto set = hype::method_set::paper(hype::planner_config{}, true);
    ASSERT_EQ(set.methods.size(), 5u);
    for (auto& m : set.methods) {
        const auto out = m->plan(c, rt);
        ASSERT_EQ(out.plan.states.size(), 31u) << m->name();
        EXPECT_EQ(out.plan.states[0].x, 0.0) << m->name();
        EXPECT_GE(out.timings.total, 0.0);
        // None of them drives into the slow car in this easy case.
        std::vector<hype::pose2> w;
        for (const auto& s : out.plan.states) w.push_back(c.ego_frame.to_world(s.pose()));
        if (m->name() != "constant-velocity") {
            EXPECT_FALSE(hype::evaluate_open_loop(c, w).collision) << m->name();
        }
    }
    // Constant velocity drives straight at the current speed.
    const auto cv = set.methods[3]->plan(c, rt);
    EXPECT_EQ(set.methods[3]->name(), "constant-velocity");
    EXPECT_NEAR(cv.plan.states.back().x, 30.0, 1e-9);
}

}  // namespace
