// The planning cycle: composition, determinism (sequential = parallel), input errors, and behaviour.
#include <gtest/gtest.h>

#include <string_view>

#include <memory>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include <hype/eval/metrics.hpp>
#include <hype/experiments/methods.hpp>
#include <hype/planner/planner.hpp>
#include <hype/models/oracle_occupancy.hpp>

#include "../support/replay.hpp"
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
    for (std::size_t i = 0; i < r.candidates.size(); ++i) {
        const auto& cand = r.candidates[i];
        EXPECT_EQ(cand.refined.stats.iterations, 200u);
        EXPECT_EQ(cand.nominal.size(), 30u);
        // Each refinement starts at the ego and is what its controls produce (a stop fallback drives the
        // stop vehicle, whose limits differ: not replayed here).
        EXPECT_EQ(cand.refined.states[0].x, 0.0);
        if (!cand.stopped)
            hype_test::expect_replays(planner.bicycle(), cand.refined.states, cand.refined.controls, 0.1,
                                      "candidate " + std::to_string(i));
    }
    // The plan's cost is the lowest, up to the tie margin.
    for (const auto& cand : r.candidates) EXPECT_LE(r.cost, cand.refined.cost + planner.config().tie_margin);
    // Every stage took time, and the cycle's total holds them all.
    EXPECT_GT(r.timings.proposal, 0.0);
    EXPECT_GT(r.timings.rasterization, 0.0);
    EXPECT_GT(r.timings.occupancy, 0.0);
    EXPECT_GT(r.timings.mcts, 0.0);
    EXPECT_GE(r.timings.total, r.timings.proposal + r.timings.rasterization + r.timings.occupancy + r.timings.mcts);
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

// A cycle budget far too small still gives a valid plan: every search stops before its first iteration
// and returns its simulated proposal; sequential and parallel alike. A generous budget changes nothing.
TEST(Planner, ACycleBudgetFarTooSmallStillGivesAValidPlan) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    sc.agents.push_back(mover(2, 40.0, 0.0, 3.0));
    const auto c = hype::make_case(sc, 0, 10);
    const auto rt = route_of(c);
    hype::planner_config cfg;
    const auto unlimited = hype::hype_planner(cfg).plan(c, rt);
    for (unsigned threads : {1u, 3u}) {
        cfg.threads = threads;
        cfg.cycle_budget_s = 1e-9;
        hype::hype_planner tight(cfg);
        const auto r = tight.plan(c, rt);
        ASSERT_EQ(r.plan.states.size(), cfg.search.horizon + 1);
        for (const auto& s : r.plan.states) EXPECT_TRUE(s.is_finite());
        EXPECT_TRUE(std::isfinite(r.cost));
        for (const auto& cand : r.candidates) {
            EXPECT_TRUE(cand.refined.stats.time_limited);
            EXPECT_EQ(cand.refined.stats.iterations, 0u);
        }
        cfg.cycle_budget_s = 1000.0;
        hype::hype_planner generous(cfg);
        const auto g = generous.plan(c, rt);
        EXPECT_EQ(g.plan.states, unlimited.plan.states) << threads << " threads";
        for (const auto& cand : g.candidates) EXPECT_FALSE(cand.refined.stats.time_limited);
    }
    for (double bad : {-1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
        cfg.cycle_budget_s = bad;
        EXPECT_THROW(cfg.validate(), hype::invalid_argument);
    }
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
    // A proposal with a finite state farther than 1e6 m from the ego (near the largest double its cost was
    // NaN, found by the Python property tests): refused, naming the state; one at 1e5 m is planned.
    struct far_away {
        double x;
        std::vector<hype::proposal> propose(const hype::planning_case&, const hype::route&, std::size_t) {
            hype::proposal p;
            p.traj.dt = 0.1;
            for (int t = 0; t <= 30; ++t) p.traj.states.push_back({t == 1 ? x : 1.0 * t, 0.0, 0.0, 10.0, 0.0, 0.0});
            return {p};
        }
    };
    for (const double x : {-1.7e308, 1e6, -2e6}) {
        hype::planner<far_away, hype::constant_velocity_occupancy> far_model(hype::planner_config{}, far_away{x});
        try {
            (void)far_model.plan(c, route_of(c));
            ADD_FAILURE() << x << " was planned";
        } catch (const hype::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find("farther than 1e6 m from the ego"), std::string::npos) << e.what();
        }
    }
    hype::planner<far_away, hype::constant_velocity_occupancy> near_model(hype::planner_config{}, far_away{1e5});
    EXPECT_NO_THROW((void)near_model.plan(c, route_of(c)));
    // An ego box no vehicle has (found by hype_fuzz_planner_case: a 1e6 m long ego made every footprint
    // cover the grid many times over, 24 s for one plan): refused, naming the agent; 100 m is planned.
    for (const double side : {1e6, 100.5, 0.0, -1.0, std::numeric_limits<double>::quiet_NaN()}) {
        for (const bool length : {true, false}) {
            hype::scene big = road();
            big.agents.push_back(mover(7, 0.0, 0.0, 10.0));
            (length ? big.agents[0].length : big.agents[0].width) = side;
            const auto cbig = hype::make_case(big, 0, 10);
            try {
                (void)planner.plan(cbig, route_of(cbig));
                ADD_FAILURE() << side << " was planned";
            } catch (const hype::invalid_argument& e) {
                EXPECT_NE(std::string(e.what()).find("the ego's box (agent 7"), std::string::npos) << e.what();
            }
        }
    }
    {
        hype::scene bus = road();
        bus.agents.push_back(mover(7, 0.0, 0.0, 10.0));
        bus.agents[0].length = 100.0;
        const auto cbus = hype::make_case(bus, 0, 10);
        EXPECT_NO_THROW((void)planner.plan(cbus, route_of(cbus)));
    }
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
        EXPECT_GT(out.timings.total, 0.0) << m->name();  // every method reports its cycle time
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

