// The reactive traffic (hype/sim/traffic.hpp): nuPlan's IDM agents, by hand-computed steps on straight
// roads, and in the closed loop on a recorded scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdint>
#include <numbers>
#include <set>
#include <vector>

#include <hype/sim/episode.hpp>
#include <hype/sim/simulator.hpp>
#include <hype/sim/traffic.hpp>

#include "../support/scenes.hpp"

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_TRAFFIC_TEST_IO 1
#endif

namespace {

using hype::sim::idm_traffic;
using hype::sim::idm_traffic_config;
using hype::sim::traffic_ego;

// One lane along +x from x = -100 to 300 (speed limit 15 m/s): an agent's progress is x + 100.
hype::scene one_lane() { return hype_test::straight_road(1, 15.0); }

// nuPlan's rule at the map's edge: the path's end is a stopped leader (the one-lane road ends at x = 300).
idm_traffic_config nuplan_ends() {
    idm_traffic_config c;
    c.open_map_ends = false;
    return c;
}

// The ego behind everything (x = -50, within the 100 m radius of agents up to x = 50), standing.
traffic_ego far_ego(double x = -50.0) { return {{x, 0.0, 0.0}, 4.5, 1.8, 0.0}; }

TEST(NuplanIdm, KnownAccelerations) {
    const idm_traffic_config c;  // a 1, b 2, s0 1, T 1.5, delta 4
    // Free road far ahead: a (1 - (v / v0)^4).
    EXPECT_NEAR(hype::nuplan_idm_accel(c.idm(), 5.0, 10.0, 1e12, 0.0), 1.0 - 0.0625, 1e-12);
    // Same speed as the leader 20 m ahead: s* = 1 + 15 = 16.
    EXPECT_NEAR(hype::nuplan_idm_accel(c.idm(), 10.0, 10.0, 20.0, 10.0), -0.64, 1e-12);
    // A faster leader makes s* negative (not floored, unlike hype::idm_accel): s* = 8.5 - 50 / (2 sqrt 2).
    const double s_star = 8.5 - 50.0 / (2.0 * std::sqrt(2.0));
    EXPECT_NEAR(hype::nuplan_idm_accel(c.idm(), 5.0, 10.0, 10.0, 15.0), 1.0 - 0.0625 - (s_star / 10.0) * (s_star / 10.0), 1e-12);
    // The gap is floored at s0: standing 0.5 m behind a standing leader, s* = s0 = the floored gap.
    EXPECT_NEAR(hype::nuplan_idm_accel(c.idm(), 0.0, 10.0, 0.5, 0.0), 0.0, 1e-12);
    // Clipped to [-decel_max, accel_max].
    EXPECT_EQ(hype::nuplan_idm_accel(c.idm(), 10.0, 10.0, 2.0, 0.0), -2.0);
    idm_traffic_config fast = c;
    fast.accel_max = 3.0;
    EXPECT_EQ(hype::nuplan_idm_accel(fast.idm(), 0.0, 10.0, 1e12, 0.0), 3.0);
}

TEST(RectDistance, ZeroWhenTouchingElseTheGapBetweenCornersAndEdges) {
    using hype::oriented_box;
    const oriented_box a = oriented_box::of({0.0, 0.0, 0.0}, 2.0, 1.0);
    EXPECT_NEAR(hype::box_distance(a, oriented_box::of({5.0, 0.0, 0.0}, 2.0, 1.0)), 3.0, 1e-12);
    EXPECT_NEAR(hype::box_distance(a, oriented_box::of({0.0, 4.0, 0.0}, 2.0, 1.0)), 3.0, 1e-12);
    EXPECT_EQ(hype::box_distance(a, oriented_box::of({1.5, 0.2, 0.3}, 2.0, 1.0)), 0.0);
    EXPECT_TRUE(hype::boxes_intersect(a, oriented_box::of({1.5, 0.2, 0.3}, 2.0, 1.0)));
    // A unit square turned 45 degrees, centered at x = 3: its corner towards a is at x = 3 - sqrt(1/2),
    // a's edge at x = 1.
    const oriented_box d = oriented_box::of({3.0, 0.0, std::numbers::pi / 4}, 1.0, 1.0);
    EXPECT_NEAR(hype::box_distance(a, d), 3.0 - std::sqrt(0.5) - 1.0, 1e-12);
    EXPECT_NEAR(hype::box_distance(d, a), 3.0 - std::sqrt(0.5) - 1.0, 1e-12);
    // Bounds that overlap while the rectangles do not: the separating axis decides.
    // A thin strip along x + y = 1.7 from (1.7, 0) to (0, 1.7), 0.1 wide, passes a's corner (1, 0.5).
    const oriented_box e = oriented_box::of({0.85, 0.85, -std::numbers::pi / 4}, 1.7 * std::sqrt(2.0), 0.1);
    EXPECT_TRUE(hype::aabbs_overlap(a.box, e.box));
    EXPECT_FALSE(hype::aabbs_overlap(a.box, hype::aabb{}));
    EXPECT_FALSE(hype::boxes_intersect(a, e));
    EXPECT_NEAR(hype::box_distance(a, e), 0.2 / std::sqrt(2.0) - 0.05, 1e-12);
}

TEST(IdmTraffic, ConfigIsValidated) {
    idm_traffic_config c;
    c.min_gap = 0.0;
    EXPECT_THROW(idm_traffic{c}, hype::invalid_argument);
    c = {};
    c.max_heading_error = 4.0;
    EXPECT_THROW(idm_traffic{c}, hype::invalid_argument);
    c = {};
    c.radius = std::nan("");
    EXPECT_THROW(idm_traffic{c}, hype::invalid_argument);
    // Bad input to reset and step.
    hype::scene sc = one_lane();
    sc.agents.push_back(hype_test::constant_speed_agent(1, -300.0, 0.0, 0.0));
    sc.agents.push_back(hype_test::constant_speed_agent(2, 0.0, 0.0, 10.0));
    idm_traffic t;
    EXPECT_THROW(t.reset(sc, 5, 0, far_ego()), hype::invalid_argument);
    traffic_ego nan_ego = far_ego();
    nan_ego.center.x = std::nan("");
    EXPECT_THROW(t.reset(sc, 0, 0, nan_ego), hype::invalid_argument);
    t.reset(sc, 0, 0, far_ego());
    EXPECT_THROW(t.step(sc, 0, nan_ego), hype::invalid_argument);
    // Each field of the ego's box alone: zero, negative, NaN and infinite length or width.
    for (const double bad_size : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
        traffic_ego e = far_ego();
        e.length = bad_size;
        EXPECT_THROW(t.step(sc, 0, e), hype::invalid_argument) << "length " << bad_size;
        e = far_ego();
        e.width = bad_size;
        EXPECT_THROW(t.step(sc, 0, e), hype::invalid_argument) << "width " << bad_size;
    }
    hype::scene other = sc;
    other.agents.pop_back();
    EXPECT_THROW(t.step(other, 0, far_ego()), hype::invalid_argument);
    hype::scene bad = sc;
    bad.agents[1].track[0].speed = std::nan("");
    EXPECT_THROW(t.reset(bad, 0, 0, far_ego()), hype::invalid_argument);
}

TEST(IdmTraffic, SnapsToTheLaneAndDrivesTheFreeRoadTowardsTheSpeedLimitWithThePathEndAsAStoppedLeader) {
    hype::scene sc = one_lane();
    sc.agents.push_back(hype_test::constant_speed_agent(7, 0.0, 0.4, 10.0));
    sc.agents.back().track[0].heading = 0.1;
    idm_traffic t(nuplan_ends());
    t.reset(sc, 0, 0, far_ego(-1000.0));  // the ego index 0 is the agent itself: nothing is taken
    EXPECT_TRUE(t.agents().empty());
    sc.agents.insert(sc.agents.begin(), hype_test::constant_speed_agent(1, -300.0, 0.0, 0.0));  // an ego off the map
    t.reset(sc, 0, 0, far_ego());
    ASSERT_EQ(t.agents().size(), 1u);
    // Snapped: onto the centerline, its heading; its track ends at the start with that state.
    const hype::agent& a = sc.agents[1];
    ASSERT_EQ(a.track.size(), 1u);
    EXPECT_NEAR(a.track[0].y, 0.0, 1e-12);
    EXPECT_NEAR(a.track[0].heading, 0.0, 1e-12);
    EXPECT_NEAR(t.agents()[0].progress, 100.0, 1e-12);
    // The path ends at x = 300: a stopped leader 300 - 0 - 2.25 m away. s* = 1 + 15 + 10 x 10 / (2 sqrt 2).
    t.step(sc, 0, far_ego());
    const double free_s_star = 16.0 + 100.0 / (2.0 * std::sqrt(2.0));
    const double accel = 1.0 - std::pow(10.0 / 15.0, 4) - std::pow(free_s_star / 297.75, 2);
    ASSERT_EQ(a.track.size(), 2u);
    EXPECT_EQ(a.track[1].step, 1);
    EXPECT_NEAR(a.track[1].x, 1.0, 1e-9);  // forward Euler: the old speed moves it
    EXPECT_NEAR(a.track[1].speed, 10.0 + 0.1 * accel, 1e-12);
    EXPECT_NEAR(a.track[1].accel, accel, 1e-9);
    // Without the speed limit the target is target_velocity.
    hype::scene sc2 = one_lane();
    sc2.agents.push_back(hype_test::constant_speed_agent(1, -300.0, 0.0, 0.0));
    sc2.agents.push_back(hype_test::constant_speed_agent(7, 0.0, 0.0, 10.0));
    idm_traffic_config c = nuplan_ends();
    c.use_speed_limit = false;
    idm_traffic u(c);
    u.reset(sc2, 0, 0, far_ego());
    u.step(sc2, 0, far_ego());
    EXPECT_NEAR(sc2.agents[1].track[1].speed, 10.0 + 0.1 * (1.0 - 1.0 - std::pow(free_s_star / 297.75, 2)), 1e-12);
}

TEST(IdmTraffic, WithoutASpeedLimitTheTargetIsTheLoggedSpeedAtLeastTheDefault) {
    for (const bool from_log : {true, false})
        for (const double v : {12.0, 6.0}) {
            hype::scene sc = one_lane();
            sc.agents.push_back(hype_test::constant_speed_agent(1, -50.0, 0.0, 0.0));
            sc.agents.push_back(hype_test::constant_speed_agent(2, 0.0, 0.0, v));
            idm_traffic_config c;  // open map ends: the free road has no leader
            c.use_speed_limit = false;
            c.target_from_log = from_log;
            idm_traffic t(c);
            t.reset(sc, 0, 0, far_ego());
            t.step(sc, 0, far_ego());
            const double target = from_log ? std::max(10.0, v) : 10.0;
            EXPECT_NEAR(sc.agents[1].track[1].accel, std::clamp(1.0 - std::pow(v / target, 4), -2.0, 1.0), 1e-9) << from_log << " " << v;
        }
}

TEST(IdmTraffic, FollowsTheLeaderMeasuringBetweenProjectedFootprints) {
    hype::scene sc = one_lane();
    sc.agents.push_back(hype_test::constant_speed_agent(1, -300.0, 0.0, 0.0));  // the ego's logged vehicle
    sc.agents.push_back(hype_test::constant_speed_agent(2, 0.0, 0.0, 10.0));    // follower
    sc.agents.push_back(hype_test::constant_speed_agent(3, 40.0, 0.0, 10.0));   // leader
    idm_traffic t(nuplan_ends());
    t.reset(sc, 0, 0, far_ego());
    ASSERT_EQ(t.agents().size(), 2u);
    t.step(sc, 0, far_ego());
    // The follower's footprint reaches 2.25 + 10 x 1.5 = 17.25 m ahead of its center, the leader's starts
    // 2.25 m behind its center: the gap is 40 - 2.25 - 17.25 = 20.5 m, the leader as fast: s* = 16.
    const double follower = 1.0 - std::pow(10.0 / 15.0, 4) - std::pow(16.0 / 20.5, 2);
    EXPECT_NEAR(sc.agents[1].track[1].accel, follower, 1e-9);
    // The leader has the free road (the path's end 300 - 40 - 2.25 m away).
    const double leader = 1.0 - std::pow(10.0 / 15.0, 4) - std::pow((16.0 + 100.0 / (2.0 * std::sqrt(2.0))) / 257.75, 2);
    EXPECT_NEAR(sc.agents[2].track[1].accel, leader, 1e-9);
}

TEST(IdmTraffic, TheEgoLeadsWithItsSpeedProjectedOnTheAgentsHeading) {
    for (const double heading : {0.0, std::numbers::pi}) {
        hype::scene sc = one_lane();
        sc.agents.push_back(hype_test::constant_speed_agent(1, 80.0, 0.0, 5.0));
        sc.agents.push_back(hype_test::constant_speed_agent(2, 0.0, 0.0, 10.0));
        idm_traffic t;
        const traffic_ego ego{{80.0, 0.0, heading}, 4.5, 1.8, 5.0};
        t.reset(sc, 0, 0, ego);
        t.step(sc, 0, ego);
        // Gap 80 - 2.25 - 17.25 = 60.5 m; the ego at +-5 m/s along the agent's heading.
        const double lead = 5.0 * std::cos(heading);
        const double s_star = 1.0 + 15.0 + 10.0 * (10.0 - lead) / (2.0 * std::sqrt(2.0));
        EXPECT_NEAR(sc.agents[1].track[1].accel, 1.0 - std::pow(10.0 / 15.0, 4) - std::pow(s_star / 60.5, 2), 1e-9) << heading;
    }
}

TEST(IdmTraffic, VehiclesArrivingLaterReplayAndLeadWithTheirLoggedSpeed) {
    for (const bool logged_speed : {true, false}) {
        hype::scene sc = one_lane();
        sc.agents.push_back(hype_test::constant_speed_agent(1, -300.0, 0.0, 0.0));
        sc.agents.push_back(hype_test::constant_speed_agent(2, 0.0, 0.0, 10.0));
        hype::agent late = hype_test::constant_speed_agent(3, 50.0, 0.0, 8.0);
        late.track.erase(late.track.begin());  // from step 1: not there at the start
        sc.agents.push_back(late);
        idm_traffic_config c;
        c.replayed_leader_speed = logged_speed;
        idm_traffic t(c);
        t.reset(sc, 0, 0, far_ego());
        ASSERT_EQ(t.agents().size(), 1u);
        EXPECT_EQ(sc.agents[2].track.size(), late.track.size());  // untouched
        t.step(sc, 0, far_ego());  // at step 0 the late one is not there: the free road
        t.step(sc, 1, far_ego());
        // At step 1 the agent is at x = 1 + ... with speed v1; the late car's box starts at 50.8 - 2.25.
        const hype::agent_state& s1 = sc.agents[1].track[1];
        const double gap = (50.8 - 2.25) - (s1.x + 2.25 + s1.speed * 1.5);
        const double lead = logged_speed ? 8.0 : 0.0;
        const double s_star = 1.0 + s1.speed * 1.5 + s1.speed * (s1.speed - lead) / (2.0 * std::sqrt(2.0));
        const double expected = std::clamp(1.0 - std::pow(s1.speed / 15.0, 4) - std::pow(s_star / gap, 2), -2.0, 1.0);
        EXPECT_NEAR(sc.agents[1].track[2].accel, expected, 1e-9) << logged_speed;
    }
}

TEST(IdmTraffic, OnlyWhatIsInTheCorridorLeadsNotWhatIsInItsBoundingBox) {
    // A lane along the diagonal y = x: the corridor ahead of the agent is a thin diagonal strip whose
    // bounding box is a large square. The ego in that square but 21 m off the strip is no leader (the
    // agent's acceleration is the free road's); on the strip ahead it is one.
    hype::scene sc;
    sc.id = "diagonal";
    hype::lane l;
    l.id = 1;
    const double r = std::sqrt(0.5);
    for (double s = -100.0; s <= 300.0; s += 25.0) {
        l.left.push_back({s * r - 1.75 * r, s * r + 1.75 * r});
        l.right.push_back({s * r + 1.75 * r, s * r - 1.75 * r});
    }
    l.speed_limit = 15.0;
    sc.map.add(l);
    sc.map.build_index();
    hype::agent logged_ego = hype_test::constant_speed_agent(1, -200.0, -200.0, 0.0);
    sc.agents.push_back(logged_ego);
    hype::agent a;
    a.id = 2;
    a.cls = hype::agent_class::car;
    a.length = 4.5;
    a.width = 1.8;
    for (int k = 0; k < 60; ++k) a.track.push_back({k, 10.0 * 0.1 * k * r, 10.0 * 0.1 * k * r, std::numbers::pi / 4, 10.0, 0.0, true});
    sc.agents.push_back(a);
    auto accel_with_ego_at = [&](double x, double y) {
        hype::scene run = sc;
        idm_traffic t;
        const traffic_ego ego{{x, y, 0.0}, 4.5, 1.8, 0.0};
        t.reset(run, 0, 0, ego);
        t.step(run, 0, ego);
        return run.agents[1].track[1].accel;
    };
    const double free_road = accel_with_ego_at(-20.0, 10.0);  // behind the agent, off the strip: the free road
    EXPECT_EQ(accel_with_ego_at(40.0, 10.0), free_road);  // inside the corridor's box, off the strip
    EXPECT_LT(accel_with_ego_at(30.0, 30.0), free_road - 0.1);  // on the strip ahead: a stopped leader
}

TEST(IdmTraffic, OffLaneOrOverlappingVehiclesReplayAndFarAgentsLeave) {
    hype::scene sc = one_lane();
    sc.agents.push_back(hype_test::constant_speed_agent(1, 0.0, 0.0, 10.0));     // the ego's vehicle
    sc.agents.push_back(hype_test::constant_speed_agent(2, 20.0, 9.0, 10.0));    // off the lane
    sc.agents.push_back(hype_test::constant_speed_agent(3, 1.0, 0.5, 10.0));     // overlaps the ego
    sc.agents.push_back(hype_test::constant_speed_agent(4, 150.0, 0.0, 10.0));   // beyond 100 m
    sc.agents.push_back(hype_test::constant_speed_agent(5, 40.0, 0.0, 10.0));    // an IDM agent
    sc.agents.push_back(hype_test::constant_speed_agent(6, 42.0, 0.3, 10.0));    // overlaps agent 5 once snapped
    const traffic_ego ego{{0.0, 0.0, 0.0}, 4.5, 1.8, 10.0};
    idm_traffic t;
    t.reset(sc, 0, 0, ego);
    EXPECT_EQ(t.unsnapped(), 3u);
    ASSERT_EQ(t.agents().size(), 2u);
    EXPECT_EQ(t.agents()[0].id, 4);
    EXPECT_EQ(t.agents()[1].id, 5);
    for (std::size_t i : {1u, 2u, 5u}) EXPECT_EQ(sc.agents[i].track.size(), 60u) << i;  // they replay
    t.step(sc, 0, ego);
    EXPECT_EQ(sc.agents[3].track.size(), 1u);  // left for good: no state after the start
    EXPECT_FALSE(t.agents()[0].active);
    EXPECT_EQ(sc.agents[4].track.size(), 2u);
    // nuPlan drops the vehicles it cannot snap.
    hype::scene sd = one_lane();
    sd.agents.push_back(hype_test::constant_speed_agent(1, 0.0, 0.0, 10.0));
    sd.agents.push_back(hype_test::constant_speed_agent(2, 20.0, 9.0, 10.0));
    idm_traffic_config c;
    c.replay_unsnapped = false;
    idm_traffic d(c);
    d.reset(sd, 0, 0, ego);
    EXPECT_EQ(sd.agents[1].track.size(), 1u);
}

TEST(IdmTraffic, AtTheMapsEdgeThePathEndIsNoLeaderAndAgentsPassingItLeave) {
    for (const bool open : {true, false}) {
        hype::scene sc = one_lane();
        sc.agents.push_back(hype_test::constant_speed_agent(1, 200.0, 0.0, 0.0));
        sc.agents.push_back(hype_test::constant_speed_agent(2, 290.0, 0.0, 10.0));  // 10 m before the end
        idm_traffic_config c;
        c.open_map_ends = open;
        idm_traffic t(c);
        const traffic_ego ego{{200.0, 0.0, 0.0}, 4.5, 1.8, 0.0};
        t.reset(sc, 0, 0, ego);
        for (int k = 0; k < 12; ++k) t.step(sc, k, ego);
        const hype::agent& a = sc.agents[1];
        if (open) {
            // The free road without a leader: a (1 - (v / v0)^4); past x = 300 it is gone.
            EXPECT_NEAR(a.track[1].accel, 1.0 - std::pow(10.0 / 15.0, 4), 1e-9);
            EXPECT_FALSE(t.agents()[0].active);
            EXPECT_LT(a.track.size(), 12u);
            EXPECT_LE(a.track.back().x, 300.0);
        } else {
            // nuPlan: brakes for the end and stays, clamped to it.
            EXPECT_LT(a.track[1].accel, -1.0);
            EXPECT_TRUE(t.agents()[0].active);
            EXPECT_EQ(a.track.size(), 13u);
        }
    }
}

TEST(IdmTraffic, ExtendsThePathWithTheStraightestSuccessor) {
    hype::scene sc;
    auto add = [&](std::int64_t id, std::vector<hype::vec2> center, std::vector<std::int64_t> succ) {
        hype::lane l;
        l.id = id;
        for (std::size_t i = 0; i < center.size(); ++i) {
            const hype::vec2 d = i + 1 < center.size() ? center[i + 1] - center[i] : center[i] - center[i - 1];
            const hype::vec2 n = hype::vec2{-d.y(), d.x()}.normalized() * 1.75;
            l.left.push_back(center[i] + n);
            l.right.push_back(center[i] - n);
        }
        l.successors = std::move(succ);
        sc.map.add(l);
    };
    add(1, {{0.0, 0.0}, {30.0, 0.0}}, {3, 2});
    add(2, {{30.0, 0.0}, {45.0, 0.0}, {60.0, 0.0}}, {});                 // straight on
    add(3, {{30.0, 0.0}, {40.0, 2.0}, {48.0, 8.0}}, {});                 // bends left
    sc.map.build_index();
    sc.agents.push_back(hype_test::constant_speed_agent(1, -300.0, 0.0, 0.0));
    sc.agents.push_back(hype_test::constant_speed_agent(2, 10.0, 0.0, 5.0));
    idm_traffic t;
    t.reset(sc, 0, 0, far_ego());
    ASSERT_EQ(t.agents().size(), 1u);
    t.step(sc, 0, far_ego());
    // 20 m left of lane 1 < 20 + 10 x 1.5: lane 2 (the straight one) is appended; then 50 m left is enough.
    ASSERT_EQ(t.agents()[0].lanes.size(), 2u);
    EXPECT_EQ(sc.map[t.agents()[0].lanes[1]].id, 2);
}

#if HYPE_TRAFFIC_TEST_IO
const hype::scene& traffic_lankershim() {
    static const hype::scene sc = hype::io::read_commonroad(std::string(HYPE_TEST_DATA_DIR) + "/commonroad/USA_Lanker-1_1_T-1.xml");
    return sc;
}

TEST(ReactiveSimulation, IdmAgentsRespectTheirLimitsAndTheRunIsDeterministic) {
    const hype::scene& sc = traffic_lankershim();
    hype::sim::simulation_config cfg;
    cfg.rule.history_steps = 10;
    cfg.rule.min_steps = 20;
    cfg.rule.max_steps = 30;
    hype::sim::simulator sim(cfg);
    const auto eps = hype::sim::find_episodes(sc, cfg.rule);
    ASSERT_FALSE(eps.empty());
    hype::sim::log_replay_method replay;
    std::size_t moved_off_log = 0;
    for (const auto& ep : eps) {
        const auto r = sim.run(sc, ep, replay, hype::sim::traffic_mode::reactive);
        ASSERT_FALSE(r.failed) << r.error;
        EXPECT_EQ(r.mode, hype::sim::traffic_mode::reactive);
        const auto n = sim.run(sc, ep, replay, hype::sim::traffic_mode::non_reactive);
        const auto again = sim.run(sc, ep, replay, hype::sim::traffic_mode::reactive);
        ASSERT_EQ(r.history.traffic.size(), again.history.traffic.size());
        EXPECT_EQ(r.report.score, again.report.score);
        // Every road user of the log at the start is in the first frame (snapped or replayed).
        EXPECT_EQ(r.history.traffic.front().size(), n.history.traffic.front().size());
        for (std::size_t k = 1; k < r.history.traffic.size(); ++k) {
            ASSERT_EQ(r.history.traffic[k].size(), again.history.traffic[k].size());
            for (std::size_t j = 0; j < r.history.traffic[k].size(); ++j) {
                const auto& a = r.history.traffic[k][j];
                EXPECT_EQ(a.pose, again.history.traffic[k][j].pose);
                EXPECT_GE(a.speed, 0.0);
            }
        }
        // Someone drove differently from its log.
        const auto& last_r = r.history.traffic.back();
        for (const auto& a : last_r)
            for (const auto& b : n.history.traffic.back())
                if (a.id == b.id && std::hypot(a.pose.x - b.pose.x, a.pose.y - b.pose.y) > 0.5) ++moved_off_log;
    }
    EXPECT_GT(moved_off_log, 0u);
}
#else
TEST(ReactiveSimulation, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
