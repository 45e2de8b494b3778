// The nuPlan-style closed-loop metrics on hand-computed synthetic histories.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <hype/eval/closed_loop.hpp>

#include "../support/scenes.hpp"

namespace {

using hype::pose2;
constexpr double inf = std::numeric_limits<double>::infinity();

// Two lanes along +x (x in [-100, 300]): lane 1 y in [-1.75, 1.75], lane 2 y in [1.75, 5.25], limit 15 m/s.
const hype::lane_map& two_lane_map() {
    static const hype::lane_map m = hype_test::straight_road(2, 15.0).map;
    return m;
}

// n samples of an ego (4 m x 2 m) at constant speed v along +x from (x0, y), the expert identical.
hype::closed_loop_history drive(std::size_t n, double v, double y = 0.0, double x0 = 0.0) {
    hype::closed_loop_history h;
    h.ego_length = 4.0;
    h.ego_width = 2.0;
    for (std::size_t i = 0; i < n; ++i) {
        h.ego.push_back({x0 + v * 0.1 * static_cast<double>(i), y, 0.0});
        h.ego_speed.push_back(v);
        h.ego_accel.push_back(0.0);
    }
    h.traffic.assign(n, {});
    h.expert = h.ego;
    return h;
}

hype::closed_loop_agent car(std::int64_t id, double x, double y, double v, double heading = 0.0, double length = 4.0,
                            double width = 2.0, hype::agent_class cls = hype::agent_class::car) {
    return {id, cls, {x, y, heading}, length, width, v};
}

// Adds the agent at every step, moving with the ego's per-step displacement plus `dx` per step.
void add_everywhere(hype::closed_loop_history& h, hype::closed_loop_agent a, double dx_per_step = 0.0) {
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        hype::closed_loop_agent b = a;
        b.pose.x += (h.ego[i].x - h.ego[0].x) + dx_per_step * static_cast<double>(i);
        h.traffic[i].push_back(b);
    }
}

// ---------------------------------------------------------------------------------------------------
// Savitzky-Golay

TEST(ClosedLoopSavgol, ClassicFiveTapCoefficients) {
    const auto c = hype::savgol_coefficients(5, 2, 0, 1.0, 2.0);
    const double want[5] = {-3.0 / 35, 12.0 / 35, 17.0 / 35, 12.0 / 35, -3.0 / 35};
    for (int k = 0; k < 5; ++k) EXPECT_NEAR(c[k], want[k], 1e-12);
    const auto d = hype::savgol_coefficients(5, 2, 1, 0.5, 2.0);  // (-2,-1,0,1,2)/10 / delta
    for (int k = 0; k < 5; ++k) EXPECT_NEAR(d[k], (k - 2) / 10.0 / 0.5, 1e-12);
}

TEST(ClosedLoopSavgol, MatchesScipyIncludingEvenWindows) {
    // Reference values: scipy.signal.savgol_filter 1.10.1 (mode='interp').
    const std::vector<double> x{1, 2, 4, 3, 7, 5, 6, 9, 8, 3, 2, 1.5};
    const std::vector<double> w8{1.2083333333333326, 2.1607142857142834, 3.1249999999999964, 4.101190476190472,
                                 5.624999999999998,  6.9687499999999964, 7.5312499999999964, 6.609374999999997,
                                 6.163690476190473,  4.866071428571427,  3.026785714285715,  0.6458333333333375};
    const std::vector<double> d2{-357.1428571428554, -157.14285714285603, 42.85714285714279,  -42.85714285714296,
                                 -28.57142857142867, 14.285714285714164,  57.14285714285694,  -228.57142857142867,
                                 -171.42857142857147, 71.42857142857133,  296.42857142857207, 521.4285714285725};
    const auto y8 = hype::savgol_filter(x, 8, 2);
    const auto y5 = hype::savgol_filter(x, 5, 3, 2, 0.1);
    for (std::size_t i = 0; i < x.size(); ++i) {
        EXPECT_NEAR(y8[i], w8[i], 1e-9) << i;
        EXPECT_NEAR(y5[i], d2[i], 1e-7) << i;
    }
    // A window as long as the samples: one fit for everything (even: no inside outputs).
    const std::vector<double> x6{1, 2, 4, 3, 7, 5};
    const std::vector<double> w6{0.8214285714285707, 2.2928571428571427, 3.514285714285715,
                                 4.4857142857142875, 5.207142857142859,  5.678571428571432};
    const auto y6 = hype::savgol_filter(x6, 6, 2);
    for (std::size_t i = 0; i < 6; ++i) EXPECT_NEAR(y6[i], w6[i], 1e-9) << i;
}

