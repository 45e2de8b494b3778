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
#include <chrono>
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
#include <hype/experiments/closed_loop_run.hpp>
#include <hype/experiments/methods.hpp>
#include <hype/sim/episode.hpp>
#include <hype/sim/pdm_closed.hpp>
#include <hype/sim/scored_hybrid.hpp>
#include <hype/sim/simulator.hpp>
#include <hype/sim/animation.hpp>

#include "cli.hpp"
#include "inputs.hpp"
#include "progress.hpp"
#include "report.hpp"
#include "text.hpp"

namespace {

struct options {
    std::vector<std::filesystem::path> inputs;
    std::vector<std::string> methods{"log-replay", "constant-velocity", "idm-lane-following", "hype"};
    hype_tools::shard_option shard;
    std::size_t max_episodes = 0;  // 0: all
    double history_s = 2.0, min_episode_s = 5.0, max_episode_s = 15.0;
    double step_deadline_s = 0.0;  // 0: none
    std::string csv, jsonl;
    bool strict = false, quiet = false;
    std::string animate, still;  // --animate / --still: pictures of episode animate_episode, the first method
    long long animate_episode = 0, still_step = -1;  // still_step -1: the episode's middle step
    bool non_reactive = false, reactive = false;  // neither given: non-reactive only
    std::string report;  // --report DIR: DIR/index.html
};

hype_tools::command_line& command() {
    static hype_tools::command_line cl(
        "hype_simulate",
        "hype_simulate: closed-loop simulation of planners on CommonRoad files, nuPlan-style scores (docs/closed-loop.md)",
        "methods: log-replay, constant-velocity, idm-lane-following, proposal-only, hype, hype-paper, pdm-closed,\n"
        "hype-scored (HYPE's candidates chosen with PDM-Closed's by PDM's scorer), hype-oracle and hype-scored-oracle\n"
        "(the log's future boxes as the occupancy: non-reactive traffic only),\n"
        "hype-learned, proposal-only-learned and hype_evaluate --learned's other methods (hype-learned-M0, -M1,\n"
        "-proposals, -occupancy, -prior, -prior-M1, -prior-occupancy, -raise, -raise-occupancy, -mixed, -mixed-raise:\n"
        "the shipped networks) (default: log-replay,constant-velocity,idm-lane-following,hype);\n"
        "fault-<kind>-at-<K> (kind throw, nan, short, far or slow): constant velocity that fails so at the K-th step\n"
        "of each episode (a check of a pipeline: the episode is marked failed with the reason and the step)\n\n"
        "A file that cannot be read is reported and skipped (exit code 1; --strict: stop at it); so is an\n"
        "episode whose planner fails (counted as failed in the tables). --max-episodes caps this shard's episodes.\n"
        "--animate FILE.svg writes an animation (SVG, plays in a browser) of episode N (--animate-episode,\n"
        "default 0: the first episode run) driven by the first of --methods; --still FILE.svg the same\n"
        "picture frozen at step K of it (--still-step, default the middle step).");
    return cl;
}

[[noreturn]] void usage(const std::string& msg) { command().fail(msg); }

options parse(int argc, char** argv) {
    options o;
    hype_tools::command_line& cl = command();
    CLI::App& app = cl.app();
    cl.add_inputs(o.inputs, "folders of CommonRoad files, or files (default: the bundled scenes)");
    cl.add_methods(o.methods, "the planners driven (see below)");
    app.add_flag("--non-reactive", o.non_reactive, "the traffic replays its log (the default)");
    app.add_flag("--reactive", o.reactive, "the vehicles present at the start follow lanes by IDM (both flags: both modes)");
    cl.add_shard(o.shard, "episodes");
    cl.add_whole("--max-episodes", o.max_episodes, 0, 100'000'000, "at most N episodes of this shard (0: all)");
    cl.add_number("--history", o.history_s, 0.0, 3600.0, "s of logged history before an episode (default 2)");
    cl.add_number("--min-episode", o.min_episode_s, 0.0, 3600.0, "s: the shortest episode (default 5)");
    cl.add_number("--max-episode", o.max_episode_s, 0.0, 3600.0, "s: the longest episode (default 15)");
    cl.add_number("--step-deadline", o.step_deadline_s, 0.0, 3600.0,
                  "s: a planner step that takes longer fails its episode (default: no deadline)");
    app.add_option("--csv", o.csv, "one line per episode and method")->type_name("FILE");
    app.add_option("--jsonl", o.jsonl, "one JSON object per episode and method")->type_name("FILE");
    app.add_option("--animate", o.animate, "an animation (SVG) of one episode driven by the first method")->type_name("FILE.svg");
    cl.add_whole("--animate-episode", o.animate_episode, 0, 100'000'000, "the episode pictured (default 0: the first run)");
    app.add_option("--still", o.still, "a still (SVG) of that episode")->type_name("FILE.svg");
    app.add_option("--report", o.report,
                   "a page DIR/index.html: the run, the tables per mode and site with the best values marked, bar charts, and "
                   "the worst episodes of each method with their stills and animations (DIR/episodes)")
        ->type_name("DIR");
    cl.add_whole("--still-step", o.still_step, 0, 100'000'000, "the step of the still (default: the middle step)");
    cl.add_strict_quiet(o.strict, o.quiet);
    cl.parse(argc, argv);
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

// Per method and site: the reports and the failures (hype::closed_loop_totals).
using tally = hype::closed_loop_totals;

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
        std::printf("  %-20s %5zu %5zu %6.3f %7.3f | %6.3f %6.3f %6.3f %6.3f | %6.3f %6.3f %6.3f %6.3f | %8.2f %8.3f\n", m.c_str(),
                    t.episodes(), t.failed, s.score, t.at_fault_share(), s.collisions, s.drivable_area, s.making_progress,
                    s.driving_direction, s.progress, s.ttc, s.speed_limit, s.comfort, t.planner_ms_per_step(), t.simulator_ms_per_step());
    }
}