// hype::make_method builds every name it lists, each under its own name (and nothing for another name);
// the paper's set is made of the same methods.
TEST(Methods, MakeMethodBuildsEveryNameItLists) {
    const hype::planner_config cfg;
    for (std::string_view name : hype::method_names) {
        const std::unique_ptr<hype::planning_method> m = hype::make_method(name, cfg);
        ASSERT_TRUE(m) << name;
        EXPECT_EQ(m->name(), name);
    }
    EXPECT_FALSE(hype::make_method("hype-nothing", cfg));
    EXPECT_FALSE(hype::make_method("hype-learned", cfg)) << "no weight folder";
    const auto set = hype::method_set::paper(cfg, true);
    std::vector<std::string> names;
    for (const auto& m : set.methods) names.push_back(m->name());
    EXPECT_EQ(names, (std::vector<std::string>{"hype", "proposal-only", "tree-search", "constant-velocity", "idm-lane-following"}));
    // The same name plans the same way whichever path built it.
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    sc.agents.push_back(mover(2, 40.0, 0.0, 6.0));
    const auto c = hype::make_case(sc, 0, 10);
    const auto rt = route_of(c);
    for (const auto& m : set.methods) {
        const auto made = hype::make_method(m->name(), cfg);
        const auto a = m->plan(c, rt), b = made->plan(c, rt);
        ASSERT_EQ(a.plan.states.size(), b.plan.states.size()) << m->name();
        for (std::size_t i = 0; i < a.plan.states.size(); ++i) {
            EXPECT_EQ(a.plan.states[i].x, b.plan.states[i].x) << m->name();
            EXPECT_EQ(a.plan.states[i].y, b.plan.states[i].y) << m->name();
        }
    }
}

