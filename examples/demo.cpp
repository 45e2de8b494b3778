// hype_demo: one HYPE planning cycle on a bundled real scene.
//
// Reads a recorded CommonRoad scene (real NGSIM traffic, bundled), takes an agent that lasts the whole
// scene as the ego, and plans for it at one planning time with the default plug-ins (lane-following
// proposals, ego-conditioned constant-velocity occupancy, MCTS refinement of each proposal). Prints the
// proposals, the plan, its open-loop metrics against the logged future (and those of the unrefined best
// proposal), the stage timings, and writes demo.svg: lanes, agents, the predicted occupancy of the plan's
// proposal, the proposals, the plan and the logged future.
//
// Usage: hype_demo [--learned [DIR]] [scenario.xml [step [ego-agent-id]]]   (--help: the usage)
//        (default: the bundled USA_Lanker-1_1_T-1.xml, step 10, the agent choose_ego picks)
// --learned plans with the trained reference networks of DIR (default: the shipped models/ngsim-realtime,
// docs/training.md) instead of the rule-based plug-ins.
//
// hype_demo --solution FILE [--vehicle-type N] [scenario.xml] plans instead for the file's first planning
// problem (an ego that is not among the recorded agents: its initial state, extrapolated at constant
// velocity for the second of history the planner needs, hype/scene/problem.hpp) with the kinematic
// bicycle and the box of CommonRoad vehicle type N (1 FORD_ESCORT, 2 BMW_320i (default), 3 VW_VANAGON),
// and writes the plan as a CommonRoad solution file (KS model, cost function SM1;
// hype/io/commonroad_solution.hpp).
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <hype/eval/metrics.hpp>
#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/io/commonroad_solution.hpp>
#include <hype/planner/network_planner.hpp>
#include <hype/planner/planner.hpp>
#include <hype/scene/problem.hpp>

#include "cli.hpp"

// One timed planning cycle with `planner`, its report and demo.svg.
template <class Planner>
int report(Planner& planner, const hype::planner_config& cfg, const hype::scene& sc, const hype::planning_case& pc,
           const hype::route& rt, int step, const char* models) {
    std::printf("plug-ins: %s\n", models);
    (void)planner.plan(pc, rt);  // a first cycle sizes the buffers; the second is the one timed below
    const hype::plan_result res = planner.plan(pc, rt);

    std::printf("\nproposals (ego frame; cost of the proposal as is -> after refinement):\n");
    for (std::size_t k = 0; k < res.candidates.size(); ++k) {
        const auto& c = res.candidates[k];
        const auto& end = c.prop.traj.states.back();
        std::printf("  %c %zu  %-34s score %.3f  ends (%5.1f, %5.1f) m at %4.1f m/s   cost %8.3f -> %7.3f  (%zu nodes, depth %zu)\n",
                    k == res.best ? '*' : ' ', k, c.prop.label.c_str(), c.prop.score, end.x, end.y, end.speed,
                    c.refined.nominal_cost, c.refined.cost, c.refined.stats.nodes, c.refined.stats.max_depth);
    }
    std::printf("\nplan (candidate %zu), every 0.5 s: t, x, y, heading, speed, accel, steer\n", res.best);
    for (std::size_t t = 0; t < res.plan.states.size(); t += 5) {
        const auto& s = res.plan.states[t];
        std::printf("  %3.1f s  %6.2f %6.2f  %6.3f  %5.2f  %5.2f  %6.3f\n", 0.1 * static_cast<double>(t), s.x, s.y, s.heading,
                    s.speed, s.accel, s.steer);
    }

    // Open-loop metrics against the logged future (the other agents replay their logs).
    const auto planned = hype::evaluate_open_loop(pc, res.world_poses(pc));
    const std::vector<hype::pose2> top = hype::world_poses(res.candidates[0].prop.traj, pc.ego_frame);
    const auto unrefined = hype::evaluate_open_loop(pc, top);
    auto show = [](const char* what, const hype::open_loop_metrics& m) {
        std::string classes;
        for (const auto& e : m.collisions)
            classes += std::string(classes.empty() ? " (" : ", ") + hype::to_string(e.type) + (e.charged() ? ", at fault" : "") +
                       (e.in_recording ? ", in the recording" : "");
        if (!classes.empty()) classes += ")";
        std::printf("  %-26s collision %-3s%s  off-road %4.1f%%  progress %.3f (%.1f of %.1f m)  ADE %.2f m  FDE %.2f m\n", what,
                    m.collision ? "yes" : "no", classes.c_str(), 100.0 * m.off_road, m.progress, m.planned_progress,
                    m.logged_progress, m.ade, m.fde);
    };
    std::printf("\nagainst the logged future:\n");
    show("hype plan", planned);
    show("best proposal, unrefined", unrefined);

    const auto& tm = res.timings;
    std::printf("\nstage timings (one core): proposal %.2f ms, rasterization %.2f ms, occupancy %.2f ms, MCTS %.2f ms, "
                "total %.2f ms (the paper: 79, 136, 50, 396, 661 ms)\n",
                1e3 * tm.proposal, 1e3 * tm.rasterization, 1e3 * tm.occupancy, 1e3 * tm.mcts, 1e3 * tm.total);

    // The picture.
    hype::viz::svg_canvas canvas(hype::viz::grid_area(cfg.layout.grid), 8.0);
    hype::viz::draw_lanes(canvas, sc.map, pc.ego_frame);
    hype::viz::draw_occupancy(canvas, planner.occupancy(res.best).view());
    hype::viz::draw_agents(canvas, pc);
    for (std::size_t k = 0; k < res.candidates.size(); ++k)
        hype::viz::draw_trajectory(canvas, res.candidates[k].prop.traj.states, "#9467bd", 1.5);
    std::vector<hype::ego_state> logged;
    for (const auto& s : pc.future) {
        const hype::pose2 q = pc.ego_frame.to_local(s.pose());
        logged.push_back({q.x, q.y, q.heading, s.speed, 0.0, 0.0});
    }
    hype::viz::draw_trajectory(canvas, logged, "#000000", 1.5);
    hype::viz::draw_trajectory(canvas, res.plan.states, "#d62728", 3.0);
    canvas.text({-48.0, 47.0},
                sc.id + " step " + std::to_string(step) + ": plan (red), proposals (purple), logged future (black), occupancy of the plan's proposal",
                13.0);
    canvas.save("demo.svg");
    std::printf("\nwrote demo.svg\n");
    return 0;
}

