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
//     --stride N         steps between planning times (default 10)
//     --shard I/N        evaluate only cases with index % N == I (split a sweep over processes)
//     --max-cases N      stop after N cases of this shard
//     --max-cases-per-file N  at most N cases of each file, spread evenly over its egos and steps
//                        (long recordings give thousands; default: all)
//     --csv FILE         one line per case and method
//     --jsonl FILE       one JSON object per case and method
//     --summary-csv FILE the tables: one line per group (site, then "all") and method
//     --summary-jsonl FILE  the same as JSON objects
//     --ablations        also the HYPE variants (the paper preset, each planner option on and off,
//                        proposal counts, unconditioned occupancy)
//     --oracle-ablations the same variants with the oracle occupancy
//     --learned [DIR]    also HYPE with the trained networks of DIR (default models/ngsim-realtime) and
//                        its ablations (hype-learned, proposal-only-learned, hype-learned-M0, -M1, ...)
//     --no-baselines     HYPE only (and its oracle)
//     --methods M,M,...  only the methods named (of those the other options add; an unknown name is an error)
//     --paper            HYPE with the paper's settings (planner_config::paper()) instead of the default
//     --gallery DIR      pictures (SVG and PNG) of the cases where the gallery method has a charged
//                        collision and the unrefined best proposal (proposal-only) has none
//     --gallery-method M the method pictured (default hype)
//     --gallery-max N    at most N pictures (default 50)
//     --gallery-all      picture every charged collision of the gallery method
//     --set KEY=VALUE    change a field of the planner configuration (HYPE's methods and tree search; after --paper),
//                        e.g. --set vehicle.max_jerk=20 --set brake_offsets=-2,-4,-6 (keys: see --set x=1)
//     --seed S           seed of the searches (default 0)
//     --threads N        parallel searches inside HYPE (results are identical)
//     --quiet            no progress bar, no per-case messages
#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <unistd.h>
#include <vector>

#include <hype/eval/metrics.hpp>
#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/models/oracle_occupancy.hpp>
#include <hype/experiments/methods.hpp>
#include <hype/sim/pdm_closed.hpp>
#include <hype/sim/scored_hybrid.hpp>
#include <hype/viz/raster_canvas.hpp>
#include <hype/viz/svg.hpp>

#include "inputs.hpp"
#include "text.hpp"

using hype_tools::csv_field;
using hype_tools::json_escape;