// A single-lane road that a 15 m truck crosses 27 m ahead of the ego (along +y at 8 m/s): it blocks
// the lane from 1.5 s to 3.6 s. The ego's proposals, at 10 m/s, reach it at about 2.35 s; only braking
// at 1.5 m/s^2 or more from the start stays clear, and swerving cannot pass it.
hype::scene crossing_scene() {
    hype::scene sc = road(1);
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    hype::agent truck;
    truck.id = 2;
    truck.length = 15.0;
    truck.width = 2.5;
    for (int k = 0; k < 60; ++k) truck.track.push_back({k, 37.0, -20.4 + 0.8 * (k - 10), std::numbers::pi / 2, 8.0, 0.0, true});
    sc.agents.push_back(truck);
    return sc;
}

using hype::oracle_planner;

TEST(PlannerOptions, PaperPresetTurnsEveryExtensionOff) {
    const hype::planner_config d, p = hype::planner_config::paper();
    EXPECT_GT(d.footprint_margin, 0.0);
    EXPECT_FALSE(d.brake_offsets.empty());
    EXPECT_FALSE(d.stop_decels.empty());
    EXPECT_GT(d.stop_jerk, d.vehicle.max_jerk);
    EXPECT_TRUE(d.path_steering);
    EXPECT_GT(d.refine_margin, 0.0);
    EXPECT_TRUE(d.tie_nominal);
    EXPECT_GT(d.search.mean_weight, 0.0);
    EXPECT_TRUE(std::isfinite(d.cost.deviation_cap));
    EXPECT_GT(d.cost.contact_weight, 0.0);
    EXPECT_TRUE(d.hold_fallback);
    EXPECT_EQ(p.footprint_margin, 0.0);
    EXPECT_EQ(p.cost.contact_weight, 0.0);
    EXPECT_FALSE(p.hold_fallback);
    EXPECT_TRUE(p.brake_offsets.empty());
    EXPECT_TRUE(p.stop_decels.empty());
    EXPECT_FALSE(p.path_steering);
    EXPECT_EQ(p.refine_margin, 0.0);
    EXPECT_FALSE(p.tie_nominal);
    EXPECT_EQ(p.search.mean_weight, 0.0);
    EXPECT_TRUE(std::isinf(p.cost.deviation_cap));
    EXPECT_EQ(p.cost.off_road_weight, 0.0);
    // The paper's values themselves are shared.
    EXPECT_EQ(p.proposals, 3u);
    EXPECT_EQ(p.search.iterations, 200u);
    EXPECT_EQ(p.accel_step, 0.5);
    EXPECT_EQ(p.steer_step, 0.1);
    // Bad option values are refused by name.
    for (auto bad : {std::function<void(hype::planner_config&)>([](auto& c) { c.footprint_margin = -0.1; }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.brake_offsets = {1.0}; }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.stop_decels = {std::nan("")}; }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.stop_jerk = -1.0; }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.stop_jerk = std::nan(""); }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.refine_margin = -0.5; }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.refine_margin = std::nan(""); }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.cost.off_road_weight = -1.0; }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.cost.contact_weight = -1.0; }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.contact_clearance = -0.1; }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.contact_clearance = std::nan(""); }),
                     std::function<void(hype::planner_config&)>([](auto& c) { c.search.mean_weight = -1.0; })}) {
        hype::planner_config c;
        bad(c);
        EXPECT_THROW(c.validate(), hype::invalid_argument);
    }
}

