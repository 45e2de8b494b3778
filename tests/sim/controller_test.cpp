// Known answers for nuPlan's two-stage controller (LQR tracker + lagged kinematic bicycle) and measured
// closed-loop tracking bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <hype/dynamics/kinematic_bicycle.hpp>
#include <hype/sim/controller.hpp>

namespace {

using hype::pose2;
using hype::reference_poses;
using hype::sim_ego_state;
using hype::tracker_command;

constexpr double dt = 0.1;

// Poses along +x at a constant speed, starting at x0.
std::vector<pose2> straight(double v, std::size_t n, double x0 = 0.0) {
    std::vector<pose2> p(n);
    for (std::size_t k = 0; k < n; ++k) p[k] = {x0 + v * dt * static_cast<double>(k), 0.0, 0.0};
    return p;
}

// Closed loop on a long reference: at step k the controller sees poses k .. k + window - 1.
struct closed_loop {
    hype::two_stage_controller controller;
    std::vector<sim_ego_state> states;

    void run(const std::vector<pose2>& global, sim_ego_state s, std::size_t steps, std::size_t window = 31) {
        states.assign(1, s);
        for (std::size_t k = 0; k < steps; ++k) {
            const std::size_t len = std::min(window, global.size() - k);
            s = controller.step(s, reference_poses{std::span<const pose2>(global.data() + k, len), dt});
            states.push_back(s);
        }
    }
};

TEST(SimController, LongitudinalOneStepLqrOnNumbers) {
    hype::lqr_tracker tracker;  // nuPlan's constants
    const auto ref = straight(8.0, 31);
    const sim_ego_state s{0.0, 0.0, 0.0, 5.0, 0.0, 0.0};
    const tracker_command u = tracker.command(s, {ref, dt});
    // a = q N dt (v_ref - v_0) / (q (N dt)^2 + r) = 10 * 1 * 3 / (10 + 1)
    EXPECT_NEAR(tracker.last().reference_velocity, 8.0, 1e-9);
    EXPECT_NEAR(u.accel, 30.0 / 11.0, 1e-9);
    EXPECT_NEAR(u.steer_rate, 0.0, 1e-12);
    EXPECT_FALSE(tracker.last().stopping);

    // A forward-Euler accelerating reference (displacement v_i dt, v_i = 5 + i dt * 1 m/s^2) is fitted
    // exactly (no jerk), so the reference speed at N dt = 1 s is 6 m/s.
    std::vector<pose2> acc(31);
    double x = 0.0;
    for (std::size_t i = 0; i < acc.size(); ++i) {
        acc[i] = {x, 0.0, 0.0};
        x += (5.0 + dt * static_cast<double>(i)) * dt;
    }
    const sim_ego_state slow{0.0, 0.0, 0.0, 4.0, 0.0, 0.0};
    const tracker_command ua = tracker.command(slow, {acc, dt});
    const auto vp = tracker.velocity_profile();
    ASSERT_EQ(vp.size(), 30u);
    for (std::size_t i = 0; i < vp.size(); ++i) EXPECT_NEAR(vp[i], 5.0 + dt * static_cast<double>(i), 1e-9) << i;
    EXPECT_NEAR(tracker.last().reference_velocity, 6.0, 1e-9);
    EXPECT_NEAR(ua.accel, 10.0 * 2.0 / 11.0, 1e-9);
}

TEST(SimController, TheKeptSpeedFitFactorsGiveAFreshTrackersAnswer) {
    // The tracker keeps the speed fit's Cholesky factor per reference length and dt. A tracker that has
    // seen other lengths and another dt answers exactly as a fresh one, for every length and both dts.
    std::vector<pose2> acc(41);
    double x = 0.0;
    for (std::size_t i = 0; i < acc.size(); ++i) {
        acc[i] = {x, 0.1 * x, 0.05 * static_cast<double>(i)};
        x += (5.0 + 0.3 * static_cast<double>(i) * dt) * dt;
    }
    const sim_ego_state s{0.0, 0.2, 0.01, 5.5, 0.1, 0.0};
    hype::lqr_tracker warm;
    for (const double step : {dt, 0.2, dt}) {
        for (std::size_t n : {41u, 3u, 17u, 41u, 2u, 17u}) {
            const reference_poses ref{std::span<const pose2>(acc.data(), n), step};
            hype::lqr_tracker fresh;
            const tracker_command a = warm.command(s, ref), b = fresh.command(s, ref);
            EXPECT_EQ(a.accel, b.accel) << n << " poses, dt " << step;
            EXPECT_EQ(a.steer_rate, b.steer_rate) << n << " poses, dt " << step;
            ASSERT_EQ(warm.velocity_profile().size(), n - 1);
            EXPECT_TRUE(std::equal(warm.velocity_profile().begin(), warm.velocity_profile().end(),
                                   fresh.velocity_profile().begin()));
        }
    }
}

TEST(SimController, CurvatureFitOfACircle) {
    hype::lqr_tracker tracker;
    const double r = 50.0, v = 10.0;
    std::vector<pose2> ref(31);
    for (std::size_t k = 0; k < ref.size(); ++k) {
        const double th = v * dt * static_cast<double>(k) / r;
        ref[k] = {r * std::sin(th), r - r * std::cos(th), th};
    }
    (void)tracker.command({0.0, 0.0, 0.0, v, 0.0, 0.0}, {ref, dt});
    for (const double kappa : tracker.curvature_profile()) EXPECT_NEAR(kappa, 1.0 / r, 1e-4);
    for (const double vi : tracker.velocity_profile()) EXPECT_NEAR(vi, v, 1e-3);
}

TEST(SimController, StoppingPController) {
    hype::lqr_tracker tracker;
    const std::vector<pose2> stopped(31, pose2{3.0, 4.0, 0.5});
    const sim_ego_state s{3.0, 4.0, 0.5, 0.15, 0.0, 0.1};
    const tracker_command u = tracker.command(s, {stopped, dt});
    EXPECT_TRUE(tracker.last().stopping);
    EXPECT_NEAR(tracker.last().reference_velocity, 0.0, 1e-12);
    EXPECT_NEAR(u.accel, -0.5 * 0.15, 1e-12);
    EXPECT_EQ(u.steer_rate, 0.0);
    // A creeping reference: a = -k (v - v_ref).
    const auto creep = straight(0.1, 31);
    const tracker_command uc = tracker.command({0.0, 0.0, 0.0, 0.15, 0.0, 0.0}, {creep, dt});
    EXPECT_TRUE(tracker.last().stopping);
    EXPECT_NEAR(uc.accel, -0.5 * (0.15 - 0.1), 1e-9);
    // Above the stopping velocity the LQR answers.
    const tracker_command ul = tracker.command({0.0, 0.0, 0.0, 0.25, 0.0, 0.0}, {creep, dt});
    EXPECT_FALSE(tracker.last().stopping);
    EXPECT_NEAR(ul.accel, 10.0 * (0.1 - 0.25) / 11.0, 1e-9);
}

TEST(SimController, BicycleLagsKnownAnswers) {
    const hype::lagged_bicycle bike;  // nuPlan's: tau_acc 0.2, tau_steer 0.05, pi/3, Pacifica
    // Acceleration: backward-Euler lag, accel_k = a_cmd (1 - (tau / (tau + dt))^k) = 2 (1 - (2/3)^k).
    sim_ego_state s{0.0, 0.0, 0.0, 10.0, 0.0, 0.0};
    double speed = 10.0, x = 0.0;
    for (int k = 1; k <= 10; ++k) {
        x += speed * dt;
        s = bike.step(s, {2.0, 0.0}, dt);
        const double a = 2.0 * (1.0 - std::pow(2.0 / 3.0, k));
        speed += a * dt;
        EXPECT_NEAR(s.accel, a, 1e-12) << k;
        EXPECT_NEAR(s.speed, speed, 1e-12) << k;
        EXPECT_NEAR(s.x, x, 1e-12) << k;
        EXPECT_EQ(s.y, 0.0);
    }
    // Steering: the rate command targets delta + u dt, lagged by dt / (dt + tau_steer) = 2/3 per step.
    sim_ego_state t{};
    for (int k = 1; k <= 5; ++k) {
        t = bike.step(t, {0.0, 0.5}, dt);
        EXPECT_NEAR(t.steer, k * (2.0 / 3.0) * 0.5 * dt, 1e-12) << k;
    }
    // One step by hand: the pose moves with the speed, heading and steering angle before the step.
    const sim_ego_state a{1.0, 2.0, 0.3, 5.0, 0.5, 0.2};
    const sim_ego_state b = bike.step(a, {1.5, 0.4}, dt);
    const double accel = 0.5 + (1.0 / 3.0) * (1.5 - 0.5);
    EXPECT_NEAR(b.x, 1.0 + 5.0 * std::cos(0.3) * dt, 1e-12);
    EXPECT_NEAR(b.y, 2.0 + 5.0 * std::sin(0.3) * dt, 1e-12);
    EXPECT_NEAR(b.heading, 0.3 + 5.0 * std::tan(0.2) / hype::pacifica_wheelbase * dt, 1e-12);
    EXPECT_NEAR(b.speed, 5.0 + accel * dt, 1e-12);
    EXPECT_NEAR(b.accel, accel, 1e-12);
    EXPECT_NEAR(b.steer, 0.2 + (2.0 / 3.0) * 0.4 * dt, 1e-12);
    // Limits: the speed stops at 0, the steering angle at pi/3.
    const sim_ego_state c = bike.step({0.0, 0.0, 0.0, 0.1, -5.0, 1.0}, {-5.0, 10.0}, dt);
    EXPECT_EQ(c.speed, 0.0);
    EXPECT_NEAR(c.steer, std::numbers::pi / 3, 1e-15);
}

TEST(SimController, StraightLineConverges) {
    closed_loop loop;
    const auto ref = straight(10.0, 400);
    loop.run(ref, {0.0, 0.0, 0.0, 9.0, 0.0, 0.0}, 30);
    const sim_ego_state& end = loop.states.back();
    EXPECT_LT(std::abs(end.speed - 10.0), 0.05);  // measured 0.0302 (from 1 m/s below)
    for (const auto& s : loop.states) {
        EXPECT_EQ(s.y, 0.0);
        EXPECT_EQ(s.heading, 0.0);
    }
}

TEST(SimController, LateralOffsetDecaysWithoutOvershoot) {
    closed_loop loop;
    const auto ref = straight(10.0, 400);
    loop.run(ref, {0.0, 1.0, 0.0, 10.0, 0.0, 0.0}, 150);
    double min_y = 1.0, y5 = 0.0, max_y = 0.0;
    for (std::size_t k = 0; k < loop.states.size(); ++k) {
        min_y = std::min(min_y, loop.states[k].y);
        max_y = std::max(max_y, loop.states[k].y);
        if (k == 50) y5 = loop.states[k].y;
    }
    // Measured with nuPlan's weights: overshoot 0.2145 m (q_heading_error 1 gives 0.29), 0.132 m left at
    // 5 s, 0.0021 m at 15 s; the offset never grows (max y 1).
    EXPECT_LT(-min_y, 0.25);
    EXPECT_LE(max_y, 1.0);
    EXPECT_LT(std::abs(y5), 0.16);
    EXPECT_LT(std::abs(loop.states.back().y), 0.01);
}

TEST(SimController, CircleKeepsLateralErrorSmall) {
    closed_loop loop;
    const double r = 50.0, v = 10.0;
    std::vector<pose2> ref(200);
    for (std::size_t k = 0; k < ref.size(); ++k) {
        const double th = v * dt * static_cast<double>(k) / r;
        ref[k] = {r * std::sin(th), r - r * std::cos(th), th};
    }
    loop.run(ref, {0.0, 0.0, 0.0, v, 0.0, std::atan(hype::pacifica_wheelbase / r)}, 150);
    double worst = 0.0, worst_speed = 0.0;
    for (const auto& s : loop.states) {
        worst = std::max(worst, std::abs(std::hypot(s.x, s.y - r) - r));
        worst_speed = std::max(worst_speed, std::abs(s.speed - v));
    }
    EXPECT_LT(worst, 0.17);         // measured 0.1423 m over 15 s on R = 50 m at 10 m/s
    EXPECT_LT(worst_speed, 0.005);  // measured 0.00067 m/s
}

TEST(SimController, FollowsAKinematicBicycleTrajectory) {
    hype::kinematic_bicycle_config bc;
    bc.wheelbase = hype::pacifica_wheelbase;
    bc.rear_to_reference = 0.0;  // the rear axle
    bc.max_jerk = 100.0;
    bc.max_steer_rate = 10.0;
    const hype::kinematic_bicycle model(bc);
    std::vector<hype::control> controls(200);
    for (std::size_t k = 0; k < controls.size(); ++k) {
        const double t = dt * static_cast<double>(k);
        controls[k] = {1.0 * std::sin(0.5 * t), 0.08 * std::sin(0.4 * t)};
    }
    const auto states = hype::simulate(model, hype::ego_state{0.0, 0.0, 0.0, 8.0, 0.0, 0.0},
                                       std::span<const hype::control>(controls), dt);
    std::vector<pose2> ref(states.size());
    for (std::size_t k = 0; k < states.size(); ++k) ref[k] = states[k].pose();
    closed_loop loop;
    loop.run(ref, {0.0, 0.0, 0.0, 8.0, 0.0, 0.0}, 120);
    double worst_pos = 0.0, worst_lat = 0.0, worst_speed = 0.0;
    hype::lqr_tracker probe;
    for (std::size_t k = 0; k < loop.states.size(); ++k) {
        const auto& s = loop.states[k];
        worst_pos = std::max(worst_pos, std::hypot(s.x - ref[k].x, s.y - ref[k].y));
        worst_speed = std::max(worst_speed, std::abs(s.speed - states[k].speed));
        const std::size_t len = std::min<std::size_t>(31, ref.size() - k);
        worst_lat = std::max(
            worst_lat, std::abs(probe.errors(s, {std::span<const pose2>(ref.data() + k, len), dt}).lateral));
    }
    // Measured over 12 s: position 0.833 m (mostly along the path: the speed lags), lateral 0.287 m,
    // speed 0.153 m/s.
    EXPECT_LT(worst_pos, 1.0);
    EXPECT_LT(worst_lat, 0.35);
    EXPECT_LT(worst_speed, 0.2);
}

TEST(SimController, ErrorsSignAndNuPlanMode) {
    hype::lqr_tracker tracker;
    const auto ref = straight(10.0, 31);
    const auto e = tracker.errors({3.05, 0.5, 0.1, 10.0, 0.0, 0.0}, {ref, dt});
    EXPECT_NEAR(e.lateral, 0.5, 1e-12);  // left of the reference is positive
    EXPECT_NEAR(e.heading, 0.1, 1e-12);
    // nuPlan measures against poses[0]; on a 90 degree turn the two differ.
    const std::vector<pose2> turn{{0.0, 0.0, 0.0}, {1.0, 0.0, std::numbers::pi / 2}, {1.0, 1.0, std::numbers::pi / 2}};
    hype::tracker_config c;
    c.errors_at_nearest_point = false;
    const hype::lqr_tracker nuplan(c);
    const sim_ego_state s{1.2, 0.8, std::numbers::pi / 2, 1.0, 0.0, 0.0};
    EXPECT_NEAR(nuplan.errors(s, {turn, dt}).lateral, 0.8, 1e-12);
    EXPECT_NEAR(tracker.errors(s, {turn, dt}).lateral, -0.2, 1e-12);
    // The heading at the nearest point is interpolated between the segment's poses.
    const std::vector<pose2> bend{{0.0, 0.0, 0.0}, {1.0, 0.0, 0.2}};
    EXPECT_NEAR(tracker.errors({0.5, 0.0, 0.1, 1.0, 0.0, 0.0}, {bend, dt}).heading, 0.0, 1e-12);
}

TEST(SimController, GeometryAndConversions) {
    const auto p = hype::vehicle_geometry::pacifica();
    EXPECT_EQ(p.wheelbase, 3.089);
    EXPECT_EQ(p.rear_to_center, 1.461);
    const auto g = hype::vehicle_geometry::scaled_for_box(4.5, 1.8);
    EXPECT_NEAR(g.wheelbase, 3.089 / 5.176 * 4.5, 1e-12);
    EXPECT_NEAR(g.rear_to_center, 1.461 / 5.176 * 4.5, 1e-12);
    EXPECT_EQ(g.width, 1.8);
    const auto cfg = hype::two_stage_controller_config::for_vehicle(g);
    EXPECT_EQ(cfg.tracker.wheelbase, g.wheelbase);
    EXPECT_EQ(cfg.bicycle.wheelbase, g.wheelbase);
    const sim_ego_state s{1.0, 2.0, 0.7, 3.0, 0.4, 0.05};
    const pose2 c = s.center(1.461);
    EXPECT_NEAR(c.x, 1.0 + 1.461 * std::cos(0.7), 1e-12);
    EXPECT_NEAR(c.y, 2.0 + 1.461 * std::sin(0.7), 1e-12);
    const auto back = sim_ego_state::from_ego_state(s.to_ego_state(1.461), 1.461);
    EXPECT_NEAR(back.x, s.x, 1e-12);
    EXPECT_NEAR(back.y, s.y, 1e-12);
    EXPECT_EQ(back.heading, s.heading);
    EXPECT_EQ(back.speed, s.speed);
    EXPECT_EQ(back.steer, s.steer);
}

TEST(SimController, BadInputsThrow) {
    hype::lqr_tracker tracker;
    const auto ref = straight(5.0, 31);
    const sim_ego_state ok{0.0, 0.0, 0.0, 5.0, 0.0, 0.0};
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW((void)tracker.command(ok, {std::span<const pose2>(ref.data(), 1), dt}), hype::invalid_argument);
    EXPECT_THROW((void)tracker.command(ok, {std::span<const pose2>(), dt}), hype::invalid_argument);
    EXPECT_THROW((void)tracker.command(ok, {ref, 0.0}), hype::invalid_argument);
    EXPECT_THROW((void)tracker.command(ok, {ref, -0.1}), hype::invalid_argument);
    EXPECT_THROW((void)tracker.command(ok, {ref, nan}), hype::invalid_argument);
    auto bad = ref;
    bad[7].heading = nan;
    EXPECT_THROW((void)tracker.command(ok, {bad, dt}), hype::invalid_argument);
    EXPECT_THROW((void)tracker.command({nan, 0.0, 0.0, 5.0, 0.0, 0.0}, {ref, dt}), hype::invalid_argument);
    EXPECT_THROW((void)tracker.command({0.0, 0.0, 0.0, -1.0, 0.0, 0.0}, {ref, dt}), hype::invalid_argument);
    EXPECT_NO_THROW((void)tracker.command(ok, {std::span<const pose2>(ref.data(), 2), dt}));

    hype::tracker_config tc;
    tc.tracking_horizon = 1;
    EXPECT_THROW(hype::lqr_tracker{tc}, hype::invalid_argument);
    tc = {};
    tc.r_lateral = 0.0;
    EXPECT_THROW(hype::lqr_tracker{tc}, hype::invalid_argument);
    tc = {};
    tc.q_longitudinal = -1.0;
    EXPECT_THROW(hype::lqr_tracker{tc}, hype::invalid_argument);
    hype::bicycle_lag_config bc;
    bc.tau_acc = 0.0;
    EXPECT_THROW(hype::lagged_bicycle{bc}, hype::invalid_argument);
    bc = {};
    bc.max_steer = 2.0;
    EXPECT_THROW(hype::lagged_bicycle{bc}, hype::invalid_argument);
    const hype::lagged_bicycle bike;
    EXPECT_THROW((void)bike.step(ok, {0.0, 0.0}, 0.0), hype::invalid_argument);
    EXPECT_THROW((void)bike.step(ok, {nan, 0.0}, dt), hype::invalid_argument);
    EXPECT_THROW((void)hype::vehicle_geometry::scaled_for_box(0.0, 1.8), hype::invalid_argument);
    hype::two_stage_controller_config cc;
    cc.bicycle.dt = -1.0;
    EXPECT_THROW(hype::two_stage_controller{cc}, hype::invalid_argument);
}

}  // namespace
