// hype_simulate: closed-loop simulation of planners on CommonRoad scenes, scored the nuPlan way
// (nuPlan-style: docs/closed-loop.md).
//
// Every logged vehicle with 2 s of history and at least 5 s after it is an ego (episode_rule); its log
// is the expert. Each step (0.1 s) the planner plans from the ego's simulated history, the two-stage
// controller (LQR tracker + lagged bicycle) moves the ego, and the traffic replays its log (--non-reactive,
// the default) or, with --reactive, the vehicles present at the start follow lanes by IDM (nuPlan's IDM
// agents) and the others replay. Both flags run both modes.
// Prints per method the mean score, the at-fault collision rate and each metric, per site and overall,
// and writes a row per episode and method (--csv / --jsonl).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <hype/eval/closed_loop.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/experiments/methods.hpp>
#include <hype/sim/episode.hpp>
#include <hype/sim/pdm_closed.hpp>
#include <hype/sim/scored_hybrid.hpp>
#include <hype/sim/simulator.hpp>
#include <hype/sim/animation.hpp>

#include "inputs.hpp"
#include "text.hpp"

using hype_tools::csv_field;
using hype_tools::json_escape;

namespace {

constexpr const char* usage_line =
    "usage: hype_simulate [DIR_OR_FILE ...] [--methods M,M,...] [--non-reactive] [--reactive] [--shard I/N] [--max-episodes N] "
    "[--history S] [--min-episode S] [--max-episode S] [--csv FILE] [--jsonl FILE] [--strict] [--quiet]\n"
    "  [--animate FILE.svg] [--animate-episode N] [--still FILE.svg] [--still-step K]\n"
    "  methods: log-replay, constant-velocity, idm-lane-following, proposal-only, hype, hype-paper, pdm-closed,\n"
    "  hype-scored (HYPE's candidates chosen with PDM-Closed's by PDM's scorer), hype-oracle and hype-scored-oracle\n"
    "  (the log's future boxes as the occupancy: non-reactive traffic only),\n"
    "  hype-learned, proposal-only-learned and hype_evaluate --learned's other methods (hype-learned-M0, -M1,\n"
    "  -proposals, -occupancy, -prior, -prior-M1, -prior-occupancy, -raise, -raise-occupancy, -mixed, -mixed-raise:\n"
    "  the shipped networks)\n"
    "  "
    "(default: log-replay,constant-velocity,idm-lane-following,hype)\n";

[[noreturn]] void usage(const std::string& msg) {
    std::fprintf(stderr, "hype_simulate: %s\n%s", msg.c_str(), usage_line);
    std::exit(2);
}

struct options {
    std::vector<std::filesystem::path> inputs;
    std::vector<std::string> methods{"log-replay", "constant-velocity", "idm-lane-following", "hype"};
    std::size_t shard = 0, shards = 1;
    std::size_t max_episodes = 0;  // 0: all
    double history_s = 2.0, min_episode_s = 5.0, max_episode_s = 15.0;
    std::string csv, jsonl;
    bool strict = false, quiet = false;
    std::string animate, still;  // --animate / --still: pictures of episode animate_episode, the first method
    long long animate_episode = 0, still_step = -1;  // still_step -1: the episode's middle step
    bool non_reactive = false, reactive = false;  // neither given: non-reactive only
};

double seconds_arg(const std::string& v, const char* what) {
    const std::optional<double> x = hype_tools::parse_number(v);
    if (!x || *x <= 0.0 || *x > 3600.0) usage(std::string("bad value '") + v + "' for " + what);
    return *x;
}

options parse(int argc, char** argv) {
    options o;
    auto need = [&](int& i) -> std::string {
        if (i + 1 >= argc) usage(std::string("missing value after ") + argv[i]);
        return argv[++i];
    };
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--methods") {
            o.methods = hype_tools::comma_items(need(i));
            if (o.methods.empty() || std::ranges::find(o.methods, "") != o.methods.end()) usage("--methods: an empty name");
            if (o.methods.size() > 64) usage("--methods: more than 64 names");
        } else if (a == "--non-reactive") {
            o.non_reactive = true;
        } else if (a == "--reactive") {
            o.reactive = true;
        } else if (a == "--shard") {
            const std::string v = need(i);
            const auto slash = v.find('/');
            try {
                if (slash == std::string::npos) throw std::invalid_argument("no slash");
                o.shard = std::stoul(v.substr(0, slash));
                o.shards = std::stoul(v.substr(slash + 1));
            } catch (const std::exception&) {
                usage("--shard takes I/N");
            }
            if (o.shards == 0 || o.shard >= o.shards || o.shards > 100000) usage("--shard I/N needs 0 <= I < N <= 100000");
        } else if (a == "--max-episodes") {
            const std::string v = need(i);
            std::size_t used = 0;
            try {
                o.max_episodes = std::stoul(v, &used);
            } catch (const std::exception&) {
                used = 0;
            }
            if (used != v.size() || v[0] == '-' || o.max_episodes > 100'000'000) usage("bad value " + v + " for --max-episodes");
        } else if (a == "--history") o.history_s = seconds_arg(need(i), "--history");
        else if (a == "--min-episode") o.min_episode_s = seconds_arg(need(i), "--min-episode");
        else if (a == "--max-episode") o.max_episode_s = seconds_arg(need(i), "--max-episode");
        else if (a == "--csv") o.csv = need(i);
        else if (a == "--jsonl") o.jsonl = need(i);
        else if (a == "--strict") o.strict = true;
        else if (a == "--quiet") o.quiet = true;
        else if (a == "--animate") o.animate = need(i);
        else if (a == "--still") o.still = need(i);
        else if (a == "--animate-episode" || a == "--still-step") {
            const std::string v = need(i);
            const std::optional<double> x = hype_tools::parse_number(v);
            if (!x || *x < 0.0 || *x > 1e8 || *x != std::floor(*x)) usage("bad value '" + v + "' for " + a);
            (a == "--still-step" ? o.still_step : o.animate_episode) = static_cast<long long>(*x);
        }
        else if (a == "--help" || a == "-h") {
            std::printf("hype_simulate: closed-loop simulation of planners on CommonRoad files, nuPlan-style scores "
                        "(docs/closed-loop.md)\n%s"
                        "A file that cannot be read is reported and skipped (exit code 1; --strict: stop at it); so is an\n"
                        "episode whose planner fails (counted as failed in the tables). --max-episodes caps this shard's episodes.\n"
                        "--animate FILE.svg writes an animation (SVG, plays in a browser) of episode N (--animate-episode,\n"
                        "default 0: the first episode run) driven by the first of --methods; --still FILE.svg the same\n"
                        "picture frozen at step K of it (--still-step, default the middle step).\n",
                        usage_line);
            std::exit(0);
        } else if (!a.empty() && a[0] == '-') usage("unknown option " + a);
        else o.inputs.emplace_back(a);
    }
    if (o.min_episode_s > o.max_episode_s) usage("--min-episode must not exceed --max-episode");
    if ((o.animate_episode != 0 || o.still_step >= 0) && o.animate.empty() && o.still.empty())
        usage("--animate-episode and --still-step need --animate or --still");
    if (o.still_step >= 0 && o.still.empty()) usage("--still-step needs --still");
    if (o.inputs.empty()) o.inputs.emplace_back(std::filesystem::path(HYPE_DATA_DIR) / "commonroad");
    if (!o.reactive) o.non_reactive = true;
    for (const std::string& m : o.methods)
        if (o.reactive && m.find("oracle") != std::string::npos)
            usage(m + ": the oracle reads the log's future, which is the truth only in non-reactive traffic (drop --reactive)");
    return o;
}