// One planning cycle for the case of a planning problem, written as a CommonRoad solution file.
template <class Planner>
int solve(Planner& planner, const hype::planner_config& cfg, const hype::scene& sc, const hype::planning_case& pc,
          const hype::route& rt, const hype::planning_problem& problem, int vehicle_type, const std::filesystem::path& out) {
    const hype::plan_result res = planner.plan(pc, rt);
    const auto& end = res.plan.states.back();
    std::printf("plan: candidate %zu (%s), cost %.3f, ends at (%.1f, %.1f) m in the ego frame at %.1f m/s\n", res.best,
                res.candidates[res.best].prop.label.c_str(), res.cost, end.x, end.y, end.speed);
    const hype::io::solution_trajectory traj = hype::io::make_solution_trajectory(problem, res.plan, pc.ego_frame);
    hype::io::solution_options options;
    options.vehicle_type = vehicle_type;
    options.computation_time = res.timings.total;
    options.date = hype::io::commonroad_date(std::chrono::system_clock::now());
    hype::io::write_commonroad_solution(out, sc.id, sc.format_version, std::span(&traj, 1), options, cfg.vehicle);
    const int last = problem.initial.step + static_cast<int>(traj.states.size()) - 1;
    std::printf("wrote %s: %zu states, steps %d to %d (%.1f s at %.2f s), benchmark id %s\n", out.string().c_str(),
                traj.states.size(), problem.initial.step, last, sc.dt * static_cast<double>(last - problem.initial.step), sc.dt,
                hype::io::commonroad_benchmark_id(sc.id, sc.format_version, options).c_str());
    return 0;
}

hype_tools::command_line& command() {
    static hype_tools::command_line cl("hype_demo",
                                       "hype_demo: one HYPE planning cycle on a CommonRoad scene (default: a bundled NGSIM scene); "
                                       "writes demo.svg");
    return cl;
}

// A bad command line: one line naming the problem, then the usage; exit code 2.
[[noreturn]] void usage(const std::string& msg) { command().fail(msg); }

// A whole decimal integer in [lo, hi], or a usage error naming `what`.
long long integer_arg(const std::string& s, long long lo, long long hi, const char* what) {
    const auto v = hype_tools::parse_whole(s, static_cast<unsigned long long>(lo), static_cast<unsigned long long>(hi));
    if (!v) usage(std::string("bad ") + what + " '" + s + "'");
    return static_cast<long long>(*v);
}

