// Behaviour of the HYPE search on synthetic scenes with known answers, and its invariants.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <hype/hype.hpp>

#include "../support/replay.hpp"

namespace {

using hype::control;
using hype::ego_state;

// A straight proposal at 10 m/s from (-15, 0) and optionally a static blob of occupancy on it.
struct blob_scene {
    hype::kinematic_bicycle bicycle;
    hype::mcts_config cfg;
    ego_state start{-15.0, 0.0, 0.0, 10.0, 0.0, 0.0};
    std::vector<control> nominal;
    std::vector<ego_state> proposal;
    hype::occupancy_volume occ;
    hype::perturbation_heuristic<control> heuristic;

    explicit blob_scene(bool with_blob, double steer = 0.0) {
        nominal.assign(cfg.horizon, control{0.0, steer});
        proposal = hype::simulate(bicycle, start, std::span<const control>(nominal), cfg.dt);
        occ.reset(hype::grid_spec{}, cfg.horizon);
        if (with_blob)
            for (std::size_t t = 1; t <= cfg.horizon; ++t) occ.add_disk(t, 0.0, 0.0, 1.5, 1.0f);
        const auto offsets = hype::control_perturbations();
        heuristic = hype::perturbation_heuristic<control>(offsets, nominal);
    }

    template <class Cost>
    Cost make_cost() const {
        Cost c;
        c.set_occupancy(occ.view());
        c.set_reference(proposal);
        return c;
    }
};

template <class Cost>
class MctsBothPolicies : public ::testing::Test {};
using policies = ::testing::Types<hype::exact_grid_cost, hype::fast_grid_cost>;
TYPED_TEST_SUITE(MctsBothPolicies, policies);

TYPED_TEST(MctsBothPolicies, RefinementAvoidsABlobOnTheProposal) {
    blob_scene s(true);
    const auto cost = s.template make_cost<TypeParam>();
    hype::mcts search(s.bicycle, s.cfg);
    const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
    hype::rng g(7);
    const auto r = search.search(s.start, s.heuristic, cost, rollout, g);

    // The proposal drives through the blob: at least half its footprint is occupied at some step.
    double proposal_occ = 0.0;
    for (std::size_t t = 1; t <= s.cfg.horizon; ++t)
        proposal_occ = std::max(proposal_occ, cost.footprint_terms(s.proposal[t].pose(), t).occupancy);
    const double alpha = cost.config().alpha;
    EXPECT_GT(proposal_occ, 0.5 * alpha);
    EXPECT_GT(r.nominal_cost, proposal_occ);

    // The refined trajectory costs far less, and at no step does more than 1% of its footprint (about
    // one cell of 130) overlap the blob.
    EXPECT_LT(r.cost, 0.05 * r.nominal_cost);
    for (std::size_t t = 1; t <= s.cfg.horizon; ++t)
        EXPECT_LT(cost.footprint_terms(r.states[t].pose(), t).occupancy, 0.01 * alpha) << "step " << t;
    // It passes beside the blob: about 2.4 m (blob radius + half the ego's width) off the proposal.
    EXPECT_GT(std::abs(r.states[15].y), 2.0);
    // It is what its controls produce, and its reported cost is the max of its step costs.
    const auto replay = hype::simulate(s.bicycle, s.start, std::span<const control>(r.controls), s.cfg.dt);
    double c = 0.0;
    for (std::size_t t = 1; t <= s.cfg.horizon; ++t) {
        EXPECT_NEAR(replay[t].x, r.states[t].x, 1e-12);
        EXPECT_NEAR(replay[t].y, r.states[t].y, 1e-12);
        c = std::max(c, cost.step_cost(r.states[t], t));
    }
    EXPECT_DOUBLE_EQ(c, r.cost);
    // The controls respect the actuation limits.
    const auto& p = s.bicycle.config();
    for (std::size_t t = 0; t < r.controls.size(); ++t) {
        EXPECT_LE(std::abs(r.controls[t].steer), p.max_steer + 1e-12);
        const double prev_a = t == 0 ? s.start.accel : r.controls[t - 1].accel;
        EXPECT_LE(std::abs(r.controls[t].accel - prev_a), p.max_jerk * s.cfg.dt + 1e-12);
    }
    EXPECT_EQ(r.stats.iterations, 200u);
}

TYPED_TEST(MctsBothPolicies, OnAFreeRoadTheRefinementStaysOnTheProposal) {
    for (double steer : {0.0, 0.05}) {
        blob_scene s(false, steer);
        const auto cost = s.template make_cost<TypeParam>();
        hype::mcts search(s.bicycle, s.cfg);
        const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
        hype::rng g(11);
        const auto r = search.search(s.start, s.heuristic, cost, rollout, g);
        // Nothing beats following the proposal on a free road: the refined trajectory is the proposal, and
        // the nominal cost is the proposal's own (its minimal deviation term).
        EXPECT_NEAR(r.nominal_cost, cost.minimum_deviation_term(), 0.03);
        double worst = 0.0;
        for (std::size_t t = 0; t <= s.cfg.horizon; ++t)
            worst = std::max(worst, std::hypot(r.states[t].x - s.proposal[t].x, r.states[t].y - s.proposal[t].y));
        EXPECT_LT(worst, 0.05);
        EXPECT_NEAR(r.cost, cost.minimum_deviation_term(), 0.03);
    }
}

TEST(Mcts, ProgressiveWideningNeverExceedsItsBound) {
    for (double k : {1.0, 2.0, 3.0})
        for (double gamma : {0.3, 0.5, 0.8}) {
            blob_scene s(true);
            s.cfg.widening_k = k;
            s.cfg.widening_gamma = gamma;
            s.cfg.iterations = 400;
            const auto cost = s.make_cost<hype::fast_grid_cost>();
            hype::mcts search(s.bicycle, s.cfg);
            const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
            hype::rng g(3);
            (void)search.search(s.start, s.heuristic, cost, rollout, g);
            std::size_t widened = 0;
            for (const auto& n : search.tree()) {
                const std::size_t bound =
                    std::min<std::size_t>(9, std::max<std::size_t>(1, static_cast<std::size_t>(
                                                                          std::floor(k * std::pow(n.visits, gamma)))));
                ASSERT_LE(n.num_children, bound) << "k=" << k << " gamma=" << gamma;
                widened += n.num_children > 1;
            }
            EXPECT_GT(widened, 0u);
        }
}

TEST(Mcts, TreeStatisticsAreConsistent) {
    blob_scene s(true);
    const auto cost = s.make_cost<hype::fast_grid_cost>();
    hype::mcts search(s.bicycle, s.cfg);
    const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
    hype::rng g(5);
    const auto r = search.search(s.start, s.heuristic, cost, rollout, g);
    const auto& tree = search.tree();
    EXPECT_EQ(tree.size(), r.stats.nodes);
    EXPECT_EQ(tree[0].visits, r.stats.iterations);
    for (std::size_t i = 0; i < tree.size(); ++i) {
        std::uint32_t child_visits = 0, count = 0;
        for (auto k = tree[i].first_child; k != hype::mcts<hype::kinematic_bicycle>::npos; k = tree[k].next_sibling) {
            child_visits += tree[k].visits;
            EXPECT_EQ(tree[k].parent, i);
            EXPECT_EQ(tree[k].depth, tree[i].depth + 1);
            EXPECT_EQ(tree[k].candidate, count);  // expanded in heuristic order
            ++count;
        }
        EXPECT_EQ(count, tree[i].num_children);
        // Every visit of a node passes to one child, except the rollout made when it was created.
        if (tree[i].num_children > 0) {
            EXPECT_EQ(tree[i].visits, child_visits + (i == 0 ? 0u : 1u));
        }
        // Every visit backed up a reward in (0, 1], and the cached statistics are the visits' own.
        ASSERT_GT(tree[i].visits, 0u);
        EXPECT_GT(tree[i].total_reward, 0.0);
        EXPECT_LE(tree[i].total_reward, tree[i].visits);
        EXPECT_NEAR(tree[i].mean_reward, tree[i].total_reward / tree[i].visits, 1e-12);
        EXPECT_NEAR(tree[i].inv_sqrt_visits, 1.0 / std::sqrt(static_cast<double>(tree[i].visits)), 1e-12);
    }
    EXPECT_EQ(r.stats.root_children, 9u);
    EXPECT_GE(r.stats.max_depth, 2u);
    EXPECT_LE(r.stats.max_depth, s.cfg.levels());
    EXPECT_GE(r.stats.improvements, 1u);
}

TEST(Mcts, SameSeedSameResultDifferentSeedDifferentSearch) {
    blob_scene s(true);
    const auto cost = s.make_cost<hype::exact_grid_cost>();
    const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
    auto run = [&](std::uint64_t seed) {
        hype::mcts search(s.bicycle, s.cfg);
        hype::rng g(seed);
        return search.search(s.start, s.heuristic, cost, rollout, g);
    };
    const auto a = run(42), b = run(42), c = run(43);
    EXPECT_EQ(a.cost, b.cost);
    EXPECT_EQ(a.states, b.states);
    EXPECT_EQ(a.controls, b.controls);
    EXPECT_EQ(a.stats.nodes, b.stats.nodes);
    EXPECT_NE(a.states, c.states);
    // Reusing one search object gives the same answer as a fresh one.
    hype::mcts reused(s.bicycle, s.cfg);
    hype::rng g1(42);
    (void)reused.search(s.start, s.heuristic, cost, rollout, g1);
    hype::rng g2(42);
    EXPECT_EQ(reused.search(s.start, s.heuristic, cost, rollout, g2).states, a.states);
}

TEST(Mcts, CopiedAndMovedSearchesGrowTheirTreeAndAgree) {
    // A copy or a move does not keep a vector's capacity: the tree must still grow to its node limit.
    blob_scene s(true);
    const auto cost = s.make_cost<hype::fast_grid_cost>();
    const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
    hype::mcts original(s.bicycle, s.cfg);
    hype::rng g0(42);
    const auto expected = original.search(s.start, s.heuristic, cost, rollout, g0);
    ASSERT_GT(expected.stats.nodes, 1u);
    EXPECT_LE(expected.stats.nodes, original.node_limit());
    EXPECT_EQ(original.node_limit(), s.cfg.iterations + 1);

    hype::mcts fresh(s.bicycle, s.cfg);
    hype::mcts copied = fresh;       // copied before any search
    hype::mcts source = fresh;
    hype::mcts moved = std::move(source);
    hype::mcts used_then_copied = original;  // copied after a search
    for (hype::mcts<hype::kinematic_bicycle>* m : {&copied, &moved, &used_then_copied}) {
        hype::rng g(42);
        const auto r = m->search(s.start, s.heuristic, cost, rollout, g);
        EXPECT_EQ(r.stats.nodes, expected.stats.nodes);
        EXPECT_EQ(r.states, expected.states);
        EXPECT_EQ(r.cost, expected.cost);
    }
}

// The rollout's and the heuristic's concepts.
struct guide_without_nominal {};
struct noise_of_wrong_type {
    std::string operator()(hype::rng&) const { return {}; }
};
static_assert(hype::RolloutGuide<hype::perturbation_heuristic<control>> && !hype::RolloutGuide<guide_without_nominal>);
static_assert(hype::RolloutNoise<hype::gaussian_control_noise, hype::perturbation_heuristic<control>>);
static_assert(!hype::RolloutNoise<noise_of_wrong_type, hype::perturbation_heuristic<control>>);
static_assert(hype::OffsetAction<control> && hype::OffsetAction<double>);
static_assert(!hype::OffsetAction<std::vector<double>>);

// The rollout keeps a pointer to its guide: constructing it from a temporary must not compile.
static_assert(std::is_constructible_v<hype::structured_rollout<hype::perturbation_heuristic<control>, hype::gaussian_control_noise>,
                                      const hype::perturbation_heuristic<control>&, hype::gaussian_control_noise>);
static_assert(!std::is_constructible_v<hype::structured_rollout<hype::perturbation_heuristic<control>, hype::gaussian_control_noise>,
                                       hype::perturbation_heuristic<control>, hype::gaussian_control_noise>);

TEST(Mcts, TimeBudgetMakesTheSearchAnytime) {
    blob_scene s(true);
    s.cfg.iterations = 5'000'000;
    s.cfg.time_budget_s = 0.02;
    const auto cost = s.make_cost<hype::fast_grid_cost>();
    hype::mcts search(s.bicycle, s.cfg);
    const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
    hype::rng g(1);
    const auto r = search.search(s.start, s.heuristic, cost, rollout, g);
    EXPECT_TRUE(r.stats.time_limited);
    EXPECT_LT(r.stats.iterations, s.cfg.iterations);
    EXPECT_GE(r.stats.elapsed_s, 0.02);
    EXPECT_LT(r.cost, r.nominal_cost);
}

TEST(Mcts, ConfigurationIsValidatedWithClearErrors) {
    const hype::kinematic_bicycle bicycle;
    auto expect_error = [&](hype::mcts_config cfg, const std::string& field) {
        try {
            hype::mcts search(bicycle, cfg);
            ADD_FAILURE() << "no error for " << field;
        } catch (const hype::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
        }
    };
    hype::mcts_config c;
    c.iterations = 0;
    expect_error(c, "iterations");
    c = {};
    c.horizon = 0;
    expect_error(c, "horizon");
    c = {};
    c.steps_per_level = 31;
    expect_error(c, "steps_per_level");
    c = {};
    c.dt = -0.1;
    expect_error(c, "dt");
    c = {};
    c.widening_k = 0.0;
    expect_error(c, "widening_k");
    c = {};
    c.widening_gamma = 1.5;
    expect_error(c, "widening_gamma");
    c = {};
    c.exploration = std::numeric_limits<double>::quiet_NaN();
    expect_error(c, "exploration");
    c = {};
    c.cost_scale = 0.0;
    expect_error(c, "cost_scale");
    c = {};
    c.time_budget_s = -1.0;
    expect_error(c, "time_budget_s");
}

TEST(Mcts, RejectsNanRootAndShortCostVolume) {
    blob_scene s(false);
    const auto cost = s.make_cost<hype::fast_grid_cost>();
    hype::mcts search(s.bicycle, s.cfg);
    const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
    hype::rng g(1);
    ego_state bad = s.start;
    bad.speed = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW((void)search.search(bad, s.heuristic, cost, rollout, g), hype::invalid_argument);
    hype::mcts_config longer = s.cfg;
    longer.horizon = 40;
    hype::mcts too_long(s.bicycle, longer);
    EXPECT_THROW((void)too_long.search(s.start, s.heuristic, cost, rollout, g), hype::invalid_argument);
}

TEST(Mcts, StepsPerLevelOfOneAndUnevenLevelsWork) {
    for (std::size_t spl : {1u, 4u, 7u, 30u}) {
        blob_scene s(true);
        s.cfg.steps_per_level = spl;
        s.cfg.iterations = 300;
        const auto cost = s.make_cost<hype::fast_grid_cost>();
        hype::mcts search(s.bicycle, s.cfg);
        const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
        hype::rng g(2);
        const auto r = search.search(s.start, s.heuristic, cost, rollout, g);
        ASSERT_EQ(r.states.size(), 31u);
        ASSERT_EQ(r.controls.size(), 30u);
        EXPECT_EQ(s.cfg.levels(), (30 + spl - 1) / spl);  // 4: 8 levels, the last of 2 steps; 7: 5, the last of 2
        EXPECT_LE(r.stats.max_depth, s.cfg.levels());
        EXPECT_GE(r.stats.max_depth, std::min<std::size_t>(2, s.cfg.levels()));
        // The search found a cheaper way than the proposal, which drives through the blob (measured: 13%,
        // 4% and 2% of its cost for 1, 4 and 7 steps per level; 36% with one level of nine fixed offsets).
        EXPECT_LT(r.cost, (spl == 30 ? 0.5 : 0.2) * r.nominal_cost) << "steps per level " << spl;
        // Its trajectory is what its controls produce through every level, the short last one included,
        // and its cost is the max of the step costs along it.
        hype_test::expect_replays(s.bicycle, r.states, r.controls, s.cfg.dt, "steps per level " + std::to_string(spl), 1e-12);
        double worst = 0.0;
        for (std::size_t t = 1; t <= 30; ++t) worst = std::max(worst, cost.step_cost(r.states[t], t));
        EXPECT_DOUBLE_EQ(worst, r.cost);
    }
}

// UCB1 on a one-level tree with three children of known, deterministic rewards (hype::minimal's line
// dynamics: one step of dt = 1 at velocity 1, 0 or 2 toward a target at 0.8, so the costs are 0.2, 0.8 and
// 1.2 and the rewards 1/1.2, 1/1.8 and 1/2.2). Each child is a terminal node: its reward never varies.
struct one_level_search {
    hype::mcts_config cfg;
    hype::minimal::three_way_heuristic heuristic;
    hype::minimal::distance_cost cost{0.8, 1};
    hype::minimal::nominal_rollout rollout;

