// hype_evaluate: open-loop evaluation of HYPE and the baselines on recorded CommonRoad scenes, the way
// the paper evaluates on DeepUrban (collision rate, off-road share, progress ratio), with collisions
// classified the way nuPlan charges them (at fault or not, and whether the recording has them too), per
// site and overall, with the per-stage runtime of each method.
//
// Cases: in every file, every agent that has 1 s of history and 3 s of logged future at a planning
// time, at planning times `--stride` steps apart (1 s by default), is an ego; every other agent is
// traffic, replayed from the log. The route is the lanes the ego's logged trajectory drives through.
// The site of a case is its file name up to the first '-' (e.g. USA_US101 for USA_US101-3_3_T-1.xml).
//
//   hype_evaluate [DIR_OR_FILE ...] [options]      (default: the bundled scenarios)
//
// The options and what they do: hype_evaluate --help (built in parse() below; docs/evaluation.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <hype/eval/metrics.hpp>
#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/models/oracle_occupancy.hpp>
#include <hype/experiments/config_fields.hpp>
#include <hype/experiments/methods.hpp>
#include <hype/experiments/open_loop_run.hpp>
#include <hype/sim/pdm_closed.hpp>
#include <hype/sim/scored_hybrid.hpp>
#include <hype/viz/raster_canvas.hpp>
#include <hype/viz/svg.hpp>

#include "cli.hpp"
#include "inputs.hpp"
#include "progress.hpp"
#include "report.hpp"
#include "text.hpp"

namespace {

struct options {
    std::vector<std::filesystem::path> inputs;
    int stride = 10;
    hype_tools::shard_option shard;
    std::size_t max_cases = 0;
    std::size_t max_cases_per_file = 0;  ///< 0: every case of a file
    std::string csv, jsonl, summary_csv, summary_jsonl;
    bool ablations = false, oracle_ablations = false, baselines = true, quiet = false, paper = false;
    std::filesystem::path learned;  ///< folder of trained weights (--learned), empty: none
    std::string gallery, gallery_method = "hype";
    std::size_t gallery_max = 50;
    bool gallery_all = false;
    std::vector<std::string> sets;  // --set KEY=VALUE, applied in order to the planner configuration
    std::vector<std::string> methods;  ///< --methods: the names kept (empty: all)
    std::uint64_t seed = 0;
    unsigned threads = 1;
    bool strict = false;  ///< stop at the first file that cannot be read
    std::string report;   ///< --report DIR: DIR/index.html
};

hype_tools::command_line& command() {
    static hype_tools::command_line cl(
        "hype_evaluate",
        "hype_evaluate: open-loop evaluation of HYPE and the baselines on CommonRoad files (docs/evaluation.md)",
        "A file that cannot be read is reported and skipped, and the exit code is then 1 (--strict: stop at it);\n"
        "so it is when a method fails to plan a case (counted in the tables).");
    return cl;
}

// A bad command line: one line naming the problem, then the usage; exit code 2.
[[noreturn]] void usage(const std::string& msg) { command().fail(msg); }

// A folder of trained weights (not a folder of scenes): the value of --learned DIR.
bool weights_folder(const std::string& d) {
    std::error_code ec;
    return std::filesystem::is_directory(d, ec) && (std::filesystem::exists(std::filesystem::path(d) / hype::network_files::proposal_file, ec) ||
                                                    std::filesystem::exists(std::filesystem::path(d) / hype::network_files::unet_file, ec));
}

options parse(int argc, char** argv) {
    options o;
    hype_tools::command_line& cl = command();
    CLI::App& app = cl.app();
    cl.add_inputs(o.inputs, "folders of CommonRoad files, or files (default: the bundled scenes)");
    cl.add_whole("--stride", o.stride, 1, 1000, "steps between planning times (default 10)");
    cl.add_shard(o.shard, "cases");
    cl.add_max_cases(o.max_cases, "cases");
    cl.add_whole("--max-cases-per-file", o.max_cases_per_file, 1, 100'000'000,
                 "at most N cases of each file, spread evenly over its egos and steps (default: all)");
    app.add_option("--csv", o.csv, "one line per case and method")->type_name("FILE");
    app.add_option("--jsonl", o.jsonl, "one JSON object per case and method")->type_name("FILE");
    app.add_option("--summary-csv", o.summary_csv, "the tables: one line per group (site, then \"all\") and method")->type_name("FILE");
    app.add_option("--summary-jsonl", o.summary_jsonl, "the same as JSON objects")->type_name("FILE");
    app.add_flag("--ablations", o.ablations, "also the HYPE variants (the paper preset, each option on and off, K, unconditioned)");
    app.add_flag("--oracle-ablations", o.oracle_ablations, "the same variants with the oracle occupancy");
    std::string learned;
    app.add_option("--learned", learned,
                   "also HYPE with the trained networks of DIR (default models/ngsim-realtime) and its ablations")
        ->type_name("[DIR]");
    bool no_baselines = false;
    app.add_flag("--no-baselines", no_baselines, "HYPE only (and its oracle)");
    cl.add_methods(o.methods, "only the methods named (of those the other options add; an unknown name is an error)");
    app.add_flag("--paper", o.paper, "HYPE with the paper's settings (planner_config::paper()) instead of the default");
    app.add_option("--gallery", o.gallery,
                   "pictures (SVG and PNG) of the cases where the gallery method has a charged collision and the unrefined best "
                   "proposal (proposal-only) has none")
        ->type_name("DIR");
    app.add_option("--gallery-method", o.gallery_method, "the method pictured (default hype)")->type_name("M");
    cl.add_whole("--gallery-max", o.gallery_max, 0, 100'000, "at most N pictures (default 50)");
    app.add_flag("--gallery-all", o.gallery_all, "picture every charged collision of the gallery method");
    app.add_option("--report", o.report,
                   "a page DIR/index.html: the run, the tables per site with the best values marked, bar charts, and the "
                   "worst cases of each method with their pictures (DIR/cases)")
        ->type_name("DIR");
    app.add_option("--set", o.sets,
                   "change a field of the planner configuration (HYPE's methods and tree search; after --paper), e.g. --set "
                   "vehicle.max_jerk=20 --set brake_offsets=-2,-4,-6 (keys: see --set x=1)")
        ->allow_extra_args(false)
        ->type_name("KEY=VALUE");
    cl.add_whole("--seed", o.seed, 0, ~0ull, "seed of the searches (default 0)");
    cl.add_whole("--threads", o.threads, 1, 256, "parallel searches inside HYPE (results are identical)");
    cl.add_strict_quiet(o.strict, o.quiet);
    hype_tools::joined_arguments args(argc, argv, "--learned", weights_folder, "shipped");
    cl.parse(args.argc(), args.argv());
    o.baselines = !no_baselines;
    if (!learned.empty())
        o.learned = learned == "shipped" ? std::filesystem::path(HYPE_MODELS_DIR) / hype::network_files::shipped_folder
                                         : std::filesystem::path(learned);
    if (o.inputs.empty()) o.inputs.emplace_back(std::filesystem::path(HYPE_DATA_DIR) / "commonroad");
    return o;
}

// --set KEY=VALUE: a field of the planner configuration by its dotted key (hype::set_config_field: the
// table the Python module's configuration classes are built from).
void apply_set(hype::planner_config& cfg, const std::string& kv) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) usage("--set takes KEY=VALUE, not " + kv);
    try {
        hype::set_config_field(cfg, std::string_view(kv).substr(0, eq), std::string_view(kv).substr(eq + 1));
    } catch (const hype::invalid_argument& e) {
        usage(std::string("--set: ") + e.what());
    }
}

