// The open-loop metrics on hand-made cases with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <hype/eval/metrics.hpp>

#include "../support/scenes.hpp"

namespace {

using hype::pose2;

// A straight two-lane road along +x (y in [-1.75, 5.25]), and cars of 4 m x 2 m.
hype::scene road() { return hype_test::straight_road(2); }

hype::agent mover(std::int64_t id, double x0, double y0, double v, int steps = 60) {
    return hype_test::constant_speed_agent(id, x0, y0, v, steps, 4.0, 2.0);
}

// Plan: from the ego's current position along +x at speed v, with lateral profile y(t).
std::vector<pose2> straight_plan(const hype::planning_case& c, double v, double y = 0.0, double y_from = 1e9) {
    std::vector<pose2> p;
    const auto& e = c.current();
    for (int t = 0; t <= 30; ++t) p.push_back({e.x + v * 0.1 * t, t * 0.1 >= y_from ? y : e.y, 0.0});
    return p;
}

TEST(Metrics, BoxIntersectionKnownCases) {
    EXPECT_TRUE(hype::boxes_intersect({0, 0, 0}, 4, 2, {3.9, 0, 0}, 4, 2));
    EXPECT_FALSE(hype::boxes_intersect({0, 0, 0}, 4, 2, {4.1, 0, 0}, 4, 2));
    EXPECT_TRUE(hype::boxes_intersect({0, 0, 0}, 4, 2, {0, 1.99, 0}, 4, 2));
    EXPECT_FALSE(hype::boxes_intersect({0, 0, 0}, 4, 2, {0, 2.01, 0}, 4, 2));
    // A box turned by 45 degrees reaches sqrt(2) from its center along x.
    EXPECT_TRUE(hype::boxes_intersect({0, 0, std::numbers::pi / 4}, 2, 2, {2.4, 0, 0}, 2, 2));
    EXPECT_FALSE(hype::boxes_intersect({0, 0, std::numbers::pi / 4}, 2, 2, {2.45, 0, 0}, 2, 2));
}

TEST(Metrics, CollisionWithALoggedAgentIsFoundAtTheRightStep) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));  // the ego, logged at 10 m/s
    sc.agents.push_back(mover(2, 60.0, 0.0, 0.0));  // a stopped car 60 m ahead (at step 10: 50 m ahead)
    const auto c = hype::make_case(sc, 0, 10);
    // The log drives on at 10 m/s and would reach it at t = 4.6 s, beyond the horizon. A plan at 20 m/s
    // touches it when 20 t >= 50 - 4 (half lengths 2 + 2), i.e. from t = 2.3 s.
    const auto fast = hype::evaluate_open_loop(c, straight_plan(c, 20.0));
    EXPECT_TRUE(fast.collision);
    EXPECT_EQ(fast.first_collision_step, 23);  // 20 * 2.3 = 46: the bumpers touch (closed boxes: a hit)
    EXPECT_EQ(fast.collided_with, 2);
    // Driving into a stopped car is the ego's fault (nuPlan's stopped_track), and the log never hits it.
    ASSERT_EQ(fast.collisions.size(), 1u);
    EXPECT_EQ(fast.collisions[0].type, hype::collision_type::stopped_track);
    EXPECT_FALSE(fast.collisions[0].in_recording);
    EXPECT_TRUE(fast.at_fault_collision);
    EXPECT_EQ(fast.first_at_fault_step, 23);
    const auto logged = hype::evaluate_open_loop(c, straight_plan(c, 10.0));
    EXPECT_FALSE(logged.collision);
    EXPECT_EQ(logged.first_collision_step, -1);
    // Passing beside it in the other lane is no collision.
    EXPECT_FALSE(hype::evaluate_open_loop(c, straight_plan(c, 20.0, 3.5, 0.1)).collision);
}

// A car coming the other way at 80 m/s (heading pi), whose box meets the plan's at one step only: the
// boxes (4 m long) touch while their centers are within 4 m, and they close 9 m (plan 10 m/s) or 8 m
// (plan standing) per step.
hype::agent oncoming(std::int64_t id, double x0, double v) {
    hype::agent a = hype_test::constant_speed_agent(id, x0, 0.0, 0.0, 60, 4.0, 2.0);
    for (auto& s : a.track) {
        s.x = x0 - v * 0.1 * s.step;
        s.heading = std::numbers::pi;
        s.speed = v;
    }
    return a;
}

