// Extra candidates in PDM-Closed's scorer (pdm_closed_method::plan_with) and HYPE's candidates chosen by
// it (hype/sim/scored_hybrid.hpp): known answers on a straight road, the preference rule, errors,
// determinism, and the hybrid in closed loop on a bundled scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <hype/cost/grid_cost.hpp>
#include <hype/models/constant_velocity.hpp>
#include <hype/planner/planner.hpp>
#include <hype/scene/route.hpp>
#include <hype/sim/pdm_closed.hpp>
#include <hype/sim/scored_hybrid.hpp>
#include <hype/sim/simulator.hpp>

#include "../support/episodes.hpp"
#include "../support/scenes.hpp"

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_HYBRID_TEST_IO 1
#endif

namespace {

using hype::sim::pdm_closed_method;
using hype::sim::pdm_preference;

// One lane along +x (tests/support/scenes.hpp), the ego (agent 0) at 5 m/s; its case at step 10.
hype::scene hybrid_road(int lanes = 1) { return hype_test::road_with_ego(lanes, 5.0); }

// The first n states of a plan as a trajectory, moved `dy` to the left.
hype::trajectory first_states(const hype::trajectory& t, std::size_t n, double dy = 0.0) {
    hype::trajectory out;
    out.dt = t.dt;
    out.states.assign(t.states.begin(), t.states.begin() + static_cast<std::ptrdiff_t>(n));
    for (hype::ego_state& s : out.states) s.y += dy;
    return out;
}

TEST(PdmExtraCandidates, WithoutExtrasPlanWithIsPlan) {
    const hype::scene sc = hybrid_road();
    pdm_closed_method a, b;
    const auto pa = a.plan(hype_test::ego_case_at(sc), hype_test::lane_route(sc));
    const auto pb = b.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), {});
    ASSERT_EQ(pa.plan.states.size(), pb.plan.states.size());
    for (std::size_t t = 0; t < pa.plan.states.size(); ++t) EXPECT_EQ(pa.plan.states[t], pb.plan.states[t]) << t;
    EXPECT_EQ(b.last().proposals.size(), 15u);
}

TEST(PdmExtraCandidates, ACopyOfPdmsPlanScoresAsItsProposalAndLosesTheTie) {
    const hype::scene sc = hybrid_road();
    pdm_closed_method m;
    const hype::trajectory own = m.plan(hype_test::ego_case_at(sc), hype_test::lane_route(sc)).plan;
    const std::size_t best = m.last().best;
    const double best_score = m.last().proposals[best].score;
    // The copy (41 states, what the scorer reads) and a 31-state copy continued straight on by the scorer:
    // on a straight road at its last speed both are PDM's own reference poses (up to rounding) or close.
    const std::vector<hype::trajectory> extra{first_states(own, 41), first_states(own, 31)};
    const auto out = m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra);
    const auto& d = m.last();
    ASSERT_EQ(d.proposals.size(), 17u);
    EXPECT_EQ(d.best, best) << "a tie goes to PDM's proposal";
    EXPECT_EQ(d.proposals[15].path, hype::sim::extra_path);
    EXPECT_EQ(d.proposals[15].fraction, 0u);
    EXPECT_EQ(d.proposals[16].fraction, 1u);
    EXPECT_NEAR(d.proposals[15].score, best_score, 1e-9);
    // The 31-state copy continued at its last speed for the fourth second scores within 2% of it (PDM's
    // own plan speeds up a little in that second); left standing at its last pose it would lose a
    // quarter of its progress.
    EXPECT_NEAR(d.proposals[16].score, best_score, 0.02 * best_score);
    EXPECT_NEAR(d.proposals[16].progress_raw, d.proposals[15].progress_raw, 0.05 * d.proposals[15].progress_raw);
    EXPECT_EQ(d.proposals[15].multiplier, 1.0);
    EXPECT_EQ(d.proposals[16].multiplier, 1.0);
    EXPECT_EQ(out.plan.states.size(), 81u);  // PDM's own plan
    // Preferred with a margin, the copy is the plan: its states as given.
    const auto kept = m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra, pdm_preference{0, 1e-9});
    EXPECT_EQ(m.last().best, 15u);
    ASSERT_EQ(kept.plan.states.size(), 41u);
    for (std::size_t t = 0; t < 41; ++t) EXPECT_EQ(kept.plan.states[t], extra[0].states[t]) << t;
}

