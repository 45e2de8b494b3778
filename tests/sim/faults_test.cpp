// Faults in the closed loop (hype/experiments/faults.hpp, hype/sim/simulator.hpp): a planner that
// throws, plans NaN, plans one state, plans from 50 m away or misses the step deadline fails its
// episode at that step with the reason, and the simulator goes on with the next episode.
#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <string>

#include <hype/experiments/faults.hpp>
#include <hype/experiments/methods.hpp>
#include <hype/sim/episode.hpp>
#include <hype/sim/simulator.hpp>

#include "../support/episodes.hpp"

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_FAULTS_TEST_IO 1
#endif

namespace {

#ifdef HYPE_FAULTS_TEST_IO
const hype::scene& faults_scene() {
    static const hype::scene sc = hype::io::read_commonroad(std::string(HYPE_TEST_DATA_DIR) + "/commonroad/USA_Lanker-1_1_T-1.xml");
    return sc;
}

hype::sim::simulation_config faults_config() { return hype_test::bundled_scene_simulation(); }

std::unique_ptr<hype::planning_method> faulty(hype::fault_kind kind, std::size_t at, double slow_s = 0.5) {
    return std::make_unique<hype::fault_injection_method>(hype::make_method("constant-velocity", {}), kind, at, slow_s);
}

TEST(ClosedLoopFaults, EachFaultFailsItsEpisodeAtItsStepWithItsReason) {
    const hype::scene& sc = faults_scene();
    hype::sim::simulation_config cfg = faults_config();
    cfg.step_deadline_s = 0.2;
    hype::sim::simulator sim(cfg);
    const auto eps = hype::sim::find_episodes(sc, sim.config().rule);
    ASSERT_GE(eps.size(), 2u);
    const struct {
        hype::fault_kind kind;
        const char* reason;
    } cases[] = {{hype::fault_kind::throws, "fault-throw-at-3: the injected fault"},
                 {hype::fault_kind::nan, "a NaN or infinite state"},
                 {hype::fault_kind::short_plan, "fewer than 2 states"},
                 {hype::fault_kind::far_start, "the plan starts 50.0"},
                 {hype::fault_kind::slow, "past the step deadline of 0.2"}};
    auto clean = hype::make_method("constant-velocity", {});
    const hype::sim::episode_result good = sim.run(sc, eps[1], *clean);
    ASSERT_FALSE(good.failed) << good.error;
    for (const auto& c : cases) {
        const auto m = faulty(c.kind, 3);
        const hype::sim::episode_result r = sim.run(sc, eps[0], *m);
        EXPECT_TRUE(r.failed) << m->name();
        EXPECT_EQ(r.error.rfind("step " + std::to_string(eps[0].start_step + 3) + ": ", 0), 0u) << m->name() << ": " << r.error;
        EXPECT_NE(r.error.find(c.reason), std::string::npos) << m->name() << ": " << r.error;
        EXPECT_EQ(r.history.ego.size(), 4u) << m->name();  // the start and the three steps driven before the fault
        EXPECT_EQ(r.report.score, 0.0) << m->name();
        // The same method drives the next episode: reset() counts its calls again, so the fault comes at
        // that episode's fourth step too; with the fault past the episode's end, it is constant velocity.
        const auto late = faulty(c.kind, 1000);
        const hype::sim::episode_result n = sim.run(sc, eps[1], *late);
        EXPECT_FALSE(n.failed) << late->name() << ": " << n.error;
        EXPECT_EQ(n.report.score, good.report.score) << late->name();
        EXPECT_EQ(n.history.ego.size(), good.history.ego.size()) << late->name();
    }
}

TEST(ClosedLoopFaults, NoDeadlineByDefaultAndAPlanNearTheEgoIsKept) {
    const hype::scene& sc = faults_scene();
    hype::sim::simulator sim(faults_config());  // step_deadline_s 0: none
    const auto ep = hype::sim::find_episodes(sc, sim.config().rule).at(0);
    const auto slow = faulty(hype::fault_kind::slow, 2, 0.05);
    EXPECT_FALSE(sim.run(sc, ep, *slow).failed);
    hype::sim::simulation_config tight = faults_config();
    tight.max_plan_start_offset = 49.0;  // the far plan starts 50 m away: failed
    EXPECT_TRUE(hype::sim::simulator(tight).run(sc, ep, *faulty(hype::fault_kind::far_start, 0)).failed);
    tight.max_plan_start_offset = 51.0;  // within the bound: driven
    EXPECT_FALSE(hype::sim::simulator(tight).run(sc, ep, *faulty(hype::fault_kind::far_start, 0)).failed);
}
#endif

TEST(ClosedLoopFaults, TheFaultMethodsAreMadeByName) {
    for (const char* kind : {"throw", "nan", "short", "far", "slow"}) {
        const std::string name = std::string("fault-") + kind + "-at-12";
        const auto m = hype::make_method(name, {});
        ASSERT_NE(m, nullptr) << name;
        EXPECT_EQ(m->name(), name);
    }
    for (const char* bad : {"fault-throw", "fault-throw-at-", "fault-melt-at-1", "fault-nan-at-x", "fault-nan-at-1234567", "fault-nan-at--1"})
        EXPECT_EQ(hype::make_method(bad, {}), nullptr) << bad;
    EXPECT_THROW(hype::fault_injection_method(nullptr, hype::fault_kind::nan, 0), hype::invalid_argument);
    EXPECT_THROW(hype::fault_injection_method(hype::make_method("constant-velocity", {}), hype::fault_kind::slow, 0, -1.0),
                 hype::invalid_argument);
}

TEST(ClosedLoopFaults, TheSimulationConfigIsChecked) {
    hype::sim::simulation_config c;
    c.step_deadline_s = -1.0;
    EXPECT_THROW(hype::sim::simulator{c}, hype::invalid_argument);
    c.step_deadline_s = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(hype::sim::simulator{c}, hype::invalid_argument);
    c = {};
    c.max_plan_start_offset = 0.0;
    EXPECT_THROW(hype::sim::simulator{c}, hype::invalid_argument);
    c = {};
    EXPECT_NO_THROW(hype::sim::simulator{c});
}

}  // namespace
