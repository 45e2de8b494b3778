// The closed-loop episodes and the simulation loop (hype/sim/episode.hpp, hype/sim/simulator.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>
#include <limits>
#include <stdexcept>
#include <string>

#include <hype/planner/method.hpp>
#include <hype/sim/episode.hpp>
#include <hype/sim/simulator.hpp>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_SIM_TEST_IO 1
#endif

namespace {

hype::agent straight_agent(std::int64_t id, hype::agent_class cls, int first, int last, double y = 0.0, double v = 10.0) {
    hype::agent a;
    a.id = id;
    a.cls = cls;
    a.length = 4.5;
    a.width = 1.8;
    for (int k = first; k <= last; ++k) {
        hype::agent_state s;
        s.step = k;
        s.x = v * 0.1 * k;
        s.y = y;
        s.speed = v;
        a.track.push_back(s);
    }
    return a;
}

TEST(Episodes, EveryVehicleWithHistoryAndEnoughStepsAfterItIsAnEgoUpToTheLongestEpisode) {
    hype::scene sc;
    sc.agents.push_back(straight_agent(1, hype::agent_class::car, 0, 69));         // 20 + 49: one step short
    sc.agents.push_back(straight_agent(2, hype::agent_class::car, 5, 75));         // 20 + 50: the shortest episode
    sc.agents.push_back(straight_agent(3, hype::agent_class::pedestrian, 0, 100)); // not a vehicle
    sc.agents.push_back(straight_agent(4, hype::agent_class::truck, 0, 300));      // clipped to 150 steps
    sc.agents.push_back(straight_agent(5, hype::agent_class::motorcycle, -10, 60)); // negative steps are fine
    const auto eps = hype::sim::find_episodes(sc);
    ASSERT_EQ(eps.size(), 3u);
    EXPECT_EQ(eps[0].ego, 1u);
    EXPECT_EQ(eps[0].start_step, 25);
    EXPECT_EQ(eps[0].steps, 50);
    EXPECT_EQ(eps[1].ego, 3u);
    EXPECT_EQ(eps[1].start_step, 20);
    EXPECT_EQ(eps[1].steps, 150);
    EXPECT_EQ(eps[2].ego, 4u);
    EXPECT_EQ(eps[2].start_step, 10);
    EXPECT_EQ(eps[2].steps, 50);
    hype::sim::episode_rule r;
    r.min_steps = 49;
    EXPECT_EQ(hype::sim::find_episodes(sc, r).size(), 4u);
    r.min_steps = 0;
    EXPECT_THROW((void)hype::sim::find_episodes(sc, r), hype::invalid_argument);
}

#ifdef HYPE_SIM_TEST_IO
const hype::scene& lankershim() {
    static const hype::scene sc = hype::io::read_commonroad(std::string(HYPE_TEST_DATA_DIR) + "/commonroad/USA_Lanker-1_1_T-1.xml");
    return sc;
}

hype::sim::simulation_config short_episodes() {
    hype::sim::simulation_config c;
    c.rule.history_steps = 10;  // the bundled scenes last 4 s
    c.rule.min_steps = 20;
    c.rule.max_steps = 30;
    return c;
}

// A planner that throws at its n-th call, or plans NaN.
class broken_method final : public hype::planning_method {
public:
    broken_method(int fail_at, bool nan) : fail_at_(fail_at), nan_(nan) {}
    [[nodiscard]] std::string name() const override { return "broken"; }
    [[nodiscard]] hype::method_output plan(const hype::planning_case& c, const hype::route& r) override {
        hype::method_output out = cv_.plan(c, r);
        if (++calls_ == fail_at_) {
            if (!nan_) throw std::runtime_error("boom");
            out.plan.states[3].x = std::numeric_limits<double>::quiet_NaN();
        }
        return out;
    }

private:
    int fail_at_;
    bool nan_;
    int calls_ = 0;
    hype::constant_velocity_method cv_;
};

// The simulator resets the method before each episode's first plan, naming the episode's ego, and a
// log-replay method that was never reset has no expert to replay.
TEST(Simulator, ResetsTheMethodForEveryEpisode) {
    struct probe final : hype::planning_method {
        hype::constant_velocity_method inner;
        std::vector<std::size_t> resets;    // the egos named, in order
        std::vector<int> plans_after_reset; // plans per episode
        std::string name() const override { return "probe"; }
        void reset(const hype::scene&, std::size_t ego) override {
            resets.push_back(ego);
            plans_after_reset.push_back(0);
        }
        hype::method_output plan(const hype::planning_case& c, const hype::route& r) override {
            if (resets.empty() || c.ego != resets.back()) throw hype::invalid_argument("probe: not reset for this ego");
            ++plans_after_reset.back();
            return inner.plan(c, r);
        }
    };
    const hype::scene& sc = lankershim();
    hype::sim::simulator sim(short_episodes());
    const auto eps = hype::sim::find_episodes(sc, sim.config().rule);
    ASSERT_GE(eps.size(), 3u);
    probe p;
    for (std::size_t i = 0; i < 3; ++i) {
        const hype::sim::episode_result r = sim.run(sc, eps[i], p);
        ASSERT_FALSE(r.failed) << r.error;
        ASSERT_EQ(p.resets.size(), i + 1);
        EXPECT_EQ(p.resets.back(), eps[i].ego);
        EXPECT_GT(p.plans_after_reset.back(), 0);
    }
    hype::sim::log_replay_method replay;
    const hype::planning_case c = hype::make_case(sc, eps[0].ego, eps[0].start_step);
    EXPECT_THROW((void)replay.plan(c, hype::route{}), hype::invalid_argument);
    replay.reset(sc, eps[0].ego);
    EXPECT_EQ(replay.plan(c, hype::route{}).plan.states.size(), 31u);
    replay.reset(sc, sc.agents.size());  // no such agent: no expert
    EXPECT_THROW((void)replay.plan(c, hype::route{}), hype::invalid_argument);
}

TEST(Simulator, LogReplayTracksTheLogAndTheHistoryHoldsEveryStep) {
    const hype::scene& sc = lankershim();
    hype::sim::simulator sim(short_episodes());
    const auto eps = hype::sim::find_episodes(sc, sim.config().rule);
    ASSERT_GE(eps.size(), 5u);
    hype::sim::log_replay_method replay;
    std::vector<double> worst_of;  // per episode: the largest distance to the log
    for (const auto& ep : eps) {
        const hype::sim::episode_result r = sim.run(sc, ep, replay);
        ASSERT_FALSE(r.failed) << r.error;
        const auto& h = r.history;
        ASSERT_EQ(h.ego.size(), static_cast<std::size_t>(ep.steps + 1));
        ASSERT_EQ(h.traffic.size(), h.ego.size());
        const hype::agent& expert = sc.agents[ep.ego];
        double worst = 0.0;
        for (std::size_t k = 0; k < h.ego.size(); ++k) {
            const hype::agent_state& logged = *expert.state_at(ep.start_step + static_cast<int>(k));
            EXPECT_EQ(h.expert[k], logged.pose());
            for (const auto& a : h.traffic[k]) EXPECT_NE(a.id, expert.id);  // the ego is not traffic
            worst = std::max(worst, std::hypot(h.ego[k].x - logged.x, h.ego[k].y - logged.y));
        }
        worst_of.push_back(worst);
        EXPECT_EQ(h.ego.front().x, expert.state_at(ep.start_step)->x);  // it starts where the log is
        EXPECT_GT(r.report.progress.ratio, 0.85);
        EXPECT_GE(r.planner_s, 0.0);
        EXPECT_GT(r.simulator_s, 0.0);
    }
    // The tracker follows the log closely where the log is smooth, and falls behind where NGSIM's speeds
    // jump (10.3 -> 7.3 m/s in 0.3 s: -10 m/s^2, which the 0.2 s acceleration lag and the LQR's gains
    // smooth over). Measured on these 22 episodes of 3 s: median 0.83 m, worst 4.51 m (docs/closed-loop.md).
    std::sort(worst_of.begin(), worst_of.end());
    const double median = worst_of[worst_of.size() / 2];
    EXPECT_LT(median, 1.2);
    EXPECT_LT(worst_of.back(), 5.0);
    std::printf("log replay on %zu episodes: distance to the log, median of the worst %.3f m, worst %.3f m\n", eps.size(), median,
                worst_of.back());
}

TEST(Simulator, AFailingPlannerFailsItsEpisodeAndSaysWhen) {
    const hype::scene& sc = lankershim();
    hype::sim::simulator sim(short_episodes());
    const auto ep = hype::sim::find_episodes(sc, sim.config().rule).at(0);
    broken_method thrower(4, false);
    const auto r = sim.run(sc, ep, thrower);
    EXPECT_TRUE(r.failed);
    EXPECT_NE(r.error.find("step " + std::to_string(ep.start_step + 3) + ": boom"), std::string::npos) << r.error;
    EXPECT_EQ(r.history.ego.size(), 4u);  // the start and three steps
    broken_method nan(2, true);
    const auto q = sim.run(sc, ep, nan);
    EXPECT_TRUE(q.failed);
    EXPECT_NE(q.error.find("NaN"), std::string::npos) << q.error;
    hype::sim::episode bad = ep;
    bad.steps = 100000;
    EXPECT_THROW((void)sim.run(sc, bad, nan), hype::invalid_argument);
}

TEST(Simulator, EpisodesAreDeterministicAndHypeDrivesThem) {
    const hype::scene& sc = lankershim();
    hype::sim::simulator sim(short_episodes());
    const auto ep = hype::sim::find_episodes(sc, sim.config().rule).at(0);
    hype::planner_config cfg;
    cfg.search.iterations = 50;
    hype::planner_method<hype::hype_planner> a("hype", hype::hype_planner(cfg)), b("hype", hype::hype_planner(cfg));
    const auto ra = sim.run(sc, ep, a), rb = sim.run(sc, ep, b);
    ASSERT_FALSE(ra.failed) << ra.error;
    ASSERT_EQ(ra.history.ego.size(), rb.history.ego.size());
    for (std::size_t k = 0; k < ra.history.ego.size(); ++k) EXPECT_EQ(ra.history.ego[k], rb.history.ego[k]);
    EXPECT_EQ(ra.report.score, rb.report.score);
    // The ego moved: hype drives on rather than standing.
    const double moved = std::hypot(ra.history.ego.back().x - ra.history.ego.front().x, ra.history.ego.back().y - ra.history.ego.front().y);
    EXPECT_GT(moved, 5.0);
}
#else
TEST(Simulator, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