TEST(PdmExtraCandidates, ACandidateOffTheRoadScoresZeroAndIsKeptOnlyWithinTheMargin) {
    const hype::scene sc = hybrid_road();
    pdm_closed_method m;
    const hype::trajectory own = m.plan(hype_test::ego_case_at(sc), hype_test::lane_route(sc)).plan;
    const double best_score = m.last().proposals[m.last().best].score;
    ASSERT_GT(best_score, 0.5);
    // 3 m to the left on a one-lane road (3.5 m wide): every corner of the box is off the lane.
    const std::vector<hype::trajectory> extra{first_states(own, 41, 3.0)};
    (void)m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra);
    EXPECT_EQ(m.last().proposals[15].drivable_area, 0.0);
    EXPECT_EQ(m.last().proposals[15].score, 0.0);
    EXPECT_LT(m.last().best, 15u);
    (void)m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra, pdm_preference{0, best_score - 0.01});
    EXPECT_LT(m.last().best, 15u) << "the best beats it by more than the margin";
    const auto out = m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra, pdm_preference{0, best_score});
    EXPECT_EQ(m.last().best, 15u);
    EXPECT_NEAR(out.plan.states[5].y, 3.0, 1e-12);
}

TEST(PdmExtraCandidates, ACandidateEndingAcrossTwoLanesScoresZeroWithAnEndOffsetLimit) {
    // Two lanes (centerlines y = 0 and y = 3.5): PDM's plan moved 1.2 m or 2 m to the left is tracked to
    // an end more than 1 m off the centerline of the lane it is in (the box across the line between them,
    // inside the drivable area; measured: 1.2 m ends left of the first lane's centerline, so a signed
    // check would miss it); moved 3.5 m it ends on the second's centerline.
    const hype::scene sc = hybrid_road(2);
    pdm_closed_method m;
    const hype::trajectory own = m.plan(hype_test::ego_case_at(sc), hype_test::lane_route(sc)).plan;
    const std::vector<hype::trajectory> extra{first_states(own, 41, 1.2), first_states(own, 41, 2.0), first_states(own, 41, 3.5)};
    (void)m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra);
    for (std::size_t k = 15; k < 18; ++k) {
        EXPECT_EQ(m.last().proposals[k].drivable_area, 1.0) << k;
        EXPECT_EQ(m.last().proposals[k].in_lane, 1.0) << k;
        EXPECT_GT(m.last().proposals[k].score, 0.0) << k;
    }
    pdm_preference limit;
    limit.max_end_offset = 1.0;
    (void)m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra, limit);
    EXPECT_EQ(m.last().proposals[15].in_lane, 0.0);
    EXPECT_EQ(m.last().proposals[15].score, 0.0);
    EXPECT_EQ(m.last().proposals[16].in_lane, 0.0);
    EXPECT_EQ(m.last().proposals[16].score, 0.0);
    EXPECT_EQ(m.last().proposals[17].in_lane, 1.0);
    for (std::size_t k = 0; k < 15; ++k) EXPECT_EQ(m.last().proposals[k].in_lane, 1.0) << k;  // PDM's own: never checked
    limit.max_end_offset = 1.5;
    (void)m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra, limit);
    EXPECT_EQ(m.last().proposals[15].in_lane, 1.0);
    EXPECT_EQ(m.last().proposals[16].in_lane, 1.0);
    limit.max_end_offset = 0.0;
    EXPECT_THROW((void)m.plan_with(hype_test::ego_case_at(sc), hype_test::lane_route(sc), extra, limit), hype::invalid_argument);
}