// The method of a --methods name (hype::make_method; the learned ones from the shipped networks,
// models/ngsim-realtime, docs/networks.md).
std::unique_ptr<hype::planning_method> make_method(const std::string& name, const hype::planner_config& cfg) {
    const std::filesystem::path dir = std::filesystem::path(HYPE_MODELS_DIR) / hype::network_files::shipped_folder;
    if (auto m = hype::make_method(name, cfg, dir)) return m;
    if (name.starts_with("hype-learned") || name == "proposal-only-learned")
        usage(name + ": no such learned method, or its trained weights are not in " + dir.string());
    usage("unknown method " + name);
}

// --animate / --still: the pictures of one episode (hype/sim/animation.hpp).
void write_pictures(const options& o, const hype::scene& sc, const hype::sim::episode_result& r) {
    hype::sim::animation_options ao;
    ao.scene = sc.id;
    auto save = [](const std::string& path, const auto& write) {
        std::ofstream f(path);
        if (!f) throw hype::invalid_argument("cannot write " + path);
        write(f);
        if (!f) throw hype::invalid_argument("cannot write " + path);
    };
    const long long n = static_cast<long long>(r.history.ego.size());
    if (!o.animate.empty()) {
        save(o.animate, [&](std::ostream& f) { hype::sim::write_episode_animation(f, sc.map, r, ao); });
        std::printf("hype_simulate: animation of %s ego %lld (%s, %lld steps) written to %s\n", sc.id.c_str(),
                    static_cast<long long>(r.ego_id), r.method.c_str(), n, o.animate.c_str());
    }
    if (!o.still.empty()) {
        const long long k = o.still_step >= 0 ? o.still_step : (n - 1) / 2;
        if (k >= n)
            throw hype::invalid_argument("--still-step " + std::to_string(k) + ": the episode has steps 0 to " + std::to_string(n - 1));
        save(o.still, [&](std::ostream& f) { hype::sim::write_episode_still(f, sc.map, r, static_cast<int>(k), ao); });
        std::printf("hype_simulate: still of %s ego %lld (%s) at step %lld written to %s\n", sc.id.c_str(),
                    static_cast<long long>(r.ego_id), r.method.c_str(), k, o.still.c_str());
    }
}