// An episode of the run for the report's worst episodes: failed ones first, then the lowest score.
struct episode_rank {
    bool failed = false;
    double score = 0.0;
    std::size_t job = 0;
    [[nodiscard]] bool worse_than(const episode_rank& o) const {
        if (failed != o.failed) return failed;
        if (score != o.score) return score < o.score;
        return job < o.job;
    }
};

// The mode's heading in the tables and the report.
std::string mode_title(const std::string& md) { return md == "r" ? "CL-R (reactive)" : "CL-NR (non-reactive)"; }

// --report DIR: DIR/index.html with the tables and charts per mode, and the worst episodes of each
// method and mode simulated again (the simulation is deterministic) with their stills and animations
// (DIR/episodes/).
template <class Jobs>
void write_simulation_report(const options& o, const std::string& command, std::size_t n_files, const std::vector<hype::scene>& scenes,
                             const std::vector<std::filesystem::path>& files, const Jobs& jobs,
                             std::vector<std::unique_ptr<hype::planning_method>>& methods, const std::vector<std::string>& order,
                             std::map<std::string, std::map<std::string, std::map<std::string, tally>>>& by_site,
                             std::map<std::string, std::map<std::string, tally>>& overall,
                             std::map<std::string, std::map<std::string, std::vector<episode_rank>>>& ranks,  // mode -> method
                             hype::sim::simulation_config cfg) {
    namespace fs = std::filesystem;
    using hype_tools::report_best;
    const fs::path dir = o.report;
    std::error_code ec;
    fs::create_directories(dir / "episodes", ec);
    if (ec) throw hype::invalid_argument("cannot create " + (dir / "episodes").string() + ": " + ec.message());
    hype_tools::html_report page("hype_simulate: closed-loop simulation");
    page.run_info({{"command", command},
                   {"commit", HYPE_GIT_COMMIT},
                   {"date", hype_tools::utc_now_iso8601()},
                   {"files", std::to_string(n_files)},
                   {"episodes", fmt::format("{} ({:.1f} s of history, {:.1f} to {:.1f} s of episode)", jobs.size(), o.history_s,
                                            o.min_episode_s, o.max_episode_s)}});
    page.paragraph("score: the mean nuPlan-style score of the episodes that ran to the end; at-fault: their share with an at-fault "
                   "collision; then the multipliers' and the weighted metrics' means. Best values are marked in each column among the "
                   "planners; the references in italics (log-replay, the expert, and the oracles, which read the logged future) take "
                   "no part. A method's name links to its worst episodes.");
    const std::vector<hype_tools::report_column> cols{
        {"episodes", "episodes run, failed ones included", 0, report_best::none},
        {"failed", "episodes whose planner failed", 0, report_best::low},
        {"score", "mean episode score", 3, report_best::high},
        {"at-fault", "share with an at-fault collision", 3, report_best::low},
        {"coll", "no at-fault collisions (multiplier)", 3, report_best::high},
        {"drive", "drivable area compliance (multiplier)", 3, report_best::high},
        {"prog>", "ego is making progress (multiplier)", 3, report_best::high},
        {"dir", "driving direction compliance (multiplier)", 3, report_best::high},
        {"progress", "progress along the expert route (weighted)", 3, report_best::high},
        {"ttc", "time to collision within bound (weighted)", 3, report_best::high},
        {"speed", "speed limit compliance (weighted)", 3, report_best::high},
        {"comfort", "ego is comfortable (weighted)", 3, report_best::high},
        {"plan ms", "planner time per step", 2, report_best::low}};
    auto row_of = [&](const std::string& md, const std::string& m, const tally& t) {
        hype_tools::report_row r{m, "#worst-" + md + "-" + hype_tools::report_id(m), {}};
        r.reference = m == "log-replay" || m.find("oracle") != std::string::npos;  // the expert and the oracles: references
        r.values = {static_cast<double>(t.episodes()), static_cast<double>(t.failed)};
        if (t.reports.empty()) {
            r.values.resize(cols.size() - 1);
        } else {
            const hype::closed_loop_summary s = hype::summarize_closed_loop(t.reports);
            for (double v : {s.score, t.at_fault_share(), s.collisions, s.drivable_area, s.making_progress, s.driving_direction,
                             s.progress, s.ttc, s.speed_limit, s.comfort})
                r.values.push_back(v);
        }
        r.values.push_back(t.planner_ms_per_step());
        return r;
    };
    for (auto& [md, sites] : by_site) {
        page.heading(mode_title(md), "mode-" + md);
        std::vector<std::string> groups;
        for (auto& [site, m] : sites) groups.push_back(site);
        groups.push_back("all");
        for (const std::string& g : groups) {
            std::map<std::string, tally>& tab = g == "all" ? overall[md] : sites[g];
            hype_tools::report_table t;
            t.caption = mode_title(md) + ", " + g;
            t.columns = cols;
            for (const std::string& m : order)
                if (auto it = tab.find(m); it != tab.end()) t.rows.push_back(row_of(md, m, it->second));
            page.table(t, "table-" + md + "-" + hype_tools::report_id(g));
        }
        auto chart = [&](const std::string& title, bool score) {
            hype_tools::report_bars b;
            b.title = mode_title(md) + ": " + title;
            b.groups = groups;
            b.series = order;
            b.lo = 0.0;
            b.hi = score ? 1.0 : 0.0;  // the score on its whole range; the at-fault share from 0 to its largest value
            for (const std::string& m : order) {
                std::vector<double> v;
                for (const std::string& g : groups) {
                    const std::map<std::string, tally>& tab = g == "all" ? overall[md] : sites[g];
                    auto it = tab.find(m);
                    if (it == tab.end() || it->second.reports.empty())
                        v.push_back(std::numeric_limits<double>::quiet_NaN());
                    else
                        v.push_back(score ? hype::summarize_closed_loop(it->second.reports).score : it->second.at_fault_share());
                }
                b.values.push_back(std::move(v));
            }
            page.bars(b);
        };
        chart("score by site", true);
        chart("at-fault share by site", false);
    }

    // The worst episodes, simulated again with their plans recorded for the pictures.
    cfg.record_plans = true;
    hype::sim::simulator sim(cfg);
    page.heading("Worst episodes of each method", "worst");
    page.paragraph("Per mode and method, its three worst episodes: failed ones first, then the lowest score. Each picture is the "
                   "episode at its first collision (else its middle step); it links to the animation of the whole episode, "
                   "which plays in the browser.");
    for (auto& [md, per_method] : ranks) {
        const hype::sim::traffic_mode mode = md == "r" ? hype::sim::traffic_mode::reactive : hype::sim::traffic_mode::non_reactive;
        for (auto& mp : methods) {
            auto it = per_method.find(mp->name());
            if (it == per_method.end()) continue;
            std::vector<episode_rank>& list = it->second;
            const std::size_t keep = std::min<std::size_t>(3, list.size());
            std::partial_sort(list.begin(), list.begin() + static_cast<std::ptrdiff_t>(keep), list.end(),
                              [](const episode_rank& a, const episode_rank& b) { return a.worse_than(b); });
            page.heading(mode_title(md) + ": " + mp->name(), "worst-" + md + "-" + hype_tools::report_id(mp->name()));
            std::vector<hype_tools::report_figure> figs;
            for (std::size_t k = 0; k < keep; ++k) {
                const auto& jb = jobs[list[k].job];
                const hype::scene& sc = scenes[jb.file];
                const hype::sim::episode_result r = sim.run(sc, jb.ep, *mp, mode);
                const std::string name = fmt::format("{}_ego{}_{}_{}", sc.id, r.ego_id, md, hype_tools::report_id(mp->name()));
                std::string caption = fmt::format("{} ego {} ({}): ", sc.id, r.ego_id, files[jb.file].filename().string());
                caption += r.failed ? "failed: " + r.error : fmt::format("score {:.3f}", r.report.score);
                hype::sim::animation_options ao;
                ao.scene = sc.id;
                try {
                    const int n = static_cast<int>(r.history.ego.size());
                    int step = std::max(0, (n - 1) / 2);
                    if (r.failed) step = std::max(0, n - 1);
                    if (!r.report.collisions.collisions.empty())
                        step = std::min(n - 1, static_cast<int>(r.report.collisions.collisions.front().step));
                    for (const auto& [file, still] : {std::pair{name + ".svg", false}, std::pair{name + "_still.svg", true}}) {
                        std::ofstream f(dir / "episodes" / file);
                        if (still)
                            hype::sim::write_episode_still(f, sc.map, r, step, ao);
                        else
                            hype::sim::write_episode_animation(f, sc.map, r, ao);
                        if (!f) throw hype::invalid_argument("cannot write " + (dir / "episodes" / file).string());
                    }
                    figs.push_back({caption + fmt::format(" (step {})", step), "episodes/" + name + "_still.svg", "episodes/" + name + ".svg"});
                } catch (const hype::invalid_argument& e) {
                    figs.push_back({caption + " (no picture: " + e.what() + ")", {}, {}});
                }
            }
            page.figures(figs);
        }
    }
    page.write(dir);
}

}  // namespace