TEST(PdmExtraCandidates, BadCandidatesAreRejectedByIndex) {
    const hype::scene sc = hybrid_road();
    const hype::planning_case c = hype_test::ego_case_at(sc);
    const hype::route r = hype_test::lane_route(sc);
    pdm_closed_method m;
    const hype::trajectory own = m.plan(c, r).plan;
    const auto rejects = [&](std::vector<hype::trajectory> extra, const std::string& what, pdm_preference p = {}) {
        try {
            (void)m.plan_with(c, r, extra, p);
            ADD_FAILURE() << "accepted: " << what;
        } catch (const hype::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
        }
    };
    rejects(std::vector<hype::trajectory>(33, first_states(own, 31)), "33 extra candidates, at most 32");
    rejects({first_states(own, 31), first_states(own, 1)}, "extra candidate 1 has fewer than 2 states");
    hype::trajectory slow = first_states(own, 31);
    slow.dt = 0.2;
    rejects({slow}, "extra candidate 0 has dt");
    hype::trajectory nan = first_states(own, 31);
    nan.states[7].heading = std::numeric_limits<double>::quiet_NaN();
    rejects({first_states(own, 31), nan}, "extra candidate 1 has a NaN or infinite state 7");
    rejects({first_states(own, 31)}, "preferred candidate 1 is not among the 1", pdm_preference{1, 0.0});
    rejects({first_states(own, 31)}, "margin", pdm_preference{0, -0.5});
    rejects({first_states(own, 31)}, "margin", pdm_preference{0, std::numeric_limits<double>::quiet_NaN()});
    // 32 are fine, and a good cycle still plans after the errors.
    EXPECT_NO_THROW((void)m.plan_with(c, r, std::vector<hype::trajectory>(32, first_states(own, 31))));
    EXPECT_EQ(m.last().proposals.size(), 47u);
    EXPECT_EQ(m.plan(c, r).plan.states.size(), 81u);
    EXPECT_EQ(m.last().proposals.size(), 15u);
}

TEST(ScoredHybrid, ConfigurationErrorsNameTheField) {
    hype::sim::scored_hybrid_config c;
    c.refined = c.proposals = false;
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    c = {};
    c.keep_margin = 1.5;
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    c = {};
    c.keep_margin = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    c = {};
    c.max_end_offset = -1.0;
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    hype::planner_config many;
    many.proposals = 17;  // 34 candidates with the proposals
    c = {};
    c.proposals = true;
    EXPECT_THROW((hype::sim::scored_hybrid_method<hype::hype_planner>("x", hype::hype_planner(many), {}, c)), hype::invalid_argument);
}

TEST(ScoredHybrid, OnAFreeRoadPdmsChoiceAndHypesKeptChoice) {
    // Two lanes, no traffic: HYPE's three candidates and PDM's fifteen are all free. The scorer weighs
    // every one (18); with keep_margin 1 the plan is HYPE's own plan exactly.
    const hype::scene sc = hybrid_road(2);
    const hype::planning_case c = hype_test::ego_case_at(sc);
    const hype::route r = hype_test::lane_route(sc);
    hype::sim::scored_hybrid_method<hype::hype_planner> scored("hype-scored", hype::hype_planner{});
    const auto out = scored.plan(c, r);
    EXPECT_EQ(scored.name(), "hype-scored");
    ASSERT_EQ(scored.scores().proposals.size(), 18u);
    EXPECT_EQ(scored.chose_hype(), scored.scores().best >= 15u);
    ASSERT_NE(scored.last_result(), nullptr);
    EXPECT_EQ(scored.last_result()->candidates.size(), 3u);
    EXPECT_GE(out.plan.states.size(), 31u);
    hype::sim::scored_hybrid_config keep;
    keep.keep_margin = 1.0;
    hype::sim::scored_hybrid_method<hype::hype_planner> kept("kept", hype::hype_planner{}, {}, keep);
    const auto k = kept.plan(c, r);
    const hype::plan_result hype_alone = hype::hype_planner{}.plan(c, r);
    EXPECT_TRUE(kept.chose_hype());
    EXPECT_EQ(kept.scores().best, 15u + hype_alone.best);
    ASSERT_EQ(k.plan.states.size(), hype_alone.plan.states.size());
    for (std::size_t t = 0; t < k.plan.states.size(); ++t) EXPECT_EQ(k.plan.states[t], hype_alone.plan.states[t]) << t;
    // With the proposals too: 21 candidates.
    hype::sim::scored_hybrid_config both;
    both.proposals = true;
    hype::sim::scored_hybrid_method<hype::hype_planner> wide("wide", hype::hype_planner{}, {}, both);
    (void)wide.plan(c, r);
    EXPECT_EQ(wide.scores().proposals.size(), 21u);
}