TEST(PlannerOptions, WithOracleOccupancyTheDefaultStopsForCrossingTrafficAndThePaperDoesNot) {
    const hype::scene sc = crossing_scene();
    const auto c = hype::make_case(sc, 0, 10);
    const auto rt = route_of(c);
    // One "keep lane, keep speed" proposal (the lane-following model would otherwise offer a slower,
    // safe one): the search alone has to avoid the truck.
    hype::planner_config d, p = hype::planner_config::paper();
    d.proposals = p.proposals = 1;
    const hype::lane_following_proposals keep(hype::keep_lane_keep_speed_config());
    oracle_planner hype_default{d, keep};
    const auto r = hype_default.plan(c, rt);
    const auto m = hype::evaluate_open_loop(c, r.world_poses(c));
    EXPECT_FALSE(m.collision) << "first collision at step " << m.first_collision_step;
    // It slows down: its final speed is below the proposal's 10 m/s.
    EXPECT_LT(r.plan.states.back().speed, 8.0);
    // The paper's search (+-0.5 m/s^2 around proposals that drive on) cannot brake enough.
    oracle_planner paper{p, keep};
    const auto rp = paper.plan(c, rt);
    EXPECT_TRUE(hype::evaluate_open_loop(c, rp.world_poses(c)).collision);
    EXPECT_GT(rp.cost, r.cost);
}

TEST(PlannerOptions, StopFallbackReplacesARefinementThatCostsMore) {
    const hype::scene sc = crossing_scene();
    const auto c = hype::make_case(sc, 0, 10);
    hype::planner_config cfg = hype::planner_config::paper();
    cfg.proposals = 1;
    cfg.stop_decels = {-4.0};
    cfg.cost.deviation_cap = 5.0;  // stopping deviates by 17 m from the proposal: without a cap it costs 29
    cfg.search.iterations = 1;     // a search that cannot find a way out: the refinement is the proposal
    oracle_planner planner{cfg, hype::lane_following_proposals(hype::keep_lane_keep_speed_config())};
    const auto r = planner.plan(c, route_of(c));
    bool any = false;
    for (const auto& cand : r.candidates) {
        if (!cand.stopped) continue;
        any = true;
        // The stop replaced the refinement because it costs less than the proposal it replaced.
        EXPECT_LT(cand.refined.cost, cand.refined.nominal_cost);
        // A stop: the speed never rises, and it ends at rest (4 m/s^2 stops 10 m/s within 3 s).
        for (std::size_t t = 1; t < cand.refined.states.size(); ++t)
            EXPECT_LE(cand.refined.states[t].speed, cand.refined.states[t - 1].speed + 1e-12);
        EXPECT_NEAR(cand.refined.states.back().speed, 0.0, 1e-9);
        EXPECT_EQ(cand.refined.states.size(), 31u);
        EXPECT_EQ(cand.refined.controls.size(), 30u);
        EXPECT_LT(cand.refined.cost, 5.0 + 1e-9);  // the capped deviation, no occupancy
    }
    EXPECT_TRUE(any) << "refined cost " << r.candidates[0].refined.cost << ", nominal " << r.candidates[0].refined.nominal_cost;
    EXPECT_FALSE(hype::evaluate_open_loop(c, r.world_poses(c)).collision);
}

// The paper's preset with one proposal, a search that cannot refine (one iteration), a capped deviation
// term and a -6 m/s^2 stop fallback: the plan is the stop whenever the proposal meets an obstacle.
hype::planner_config stop_only_config() {
    hype::planner_config cfg = hype::planner_config::paper();
    cfg.proposals = 1;
    cfg.search.iterations = 1;
    cfg.cost.deviation_cap = 5.0;
    cfg.stop_decels = {-6.0};
    return cfg;
}

TEST(PlannerOptions, TheStopFallbackBrakesAtItsOwnJerkLimit) {
    // The crossing truck with a search that cannot refine (one iteration): the plan is the stop
    // fallback at -6 m/s^2. With stop_jerk 20 m/s^3 it reaches -6 in three steps (-2, -4, -6); with
    // the vehicle's comfort limit (6 m/s^3) it would take ten (-0.6, -1.2, ...).
    const hype::scene sc = crossing_scene();
    const auto c = hype::make_case(sc, 0, 10);
    hype::planner_config cfg = stop_only_config();
    for (double jerk : {20.0, 0.0}) {
        cfg.stop_jerk = jerk;
        oracle_planner planner{cfg, hype::lane_following_proposals(hype::keep_lane_keep_speed_config())};
        const auto r = planner.plan(c, route_of(c));
        ASSERT_TRUE(r.candidates[0].stopped) << "stop_jerk " << jerk;
        const double step = (jerk > 0.0 ? jerk : cfg.vehicle.max_jerk) * cfg.search.dt;
        for (std::size_t t = 0; t < 3; ++t)
            EXPECT_NEAR(r.plan.controls[t].accel, std::max(-6.0, -step * static_cast<double>(t + 1)), 1e-9) << "t=" << t;
        EXPECT_NEAR(r.plan.states.back().speed, 0.0, 1e-9);
    }
}

