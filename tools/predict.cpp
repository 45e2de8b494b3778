// hype_predict: how good the shipped proposal and occupancy models are as predictions, on recorded
// CommonRoad scenes (the anchors the trained networks are to be compared with; docs/training.md).
//
// Cases: as hype_evaluate's (every agent with 1 s of history and 3 s of logged future, at planning times
// `--stride` steps apart). For each case:
//  - proposals against the ego's logged future (hype::score_proposals): lane-following (K = 1 and 3),
//    IDM lane following (K = 1), constant velocity (K = 1);
//  - occupancy against the other agents' logged boxes (the oracle occupancy, on the planner's grid):
//    constant velocity conditioned on the logged ego future (the conditioning a trained U-Net sees), the
//    same unconditioned, "frozen" (every agent's current box held still), and the truth itself (a check:
//    PR-AUC and soft-IoU 1, ECE and Brier 0).
//
//   hype_predict [DIR_OR_FILE ...] [--stride N] [--max-cases N] [--quiet]   (default: the bundled scenes)
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include <hype/eval/prediction.hpp>
#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/models/oracle_occupancy.hpp>
#include <hype/planner/methods.hpp>

#include "inputs.hpp"

namespace {

[[noreturn]] void usage(const char* msg) {
    std::fprintf(stderr, "hype_predict: %s\nusage: hype_predict [DIR_OR_FILE ...] [--stride N] [--max-cases N] [--quiet]\n", msg);
    std::exit(2);
}

long parse_count(const char* s, long lo, long hi, const char* what) {
    char* end = nullptr;
    const long v = std::strtol(s, &end, 10);
    if (!end || *end != '\0' || v < lo || v > hi) usage((std::string("bad ") + what + " '" + s + "'").c_str());
    return v;
}

// Every agent's box at the planning time, held still over the horizon.
struct frozen_occupancy {
    void predict(const hype::occupancy_context& ctx, const hype::proposal&, const hype::raster_tensor*, hype::occupancy_volume& out) const {
        const hype::planning_case& c = *ctx.scene_case;
        for (std::size_t i : c.others) {
            const hype::agent& a = c.source->agents[i];
            const hype::agent_state* s = a.state_at(c.step);
            if (!s) continue;
            const hype::pose2 q = c.ego_frame.to_local(s->pose());
            for (std::size_t t = 1; t <= ctx.steps; ++t)
                hype::for_each_box_span(ctx.grid, q, a.length, a.width, [&](int r, int c0, int c1) {
                    float* row = out.row(t, r, c0, c1);
                    for (int k = c0; k < c1; ++k) row[k] = 1.0f;
                });
        }
    }
};

struct proposal_row {
    std::string name;
    std::size_t k = 1;
    double ade = 0.0, fde = 0.0, misses = 0.0, top1_ade = 0.0, top1_fde = 0.0;
    std::size_t cases = 0;
    void add(const hype::displacement_metrics& m) {
        ade += m.min_ade;
        fde += m.min_fde;
        misses += m.miss ? 1.0 : 0.0;
        top1_ade += m.top1_ade;
        top1_fde += m.top1_fde;
        ++cases;
    }
};

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::filesystem::path> inputs;
    int stride = 10;
    std::size_t max_cases = 0;
    bool quiet = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> const char* {
            if (i + 1 >= argc) usage((a + " needs a value").c_str());
            return argv[++i];
        };
        if (a == "--stride") stride = static_cast<int>(parse_count(value(), 1, 1000, "stride"));
        else if (a == "--max-cases") max_cases = static_cast<std::size_t>(parse_count(value(), 1, 100000000, "case count"));
        else if (a == "--quiet") quiet = true;
        else if (!a.empty() && a[0] == '-') usage(("unknown option " + a).c_str());
        else inputs.emplace_back(a);
    }
    if (inputs.empty()) inputs.emplace_back(HYPE_DATA_DIR "/commonroad");
    const std::vector<std::filesystem::path> files = hype_tools::files_of(inputs, "hype_predict");

    const hype::input_layout layout{};
    const std::size_t steps = 30;
    hype::occupancy_context ctx;
    ctx.grid = layout.grid;
    ctx.steps = steps;
    ctx.dt = 0.1;
    std::vector<proposal_row> props{{"lane-following", 1}, {"lane-following", 3}, {"idm-lane-following", 1}, {"constant-velocity", 1}};
    const char* occ_names[] = {"constant-velocity (conditioned on the logged ego)", "constant-velocity (unconditioned)", "frozen",
                               "truth (check)"};
    std::vector<hype::occupancy_metrics> occ(4, hype::occupancy_metrics(steps));
    hype::lane_following_proposals lane;
    hype::lane_following_proposals idm(hype::idm_lane_following_config());
    hype::constant_velocity_method cv_method(steps, 0.1);
    hype::constant_velocity_config cond_cfg, plain_cfg;
    plain_cfg.ego_conditioned = false;
    hype::constant_velocity_occupancy cond(cond_cfg), plain(plain_cfg);
    hype::oracle_occupancy truth_model;
    frozen_occupancy frozen;
    hype::occupancy_volume truth(ctx.grid, steps), pred(ctx.grid, steps);
    std::size_t cases = 0, unreadable = 0, skipped = 0;
    for (const auto& f : files) {
        hype::scene sc;
        try {
            sc = hype::io::read_commonroad(f);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "hype_predict: %s: %s (skipped)\n", f.string().c_str(), e.what());
            ++unreadable;
            continue;
        }
        for (std::size_t e = 0; e < sc.agents.size() && (!max_cases || cases < max_cases); ++e)
            for (int step : hype::planning_steps(sc, e, 10, static_cast<int>(steps), stride)) {
                if (max_cases && cases >= max_cases) break;
                try {
                    const hype::planning_case pc = hype::make_case(sc, e, step);
                    const hype::route rt = hype::logged_route(pc);
                    // The logged ego future in the ego frame: the truth of the proposals, and the proposal
                    // the occupancy models are conditioned on.
                    hype::proposal logged;
                    logged.score = 1.0;
                    logged.traj.dt = 0.1;
                    logged.traj.states.push_back({0.0, 0.0, 0.0, std::max(0.0, pc.current().speed), 0.0, 0.0});
                    for (std::size_t t = 0; t < steps; ++t) {
                        const hype::pose2 q = pc.ego_frame.to_local(pc.future[t].pose());
                        logged.traj.states.push_back({q.x, q.y, q.heading, std::max(0.0, pc.future[t].speed), 0.0, 0.0});
                    }
                    std::vector<hype::vec2> future;
                    for (std::size_t t = 1; t <= steps; ++t) future.emplace_back(logged.traj.states[t].x, logged.traj.states[t].y);
                    // Each proposal set scored at each K it is listed with in `props`.
                    auto score = [&](const std::vector<hype::proposal>& ps, std::initializer_list<std::size_t> rows) {
                        std::vector<std::vector<hype::ego_state>> trajs;
                        std::vector<double> scores;
                        for (const auto& p : ps) {
                            trajs.push_back(p.traj.states);
                            scores.push_back(p.score);
                        }
                        for (std::size_t r : rows)
                            props[r].add(hype::score_proposals(std::span<const std::vector<hype::ego_state>>(trajs), scores,
                                                               future, props[r].k));
                    };
                    score(lane.propose(pc, rt, 3), {0, 1});
                    score(idm.propose(pc, rt, 1), {2});
                    hype::proposal cvp;
                    cvp.score = 1.0;
                    cvp.traj = cv_method.plan(pc, rt).plan;
                    score({cvp}, {3});
                    // Occupancy: the truth, and each model conditioned on the logged ego future.
                    ctx.scene_case = &pc;
                    truth.clear();
                    truth_model.predict(ctx, logged, nullptr, truth);
                    auto add = [&](hype::occupancy_metrics& m, const hype::occupancy_volume& v) {
                        for (std::size_t t = 1; t <= steps; ++t) m.add(t, v.step(t), truth.step(t));
                    };
                    pred.clear();
                    cond.predict(ctx, logged, nullptr, pred);
                    add(occ[0], pred);
                    pred.clear();
                    plain.predict(ctx, logged, nullptr, pred);
                    add(occ[1], pred);
                    pred.clear();
                    frozen.predict(ctx, logged, nullptr, pred);
                    add(occ[2], pred);
                    add(occ[3], truth);
                    ++cases;
                } catch (const hype::invalid_argument& err) {  // a case the models refuse: reported, skipped
                    ++skipped;
                    if (!quiet) std::fprintf(stderr, "%s ego %lld step %d: %s (skipped)\n", sc.id.c_str(),
                                             static_cast<long long>(sc.agents[e].id), step, err.what());
                }
                if (!quiet && cases % 50 == 0) std::fprintf(stderr, "\r%zu cases", cases);
            }
    }
    if (!quiet) std::fprintf(stderr, "\r");
    std::printf("Prediction metrics: %zu files (%zu unreadable), %zu cases (%zu skipped), stride %d steps, 3 s horizon\n\n",
                files.size(), unreadable, cases, skipped, stride);
    if (cases == 0) {
        std::printf("no case\n");
        return 1;
    }
    std::printf("%-22s %2s %9s %9s %7s %10s %10s\n", "proposals", "K", "minADE m", "minFDE m", "MR@2m", "top-1 ADE", "top-1 FDE");
    for (const auto& r : props) {
        const double n = static_cast<double>(r.cases);
        std::printf("%-22s %2zu %9.3f %9.3f %7.3f %10.3f %10.3f\n", r.name.c_str(), r.k, r.ade / n, r.fde / n, r.misses / n,
                    r.top1_ade / n, r.top1_fde / n);
    }
    std::printf("\n%-50s %-28s %-28s %-28s %-28s\n", "occupancy (PR-AUC / soft-IoU / ECE / Brier)", "1 s", "2 s", "3 s",
                "mean over steps");
    for (std::size_t m = 0; m < occ.size(); ++m) {
        std::printf("%-50s", occ_names[m]);
        for (std::size_t t : {std::size_t{10}, std::size_t{20}, std::size_t{30}, std::size_t{0}}) {
            const hype::occupancy_step_metrics s = t ? occ[m].step(t) : occ[m].mean();
            std::printf(" %.3f / %.3f / %.4f / %.4f", s.pr_auc, s.soft_iou, s.ece, s.brier);
        }
        std::printf("\n");
    }
    return 0;
}
