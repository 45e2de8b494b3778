// hype_evaluate: open-loop evaluation of HYPE and the baselines on recorded CommonRoad scenes, the way
// the paper evaluates on DeepUrban (collision rate, off-road share, progress ratio), with the per-stage
// runtime of each method.
//
// Cases: in every file, every agent that has 1 s of history and 3 s of logged future at a planning
// time, at planning times `--stride` steps apart (1 s by default), is an ego; every other agent is
// traffic, replayed from the log. The route is the lanes the ego's logged trajectory drives through.
//
//   hype_evaluate [DIR_OR_FILE ...] [options]      (default: the bundled scenarios)
//     --stride N         steps between planning times (default 10)
//     --shard I/N        evaluate only cases with index % N == I (split a sweep over processes)
//     --max-cases N      stop after N cases of this shard
//     --csv FILE         one line per case and method
//     --jsonl FILE       one JSON object per case and method
//     --ablations        also HYPE with K = 1, 2, 3, 6 proposals and with ego conditioning off
//     --no-baselines     HYPE only
//     --seed S           seed of the searches (default 0)
//     --threads N        parallel searches inside HYPE (results are identical)
//     --quiet            no progress bar
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

#include <hype/eval/metrics.hpp>
#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/planner/methods.hpp>

namespace {

struct options {
    std::vector<std::filesystem::path> inputs;
    int stride = 10;
    std::size_t shard = 0, shards = 1;
    std::size_t max_cases = 0;
    std::string csv, jsonl;
    bool ablations = false, baselines = true, quiet = false;
    std::uint64_t seed = 0;
    unsigned threads = 1;
};

[[noreturn]] void usage(const char* msg) {
    std::fprintf(stderr, "hype_evaluate: %s\nusage: hype_evaluate [DIR_OR_FILE ...] [--stride N] [--shard I/N] [--max-cases N] "
                         "[--csv FILE] [--jsonl FILE] [--ablations] [--no-baselines] [--seed S] [--threads N] [--quiet]\n",
                 msg);
    std::exit(2);
}

options parse(int argc, char** argv) {
    options o;
    auto need = [&](int& i) -> std::string {
        if (i + 1 >= argc) usage((std::string("missing value after ") + argv[i]).c_str());
        return argv[++i];
    };
    try {
        for (int i = 1; i < argc; ++i) {
            const std::string a = argv[i];
            if (a == "--stride") o.stride = std::stoi(need(i));
            else if (a == "--shard") {
                const std::string v = need(i);
                const auto slash = v.find('/');
                if (slash == std::string::npos) usage("--shard takes I/N");
                o.shard = std::stoul(v.substr(0, slash));
                o.shards = std::stoul(v.substr(slash + 1));
                if (o.shards == 0 || o.shard >= o.shards) usage("--shard I/N needs 0 <= I < N");
            } else if (a == "--max-cases") o.max_cases = std::stoul(need(i));
            else if (a == "--csv") o.csv = need(i);
            else if (a == "--jsonl") o.jsonl = need(i);
            else if (a == "--ablations") o.ablations = true;
            else if (a == "--no-baselines") o.baselines = false;
            else if (a == "--seed") o.seed = std::stoull(need(i));
            else if (a == "--threads") o.threads = static_cast<unsigned>(std::stoul(need(i)));
            else if (a == "--quiet") o.quiet = true;
            else if (a == "--help" || a == "-h") usage("help");
            else if (!a.empty() && a[0] == '-') usage(("unknown option " + a).c_str());
            else o.inputs.emplace_back(a);
        }
    } catch (const std::exception&) {
        usage("a numeric option has a bad value");
    }
    if (o.stride < 1) usage("--stride must be >= 1");
    if (o.inputs.empty()) o.inputs.emplace_back(std::filesystem::path(HYPE_DATA_DIR) / "commonroad");
    return o;
}

std::vector<std::filesystem::path> files_of(const std::vector<std::filesystem::path>& inputs) {
    std::vector<std::filesystem::path> out;
    for (const auto& in : inputs) {
        if (std::filesystem::is_directory(in)) {
            for (const auto& f : hype::io::list_commonroad_files(in)) out.push_back(f);
        } else if (std::filesystem::exists(in)) {
            out.push_back(in);
        } else {
            std::fprintf(stderr, "hype_evaluate: %s does not exist\n", in.string().c_str());
            std::exit(2);
        }
    }
    return out;
}

struct totals {
    hype::metric_summary metrics;
    hype::stage_timings time;  // sums
    std::size_t failures = 0;
};

void progress_bar(std::size_t done, std::size_t total, const std::string& what) {
    const int width = 30;
    const int filled = total ? static_cast<int>(width * done / total) : width;
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu  %-40.40s", filled, "##############################", width - filled, "", done,
                 total, what.c_str());
    std::fflush(stderr);
}

}  // namespace

