// libFuzzer target: the planner on a case made from arbitrary tracks. A straight three-lane road holds up
// to four agents whose states (positions, headings, speeds, sizes) are the fuzzer's bits, NaN and inf
// included; agent 0 is the ego. make_case, the logged route and one planning cycle of HYPE (a small
// search with a wall-clock budget) must end in a plan or in hype's own errors: anything else (a crash,
// another exception, undefined behaviour, a large allocation) is a finding.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include <hype/core/error.hpp>
#include <hype/planner/planner.hpp>
#include <hype/scene/route.hpp>
#include <hype/scene/scene.hpp>

#include "fuzz_bytes.hpp"

namespace {

// The fuzzer's bytes as values, and as doubles mostly near a value.
struct case_bytes : hype_fuzz::fuzz_bytes {
    // A double near `base` most of the time (so that cases get planned), any bits sometimes.
    double near(double base, double spread) {
        const std::uint8_t mode = take<std::uint8_t>();
        if (mode < 16) return take<double>();
        return base + spread * (static_cast<double>(take<std::int16_t>()) / 32768.0);
    }
};

hype::scene fuzz_road() {
    hype::scene sc;
    sc.id = "USA_Fuzz-1_1_T-1";
    for (int k = 0; k < 3; ++k) {
        hype::lane l;
        l.id = k + 1;
        for (double x = -100.0; x <= 300.0; x += 25.0) {
            l.left.push_back({x, 3.5 * k + 1.75});
            l.right.push_back({x, 3.5 * k - 1.75});
        }
        l.speed_limit = 15.0;
        if (k + 1 < 3) l.left_neighbor = {k + 2, true};
        if (k > 0) l.right_neighbor = {k, true};
        sc.map.add(l);
    }
    sc.map.build_index();
    return sc;
}

// One planner for every input (as a tool plans case after case): a small search with a wall-clock budget.
hype::hype_planner& fuzz_planner() {
    static hype::hype_planner planner = [] {
        hype::planner_config cfg;
        cfg.search.iterations = 20;
        cfg.cycle_budget_s = 0.05;
        return hype::hype_planner(cfg);
    }();
    return planner;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const hype::scene road = fuzz_road();
    case_bytes in{{data, size}};
    hype::scene sc = road;
    const std::size_t agents = 1 + in.take<std::uint8_t>() % 4;
    for (std::size_t i = 0; i < agents; ++i) {
        hype::agent a;
        a.id = static_cast<std::int64_t>(i + 1);
        a.cls = hype::agent_class::car;
        a.length = in.near(4.5, 4.0);
        a.width = in.near(1.8, 1.0);
        const int first = in.take<std::uint8_t>() % 4, steps = 8 + in.take<std::uint8_t>() % 40;
        double x = in.near(-20.0 + 15.0 * static_cast<double>(i), 30.0), y = in.near(0.0, 6.0);
        for (int k = first; k < first + steps; ++k) {
            const double v = in.near(10.0, 10.0), h = in.near(0.0, 0.3);
            a.track.push_back({k, x, y, h, v, in.near(0.0, 3.0), true});
            x += 0.1 * v * std::cos(h);
            y += 0.1 * v * std::sin(h);
        }
        sc.agents.push_back(std::move(a));
    }
    try {
        const hype::planning_case pc = hype::make_case(sc, 0, 10 + in.take<std::uint8_t>() % 8, 10, 0);
        const hype::route rt = hype::logged_route(pc);
        const hype::plan_result r = fuzz_planner().plan(pc, rt);
        if (r.plan.states.size() < 2) __builtin_trap();
        for (const auto& s : r.plan.states)
            if (!s.is_finite()) __builtin_trap();  // a plan is finite or refused
    } catch (const hype::invalid_argument&) {
    } catch (const hype::parse_error&) {
    }
    return 0;
}