// One proposal (score 1, ego frame): the controls `u` from the ego at 10 m/s, through a bicycle `v`.
std::vector<hype::proposal> one_proposal(const std::vector<hype::control>& u, const hype::kinematic_bicycle_config& v) {
    hype::proposal p;
    p.score = 1.0;
    p.traj.dt = 0.1;
    p.traj.states = hype::simulate(hype::kinematic_bicycle(v), hype::ego_state{0.0, 0.0, 0.0, 10.0, 0.0, 0.0},
                                   std::span<const hype::control>(u), 0.1);
    return {p};
}

// One fixed proposal at 10 m/s: 10 m straight on, then a left turn (steering 0.3 rad for 1 s), then
// straight on again (ego frame).
struct turn_proposal {
    std::vector<hype::proposal> propose(const hype::planning_case&, const hype::route&, std::size_t) const {
        std::vector<hype::control> u;
        for (int t = 0; t < 30; ++t) u.push_back({0.0, t >= 10 && t < 20 ? 0.3 : 0.0});
        hype::kinematic_bicycle_config v;
        v.max_steer_rate = 10.0;
        return one_proposal(u, v);
    }
};

// An obstacle standing on the proposal's path at its step 18, after the turn.
struct blocked_turn {
    void predict(const hype::occupancy_context& ctx, const hype::proposal& p, const hype::raster_tensor*,
                 hype::occupancy_volume& out) const {
        for (std::size_t t = 1; t <= ctx.steps; ++t) out.add_disk(t, p.traj.states[18].x, p.traj.states[18].y, 1.5, 1.0f);
    }
};

// The same straight proposal twice, and an obstacle on it 15 m ahead.
struct twin_proposals {
    std::vector<hype::proposal> propose(const hype::planning_case&, const hype::route&, std::size_t) const {
        auto one = one_proposal(std::vector<hype::control>(30, hype::control{0.0, 0.0}), hype::kinematic_bicycle_config{});
        one[0].score = 0.5;
        return {one[0], one[0]};
    }
};
struct blob_ahead {
    void predict(const hype::occupancy_context& ctx, const hype::proposal&, const hype::raster_tensor*,
                 hype::occupancy_volume& out) const {
        for (std::size_t t = 1; t <= ctx.steps; ++t) out.add_disk(t, 15.0, 0.0, 1.5, 1.0f);
    }
};

TEST(Planner, EachProposalsSearchDrawsItsOwnRandomStream) {
    // Two identical proposals get two independent searches (rng::derive(seed, proposal index)): their
    // refinements differ, and each is reproduced by the same seed.
    hype::scene sc = road(1);
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    const auto c = hype::make_case(sc, 0, 10);
    hype::planner<twin_proposals, blob_ahead> p(hype::planner_config::paper());
    const auto r = p.plan(c, route_of(c));
    ASSERT_EQ(r.candidates.size(), 2u);
    EXPECT_EQ(r.candidates[0].refined.nominal_cost, r.candidates[1].refined.nominal_cost);
    EXPECT_NE(r.candidates[0].refined.states, r.candidates[1].refined.states);
    const auto again = p.plan(c, route_of(c));
    EXPECT_EQ(again.candidates[1].refined.states, r.candidates[1].refined.states);
}

