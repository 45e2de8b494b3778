// path_steering_heuristic: steering by position along the proposal's path, and the search and the
// structured rollout asking a heuristic with the state when it can be asked.
#include <gtest/gtest.h>

#include <cmath>
#include <span>
#include <vector>

#include <hype/hype.hpp>
#include <hype/search/path_steering_heuristic.hpp>

namespace {

using hype::control;
using hype::ego_state;

// A proposal at 10 m/s: 10 steps straight along x (steer 0), then 20 steps turning left (steer 0.2).
struct turning_proposal {
    hype::kinematic_bicycle bicycle;
    std::vector<control> nominal;
    std::vector<ego_state> states;
    turning_proposal() {
        for (std::size_t t = 0; t < 30; ++t) nominal.push_back({0.0, t < 10 ? 0.0 : 0.2});
        // Steering limits off the table: the proposal's own steering is applied as given.
        hype::kinematic_bicycle_config v;
        v.max_steer_rate = 100.0;
        bicycle = hype::kinematic_bicycle(v);
        states = hype::simulate(bicycle, ego_state{0.0, 0.0, 0.0, 10.0, 0.0, 0.0}, std::span<const control>(nominal), 0.1);
    }
};

TEST(PathSteering, SteeringFollowsThePositionNotTheTime) {
    const turning_proposal p;
    const std::vector<control> offsets{{0.0, 0.0}, {-2.0, 0.0}};
    hype::path_steering_heuristic<control> h;
    h.set_offsets(offsets);
    h.set_nominal(p.nominal);
    // Without a path: the time-indexed actions of perturbation_heuristic.
    EXPECT_FALSE(h.has_path());
    EXPECT_EQ(h.nominal(15, ego_state{2.0, 0.0, 0.0, 1.0, 0.0, 0.0}).steer, 0.2);
    h.set_path(p.states);
    ASSERT_TRUE(h.has_path());
    // The time-indexed overloads are unchanged (ProposalHeuristic).
    EXPECT_EQ(h.nominal(15).steer, 0.2);
    EXPECT_EQ(h.candidate(1, 15), (control{-2.0, 0.2}));
    // At step 12 a state 3 m along the straight part (a braking ego, behind its proposal) steers
    // straight: the proposal steers 0 there. Its acceleration is still the proposal's at step 12.
    const ego_state behind{3.0, 0.0, 0.0, 2.0, 0.0, 0.0};
    EXPECT_EQ(h.nominal(12, behind).steer, 0.0);
    EXPECT_EQ(h.candidate(1, 12, behind), (control{-2.0, 0.0}));
    // A state on the curve (at the proposal's position of step 20) steers like the curve, at any step.
    const ego_state on_curve{p.states[20].x, p.states[20].y, p.states[20].heading, 10.0, 0.0, 0.0};
    EXPECT_NEAR(h.nominal(18, on_curve).steer, 0.2, 1e-12);
    // Between the straight part and the curve the steering is interpolated along the segment: half way
    // along segment 9 (from state 9 to state 10) it is half way from nominal 9 (0) to nominal 10 (0.2).
    const double mx = 0.5 * (p.states[9].x + p.states[10].x), my = 0.5 * (p.states[9].y + p.states[10].y);
    EXPECT_NEAR(h.steer_at(mx, my, 9), 0.1, 1e-9);
    // A state off the path to the side takes the nearest segment's steering.
    EXPECT_EQ(h.nominal(5, ego_state{4.0, -1.5, 0.0, 5.0, 0.0, 0.0}).steer, 0.0);
    h.clear_path();
    EXPECT_EQ(h.nominal(12, behind).steer, 0.2);
    // A path with a NaN position is refused, and leaves the path off.
    std::vector<ego_state> bad = p.states;
    bad[7].y = std::nan("");
    EXPECT_THROW(h.set_path(bad), hype::invalid_argument);
    EXPECT_FALSE(h.has_path());
}

static_assert(hype::SteeredAction<control>);
static_assert(!hype::SteeredAction<double>);  // no steering component
static_assert(hype::ProposalHeuristic<hype::path_steering_heuristic<control>, hype::kinematic_bicycle>);
static_assert(hype::RolloutGuide<hype::path_steering_heuristic<control>>);

TEST(PathSteering, AStoppingPathIsFollowedAcrossItsStandingPart) {
    // A proposal that stops after 2 m and stands: every later state sits on one point. A state there is
    // found from any step (the descent walks back over the zero-length segments).
    std::vector<ego_state> path;
    std::vector<control> nominal;
    for (std::size_t t = 0; t <= 30; ++t) path.push_back({std::min(0.2 * static_cast<double>(t), 2.0), 0.0, 0.0, 0.0, 0.0, 0.0});
    for (std::size_t t = 0; t < 30; ++t) nominal.push_back({0.0, t < 10 ? 0.05 : 0.3});
    hype::path_steering_heuristic<control> h;
    const std::vector<control> offsets{{0.0, 0.0}};
    h.set_offsets(offsets);
    h.set_nominal(nominal);
    h.set_path(path);
    EXPECT_EQ(h.nominal(25, ego_state{1.0, 0.0, 0.0, 0.0, 0.0, 0.0}).steer, 0.05);
    EXPECT_EQ(h.nominal(0, ego_state{0.0, 0.0, 0.0, 0.0, 0.0, 0.0}).steer, 0.05);
}

// A heuristic that counts which overloads are called: the search and the rollout must ask with the
// state whenever the heuristic can be asked so.
struct call_counts {
    std::size_t timed_candidate = 0, timed_nominal = 0, state_candidate = 0, state_nominal = 0;
};
struct state_aware {
    call_counts* calls;
    [[nodiscard]] std::size_t candidate_count(std::size_t) const { return 3; }
    [[nodiscard]] control candidate(std::size_t i, std::size_t) const {
        ++calls->timed_candidate;
        return {0.0, 0.05 * static_cast<double>(i)};
    }
    [[nodiscard]] control nominal(std::size_t) const {
        ++calls->timed_nominal;
        return {0.0, 0.0};
    }
    [[nodiscard]] control candidate(std::size_t i, std::size_t, const ego_state&) const {
        ++calls->state_candidate;
        return {-1.0, 0.05 * static_cast<double>(i)};
    }
    [[nodiscard]] control nominal(std::size_t, const ego_state&) const {
        ++calls->state_nominal;
        return {-1.0, 0.0};
    }
};

TEST(PathSteering, TheSearchAndTheRolloutUseTheStateAwareOverloads) {
    static_assert(hype::ProposalHeuristic<state_aware, hype::kinematic_bicycle>);
    hype::mcts_config cfg;
    cfg.iterations = 50;
    hype::kinematic_bicycle bicycle;
    hype::mcts search(bicycle, cfg);
    hype::occupancy_volume occ(hype::grid_spec{}, cfg.horizon);
    hype::fast_grid_cost cost;
    cost.set_occupancy(occ.view());
    // A reference far ahead: every trajectory deviates, so improvements (and their replays) happen.
    std::vector<ego_state> ref;
    for (std::size_t t = 0; t <= cfg.horizon; ++t) ref.push_back({2.0 * static_cast<double>(t), 3.0, 0.0, 10.0, 0.0, 0.0});
    cost.set_reference(ref);
    call_counts calls;
    const state_aware h{&calls};
    const hype::structured_rollout rollout(h, hype::gaussian_control_noise{0.0, 0.0});
    hype::rng g(1);
    const auto r = search.search(ego_state{0.0, 0.0, 0.0, 10.0, 0.0, 0.0}, h, cost, rollout, g);
    EXPECT_EQ(calls.timed_candidate, 0u);
    EXPECT_EQ(calls.timed_nominal, 0u);
    EXPECT_GE(calls.state_candidate, cfg.steps_per_level * r.stats.nodes / 2);  // expansions (and replays)
    EXPECT_GE(calls.state_nominal, cfg.horizon);                               // the nominal, the rollouts
    EXPECT_GT(r.stats.rollouts, 0u);
    // Every applied control brakes (towards -1 m/s^2 at the jerk limit); the time-indexed actions would not.
    for (const control& u : r.controls) EXPECT_LT(u.accel, -0.5);
}

}  // namespace