TEST(ClosedLoopSavgol, QuadraticIsExactAndAnEvenWindowShiftsTheInsideByHalfASample) {
    std::vector<double> q(12);
    for (std::size_t i = 0; i < q.size(); ++i) q[i] = 0.5 * static_cast<double>(i * i) - 3.0 * static_cast<double>(i) + 1.0;
    const auto f = [](double t) { return 0.5 * t * t - 3.0 * t + 1.0; };
    const auto y5 = hype::savgol_filter(q, 5, 2);
    const auto d5 = hype::savgol_filter(q, 5, 2, 1, 0.1);
    const auto y8 = hype::savgol_filter(q, 8, 2);
    for (std::size_t i = 0; i < q.size(); ++i) {
        const double t = static_cast<double>(i);
        EXPECT_NEAR(y5[i], q[i], 1e-9) << i;
        EXPECT_NEAR(d5[i], (t - 3.0) / 0.1, 1e-9) << i;
        // scipy: outputs 0..3 and 8..11 from the edge fits at their own positions, 4..7 at i + 0.5.
        EXPECT_NEAR(y8[i], (i >= 4 && i < 8) ? f(t + 0.5) : q[i], 1e-9) << i;
    }
}

TEST(ClosedLoopSavgol, RejectsBadArguments) {
    const std::vector<double> x{1, 2, 3};
    EXPECT_THROW((void)hype::savgol_filter(x, 5, 2), hype::invalid_argument);
    EXPECT_THROW((void)hype::savgol_filter(x, 3, 3), hype::invalid_argument);
    const std::vector<double> bad{1, std::nan(""), 3};
    EXPECT_THROW((void)hype::savgol_filter(bad, 3, 1), hype::invalid_argument);
}

// ---------------------------------------------------------------------------------------------------
// Validation

TEST(ClosedLoopHistory, MalformedHistoriesThrowNamingTheInput) {
    const auto expect_throw = [](hype::closed_loop_history h, const std::string& what) {
        try {
            (void)hype::speed_limit_compliance(h, two_lane_map());
            ADD_FAILURE() << "no throw for " << what;
        } catch (const hype::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
        }
    };
    auto h = drive(5, 10.0);
    h.ego_speed.pop_back();
    expect_throw(h, "ego_speed");
    h = drive(5, 10.0);
    h.traffic.pop_back();
    expect_throw(h, "traffic");
    h = drive(5, 10.0);
    h.expert.pop_back();
    expect_throw(h, "expert");
    h = drive(5, 10.0);
    h.ego_accel[2] = std::nan("");
    expect_throw(h, "ego_accel");
    h = drive(5, 10.0);
    h.dt = 0.0;
    expect_throw(h, "dt");
    expect_throw(drive(0, 10.0), "empty");
}

// ---------------------------------------------------------------------------------------------------
// 1. Collisions

TEST(ClosedLoopCollisions, FrontRearAndLateralClassesAndFault) {
    auto front = drive(5, 10.0);
    add_everywhere(front, car(7, 3.5, 0.0, 5.0));
    auto r = hype::no_ego_at_fault_collisions(front, two_lane_map());
    ASSERT_EQ(r.collisions.size(), 1u);  // one track, counted once at its first contact
    EXPECT_EQ(r.collisions[0].step, 0u);
    EXPECT_EQ(r.collisions[0].agent, 7);
    EXPECT_EQ(r.collisions[0].type, hype::collision_type::active_front);
    EXPECT_TRUE(r.collisions[0].at_fault);
    EXPECT_EQ(r.score, 0.0);

    auto rear = drive(5, 10.0);
    add_everywhere(rear, car(8, -3.5, 0.0, 12.0));
    r = hype::no_ego_at_fault_collisions(rear, two_lane_map());
    ASSERT_EQ(r.collisions.size(), 1u);
    EXPECT_EQ(r.collisions[0].type, hype::collision_type::active_rear);
    EXPECT_FALSE(r.collisions[0].at_fault);
    EXPECT_EQ(r.score, 1.0);

    // Alongside, clear of the front edge: lateral; not at fault within one lane.
    auto side = drive(5, 10.0);
    add_everywhere(side, car(9, -0.5, 1.9, 10.0, 0.0, 2.0, 2.0));
    r = hype::no_ego_at_fault_collisions(side, two_lane_map());
    ASSERT_EQ(r.collisions.size(), 1u);
    EXPECT_EQ(r.collisions[0].type, hype::collision_type::active_lateral);
    EXPECT_FALSE(r.collisions[0].at_fault);
    EXPECT_EQ(r.score, 1.0);

    // The same while the ego straddles lanes 1 and 2 (a lane change): at fault.
    auto change = drive(5, 10.0, 1.0);
    add_everywhere(change, car(9, -0.5, 2.9, 10.0, 0.0, 2.0, 2.0));
    r = hype::no_ego_at_fault_collisions(change, two_lane_map());
    ASSERT_EQ(r.collisions.size(), 1u);
    EXPECT_EQ(r.collisions[0].type, hype::collision_type::active_lateral);
    EXPECT_TRUE(r.collisions[0].at_fault);
    EXPECT_EQ(r.score, 0.0);

    // A car ahead creeping at 0.5 m/s: an active front collision; nuPlan's "stopped" is 0.05 m/s or less.
    auto creeping = drive(3, 10.0);
    creeping.traffic[2].push_back(car(4, 2.0 + 3.9, 0.0, 0.5));
    r = hype::no_ego_at_fault_collisions(creeping, two_lane_map());
    ASSERT_EQ(r.collisions.size(), 1u);
    EXPECT_EQ(r.collisions[0].type, hype::collision_type::active_front);

    // A stopped car ahead: stopped track, at fault.
    auto parked = drive(3, 10.0);
    parked.traffic[2].push_back(car(4, 2.0 + 3.9, 0.0, 0.0));  // ego at x = 2: 0.1 m overlap
    r = hype::no_ego_at_fault_collisions(parked, two_lane_map());
    ASSERT_EQ(r.collisions.size(), 1u);
    EXPECT_EQ(r.collisions[0].step, 2u);
    EXPECT_EQ(r.collisions[0].type, hype::collision_type::stopped_track);
    EXPECT_EQ(r.score, 0.0);
}