TEST(PlannerOptions, PathSteeringKeepsAStopOnTheProposalsPath) {
    // An obstacle after the turn forces a stop (-6 m/s^2 from 10 m/s: about 9 m, before the turn).
    // Steering by position, the stop stays straight, on the proposal's path; steering by time, it turns
    // from 1 s on, where the proposal turns but the braking ego has not reached the turn.
    hype::scene sc = road(1);
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    const auto c = hype::make_case(sc, 0, 10);
    hype::planner_config cfg = stop_only_config();
    cfg.stop_jerk = 20.0;
    cfg.vehicle.max_steer_rate = 10.0;  // the steering can follow either program
    auto final_heading = [&](bool by_position) {
        cfg.path_steering = by_position;
        hype::planner<turn_proposal, blocked_turn> p(cfg);
        const auto r = p.plan(c, route_of(c));
        EXPECT_TRUE(r.candidates[0].stopped);
        EXPECT_LT(r.plan.states.back().x, 10.0);  // stopped before the turn
        return r.plan.states.back().heading;
    };
    EXPECT_NEAR(final_heading(true), 0.0, 0.01);
    EXPECT_GT(final_heading(false), 0.05);
}

// A proposal that brakes to a stop at 4 m/s^2 while steering slightly left (0.02 rad), and a follower 8 m
// behind the ego at its 10 m/s: braking is hit from behind, driving on is not.
struct braking_turn_proposal {
    std::vector<hype::proposal> propose(const hype::planning_case&, const hype::route&, std::size_t) const {
        hype::kinematic_bicycle_config v;
        v.max_jerk = 100.0;
        return one_proposal(std::vector<hype::control>(30, hype::control{-4.0, 0.02}), v);
    }
};
struct follower_behind {
    void predict(const hype::occupancy_context& ctx, const hype::proposal&, const hype::raster_tensor*,
                 hype::occupancy_volume& out) const {
        for (std::size_t t = 1; t <= ctx.steps; ++t) out.add_disk(t, -8.0 + 1.0 * static_cast<double>(t), 0.0, 1.5, 1.0f);
    }
};

TEST(PlannerOptions, HoldFallbackDrivesOnAtTheCurrentSpeedAndHeading) {
    hype::scene sc = road(1);
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    const auto c = hype::make_case(sc, 0, 10);
    hype::planner_config cfg = stop_only_config();
    cfg.stop_decels.clear();
    auto plan = [&](bool hold) {
        cfg.hold_fallback = hold;
        hype::planner<braking_turn_proposal, follower_behind> p(cfg);
        return p.plan(c, route_of(c));
    };
    const auto held = plan(true), braked = plan(false);
    // Without it the plan is the braking proposal, hit from behind; with it, the held speed and heading.
    EXPECT_LT(braked.plan.states.back().speed, 1.0);
    EXPECT_GT(braked.cost, 50.0);
    EXPECT_FALSE(held.candidates[0].stopped);  // it moves on: not a stop in the tie rule
    for (const auto& s : held.plan.states) {
        EXPECT_NEAR(s.speed, 10.0, 1e-9);
        EXPECT_NEAR(s.heading, 0.0, 1e-9);
        EXPECT_NEAR(s.y, 0.0, 1e-9);
    }
    EXPECT_LT(held.cost + cfg.tie_margin, braked.cost);
    EXPECT_LE(held.cost, 5.0 + 1e-9);  // the capped deviation from the braking proposal, no occupancy
}