// Three straight proposals at the ego's 5 m/s: the first two drive into a car standing 10 m ahead, the
// third brakes to a stop before it. The planner's plan is the third's, not the first's.
struct into_a_stopped_car {
    std::vector<hype::proposal> propose(const hype::planning_case&, const hype::route&, std::size_t) const {
        std::vector<hype::proposal> out;
        for (double decel : {0.0, 0.0, -2.0}) {
            hype::proposal p;
            p.traj.dt = 0.1;
            double x = 0.0, v = 5.0;
            for (int t = 0; t <= 30; ++t) {
                p.traj.states.push_back({x, 0.0, 0.0, v, t < 30 && v > 0.0 ? decel : 0.0, 0.0});
                const double vn = std::max(0.0, v + decel * 0.1);
                x += 0.5 * (v + vn) * 0.1;
                v = vn;
            }
            p.score = decel < 0.0 ? 0.1 : 0.45;
            p.label = decel < 0.0 ? "brake" : "drive on";
            out.push_back(std::move(p));
        }
        return out;
    }
};

TEST(ScoredHybrid, KeepingHypesChoiceKeepsItsPlanNotItsFirstCandidate) {
    hype::scene sc = hybrid_road();
    const hype::planning_case probe = hype_test::ego_case_at(sc);
    sc.agents.push_back(hype_test::constant_speed_agent(2, probe.current().x + 4.5 + 10.0, 0.0, 0.0, 200));
    const hype::planning_case c = hype_test::ego_case_at(sc);
    const hype::route r = hype_test::lane_route(sc);
    using P = hype::planner<into_a_stopped_car, hype::constant_velocity_occupancy, hype::fast_grid_cost>;
    hype::planner_config cfg;
    cfg.stop_decels.clear();  // no stop fallback: the plan is the braking proposal's refinement
    const hype::plan_result alone = P(cfg).plan(c, r);
    ASSERT_NE(alone.best, 0u) << "the test needs a plan that is not the first candidate";
    hype::sim::scored_hybrid_config keep;
    keep.keep_margin = 1.0;
    hype::sim::scored_hybrid_method<P> kept("kept", P(cfg), {}, keep);
    const auto k = kept.plan(c, r);
    EXPECT_EQ(kept.scores().best, 15u + alone.best);
    ASSERT_EQ(k.plan.states.size(), alone.plan.states.size());
    for (std::size_t t = 0; t < k.plan.states.size(); ++t) EXPECT_EQ(k.plan.states[t], alone.plan.states[t]) << t;
}

#ifdef HYPE_HYBRID_TEST_IO
TEST(ScoredHybrid, ClosedLoopOnLankershimIsDeterministicAndNeverBelowPdmsOwnScoreOfItsChoice) {
    const hype::scene sc = hype::io::read_commonroad(std::string(HYPE_TEST_DATA_DIR) + "/commonroad/USA_Lanker-1_1_T-1.xml");
    const hype::sim::simulation_config cfg = hype_test::bundled_scene_simulation();
    hype::sim::simulator sim(cfg);
    const auto eps = hype::sim::find_episodes(sc, cfg.rule);
    ASSERT_GE(eps.size(), 3u);
    hype::sim::scored_hybrid_method<hype::hype_planner> a("hype-scored", hype::hype_planner{}), b("hype-scored", hype::hype_planner{});
    for (std::size_t e = 0; e < 3; ++e) {
        const auto ra = sim.run(sc, eps[e], a);
        const auto rb = sim.run(sc, eps[e], b);
        ASSERT_FALSE(ra.failed) << ra.error;
        ASSERT_EQ(ra.history.ego.size(), rb.history.ego.size());
        for (std::size_t t = 0; t < ra.history.ego.size(); ++t) EXPECT_EQ(ra.history.ego[t], rb.history.ego[t]) << t;
        EXPECT_EQ(ra.report.score, rb.report.score);
    }
    // Every cycle: the chosen candidate's score is the largest of all (keep_margin 0).
    const hype::planning_case c = hype::make_case(sc, eps[0].ego, eps[0].start_step, 10, 20);
    const hype::route r = hype::logged_route(c);
    (void)a.plan(c, r);
    for (const auto& p : a.scores().proposals) EXPECT_LE(p.score, a.scores().proposals[a.scores().best].score);
}
#endif

}  // namespace
