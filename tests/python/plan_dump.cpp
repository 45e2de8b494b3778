// hype_plan_dump: one planning cycle with the C++ planner alone, for the Python tests and the overhead
// measurement (tests/python, docs/python.md).
//
// Usage: hype_plan_dump SCENE.xml PRESET SEED [STEP] [--bench N]
//   PRESET: hype or paper (the rule-based plug-ins); the ego is choose_ego's, STEP its first planning
//   step by default, the route logged_route's.
// Prints the plan's states, one per line: x y heading speed accel steer as C99 hex floats (%a), so a
// reader can compare them bit for bit. With --bench N: N more cycles after that one, then
// "median_total_s <seconds>" (the planner's own stage timing of the whole cycle).

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include <hype/io/commonroad.hpp>
#include <hype/planner/planner.hpp>

int main(int argc, char** argv) try {
    std::vector<std::string> args;
    int bench = 0;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--bench" && i + 1 < argc)
            bench = std::max(0, std::atoi(argv[++i]));
        else
            args.push_back(a);
    }
    if (args.size() < 3 || args.size() > 4) {
        std::fprintf(stderr, "usage: hype_plan_dump SCENE.xml PRESET SEED [STEP] [--bench N]\n");
        return 2;
    }
    const hype::scene sc = hype::io::read_commonroad(args[0]);
    hype::planner_config cfg;
    if (args[1] == "paper")
        cfg = hype::planner_config::paper();
    else if (args[1] != "hype")
        throw hype::invalid_argument("unknown preset " + args[1]);
    cfg.seed = std::strtoull(args[2].c_str(), nullptr, 10);
    const std::size_t ego = hype::choose_ego(sc);
    const int step = args.size() > 3 ? std::atoi(args[3].c_str()) : hype::planning_steps(sc, ego).at(0);
    const hype::planning_case pc = hype::make_case(sc, ego, step);
    const hype::route rt = hype::logged_route(pc);
    hype::hype_planner planner(cfg);
    const hype::plan_result res = planner.plan(pc, rt);
    for (const hype::ego_state& s : res.plan.states)
        std::printf("%a %a %a %a %a %a\n", s.x, s.y, s.heading, s.speed, s.accel, s.steer);
    if (bench > 0) {
        std::vector<double> totals;
        for (int i = 0; i < bench; ++i) totals.push_back(planner.plan(pc, rt).timings.total);
        std::sort(totals.begin(), totals.end());
        std::printf("median_total_s %.9g\n", totals[totals.size() / 2]);
    }
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "hype_plan_dump: %s\n", e.what());
    return 1;
}