TEST(PlannerOptions, RefineMarginKeepsTheProposalUnlessTheSearchGainsMore) {
    // The crossing truck: the search lowers the proposal's cost from a collision to a few units. With a
    // margin larger than that gain every candidate is its proposal as simulated (the search's own
    // nominal trajectory); with none, the refinement is taken.
    const hype::scene sc = crossing_scene();
    const auto c = hype::make_case(sc, 0, 10);
    hype::planner_config cfg = hype::planner_config::paper();
    cfg.cost.deviation_cap = 5.0;
    oracle_planner refining{cfg};
    const auto r0 = refining.plan(c, route_of(c));
    cfg.refine_margin = 1000.0;
    oracle_planner keeping{cfg};
    const auto rk = keeping.plan(c, route_of(c));
    bool refined_any = false;
    ASSERT_EQ(rk.candidates.size(), r0.candidates.size());
    for (std::size_t i = 0; i < rk.candidates.size(); ++i) {
        const auto& k = rk.candidates[i];
        EXPECT_EQ(k.refined.cost, k.refined.nominal_cost);
        // The proposal's controls simulated through the bicycle from the ego's state.
        const auto sim = hype::simulate(keeping.bicycle(), k.refined.states[0], std::span<const hype::control>(k.nominal),
                                        cfg.search.dt);
        ASSERT_EQ(sim.size(), k.refined.states.size());
        for (std::size_t t = 0; t < sim.size(); ++t) EXPECT_NEAR(k.refined.states[t].x, sim[t].x, 1e-12) << "t=" << t;
        refined_any |= r0.candidates[i].refined.cost < r0.candidates[i].refined.nominal_cost - 1.0;
    }
    EXPECT_TRUE(refined_any);
}

hype::plan_candidate candidate(double score, double nominal_cost, double cost, bool stopped = false) {
    hype::plan_candidate c;
    c.prop.score = score;
    c.refined.nominal_cost = nominal_cost;
    c.refined.cost = cost;
    c.stopped = stopped;
    return c;
}

TEST(PlannerOptions, SelectionAmongTies) {
    // Known answers of the selection rule (tie margin 2).
    using hype::select_candidate;
    // The lowest cost wins outright when nothing else is within the margin.
    std::vector<hype::plan_candidate> c{candidate(0.9, 40.0, 9.0), candidate(0.1, 1.0, 1.0)};
    EXPECT_EQ(select_candidate(c, 2.0, false), 1u);
    // Within the margin the better-scored proposal wins ...
    c = {candidate(0.6, 30.0, 2.5), candidate(0.4, 0.5, 0.5)};
    EXPECT_EQ(select_candidate(c, 2.0, false), 0u);
    // ... unless, with tie_nominal, it had to be refined out of a conflict its rival did not have.
    EXPECT_EQ(select_candidate(c, 2.0, true), 1u);
    // Nominal costs within the margin of each other still tie on the score.
    c = {candidate(0.6, 2.0, 1.5), candidate(0.4, 0.5, 0.5)};
    EXPECT_EQ(select_candidate(c, 2.0, true), 0u);
    // The nominal comparison is among the ties only: a far worse candidate's low nominal cost is no rival.
    c = {candidate(0.6, 30.0, 2.5), candidate(0.3, 29.0, 0.5), candidate(0.1, 0.1, 50.0)};
    EXPECT_EQ(select_candidate(c, 2.0, true), 0u);
    // A stop fallback wins a tie only against other stops.
    c = {candidate(0.7, 5.0, 1.0, true), candidate(0.3, 5.0, 2.0)};
    EXPECT_EQ(select_candidate(c, 2.0, false), 1u);
    c = {candidate(0.7, 5.0, 1.0, true), candidate(0.3, 5.0, 2.0, true)};
    EXPECT_EQ(select_candidate(c, 2.0, false), 0u);
    EXPECT_THROW((void)select_candidate({}, 2.0, false), hype::invalid_argument);
}