TEST(ClosedLoopCollisions, ThresholdsPerCategory) {
    const auto obj = [](std::int64_t id, double y, hype::agent_class c) { return car(id, 3.5, y, 1.0, 0.0, 4.0, 1.0, c); };
    auto one = drive(3, 10.0);
    add_everywhere(one, obj(1, 0.0, hype::agent_class::other));
    auto r = hype::no_ego_at_fault_collisions(one, two_lane_map());
    EXPECT_EQ(r.at_fault[static_cast<std::size_t>(hype::collision_category::object)], 1);
    EXPECT_DOUBLE_EQ(r.score, 0.5);  // 1 - 1 / (1 + 1)

    auto two = one;
    add_everywhere(two, obj(2, 0.5, hype::agent_class::other));
    EXPECT_DOUBLE_EQ(hype::no_ego_at_fault_collisions(two, two_lane_map()).score, 0.0);

    auto vru = drive(3, 10.0);
    add_everywhere(vru, obj(3, 0.0, hype::agent_class::pedestrian));
    r = hype::no_ego_at_fault_collisions(vru, two_lane_map());
    EXPECT_EQ(r.at_fault[static_cast<std::size_t>(hype::collision_category::vru)], 1);
    EXPECT_DOUBLE_EQ(r.score, 0.0);

    EXPECT_EQ(hype::collision_category_of(hype::agent_class::motorcycle), hype::collision_category::vehicle);
    EXPECT_EQ(hype::collision_category_of(hype::agent_class::unknown), hype::collision_category::vehicle);
    EXPECT_EQ(hype::collision_category_of(hype::agent_class::bicycle), hype::collision_category::vru);
}

// ---------------------------------------------------------------------------------------------------
// 2. Time to collision

// Ego at 10 m/s, a car ahead in its lane at 5 m/s with `gap` between the boxes, at every step.
hype::ttc_result ttc_with_gap(double gap) {
    auto h = drive(5, 10.0);
    add_everywhere(h, car(5, 4.0 + gap, 0.0, 5.0));
    const auto c = hype::no_ego_at_fault_collisions(h, two_lane_map());
    return hype::time_to_collision_within_bound(h, two_lane_map(), c);
}

TEST(ClosedLoopTtc, ClosingCarAheadAroundTheBound) {
    // Closing at 5 m/s: gap 4.25 m first overlaps at t = 0.9 s (fails 0.95), gap 4.75 m at 1.0 s (passes).
    auto r = ttc_with_gap(4.25);
    EXPECT_NEAR(r.min_ttc, 0.9, 1e-9);
    EXPECT_EQ(r.min_agent, 5);
    EXPECT_EQ(r.score, 0.0);
    r = ttc_with_gap(4.75);
    EXPECT_NEAR(r.min_ttc, 1.0, 1e-9);
    EXPECT_EQ(r.score, 1.0);
}

