// The planner under hostile input: every planning case of the bundled real scenes, perturbed in each of
// the ways below, either gives a finite plan of the full horizon or raises hype::invalid_argument; no
// other exception, no crash, no NaN (CI runs this under ASan and UBSan too).
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <hype/planner/planner.hpp>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_STRESS_TEST_IO 1
#endif

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr double inf = std::numeric_limits<double>::infinity();

bool finite_state(const hype::ego_state& s) {
    return s.is_finite() && std::isfinite(s.speed) && std::isfinite(s.accel) && std::isfinite(s.steer);
}

// One perturbation of a planning case (and its route), and what the planner must do with it.
struct perturbation {
    const char* name;
    enum { plans, refuses, either } expect;
    std::function<void(hype::planning_case&, hype::route&)> apply;
};

#ifdef HYPE_STRESS_TEST_IO
TEST(PlannerStress, PerturbedRealCasesPlanFinitelyOrRaiseHypesError) {
    const std::vector<perturbation> perturbations{
        {"none", perturbation::plans, [](auto&, auto&) {}},
        {"NaN ego x", perturbation::refuses, [](auto& c, auto&) { c.history.back().x = nan; }},
        {"infinite history heading", perturbation::refuses, [](auto& c, auto&) { c.history.front().heading = inf; }},
        {"NaN ego speed", perturbation::refuses, [](auto& c, auto&) { c.history.back().speed = nan; }},
        {"ego 10 km off the map", perturbation::refuses,
         [](auto& c, auto&) {
             for (auto& s : c.history) s.x += 1e4;
             c.ego_frame = hype::frame2(c.history.back().pose());
         }},
        {"ego at 150 m/s (its proposals leave the grid)", perturbation::either,
         [](auto& c, auto&) {
             for (auto& s : c.history) s.speed = 150.0;
         }},
        {"ego accelerating at 1e6 m/s^2", perturbation::either,
         [](auto& c, auto&) {
             c.history.back().accel = 1e6;
             c.history.back().has_accel = true;
         }},
        {"empty route", perturbation::either, [](auto&, auto& r) { r = hype::route{}; }},
        {"one-point route", perturbation::either,
         [](auto& c, auto& r) {
             r = hype::route{};
             r.centerline = {c.history.back().position()};
             r.s = {0.0};
         }},
        {"no other road users", perturbation::plans, [](auto& c, auto&) { c.others.clear(); }},
        {"a single history state", perturbation::either,
         [](auto& c, auto&) { c.history.erase(c.history.begin(), c.history.end() - 1); }},
    };
    hype::planner_config cfg;
    cfg.search.iterations = 20;  // the cycle's paths, not its quality: keep thousands of cycles quick
    hype::hype_planner planner(cfg);
    std::size_t cycles = 0, planned = 0, refused = 0;
    for (const auto& file : hype::io::list_commonroad_files(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad")) {
        const hype::scene sc = hype::io::read_commonroad(file);
        for (std::size_t e = 0; e < sc.agents.size(); ++e)
            for (int step : hype::planning_steps(sc, e, 10, 30, 10)) {
                const hype::planning_case base = hype::make_case(sc, e, step);
                const hype::route base_route = hype::logged_route(base);
                for (const perturbation& p : perturbations) {
                    hype::planning_case c = base;
                    hype::route r = base_route;
                    p.apply(c, r);
                    const std::string what = file.filename().string() + " ego " + std::to_string(sc.agents[e].id) +
                                             " step " + std::to_string(step) + ": " + p.name;
                    ++cycles;
                    bool ok = false;
                    try {
                        const hype::plan_result res = planner.plan(c, r);
                        ok = true;
                        ++planned;
                        ASSERT_EQ(res.plan.states.size(), cfg.search.horizon + 1) << what;
                        for (const auto& s : res.plan.states) {
                            ASSERT_TRUE(finite_state(s)) << what;
                        }
                        ASSERT_TRUE(std::isfinite(res.cost)) << what;
                    } catch (const hype::invalid_argument& err) {
                        ++refused;
                        EXPECT_NE(std::string(err.what()), "") << what;
                    }
                    if (p.expect == perturbation::plans) {
                        EXPECT_TRUE(ok) << what << " was refused";
                    } else if (p.expect == perturbation::refuses) {
                        EXPECT_FALSE(ok) << what << " was planned";
                    }
                }
            }
    }
    EXPECT_GT(cycles, 1000u);
    EXPECT_GT(planned, 0u);
    EXPECT_GT(refused, 0u);
}

// Other road users with NaN, infinite or absurd states or sizes in the scene itself.
TEST(PlannerStress, HostileOtherRoadUsersPlanFinitelyOrRaiseHypesError) {
    const hype::scene clean =
        hype::io::read_commonroad(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad/USA_US101-4_1_T-1.xml");
    const std::size_t ego = hype::choose_ego(clean);
    const std::vector<std::function<void(hype::agent&)>> edits{
        [](hype::agent& a) { for (auto& s : a.track) s.x = nan; },
        [](hype::agent& a) { for (auto& s : a.track) s.speed = inf; },
        [](hype::agent& a) { for (auto& s : a.track) s.heading = 1e12; },
        [](hype::agent& a) { a.length = 0.0; },
        [](hype::agent& a) { a.width = nan; },
        [](hype::agent& a) { a.length = 1e6; },
    };
    hype::planner_config cfg;
    cfg.search.iterations = 20;
    hype::hype_planner planner(cfg);
    std::size_t cycles = 0;
    for (std::size_t k = 0; k < edits.size(); ++k) {
        hype::scene sc = clean;
        for (std::size_t i = 0; i < sc.agents.size(); ++i)
            if (i != ego) edits[k](sc.agents[i]);
        for (int step : hype::planning_steps(sc, ego, 10, 30, 10)) {
            const hype::planning_case c = hype::make_case(sc, ego, step);
            ++cycles;
            try {
                const hype::plan_result res = planner.plan(c, hype::logged_route(c));
                for (const auto& s : res.plan.states) {
                    ASSERT_TRUE(finite_state(s)) << "edit " << k << " step " << step;
                }
                ASSERT_TRUE(std::isfinite(res.cost)) << "edit " << k << " step " << step;
            } catch (const hype::invalid_argument&) {
            }
        }
    }
    EXPECT_GT(cycles, 10u);
}
#else
TEST(PlannerStress, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