TEST(PlannerOptions, ALaneChangeMustWinByTheLaneChangeMargin) {
    // Known answers of planner_config::lane_change_margin (tie margin 2, tie_nominal on).
    using hype::select_candidate;
    auto change = [](hype::plan_candidate c) {
        c.prop.lane_change = true;
        return c;
    };
    // The cases of the US-101 pictures: a lane change with a lower refined cost than keeping the lane, or
    // one that tie_nominal makes win over a keep-lane candidate of lower refined cost.
    std::vector<hype::plan_candidate> c{candidate(0.9, 9.5, 4.0), change(candidate(0.1, 1.4, 1.4))};
    EXPECT_EQ(select_candidate(c, 2.0, true), 1u);       // the rule alone: the lane change
    EXPECT_EQ(select_candidate(c, 2.0, true, 0.0), 1u);  // margin 0: off
    EXPECT_EQ(select_candidate(c, 2.0, true, 2.5), 1u);  // 4.0 - 1.4 = 2.6 > 2.5: it wins by the margin
    EXPECT_EQ(select_candidate(c, 2.0, true, 2.7), 0u);  // not by 2.7: keep the lane
    c = {candidate(1.0, 9.467, 1.089), change(candidate(0.0, 1.408, 1.408))};
    EXPECT_EQ(select_candidate(c, 2.0, true), 1u);
    EXPECT_EQ(select_candidate(c, 2.0, true, 1.0), 0u);  // costlier than keeping the lane: never by any margin
    // The keep-lane alternative is chosen by the same rule among the keep-lane candidates.
    c = {candidate(0.5, 3.0, 9.0), candidate(0.2, 3.0, 8.5), change(candidate(0.3, 1.0, 1.0))};
    EXPECT_EQ(select_candidate(c, 2.0, true, 10.0), 0u);  // 9.0 ties 8.5 and has the better score
    // Without a keep-lane candidate the lane change stays.
    c = {change(candidate(0.5, 3.0, 9.0)), change(candidate(0.5, 3.0, 1.0))};
    EXPECT_EQ(select_candidate(c, 2.0, true, 10.0), 1u);
    // A keep-lane choice is never changed.
    c = {candidate(0.5, 1.0, 1.0), change(candidate(0.5, 1.0, 5.0))};
    EXPECT_EQ(select_candidate(c, 2.0, true, 10.0), 0u);
    hype::planner_config cfg;
    cfg.lane_change_margin = -1.0;
    EXPECT_THROW(cfg.validate(), hype::invalid_argument);
    cfg.lane_change_margin = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(cfg.validate(), hype::invalid_argument);
    cfg.lane_change_margin = std::numeric_limits<double>::infinity();
    EXPECT_NO_THROW(cfg.validate());
}

TEST(PlannerOptions, FootprintMarginAndOffRoadTermReachTheCost) {
    // A car driving alongside, 0.2 m from the ego's box: without a margin the grid does not see it (it
    // covers no cell under the ego's box); with a margin of 0.3 m it does, and the cost rises.
    hype::scene sc = road(1);
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    sc.agents.push_back(mover(2, 0.0, 2.0, 10.0));  // alongside, its box 0.2 m left of the ego's (1.8 m wide)
    const auto c = hype::make_case(sc, 0, 10);
    hype::planner_config a = hype::planner_config::paper(), b = a;
    b.footprint_margin = 0.3;
    oracle_planner pa{a}, pb{b};
    const auto ra = pa.plan(c, route_of(c)), rb = pb.plan(c, route_of(c));
    EXPECT_LT(ra.candidates[0].refined.nominal_cost, 0.5);
    EXPECT_GT(rb.candidates[0].refined.nominal_cost, ra.candidates[0].refined.nominal_cost + 1.0);
    // The off-road term: an ego whose box starts half off the lane (y = 1.5: its left corners at 2.4 m,
    // the lane ends at 1.75 m) pays half the weight at the first steps, where the proposal re-centers it.
    hype::scene edge = road(1);
    edge.agents.push_back(mover(1, 0.0, 1.5, 10.0));
    const auto ce = hype::make_case(edge, 0, 10);
    hype::planner_config o = hype::planner_config::paper();
    o.cost.off_road_weight = 10.0;
    oracle_planner po{o}, pn{hype::planner_config::paper()};
    const auto ro = po.plan(ce, route_of(ce)), rn = pn.plan(ce, route_of(ce));
    EXPECT_GE(ro.candidates[0].refined.nominal_cost, rn.candidates[0].refined.nominal_cost + 4.0);
}

}  // namespace