TEST(ClosedLoopTtc, AheadMeansWithinThirtyDegreesSeenFromTheRearAxle) {
    // A static 1 m x 3 m box beside the ego's path (its near side reaches 0.1 m into it), with the ego in
    // one lane, so only "ahead" can make it relevant. nuPlan measures the angle from the rear axle,
    // 1.461 / 5.176 of the length (1.13 m) behind the center, against 30 degrees.
    const auto ttc_of = [](double x) {
        auto h = drive(1, 10.0);  // one sample: the ego at the origin
        h.traffic[0].push_back(car(6, x, 2.4, 0.0, 0.0, 1.0, 3.0));
        return hype::time_to_collision_within_bound(h, two_lane_map(), hype::no_ego_at_fault_collisions(h, two_lane_map()));
    };
    // At x = 5.5 it is 20.2 degrees off the heading from the axle: ahead, and the ego's box reaches it
    // after 0.3 s.
    auto r = ttc_of(5.5);
    EXPECT_GT(r.min_ttc, 0.25);
    EXPECT_LT(r.min_ttc, 0.45);
    EXPECT_EQ(r.min_agent, 6);
    EXPECT_EQ(r.score, 0.0);
    // At x = 2.8 it is 31.4 degrees off from the axle (it would be 25.4 from twice as far back, and 40.6
    // from the center): not ahead, and not counted although the ego would reach it at once.
    r = ttc_of(2.8);
    EXPECT_EQ(r.min_ttc, inf);
    EXPECT_EQ(r.score, 1.0);
}

TEST(ClosedLoopTtc, HorizonIsArangeUpToButExcludingThreeSeconds) {
    EXPECT_NEAR(ttc_with_gap(14.25).min_ttc, 2.9, 1e-9);  // the last grid time
    EXPECT_EQ(ttc_with_gap(14.75).min_ttc, inf);         // 3.0 is not on the grid
}

TEST(ClosedLoopTtc, LateralTrackCountsOnlyWhenTheEgoStraddlesLanes) {
    // A track at ~44 deg (not ahead, not behind) crossing the ego's path: first overlap at t = 0.5 s.
    for (const double y0 : {0.0, 1.75}) {
        auto h = drive(3, 1.0, y0);
        add_everywhere(h, car(6, 3.45, y0 + 4.5, 5.0, -std::numbers::pi / 2));
        const auto r = hype::time_to_collision_within_bound(h, two_lane_map(), hype::no_ego_at_fault_collisions(h, two_lane_map()));
        if (y0 == 0.0) {
            EXPECT_EQ(r.min_ttc, inf);
            EXPECT_EQ(r.score, 1.0);
        } else {
            EXPECT_NEAR(r.min_ttc, 0.5, 1e-9);
            EXPECT_EQ(r.score, 0.0);
        }
    }
}

TEST(ClosedLoopTtc, StoppedEgoSkippedAndCollidedTracksExcluded) {
    // An oncoming car 1 m ahead hits at 0.2 s, unless the ego's speed is <= 5e-3 m/s.
    for (const double v : {0.004, 0.006}) {
        auto h = drive(1, v);
        h.traffic[0].push_back(car(3, 5.0, 0.0, 5.0, std::numbers::pi));
        const auto r = hype::time_to_collision_within_bound(h, two_lane_map(), hype::no_ego_at_fault_collisions(h, two_lane_map()));
        if (v < 5e-3) EXPECT_EQ(r.min_ttc, inf);
        else EXPECT_NEAR(r.min_ttc, 0.2, 1e-9);
    }
    // A stopped-ego collision (not at fault) at step 0: the track is excluded from then on.
    auto h = drive(3, 0.01);
    add_everywhere(h, car(4, 3.9, 0.0, 0.01));
    const auto c = hype::no_ego_at_fault_collisions(h, two_lane_map());
    ASSERT_EQ(c.collisions.size(), 1u);
    EXPECT_EQ(c.collisions[0].type, hype::collision_type::stopped_ego);
    const auto r = hype::time_to_collision_within_bound(h, two_lane_map(), c);
    EXPECT_EQ(r.min_ttc, inf);
    EXPECT_EQ(r.score, 1.0);
    // An at-fault collision gives TTC 0 at its step.
    auto f = drive(3, 10.0);
    f.traffic[1].push_back(car(5, 1.0 + 3.9, 0.0, 5.0));
    const auto rf = hype::time_to_collision_within_bound(f, two_lane_map(), hype::no_ego_at_fault_collisions(f, two_lane_map()));
    EXPECT_EQ(rf.min_ttc, 0.0);
    EXPECT_EQ(rf.min_step, 1u);
}

// ---------------------------------------------------------------------------------------------------
// 3./4. Progress

