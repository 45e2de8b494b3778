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
//   hype_predict [DIR_OR_FILE ...] [--stride N] [--max-cases N] [--downsample F] [--split FILE --part NAME]
//                [--proposal-weights FILE] [--unet-weights FILE] [--quiet]        (default: the bundled scenes)
//
// --split/--part keep the files of one list of a split file (tools/train/split.json; by file stem, name
// or scenario id). --proposal-weights adds the proposal network (hype::proposal_net_model) at K = 1, 3,
// 6 as far as it has modes; --unet-weights the U-Net (hype::unet_occupancy) conditioned on the logged
// ego future: the trained networks scored on the anchors' cases.
//
// --downsample F scores the occupancy on cells F times larger (truth and prediction max-pooled by F, as
// hype_export pools the U-Net's targets; 4: the `realtime` U-Net's 1 m output).
//
// Scoring arrays (any model's output, e.g. from Python) with the same metrics, printed as JSON:
//
//   hype_predict --score FILE.safetensors
//
// FILE holds "proposals" F32 [B, K, T, 2] (positions at future steps 1..T, ego frame), "scores" [B, K]
// and "truth" [B, T, 2]; and/or "occupancy" F32 [B, T, H, W] (probabilities) with "target" [B, T, H, W]
// (occupied where >= 0.5). Proposals are scored at K = 1, 3, 6 where K allows (hype::score_proposals,
// means over B), occupancy per step and as the mean over steps (hype::occupancy_metrics).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include <hype/eval/prediction.hpp>
#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/nn/safetensors.hpp>
#include <hype/models/oracle_occupancy.hpp>
#include <hype/planner/network_planner.hpp>

#include "cli.hpp"
#include "inputs.hpp"
#include "progress.hpp"
#include "score.hpp"