// One picture of a case: lanes, the predicted occupancy of the plan's candidate at the first charged
// collision step, every agent's logged box at that step (the one hit outlined in red), the ego's planned
// and logged boxes there, the proposals (purple, dashed where unrefined), the refined candidates (thin
// orange), the plan (red) and the logged ego future (black). `plan` is the method's plan (ego frame);
// `res` what a planner saw and chose (null for the methods without candidates).
template <class Canvas>
void draw_case(Canvas& canvas, const hype::planning_case& pc, const std::vector<hype::ego_state>& plan, const hype::plan_result* res,
               const hype::occupancy_volume* occ, const hype::open_loop_metrics& m, const std::string& title) {
    namespace viz = hype::viz;
    const hype::scene& sc = *pc.source;
    const int t = m.first_at_fault_step > 0 ? m.first_at_fault_step : std::max(1, m.first_collision_step);
    viz::draw_lanes(canvas, sc.map, pc.ego_frame);
    if (occ && static_cast<std::size_t>(t) <= occ->steps()) viz::draw_occupancy_step(canvas, occ->view(), static_cast<std::size_t>(t));
    std::int64_t hit = -1;
    for (const auto& e : m.collisions)
        if (e.step == t && e.charged()) hit = e.agent;
    for (std::size_t i = 0; i < sc.agents.size(); ++i) {
        if (i == pc.ego) continue;
        const hype::agent& a = sc.agents[i];
        if (const hype::agent_state* s = a.state_at(pc.step); s)
            canvas.box(pc.ego_frame.to_local(s->pose()), a.length, a.width, {"#c9d6f2", "#7f93c0", 0.8, 0.6, ""});
        if (const hype::agent_state* s = a.state_at(pc.step + t); s)
            canvas.box(pc.ego_frame.to_local(s->pose()), a.length, a.width,
                       {"none", a.id == hit ? "#d62728" : "#1f3f88", a.id == hit ? 2.5 : 1.2, 1.0, ""});
    }
    const hype::agent& ego = pc.ego_agent();
    canvas.box({0.0, 0.0, 0.0}, ego.length, ego.width, {"#f2c230", "#8a6a00", 1.5, 1.0, ""});
    // (Drawn by position only: the speeds do not matter.)
    const std::vector<hype::ego_state> logged = hype::logged_future_trajectory(pc, {pc.future.size(), 0.1, false}).states;
    const std::vector<hype::plan_candidate> none;
    const std::vector<hype::plan_candidate>& candidates = res ? res->candidates : none;
    for (const hype::plan_candidate& c : candidates) {
        viz::draw_trajectory(canvas, c.prop.traj.states, "#9467bd", 1.5);
        viz::draw_trajectory(canvas, c.refined.states, "#ff7f0e", 1.0);
    }
    viz::draw_trajectory(canvas, logged, "#000000", 1.5);
    viz::draw_trajectory(canvas, plan, "#d62728", 3.0);
    const auto& ps = plan[std::min<std::size_t>(static_cast<std::size_t>(t), plan.size() - 1)];
    canvas.box(ps.pose(), ego.length, ego.width, {"none", "#d62728", 2.0, 1.0, "4,3"});
    const auto& ls = logged[std::min<std::size_t>(static_cast<std::size_t>(t), logged.size() - 1)];
    canvas.box(ls.pose(), ego.length, ego.width, {"none", "#000000", 1.5, 1.0, "4,3"});
    const hype::aabb& v = canvas.view();
    double y = v.max.y() - 2.0;
    canvas.text({v.min.x() + 1.0, y}, title, 13.0);
    for (std::size_t k = 0; k < candidates.size(); ++k) {
        y -= 2.0;
        const auto& cand = candidates[k];
        canvas.text({v.min.x() + 1.0, y},
                    fmt::format("{}{} {}: score {:.2f}, nominal cost {:.3f}, refined cost {:.3f}", k == res->best ? "* " : "  ", k,
                                cand.prop.label, cand.prop.score, cand.refined.nominal_cost, cand.refined.cost),
                    11.0);
    }
    y -= 2.0;
    canvas.text({v.min.x() + 1.0, y}, "collision step " + std::to_string(t) + " (" + std::to_string(0.1 * t).substr(0, 3) +
                                          " s): " + collision_classes(m), 11.0);
}

