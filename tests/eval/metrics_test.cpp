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
    // A box turned by 45 degrees reaches sqrt(2) from its centre along x.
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
    const auto logged = hype::evaluate_open_loop(c, straight_plan(c, 10.0));
    EXPECT_FALSE(logged.collision);
    EXPECT_EQ(logged.first_collision_step, -1);
    // Passing beside it in the other lane is no collision.
    EXPECT_FALSE(hype::evaluate_open_loop(c, straight_plan(c, 20.0, 3.5, 0.1)).collision);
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

}  // namespace