namespace {

hype_tools::command_line& command() {
    static hype_tools::command_line cl(
        "hype_predict", "hype_predict: prediction metrics of the proposal and occupancy models on CommonRoad files (docs/training.md)",
        "A file that cannot be read is reported and skipped, and the exit code is then 1 (--strict: stop at it).\n"
        "hype_predict --score FILE.safetensors scores arrays of any model (\"proposals\" [B, K, T, 2], \"scores\" [B, K],\n"
        "\"truth\" [B, T, 2]; \"occupancy\" and \"target\" [B, T, H, W]) and prints the metrics as JSON.");
    return cl;
}

[[noreturn]] void usage(const std::string& msg) { command().fail(msg); }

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

// --score: the metrics of the arrays of a safetensors file (score_arrays, tools/score.hpp), as JSON on
// stdout.
int score_file(const std::filesystem::path& path) {
    try {
        const nlohmann::ordered_json out = hype_tools::score_arrays(hype::nn::safetensors_file::read(path));
        fmt::print("{}\n", out.dump());
    } catch (const std::exception& e) {
        fmt::print(stderr, "hype_predict: {}\n", e.what());
        return 1;
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::filesystem::path> inputs;
    std::filesystem::path split_file, proposal_weights, unet_weights, score;
    std::string part;
    int stride = 10;
    std::size_t max_cases = 0, downsample = 1;
    bool quiet = false, strict = false;
    {
        hype_tools::command_line& cl = command();
        CLI::App& app = cl.app();
        cl.add_inputs(inputs, "folders of CommonRoad files, or files (default: the bundled scenes)");
        cl.add_whole("--stride", stride, 1, 1000, "steps between planning times (default 10)");
        cl.add_max_cases(max_cases, "cases");
        cl.add_whole("--downsample", downsample, 1, 4, "score the occupancy on cells F times larger (1, 2 or 4; default 1)");
        cl.add_split(split_file, part);
        app.add_option("--proposal-weights", proposal_weights, "also the proposal network of FILE at K = 1, 3, 6")->type_name("FILE");
        app.add_option("--unet-weights", unet_weights, "also the U-Net of FILE, conditioned on the logged ego future")->type_name("FILE");
        app.add_option("--score", score, "score the arrays of FILE (alone: no other argument)")->type_name("FILE.safetensors");
        cl.add_strict_quiet(strict, quiet);
        cl.parse(argc, argv);
        if (!score.empty()) {
            if (argc != 3 && !(argc == 2 && std::string(argv[1]).starts_with("--score="))) usage("--score FILE takes no other argument");
            return score_file(score);
        }
    }
    if (downsample == 3) usage("--downsample must be 1, 2 or 4");
    if (inputs.empty()) inputs.emplace_back(HYPE_DATA_DIR "/commonroad");
    const std::vector<std::filesystem::path> files = hype_tools::files_of(inputs, "hype_predict");
    std::set<std::string> wanted, matched;
    if (!split_file.empty()) wanted = hype_tools::split_part(split_file, part, "hype_predict");

    const hype::input_layout layout{};
    const std::size_t steps = 30;
    hype::occupancy_context ctx;
    ctx.grid = layout.grid;
    ctx.steps = steps;
    ctx.dt = 0.1;
    std::vector<proposal_row> props{{"lane-following", 1}, {"lane-following", 3}, {"idm-lane-following", 1}, {"constant-velocity", 1}};
    std::vector<std::string> occ_names = {"constant-velocity (conditioned on the logged ego)", "constant-velocity (unconditioned)",
                                          "frozen", "truth (check)"};
    // The reference networks from weight files: the proposal network at K = 1, 3, 6 (as many as it
    // has modes), the U-Net conditioned on the logged ego future.
    std::optional<hype::proposal_net_model> net;
    std::optional<hype::unet_occupancy> unet;
    std::size_t net_row = 0, net_modes = 0;
    try {
        if (!proposal_weights.empty()) {
            net.emplace(hype::make_proposal_net_model(proposal_weights));
            net_modes = net->network().config().modes;
            if (net->network().config().future_steps < steps)
                usage("the proposal network predicts " + std::to_string(net->network().config().future_steps) + " steps, 30 are scored");
            net_row = props.size();
            for (std::size_t k : {std::size_t{1}, std::size_t{3}, std::size_t{6}})
                if (k <= net_modes) props.push_back({"proposal-net", k});
        }
        if (!unet_weights.empty()) {
            const hype::unet_weights uw = hype::read_unet_weights(unet_weights);
            hype::planner_config fit;  // the planner's layout, and a horizon of the steps scored
            fit.layout = layout;
            fit.search.horizon = steps;
            try {
                hype::check_unet_config(fit, uw.config);
            } catch (const hype::invalid_argument& e) {
                usage(std::string("the U-Net's channels do not fit the planner's layout (26 inputs, 30 ego and 30 output channels): ") +
                      e.what());
            }
            unet.emplace(uw.config, uw.file, 1u);
            const auto& uc = unet->config();
            occ_names.push_back(uc.conditioned ? "U-Net (conditioned on the logged ego)" : "U-Net (unconditioned)");
        }
    } catch (const std::exception& e) {
        fmt::print(stderr, "hype_predict: {}\n", e.what());
        return 2;
    }
    std::vector<hype::occupancy_metrics> occ(occ_names.size(), hype::occupancy_metrics(steps));
    hype::raster_tensor x = unet ? hype::make_input_tensor(layout) : hype::raster_tensor{};
    hype::raster_tensor e_raster = unet ? hype::make_proposal_tensor(layout) : hype::raster_tensor{};
    std::vector<hype::pose2> logged_poses(steps);
    hype::lane_following_proposals lane;
    hype::lane_following_proposals idm(hype::idm_lane_following_config());
    hype::constant_velocity_method cv_method(steps, 0.1);
    hype::constant_velocity_config cond_cfg, plain_cfg;
    plain_cfg.ego_conditioned = false;
    hype::constant_velocity_occupancy cond(cond_cfg), plain(plain_cfg);
    hype::oracle_occupancy truth_model;
    frozen_occupancy frozen;
    hype::occupancy_volume truth(ctx.grid, steps), pred(ctx.grid, steps);
    const std::size_t H = static_cast<std::size_t>(ctx.grid.rows), W = static_cast<std::size_t>(ctx.grid.cols);
    std::vector<float> truth_pooled(steps * H * W), pred_pooled(steps * H * W);
    std::size_t cases = 0, unreadable = 0, skipped = 0;
    hype_tools::progress_bar bar(files.size(), !quiet);
    for (std::size_t fi = 0; fi < files.size(); ++fi) {
        const std::filesystem::path& f = files[fi];
        bar.update(fi, f.filename().string());
        hype::scene sc;
        try {
            sc = hype_tools::read_scene("hype_predict", f);
        } catch (const std::exception& e) {
            if (hype_tools::stop_at_unreadable("hype_predict", f, e, strict)) return 1;
            ++unreadable;
            continue;
        }
        if (!wanted.empty()) {  // with a split: the file's stem, name or scenario id must be on the list
            const std::string n = hype_tools::split_name(wanted, f, sc.id);
            if (n.empty()) continue;
            matched.insert(n);
        }
        for (std::size_t e = 0; e < sc.agents.size() && (!max_cases || cases < max_cases); ++e) {
            if (!hype::can_be_ego(sc.agents[e])) continue;  // a pedestrian, a cyclist, a static obstacle
            for (int step : hype::planning_steps(sc, e, 10, static_cast<int>(steps), stride)) {
                if (max_cases && cases >= max_cases) break;
                try {
                    const hype::planning_case pc = hype::make_case(sc, e, step);
                    const hype::route rt = hype::logged_route(pc);
                    // The logged ego future in the ego frame: the truth of the proposals, and the proposal
                    // the occupancy models are conditioned on.
                    hype::proposal logged;
                    logged.score = 1.0;
                    logged.traj = hype::logged_future_trajectory(pc, {steps, 0.1, true});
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
                    if (net) {
                        const auto ps = net->propose(pc, rt, net_modes);
                        for (std::size_t r = net_row; r < props.size(); ++r) score(ps, {r});
                    }
                    // Occupancy: the truth, and each model conditioned on the logged ego future.
                    ctx.scene_case = &pc;
                    truth.clear();
                    truth_model.predict(ctx, logged, nullptr, truth);
                    // At the grid's resolution, or both max-pooled by --downsample (the U-Net's output cells).
                    if (downsample > 1) hype::nn::max_pool2d(truth.data().data(), steps, H, W, downsample, truth_pooled.data());
                    auto add = [&](hype::occupancy_metrics& m, const hype::occupancy_volume& v) {
                        if (downsample == 1) {
                            for (std::size_t t = 1; t <= steps; ++t) m.add(t, v.step(t), truth.step(t));
                            return;
                        }
                        hype::nn::max_pool2d(v.data().data(), steps, H, W, downsample, pred_pooled.data());
                        const std::size_t n = (H / downsample) * (W / downsample);
                        for (std::size_t t = 1; t <= steps; ++t)
                            m.add(t, std::span<const float>(pred_pooled).subspan((t - 1) * n, n),
                                  std::span<const float>(truth_pooled).subspan((t - 1) * n, n));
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
                    if (unet) {
                        hype::build_input(pc, layout, x);
                        for (std::size_t t = 0; t < steps; ++t) logged_poses[t] = logged.traj.states[t + 1].pose();
                        hype::build_ego_proposal(logged_poses, pc.ego_agent().length, pc.ego_agent().width, layout, e_raster);
                        ctx.inputs = &x;
                        pred.clear();
                        unet->predict(ctx, logged, &e_raster, pred);
                        ctx.inputs = nullptr;
                        add(occ[4], pred);
                    }
                    ++cases;
                } catch (const hype::invalid_argument& err) {  // a case the models refuse: reported, skipped
                    ++skipped;
                    if (!quiet) fmt::print(stderr, "{}{} ego {} step {}: {} (skipped)\n", bar.line_break(), sc.id, sc.agents[e].id, step, err.what());
                }
            }
        }
    }
    bar.finish();
    if (!wanted.empty()) hype_tools::report_unmatched(wanted, matched, part, "hype_predict");
    std::printf("Prediction metrics: %zu files (%zu unreadable), %zu cases (%zu skipped), stride %d steps, 3 s horizon, "
                "occupancy on %.2f m cells\n\n",
                files.size(), unreadable, cases, skipped, stride, ctx.grid.resolution * static_cast<double>(downsample));
    hype_tools::report_skipped("hype_predict", unreadable, files.size());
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
        std::printf("%-50s", occ_names[m].c_str());
        for (std::size_t t : {std::size_t{10}, std::size_t{20}, std::size_t{30}, std::size_t{0}}) {
            const hype::occupancy_step_metrics s = t ? occ[m].step(t) : occ[m].mean();
            std::printf(" %.3f / %.3f / %.4f / %.4f", s.pr_auc, s.soft_iou, s.ece, s.brier);
        }
        std::printf("\n");
    }
    return unreadable > 0 ? 1 : 0;
}