namespace {

struct options {
    std::vector<std::filesystem::path> inputs;
    int stride = 10;
    std::size_t shard = 0, shards = 1;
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
};

constexpr const char* usage_line =
    "usage: hype_evaluate [DIR_OR_FILE ...] [--stride N] [--shard I/N] [--max-cases N] [--max-cases-per-file N] "
    "[--csv FILE] [--jsonl FILE] [--summary-csv FILE] [--summary-jsonl FILE] [--ablations] [--oracle-ablations] [--learned [DIR]] [--no-baselines] [--methods M,M,...] "
    "[--paper] [--gallery DIR] [--gallery-method M] [--gallery-max N] [--gallery-all] [--set KEY=VALUE] [--seed S] [--threads N] [--strict] [--quiet]\n";

// A bad command line: one line naming the problem, then the usage; exit code 2.
[[noreturn]] void usage(const char* msg) {
    std::fprintf(stderr, "hype_evaluate: %s\n%s", msg, usage_line);
    std::exit(2);
}

options parse(int argc, char** argv) {
    options o;
    auto need = [&](int& i) -> std::string {
        if (i + 1 >= argc) usage((std::string("missing value after ") + argv[i]).c_str());
        return argv[++i];
    };
    auto count = [&](int& i, unsigned long long max) {
        const std::string v = need(i);
        std::size_t used = 0;
        const unsigned long long n = std::stoull(v, &used);
        if (used != v.size() || v[0] == '-' || n > max) usage(("bad value " + v + " for " + argv[i - 1]).c_str());
        return n;
    };
    try {
        for (int i = 1; i < argc; ++i) {
            const std::string a = argv[i];
            if (a == "--stride") o.stride = static_cast<int>(count(i, 1000));
            else if (a == "--shard") {
                const std::string v = need(i);
                const auto slash = v.find('/');
                if (slash == std::string::npos) usage("--shard takes I/N");
                o.shard = std::stoul(v.substr(0, slash));
                o.shards = std::stoul(v.substr(slash + 1));
                if (o.shards == 0 || o.shard >= o.shards) usage("--shard I/N needs 0 <= I < N");
            } else if (a == "--max-cases") o.max_cases = count(i, 100'000'000);
            else if (a == "--max-cases-per-file") {
                o.max_cases_per_file = count(i, 100'000'000);
                if (o.max_cases_per_file == 0) usage("--max-cases-per-file must be at least 1");
            }
            else if (a == "--csv") o.csv = need(i);
            else if (a == "--jsonl") o.jsonl = need(i);
            else if (a == "--summary-csv") o.summary_csv = need(i);
            else if (a == "--summary-jsonl") o.summary_jsonl = need(i);
            else if (a == "--ablations") o.ablations = true;
            else if (a == "--oracle-ablations") o.oracle_ablations = true;
            else if (a == "--no-baselines") o.baselines = false;
            else if (a == "--methods") {
                o.methods = hype_tools::comma_items(need(i));
                if (o.methods.empty() || std::ranges::find(o.methods, "") != o.methods.end()) usage("--methods: an empty name");
                if (o.methods.size() > 256) usage("--methods: more than 256 names");
            }
            else if (a == "--learned") {
                o.learned = std::filesystem::path(HYPE_MODELS_DIR) / hype::network_files::shipped_folder;
                if (i + 1 < argc && argv[i + 1][0] != '-' && std::filesystem::is_directory(argv[i + 1])) {
                    // a folder of weights, unless it is a folder of scenes
                    const std::filesystem::path d = argv[i + 1];
                    if (std::filesystem::exists(d / hype::network_files::proposal_file) || std::filesystem::exists(d / hype::network_files::unet_file))
                        o.learned = argv[++i];
                }
            }
            else if (a == "--paper") o.paper = true;
            else if (a == "--gallery") o.gallery = need(i);
            else if (a == "--gallery-method") o.gallery_method = need(i);
            else if (a == "--gallery-max") o.gallery_max = count(i, 100'000);
            else if (a == "--gallery-all") o.gallery_all = true;
            else if (a == "--set") o.sets.push_back(need(i));
            else if (a == "--seed") o.seed = count(i, ~0ull);
            else if (a == "--threads") o.threads = static_cast<unsigned>(count(i, 256));
            else if (a == "--quiet") o.quiet = true;
            else if (a == "--strict") o.strict = true;
            else if (a == "--help" || a == "-h") {
                std::printf("hype_evaluate: open-loop evaluation of HYPE and the baselines on CommonRoad files (docs/evaluation.md)\n%s"
                            "A file that cannot be read is reported and skipped, and the exit code is then 1 (--strict: stop at it);\n"
                            "so it is when a method fails to plan a case (counted in the tables).\n",
                            usage_line);
                std::exit(0);
            }
            else if (!a.empty() && a[0] == '-') usage(("unknown option " + a).c_str());
            else o.inputs.emplace_back(a);
        }
    } catch (const std::exception&) {
        usage("a numeric option has a bad value");
    }
    if (o.stride < 1) usage("--stride must be >= 1");
    if (o.threads < 1) usage("--threads must be >= 1");
    if (o.inputs.empty()) o.inputs.emplace_back(std::filesystem::path(HYPE_DATA_DIR) / "commonroad");
    return o;
}

// The planner fields --set can change (the named options of docs/evaluation.md and the vehicle's limits).
void apply_set(hype::planner_config& cfg, const std::string& kv) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) usage(("--set takes KEY=VALUE, not " + kv).c_str());
    const std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
    auto number = [&](const std::string& v) {
        const std::optional<double> x = hype_tools::parse_number(v);
        if (!x) usage(("--set " + key + ": bad number '" + v + "'").c_str());
        return *x;
    };
    auto list = [&]() {  // more than 16 entries: planner_config::validate says so
        std::vector<double> out;
        for (const std::string& v : hype_tools::comma_items(value)) {
            out.push_back(number(v));
            if (out.size() > 16) break;
        }
        return out;
    };
    if (key == "footprint_margin") cfg.footprint_margin = number(value);
    else if (key == "contact_clearance") cfg.contact_clearance = number(value);
    else if (key == "tie_margin") cfg.tie_margin = number(value);
    else if (key == "brake_offsets") cfg.brake_offsets = list();
    else if (key == "stop_decels") cfg.stop_decels = list();
    else if (key == "stop_jerk") cfg.stop_jerk = number(value);
    else if (key == "hold_fallback") cfg.hold_fallback = number(value) != 0.0;
    else if (key == "path_steering") cfg.path_steering = number(value) != 0.0;
    else if (key == "refine_margin") cfg.refine_margin = number(value);
    else if (key == "tie_nominal") cfg.tie_nominal = number(value) != 0.0;
    else if (key == "lane_change_margin") cfg.lane_change_margin = number(value);
    else if (key == "search.mean_weight") cfg.search.mean_weight = number(value);
    else if (key == "search.iterations") {
        const double n = number(value);
        if (n < 1.0 || n > 1e7 || n != std::floor(n)) usage(("--set search.iterations: bad count '" + value + "'").c_str());
        cfg.search.iterations = static_cast<std::size_t>(n);
    }
    else if (key == "cost.deviation_cap") cfg.cost.deviation_cap = number(value);
    else if (key == "cost.off_road_weight") cfg.cost.off_road_weight = number(value);
    else if (key == "cost.contact_weight") cfg.cost.contact_weight = number(value);
    else if (key == "cost.alpha") cfg.cost.alpha = number(value);
    else if (key == "cost.beta") cfg.cost.beta = number(value);
    else if (key == "vehicle.max_jerk") cfg.vehicle.max_jerk = number(value);
    else if (key == "vehicle.accel_min") cfg.vehicle.accel_min = number(value);
    else if (key == "vehicle.max_steer_rate") cfg.vehicle.max_steer_rate = number(value);
    else
        usage(("--set: unknown key " + key +
               " (footprint_margin, contact_clearance, tie_margin, brake_offsets, stop_decels, stop_jerk, hold_fallback, path_steering, refine_margin, tie_nominal, search.mean_weight, search.iterations, "
               "cost.deviation_cap, cost.off_road_weight, cost.contact_weight, cost.alpha, cost.beta, vehicle.max_jerk, vehicle.accel_min, vehicle.max_steer_rate)")
                  .c_str());
}