TEST(Metrics, AMovingAgentIsHitAtTheOneStepItsBoxMeetsThePlan) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));  // the ego, at x = 10 at step 10
    sc.agents.push_back(oncoming(2, 243.0, 80.0));   // at future step k: x = 163 - 8 k
    const auto c = hype::make_case(sc, 0, 10);
    // Plan at 10 m/s: the centers are 153 - 9 k apart, within 4 m at k = 17 only (16: 9 m, 18: -9 m).
    const auto m = hype::evaluate_open_loop(c, straight_plan(c, 10.0));
    ASSERT_TRUE(m.collision);
    EXPECT_EQ(m.first_collision_step, 17);
    EXPECT_EQ(m.collided_with, 2);
    ASSERT_EQ(m.collisions.size(), 1u);
    EXPECT_EQ(m.collisions[0].step, 17);
    EXPECT_TRUE(m.collisions[0].in_recording);  // the log drives the same plan
    // Standing at x = 10: 153 - 8 k apart, within 4 m at k = 19 only (18: 9 m, 20: -7 m). The ego stands:
    // not its fault, and the logged ego (then at x = 29) is 18 m from the car: not in the recording.
    const auto s = hype::evaluate_open_loop(c, straight_plan(c, 0.0));
    ASSERT_TRUE(s.collision);
    EXPECT_EQ(s.first_collision_step, 19);
    ASSERT_EQ(s.collisions.size(), 1u);
    EXPECT_EQ(s.collisions[0].type, hype::collision_type::stopped_ego);
    EXPECT_FALSE(s.collisions[0].in_recording);
    EXPECT_FALSE(s.at_fault_collision);
}

TEST(Metrics, AgentsAbsentAtAStepCannotBeHit) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    sc.agents.push_back(mover(2, 30.0, 0.0, 0.0, 12));  // present only until step 11
    const auto c = hype::make_case(sc, 0, 10);
    const auto m = hype::evaluate_open_loop(c, straight_plan(c, 15.0));
    EXPECT_FALSE(m.collision);
}

TEST(Metrics, OffRoadIsTheShareOfPointsOutsideTheLanes) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    const auto c = hype::make_case(sc, 0, 10);
    // From t = 2.1 s on the plan is at y = 10 (off the road): steps 21..30, 10 of 30 points.
    const auto m = hype::evaluate_open_loop(c, straight_plan(c, 10.0, 10.0, 2.05));
    EXPECT_NEAR(m.off_road, 10.0 / 30.0, 1e-12);
    EXPECT_EQ(hype::evaluate_open_loop(c, straight_plan(c, 10.0)).off_road, 0.0);
}

TEST(Metrics, ProgressRatioAlongTheCenterlinesIsCappedAtOne) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    const auto c = hype::make_case(sc, 0, 10);
    EXPECT_NEAR(hype::evaluate_open_loop(c, straight_plan(c, 5.0)).progress, 0.5, 1e-9);
    EXPECT_NEAR(hype::evaluate_open_loop(c, straight_plan(c, 10.0)).progress, 1.0, 1e-9);
    EXPECT_NEAR(hype::evaluate_open_loop(c, straight_plan(c, 15.0)).progress, 1.0, 1e-12);
    const auto m = hype::evaluate_open_loop(c, straight_plan(c, 15.0));
    EXPECT_NEAR(m.planned_progress, 45.0, 1e-9);
    EXPECT_NEAR(m.logged_progress, 30.0, 1e-9);
    // A lane change adds no progress by itself: the lateral move is across the lanes.
    const auto lc = hype::evaluate_open_loop(c, straight_plan(c, 10.0, 3.5, 1.0));
    EXPECT_NEAR(lc.planned_progress, 30.0, 1e-9);
    EXPECT_NEAR(lc.fde, 3.5, 1e-9);
    EXPECT_NEAR(lc.ade, 3.5 * 21.0 / 30.0, 1e-9);  // steps 10..30 are 3.5 m off
    // A standing logged ego: ratio 1.
    hype::scene st = road();
    st.agents.push_back(mover(1, 0.0, 0.0, 0.0));
    const auto cs = hype::make_case(st, 0, 10);
    EXPECT_EQ(hype::evaluate_open_loop(cs, straight_plan(cs, 0.0)).progress, 1.0);
}