TEST(ClosedLoopProgress, RatioAgainstTheExpert) {
    const auto with_ego_speed = [](double v) {
        auto h = drive(21, v);
        h.expert = drive(21, 10.0).ego;  // 20 m along lane 1
        return hype::ego_progress_along_expert_route(h, two_lane_map());
    };
    auto r = with_ego_speed(5.0);
    EXPECT_TRUE(r.route_found);
    EXPECT_NEAR(r.expert_progress, 20.0, 1e-9);
    EXPECT_NEAR(r.ego_progress, 10.0, 1e-9);
    EXPECT_NEAR(r.ratio, 0.5, 1e-12);
    EXPECT_NEAR(with_ego_speed(0.5).ratio, 2.0 / 20.0, 1e-12);   // max(1, 2) / 20
    EXPECT_NEAR(with_ego_speed(-0.5).ratio, 2.0 / 20.0, 1e-12);  // -1 m is not below -2 m
    EXPECT_EQ(with_ego_speed(-2.0).ratio, 0.0);                  // -4 m
    EXPECT_EQ(with_ego_speed(20.0).ratio, 1.0);                  // capped
    auto off = drive(21, 0.0);
    off.expert = drive(21, 10.0, 100.0).ego;  // the expert on no lane: no route, ratio 1
    r = hype::ego_progress_along_expert_route(off, two_lane_map());
    EXPECT_FALSE(r.route_found);
    EXPECT_EQ(r.ratio, 1.0);
}

// The expert route's length (closed_loop_config::expert_route_min_length, 0 by default: the route ends
// with the expert's lanes): on two lanes in sequence, lane 1 over x in [0, 100] and its successor lane 2
// over [100, 200], the expert stays on lane 1 (80 -> 90 m), the ego goes on to 120 m, past the end of
// the route of the expert's lanes; extended to 150 m the route continues onto lane 2.
TEST(ClosedLoopProgress, TheExpertRouteEndsWithItsLanesUnlessExtended) {
    EXPECT_EQ(hype::closed_loop_config{}.expert_route_min_length, 0.0);
    hype::lane_map map;
    for (int k = 0; k < 2; ++k) {
        hype::lane l;
        l.id = k + 1;
        for (double x = 100.0 * k; x <= 100.0 * (k + 1); x += 25.0) {
            l.left.push_back({x, 1.75});
            l.right.push_back({x, -1.75});
        }
        if (k == 0) l.successors = {2};
        if (k == 1) l.predecessors = {1};
        map.add(l);
    }
    map.build_index();
    auto h = drive(21, 20.0, 0.0, 80.0);          // 80 -> 120 m
    h.expert = drive(21, 5.0, 0.0, 80.0).ego;     // 80 -> 90 m
    const hype::progress_result r = hype::ego_progress_along_expert_route(h, map);
    EXPECT_NEAR(r.ego_progress, 20.0, 1e-9);      // 80 -> the route's end at 100
    EXPECT_NEAR(r.expert_progress, 10.0, 1e-9);
    hype::closed_loop_config cfg;
    cfg.expert_route_min_length = 150.0;
    const hype::progress_result e = hype::ego_progress_along_expert_route(h, map, cfg);
    EXPECT_NEAR(e.ego_progress, 40.0, 1e-9);
    EXPECT_NEAR(e.expert_progress, 10.0, 1e-9);
}

TEST(ClosedLoopProgress, MakingProgressAtTwentyPercent) {
    hype::progress_result p;
    p.ratio = 0.2;
    EXPECT_EQ(hype::ego_is_making_progress(p), 1.0);
    p.ratio = 0.19999;
    EXPECT_EQ(hype::ego_is_making_progress(p), 0.0);
}

// ---------------------------------------------------------------------------------------------------
// 5. Drivable area

TEST(ClosedLoopDrivableArea, CornerTwentyVersusFortyCentimetresOut) {
    // The road's right edge is y = -1.75; the ego is 2 m wide.
    auto near = drive(5, 10.0, -0.95);  // corners at y = -1.95: 0.2 m out
    auto r = hype::drivable_area_compliance(near, two_lane_map());
    EXPECT_EQ(r.score, 1.0);
    EXPECT_EQ(r.outside_steps, 5u);
    EXPECT_NEAR(r.max_distance, 0.2, 1e-9);
    auto far = drive(5, 10.0, -0.95);
    far.ego[3].y = -1.15;  // corners at y = -2.15: 0.4 m out, at step 3
    r = hype::drivable_area_compliance(far, two_lane_map());
    EXPECT_EQ(r.score, 0.0);
    EXPECT_EQ(r.far_steps, 1u);
    EXPECT_EQ(r.first_far_step, 3);
    EXPECT_NEAR(r.max_distance, 0.4, 1e-9);
    EXPECT_EQ(hype::drivable_area_compliance(drive(5, 10.0), two_lane_map()).outside_steps, 0u);
}

// Two 3.5 m lanes along +x: lane 1 y in [-1.75, 1.75], lane 2 from y = second_low up, off-road between.
hype::lane_map lanes_with_gap(double second_low) {
    hype::lane_map m;
    for (int k = 0; k < 2; ++k) {
        hype::lane l;
        l.id = k + 1;
        const double lo = k == 0 ? -1.75 : second_low;
        for (double x = -100.0; x <= 300.0; x += 25.0) {
            l.left.push_back({x, lo + 3.5});
            l.right.push_back({x, lo});
        }
        m.add(l);
    }
    m.build_index();
    return m;
}