// The view of a picture: the part of the grid the plan, the log and the hit agent span, with a margin.
hype::aabb picture_view(const hype::planning_case& pc, const std::vector<hype::ego_state>& plan, const hype::plan_result* res,
                        const hype::grid_spec& g) {
    hype::aabb b;
    b.extend({-15.0, -15.0});
    b.extend({15.0, 15.0});
    if (res)
        for (const auto& c : res->candidates)
            for (const auto& s : c.prop.traj.states) b.extend({s.x, s.y});
    else
        for (const auto& s : plan) b.extend({s.x, s.y});
    for (const auto& s : pc.future) b.extend(pc.ego_frame.to_local(hype::vec2{s.x, s.y}));
    b.min = (b.min - hype::vec2{10.0, 10.0}).cwiseMax(hype::vec2{g.x_min, g.y_min});
    b.max = (b.max + hype::vec2{10.0, 10.0}).cwiseMin(hype::vec2{g.x_max(), g.y_max()});
    return b;
}

// How bad a case went for a method, for the report's worst cases: a charged collision first (the
// earlier the worse), then any collision, then the least progress.
struct case_badness {
    int severity = 0;  // 2 charged collision, 1 collision, 0 none
    int step = 0;      // the collision's step (earlier is worse)
    double progress = 1.0;
    std::size_t case_index = 0;
    [[nodiscard]] bool worse_than(const case_badness& o) const {
        if (severity != o.severity) return severity > o.severity;
        if (step != o.step) return step < o.step;
        if (progress != o.progress) return progress < o.progress;
        return case_index < o.case_index;
    }
};

case_badness badness_of(const hype::open_loop_metrics& m, std::size_t ci) {
    case_badness b;
    b.severity = m.at_fault_collision ? 2 : (m.collision ? 1 : 0);
    b.step = m.at_fault_collision ? m.first_at_fault_step : (m.collision ? m.first_collision_step : 0);
    b.progress = m.progress;
    b.case_index = ci;
    return b;
}

// What the report needs of a run.
struct evaluation_run {
    const options& opt;
    const std::string& command;
    const std::vector<std::filesystem::path>& files;
    std::size_t bad_files;
    const std::vector<hype::scene>& scenes;
    const std::vector<std::string>& sites;
    const std::vector<hype::open_loop_case_ref>& cases;
    std::vector<std::unique_ptr<hype::planning_method>>& methods;
    const std::vector<std::string>& groups;
    const std::vector<std::string>& order;
    std::map<std::string, std::map<std::string, hype::open_loop_totals>>& results;
    const std::map<std::string, std::vector<case_badness>>& worst;  // method -> its cases, worst first
    const hype::grid_spec& grid;
};