int main(int argc, char** argv) {
    const options opt = parse(argc, argv);
    const auto files = files_of(opt.inputs);

    // The methods.
    hype::planner_config cfg;
    cfg.seed = opt.seed;
    cfg.threads = opt.threads;
    std::vector<std::unique_ptr<hype::planning_method>> methods;
    {
        hype::method_set base = hype::method_set::paper(cfg, true);
        for (auto& m : base.methods)
            if (opt.baselines || m->name() == "hype") methods.push_back(std::move(m));
    }
    if (opt.ablations) {
        for (std::size_t k : {1u, 2u, 6u}) {
            hype::planner_config c = cfg;
            c.proposals = k;
            hype::constant_velocity_params cv;
            cv.ego_conditioned = true;
            methods.push_back(std::make_unique<hype::planner_method<hype::hype_planner>>(
                "hype-K" + std::to_string(k), hype::hype_planner(c, {}, hype::constant_velocity_occupancy(cv))));
        }
        methods.push_back(std::make_unique<hype::planner_method<hype::hype_planner>>(
            "hype-unconditioned", hype::hype_planner(cfg, {}, hype::constant_velocity_occupancy{})));
    }

    // Enumerate the cases (deterministically, so that shards partition them).
    struct case_ref {
        std::size_t file, ego;
        int step;
    };
    std::vector<hype::scene> scenes;
    std::vector<case_ref> cases;
    std::size_t index = 0;
    for (std::size_t f = 0; f < files.size(); ++f) {
        scenes.push_back(hype::io::read_commonroad(files[f]));
        const hype::scene& sc = scenes.back();
        for (std::size_t e = 0; e < sc.agents.size(); ++e)
            for (int step : hype::planning_steps(sc, e, 10, 30, opt.stride)) {
                if (index++ % opt.shards == opt.shard) cases.push_back({f, e, step});
            }
    }
    if (opt.max_cases && cases.size() > opt.max_cases) cases.resize(opt.max_cases);

    std::ofstream csv, jsonl;
    if (!opt.csv.empty()) {
        csv.open(opt.csv);
        if (!csv) usage(("cannot write " + opt.csv).c_str());
        csv << "scene,ego,step,method,collision,first_collision_step,off_road,progress,planned_progress_m,logged_progress_m,"
               "ade_m,fde_m,cost,proposal_s,rasterization_s,occupancy_s,mcts_s,total_s\n";
    }
    if (!opt.jsonl.empty()) {
        jsonl.open(opt.jsonl);
        if (!jsonl) usage(("cannot write " + opt.jsonl).c_str());
    }

    std::map<std::string, totals> results;
    std::vector<std::string> order{"log-replay"};
    for (const auto& m : methods) order.push_back(m->name());
    const bool bar = !opt.quiet && isatty(fileno(stderr));
    std::size_t skipped = 0;
    for (std::size_t ci = 0; ci < cases.size(); ++ci) {
        const case_ref& cr = cases[ci];
        const hype::scene& sc = scenes[cr.file];
        if (bar && (ci % 4 == 0 || ci + 1 == cases.size())) progress_bar(ci, cases.size(), sc.id);
        const hype::planning_case pc = hype::make_case(sc, cr.ego, cr.step);
        const hype::route rt = hype::logged_route(pc);
        auto record = [&](const std::string& name, const hype::open_loop_metrics& m, const hype::stage_timings& tm, double cost) {
            totals& tot = results[name];
            tot.metrics.add(m);
            tot.time.proposal += tm.proposal;
            tot.time.rasterization += tm.rasterization;
            tot.time.occupancy += tm.occupancy;
            tot.time.mcts += tm.mcts;
            tot.time.total += tm.total;
            char line[512];
            if (csv) {
                std::snprintf(line, sizeof line, "%s,%lld,%d,%s,%d,%d,%.4f,%.4f,%.3f,%.3f,%.3f,%.3f,%.5g,%.6f,%.6f,%.6f,%.6f,%.6f\n",
                              sc.id.c_str(), static_cast<long long>(sc.agents[cr.ego].id), cr.step, name.c_str(),
                              m.collision ? 1 : 0, m.first_collision_step, m.off_road, m.progress, m.planned_progress,
                              m.logged_progress, m.ade, m.fde, cost, tm.proposal, tm.rasterization, tm.occupancy, tm.mcts,
                              tm.total);
                csv << line;
            }
            if (jsonl) {
                std::snprintf(line, sizeof line,
                              "{\"scene\":\"%s\",\"ego\":%lld,\"step\":%d,\"method\":\"%s\",\"collision\":%s,\"off_road\":%.4f,"
                              "\"progress\":%.4f,\"ade\":%.3f,\"fde\":%.3f,\"cost\":%s,\"total_s\":%.6f}\n",
                              sc.id.c_str(), static_cast<long long>(sc.agents[cr.ego].id), cr.step, name.c_str(),
                              m.collision ? "true" : "false", m.off_road, m.progress, m.ade, m.fde,
                              std::isfinite(cost) ? std::to_string(cost).c_str() : "null", tm.total);
                jsonl << line;
            }
        };
        // The logged future itself, for reference (its collisions are overlaps in the recording).
        std::vector<hype::pose2> logged{pc.current().pose()};
        for (const auto& s : pc.future) logged.push_back(s.pose());
        record("log-replay", hype::evaluate_open_loop(pc, logged), {}, std::numeric_limits<double>::quiet_NaN());
        for (auto& m : methods) {
            try {
                const hype::method_output out = m->plan(pc, rt);
                std::vector<hype::pose2> world;
                for (const auto& s : out.plan.states) world.push_back(pc.ego_frame.to_world(s.pose()));
                record(m->name(), hype::evaluate_open_loop(pc, world), out.timings, out.cost);
            } catch (const hype::invalid_argument& e) {
                ++results[m->name()].failures;
                if (m->name() == "hype") ++skipped;
                if (!opt.quiet) std::fprintf(stderr, "%s%s ego %lld step %d: %s: %s\n", bar ? "\n" : "", sc.id.c_str(),
                                             static_cast<long long>(sc.agents[cr.ego].id), cr.step, m->name().c_str(), e.what());
            }
        }
    }
    if (bar) {
        progress_bar(cases.size(), cases.size(), "done");
        std::fprintf(stderr, "\n");
    }

    std::printf("Open-loop evaluation: %zu files, %zu cases (shard %zu/%zu, stride %d steps), 3 s horizon\n\n", files.size(),
                cases.size(), opt.shard, opt.shards, opt.stride);
    std::printf("%-20s %6s %10s %9s %9s %7s %7s | %9s %8s %9s %8s %8s\n", "method", "cases", "collision", "off-road",
                "progress", "ADE m", "FDE m", "proposal", "raster", "occupancy", "mcts", "total");
    std::printf("%-20s %6s %10s %9s %9s %7s %7s | %9s %8s %9s %8s %8s\n", "", "", "(rate)", "(share)", "(ratio)", "", "",
                "ms", "ms", "ms", "ms", "ms");
    for (const std::string& name : order) {
        const totals& t = results[name];
        const double n = t.metrics.cases ? static_cast<double>(t.metrics.cases) : 1.0;
        std::printf("%-20s %6zu %10.4f %9.4f %9.4f %7.2f %7.2f | %9.3f %8.3f %9.3f %8.3f %8.3f", name.c_str(), t.metrics.cases,
                    t.metrics.collision_rate(), t.metrics.mean_off_road(), t.metrics.mean_progress(), t.metrics.mean_ade(),
                    t.metrics.mean_fde(), 1e3 * t.time.proposal / n, 1e3 * t.time.rasterization / n,
                    1e3 * t.time.occupancy / n, 1e3 * t.time.mcts / n, 1e3 * t.time.total / n);
        if (t.failures) std::printf("  (%zu failed)", t.failures);
        std::printf("\n");
    }
    if (skipped) std::printf("\n%zu case(s) could not be planned by hype (see the messages above)\n", skipped);
    return 0;
}