TEST(ClosedLoopDrivableArea, ACornerIsFarOnlyWhenFarFromTheEgosLaneAndFromEveryLane) {
    // nuPlan's rule: a corner outside the drivable area counts as far only when both its distance to the
    // lane(s) holding the ego's center and its distance to every lane reach max_violation_threshold
    // (0.3 m). Two lanes with a 0.4 m gap: lane 1 y in [-1.75, 1.75], lane 2 y in [2.15, 5.65].
    const hype::lane_map m = lanes_with_gap(2.15);
    // Center in lane 1 at y = 1.1: the left corners at y = 2.1, in the gap, 0.35 m from lane 1 (the
    // center's lane) but 0.05 m from lane 2: not far.
    auto near_other = drive(5, 10.0, 1.1);
    auto r = hype::drivable_area_compliance(near_other, m);
    EXPECT_EQ(r.outside_steps, 5u);
    EXPECT_EQ(r.far_steps, 0u);
    EXPECT_EQ(r.score, 1.0);
    // Center in the gap itself (y = 1.95, in no lane): the distance to the center's lanes is infinite,
    // the right corners (y = 0.95) lie in lane 1 and the left ones (2.95) in lane 2: nothing outside.
    r = hype::drivable_area_compliance(drive(5, 10.0, 1.95), m);
    EXPECT_EQ(r.outside_steps, 0u);
    EXPECT_EQ(r.score, 1.0);
    // A 1 m wide ego centered in the gap at y = 1.95: its corners (1.45 and 2.45) are in the lanes; one
    // 0.2 m wide is wholly in the gap, 0.1 m from either lane: outside, infinitely far from the center's
    // (missing) lane, 0.1 m from every lane: not far.
    auto narrow = drive(5, 10.0, 1.95);
    narrow.ego_width = 0.2;
    r = hype::drivable_area_compliance(narrow, m);
    EXPECT_EQ(r.outside_steps, 5u);
    EXPECT_EQ(r.far_steps, 0u);
    EXPECT_EQ(r.score, 1.0);
    // Far from both: the left corners at y = 2.45 in a 1.2 m gap (lane 2 moved up to 2.95) are 0.7 m from
    // lane 1 and 0.5 m from lane 2.
    r = hype::drivable_area_compliance(drive(5, 10.0, 1.45), lanes_with_gap(2.95));
    EXPECT_EQ(r.far_steps, 5u);
    EXPECT_EQ(r.score, 0.0);
}

// ---------------------------------------------------------------------------------------------------
// 6. Driving direction

TEST(ClosedLoopDrivingDirection, ReversingWindowSums) {
    // Backwards at 5.8 m/s: -0.58 m per sample; sample 0 contributes 0; windows hold 11 samples.
    auto h = drive(12, -5.8);
    auto r = hype::driving_direction_compliance(h, two_lane_map());
    EXPECT_EQ(r.window, 10u);
    EXPECT_NEAR(r.worst_backwards, 11 * 0.58, 1e-9);  // window [1, 11]
    EXPECT_EQ(r.worst_step, 11u);
    EXPECT_EQ(r.score, 0.0);
    r = hype::driving_direction_compliance(drive(11, -5.8), two_lane_map());
    EXPECT_NEAR(r.worst_backwards, 10 * 0.58, 1e-9);  // window [0, 10]
    EXPECT_EQ(r.score, 0.5);
    r = hype::driving_direction_compliance(drive(30, -1.5), two_lane_map());
    EXPECT_NEAR(r.worst_backwards, 11 * 0.15, 1e-9);
    EXPECT_EQ(r.score, 1.0);
    r = hype::driving_direction_compliance(drive(30, 10.0), two_lane_map());
    EXPECT_EQ(r.worst_backwards, 0.0);
    EXPECT_EQ(r.score, 1.0);
}

TEST(ClosedLoopDrivingDirection, FirstTwoSamplesInANewLaneContributeNothing) {
    // Reversing, in lane 1 for samples 0..5 and lane 2 for 6..11: contributions 1..5 and 8..11.
    auto h = drive(12, -5.8);
    for (std::size_t i = 6; i < 12; ++i) h.ego[i].y = 3.5;
    const auto r = hype::driving_direction_compliance(h, two_lane_map());
    EXPECT_NEAR(r.worst_backwards, 9 * 0.58, 1e-9);
    EXPECT_EQ(r.score, 0.5);
}

// ---------------------------------------------------------------------------------------------------
// 7. Speed limit