int main(int argc, char** argv) try {
    std::vector<std::string> args;
    std::filesystem::path learned;
    std::filesystem::path solution;
    int vehicle_type = 0;  // 0: not given
    {
        hype_tools::command_line& cl = command();
        CLI::App& app = cl.app();
        app.add_option("SCENARIO.xml STEP EGO_ID", args,
                       "the scenario (default: the bundled USA_Lanker-1_1_T-1.xml), the planning step and the ego's agent id")
            ->expected(0, 3)
            ->type_name("");
        std::string learned_arg;
        app.add_option("--learned", learned_arg,
                       "plan with the trained reference networks of DIR (default: the shipped models/ngsim-realtime)")
            ->type_name("[DIR]");
        app.add_option("--solution", solution,
                       "plan for the scenario's first planning problem and write it as a CommonRoad solution")
            ->type_name("FILE");
        cl.add_whole("--vehicle-type", vehicle_type, 1, 3, "with --solution: CommonRoad vehicle 1 FORD_ESCORT, 2 BMW_320i (default), 3 VW_VANAGON");
        hype_tools::joined_arguments joined(
            argc, argv, "--learned", [](const std::string& d) { return std::filesystem::is_directory(d); }, "shipped");
        cl.parse(joined.argc(), joined.argv());
        if (learned_arg == "shipped") learned = std::filesystem::path(HYPE_MODELS_DIR) / hype::network_files::shipped_folder;
        else if (!learned_arg.empty()) learned = learned_arg;
    }
    if (vehicle_type != 0 && solution.empty()) usage("--vehicle-type needs --solution");
    if (!solution.empty() && args.size() > 1) usage("--solution plans the scenario's first planning problem: no STEP or EGO_ID");
    const std::filesystem::path file =
        !args.empty() ? std::filesystem::path(args[0]) : std::filesystem::path(HYPE_DATA_DIR) / "commonroad/USA_Lanker-1_1_T-1.xml";
    hype::scene sc = hype::io::read_commonroad(file);

    if (!solution.empty()) {
        // The file's first planning problem: its ego as an agent with an extrapolated history, the
        // CommonRoad vehicle's bicycle and box, a route through its goal lanes (or straight on).
        if (vehicle_type == 0) vehicle_type = 2;
        if (sc.problems.empty())
            throw hype::invalid_argument(file.string() + ": the scenario has no planning problem (--solution plans for one)");
        hype::planner_config cfg;
        cfg.vehicle = hype::io::commonroad_bicycle(vehicle_type);
        if (std::abs(cfg.search.dt - sc.dt) > 1e-9)
            throw hype::invalid_argument(file.string() + ": the scenario's time step " + std::to_string(sc.dt) +
                                         " s is not the planner's " + std::to_string(cfg.search.dt) + " s");
        const hype::io::commonroad_vehicle vehicle = hype::io::commonroad_vehicle_parameters(vehicle_type);
        hype::problem_agent_options agent_options;
        agent_options.length = vehicle.length;
        agent_options.width = vehicle.width;
        const hype::planning_case pc = hype::make_problem_case(sc, 0, agent_options);
        const hype::planning_problem& problem = sc.problems.front();
        const hype::route rt = hype::problem_route(sc, 0);
        std::printf("hype demo: %s (%zu lanes, %zu agents), planning problem %lld at step %d: %.1f m/s, %zu other agents, "
                    "route %.0f m, vehicle %d (%s)\n",
                    sc.id.c_str(), sc.map.size(), sc.agents.size() - 1, static_cast<long long>(problem.id), problem.initial.step,
                    problem.initial.speed, pc.others.size(), rt.length(), vehicle_type, vehicle.name);
        if (learned.empty()) {
            hype::hype_planner planner(cfg);
            return solve(planner, cfg, sc, pc, rt, problem, vehicle_type, solution);
        }
        hype::network_planner planner = hype::make_network_planner(learned / hype::network_files::proposal_file,
                                                                   learned / hype::network_files::unet_file, cfg);
        return solve(planner, cfg, sc, pc, rt, problem, vehicle_type, solution);
    }
    std::size_t ego = hype::choose_ego(sc);
    if (args.size() > 2) {
        const long long id = integer_arg(args[2], 0, std::numeric_limits<long long>::max(), "ego id");
        bool found = false;
        for (std::size_t i = 0; i < sc.agents.size(); ++i)
            if (sc.agents[i].id == id) {
                ego = i;
                found = true;
            }
        if (!found) throw hype::invalid_argument("no agent with id " + std::to_string(id));
    }
    const auto steps = hype::planning_steps(sc, ego);
    if (steps.empty()) throw hype::invalid_argument("the ego has no 1 s of history and 3 s of future in this scene");
    const int step = args.size() > 1 ? static_cast<int>(integer_arg(args[1], 0, 1'000'000'000, "step")) : steps.front();
    const hype::planning_case pc = hype::make_case(sc, ego, step);
    const hype::route rt = hype::logged_route(pc);

    std::printf("hype demo: %s (%zu lanes, %zu agents), ego agent %lld at step %d: %.1f m/s, %zu other agents, route %.0f m\n",
                sc.id.c_str(), sc.map.size(), sc.agents.size(), static_cast<long long>(pc.ego_agent().id), step,
                pc.current().speed, pc.others.size(), rt.length());

    // The planner: K = 3 proposals, 200 MCTS iterations each, ego-conditioned occupancy; the rule-based
    // plug-ins, or the trained networks.
    hype::planner_config cfg;
    if (learned.empty()) {
        hype::hype_planner planner(cfg);
        return report(planner, cfg, sc, pc, rt, step, "lane-following proposals, constant-velocity occupancy");
    }
    hype::network_planner planner = hype::make_network_planner(learned / hype::network_files::proposal_file,
                                                               learned / hype::network_files::unet_file, cfg);
    return report(planner, cfg, sc, pc, rt, step, ("the trained networks of " + learned.string()).c_str());
} catch (const std::exception& e) {
    std::fprintf(stderr, "hype_demo: %s\n", e.what());
    return 1;
}

