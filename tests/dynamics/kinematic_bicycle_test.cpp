// Known answers for the kinematic bicycle, its limits and its inverse.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <hype/dynamics/controls.hpp>
#include <hype/dynamics/kinematic_bicycle.hpp>

namespace {

using hype::control;
using hype::ego_state;
using hype::kinematic_bicycle;

kinematic_bicycle unlimited(double wheelbase = 2.7, double lr = 0.0) {
    hype::kinematic_bicycle_config p;
    p.wheelbase = wheelbase;
    p.rear_to_reference = lr;
    p.max_jerk = 1e6;
    p.max_steer_rate = 1e6;
    p.accel_min = -100;
    p.accel_max = 100;
    p.max_steer = 1.4;
    return kinematic_bicycle(p);
}

TEST(KinematicBicycle, StraightLineWithConstantAcceleration) {
    const auto m = unlimited();
    ego_state s{1.0, 2.0, std::numbers::pi / 6, 5.0, 0.0, 0.0};
    const control u{2.0, 0.0};
    for (int i = 0; i < 20; ++i) s = m.step(s, u, 0.1);
    const double t = 2.0, d = 5.0 * t + 0.5 * 2.0 * t * t;  // 14 m
    EXPECT_NEAR(s.x, 1.0 + d * std::cos(std::numbers::pi / 6), 1e-9);
    EXPECT_NEAR(s.y, 2.0 + d * std::sin(std::numbers::pi / 6), 1e-9);
    EXPECT_NEAR(s.speed, 9.0, 1e-12);
    EXPECT_NEAR(s.heading, std::numbers::pi / 6, 1e-12);
    EXPECT_DOUBLE_EQ(s.accel, 2.0);
}

TEST(KinematicBicycle, ConstantSteeringTracesTheCircleOfRadiusLOverTanDelta) {
    const double L = 2.7, delta = 0.2;
    const auto m = unlimited(L);
    const double R = L / std::tan(delta);
    ego_state s{0.0, 0.0, 0.0, 7.0, 0.0, delta};
    // Center of the circle: to the left of the start, at (0, R).
    for (int i = 0; i < 300; ++i) {
        s = m.step(s, {0.0, delta}, 0.05);
        ASSERT_NEAR(std::hypot(s.x - 0.0, s.y - R), R, 1e-9) << "step " << i;
    }
    // After a known arc length the heading equals arc / R.
    ego_state q{0.0, 0.0, 0.0, 4.0, 0.0, delta};
    q = m.step(q, {0.0, delta}, 0.5);  // 2 m of arc
    EXPECT_NEAR(q.heading, 2.0 / R, 1e-12);
    EXPECT_NEAR(q.x, R * std::sin(2.0 / R), 1e-12);
    EXPECT_NEAR(q.y, R - R * std::cos(2.0 / R), 1e-12);
}

TEST(KinematicBicycle, OneStepEqualsManySmallSteps) {
    // The closed form is exact for constant controls, so splitting the step changes nothing.
    const auto m = unlimited(2.9, 1.2);
    const ego_state s0{3.0, -1.0, 0.4, 6.0, 1.5, -0.25};
    const control u{1.5, -0.25};
    const ego_state big = m.step(s0, u, 1.0);
    ego_state small = s0;
    for (int i = 0; i < 1000; ++i) small = m.step(small, u, 0.001);
    EXPECT_NEAR(big.x, small.x, 1e-9);
    EXPECT_NEAR(big.y, small.y, 1e-9);
    EXPECT_NEAR(big.heading, small.heading, 1e-12);
    EXPECT_NEAR(big.speed, small.speed, 1e-12);
}

TEST(KinematicBicycle, ReferencePointAheadOfRearAxleMovesOnCircleOfKnownRadius) {
    const double L = 2.8, lr = 1.4, delta = 0.3;
    const auto m = unlimited(L, lr);
    const double beta = std::atan(lr * std::tan(delta) / L);
    const double R = 1.0 / m.curvature(delta);
    EXPECT_NEAR(R, L / (std::tan(delta) * std::cos(beta)), 1e-12);
    // Center is at distance R perpendicular to the velocity direction (heading + beta).
    ego_state s{0.0, 0.0, 0.0, 5.0, 0.0, delta};
    const double cx = -R * std::sin(beta), cy = R * std::cos(beta);
    for (int i = 0; i < 100; ++i) {
        s = m.step(s, {0.0, delta}, 0.1);
        ASSERT_NEAR(std::hypot(s.x - cx, s.y - cy), R, 1e-9);
    }
    EXPECT_NEAR(m.steer_for_curvature(m.curvature(delta)), delta, 1e-12);
}

TEST(KinematicBicycle, StopsAtZeroSpeedInsideTheStep) {
    const auto m = unlimited();
    const ego_state s{0, 0, 0, 2.0, 0, 0};
    const ego_state n = m.step(s, {-4.0, 0.0}, 1.0);  // stops after 0.5 s, 0.5 m
    EXPECT_DOUBLE_EQ(n.speed, 0.0);
    EXPECT_NEAR(n.x, 0.5, 1e-12);
    const ego_state n2 = m.step(n, {-4.0, 0.0}, 1.0);  // no reversing
    EXPECT_DOUBLE_EQ(n2.x, n.x);
}

TEST(KinematicBicycle, ClipsToActuationLimits) {
    hype::kinematic_bicycle_config p;  // defaults: accel [-6, 3], steer 0.6, jerk 6, steer rate 1.0
    p.max_jerk = 1e6;
    p.max_steer_rate = 1e6;
    const kinematic_bicycle m(p);
    const ego_state s{0, 0, 0, 10, 0, 0};
    EXPECT_EQ(m.constrain(s, {10.0, 2.0}, 0.1), (control{3.0, 0.6}));
    EXPECT_EQ(m.constrain(s, {-10.0, -2.0}, 0.1), (control{-6.0, -0.6}));
    const ego_state n = m.step(s, {10.0, 2.0}, 0.1);
    EXPECT_DOUBLE_EQ(n.accel, 3.0);
    EXPECT_DOUBLE_EQ(n.steer, 0.6);
}

TEST(KinematicBicycle, JerkAndSteeringRateLimitEachStep) {
    hype::kinematic_bicycle_config p;
    p.max_jerk = 5.0;        // 0.5 m/s^2 per 0.1 s
    p.max_steer_rate = 0.4;  // 0.04 rad per 0.1 s
    const kinematic_bicycle m(p);
    ego_state s{0, 0, 0, 10, 0, 0};
    for (int i = 1; i <= 4; ++i) {
        s = m.step(s, {3.0, 0.5}, 0.1);
        EXPECT_NEAR(s.accel, std::min(3.0, 0.5 * i), 1e-12);
        EXPECT_NEAR(s.steer, 0.04 * i, 1e-12);
    }
    // The jerk limit also holds going down.
    const control down = m.constrain(s, {-6.0, -0.5}, 0.1);
    EXPECT_NEAR(down.accel, s.accel - 0.5, 1e-12);
    EXPECT_NEAR(down.steer, s.steer - 0.04, 1e-12);
}

TEST(KinematicBicycle, SpeedSaturatesAtMaximum) {
    hype::kinematic_bicycle_config p;
    p.max_speed = 10.0;
    const kinematic_bicycle m(p);
    const ego_state s{0, 0, 0, 9.9, 2.0, 0};
    const ego_state n = m.step(s, {2.0, 0}, 0.1);  // reaches 10 after 0.05 s
    EXPECT_DOUBLE_EQ(n.speed, 10.0);
    EXPECT_NEAR(n.x, 9.9 * 0.05 + 0.5 * 2.0 * 0.05 * 0.05 + 10.0 * 0.05, 1e-12);
}

TEST(KinematicBicycle, InvalidParametersAreRejected) {
    hype::kinematic_bicycle_config p;
    p.wheelbase = -1.0;
    EXPECT_THROW(kinematic_bicycle{p}, hype::invalid_argument);
    p = {};
    p.max_steer = 2.0;
    EXPECT_THROW(kinematic_bicycle{p}, hype::invalid_argument);
    p = {};
    p.accel_min = 1.0;
    EXPECT_THROW(kinematic_bicycle{p}, hype::invalid_argument);
    p = {};
    p.rear_to_reference = 5.0;
    EXPECT_THROW(kinematic_bicycle{p}, hype::invalid_argument);
    p = {};
    p.max_jerk = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(kinematic_bicycle{p}, hype::invalid_argument);
}

std::vector<control> wavy_controls(std::size_t n) {
    std::vector<control> u;
    for (std::size_t k = 0; k < n; ++k) {
        const double t = 0.1 * static_cast<double>(k);
        u.push_back({1.2 * std::sin(1.3 * t), 0.25 * std::sin(0.9 * t + 0.3)});
    }
    return u;
}

TEST(KinematicBicycle, ForwardThenInverseRoundTripIsExact) {
    // Tolerance: 1e-9 m / 1e-9 rad (rounding only) for states generated by the model.
    for (double lr : {0.0, 1.3}) {
        const auto m = unlimited(2.7, lr);
        const auto u = wavy_controls(30);
        const ego_state s0{5.0, -3.0, 0.7, 6.0, 0.0, 0.0};
        const auto states = hype::simulate(m, s0, std::span<const control>(u), 0.1);
        const auto rec = hype::controls_from_states(m, states, 0.1);
        ASSERT_EQ(rec.size(), u.size());
        for (std::size_t k = 0; k < u.size(); ++k) {
            EXPECT_NEAR(rec[k].accel, u[k].accel, 1e-9) << "k=" << k;
            EXPECT_NEAR(rec[k].steer, u[k].steer, 1e-9) << "k=" << k;
        }
        const auto again = hype::simulate(m, s0, std::span<const control>(rec), 0.1);
        for (std::size_t k = 0; k < states.size(); ++k) {
            EXPECT_NEAR(again[k].x, states[k].x, 1e-9);
            EXPECT_NEAR(again[k].y, states[k].y, 1e-9);
        }
    }
}

TEST(KinematicBicycle, ControlsFromPositionsOnlyTrackTheProposal) {
    // A proposal given only as positions (3 s at 10 Hz, accelerating and turning). Stated tolerance:
    // re-simulating the recovered controls stays within 5 cm of every sample.
    const auto m = unlimited();
    const auto u = wavy_controls(30);
    const ego_state s0{0.0, 0.0, 0.2, 8.0, 0.0, 0.0};
    const auto truth = hype::simulate(m, s0, std::span<const control>(u), 0.1);
    std::vector<hype::pose2> positions;
    for (const auto& s : truth) positions.push_back({s.x, s.y, 0.0});
    const auto states = hype::states_from_positions(positions, s0, 0.1);
    const auto rec = hype::controls_from_states(m, states, 0.1);
    const auto again = hype::simulate(m, s0, std::span<const control>(rec), 0.1);
    double worst = 0.0;
    for (std::size_t k = 0; k < truth.size(); ++k)
        worst = std::max(worst, std::hypot(again[k].x - truth[k].x, again[k].y - truth[k].y));
    EXPECT_LT(worst, 0.05);
    for (std::size_t k = 1; k + 1 < truth.size(); ++k) {
        EXPECT_NEAR(states[k].heading, truth[k].heading, 2e-3) << k;
        EXPECT_NEAR(states[k].speed, truth[k].speed, 2e-2) << k;
    }
}

TEST(KinematicBicycle, PositionsOfAConstantSpeedArcInvertExactly) {
    const auto m = unlimited();
    const ego_state s0{0.0, 0.0, 0.0, 10.0, 0.0, 0.15};
    const std::vector<control> u(30, control{0.0, 0.15});
    const auto truth = hype::simulate(m, s0, std::span<const control>(u), 0.1);
    std::vector<hype::pose2> positions;
    for (const auto& s : truth) positions.push_back({s.x, s.y, 0.0});
    const auto states = hype::states_from_positions(positions, s0, 0.1);
    const auto rec = hype::controls_from_states(m, states, 0.1);
    for (const auto& c : rec) {
        EXPECT_NEAR(c.steer, 0.15, 1e-9);
        EXPECT_NEAR(c.accel, 0.0, 1e-7);
    }
}

TEST(KinematicBicycle, InverseRejectsNanAndKeepsSteeringWhenStopped) {
    const auto m = unlimited();
    std::vector<ego_state> st{{0, 0, 0, 0, 0, 0.1}, {0, 0, 0, 0, 0, 0}};
    const auto rec = hype::controls_from_states(m, st, 0.1);
    ASSERT_EQ(rec.size(), 1u);
    EXPECT_DOUBLE_EQ(rec[0].steer, 0.1);
    EXPECT_DOUBLE_EQ(rec[0].accel, 0.0);
    st[1].x = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW((void)hype::controls_from_states(m, st, 0.1), hype::invalid_argument);
    std::vector<hype::pose2> pos{{0, 0, 0}, {std::numeric_limits<double>::infinity(), 0, 0}};
    EXPECT_THROW((void)hype::states_from_positions(pos, {}, 0.1), hype::invalid_argument);
}

TEST(ControlPerturbations, ThePapersNineCandidatesNearestFirst) {
    const auto c = hype::control_perturbations(0.5, 0.1, 1);
    ASSERT_EQ(c.size(), 9u);
    EXPECT_EQ(c[0], (control{0.0, 0.0}));
    EXPECT_EQ(c[1], (control{0.0, 0.1}));
    EXPECT_EQ(c[2], (control{0.0, -0.1}));
    EXPECT_EQ(c[3], (control{-0.5, 0.0}));
    EXPECT_EQ(c[4], (control{0.5, 0.0}));
    for (std::size_t i = 5; i < 9; ++i) {
        EXPECT_DOUBLE_EQ(std::abs(c[i].accel), 0.5);
        EXPECT_DOUBLE_EQ(std::abs(c[i].steer), 0.1);
    }
    EXPECT_EQ(hype::control_perturbations(0.5, 0.1, 2).size(), 25u);
    EXPECT_THROW((void)hype::control_perturbations(0.0, 0.1, 1), hype::invalid_argument);
}

TEST(GaussianControlNoise, HasThePapersStandardDeviations) {
    hype::gaussian_control_noise noise;
    hype::rng g(2);
    double sa = 0, ss = 0;
    const int n = 100000;
    for (int i = 0; i < n; ++i) {
        const control c = noise(g);
        sa += c.accel * c.accel;
        ss += c.steer * c.steer;
    }
    EXPECT_NEAR(std::sqrt(sa / n), 0.2, 0.003);
    EXPECT_NEAR(std::sqrt(ss / n), 0.03, 0.0005);
}

}  // namespace