struct totals {
    hype::metric_summary metrics;
    hype::stage_timings time;  // sums
    std::size_t failures = 0;
};

// printf into a std::string of any length.
[[gnu::format(printf, 1, 2)]] std::string format(const char* fmt, ...) {
    va_list a, b;
    va_start(a, fmt);
    va_copy(b, a);
    const int n = std::vsnprintf(nullptr, 0, fmt, a);
    va_end(a);
    std::string out(n > 0 ? static_cast<std::size_t>(n) : 0, '\0');
    if (n > 0) std::vsnprintf(out.data(), out.size() + 1, fmt, b);
    va_end(b);
    return out;
}

// Collision classes of a case, e.g. "active_front;active_rear*" (* = the recording has it too).
std::string collision_classes(const hype::open_loop_metrics& m) {
    std::string out;
    for (const auto& e : m.collisions) {
        if (!out.empty()) out += ';';
        out += hype::to_string(e.type);
        if (e.in_recording) out += '*';
    }
    return out;
}

// One picture of a case: lanes, the predicted occupancy of the plan's candidate at the first charged
// collision step, every agent's logged box at that step (the one hit outlined in red), the ego's planned
// and logged boxes there, the proposals (purple, dashed where unrefined), the refined candidates (thin
// orange), the plan (red) and the logged ego future (black).
template <class Canvas>
void draw_case(Canvas& canvas, const hype::planning_case& pc, const hype::plan_result& res, const hype::occupancy_volume* occ,
               const hype::open_loop_metrics& m, const std::string& title) {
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
    for (std::size_t k = 0; k < res.candidates.size(); ++k) {
        viz::draw_trajectory(canvas, res.candidates[k].prop.traj.states, "#9467bd", 1.5);
        viz::draw_trajectory(canvas, res.candidates[k].refined.states, "#ff7f0e", 1.0);
    }
    viz::draw_trajectory(canvas, logged, "#000000", 1.5);
    viz::draw_trajectory(canvas, res.plan.states, "#d62728", 3.0);
    const auto& ps = res.plan.states[std::min<std::size_t>(static_cast<std::size_t>(t), res.plan.states.size() - 1)];
    canvas.box(ps.pose(), ego.length, ego.width, {"none", "#d62728", 2.0, 1.0, "4,3"});
    const auto& ls = logged[std::min<std::size_t>(static_cast<std::size_t>(t), logged.size() - 1)];
    canvas.box(ls.pose(), ego.length, ego.width, {"none", "#000000", 1.5, 1.0, "4,3"});
    const hype::aabb& v = canvas.view();
    double y = v.max.y() - 2.0;
    canvas.text({v.min.x() + 1.0, y}, title, 13.0);
    for (std::size_t k = 0; k < res.candidates.size(); ++k) {
        y -= 2.0;
        char line[256];
        const auto& cand = res.candidates[k];
        std::snprintf(line, sizeof line, "%s%zu %s: score %.2f, nominal cost %.3f, refined cost %.3f", k == res.best ? "* " : "  ", k,
                      cand.prop.label.c_str(), cand.prop.score, cand.refined.nominal_cost, cand.refined.cost);
        canvas.text({v.min.x() + 1.0, y}, line, 11.0);
    }
    y -= 2.0;
    canvas.text({v.min.x() + 1.0, y}, "collision step " + std::to_string(t) + " (" + std::to_string(0.1 * t).substr(0, 3) +
                                          " s): " + collision_classes(m), 11.0);
}