// Per method and site: the reports and the failures.
struct tally {
    std::vector<hype::closed_loop_report> reports;
    std::size_t failed = 0;
    double planner_s = 0.0, simulator_s = 0.0;
    std::size_t steps = 0;
};

void print_table(const std::string& title, const std::map<std::string, tally>& by_method, const std::vector<std::string>& order) {
    std::printf("\n%s\n", title.c_str());
    std::printf("  %-20s %5s %5s %6s %7s | %6s %6s %6s %6s | %6s %6s %6s %6s | %8s %8s\n", "method", "eps", "fail", "score",
                "atfault", "coll", "drive", "prog>", "dir", "progr", "ttc", "speed", "comf", "plan ms", "sim ms");
    for (const std::string& m : order) {
        const auto it = by_method.find(m);
        if (it == by_method.end()) continue;
        const tally& t = it->second;
        if (t.reports.empty()) {
            std::printf("  %-20s %5zu %5zu  (every episode failed)\n", m.c_str(), t.failed, t.failed);
            continue;
        }
        const hype::closed_loop_summary s = hype::summarize_closed_loop(t.reports);
        double at_fault = 0.0;
        for (const auto& r : t.reports) at_fault += r.collisions.score < 1.0 ? 1.0 : 0.0;
        const double n = static_cast<double>(t.reports.size());
        const double steps = t.steps ? static_cast<double>(t.steps) : 1.0;
        std::printf("  %-20s %5zu %5zu %6.3f %7.3f | %6.3f %6.3f %6.3f %6.3f | %6.3f %6.3f %6.3f %6.3f | %8.2f %8.3f\n", m.c_str(),
                    t.reports.size() + t.failed, t.failed, s.score, at_fault / n, s.collisions, s.drivable_area, s.making_progress,
                    s.driving_direction, s.progress, s.ttc, s.speed_limit, s.comfort, 1e3 * t.planner_s / steps,
                    1e3 * t.simulator_s / steps);
    }
}

}  // namespace