// --report DIR: DIR/index.html with the tables, the charts and the worst cases' pictures (DIR/cases/).
void write_evaluation_report(const evaluation_run& run) {
    namespace fs = std::filesystem;
    using hype_tools::report_best;
    const fs::path dir = run.opt.report;
    std::error_code ec;
    fs::create_directories(dir / "cases", ec);
    if (ec) throw hype::invalid_argument("cannot create " + (dir / "cases").string() + ": " + ec.message());
    hype_tools::html_report page("hype_evaluate: open-loop evaluation");
    page.run_info({{"command", run.command},
                   {"commit", HYPE_GIT_COMMIT},
                   {"date", hype_tools::utc_now_iso8601()},
                   {"files", fmt::format("{} read, {} unreadable", run.files.size() - run.bad_files, run.bad_files)},
                   {"cases", fmt::format("{} (stride {} steps, 1 s of history, 3 s horizon)", run.cases.size(), run.opt.stride)}});
    page.paragraph("collision: any overlap with a logged box; at-fault: nuPlan's at-fault classes, less the collisions the recording "
                   "has too (recorded). Best values are marked in each column among the methods that plan without the log; the "
                   "references in italics (log-replay and the oracles, which read the logged future) take no part. A method's name "
                   "links to its worst cases.");
    const std::vector<hype_tools::report_column> cols{
        {"cases", "cases planned", 0, report_best::none},
        {"collision", "share of cases with any collision", 4, report_best::low},
        {"at-fault", "share of cases with a charged (at-fault) collision", 4, report_best::low},
        {"recorded", "share of cases with a collision the recording has too", 4, report_best::none},
        {"off-road", "mean share of the plan off the lanes", 4, report_best::low},
        {"progress", "mean progress against the log", 4, report_best::high},
        {"ADE m", "average displacement from the log", 2, report_best::low},
        {"FDE m", "final displacement from the log", 2, report_best::low},
        {"total ms", "planning time per case", 2, report_best::low},
        {"failed", "cases the method could not plan", 0, report_best::low}};
    for (const std::string& g : run.groups) {
        auto& tab = run.results[g];
        const std::size_t n_cases = tab.count("log-replay") ? tab["log-replay"].metrics.cases : 0;
        page.heading(fmt::format("{} ({} cases)", g, n_cases), "group-" + hype_tools::report_id(g));
        hype_tools::report_table t;
        t.columns = cols;
        for (const std::string& name : run.order) {
            auto it = tab.find(name);
            if (it == tab.end()) continue;
            const hype::open_loop_totals& x = it->second;
            const hype::metric_summary& ms = x.metrics;
            t.rows.push_back({name, run.worst.count(name) ? "#worst-" + hype_tools::report_id(name) : std::string(),
                              {static_cast<double>(ms.cases), ms.collision_rate(), ms.at_fault_rate(), ms.recorded_rate(), ms.mean_off_road(),
                               ms.mean_progress(), ms.mean_ade(), ms.mean_fde(), x.mean_total_ms(), static_cast<double>(x.failures)}});
            // References, not contenders: the logged future (no error by construction) and the oracles (they
            // read the log's future boxes).
            t.rows.back().reference = name == "log-replay" || name.find("oracle") != std::string::npos;
        }
        page.table(t);
    }
    // The charts: the first methods of the run (the paper's comparison and its variants come first).
    std::vector<std::string> charted;
    for (const std::string& name : run.order)
        if (name != "log-replay" && charted.size() < 10) charted.push_back(name);
    auto chart = [&](const std::string& title, auto value) {
        hype_tools::report_bars b;
        b.title = title;
        b.groups = run.groups;
        b.series = charted;
        b.digits = 3;
        for (const std::string& name : charted) {
            std::vector<double> v;
            for (const std::string& g : run.groups) {
                auto it = run.results[g].find(name);
                v.push_back(it == run.results[g].end() || it->second.metrics.cases == 0 ? std::numeric_limits<double>::quiet_NaN()
                                                                                        : value(it->second));
            }
            b.values.push_back(std::move(v));
        }
        page.bars(b);
    };
    page.heading("Charts", "charts");
    if (charted.size() < run.order.size() - 1) page.paragraph(fmt::format("The first {} methods of the run.", charted.size()));
    chart("At-fault collision rate by site", [](const hype::open_loop_totals& t) { return t.metrics.at_fault_rate(); });
    chart("Progress against the log by site", [](const hype::open_loop_totals& t) { return t.metrics.mean_progress(); });

    // The worst cases of each method, planned again (a case's plan depends on the case and the seed
    // alone) and pictured as the gallery pictures them.
    page.heading("Worst cases of each method", "worst");
    page.paragraph("Per method, its worst cases: charged collisions first (the earliest first), then any collision, then the "
                   "least progress. Red: the plan; black: the logged future; purple and orange: proposals and refined "
                   "candidates; boxes at the collision step.");
    for (auto& mp : run.methods) {
        hype::planning_method& m = *mp;
        auto it = run.worst.find(m.name());
        if (it == run.worst.end()) continue;
        page.heading(m.name(), "worst-" + hype_tools::report_id(m.name()));
        std::vector<hype_tools::report_figure> figs;
        for (std::size_t k = 0; k < std::min<std::size_t>(3, it->second.size()); ++k) {
            const hype::open_loop_case_ref& cr = run.cases[it->second[k].case_index];
            const hype::scene& sc = run.scenes[cr.scene];
            const hype::planning_case pc = hype::make_case(sc, cr.ego, cr.step);
            m.reset(sc, cr.ego);
            const hype::method_output out = m.plan(pc, hype::logged_route(pc));
            const hype::open_loop_metrics met = hype::evaluate_open_loop(pc, hype::world_poses(out.plan, pc.ego_frame));
            const hype::plan_result* res = m.last_result();
            const hype::occupancy_volume* occ = res ? m.last_occupancy(res->best) : nullptr;
            const std::string name = fmt::format("{}_ego{}_step{}_{}", sc.id, sc.agents[cr.ego].id, cr.step, m.name());
            const hype::aabb view = picture_view(pc, out.plan.states, res, run.grid);
            hype::viz::svg_canvas svg(view, 8.0);
            draw_case(svg, pc, out.plan.states, res, occ, met, name + " (" + run.sites[cr.scene] + ")");
            svg.save(dir / "cases" / (name + ".svg"));
            const std::string classes = hype::collision_classes(met);
            figs.push_back({fmt::format("{} ego {} step {}: {}, progress {:.2f}", sc.id, sc.agents[cr.ego].id, cr.step,
                                        met.at_fault_collision ? "at fault (" + classes + ")" : (met.collision ? "collision (" + classes + ")" : "no collision"),
                                        met.progress),
                            "cases/" + name + ".svg", {}});
        }
        page.figures(figs);
    }
    page.write(dir);
}

}  // namespace

