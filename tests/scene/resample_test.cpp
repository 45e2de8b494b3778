// Known answers for hype::resample_scene (hype/scene/resample.hpp): exact samples where the new times
// fall on the source's, linear interpolation with the heading along the shorter arc between them, the
// time bounds of each track, dropped tracks, planning problems, and the refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "hype/scene/resample.hpp"

namespace {

// An agent moving along +x at `speed` from x = 0 at source step `first`, `n` states at step `dt`.
hype::agent moving_agent(std::int64_t id, int first, int n, double speed, double dt, bool accel = true) {
    hype::agent a;
    a.id = id;
    a.length = 4.0;
    a.width = 2.0;
    for (int k = 0; k < n; ++k) {
        hype::agent_state s;
        s.step = first + k;
        s.x = speed * dt * k;
        s.y = 0.5 * k;  // a distinct value per sample
        s.heading = 0.01 * k;
        s.speed = speed + 0.1 * k;
        s.accel = 1.0 * k;
        s.has_accel = accel;
        a.track.push_back(s);
    }
    return a;
}

hype::scene scene_with_step(double dt) {
    hype::scene sc;
    sc.id = "TEST_Resample-1_1_T-1";
    sc.source = "test.xml";
    sc.format_version = "2020a";
    sc.dt = dt;
    return sc;
}

TEST(ResampleScene, AtItsOwnStepTheSceneIsReturnedUnchanged) {
    hype::scene sc = scene_with_step(0.1);
    sc.agents.push_back(moving_agent(1, 0, 11, 10.0, 0.1));
    const hype::resample_result r = hype::resample_scene(sc, 0.1);
    EXPECT_FALSE(r.resampled);
    EXPECT_EQ(r.dropped_agents, 0u);
    ASSERT_EQ(r.sc.agents.size(), 1u);
    EXPECT_EQ(r.sc.agents[0].track.size(), 11u);
    EXPECT_EQ(r.sc.agents[0].track[7].x, sc.agents[0].track[7].x);
    EXPECT_EQ(r.sc.id, sc.id);
}

TEST(ResampleScene, DecimatingKeepsEveryOtherSampleExactly) {
    hype::scene sc = scene_with_step(0.1);
    sc.agents.push_back(moving_agent(1, 0, 11, 10.0, 0.1));
    sc.agents.push_back(moving_agent(2, 3, 6, 5.0, 0.1));  // steps 3..8: times 0.3..0.8 s
    const hype::resample_result r = hype::resample_scene(sc, 0.2);
    EXPECT_TRUE(r.resampled);
    EXPECT_DOUBLE_EQ(r.sc.dt, 0.2);
    EXPECT_EQ(r.sc.source, "test.xml");
    EXPECT_EQ(r.sc.format_version, "2020a");
    ASSERT_EQ(r.sc.agents.size(), 2u);
    const hype::agent& a = r.sc.agents[0];
    ASSERT_EQ(a.track.size(), 6u);  // times 0, 0.2, ..., 1.0
    for (int k = 0; k < 6; ++k) {
        EXPECT_EQ(a.track[k].step, k);
        EXPECT_EQ(a.track[k].x, sc.agents[0].track[2 * k].x);
        EXPECT_EQ(a.track[k].y, sc.agents[0].track[2 * k].y);
        EXPECT_EQ(a.track[k].speed, sc.agents[0].track[2 * k].speed);
        EXPECT_EQ(a.track[k].accel, sc.agents[0].track[2 * k].accel);
    }
    // Times 0.3..0.8 s hold the new steps 2, 3, 4 (0.4, 0.6, 0.8 s): source steps 4, 6, 8.
    const hype::agent& b = r.sc.agents[1];
    ASSERT_EQ(b.track.size(), 3u);
    EXPECT_EQ(b.first_step(), 2);
    EXPECT_EQ(b.track[0].y, sc.agents[1].track[1].y);
    EXPECT_EQ(b.track[2].y, sc.agents[1].track[5].y);
    EXPECT_EQ(b.length, 4.0);
    EXPECT_EQ(b.id, 2);
}

TEST(ResampleScene, UpsamplingInterpolatesBetweenTheSamples) {
    hype::scene sc = scene_with_step(0.2);
    sc.agents.push_back(moving_agent(1, 0, 6, 10.0, 0.2));
    const hype::resample_result r = hype::resample_scene(sc, 0.1);
    const hype::agent& a = r.sc.agents[0];
    ASSERT_EQ(a.track.size(), 11u);  // 0..1 s at 0.1 s
    for (int k = 0; k <= 10; ++k) {
        EXPECT_EQ(a.track[k].step, k);
        EXPECT_NEAR(a.track[k].x, 10.0 * 0.1 * k, 1e-12);  // constant speed: exact
        EXPECT_NEAR(a.track[k].y, 0.25 * k, 1e-12);
        EXPECT_NEAR(a.track[k].heading, 0.005 * k, 1e-12);
        EXPECT_NEAR(a.track[k].speed, 10.0 + 0.05 * k, 1e-12);
        EXPECT_NEAR(a.track[k].accel, 0.5 * k, 1e-12);
        EXPECT_TRUE(a.track[k].has_accel);
    }
}

TEST(ResampleScene, TheHeadingTurnsAlongTheShorterArc) {
    hype::scene sc = scene_with_step(0.2);
    hype::agent a = moving_agent(1, 0, 2, 1.0, 0.2);
    a.track[0].heading = 3.1;
    a.track[1].heading = -3.1;  // 0.083 rad further, across pi
    sc.agents.push_back(a);
    const hype::resample_result r = hype::resample_scene(sc, 0.1);
    ASSERT_EQ(r.sc.agents[0].track.size(), 3u);
    EXPECT_NEAR(r.sc.agents[0].track[1].heading, 3.1 + 0.5 * (2.0 * std::numbers::pi - 6.2), 1e-12);
    EXPECT_EQ(r.sc.agents[0].track[2].heading, -3.1);  // a sample, as written
}

TEST(ResampleScene, TwentyFiveHertzToTenHertz) {
    // 0.04 s: the new step k (time 0.1 k) is source step 2.5 k.
    hype::scene sc = scene_with_step(0.04);
    sc.agents.push_back(moving_agent(1, 0, 26, 10.0, 0.04));  // 0..1 s
    sc.agents.push_back(moving_agent(2, 3, 10, 10.0, 0.04));  // 0.12..0.48 s: new steps 2, 3, 4
    const hype::resample_result r = hype::resample_scene(sc, 0.1);
    const hype::agent& a = r.sc.agents[0];
    ASSERT_EQ(a.track.size(), 11u);
    EXPECT_EQ(a.track[2].y, sc.agents[0].track[5].y);                              // exact sample
    EXPECT_NEAR(a.track[1].y, 0.5 * (sc.agents[0].track[2].y + sc.agents[0].track[3].y), 1e-12);  // midway
    EXPECT_NEAR(a.track[3].speed, 0.5 * (sc.agents[0].track[7].speed + sc.agents[0].track[8].speed), 1e-12);
    const hype::agent& b = r.sc.agents[1];
    ASSERT_EQ(b.track.size(), 3u);
    EXPECT_EQ(b.first_step(), 2);
    EXPECT_EQ(b.last_step(), 4);
    EXPECT_EQ(b.track[0].y, sc.agents[1].track[2].y);  // source step 5, a sample
    EXPECT_NEAR(b.track[1].y, 0.5 * (sc.agents[1].track[4].y + sc.agents[1].track[5].y), 1e-12);  // 7.5
}

TEST(ResampleScene, TheAccelerationIsKeptOnlyWhereBothSamplesHaveOne) {
    hype::scene sc = scene_with_step(0.2);
    hype::agent a = moving_agent(1, 0, 3, 10.0, 0.2);
    a.track[1].has_accel = false;
    sc.agents.push_back(a);
    const hype::resample_result r = hype::resample_scene(sc, 0.1);
    const auto& t = r.sc.agents[0].track;
    ASSERT_EQ(t.size(), 5u);
    EXPECT_TRUE(t[0].has_accel);
    EXPECT_FALSE(t[1].has_accel);
    EXPECT_FALSE(t[2].has_accel);
    EXPECT_FALSE(t[3].has_accel);
    EXPECT_TRUE(t[4].has_accel);
}

TEST(ResampleScene, ATrackBetweenTwoNewStepsIsDroppedAndCounted) {
    hype::scene sc = scene_with_step(0.04);
    sc.agents.push_back(moving_agent(1, 0, 26, 10.0, 0.04));
    sc.agents.push_back(moving_agent(2, 3, 2, 10.0, 0.04));  // 0.12..0.16 s: no multiple of 0.1 s
    const hype::resample_result r = hype::resample_scene(sc, 0.1);
    EXPECT_EQ(r.dropped_agents, 1u);
    ASSERT_EQ(r.sc.agents.size(), 1u);
    EXPECT_EQ(r.sc.agents[0].id, 1);
}

TEST(ResampleScene, PlanningProblemTimesInTheNewSteps) {
    hype::scene sc = scene_with_step(0.2);
    sc.agents.push_back(moving_agent(1, 0, 6, 10.0, 0.2));
    hype::planning_problem p;
    p.initial.step = 2;  // 0.4 s
    p.goal_time_start = 45;  // 9 s
    p.goal_time_end = 50;    // 10 s
    sc.problems.push_back(p);
    hype::planning_problem q;
    q.goal_time_start = 3;  // 0.6 s: step 6 at 0.1 s
    sc.problems.push_back(q);
    hype::resample_result r = hype::resample_scene(sc, 0.1);
    ASSERT_EQ(r.sc.problems.size(), 2u);
    EXPECT_EQ(r.sc.problems[0].initial.step, 4);
    EXPECT_EQ(r.sc.problems[0].goal_time_start, 90);
    EXPECT_EQ(r.sc.problems[0].goal_time_end, 100);
    EXPECT_EQ(r.sc.problems[1].goal_time_start, 6);
    EXPECT_FALSE(r.sc.problems[1].goal_time_end.has_value());
    // 0.04 s, goal steps [3, 4] (0.12..0.16 s): no new step inside, the nearest (0.1 s) is taken.
    hype::scene s4 = scene_with_step(0.04);
    hype::planning_problem g;
    g.goal_time_start = 3;
    g.goal_time_end = 4;
    s4.problems.push_back(g);
    r = hype::resample_scene(s4, 0.1);
    EXPECT_EQ(r.sc.problems[0].goal_time_start, 1);
    EXPECT_EQ(r.sc.problems[0].goal_time_end, 1);
}

TEST(ResampleScene, RefusesGapsNaNsAndStepsOutOfRange) {
    hype::scene sc = scene_with_step(0.2);
    hype::agent a = moving_agent(7, 0, 4, 10.0, 0.2);
    a.track[2].step = 5;  // 0, 1, 5, 3: a jump
    sc.agents.push_back(a);
    try {
        (void)hype::resample_scene(sc, 0.1);
        FAIL() << "a gap must be refused";
    } catch (const hype::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("agent 7: its track jumps from step 1 to 5"), std::string::npos) << e.what();
    }
    sc.agents[0] = moving_agent(7, 0, 4, 10.0, 0.2);
    sc.agents[0].track[1].speed = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW((void)hype::resample_scene(sc, 0.1), hype::invalid_argument);
    sc.agents[0] = moving_agent(7, 0, 4, 10.0, 0.2);
    EXPECT_THROW((void)hype::resample_scene(sc, 0.005), hype::invalid_argument);
    EXPECT_THROW((void)hype::resample_scene(sc, 1.5), hype::invalid_argument);
    EXPECT_THROW((void)hype::resample_scene(sc, std::numeric_limits<double>::quiet_NaN()), hype::invalid_argument);
    sc.dt = 2.0;
    EXPECT_THROW((void)hype::resample_scene(sc, 0.1), hype::invalid_argument);
    EXPECT_NO_THROW((void)hype::resample_scene(scene_with_step(1.0), 0.01));
}

TEST(ResampleScene, RefusesAResultOverTheStateLimit) {
    // 1 s steps to 0.1 s multiply the states by ten: 400,001 states become 4,000,001.
    hype::scene sc = scene_with_step(1.0);
    sc.agents.push_back(moving_agent(1, 0, 400'001, 1.0, 1.0, false));
    try {
        (void)hype::resample_scene(sc, 0.1);
        FAIL() << "the limit must hold";
    } catch (const hype::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("more than 4000000 states"), std::string::npos) << e.what();
    }
}

}  // namespace