TEST(Metrics, RejectsShortOrNanPlans) {
    hype::scene sc = road();
    sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
    const auto c = hype::make_case(sc, 0, 10);
    auto p = straight_plan(c, 10.0);
    p.pop_back();
    EXPECT_THROW((void)hype::evaluate_open_loop(c, p), hype::invalid_argument);
    p = straight_plan(c, 10.0);
    p[5].y = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW((void)hype::evaluate_open_loop(c, p), hype::invalid_argument);
}

TEST(Metrics, SummaryAverages) {
    hype::metric_summary s;
    hype::open_loop_metrics a, b;
    a.collision = true;
    a.off_road = 0.2;
    a.progress = 0.5;
    b.progress = 1.0;
    s.add(a);
    s.add(b);
    EXPECT_EQ(s.cases, 2u);
    EXPECT_DOUBLE_EQ(s.collision_rate(), 0.5);
    EXPECT_DOUBLE_EQ(s.mean_off_road(), 0.1);
    EXPECT_DOUBLE_EQ(s.mean_progress(), 0.75);
}

// ---- Collision classes (nuPlan's no_ego_at_fault_collisions) with hand-made boxes.

TEST(CollisionClasses, ClassifyKnownGeometries) {
    using hype::collision_type;
    const pose2 ego{0.0, 0.0, 0.0};
    // Stopped ego first, whatever the geometry.
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 0.0, {3.9, 0, 0}, 4, 2, 10.0), collision_type::stopped_ego);
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 0.05, {3.9, 0, 0}, 4, 2, 10.0), collision_type::stopped_ego);
    // Then a stopped track.
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 5.0, {3.9, 0, 0}, 4, 2, 0.0), collision_type::stopped_track);
    // An agent whose center is behind (seen from the rear axle, 0.28 x 4 = 1.12 m behind the center).
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 5.0, {-3.9, 0, 0}, 4, 2, 8.0), collision_type::active_rear);
    // Straight ahead: the front edge (x = 2, y in [-1, 1]) meets the box.
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 5.0, {3.9, 0, 0}, 4, 2, 3.0), collision_type::active_front);
    // Alongside: overlaps the side, not the front edge.
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 5.0, {-0.5, 1.9, 0}, 4, 2, 5.0), collision_type::active_lateral);
    // Beside and slightly behind, but not more than 150 degrees off the heading: lateral, not rear.
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 5.0, {-1.5, 1.9, 0}, 4, 2, 5.0), collision_type::active_lateral);
    // The front edge touches a box at its corner: front.
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 5.0, {3.0, 1.9, 0}, 2, 2, 5.0), collision_type::active_front);
    // The rear-angle threshold: an agent at 160 degrees is behind, at 140 degrees it is not.
    const double r = 6.0;
    const double d160 = 160.0 * std::numbers::pi / 180.0, d140 = 140.0 * std::numbers::pi / 180.0;
    const pose2 at160{-1.12 + r * std::cos(d160), r * std::sin(d160), 0.0}, at140{-1.12 + r * std::cos(d140), r * std::sin(d140), 0.0};
    EXPECT_EQ(hype::classify_collision(ego, 4, 2, 5.0, at160, 4, 2, 5.0), collision_type::active_rear);
    EXPECT_NE(hype::classify_collision(ego, 4, 2, 5.0, at140, 4, 2, 5.0), collision_type::active_rear);
}

TEST(CollisionClasses, SegmentMeetsBox) {
    EXPECT_TRUE(hype::segment_meets_box({-5, 0}, {5, 0}, {0, 0, 0}, 2, 2));          // crosses
    EXPECT_TRUE(hype::segment_meets_box({0, 0}, {0.1, 0}, {0, 0, 0}, 2, 2));        // inside
    EXPECT_FALSE(hype::segment_meets_box({-5, 1.5}, {5, 1.5}, {0, 0, 0}, 2, 2));    // passes above
    EXPECT_FALSE(hype::segment_meets_box({-5, 1.05}, {5, 1.05}, {0, 0, 0}, 2, 2));  // 5 cm above: a segment has no width
    EXPECT_TRUE(hype::segment_meets_box({-5, 1.0}, {5, 1.0}, {0, 0, 0}, 2, 2));     // touches the edge
    EXPECT_FALSE(hype::segment_meets_box({2, 2}, {3, -3}, {0, 0, 0}, 2, 2));        // beside
    EXPECT_TRUE(hype::segment_meets_box({1.2, 0}, {1.6, 0}, {0, 0, std::numbers::pi / 4}, 2, 2));  // a diamond reaches 1.414
    EXPECT_FALSE(hype::segment_meets_box({1.5, 0}, {1.6, 0}, {0, 0, std::numbers::pi / 4}, 2, 2));
}