    explicit one_level_search(std::size_t iterations, double exploration) {
        cfg.iterations = iterations;
        cfg.horizon = 1;
        cfg.steps_per_level = 1;
        cfg.dt = 1.0;
        cfg.widening_k = 10.0;  // all three children after the root's first visit
        cfg.exploration = exploration;
    }
    // Visits per child (candidate order) after the search.
    std::vector<std::uint32_t> visits() const {
        hype::mcts<hype::minimal::line_dynamics> search(hype::minimal::line_dynamics{}, cfg);
        hype::rng g(1);
        const auto r = search.search(0.0, heuristic, cost, rollout, g);
        EXPECT_EQ(r.stats.iterations, cfg.iterations);
        EXPECT_DOUBLE_EQ(r.cost, 0.2);  // the best child is the nominal one
        std::vector<std::uint32_t> v;
        const auto& tree = search.tree();
        for (auto k = tree[0].first_child; k != hype::mcts<hype::minimal::line_dynamics>::npos; k = tree[k].next_sibling)
            v.push_back(tree[k].visits);
        return v;
    }
};

// Independent UCB1: after one expansion per child, each iteration visits the child maximizing
// mean + c sqrt(ln N / n) (N the parent's visits, ties to the first).
std::vector<std::uint32_t> ucb1_reference(std::size_t iterations, double c) {
    const double reward[3] = {1.0 / 1.2, 1.0 / 1.8, 1.0 / 2.2};
    std::vector<std::uint32_t> n{1, 1, 1};
    for (std::size_t parent = 3; parent < iterations; ++parent) {
        std::size_t best = 0;
        double best_score = -1.0;
        for (std::size_t i = 0; i < 3; ++i) {
            const double score = reward[i] + c * std::sqrt(std::log(static_cast<double>(parent)) / n[i]);
            if (score > best_score) {
                best_score = score;
                best = i;
            }
        }
        ++n[best];
    }
    return n;
}

TEST(Mcts, UcbSelectionSplitsTheVisitsAsUcb1Does) {
    // Greedy (c = 0): once each child is expanded, every visit goes to the best one.
    EXPECT_EQ(one_level_search(20, 0.0).visits(), (std::vector<std::uint32_t>{18, 1, 1}));
    // By hand, c = sqrt(2): the fourth iteration (N = 3, one visit each) takes the best mean, child 0;
    // the fifth (N = 4, c sqrt(ln 4) = 1.665) child 1: child 0 scores 0.833 + 1.665 / sqrt(2) = 2.010,
    // child 1 0.556 + 1.665 = 2.221, child 2 0.455 + 1.665 = 2.119.
    EXPECT_EQ(one_level_search(4, std::sqrt(2.0)).visits(), (std::vector<std::uint32_t>{2, 1, 1}));
    EXPECT_EQ(one_level_search(5, std::sqrt(2.0)).visits(), (std::vector<std::uint32_t>{2, 2, 1}));
    // Longer searches split as UCB1 does, the best child most visited, exploration spreading the rest.
    for (double c : {0.3, 1.0, std::sqrt(2.0)})
        for (std::size_t n : {10u, 57u, 200u}) {
            const auto v = one_level_search(n, c).visits();
            EXPECT_EQ(v, ucb1_reference(n, c)) << "c " << c << " iterations " << n;
            EXPECT_GT(v[0], v[1]);
            EXPECT_GE(v[1], v[2]);
        }
    const auto wide = one_level_search(200, std::sqrt(2.0)).visits();
    EXPECT_GT(wide[2], 10u);  // the worst child is still explored
}

TEST(Mcts, WideningLimitFormula) {
    EXPECT_EQ(hype::widening_limit(2.0, 0.5, 0), 1u);
    EXPECT_EQ(hype::widening_limit(2.0, 0.5, 1), 2u);
    EXPECT_EQ(hype::widening_limit(2.0, 0.5, 3), 3u);  // floor(3.46)
    EXPECT_EQ(hype::widening_limit(2.0, 0.5, 16), 8u);
    EXPECT_EQ(hype::widening_limit(1.0, 1.0, 7), 7u);
}

TYPED_TEST(MctsBothPolicies, MeanWeightAddsTheMeanStepCostToTheMaximum) {
    blob_scene s(true);
    const auto cost = s.template make_cost<TypeParam>();
    hype::mcts_config cfg = s.cfg;
    cfg.mean_weight = 2.0;
    hype::mcts search(s.bicycle, cfg);
    const hype::structured_rollout rollout(s.heuristic, hype::gaussian_control_noise{});
    hype::rng g(3);
    const auto r = search.search(s.start, s.heuristic, cost, rollout, g);
    // Both the nominal and the refined cost are max_t c_t + 2 mean_t c_t of their own trajectories.
    auto combined = [&](const std::vector<ego_state>& states) {
        double worst = 0.0, sum = 0.0;
        for (std::size_t t = 1; t <= cfg.horizon; ++t) {
            const double c = cost.step_cost(states[t], t);
            worst = std::max(worst, c);
            sum += c;
        }
        return worst + 2.0 * sum / static_cast<double>(cfg.horizon);
    };
    EXPECT_NEAR(r.nominal_cost, combined(s.proposal), 1e-9 * r.nominal_cost);
    EXPECT_NEAR(r.cost, combined(r.states), 1e-9 * std::max(1.0, r.cost));
    EXPECT_LT(r.cost, r.nominal_cost);
    cfg.mean_weight = -1.0;
    EXPECT_THROW((hype::mcts(s.bicycle, cfg)), hype::invalid_argument);
}

}  // namespace