// The view of a picture: the part of the grid the plan, the log and the hit agent span, with a margin.
hype::aabb picture_view(const hype::planning_case& pc, const hype::plan_result& res, const hype::grid_spec& g) {
    hype::aabb b;
    b.extend({-15.0, -15.0});
    b.extend({15.0, 15.0});
    for (const auto& c : res.candidates)
        for (const auto& s : c.prop.traj.states) b.extend({s.x, s.y});
    for (const auto& s : pc.future) b.extend(pc.ego_frame.to_local(hype::vec2{s.x, s.y}));
    b.min = (b.min - hype::vec2{10.0, 10.0}).cwiseMax(hype::vec2{g.x_min, g.y_min});
    b.max = (b.max + hype::vec2{10.0, 10.0}).cwiseMin(hype::vec2{g.x_max(), g.y_max()});
    return b;
}

}  // namespace

int main(int argc, char** argv) {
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
        usage((std::string("--set: ") + e.what()).c_str());
    }
    std::vector<std::unique_ptr<hype::planning_method>> methods;
    {
        hype::method_set base = hype::method_set::paper(cfg, true);
        for (auto& m : base.methods)
            if (opt.baselines || m->name() == "hype") methods.push_back(std::move(m));
    }
    // HYPE with the oracle occupancy; HYPE's candidates chosen with PDM-Closed's proposals by PDM's scorer
    // (docs/closed-loop.md), the same with the oracle occupancy, and PDM-Closed itself (its plan's first 3 s).
    for (const char* name : {"hype-oracle", "hype-scored", "hype-scored-oracle"}) methods.push_back(hype::make_method(name, cfg));
    if (opt.baselines) methods.push_back(hype::make_method("pdm-closed", cfg));
    if (opt.ablations)
        for (auto& m : hype::method_set::ablations(cfg).methods) methods.push_back(std::move(m));
    if (opt.oracle_ablations)
        for (auto& m : hype::method_set::ablations(cfg, true).methods) methods.push_back(std::move(m));
    if (!opt.learned.empty()) {
        try {
            hype::method_set ls = hype::method_set::learned(cfg, opt.learned);
            if (ls.methods.empty()) usage(("--learned: no trained weights in " + opt.learned.string()).c_str());
            for (auto& m : ls.methods) methods.push_back(std::move(m));
        } catch (const std::exception& e) {
            std::fprintf(stderr, "hype_evaluate: --learned %s: %s\n", opt.learned.string().c_str(), e.what());
            return 2;
        }
    }
    if (!opt.methods.empty()) {
        std::string known;
        for (const auto& m : methods) known += " " + m->name();
        for (const std::string& want : opt.methods)
            if (std::none_of(methods.begin(), methods.end(), [&](const auto& m) { return m->name() == want; }))
                usage(("--methods: no method " + want + " in this run (it has:" + known + ")").c_str());
        std::erase_if(methods, [&](const auto& m) {
            return std::find(opt.methods.begin(), opt.methods.end(), m->name()) == opt.methods.end();
        });
    }
    hype::planning_method* pictured = nullptr;
    hype::planning_method* proposal_only = nullptr;
    for (auto& m : methods) {
        if (m->name() == opt.gallery_method) pictured = m.get();
        if (m->name() == "proposal-only") proposal_only = m.get();
    }
    if (!opt.gallery.empty()) {
        if (!pictured || !pictured->last_result()) usage(("--gallery-method " + opt.gallery_method + " is not a planner method of this run").c_str());
        std::error_code ec;
        std::filesystem::create_directories(opt.gallery, ec);
        if (ec) usage(("cannot create " + opt.gallery + ": " + ec.message()).c_str());
    }

    // Read the scenes (a bad file is reported and skipped) and enumerate the cases deterministically,
    // so that shards partition them.
    struct case_ref {
        std::size_t file, ego;
        int step;
    };
    std::vector<hype::scene> scenes;
    std::vector<std::string> sites;
    std::vector<case_ref> cases;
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
        // The file's cases: every vehicle that can be an ego (hype::can_be_ego: not a pedestrian, a
        // cyclist or a static obstacle) at every stride-th step with 1 s of history and 3 s of future,
        // at most max_cases_per_file of them spread evenly.
        std::vector<case_ref> mine;
        for (std::size_t e = 0; e < sc.agents.size(); ++e)
            if (hype::can_be_ego(sc.agents[e]))
                for (int step : hype::planning_steps(sc, e, 10, 30, opt.stride)) mine.push_back({f, e, step});
        const std::size_t n = mine.size(), keep = opt.max_cases_per_file ? std::min(n, opt.max_cases_per_file) : n;
        for (std::size_t k = 0; k < keep; ++k) {
            const case_ref& c = mine[keep == n ? k : k * n / keep];
            if (index++ % opt.shards == opt.shard) cases.push_back(c);
        }
    }
    if (opt.max_cases && cases.size() > opt.max_cases) cases.resize(opt.max_cases);

    std::ofstream csv, jsonl;
    if (!opt.csv.empty()) {
        csv.open(opt.csv);
        if (!csv) usage(("cannot write " + opt.csv).c_str());
        csv << "scene,site,ego,step,method,collision,at_fault_collision,recorded_collision,first_collision_step,"
               "first_at_fault_step,collision_classes,off_road,progress,planned_progress_m,logged_progress_m,"
               "ade_m,fde_m,cost,proposal_s,rasterization_s,occupancy_s,mcts_s,total_s\n";
    }
    if (!opt.jsonl.empty()) {
        jsonl.open(opt.jsonl);
        if (!jsonl) usage(("cannot write " + opt.jsonl).c_str());
    }

    // Totals per group (each site, and "all") and method.
    std::map<std::string, std::map<std::string, totals>> results;
    std::set<std::string> site_names(sites.begin(), sites.end());
    std::vector<std::string> groups(site_names.begin(), site_names.end());
    groups.push_back("all");
    std::vector<std::string> order{"log-replay"};
    for (const auto& m : methods) order.push_back(m->name());
    const bool bar = !opt.quiet && isatty(fileno(stderr));
    std::size_t skipped = 0, pictures = 0, failed_cases = 0;
    for (std::size_t ci = 0; ci < cases.size(); ++ci) {
        const case_ref& cr = cases[ci];
        const hype::scene& sc = scenes[cr.file];
        const std::string& site = sites[cr.file];
        if (bar && (ci % 4 == 0 || ci + 1 == cases.size())) hype_tools::progress_bar(ci, cases.size(), sc.id);
        const hype::planning_case pc = hype::make_case(sc, cr.ego, cr.step);
        const hype::route rt = hype::logged_route(pc);
        auto record = [&](const std::string& name, const hype::open_loop_metrics& m, const hype::stage_timings& tm, double cost) {
            for (const std::string& g : {site, std::string("all")}) {
                totals& tot = results[g][name];
                tot.metrics.add(m);
                tot.time.proposal += tm.proposal;
                tot.time.rasterization += tm.rasterization;
                tot.time.occupancy += tm.occupancy;
                tot.time.mcts += tm.mcts;
                tot.time.total += tm.total;
            }
            const std::string classes = collision_classes(m);
            if (csv) {
                csv << format("%s,%s,%lld,%d,%s,%d,%d,%d,%d,%d,%s,%.4f,%.4f,%.3f,%.3f,%.3f,%.3f,%.5g,%.6f,%.6f,%.6f,%.6f,%.6f\n",
                              csv_field(sc.id).c_str(), csv_field(site).c_str(), static_cast<long long>(sc.agents[cr.ego].id), cr.step,
                              csv_field(name).c_str(), m.collision ? 1 : 0, m.at_fault_collision ? 1 : 0, m.recorded_collision ? 1 : 0,
                              m.first_collision_step, m.first_at_fault_step, classes.c_str(), m.off_road, m.progress,
                              m.planned_progress, m.logged_progress, m.ade, m.fde, cost, tm.proposal, tm.rasterization,
                              tm.occupancy, tm.mcts, tm.total);
            }
            if (jsonl) {
                jsonl << format("{\"scene\":\"%s\",\"site\":\"%s\",\"ego\":%lld,\"step\":%d,\"method\":\"%s\",\"collision\":%s,"
                              "\"at_fault_collision\":%s,\"recorded_collision\":%s,\"collision_classes\":\"%s\","
                              "\"off_road\":%.4f,\"progress\":%.4f,\"ade\":%.3f,\"fde\":%.3f,\"cost\":%s,\"total_s\":%.6f}\n",
                              json_escape(sc.id).c_str(), json_escape(site).c_str(), static_cast<long long>(sc.agents[cr.ego].id),
                              cr.step, name.c_str(), m.collision ? "true" : "false", m.at_fault_collision ? "true" : "false",
                              m.recorded_collision ? "true" : "false", classes.c_str(), m.off_road, m.progress, m.ade, m.fde,
                              std::isfinite(cost) ? std::to_string(cost).c_str() : "null", tm.total);
            }
        };
        // The logged future itself, for reference (its collisions are overlaps in the recording).
        std::vector<hype::pose2> logged{pc.current().pose()};
        for (const auto& s : pc.future) logged.push_back(s.pose());
        record("log-replay", hype::evaluate_open_loop(pc, logged), {}, std::numeric_limits<double>::quiet_NaN());
        std::vector<std::optional<hype::open_loop_metrics>> met(methods.size());
        for (std::size_t mi = 0; mi < methods.size(); ++mi) {
            hype::planning_method& m = *methods[mi];
            try {
                m.reset(sc, cr.ego);  // every open-loop case stands alone
                const hype::method_output out = m.plan(pc, rt);
                met[mi] = hype::evaluate_open_loop(pc, hype::world_poses(out.plan, pc.ego_frame));
                record(m.name(), *met[mi], out.timings, out.cost);
            } catch (const hype::invalid_argument& e) {
                for (const std::string& g : {site, std::string("all")}) ++results[g][m.name()].failures;
                if (m.name() == "hype") ++skipped;
                ++failed_cases;
                if (!opt.quiet) std::fprintf(stderr, "%s%s ego %lld step %d: %s: %s\n", bar ? "\n" : "", sc.id.c_str(),
                                             static_cast<long long>(sc.agents[cr.ego].id), cr.step, m.name().c_str(), e.what());
            }
        }
        // The gallery: a charged collision of the pictured method where the unrefined best proposal has none
        // (or every charged collision with --gallery-all).
        if (!opt.gallery.empty() && pictures < opt.gallery_max) {
            const std::optional<hype::open_loop_metrics>* mp = nullptr;
            bool proposal_charged = false;
            for (std::size_t mi = 0; mi < methods.size(); ++mi) {
                if (methods[mi].get() == pictured) mp = &met[mi];
                if (methods[mi].get() == proposal_only && met[mi]) proposal_charged = met[mi]->at_fault_collision;
            }
            if (mp && *mp && (*mp)->at_fault_collision && (opt.gallery_all || !proposal_charged)) {
                const hype::plan_result& res = *pictured->last_result();
                const hype::occupancy_volume* occ = pictured->last_occupancy(res.best);
                char name[256];
                std::snprintf(name, sizeof name, "%s_ego%lld_step%d_%s", sc.id.c_str(), static_cast<long long>(sc.agents[cr.ego].id),
                              cr.step, pictured->name().c_str());
                const std::string title = std::string(name) + " (" + site + ")";
                const hype::aabb view = picture_view(pc, res, cfg.layout.grid);
                try {
                    hype::viz::svg_canvas svg(view, 8.0);
                    draw_case(svg, pc, res, occ, **mp, title);
                    svg.save(std::filesystem::path(opt.gallery) / (std::string(name) + ".svg"));
                    hype::viz::raster_canvas png(view, 8.0);
                    draw_case(png, pc, res, occ, **mp, title);
                    png.save(std::filesystem::path(opt.gallery) / (std::string(name) + ".png"));
                    ++pictures;
                } catch (const hype::invalid_argument& e) {
                    std::fprintf(stderr, "hype_evaluate: picture %s: %s\n", name, e.what());
                }
            }
        }
    }
    if (bar) {
        hype_tools::progress_bar(cases.size(), cases.size(), "done");
        std::fprintf(stderr, "\n");
    }

    std::printf("Open-loop evaluation: %zu files (%zu unreadable), %zu cases (shard %zu/%zu, stride %d steps), 3 s horizon\n",
                files.size(), bad_files, cases.size(), opt.shard, opt.shards, opt.stride);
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
            const totals& t = it->second;
            const double n = t.metrics.cases ? static_cast<double>(t.metrics.cases) : 1.0;
            const auto& b = t.metrics.by_type;
            char classes[64];
            std::snprintf(classes, sizeof classes, "%zu/%zu/%zu/%zu/%zu", b[3], b[4], b[2], b[0], b[1]);
            std::printf("%-22s %6zu %9.4f %9.4f %9.4f %8.4f %8.4f %6.2f %6.2f %6s | %21s | %8.3f", name.c_str(), t.metrics.cases,
                        t.metrics.collision_rate(), t.metrics.at_fault_rate(), t.metrics.recorded_rate(), t.metrics.mean_off_road(),
                        t.metrics.mean_progress(), t.metrics.mean_ade(), t.metrics.mean_fde(), "", classes, 1e3 * t.time.total / n);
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
            const totals& t = it->second;
            const double n = t.metrics.cases ? static_cast<double>(t.metrics.cases) : 1.0;
            std::printf("%-22s %9.3f %8.3f %9.3f %8.3f %8.3f\n", name.c_str(), 1e3 * t.time.proposal / n,
                        1e3 * t.time.rasterization / n, 1e3 * t.time.occupancy / n, 1e3 * t.time.mcts / n, 1e3 * t.time.total / n);
        }
    }
    if (skipped) std::printf("\n%zu case(s) could not be planned by hype (see the messages above)\n", skipped);
    if (!opt.gallery.empty()) std::printf("\n%zu picture(s) written to %s\n", pictures, opt.gallery.c_str());

    auto write_summary = [&](const std::string& path, bool as_json) {
        std::ofstream f(path);
        if (!f) usage(("cannot write " + path).c_str());
        if (!as_json)
            f << "group,method,cases,collision_rate,at_fault_rate,recorded_rate,active_front,active_lateral,active_rear,"
                 "stopped_ego,stopped_track,off_road,progress,ade_m,fde_m,total_ms,failures\n";
        for (const std::string& g : groups)
            for (const std::string& name : order) {
                auto it = results[g].find(name);
                if (it == results[g].end()) continue;
                const totals& t = it->second;
                const auto& b = t.metrics.by_type;
                const double n = t.metrics.cases ? static_cast<double>(t.metrics.cases) : 1.0;
                if (as_json)
                    f << format("{\"group\":\"%s\",\"method\":\"%s\",\"cases\":%zu,\"collision_rate\":%.5f,\"at_fault_rate\":%.5f,"
                                  "\"recorded_rate\":%.5f,\"active_front\":%zu,\"active_lateral\":%zu,\"active_rear\":%zu,"
                                  "\"stopped_ego\":%zu,\"stopped_track\":%zu,\"off_road\":%.5f,\"progress\":%.5f,\"ade_m\":%.4f,"
                                  "\"fde_m\":%.4f,\"total_ms\":%.4f,\"failures\":%zu}\n",
                                  json_escape(g).c_str(), json_escape(name).c_str(), t.metrics.cases, t.metrics.collision_rate(),
                                  t.metrics.at_fault_rate(), t.metrics.recorded_rate(), b[3], b[4], b[2], b[0], b[1],
                                  t.metrics.mean_off_road(), t.metrics.mean_progress(), t.metrics.mean_ade(), t.metrics.mean_fde(),
                                  1e3 * t.time.total / n, t.failures);
                else
                    f << format("%s,%s,%zu,%.5f,%.5f,%.5f,%zu,%zu,%zu,%zu,%zu,%.5f,%.5f,%.4f,%.4f,%.4f,%zu\n",
                                  csv_field(g).c_str(), csv_field(name).c_str(), t.metrics.cases, t.metrics.collision_rate(), t.metrics.at_fault_rate(),
                                  t.metrics.recorded_rate(), b[3], b[4], b[2], b[0], b[1], t.metrics.mean_off_road(),
                                  t.metrics.mean_progress(), t.metrics.mean_ade(), t.metrics.mean_fde(), 1e3 * t.time.total / n,
                                  t.failures);
            }
    };
    if (!opt.summary_csv.empty()) write_summary(opt.summary_csv, false);
    if (!opt.summary_jsonl.empty()) write_summary(opt.summary_jsonl, true);
    hype_tools::report_skipped("hype_evaluate", bad_files, files.size());
    if (failed_cases > 0) {
        // Which methods failed how often (the tables' "(n failed)"), so that a sweep's failure is never silent.
        std::string which;
        for (const std::string& name : order)
            if (auto it = results["all"].find(name); it != results["all"].end() && it->second.failures)
                which += (which.empty() ? "" : ", ") + name + " " + std::to_string(it->second.failures);
        std::fprintf(stderr, "hype_evaluate: %zu plan(s) failed (%s)\n", failed_cases, which.c_str());
    }
    return bad_files > 0 || failed_cases > 0 ? 1 : 0;
}