TEST(CollisionClasses, LanesConnectedOrNot) {
    const hype::scene sc = road();  // lanes 1 (y in [-1.75, 1.75]) and 2 (y in [1.75, 5.25]), neighbours
    EXPECT_TRUE(hype::ego_within_connected_lanes(sc.map, {0, 0, 0}, 4, 2));
    EXPECT_FALSE(hype::ego_within_connected_lanes(sc.map, {0, 1.75, 0}, 4, 2));   // straddles the marking
    EXPECT_FALSE(hype::ego_within_connected_lanes(sc.map, {0, -1.5, 0}, 4, 2));   // a corner off the road
    // Two lanes in a row (successor) count as one.
    hype::scene chain;
    for (int k = 0; k < 2; ++k) {
        hype::lane l;
        l.id = k + 1;
        for (double x = 50.0 * k; x <= 50.0 * (k + 1) + 1e-9; x += 25.0) {
            l.left.push_back({x, 1.75});
            l.right.push_back({x, -1.75});
        }
        if (k == 0) l.successors = {2};
        if (k == 1) l.predecessors = {1};
        chain.map.add(l);
    }
    chain.map.build_index();
    EXPECT_TRUE(hype::ego_within_connected_lanes(chain.map, {50.0, 0, 0}, 4, 2));
}

TEST(CollisionClasses, EvaluateChargesOnlyAtFaultCollisionsThatTheRecordingHasNot) {
    // Rear: the ego brakes to a stop, the follower (logged at 10 m/s) drives into it: not at fault.
    {
        hype::scene sc = road();
        sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
        sc.agents.push_back(mover(2, -8.0, 0.0, 10.0));  // 8 m behind, same speed
        const auto c = hype::make_case(sc, 0, 10);
        std::vector<pose2> p;
        for (int t = 0; t <= 30; ++t) p.push_back({c.current().x + 3.0 * 0.1 * t, 0.0, 0.0});  // 3 m/s
        const auto m = hype::evaluate_open_loop(c, p);
        ASSERT_TRUE(m.collision);
        ASSERT_EQ(m.collisions.size(), 1u);
        EXPECT_EQ(m.collisions[0].type, hype::collision_type::active_rear);
        EXPECT_FALSE(m.collisions[0].at_fault);
        EXPECT_FALSE(m.at_fault_collision);
        EXPECT_EQ(m.first_at_fault_step, -1);
    }
    // Front into a slower car: at fault, at the first step of contact, counted once per agent.
    {
        hype::scene sc = road();
        sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
        sc.agents.push_back(mover(2, 60.0, 0.0, 2.0));
        const auto c = hype::make_case(sc, 0, 10);
        const auto m = hype::evaluate_open_loop(c, straight_plan(c, 20.0));
        ASSERT_EQ(m.collisions.size(), 1u);
        EXPECT_EQ(m.collisions[0].type, hype::collision_type::active_front);
        EXPECT_TRUE(m.at_fault_collision);
        EXPECT_EQ(m.first_at_fault_step, m.first_collision_step);
        EXPECT_FALSE(m.recorded_collision);
    }
    // Lateral in the own lane (a car cutting in from the side): not at fault; the same contact while the
    // ego straddles two lanes: at fault.
    {
        hype::scene sc = road();
        sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
        hype::agent cutter = mover(2, -0.5, 3.5, 10.0);  // alongside, its center 0.5 m behind the ego's
        for (auto& s : cutter.track) s.y = 3.5 - std::min(2.0, 0.1 * std::max(0, s.step - 10));
        sc.agents.push_back(cutter);
        const auto c = hype::make_case(sc, 0, 10);
        const auto in_lane = hype::evaluate_open_loop(c, straight_plan(c, 10.0));
        ASSERT_EQ(in_lane.collisions.size(), 1u);
        EXPECT_EQ(in_lane.collisions[0].type, hype::collision_type::active_lateral);
        EXPECT_FALSE(in_lane.at_fault_collision);
        const auto changing = hype::evaluate_open_loop(c, straight_plan(c, 10.0, 1.0, 0.05));
        ASSERT_FALSE(changing.collisions.empty());
        EXPECT_EQ(changing.collisions[0].type, hype::collision_type::active_lateral);
        EXPECT_TRUE(changing.at_fault_collision);
    }
    // A stopped car ahead that the recording's ego also overlaps: in the recording, not charged.
    {
        hype::scene sc = road();
        sc.agents.push_back(mover(1, 0.0, 0.0, 10.0));
        hype::agent overlap = mover(3, 0.0, 0.0, 10.0);   // a box that overlaps the logged ego all the time
        overlap.track.erase(overlap.track.begin(), overlap.track.begin() + 15);
        for (auto& s : overlap.track) s.x += 3.0;
        sc.agents.push_back(overlap);
        const auto c = hype::make_case(sc, 0, 10);
        const auto m = hype::evaluate_open_loop(c, straight_plan(c, 10.0));
        ASSERT_EQ(m.collisions.size(), 1u);
        EXPECT_EQ(m.collisions[0].agent, 3);
        EXPECT_EQ(m.collisions[0].step, 5);  // present from step 15 = future step 5
        EXPECT_TRUE(m.collisions[0].at_fault);
        EXPECT_TRUE(m.collisions[0].in_recording);
        EXPECT_TRUE(m.recorded_collision);
        EXPECT_FALSE(m.at_fault_collision);
    }
}