int main(int argc, char** argv) try {
    const auto started = std::chrono::steady_clock::now();
    const options o = parse(argc, argv);
    hype::planner_config cfg;
    std::vector<std::unique_ptr<hype::planning_method>> methods;
    for (const std::string& m : o.methods) methods.push_back(make_method(m, cfg));

    const std::vector<std::filesystem::path> files = hype_tools::files_of(o.inputs, "hype_simulate");
    hype_tools::csv_writer csv;
    hype_tools::jsonl_writer jsonl;
    if (!o.csv.empty())
        csv = hype_tools::csv_writer(o.csv, "file,site,scene,ego,start_step,steps,method,mode,failed,score,at_fault_collision,"
                                            "no_ego_at_fault_collisions,drivable_area_compliance,ego_is_making_progress,"
                                            "driving_direction_compliance,ego_progress_along_expert_route,"
                                            "time_to_collision_within_bound,speed_limit_compliance,ego_is_comfortable,"
                                            "planner_ms_per_step,simulator_ms_per_step,error");
    if (!o.jsonl.empty()) jsonl = hype_tools::jsonl_writer(o.jsonl);

    const double dt = hype::planner_time_step;
    hype::closed_loop_run_options run;
    run.history_s = o.history_s;
    run.min_episode_s = o.min_episode_s;
    run.max_episode_s = o.max_episode_s;
    run.step_deadline_s = o.step_deadline_s;
    run.record_plans = !o.animate.empty() || !o.still.empty();  // the plans only for the pictures
    const hype::sim::simulation_config sc_cfg = hype::closed_loop_setup(run, dt);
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
            fmt::print(stderr, "hype_simulate: skipping {}: time step {:g} s, the simulation runs at 0.1 s\n", files[f].string(), scenes[f].dt);
            ++skipped;
            continue;
        }
        for (const hype::sim::episode& ep : hype::sim::find_episodes(scenes[f], sc_cfg.rule)) {
            if (o.shard.mine(index++)) jobs.push_back({f, ep});
        }
    }
    if (o.max_episodes > 0 && jobs.size() > o.max_episodes) jobs.resize(o.max_episodes);
    const bool pictures = !o.animate.empty() || !o.still.empty();
    bool pictured = false;
    if (pictures && static_cast<std::size_t>(o.animate_episode) >= jobs.size()) {
        fmt::print(stderr, "hype_simulate: --animate-episode {}: only {} episode(s) to run\n", o.animate_episode, jobs.size());
        return 2;
    }

    // How many episodes of which length (whole seconds).
    std::map<int, std::size_t> lengths;
    for (const job& j : jobs) ++lengths[j.ep.steps / 10];
    std::printf("hype_simulate: %zu files, %zu episodes (shard %zu/%zu; %.1f s of history, %.1f to %.1f s of episode), "
                "%s traffic\n  episodes by length:",
                files.size() - skipped, jobs.size(), o.shard.index, o.shard.count, o.history_s, o.min_episode_s, o.max_episode_s,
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
    std::map<std::string, std::map<std::string, std::vector<episode_rank>>> ranks;  // --report: mode -> method -> episodes
    hype_tools::progress_bar bar(jobs.size(), !o.quiet);
    for (std::size_t j = 0; j < jobs.size(); ++j) {
        const job& jb = jobs[j];
        const hype::scene& sc = scenes[jb.file];
        const std::string site = hype_tools::site_of(files[jb.file]);
        bar.update(j, sc.id + " ego " + std::to_string(sc.agents[jb.ep.ego].id));
        for (auto& m : methods)
          for (const hype::sim::traffic_mode mode : modes) {
            const hype::sim::episode_result r = sim.run(sc, jb.ep, *m, mode);
            if (pictures && !pictured && j == static_cast<std::size_t>(o.animate_episode) && m == methods.front()) {
                write_pictures(o, sc, r);  // the first mode of the first method
                pictured = true;
            }
            const std::string md = hype::sim::to_string(mode);
            for (tally* t : {&by_site[md][site][r.method], &overall[md][r.method]}) t->add(r);
            failed_total += r.failed ? 1 : 0;
            if (!o.report.empty()) ranks[md][r.method].push_back({r.failed, hype::episode_score(r), j});
            const auto& rep = r.report;
            const double steps = static_cast<double>(std::max<std::size_t>(1, hype::simulated_steps(r)));
            using hype_tools::cell;
            const double score = hype::episode_score(r);
            const bool at_fault = hype::episode_at_fault(r);
            csv.row(files[jb.file].filename().string(), site, sc.id, r.ego_id, jb.ep.start_step, jb.ep.steps, r.method,
                    std::string(hype::sim::to_string(r.mode)), r.failed, cell("{:.6f}", score), at_fault, cell("{:.6f}", rep.collisions.score),
                    cell("{:.6f}", rep.drivable_area.score), cell("{:.6f}", rep.making_progress), cell("{:.6f}", rep.driving_direction.score),
                    cell("{:.6f}", rep.progress.ratio), cell("{:.6f}", rep.ttc.score), cell("{:.6f}", rep.speed_limit.score),
                    cell("{:.6f}", rep.comfort.score), cell("{:.4f}", 1e3 * r.planner_s / steps), cell("{:.4f}", 1e3 * r.simulator_s / steps),
                    hype_tools::quoted{r.error});
            if (jsonl) {
                auto six = [](double x) { return hype_tools::significant_digits(x, 6); };  // as an ostream prints a double
                nlohmann::ordered_json j;
                j["file"] = files[jb.file].filename().string();
                j["site"] = site;
                j["ego"] = r.ego_id;
                j["start_step"] = jb.ep.start_step;
                j["steps"] = jb.ep.steps;
                j["method"] = r.method;
                j["mode"] = hype::sim::to_string(r.mode);
                j["failed"] = r.failed;
                j["score"] = six(score);
                j["at_fault_collision"] = at_fault;
                j["no_ego_at_fault_collisions"] = six(rep.collisions.score);
                j["drivable_area_compliance"] = six(rep.drivable_area.score);
                j["ego_is_making_progress"] = six(rep.making_progress);
                j["driving_direction_compliance"] = six(rep.driving_direction.score);
                j["ego_progress_along_expert_route"] = six(rep.progress.ratio);
                j["time_to_collision_within_bound"] = six(rep.ttc.score);
                j["speed_limit_compliance"] = six(rep.speed_limit.score);
                j["ego_is_comfortable"] = six(rep.comfort.score);
                j["error"] = r.error;
                jsonl.line(j);
            }
        }
    }
    bar.finish();
    std::printf("\ncolumns: eps episodes, fail failed episodes, score the mean nuPlan-style score, atfault the share with an "
                "at-fault collision;\nmultipliers (means): coll, drive (drivable area), prog> (making progress), dir (driving "
                "direction); weighted (means): progr\n(progress along the expert route), ttc, speed (speed limit), comf "
                "(comfort); plan ms / sim ms: per step, planner and the rest\n");
    for (const auto& [md, sites] : by_site) {
        const std::string prefix = mode_title(md) + ", ";
        for (const auto& [site, m] : sites) print_table(prefix + site, m, order);
        print_table(prefix + "overall", overall[md], order);
    }
    if (!o.report.empty()) {
        const auto report_start = std::chrono::steady_clock::now();
        write_simulation_report(o, hype_tools::shell_command_line(argc, argv), files.size() - skipped, scenes, files, jobs, methods, order,
                                by_site, overall, ranks, sc_cfg);
        hype_tools::print_report_written(o.report, started, report_start);
    }
    hype_tools::report_skipped("hype_simulate", skipped, files.size());
    if (failed_total > 0) fmt::print(stderr, "hype_simulate: {} episode(s) failed\n", failed_total);
    return skipped > 0 || failed_total > 0 ? 1 : 0;
} catch (const std::exception& e) {
    fmt::print(stderr, "hype_simulate: {}\n", e.what());
    return 1;
}