TEST(ClosedLoopSpeedLimit, OverspeedOfKnownSize) {
    auto h = drive(11, 15.0);  // T = 1 s, limit 15 m/s
    EXPECT_EQ(hype::speed_limit_compliance(h, two_lane_map()).score, 1.0);
    for (std::size_t i = 0; i < 5; ++i) h.ego_speed[i] = 17.0;  // 2 m/s over for 5 samples: 1.0 m
    const auto r = hype::speed_limit_compliance(h, two_lane_map());
    EXPECT_EQ(r.violation_steps, 5u);
    EXPECT_NEAR(r.violation, 1.0, 1e-12);
    EXPECT_NEAR(r.max_overspeed, 2.0, 1e-12);
    EXPECT_NEAR(r.score, 1.0 - 1.0 / (2.23 * 1.0), 1e-12);
    auto off = drive(11, 30.0, 100.0);  // on no lane: no limit
    EXPECT_EQ(hype::speed_limit_compliance(off, two_lane_map()).score, 1.0);
}

// ---------------------------------------------------------------------------------------------------
// 8. Comfort

TEST(ClosedLoopComfort, ConstantAccelerationAndQuadraticHeadingAreExact) {
    const double a = 1.5, alpha = 0.2;
    auto h = drive(30, 10.0);
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        const double t = 0.1 * static_cast<double>(i);
        h.ego_accel[i] = a;
        h.ego[i].heading = 0.5 * alpha * t * t;
    }
    const auto r = hype::ego_is_comfortable(h);
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        const double t = 0.1 * static_cast<double>(i);
        EXPECT_NEAR(r.lon_accel[i], a, 1e-9) << i;
        EXPECT_NEAR(r.lon_jerk[i], 0.0, 1e-9) << i;
        EXPECT_NEAR(r.jerk[i], 0.0, 1e-9) << i;
        EXPECT_NEAR(r.lat_accel[i], 0.0, 1e-12) << i;  // nuPlan's quirk: identically 0
        EXPECT_NEAR(r.yaw_rate[i], alpha * t, 1e-9) << i;
        EXPECT_NEAR(r.yaw_accel[i], alpha, 1e-9) << i;
    }
    EXPECT_EQ(r.score, 1.0);
    // With the physical lateral acceleration v * yaw rate (up to 10 * 0.58 m/s^2): over 4.89.
    hype::closed_loop_config cfg;
    cfg.lateral_from_yaw_rate = true;
    const auto p = hype::ego_is_comfortable(h, cfg);
    EXPECT_FALSE(p.lat_accel_ok);
    EXPECT_EQ(p.score, 0.0);
}

TEST(ClosedLoopComfort, AccelerationStepBreaksTheLongitudinalJerkBound) {
    // a steps from -k/2 to +k/2 after sample 6 (20 samples); the filtered lon jerk peaks at k x 1.53594...
    // (scipy: savgol(savgol(step, 8, 2), 15, 2, deriv=1, delta=0.1)); |a| stays k/2, so the jerk is 0.
    for (const double k : {2.0, 3.0}) {
        auto h = drive(20, 10.0);
        for (std::size_t i = 0; i < 20; ++i) h.ego_accel[i] = i < 7 ? -k / 2 : k / 2;
        const auto r = hype::ego_is_comfortable(h);
        EXPECT_NEAR(r.max_abs_lon_jerk, k * 1.5359432234432226, 1e-9);
        EXPECT_NEAR(r.max_lon_accel, -k / 2 + k * 1.0937499999999996, 1e-9);
        EXPECT_NEAR(r.max_abs_jerk, 0.0, 1e-9);
        EXPECT_TRUE(r.lon_accel_ok);
        EXPECT_EQ(r.lon_jerk_ok, k < 2.5);
        EXPECT_EQ(r.score, k < 2.5 ? 1.0 : 0.0);
    }
}

TEST(ClosedLoopComfort, ShortHistoriesShrinkTheWindows) {
    auto h = drive(3, 10.0);
    const auto r = hype::ego_is_comfortable(h);
    EXPECT_EQ(r.lon_accel.size(), 3u);
    EXPECT_EQ(r.score, 1.0);
    EXPECT_EQ(hype::ego_is_comfortable(drive(1, 10.0)).score, 1.0);
}

// ---------------------------------------------------------------------------------------------------
// 9. Score and summary