TEST(CollisionClasses, SummaryCountsClassesAndRates) {
    hype::metric_summary s;
    hype::open_loop_metrics a, b;
    a.collision = a.at_fault_collision = true;
    a.collisions = {{3, 7, hype::collision_type::active_front, true, false}, {5, 8, hype::collision_type::active_rear, false, false}};
    b.collision = b.recorded_collision = true;
    b.collisions = {{2, 9, hype::collision_type::active_front, true, true}};
    s.add(a);
    s.add(b);
    s.add(hype::open_loop_metrics{});
    EXPECT_DOUBLE_EQ(s.collision_rate(), 2.0 / 3.0);
    EXPECT_DOUBLE_EQ(s.at_fault_rate(), 1.0 / 3.0);
    EXPECT_DOUBLE_EQ(s.recorded_rate(), 1.0 / 3.0);
    EXPECT_EQ(s.by_type[static_cast<std::size_t>(hype::collision_type::active_front)], 2u);
    EXPECT_EQ(s.by_type[static_cast<std::size_t>(hype::collision_type::active_rear)], 1u);
    EXPECT_EQ(s.by_type[static_cast<std::size_t>(hype::collision_type::active_lateral)], 0u);
}

}  // namespace

// nuPlan's at-fault rule and the TTC check's relevance (eval/collision.hpp), with their lazy lane
// situation: asked for only where the answer depends on it.
TEST(CollisionRules, AtFaultAndTtcRelevanceTruthTables) {
    using hype::collision_type;
    int asked = 0;
    const auto yes = [&] { ++asked; return true; };
    const auto no = [&] { ++asked; return false; };
    EXPECT_TRUE(hype::collision_at_fault(collision_type::active_front, no));
    EXPECT_TRUE(hype::collision_at_fault(collision_type::stopped_track, no));
    EXPECT_FALSE(hype::collision_at_fault(collision_type::active_rear, yes));
    EXPECT_FALSE(hype::collision_at_fault(collision_type::stopped_ego, yes));
    EXPECT_EQ(asked, 0);
    EXPECT_TRUE(hype::collision_at_fault(collision_type::active_lateral, yes));
    EXPECT_FALSE(hype::collision_at_fault(collision_type::active_lateral, no));
    EXPECT_EQ(asked, 2);
    const double ahead = 30.0 * std::numbers::pi / 180.0, behind = 150.0 * std::numbers::pi / 180.0;
    asked = 0;
    EXPECT_TRUE(hype::ttc_relevant(0.2, ahead, behind, no));
    EXPECT_FALSE(hype::ttc_relevant(2.8, ahead, behind, yes));  // behind
    EXPECT_EQ(asked, 0);
    EXPECT_TRUE(hype::ttc_relevant(1.0, ahead, behind, yes));   // beside, ego across lanes
    EXPECT_FALSE(hype::ttc_relevant(1.0, ahead, behind, no));   // beside, ego in its lane
    EXPECT_TRUE(hype::ttc_relevant(behind, ahead, behind, yes)); // the bound itself is not behind
    EXPECT_FALSE(hype::ttc_relevant(ahead, ahead, behind, no));  // nor ahead
    EXPECT_EQ(asked, 4);
}
