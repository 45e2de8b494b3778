// PDM-Closed as a closed-loop planning method (hype/sim/pdm_closed.hpp): known answers on synthetic
// straight roads, the scorer's arithmetic on hand-computed numbers, the emergency brake's condition,
// errors, allocation and a closed-loop run on a bundled CommonRoad scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <hype/eval/closed_loop.hpp>
#include <hype/scene/route.hpp>
#include <hype/sim/pdm_closed.hpp>
#include <hype/sim/simulator.hpp>

#include "../support/allocation_counter.hpp"
#include "../support/episodes.hpp"
#include "../support/scenes.hpp"

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_PDM_TEST_IO 1
#endif

namespace {

using hype::sim::pdm_closed_config;
using hype::sim::pdm_closed_method;
using hype::sim::pdm_proposal_score;

constexpr double inf = std::numeric_limits<double>::infinity();

using hype_test::lane_route;
using hype_test::road_with_ego;
using hype_test::ego_case_at;

// Where the ego's logged box center is at step 10.
double ego_x(const hype::scene& sc, int step = 10) { return sc.agents[0].state_at(step)->x; }

hype::sim::simulation_config sim_config() {
    hype::sim::simulation_config c;
    c.rule.history_steps = 10;
    return c;
}

// --- known answers on straight roads --------------------------------------------------------------

TEST(PdmClosed, NoTrafficFollowsTheCenterlineAtTheFullLimitAndSpeedsUp) {
    const hype::scene sc = road_with_ego(1, 5.0);
    const hype::planning_case c = ego_case_at(sc);
    pdm_closed_method m;
    EXPECT_EQ(m.name(), "pdm-closed");
    const hype::method_output out = m.plan(c, lane_route(sc));
    const auto& d = m.last();
    ASSERT_EQ(d.proposals.size(), 15u);
    // One lane: the +-1 m paths put a corner off the road (0.9 + 1 > 1.75 m), so only the centerline
    // scores; its fastest proposal (1.0 x 15 m/s) progresses most.
    EXPECT_EQ(d.best, 4u);
    EXPECT_EQ(d.proposals[d.best].path, 0u);
    EXPECT_EQ(d.proposals[d.best].fraction, 4u);
    EXPECT_DOUBLE_EQ(d.proposals[d.best].target_velocity, 15.0);
    EXPECT_TRUE(d.speed_limit_from_map);
    EXPECT_DOUBLE_EQ(d.speed_limit, 15.0);
    EXPECT_FALSE(d.emergency_brake);
    // (The 0.2 x 15 m/s proposals of the offset paths slow down to 3 m/s and do not get far enough
    // sideways within 4 s to leave the road; they lose on progress instead.)
    for (std::size_t k = 5; k < 15; ++k) {
        if (d.proposals[k].fraction > 0) {
            EXPECT_EQ(d.proposals[k].drivable_area, 0.0) << k;
        }
        EXPECT_LT(d.proposals[k].score, d.proposals[d.best].score) << k;
    }
    for (std::size_t k = 0; k < 5; ++k) {
        EXPECT_EQ(d.proposals[k].multiplier, 1.0) << k;
        EXPECT_EQ(d.proposals[k].ttc, 1.0) << k;
    }
    EXPECT_DOUBLE_EQ(d.proposals[4].progress, 1.0);
    EXPECT_LT(d.proposals[0].progress, d.proposals[1].progress);  // slower targets progress less
    // 81 states at 0.1 s on the centerline (the ego is on it: y = 0 in the ego frame).
    ASSERT_EQ(out.plan.states.size(), 81u);
    EXPECT_DOUBLE_EQ(out.plan.dt, 0.1);
    for (const hype::ego_state& s : out.plan.states) {
        EXPECT_NEAR(s.y, 0.0, 1e-9);
        EXPECT_NEAR(s.heading, 0.0, 1e-9);
        EXPECT_LE(s.speed, 15.0 + 1e-9);
    }
    // states[0]: the rear axle's projection moved to the center is the ego's center here.
    EXPECT_NEAR(out.plan.states[0].x, 0.0, 1e-9);
    EXPECT_DOUBLE_EQ(out.plan.states[0].speed, 5.0);
    // tuplan_garage's first IDM step brakes at decel_max (its leader array's step 0 is empty), then
    // the IDM accelerates at up to 1.5 m/s^2.
    EXPECT_NEAR(out.plan.states[1].speed, 5.0 - 0.3, 1e-12);
    EXPECT_NEAR(out.plan.states[0].accel, -3.0, 1e-12);
    EXPECT_GT(out.plan.states[80].speed, 12.0);
    for (std::size_t t = 2; t < 81; ++t) EXPECT_GT(out.plan.states[t].speed, out.plan.states[t - 1].speed) << t;
}

TEST(PdmClosed, WithoutTheFirstStepQuirkTheFirstStepAccelerates) {
    const hype::scene sc = road_with_ego(1, 5.0);
    pdm_closed_config cfg;
    cfg.first_step_leader_quirk = false;
    pdm_closed_method m(cfg);
    const hype::method_output out = m.plan(ego_case_at(sc), lane_route(sc));
    EXPECT_GT(out.plan.states[1].speed, 5.0);
    EXPECT_NEAR(out.plan.states[0].accel, 1.5 * (1.0 - std::pow(5.0 / 15.0, 10.0) - std::pow(1.0 + 7.5, 2) / std::pow(400.0, 2)), 0.01);
}

TEST(PdmClosed, ClosedLoopWithoutTrafficStaysOnTheCenterAndApproachesTheLimit) {
    const hype::scene sc = road_with_ego(1, 5.0);
    hype::sim::simulator sim(sim_config());
    pdm_closed_method m;
    const hype::sim::episode_result r = sim.run(sc, {0, 10, 100}, m);
    ASSERT_FALSE(r.failed) << r.error;
    const auto& h = r.history;
    for (const hype::pose2& p : h.ego) EXPECT_NEAR(p.y, 0.0, 1e-6);
    EXPECT_GT(h.ego_speed.back(), 11.0);
    EXPECT_LE(*std::max_element(h.ego_speed.begin(), h.ego_speed.end()), 15.0 + 1e-6);
    for (std::size_t k = 20; k < h.ego_speed.size(); ++k) EXPECT_GT(h.ego_speed[k], h.ego_speed[k - 1] - 1e-9) << k;
    EXPECT_EQ(r.report.collisions.score, 1.0);
    EXPECT_EQ(r.report.drivable_area.score, 1.0);
    std::printf("no traffic: speed %.3f -> %.3f m/s after 10 s, score %.3f\n", h.ego_speed.front(), h.ego_speed.back(), r.report.score);
}

TEST(PdmClosed, PlansToStopBehindAStoppedCarWithAtLeastTheMinGap) {
    // The ego's front 15 m behind a stopped car at 5 m/s: the chosen plan stops within its 8 s, and its
    // box keeps at least the IDM's min gap (1 m) to the car.
    hype::scene sc = road_with_ego(1, 5.0);
    const double rear = ego_x(sc) + 2.25 + 15.0;
    sc.agents.push_back(hype_test::constant_speed_agent(2, rear + 2.25, 0.0, 0.0, 200));
    pdm_closed_method m;
    const hype::method_output out = m.plan(ego_case_at(sc), lane_route(sc));
    const hype::ego_state& last = out.plan.states.back();
    const double gap = rear - (ego_x(sc) + last.x + 2.25);
    std::printf("planned stop: gap %.3f m, speed %.4f m/s after 8 s\n", gap, last.speed);
    EXPECT_LT(last.speed, 0.05);
    EXPECT_GE(gap, 1.0);
    EXPECT_LT(gap, 2.0);
    for (const hype::ego_state& s : out.plan.states) EXPECT_GE(rear - (ego_x(sc) + s.x + 2.25), 1.0);
}

TEST(PdmClosed, ClosedLoopStopsBehindAStoppedCar) {
    hype::scene sc = road_with_ego(1, 8.0);
    sc.agents.push_back(hype_test::constant_speed_agent(2, 40.0, 0.0, 0.0, 200));
    hype::sim::simulator sim(sim_config());
    pdm_closed_method m;
    const hype::sim::episode_result r = sim.run(sc, {0, 10, 150}, m);
    ASSERT_FALSE(r.failed) << r.error;
    const auto& h = r.history;
    const double rear = 40.0 - 0.5 * 4.5;
    double min_gap = inf;
    for (const hype::pose2& p : h.ego) min_gap = std::min(min_gap, rear - (p.x + 2.25));
    std::printf("closed loop, stopped car: final gap %.3f m, least %.3f m, final speed %.4f m/s\n", rear - (h.ego.back().x + 2.25),
                min_gap, h.ego_speed.back());
    EXPECT_EQ(r.report.collisions.score, 1.0);
    EXPECT_TRUE(r.report.collisions.collisions.empty());
    EXPECT_LT(h.ego_speed.back(), 0.1);
    // Below 0.2 m/s the tracker's stopping P controller (gain 0.5 1/s, nuPlan's) lets the ego creep on
    // for about 0.4 m, and the IDM's gap clamp (max(gap, 1 m)) does not push back: the ego ends inside
    // the min gap but never touches the car (measured: 0.57 m).
    EXPECT_GT(min_gap, 0.4);
    EXPECT_LT(min_gap, 1.5);
}

TEST(PdmClosed, ClosedLoopFollowsAMovingCarNearTheIdmGap) {
    // A car at 8 m/s, 20 m ahead bumper to bumper, the ego at 8 m/s and a 15 m/s limit: IDM's
    // equilibrium gap behind an equally fast leader is s* / sqrt(1 - (8/15)^10) ~ 1 + 8 x 1.5 = 13 m.
    hype::scene sc = road_with_ego(1, 8.0);
    sc.agents.push_back(hype_test::constant_speed_agent(2, sc.agents[0].track[0].x + 24.5, 0.0, 8.0, 200));
    hype::sim::simulator sim(sim_config());
    pdm_closed_method m;
    const hype::sim::episode_result r = sim.run(sc, {0, 10, 150}, m);
    ASSERT_FALSE(r.failed) << r.error;
    const auto& h = r.history;
    const double lead = sc.agents[1].state_at(160)->x;
    const double gap = lead - 2.25 - (h.ego.back().x + 2.25);
    std::printf("following at 8 m/s: gap %.3f m, speed %.3f m/s after 15 s\n", gap, h.ego_speed.back());
    EXPECT_EQ(r.report.collisions.score, 1.0);
    EXPECT_NEAR(h.ego_speed.back(), 8.0, 0.3);
    EXPECT_GT(gap, 11.0);
    EXPECT_LT(gap, 15.0);
}

TEST(PdmClosed, StoppedCarInTheLaneWithTheNeighbourFree) {
    // Two lanes; a stopped car centered in the ego's lane 25 m ahead. The +1 m path (towards the free
    // lane) still overlaps the car (its box spans y 0.1..1.9 m, the car's -0.9..0.9 m), so the car leads
    // every drivable path and every proposal stops behind it; the -1 m path leaves the road.
    hype::scene sc = road_with_ego(2, 8.0);
    const double x = ego_x(sc);
    sc.agents.push_back(hype_test::constant_speed_agent(2, x + 25.0, 0.0, 0.0, 200));
    pdm_closed_method m;
    const hype::method_output out = m.plan(ego_case_at(sc), lane_route(sc));
    const auto& d = m.last();
    for (std::size_t k = 0; k < 15; ++k) {
        const pdm_proposal_score& p = d.proposals[k];
        std::printf("  proposal %2zu: path %zu frac %zu mult %.2f (coll %.2f drive %.0f dir %.1f) progress %.3f m -> %.3f ttc %.0f comf %.0f score %.4f\n",
                    k, p.path, p.fraction, p.multiplier, p.no_collision, p.drivable_area, p.driving_direction, p.progress_raw,
                    p.progress, p.ttc, p.comfort, p.score);
        if (p.path == 1 && p.fraction > 0) {
            EXPECT_EQ(p.drivable_area, 0.0) << k;
        }
        EXPECT_EQ(p.no_collision, 1.0) << k;
        EXPECT_EQ(p.ttc, p.fraction == 0 ? 1.0 : 0.0) << k;
    }
    // Pinned: every proposal stops behind the car without a collision, but the faster ones come within
    // 0.9 s of it at their own speed (TTC 0, -5/12), so the slowest centerline proposal wins (ties to
    // the first path: the +1 m path's 0.2 proposal scores 0.9628 < 0.9633).
    EXPECT_EQ(d.best, 0u);
    EXPECT_NEAR(d.proposals[0].score, (5.0 * d.proposals[0].progress + 5.0 + 2.0) / 12.0, 1e-12);
    EXPECT_GT(d.proposals[0].score, d.proposals[10].score);
    EXPECT_FALSE(d.emergency_brake);
    (void)out;
}

TEST(PdmClosed, StoppedCarHalfOutOfTheLaneIsPassedOnThePlusOneMetrePath) {
    // The car stands 1.2 m right of the lane's center (its box spans y -2.1..-0.3 m). The centerline
    // path meets it and stops; the +1 m path (ego box y 0.1..1.9 m) passes it and progresses most.
    hype::scene sc = road_with_ego(2, 8.0);
    const double x = ego_x(sc);
    sc.agents.push_back(hype_test::constant_speed_agent(2, x + 25.0, -1.2, 0.0, 200));
    pdm_closed_method m;
    const hype::method_output out = m.plan(ego_case_at(sc), lane_route(sc));
    const auto& d = m.last();
    EXPECT_EQ(d.proposals[d.best].path, 2u);  // lateral_offsets {0, -1, +1}
    EXPECT_DOUBLE_EQ(m.config().lateral_offsets[d.proposals[d.best].path], 1.0);
    EXPECT_EQ(d.proposals[d.best].no_collision, 1.0);
    EXPECT_LT(d.proposals[4].progress_raw, d.proposals[d.best].progress_raw);  // the centerline's fastest
    // The plan moves left towards y = +1 (rear axle path, center within 1e-3 of it at the end).
    EXPECT_GT(out.plan.states.back().y, 0.9);
    EXPECT_LT(out.plan.states.back().y, 1.1);
}

// --- emergency brake -------------------------------------------------------------------------------

TEST(PdmClosed, EmergencyBrakeEngagesSlowWithACollisionAheadAndNotOtherwise) {
    const auto close_car = [](double v, double gap) {
        hype::scene sc = road_with_ego(1, v);
        const double x = sc.agents[0].state_at(10)->x;
        sc.agents.push_back(hype_test::constant_speed_agent(2, x + 4.5 + gap, 0.0, 0.0, 200));
        return sc;
    };
    {  // 4 m/s, 1 m behind a stopped car: every proposal collides within 2 s, and the ego is slow.
        const hype::scene sc = close_car(4.0, 1.0);
        pdm_closed_method m;
        const hype::method_output out = m.plan(ego_case_at(sc), lane_route(sc));
        const auto& d = m.last();
        EXPECT_LE(d.proposals[d.best].time_to_collision, 2.0);
        EXPECT_TRUE(d.emergency_brake);
        const double u = 1.1 * (4.0 - 4.05);  // the ego's acceleration is 0
        ASSERT_EQ(out.plan.states.size(), 81u);
        for (std::size_t t = 0; t < 81; ++t) {
            EXPECT_NEAR(out.plan.states[t].x, u * 0.1 * static_cast<double>(t), 1e-12);
            EXPECT_EQ(out.plan.states[t].y, 0.0);
            EXPECT_EQ(out.plan.states[t].speed, 0.0);  // max(0, u)
        }
    }
    {  // The same at 6 m/s: faster than 5 m/s, no brake.
        const hype::scene sc = close_car(6.0, 1.0);
        pdm_closed_method m;
        (void)m.plan(ego_case_at(sc), lane_route(sc));
        EXPECT_LE(m.last().proposals[m.last().best].time_to_collision, 2.0);
        EXPECT_FALSE(m.last().emergency_brake);
    }
    {  // 4 m/s, 30 m behind: no collision, no brake.
        const hype::scene sc = close_car(4.0, 30.0);
        pdm_closed_method m;
        (void)m.plan(ego_case_at(sc), lane_route(sc));
        EXPECT_EQ(m.last().proposals[m.last().best].time_to_collision, inf);
        EXPECT_FALSE(m.last().emergency_brake);
    }
    const pdm_closed_config c;
    EXPECT_TRUE(hype::sim::pdm_emergency_brake_engages(2.0, 5.0, c));
    EXPECT_TRUE(hype::sim::pdm_emergency_brake_engages(0.0, 0.0, c));
    EXPECT_FALSE(hype::sim::pdm_emergency_brake_engages(2.1, 5.0, c));
    EXPECT_FALSE(hype::sim::pdm_emergency_brake_engages(2.0, 5.01, c));
    EXPECT_FALSE(hype::sim::pdm_emergency_brake_engages(inf, 1.0, c));
}

TEST(PdmClosed, EmergencyBrakeVelocityKnownAnswers) {
    const pdm_closed_config c;
    EXPECT_NEAR(hype::sim::pdm_emergency_brake_velocity(3.0, 0.0, c), 1.1 * (3.0 - 4.05), 1e-12);  // -30 clipped to -4.05
    EXPECT_NEAR(hype::sim::pdm_emergency_brake_velocity(5.0, 1.0, c), 1.1 * 0.95, 1e-12);
    EXPECT_NEAR(hype::sim::pdm_emergency_brake_velocity(0.3, 0.0, c), 1.1 * (0.3 - 3.0), 1e-12);  // -3 inside the clip
    EXPECT_NEAR(hype::sim::pdm_emergency_brake_velocity(0.1, 0.5, c), -4.0 * 0.1 - 0.5, 1e-12);    // PD branch
    EXPECT_NEAR(hype::sim::pdm_emergency_brake_velocity(0.2, -10.0, c), 2.40, 1e-12);              // clipped above
    EXPECT_NEAR(hype::sim::pdm_emergency_brake_velocity(0.0, 10.0, c), -4.05, 1e-12);              // clipped below
}

// --- the scorer's arithmetic -----------------------------------------------------------------------

pdm_proposal_score proposal(double coll, double drive, double dir, double raw, double ttc, double comfort) {
    pdm_proposal_score p;
    p.no_collision = coll;
    p.drivable_area = drive;
    p.driving_direction = dir;
    p.progress_raw = raw;
    p.ttc = ttc;
    p.comfort = comfort;
    return p;
}

TEST(PdmScorer, WeightedAverageTimesMultipliersWithProgressOverTheBest) {
    std::vector<pdm_proposal_score> p{proposal(1, 1, 1, 10, 1, 1),     // progress 10 / 10
                                      proposal(1, 1, 0.5, 8, 1, 0),    // (8 x 0.5) / 10
                                      proposal(0, 1, 1, 30, 1, 1),     // zeroed: its 30 m do not count
                                      proposal(0.5, 1, 1, 20, 0, 1),   // (20 x 0.5) / 10
                                      proposal(1, 0, 1, 5, 1, 1)};     // off the drivable area
    hype::sim::pdm_aggregate_scores(p, pdm_closed_config{});
    EXPECT_DOUBLE_EQ(p[0].multiplier, 1.0);
    EXPECT_DOUBLE_EQ(p[1].multiplier, 0.5);
    EXPECT_DOUBLE_EQ(p[2].multiplier, 0.0);
    EXPECT_DOUBLE_EQ(p[3].multiplier, 0.5);
    EXPECT_DOUBLE_EQ(p[4].multiplier, 0.0);
    EXPECT_DOUBLE_EQ(p[0].progress, 1.0);
    EXPECT_DOUBLE_EQ(p[1].progress, 0.4);
    EXPECT_DOUBLE_EQ(p[2].progress, 0.0);
    EXPECT_DOUBLE_EQ(p[3].progress, 1.0);
    EXPECT_DOUBLE_EQ(p[0].score, 1.0);                                  // (5 + 5 + 2) / 12
    EXPECT_DOUBLE_EQ(p[1].score, 0.5 * (5.0 * 0.4 + 5.0) / 12.0);       // 0.291666...
    EXPECT_DOUBLE_EQ(p[2].score, 0.0);
    EXPECT_DOUBLE_EQ(p[3].score, 0.5 * (5.0 + 2.0) / 12.0);
    EXPECT_DOUBLE_EQ(p[4].score, 0.0);
    EXPECT_EQ(hype::sim::pdm_best_proposal(p), 0u);
    // Other weights.
    pdm_closed_config w;
    w.weight_progress = 1.0;
    w.weight_ttc = 0.0;
    w.weight_comfort = 3.0;
    std::vector<pdm_proposal_score> q{proposal(1, 1, 1, 4, 0, 1), proposal(1, 1, 1, 2, 1, 0)};
    hype::sim::pdm_aggregate_scores(q, w);
    EXPECT_DOUBLE_EQ(q[0].score, (1.0 + 3.0) / 4.0);
    EXPECT_DOUBLE_EQ(q[1].score, 0.5 / 4.0);
}

TEST(PdmScorer, ProgressIsOneForAllWhenTheBestIsAtMostATenthOfAMetre) {
    std::vector<pdm_proposal_score> p{proposal(1, 1, 1, 0.1, 1, 1), proposal(1, 1, 1, 0.02, 0, 1),
                                      proposal(0, 1, 1, 0.05, 1, 1), proposal(1, 1, 0.5, 0.0, 1, 1)};
    hype::sim::pdm_aggregate_scores(p, pdm_closed_config{});
    EXPECT_DOUBLE_EQ(p[0].progress, 1.0);  // best = 0.1: not above the threshold
    EXPECT_DOUBLE_EQ(p[1].progress, 1.0);
    EXPECT_DOUBLE_EQ(p[2].progress, 0.0);  // zeroed by its multiplier
    EXPECT_DOUBLE_EQ(p[3].progress, 1.0);
    EXPECT_DOUBLE_EQ(p[1].score, 7.0 / 12.0);
    EXPECT_DOUBLE_EQ(p[3].score, 0.5);
    // A long but zeroed proposal does not count towards the best.
    std::vector<pdm_proposal_score> q{proposal(0, 1, 1, 50.0, 1, 1), proposal(1, 1, 1, 0.05, 1, 1)};
    hype::sim::pdm_aggregate_scores(q, pdm_closed_config{});
    EXPECT_DOUBLE_EQ(q[0].progress, 0.0);
    EXPECT_DOUBLE_EQ(q[1].progress, 1.0);
    // Just above the threshold: normalized.
    std::vector<pdm_proposal_score> r{proposal(1, 1, 1, 0.2, 1, 1), proposal(1, 1, 1, 0.05, 1, 1)};
    hype::sim::pdm_aggregate_scores(r, pdm_closed_config{});
    EXPECT_DOUBLE_EQ(r[1].progress, 0.25);
}

TEST(PdmScorer, BestIsTheFirstMaximum) {
    std::vector<pdm_proposal_score> p(4);
    p[1].score = p[3].score = 0.7;
    p[2].score = 0.2;
    EXPECT_EQ(hype::sim::pdm_best_proposal(p), 1u);
    std::vector<pdm_proposal_score> zeros(3);
    EXPECT_EQ(hype::sim::pdm_best_proposal(zeros), 0u);
    EXPECT_THROW((void)hype::sim::pdm_best_proposal({}), hype::invalid_argument);
}

TEST(PdmScorer, DrivingDirectionSumsContiguousOncomingStretches) {
    const pdm_closed_config c;
    using bytes = std::vector<unsigned char>;
    const std::vector<double> d{0.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    EXPECT_EQ(hype::sim::pdm_driving_direction_score(d, bytes(10, 0), c), 1.0);
    EXPECT_EQ(hype::sim::pdm_driving_direction_score(d, bytes{0, 1, 1, 1, 0, 0, 0, 0, 0, 0}, c), 1.0);  // 1.5 m
    EXPECT_EQ(hype::sim::pdm_driving_direction_score(d, bytes{0, 1, 1, 1, 1, 0, 0, 0, 0, 0}, c), 0.5);  // 2.0 m
    EXPECT_EQ(hype::sim::pdm_driving_direction_score(d, bytes{0, 1, 1, 1, 0, 1, 1, 1, 0, 0}, c), 1.0);  // 1.5 + 1.5, split
    EXPECT_EQ(hype::sim::pdm_driving_direction_score(d, bytes{1, 1, 1, 1, 1, 1, 1, 1, 1, 1}, c), 0.5);  // 4.5 m
    const std::vector<double> far{0.0, 2.0, 2.0, 2.0};
    EXPECT_EQ(hype::sim::pdm_driving_direction_score(far, bytes{0, 1, 1, 1}, c), 0.0);  // 6.0 m
    EXPECT_EQ(hype::sim::pdm_driving_direction_score(far, bytes{0, 1, 1, 0}, c), 0.5);  // 4.0 m
    EXPECT_THROW((void)hype::sim::pdm_driving_direction_score(far, bytes{0, 1}, c), hype::invalid_argument);
}

TEST(PdmScorer, CollisionFactorByClass) {
    const pdm_closed_config c;
    EXPECT_EQ(hype::sim::pdm_collision_factor(hype::agent_class::car, c), 0.0);
    EXPECT_EQ(hype::sim::pdm_collision_factor(hype::agent_class::pedestrian, c), 0.0);
    EXPECT_EQ(hype::sim::pdm_collision_factor(hype::agent_class::bicycle, c), 0.0);
    EXPECT_EQ(hype::sim::pdm_collision_factor(hype::agent_class::motorcycle, c), 0.0);
    EXPECT_EQ(hype::sim::pdm_collision_factor(hype::agent_class::other, c), 0.5);
}

TEST(PdmScorer, AStaticObjectCollisionHalvesTheMultiplier) {
    // A stopped `other` object 1 m ahead: every proposal hits it (at fault: a stopped track) -> 0.5.
    hype::scene sc = road_with_ego(1, 6.0);
    hype::agent cone = hype_test::constant_speed_agent(2, ego_x(sc) + 2.25 + 1.0 + 0.5, 0.0, 0.0, 200, 1.0, 1.0);
    cone.cls = hype::agent_class::other;
    sc.agents.push_back(cone);
    pdm_closed_method m;
    (void)m.plan(ego_case_at(sc), lane_route(sc));
    for (std::size_t k = 0; k < 5; ++k) {
        EXPECT_EQ(m.last().proposals[k].no_collision, 0.5) << k;
        EXPECT_LT(m.last().proposals[k].time_to_collision, 2.0) << k;
    }
}

// The comfort check equals hype::savgol_filter's signals under PDM's windows.
TEST(PdmScorer, ComfortMatchesTheSavgolReference) {
    const pdm_closed_config c;
    hype::sim::pdm_comfort comfort(c);
    ASSERT_EQ(comfort.samples(), 41u);
    std::vector<double> a(41), h(41);
    const auto check = [&](double amp, double yaw) {
        for (std::size_t i = 0; i < 41; ++i) {
            const double t = 0.1 * static_cast<double>(i);
            a[i] = amp * std::sin(1.3 * t) + 0.2 * t;
            h[i] = 3.0 + yaw * t * t;  // wraps past pi
        }
        const auto r = comfort.evaluate(a, h);
        const std::vector<double> lon = hype::savgol_filter(a, 41, 2);
        std::vector<double> mag(41), unwrapped(41);
        for (std::size_t i = 0; i < 41; ++i) mag[i] = std::abs(a[i]);
        unwrapped[0] = h[0];
        for (std::size_t i = 1; i < 41; ++i) unwrapped[i] = unwrapped[i - 1] + hype::wrap_angle(h[i] - h[i - 1]);
        const std::vector<double> jerk = hype::savgol_filter(hype::savgol_filter(mag, 8, 2), 41, 2, 1, 0.1);
        const std::vector<double> lon_jerk = hype::savgol_filter(hype::savgol_filter(a, 8, 2), 41, 2, 1, 0.1);
        const std::vector<double> yr = hype::savgol_filter(unwrapped, 5, 2, 1, 0.1);
        const std::vector<double> ya = hype::savgol_filter(unwrapped, 5, 3, 2, 0.1);
        const auto maxabs = [](const std::vector<double>& v) {
            double m = 0.0;
            for (double x : v) m = std::max(m, std::abs(x));
            return m;
        };
        EXPECT_EQ(r.lon_accel, *std::min_element(lon.begin(), lon.end()) > -4.05 && *std::max_element(lon.begin(), lon.end()) < 2.40);
        EXPECT_EQ(r.jerk, maxabs(jerk) < 8.37);
        EXPECT_EQ(r.lon_jerk, maxabs(lon_jerk) < 4.13);
        EXPECT_EQ(r.yaw_rate, maxabs(yr) < 0.95);
        EXPECT_EQ(r.yaw_accel, maxabs(ya) < 1.93);
        EXPECT_TRUE(r.lat_accel);
        return r;
    };
    EXPECT_TRUE(check(0.5, 0.05).all());
    const auto hard = check(3.0, 0.4);  // fast yaw and oscillating acceleration
    EXPECT_FALSE(hard.yaw_rate);
    EXPECT_FALSE(hard.lon_jerk);
    (void)check(2.0, 0.2);
    // Constant signals against the bounds.
    std::fill(h.begin(), h.end(), 0.0);
    std::fill(a.begin(), a.end(), 2.39);
    EXPECT_TRUE(comfort.evaluate(a, h).lon_accel);
    std::fill(a.begin(), a.end(), 2.40);
    EXPECT_FALSE(comfort.evaluate(a, h).lon_accel);
    std::fill(a.begin(), a.end(), -4.05);
    EXPECT_FALSE(comfort.evaluate(a, h).lon_accel);
    for (std::size_t i = 0; i < 41; ++i) h[i] = 0.9 * 0.1 * static_cast<double>(i);
    EXPECT_TRUE(comfort.evaluate(std::vector<double>(41, 0.0), h).yaw_rate);
    for (std::size_t i = 0; i < 41; ++i) h[i] = 1.0 * 0.1 * static_cast<double>(i);
    EXPECT_FALSE(comfort.evaluate(std::vector<double>(41, 0.0), h).yaw_rate);
    // A weave of 0.4 rad at 3 rad/s peaks at 1.2 rad/s: the 5-sample yaw-rate window sees it (a fit
    // over the whole 4 s would smooth it away below 0.95 rad/s).
    for (std::size_t i = 0; i < 41; ++i) h[i] = 0.4 * std::sin(3.0 * 0.1 * static_cast<double>(i));
    const std::vector<double> yr = hype::savgol_filter(h, 5, 2, 1, 0.1), smooth = hype::savgol_filter(h, 41, 2, 1, 0.1);
    ASSERT_GT(*std::max_element(yr.begin(), yr.end()), 0.95);
    ASSERT_LT(std::max(*std::max_element(smooth.begin(), smooth.end()), -*std::min_element(smooth.begin(), smooth.end())), 0.95);
    EXPECT_FALSE(comfort.evaluate(std::vector<double>(41, 0.0), h).yaw_rate);
    EXPECT_THROW((void)comfort.evaluate(std::vector<double>(40, 0.0), h), hype::invalid_argument);
}

// --- errors, determinism, allocation --------------------------------------------------------------

TEST(PdmClosed, InvalidConfigNamesTheField) {
    const auto message = [](const pdm_closed_config& c) -> std::string {
        try {
            c.validate();
        } catch (const hype::invalid_argument& e) {
            return e.what();
        }
        return "";
    };
    EXPECT_EQ(message(pdm_closed_config{}), "");
    pdm_closed_config c;
    c.speed_limit_fractions.clear();
    EXPECT_NE(message(c).find("speed_limit_fractions"), std::string::npos);
    c = {};
    c.speed_limit_fractions = {0.5, 0.0};
    EXPECT_NE(message(c).find("speed_limit_fractions"), std::string::npos);
    c = {};
    c.lateral_offsets = {0.0, std::nan("")};
    EXPECT_NE(message(c).find("lateral_offsets"), std::string::npos);
    c = {};
    c.idm_min_gap = 0.0;
    EXPECT_NE(message(c).find("idm_min_gap"), std::string::npos);
    c = {};
    c.idm_decel_max = -3.0;
    EXPECT_NE(message(c).find("idm_decel_max"), std::string::npos);
    c = {};
    c.fallback_target_velocity = std::nan("");
    EXPECT_NE(message(c).find("fallback_target_velocity"), std::string::npos);
    c = {};
    c.trajectory_poses = 30;
    EXPECT_NE(message(c).find("trajectory_poses"), std::string::npos);
    c = {};
    c.proposal_poses = 2;
    EXPECT_NE(message(c).find("proposal_poses"), std::string::npos);
    c = {};
    c.dt = 0.05;  // the controller steps at 0.1 s
    EXPECT_NE(message(c).find("dt"), std::string::npos);
    c = {};
    c.map_radius = 0.0;
    EXPECT_NE(message(c).find("map_radius"), std::string::npos);
    c = {};
    c.weight_progress = c.weight_ttc = c.weight_comfort = 0.0;
    EXPECT_NE(message(c).find("weight"), std::string::npos);
    c = {};
    c.static_object_collision_score = 1.5;
    EXPECT_NE(message(c).find("static_object_collision_score"), std::string::npos);
    c = {};
    c.emergency_min_accel = 3.0;
    EXPECT_NE(message(c).find("emergency_min_accel"), std::string::npos);
    c = {};
    c.leader_update_interval = 0;
    EXPECT_NE(message(c).find("leader_update_interval"), std::string::npos);
    c = {};
    c.controller.tracker.r_lateral = 0.0;
    EXPECT_NE(message(c).find("r_lateral"), std::string::npos);
    c = {};
    c.max_vehicles = -1;
    EXPECT_NE(message(c).find("max_vehicles"), std::string::npos);
    c = {};
    c.yaw_accel_poly = 5;
    EXPECT_NE(message(c).find("yaw_accel_poly"), std::string::npos);
    c = {};
    c.idm_min_gap = -1.0;
    EXPECT_THROW((void)pdm_closed_method(c), hype::invalid_argument);
}

TEST(PdmClosed, InvalidInputThrows) {
    const hype::scene sc = road_with_ego(1, 5.0);
    const hype::route rt = lane_route(sc);
    pdm_closed_method m;
    EXPECT_THROW((void)m.plan(hype::planning_case{}, rt), hype::invalid_argument);
    EXPECT_THROW((void)m.plan(ego_case_at(sc), hype::route{}), hype::invalid_argument);
    hype::route nan_route = rt;
    nan_route.centerline[1].x() = std::nan("");
    EXPECT_THROW((void)m.plan(ego_case_at(sc), nan_route), hype::invalid_argument);
    hype::planning_case c = ego_case_at(sc);
    c.history.back().speed = std::nan("");
    try {
        (void)m.plan(c, rt);
        ADD_FAILURE() << "a NaN ego speed was accepted";
    } catch (const hype::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("NaN"), std::string::npos) << e.what();
    }
    c = ego_case_at(sc);
    c.history.clear();
    EXPECT_THROW((void)m.plan(c, rt), hype::invalid_argument);
    hype::scene bad = road_with_ego(1, 5.0);
    bad.agents.push_back(hype_test::constant_speed_agent(2, 20.0, 0.0, 1.0, 200));
    bad.agents.back().track[10].x = std::nan("");
    EXPECT_THROW((void)m.plan(ego_case_at(bad), rt), hype::invalid_argument);
    // A good case still plans after the errors.
    EXPECT_EQ(m.plan(ego_case_at(sc), rt).plan.states.size(), 81u);
}

TEST(PdmClosed, DeterministicAndAllocationFreeAfterTheFirstCycle) {
    hype::scene sc = road_with_ego(2, 8.0);
    sc.agents.push_back(hype_test::constant_speed_agent(2, ego_x(sc) + 30.0, 0.0, 3.0, 200));
    sc.agents.push_back(hype_test::constant_speed_agent(3, ego_x(sc) + 10.0, 3.5, 9.0, 200));
    const hype::route rt = lane_route(sc);
    const hype::planning_case c10 = ego_case_at(sc, 10), c11 = ego_case_at(sc, 11);
    pdm_closed_method a, b;
    const auto pa = a.plan(c10, rt), pb = b.plan(c10, rt);
    ASSERT_EQ(pa.plan.states.size(), pb.plan.states.size());
    for (std::size_t t = 0; t < pa.plan.states.size(); ++t) EXPECT_EQ(pa.plan.states[t], pb.plan.states[t]) << t;
    EXPECT_EQ(a.last().best, b.last().best);
    long count = 0;
    {
        hype_test::allocation_scope scope;
        const auto q = a.plan(c11, rt);
        count = scope.count();
        EXPECT_EQ(q.plan.states.size(), 81u);
    }
    EXPECT_EQ(count, 1) << "one allocation: the returned states";
}

// A one-lane road with the ego at 5 m/s and car 2 driving beside it at the same speed, `gap` m ahead of
// the ego's start (2 m: overlapping the ego's box).
hype::scene road_with_car_ahead(double gap) {
    hype::scene sc = road_with_ego(1, 5.0);
    sc.agents.push_back(hype_test::constant_speed_agent(2, sc.agents[0].track[0].x + gap, 0.0, 5.0, 200));
    return sc;
}

TEST(PdmClosed, CollidedTracksAreIgnoredForTheRestOfTheEpisode) {
    // A car overlapping the ego now joins the collided list and is no obstacle from then on.
    const hype::scene sc = road_with_car_ahead(2.0);
    const hype::route rt = lane_route(sc);
    pdm_closed_method m;
    (void)m.plan(ego_case_at(sc, 10), rt);
    EXPECT_EQ(m.last().collided_tracks, 1u);
    EXPECT_EQ(m.last().objects, 0u);
    (void)m.plan(ego_case_at(sc, 11), rt);
    EXPECT_EQ(m.last().collided_tracks, 1u);
    // Another episode (a step that does not follow) starts a new list.
    const hype::scene far = road_with_car_ahead(20.0);
    (void)m.plan(ego_case_at(far, 10), rt);
    EXPECT_EQ(m.last().collided_tracks, 0u);
    EXPECT_EQ(m.last().objects, 1u);
}

// reset() starts a new episode even where the next case continues the last one (the same ego, the next
// step): the collided list is forgotten, and the car overlapping the ego is seen again at once.
TEST(PdmClosed, ResetForgetsTheCollidedTracks) {
    const hype::scene sc = road_with_car_ahead(2.0);
    const hype::route rt = lane_route(sc);
    pdm_closed_method m;
    (void)m.plan(ego_case_at(sc, 10), rt);
    EXPECT_EQ(m.last().collided_tracks, 1u);
    m.reset(sc, 0);
    EXPECT_EQ(m.last().collided_tracks, 1u) << "last() is the last plan's";
    (void)m.plan(ego_case_at(sc, 11), rt);
    EXPECT_EQ(m.last().collided_tracks, 1u) << "the overlap joins the new list";
    // Without the reset, the same continuation keeps the list (and the car stays ignored).
    pdm_closed_method kept;
    (void)kept.plan(ego_case_at(sc, 10), rt);
    (void)kept.plan(ego_case_at(sc, 11), rt);
    EXPECT_EQ(kept.last().collided_tracks, 1u);
    EXPECT_EQ(kept.last().objects, 0u);
    // A far car: after a reset the list is empty.
    const hype::scene far = road_with_car_ahead(20.0);
    kept.reset(far, 0);
    (void)kept.plan(ego_case_at(far, 12), rt);
    EXPECT_EQ(kept.last().collided_tracks, 0u);
    EXPECT_EQ(kept.last().objects, 1u);
}

TEST(PdmClosed, ObjectsBeyondTheMapRadiusAreLeftOut) {
    hype::scene sc = road_with_ego(1, 5.0);
    sc.agents.push_back(hype_test::constant_speed_agent(2, ego_x(sc) + 49.0, 0.0, 0.0, 200));
    sc.agents.push_back(hype_test::constant_speed_agent(3, ego_x(sc) + 51.0, 0.0, 0.0, 200));
    pdm_closed_method m;
    (void)m.plan(ego_case_at(sc), lane_route(sc));
    EXPECT_EQ(m.last().objects, 1u);
    pdm_closed_config cfg;
    cfg.max_vehicles = 0;
    pdm_closed_method none(cfg);
    (void)none.plan(ego_case_at(sc), lane_route(sc));
    EXPECT_EQ(none.last().objects, 0u);
}

// --- closed loop on a recorded scene -------------------------------------------------------------

#ifdef HYPE_PDM_TEST_IO
TEST(PdmClosed, ClosedLoopOnLankershimDoesNotFailAndIsCollisionFreeWhereLogReplayIs) {
    const hype::scene sc = hype::io::read_commonroad(std::string(HYPE_TEST_DATA_DIR) + "/commonroad/USA_Lanker-1_1_T-1.xml");
    const hype::sim::simulation_config cfg = hype_test::bundled_scene_simulation();
    hype::sim::simulator sim(cfg);
    const auto eps = hype::sim::find_episodes(sc, cfg.rule);
    ASSERT_GE(eps.size(), 5u);
    hype::sim::log_replay_method replay;
    pdm_closed_method pdm;
    double sum_pdm = 0.0, sum_replay = 0.0;
    std::size_t both_clean = 0;
    for (const auto& ep : eps) {
        const auto rr = sim.run(sc, ep, replay);
        const auto rp = sim.run(sc, ep, pdm);
        ASSERT_FALSE(rr.failed) << rr.error;
        ASSERT_FALSE(rp.failed) << rp.error;
        sum_pdm += rp.report.score;
        sum_replay += rr.report.score;
        if (rr.report.collisions.score == 1.0) {
            EXPECT_EQ(rp.report.collisions.score, 1.0) << "episode of agent " << rp.ego_id;
            ++both_clean;
        }
        EXPECT_GT(rp.report.progress.ratio, 0.3) << "episode of agent " << rp.ego_id;
    }
    const double n = static_cast<double>(eps.size());
    std::printf("Lankershim, %zu episodes of 2-3 s: mean score pdm-closed %.3f, log replay %.3f\n", eps.size(), sum_pdm / n,
                sum_replay / n);
    EXPECT_GT(both_clean, 0u);
    EXPECT_GT(sum_pdm / n, 0.5);
}
#else
TEST(PdmClosed, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
