// mixed_proposals: two proposal models searched together (hype/models/mixed_proposals.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <hype/cost/grid_cost.hpp>
#include <hype/models/constant_velocity.hpp>
#include <hype/models/lane_following.hpp>
#include <hype/models/mixed_proposals.hpp>
#include <hype/planner/planner.hpp>

#include "../support/proposals.hpp"
#include "../support/scenes.hpp"

namespace {

// Straight ahead at the ego's speed, `n` proposals (however many are asked) with the given scores and
// labels "fixed 0", "fixed 1", ...
struct fixed_proposals {
    std::vector<double> scores{0.7, 0.3};
    std::size_t asked = 0;
    std::vector<hype::proposal> propose(const hype::planning_case& c, const hype::route&, std::size_t k) {
        asked = k;
        const double v = c.ego_agent().state_at(c.step)->speed;
        std::vector<hype::proposal> out;
        for (std::size_t i = 0; i < scores.size(); ++i) {
            hype::proposal p;
            p.traj.dt = 0.1;
            for (int t = 0; t <= 30; ++t) p.traj.states.push_back({v * 0.1 * t, 0.2 * static_cast<double>(i) * t / 30.0, 0.0, v});
            p.score = scores[i];
            p.label = "fixed " + std::to_string(i);
            out.push_back(std::move(p));
        }
        return out;
    }
};
static_assert(hype::ProposalModel<hype::mixed_proposals<fixed_proposals, hype::lane_following_proposals>>);

struct mixed_scene {
    hype::scene sc = hype_test::straight_road(2);
    mixed_scene() { sc.agents.push_back(hype_test::constant_speed_agent(1, 0.0, 0.0, 10.0)); }
};

TEST(MixedProposals, TheFirstModelsThenTheSecondsWithScoresSharedByCount) {
    const mixed_scene s;
    const auto c = hype::make_case(s.sc, 0, 10);
    const auto r = hype::logged_route(c);
    hype::mixed_proposals<fixed_proposals, hype::lane_following_proposals> m(fixed_proposals{}, {}, 2);
    const auto props = m.propose(c, r, 5);
    ASSERT_EQ(props.size(), 5u);
    EXPECT_EQ(m.first().asked, 2u);
    ASSERT_NO_FATAL_FAILURE(hype_test::expect_ego_frame_proposals(props));
    EXPECT_EQ(props[0].label, "fixed 0");
    EXPECT_EQ(props[1].label, "fixed 1");
    // The first model's two proposals hold 2/5 of the total in their own proportion (0.7 : 0.3).
    EXPECT_NEAR(props[0].score, 0.7 * 0.4, 1e-12);
    EXPECT_NEAR(props[1].score, 0.3 * 0.4, 1e-12);
    // The second model's three: lane following's own proposals for k = 3, in its order, holding 3/5.
    const auto lf = hype::lane_following_proposals{}.propose(c, r, 3);
    ASSERT_EQ(lf.size(), 3u);
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(props[2 + i].label, lf[i].label);
        EXPECT_NEAR(props[2 + i].score, lf[i].score * 0.6, 1e-12);
        EXPECT_EQ(props[2 + i].traj.states.back().x, lf[i].traj.states.back().x);
    }
    // Fewer asked than first_count: the first model alone, cut to k, its score the whole.
    const auto one = m.propose(c, r, 1);
    ASSERT_EQ(one.size(), 1u);
    EXPECT_EQ(one[0].label, "fixed 0");
    EXPECT_NEAR(one[0].score, 1.0, 1e-12);
}

TEST(MixedProposals, UnusableScoresShareEquallyAndMisuseIsAnError) {
    const mixed_scene s;
    const auto c = hype::make_case(s.sc, 0, 10);
    const auto r = hype::logged_route(c);
    fixed_proposals bad;
    bad.scores = {std::numeric_limits<double>::quiet_NaN(), 1.0};
    hype::mixed_proposals<fixed_proposals, fixed_proposals> m(bad, fixed_proposals{}, 2);
    const auto props = m.propose(c, r, 4);
    ASSERT_EQ(props.size(), 4u);
    EXPECT_NEAR(props[0].score, 0.25, 1e-12);  // NaN among them: the first's half split equally
    EXPECT_NEAR(props[1].score, 0.25, 1e-12);
    EXPECT_NEAR(props[2].score, 0.35, 1e-12);
    EXPECT_NEAR(props[3].score, 0.15, 1e-12);
    EXPECT_THROW((void)m.propose(c, r, 0), hype::invalid_argument);
    EXPECT_THROW((hype::mixed_proposals<fixed_proposals, fixed_proposals>(fixed_proposals{}, fixed_proposals{}, 0)),
                 hype::invalid_argument);
    fixed_proposals none;
    none.scores.clear();
    hype::mixed_proposals<fixed_proposals, fixed_proposals> empty(none, none, 1);
    EXPECT_THROW((void)empty.propose(c, r, 3), hype::invalid_argument);
    // One model empty: the other's proposals hold the whole.
    hype::mixed_proposals<fixed_proposals, fixed_proposals> half(none, fixed_proposals{}, 1);
    const auto rest = half.propose(c, r, 3);
    ASSERT_EQ(rest.size(), 2u);
    EXPECT_NEAR(rest[0].score + rest[1].score, 1.0, 1e-12);
}

TEST(MixedProposals, ThePlannerRefinesEveryProposalOfBothModels) {
    mixed_scene s;
    s.sc.agents.push_back(hype_test::constant_speed_agent(2, 40.0, 0.0, 3.0));  // a slow car ahead
    const auto c = hype::make_case(s.sc, 0, 10);
    hype::planner_config cfg;
    cfg.proposals = 5;
    using P = hype::planner<hype::mixed_proposals<fixed_proposals, hype::lane_following_proposals>,
                            hype::constant_velocity_occupancy, hype::fast_grid_cost>;
    P planner(cfg, {fixed_proposals{}, {}, 2}, {});
    const hype::plan_result res = planner.plan(c, hype::logged_route(c));
    ASSERT_EQ(res.candidates.size(), 5u);
    EXPECT_EQ(res.candidates[0].prop.label, "fixed 0");
    EXPECT_EQ(res.candidates[4].prop.label.rfind("fixed", 0), std::string::npos);
    for (const auto& cand : res.candidates) EXPECT_EQ(cand.refined.stats.iterations, 200u);
    EXPECT_LT(res.best, 5u);
}

}  // namespace