int main(int argc, char** argv) try {
    const options o = parse(argc, argv);
    hype::planner_config cfg;
    std::vector<std::unique_ptr<hype::planning_method>> methods;
    for (const std::string& m : o.methods) methods.push_back(make_method(m, cfg));

    const std::vector<std::filesystem::path> files = hype_tools::files_of(o.inputs, "hype_simulate");
    std::FILE* csv = nullptr;
    std::ofstream jsonl;
    if (!o.csv.empty()) {
        csv = std::fopen(o.csv.c_str(), "w");
        if (!csv) throw hype::invalid_argument("cannot write " + o.csv);
        std::fprintf(csv, "file,site,scene,ego,start_step,steps,method,mode,failed,score,at_fault_collision,"
                          "no_ego_at_fault_collisions,drivable_area_compliance,ego_is_making_progress,driving_direction_compliance,"
                          "ego_progress_along_expert_route,time_to_collision_within_bound,speed_limit_compliance,ego_is_comfortable,"
                          "planner_ms_per_step,simulator_ms_per_step,error\n");
    }
    if (!o.jsonl.empty()) {
        jsonl.open(o.jsonl);
        if (!jsonl) throw hype::invalid_argument("cannot write " + o.jsonl);
    }

    hype::sim::simulation_config sc_cfg;
    const double dt = 0.1;
    sc_cfg.rule.history_steps = static_cast<int>(std::lround(o.history_s / dt));
    sc_cfg.rule.min_steps = static_cast<int>(std::lround(o.min_episode_s / dt));
    sc_cfg.rule.max_steps = static_cast<int>(std::lround(o.max_episode_s / dt));
    sc_cfg.planner_history_steps = std::min(sc_cfg.planner_history_steps, sc_cfg.rule.history_steps);
    sc_cfg.record_plans = !o.animate.empty() || !o.still.empty();  // the plans only for the pictures
    hype::sim::simulator sim(sc_cfg);

    // The episodes of every file first (for the shard, the progress bar and the length table).
    struct job {
        std::size_t file;
        hype::sim::episode ep;
    };
    std::vector<hype::scene> scenes(files.size());
    std::vector<bool> read(files.size(), false);
    std::vector<job> jobs;
    std::size_t skipped = 0, index = 0;
    for (std::size_t f = 0; f < files.size(); ++f) {
        try {
            scenes[f] = hype_tools::read_scene("hype_simulate", files[f]);
            read[f] = true;
        } catch (const std::exception& e) {
            ++skipped;
            if (hype_tools::stop_at_unreadable("hype_simulate", files[f], e, o.strict)) return 1;
            continue;
        }
        if (std::abs(scenes[f].dt - dt) > 1e-9) {
            std::fprintf(stderr, "hype_simulate: skipping %s: time step %g s, the simulation runs at 0.1 s\n", files[f].string().c_str(),
                         scenes[f].dt);
            ++skipped;
            continue;
        }
        for (const hype::sim::episode& ep : hype::sim::find_episodes(scenes[f], sc_cfg.rule)) {
            if (index++ % o.shards == o.shard) jobs.push_back({f, ep});
        }
    }
    if (o.max_episodes > 0 && jobs.size() > o.max_episodes) jobs.resize(o.max_episodes);
    const bool pictures = !o.animate.empty() || !o.still.empty();
    bool pictured = false;
    if (pictures && static_cast<std::size_t>(o.animate_episode) >= jobs.size()) {
        std::fprintf(stderr, "hype_simulate: --animate-episode %lld: only %zu episode(s) to run\n", o.animate_episode, jobs.size());
        return 2;
    }

    // How many episodes of which length (whole seconds).
    std::map<int, std::size_t> lengths;
    for (const job& j : jobs) ++lengths[j.ep.steps / 10];
    std::printf("hype_simulate: %zu files, %zu episodes (shard %zu/%zu; %.1f s of history, %.1f to %.1f s of episode), "
                "%s traffic\n  episodes by length:",
                files.size() - skipped, jobs.size(), o.shard, o.shards, o.history_s, o.min_episode_s, o.max_episode_s,
                o.non_reactive && o.reactive ? "non-reactive and reactive" : (o.reactive ? "reactive" : "non-reactive"));
    for (const auto& [s, n] : lengths) std::printf(" %d-%d s: %zu;", s, s + 1, n);
    std::printf("\n");

    std::vector<hype::sim::traffic_mode> modes;
    if (o.non_reactive) modes.push_back(hype::sim::traffic_mode::non_reactive);
    if (o.reactive) modes.push_back(hype::sim::traffic_mode::reactive);
    std::map<std::string, std::map<std::string, std::map<std::string, tally>>> by_site;  // mode -> site -> method -> tally
    std::map<std::string, std::map<std::string, tally>> overall;                        // mode -> method -> tally
    std::vector<std::string> order;
    for (const auto& m : methods) order.push_back(m->name());
    std::size_t failed_total = 0;
    for (std::size_t j = 0; j < jobs.size(); ++j) {
        const job& jb = jobs[j];
        const hype::scene& sc = scenes[jb.file];
        const std::string site = hype_tools::site_of(files[jb.file]);
        if (!o.quiet) hype_tools::progress_bar(j, jobs.size(), sc.id + " ego " + std::to_string(sc.agents[jb.ep.ego].id));
        for (auto& m : methods)
          for (const hype::sim::traffic_mode mode : modes) {
            const hype::sim::episode_result r = sim.run(sc, jb.ep, *m, mode);
            if (pictures && !pictured && j == static_cast<std::size_t>(o.animate_episode) && m == methods.front()) {
                write_pictures(o, sc, r);  // the first mode of the first method
                pictured = true;
            }
            const std::string md = hype::sim::to_string(mode);
            for (tally* t : {&by_site[md][site][r.method], &overall[md][r.method]}) {
                if (r.failed)
                    ++t->failed;
                else
                    t->reports.push_back(r.report);
                t->planner_s += r.planner_s;
                t->simulator_s += r.simulator_s;
                t->steps += static_cast<std::size_t>(r.history.ego.size() > 0 ? r.history.ego.size() - 1 : 0);
            }
            failed_total += r.failed ? 1 : 0;
            const auto& rep = r.report;
            const double steps = std::max<std::size_t>(1, r.history.ego.size() > 0 ? r.history.ego.size() - 1 : 0);
            if (csv)
                std::fprintf(csv, "%s,%s,%s,%lld,%d,%d,%s,%s,%d,%.6f,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.4f,%.4f,%s\n",
                             csv_field(files[jb.file].filename().string()).c_str(), csv_field(site).c_str(), csv_field(sc.id).c_str(), static_cast<long long>(r.ego_id),
                             jb.ep.start_step, jb.ep.steps, r.method.c_str(), hype::sim::to_string(r.mode), r.failed ? 1 : 0,
                             r.failed ? 0.0 : rep.score, !r.failed && rep.collisions.score < 1.0 ? 1 : 0, rep.collisions.score,
                             rep.drivable_area.score, rep.making_progress, rep.driving_direction.score, rep.progress.ratio,
                             rep.ttc.score, rep.speed_limit.score, rep.comfort.score, 1e3 * r.planner_s / steps,
                             1e3 * r.simulator_s / steps, csv_field(r.error, true).c_str());
            if (jsonl)
                jsonl << "{\"file\":\"" << json_escape(files[jb.file].filename().string()) << "\",\"site\":\"" << json_escape(site)
                      << "\",\"ego\":" << r.ego_id << ",\"start_step\":" << jb.ep.start_step << ",\"steps\":" << jb.ep.steps
                      << ",\"method\":\"" << r.method << "\",\"mode\":\"" << hype::sim::to_string(r.mode)
                      << "\",\"failed\":" << (r.failed ? "true" : "false") << ",\"score\":" << (r.failed ? 0.0 : rep.score)
                      << ",\"at_fault_collision\":" << (!r.failed && rep.collisions.score < 1.0 ? "true" : "false")
                      << ",\"no_ego_at_fault_collisions\":" << rep.collisions.score
                      << ",\"drivable_area_compliance\":" << rep.drivable_area.score
                      << ",\"ego_is_making_progress\":" << rep.making_progress
                      << ",\"driving_direction_compliance\":" << rep.driving_direction.score
                      << ",\"ego_progress_along_expert_route\":" << rep.progress.ratio
                      << ",\"time_to_collision_within_bound\":" << rep.ttc.score
                      << ",\"speed_limit_compliance\":" << rep.speed_limit.score << ",\"ego_is_comfortable\":" << rep.comfort.score
                      << ",\"error\":\"" << json_escape(r.error) << "\"}\n";
        }
    }
    if (!o.quiet) {
        hype_tools::progress_bar(jobs.size(), jobs.size(), "done");
        std::fprintf(stderr, "\n");
    }
    std::printf("\ncolumns: eps episodes, fail failed episodes, score the mean nuPlan-style score, atfault the share with an "
                "at-fault collision;\nmultipliers (means): coll, drive (drivable area), prog> (making progress), dir (driving "
                "direction); weighted (means): progr\n(progress along the expert route), ttc, speed (speed limit), comf "
                "(comfort); plan ms / sim ms: per step, planner and the rest\n");
    for (const auto& [md, sites] : by_site) {
        const std::string prefix = md == "r" ? "CL-R (reactive), " : "CL-NR (non-reactive), ";
        for (const auto& [site, m] : sites) print_table(prefix + site, m, order);
        print_table(prefix + "overall", overall[md], order);
    }
    if (csv) std::fclose(csv);
    hype_tools::report_skipped("hype_simulate", skipped, files.size());
    if (failed_total > 0) std::fprintf(stderr, "hype_simulate: %zu episode(s) failed\n", failed_total);
    return skipped > 0 || failed_total > 0 ? 1 : 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "hype_simulate: %s\n", e.what());
    return 1;
}