int main(int argc, char** argv) {
    const auto started = std::chrono::steady_clock::now();
    const options opt = parse(argc, argv);
    const auto files = hype_tools::files_of(opt.inputs, "hype_evaluate");

    // The methods.
    hype::planner_config cfg = hype::planner_config::preset(opt.paper ? "paper" : "hype");
    for (const std::string& kv : opt.sets) apply_set(cfg, kv);
    cfg.seed = opt.seed;
    cfg.threads = opt.threads;
    try {
        cfg.validate();
    } catch (const hype::invalid_argument& e) {
        usage(std::string("--set: ") + e.what());
    }
    std::vector<std::unique_ptr<hype::planning_method>> methods;
    try {
        methods = hype::evaluation_methods(cfg, {opt.baselines, opt.ablations, opt.oracle_ablations, opt.learned});
    } catch (const std::exception& e) {
        if (opt.learned.empty()) throw;
        fmt::print(stderr, "hype_evaluate: --learned {}: {}\n", opt.learned.string(), e.what());
        return 2;
    }
    try {
        hype::keep_methods(methods, opt.methods);
    } catch (const hype::invalid_argument& e) {
        usage(std::string("--methods: ") + e.what());
    }
    hype::planning_method* pictured = nullptr;
    hype::planning_method* proposal_only = nullptr;
    for (auto& m : methods) {
        if (m->name() == opt.gallery_method) pictured = m.get();
        if (m->name() == "proposal-only") proposal_only = m.get();
    }
    if (!opt.gallery.empty()) {
        if (!pictured || !pictured->last_result()) usage("--gallery-method " + opt.gallery_method + " is not a planner method of this run");
        std::error_code ec;
        std::filesystem::create_directories(opt.gallery, ec);
        if (ec) usage("cannot create " + opt.gallery + ": " + ec.message());
    }

    // Read the scenes (a bad file is reported and skipped) and enumerate the cases deterministically,
    // so that shards partition them.
    std::vector<hype::scene> scenes;
    std::vector<std::string> sites;
    std::vector<hype::open_loop_case_ref> cases;
    std::size_t index = 0, bad_files = 0;
    for (const auto& file : files) {
        try {
            scenes.push_back(hype_tools::read_scene("hype_evaluate", file));
        } catch (const std::exception& e) {
            ++bad_files;
            if (hype_tools::stop_at_unreadable("hype_evaluate", file, e, opt.strict)) return 1;
            continue;
        }
        sites.push_back(hype_tools::site_of(file));
        const hype::scene& sc = scenes.back();
        const std::size_t f = scenes.size() - 1;
        // The file's cases (hype::open_loop_cases: every vehicle that can be an ego at every stride-th
        // step with 1 s of history and 3 s of future, at most max_cases_per_file of them spread evenly).
        for (const hype::open_loop_case_ref& c : hype::open_loop_cases(sc, f, opt.stride, opt.max_cases_per_file))
            if (opt.shard.mine(index++)) cases.push_back(c);
    }
    if (opt.max_cases && cases.size() > opt.max_cases) cases.resize(opt.max_cases);

    hype_tools::csv_writer csv;
    hype_tools::jsonl_writer jsonl;
    try {
        if (!opt.csv.empty())
            csv = hype_tools::csv_writer(opt.csv, "scene,site,ego,step,method,collision,at_fault_collision,recorded_collision,"
                                                  "first_collision_step,first_at_fault_step,collision_classes,off_road,progress,"
                                                  "planned_progress_m,logged_progress_m,ade_m,fde_m,cost,proposal_s,rasterization_s,"
                                                  "occupancy_s,mcts_s,total_s");
        if (!opt.jsonl.empty()) jsonl = hype_tools::jsonl_writer(opt.jsonl);
    } catch (const hype::invalid_argument& e) {
        usage(e.what());
    }

    // Totals per group (each site, and "all") and method.
    std::map<std::string, std::map<std::string, hype::open_loop_totals>> results;
    std::set<std::string> site_names(sites.begin(), sites.end());
    std::vector<std::string> groups(site_names.begin(), site_names.end());
    groups.push_back("all");
    std::vector<std::string> order{"log-replay"};
    for (const auto& m : methods) order.push_back(m->name());
    hype_tools::progress_bar bar(cases.size(), !opt.quiet);
    std::size_t skipped = 0, pictures = 0, failed_cases = 0;
    std::map<std::string, std::vector<case_badness>> worst;  // --report: per method, its cases
    for (std::size_t ci = 0; ci < cases.size(); ++ci) {
        const hype::open_loop_case_ref& cr = cases[ci];
        const hype::scene& sc = scenes[cr.scene];
        const std::string& site = sites[cr.scene];
        bar.update(ci, sc.id, 4);
        const hype::planning_case pc = hype::make_case(sc, cr.ego, cr.step);
        const std::vector<hype::open_loop_row> rows = hype::evaluate_case(sc, cr.ego, pc, methods);
        for (const hype::open_loop_row& row : rows) {
            for (const std::string& g : {site, std::string("all")}) results[g][row.method].add(row);
            if (!row.metrics) {
                if (row.method == "hype") ++skipped;
                ++failed_cases;
                if (!opt.quiet)
                    fmt::print(stderr, "{}{} ego {} step {}: {}: {}\n", bar.line_break(), sc.id, sc.agents[cr.ego].id, cr.step, row.method,
                               row.error);
                continue;
            }
            const hype::open_loop_metrics& m = *row.metrics;
            if (!opt.report.empty() && row.method != "log-replay") worst[row.method].push_back(badness_of(m, ci));
            const hype::stage_timings& tm = row.timings;
            const double cost = row.cost;
            const std::string classes = hype::collision_classes(m);
            using hype_tools::cell;
            csv.row(sc.id, site, sc.agents[cr.ego].id, cr.step, row.method, m.collision, m.at_fault_collision, m.recorded_collision,
                    m.first_collision_step, m.first_at_fault_step, classes, cell("{:.4f}", m.off_road), cell("{:.4f}", m.progress),
                    cell("{:.3f}", m.planned_progress), cell("{:.3f}", m.logged_progress), cell("{:.3f}", m.ade), cell("{:.3f}", m.fde),
                    cell("{:.5g}", cost), cell("{:.6f}", tm.proposal), cell("{:.6f}", tm.rasterization), cell("{:.6f}", tm.occupancy),
                    cell("{:.6f}", tm.mcts), cell("{:.6f}", tm.total));
            if (jsonl) {
                using hype_tools::fixed_digits;
                nlohmann::ordered_json j;
                j["scene"] = sc.id;
                j["site"] = site;
                j["ego"] = sc.agents[cr.ego].id;
                j["step"] = cr.step;
                j["method"] = row.method;
                j["collision"] = m.collision;
                j["at_fault_collision"] = m.at_fault_collision;
                j["recorded_collision"] = m.recorded_collision;
                j["collision_classes"] = classes;
                j["off_road"] = fixed_digits(m.off_road, 4);
                j["progress"] = fixed_digits(m.progress, 4);
                j["ade"] = fixed_digits(m.ade, 3);
                j["fde"] = fixed_digits(m.fde, 3);
                j["cost"] = std::isfinite(cost) ? nlohmann::ordered_json(fixed_digits(cost, 6)) : nlohmann::ordered_json();
                j["total_s"] = fixed_digits(tm.total, 6);
                jsonl.line(j);
            }
        }
        // The gallery: a charged collision of the pictured method where the unrefined best proposal has none
        // (or every charged collision with --gallery-all).
        if (!opt.gallery.empty() && pictures < opt.gallery_max) {
            const std::optional<hype::open_loop_metrics>* mp = nullptr;
            bool proposal_charged = false;
            for (std::size_t mi = 0; mi < methods.size(); ++mi) {
                const std::optional<hype::open_loop_metrics>& met = rows[mi + 1].metrics;  // rows[0]: the log
                if (methods[mi].get() == pictured) mp = &met;
                if (methods[mi].get() == proposal_only && met) proposal_charged = met->at_fault_collision;
            }
            if (mp && *mp && (*mp)->at_fault_collision && (opt.gallery_all || !proposal_charged)) {
                const hype::plan_result& res = *pictured->last_result();
                const hype::occupancy_volume* occ = pictured->last_occupancy(res.best);
                const std::string name = fmt::format("{}_ego{}_step{}_{}", sc.id, sc.agents[cr.ego].id, cr.step, pictured->name());
                const std::string title = name + " (" + site + ")";
                const hype::aabb view = picture_view(pc, res.plan.states, &res, cfg.layout.grid);
                try {
                    hype::viz::svg_canvas svg(view, 8.0);
                    draw_case(svg, pc, res.plan.states, &res, occ, **mp, title);
                    svg.save(std::filesystem::path(opt.gallery) / (name + ".svg"));
                    hype::viz::raster_canvas png(view, 8.0);
                    draw_case(png, pc, res.plan.states, &res, occ, **mp, title);
                    png.save(std::filesystem::path(opt.gallery) / (name + ".png"));
                    ++pictures;
                } catch (const hype::invalid_argument& e) {
                    fmt::print(stderr, "hype_evaluate: picture {}: {}\n", name, e.what());
                }
            }
        }
    }
    bar.finish();

    std::printf("Open-loop evaluation: %zu files (%zu unreadable), %zu cases (shard %zu/%zu, stride %d steps), 3 s horizon\n",
                files.size(), bad_files, cases.size(), opt.shard.index, opt.shard.count, opt.stride);
    std::printf("collision: any overlap with a logged box; at-fault: nuPlan's at-fault classes, less the collisions the\n"
                "recording has too (recorded); classes: front / lateral / rear / stopped ego / stopped track events\n");
    for (const std::string& g : groups) {
        const auto& tab = results[g];
        std::size_t n_cases = 0;
        if (auto it = tab.find("log-replay"); it != tab.end()) n_cases = it->second.metrics.cases;
        std::printf("\n== %s (%zu cases)\n", g.c_str(), n_cases);
        std::printf("%-22s %6s %9s %9s %9s %8s %8s %6s %6s %6s | %21s | %8s\n", "method", "cases", "collision", "at-fault",
                    "recorded", "off-road", "progress", "ADE m", "FDE m", "", "front/lat/rear/sE/sT", "total ms");
        for (const std::string& name : order) {
            auto it = tab.find(name);
            if (it == tab.end()) continue;
            const hype::open_loop_totals& t = it->second;
            const double n = t.metrics.cases ? static_cast<double>(t.metrics.cases) : 1.0;
            const auto& b = t.metrics.by_type;
            const std::string classes = fmt::format("{}/{}/{}/{}/{}", b[3], b[4], b[2], b[0], b[1]);
            std::printf("%-22s %6zu %9.4f %9.4f %9.4f %8.4f %8.4f %6.2f %6.2f %6s | %21s | %8.3f", name.c_str(), t.metrics.cases,
                        t.metrics.collision_rate(), t.metrics.at_fault_rate(), t.metrics.recorded_rate(), t.metrics.mean_off_road(),
                        t.metrics.mean_progress(), t.metrics.mean_ade(), t.metrics.mean_fde(), "", classes.c_str(), 1e3 * t.time.total / n);
            if (t.failures) std::printf("  (%zu failed)", t.failures);
            std::printf("\n");
        }
    }
    {
        const auto& tab = results["all"];
        std::printf("\nStage times, ms per case (all):\n%-22s %9s %8s %9s %8s %8s\n", "method", "proposal", "raster", "occupancy",
                    "mcts", "total");
        for (const std::string& name : order) {
            auto it = tab.find(name);
            if (it == tab.end() || name == "log-replay") continue;
            const hype::open_loop_totals& t = it->second;
            const double n = t.metrics.cases ? static_cast<double>(t.metrics.cases) : 1.0;
            std::printf("%-22s %9.3f %8.3f %9.3f %8.3f %8.3f\n", name.c_str(), 1e3 * t.time.proposal / n,
                        1e3 * t.time.rasterization / n, 1e3 * t.time.occupancy / n, 1e3 * t.time.mcts / n, 1e3 * t.time.total / n);
        }
    }
    if (skipped) std::printf("\n%zu case(s) could not be planned by hype (see the messages above)\n", skipped);
    if (!opt.gallery.empty()) std::printf("\n%zu picture(s) written to %s\n", pictures, opt.gallery.c_str());

    auto write_summary = [&](const std::string& path, bool as_json) {
        using hype_tools::cell;
        using hype_tools::fixed_digits;
        hype_tools::csv_writer csv_out;
        hype_tools::jsonl_writer json_out;
        try {
            if (as_json)
                json_out = hype_tools::jsonl_writer(path);
            else
                csv_out = hype_tools::csv_writer(path, "group,method,cases,collision_rate,at_fault_rate,recorded_rate,active_front,"
                                                       "active_lateral,active_rear,stopped_ego,stopped_track,off_road,progress,ade_m,"
                                                       "fde_m,total_ms,failures");
        } catch (const hype::invalid_argument& e) {
            usage(e.what());
        }
        for (const std::string& g : groups)
            for (const std::string& name : order) {
                auto it = results[g].find(name);
                if (it == results[g].end()) continue;
                const hype::open_loop_totals& t = it->second;
                const auto& b = t.metrics.by_type;
                const double n = t.metrics.cases ? static_cast<double>(t.metrics.cases) : 1.0;
                const hype::metric_summary& ms = t.metrics;
                if (as_json) {
                    nlohmann::ordered_json j;
                    j["group"] = g;
                    j["method"] = name;
                    j["cases"] = ms.cases;
                    j["collision_rate"] = fixed_digits(ms.collision_rate(), 5);
                    j["at_fault_rate"] = fixed_digits(ms.at_fault_rate(), 5);
                    j["recorded_rate"] = fixed_digits(ms.recorded_rate(), 5);
                    j["active_front"] = b[3];
                    j["active_lateral"] = b[4];
                    j["active_rear"] = b[2];
                    j["stopped_ego"] = b[0];
                    j["stopped_track"] = b[1];
                    j["off_road"] = fixed_digits(ms.mean_off_road(), 5);
                    j["progress"] = fixed_digits(ms.mean_progress(), 5);
                    j["ade_m"] = fixed_digits(ms.mean_ade(), 4);
                    j["fde_m"] = fixed_digits(ms.mean_fde(), 4);
                    j["total_ms"] = fixed_digits(1e3 * t.time.total / n, 4);
                    j["failures"] = t.failures;
                    json_out.line(j);
                } else {
                    csv_out.row(g, name, ms.cases, cell("{:.5f}", ms.collision_rate()), cell("{:.5f}", ms.at_fault_rate()),
                                cell("{:.5f}", ms.recorded_rate()), b[3], b[4], b[2], b[0], b[1], cell("{:.5f}", ms.mean_off_road()),
                                cell("{:.5f}", ms.mean_progress()), cell("{:.4f}", ms.mean_ade()), cell("{:.4f}", ms.mean_fde()),
                                cell("{:.4f}", 1e3 * t.time.total / n), t.failures);
                }
            }
    };
    if (!opt.summary_csv.empty()) write_summary(opt.summary_csv, false);
    if (!opt.summary_jsonl.empty()) write_summary(opt.summary_jsonl, true);
    if (!opt.report.empty()) {
        const auto report_start = std::chrono::steady_clock::now();
        for (auto& [name, list] : worst) {
            const std::size_t keep = std::min<std::size_t>(3, list.size());
            std::partial_sort(list.begin(), list.begin() + static_cast<std::ptrdiff_t>(keep), list.end(),
                              [](const case_badness& a, const case_badness& b) { return a.worse_than(b); });
            list.resize(keep);
        }
        try {
            write_evaluation_report({opt, hype_tools::shell_command_line(argc, argv), files, bad_files, scenes, sites, cases, methods,
                                     groups, order, results, worst, cfg.layout.grid});
        } catch (const std::exception& e) {
            fmt::print(stderr, "hype_evaluate: --report {}: {}\n", opt.report, e.what());
            return 1;
        }
        hype_tools::print_report_written(opt.report, started, report_start);
    }
    hype_tools::report_skipped("hype_evaluate", bad_files, files.size());
    if (failed_cases > 0) {
        // Which methods failed how often (the tables' "(n failed)"), so that a sweep's failure is never silent.
        std::string which;
        for (const std::string& name : order)
            if (auto it = results["all"].find(name); it != results["all"].end() && it->second.failures)
                which += (which.empty() ? "" : ", ") + name + " " + std::to_string(it->second.failures);
        fmt::print(stderr, "hype_evaluate: {} plan(s) failed ({})\n", failed_cases, which);
    }
    return bad_files > 0 || failed_cases > 0 ? 1 : 0;
}