TEST(ClosedLoopScore, FormulaOnChosenValues) {
    hype::closed_loop_report r;
    r.collisions.score = 0.5;
    r.drivable_area.score = 1.0;
    r.making_progress = 1.0;
    r.driving_direction.score = 0.5;
    r.progress.ratio = 0.8;
    r.ttc.score = 1.0;
    r.speed_limit.score = 0.5;
    r.comfort.score = 0.0;
    // 0.5 * 0.5 * (5 * 0.8 + 5 * 1 + 4 * 0.5 + 2 * 0) / 16
    EXPECT_DOUBLE_EQ(hype::closed_loop_episode_score(r), 0.25 * 11.0 / 16.0);
    r.comfort.score = 1.0;
    r.ttc.score = 0.0;
    EXPECT_DOUBLE_EQ(hype::closed_loop_episode_score(r), 0.25 * 8.0 / 16.0);
}

TEST(ClosedLoopScore, EveryMultiplierZeroesTheScoreOnItsOwn) {
    hype::closed_loop_report r;
    r.progress.ratio = 1.0;
    r.ttc.score = 1.0;
    r.speed_limit.score = 1.0;
    r.comfort.score = 1.0;
    EXPECT_DOUBLE_EQ(hype::closed_loop_episode_score(r), 1.0);
    for (int which = 0; which < 4; ++which) {
        hype::closed_loop_report z = r;
        if (which == 0) z.collisions.score = 0.0;
        if (which == 1) z.drivable_area.score = 0.0;
        if (which == 2) z.making_progress = 0.0;
        if (which == 3) z.driving_direction.score = 0.0;
        EXPECT_EQ(hype::closed_loop_episode_score(z), 0.0) << "multiplier " << which;
    }
    // A half from the collisions (a stopped-track or non-at-fault class) and from the driving direction.
    hype::closed_loop_report h = r;
    h.collisions.score = 0.5;
    h.driving_direction.score = 0.5;
    EXPECT_DOUBLE_EQ(hype::closed_loop_episode_score(h), 0.25);
}

TEST(ClosedLoopScore, AnEgoThatNeverMovesScoresZeroThroughMakingProgress) {
    // The expert drives 4 s at 10 m/s; the ego stays where it started. Nothing else is wrong: no
    // collision, inside the lanes, no wrong-way driving, comfortable, within the speed limit.
    auto h = drive(40, 10.0);
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        h.ego[i] = h.expert[0];
        h.ego_speed[i] = 0.0;
    }
    const auto r = hype::closed_loop_score(h, two_lane_map());
    EXPECT_EQ(r.collisions.score, 1.0);
    EXPECT_EQ(r.drivable_area.score, 1.0);
    EXPECT_EQ(r.driving_direction.score, 1.0);
    EXPECT_LT(r.progress.ratio, 0.2);
    EXPECT_EQ(r.making_progress, 0.0);
    EXPECT_EQ(r.score, 0.0);
}

TEST(ClosedLoopScore, CleanDriveScoresOneAndACrashZero) {
    auto h = drive(40, 10.0);
    auto r = hype::closed_loop_score(h, two_lane_map());
    EXPECT_DOUBLE_EQ(r.score, 1.0);
    add_everywhere(h, car(7, 3.5, 0.0, 5.0));
    r = hype::closed_loop_score(h, two_lane_map());
    EXPECT_EQ(r.collisions.score, 0.0);
    EXPECT_EQ(r.ttc.min_ttc, 0.0);
    EXPECT_EQ(r.score, 0.0);
}

TEST(ClosedLoopScore, SummaryMeansAndShares) {
    std::vector<hype::closed_loop_report> rs(4);
    rs[0].score = 1.0;
    rs[0].progress.ratio = 1.0;
    rs[1].collisions.score = 0.0;
    rs[2].collisions.score = 0.5;
    rs[2].driving_direction.score = 0.5;
    rs[2].score = 0.4;
    rs[3].drivable_area.score = 0.0;
    rs[3].making_progress = 0.0;
    rs[3].driving_direction.score = 0.0;
    const auto s = hype::summarize_closed_loop(rs);
    EXPECT_EQ(s.episodes, 4u);
    EXPECT_DOUBLE_EQ(s.score, 1.4 / 4);
    EXPECT_DOUBLE_EQ(s.collisions, 2.5 / 4);
    EXPECT_DOUBLE_EQ(s.zeroed_by_collisions, 0.25);
    EXPECT_DOUBLE_EQ(s.reduced_by_collisions, 0.25);
    EXPECT_DOUBLE_EQ(s.zeroed_by_drivable_area, 0.25);
    EXPECT_DOUBLE_EQ(s.zeroed_by_making_progress, 0.25);
    EXPECT_DOUBLE_EQ(s.zeroed_by_driving_direction, 0.25);
    EXPECT_DOUBLE_EQ(s.halved_by_driving_direction, 0.25);
    EXPECT_DOUBLE_EQ(s.driving_direction, 2.5 / 4);
    EXPECT_THROW((void)hype::summarize_closed_loop({}), hype::invalid_argument);
}

}  // namespace
