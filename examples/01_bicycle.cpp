// Tutorial 1: the kinematic bicycle.
//
// hype propagates every tree node and rollout of its search with a kinematic bicycle. This program
//   1. steps the model with constant controls and prints the states,
//   2. shows how the actuation limits (acceleration, steering, jerk, steering rate) clip a request,
//   3. recovers the controls of a trajectory from its positions alone (the inverse), which is how a
//      proposal given as waypoints becomes the nominal controls that the search perturbs.
//
// Expected output (numbers rounded as printed):
//   step 1: the model accelerates from 8 m/s with 1 m/s^2 for 1 s, then turns left with 0.1 rad for
//   2 s: 10 rows of states, speed rising to 9.0 m/s, then heading growing to about 0.68 rad while the
//   car moves on a circle of radius L / tan(0.1) = 26.9 m;
//   step 2: a request of (5 m/s^2, 0.6 rad) from rest is clipped to (0.6, 0.1) in the first 0.1 s by
//   the jerk (6 m/s^3) and steering-rate (1 rad/s) limits, and reaches the acceleration limit 3 m/s^2
//   after 0.5 s;
//   step 3: controls recovered from positions, re-simulated, stay within about 1.5 cm of the waypoints.
#include <cmath>
#include <cstdio>
#include <vector>

#include <hype/hype.hpp>

int main() {
    // The model: wheelbase 2.7 m, reference point on the rear axle, default limits.
    const hype::kinematic_bicycle bicycle;
    const auto& p = bicycle.config();
    std::printf("kinematic bicycle: wheelbase %.2f m, accel [%.1f, %.1f] m/s^2, steer +-%.2f rad, "
                "steer rate %.1f rad/s, jerk %.1f m/s^3\n",
                p.wheelbase, p.accel_min, p.accel_max, p.max_steer, p.max_steer_rate, p.max_jerk);

    // 1. Step it. A state holds the pose, the speed and the controls applied last (so that the jerk and
    //    steering-rate limits know where they start from). step() is exact for constant controls.
    const double dt = 0.1;
    hype::ego_state s{0.0, 0.0, 0.0, 8.0, 0.0, 0.0};
    std::printf("\n1. stepping: t, x, y, heading, speed, accel, steer\n");
    for (int k = 1; k <= 30; ++k) {
        const hype::control u = k <= 10 ? hype::control{1.0, 0.0} : hype::control{0.0, 0.1};
        s = bicycle.step(s, u, dt);
        if (k % 3 == 0)
            std::printf("   %4.1f s  %7.3f %7.3f  %6.3f  %6.3f  %5.2f  %5.3f\n", k * dt, s.x, s.y, s.heading, s.speed,
                        s.accel, s.steer);
    }
    std::printf("   turning radius L / tan(0.1) = %.2f m\n", p.wheelbase / std::tan(0.1));

    // 2. Limits. constrain() returns what the model would actually apply; step() applies it.
    std::printf("\n2. limits: asking for (5 m/s^2, 0.6 rad) from rest\n");
    hype::ego_state r{};
    for (int k = 1; k <= 6; ++k) {
        const hype::control applied = bicycle.constrain(r, {5.0, 0.6}, dt);
        r = bicycle.step(r, {5.0, 0.6}, dt);
        std::printf("   %3.1f s  applied accel %.2f  steer %.2f\n", k * dt, applied.accel, applied.steer);
    }

    // 3. The inverse: a proposal known only by its positions (here made by the model itself, 3 s at
    //    10 Hz, speeding up while turning) -> states with estimated headings and speeds -> controls.
    std::vector<hype::control> truth;
    for (int k = 0; k < 30; ++k) truth.push_back({0.8, 0.12 * std::sin(0.2 * k)});
    const hype::ego_state start{0.0, 0.0, 0.0, 6.0, 0.0, 0.0};
    const auto states = hype::simulate(bicycle, start, std::span<const hype::control>(truth), dt);
    std::vector<hype::pose2> waypoints;
    for (const auto& st : states) waypoints.push_back({st.x, st.y, 0.0});
    const auto estimated = hype::states_from_positions(waypoints, start, dt);
    const auto controls = hype::controls_from_states(bicycle, estimated, dt);
    const auto again = hype::simulate(bicycle, start, std::span<const hype::control>(controls), dt);
    double worst = 0.0;
    for (std::size_t k = 0; k < waypoints.size(); ++k)
        worst = std::max(worst, std::hypot(again[k].x - waypoints[k].x, again[k].y - waypoints[k].y));
    std::printf("\n3. inverse: %zu controls recovered from %zu waypoints; re-simulated, the largest distance "
                "to a waypoint is %.4f m\n",
                controls.size(), waypoints.size(), worst);
    std::printf("   first controls: (%.3f, %.4f) (%.3f, %.4f) (%.3f, %.4f)   true: (0.800, %.4f) (0.800, %.4f) "
                "(0.800, %.4f)\n",
                controls[1].accel, controls[1].steer, controls[2].accel, controls[2].steer, controls[3].accel,
                controls[3].steer, truth[1].steer, truth[2].steer, truth[3].steer);
    return worst < 0.05 ? 0 : 1;
}
