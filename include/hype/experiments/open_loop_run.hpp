#pragma once
/// \file
/// The open-loop evaluation that hype_evaluate runs and the Python module's hype.evaluate binds: which
/// methods a run compares (evaluation_methods), which cases a scene gives (open_loop_cases), the rows
/// of one case (evaluate_case: the log and every method, planned and scored), and the totals of a table
/// cell (open_loop_totals). The tools write these rows as CSV and tables; the Python module returns
/// them as arrays; both get the same numbers because both call these functions.

#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/eval/metrics.hpp"
#include "hype/experiments/methods.hpp"
#include "hype/planner/method.hpp"
#include "hype/planner/planner.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// Which methods an open-loop run compares (hype_evaluate's options of the same names).
struct evaluation_method_options {
    bool baselines = true;          ///< the paper's comparison and PDM-Closed; false: HYPE and its oracle variants only
    bool ablations = false;         ///< method_set::ablations
    bool oracle_ablations = false;  ///< method_set::ablations with the oracle occupancy
    std::filesystem::path learned;  ///< a folder of trained weights: method_set::learned of it; empty: none
};

/// The methods of an open-loop run from configuration `cfg`, in the order of the tables: hype,
/// proposal-only, tree-search, constant-velocity, idm-lane-following (with baselines), hype-oracle,
/// hype-scored, hype-scored-oracle, pdm-closed (with baselines), then the ablations, the oracle
/// ablations and the learned methods asked for. Throws hype::invalid_argument when `opt.learned` holds
/// no trained weights, and what the methods' constructors throw.
[[nodiscard]] inline std::vector<std::unique_ptr<planning_method>> evaluation_methods(const planner_config& cfg,
                                                                                     const evaluation_method_options& opt) {
    std::vector<std::unique_ptr<planning_method>> methods;
    for (auto& m : method_set::paper(cfg, true).methods)
        if (opt.baselines || m->name() == "hype") methods.push_back(std::move(m));
    for (const char* name : {"hype-oracle", "hype-scored", "hype-scored-oracle"}) methods.push_back(make_method(name, cfg));
    if (opt.baselines) methods.push_back(make_method("pdm-closed", cfg));
    if (opt.ablations)
        for (auto& m : method_set::ablations(cfg).methods) methods.push_back(std::move(m));
    if (opt.oracle_ablations)
        for (auto& m : method_set::ablations(cfg, true).methods) methods.push_back(std::move(m));
    if (!opt.learned.empty()) {
        method_set ls = method_set::learned(cfg, opt.learned);
        if (ls.methods.empty()) throw invalid_argument("no trained weights in " + opt.learned.string());
        for (auto& m : ls.methods) methods.push_back(std::move(m));
    }
    return methods;
}

/// Keeps of `methods` those named in `names` (in their order in `methods`); all of them when `names` is
/// empty. A name that is not among them throws hype::invalid_argument naming it and the methods there are.
inline void keep_methods(std::vector<std::unique_ptr<planning_method>>& methods, std::span<const std::string> names) {
    if (names.empty()) return;
    std::string known;
    for (const auto& m : methods) known += " " + m->name();
    for (const std::string& want : names)
        if (std::none_of(methods.begin(), methods.end(), [&](const auto& m) { return m->name() == want; }))
            throw invalid_argument("no method " + want + " in this run (it has:" + known + ")");
    std::erase_if(methods, [&](const auto& m) { return std::find(names.begin(), names.end(), m->name()) == names.end(); });
}

/// One open-loop case: the ego (an index into the agents of scene `scene`, an index into the caller's
/// list of scenes) planning at `step`.
struct open_loop_case_ref {
    std::size_t scene = 0;
    std::size_t ego = 0;
    int step = 0;
};

/// The open-loop cases of scene `sc` (index `scene_index` in the caller's list): every agent that can be
/// an ego (can_be_ego) at every `stride`-th step with 1 s of history and 3 s of future
/// (planning_steps(sc, ego, 10, 30, stride)), agent by agent; with `max_cases` > 0 at most that many,
/// spread evenly over the list (case k * n / max_cases for k below max_cases).
[[nodiscard]] inline std::vector<open_loop_case_ref> open_loop_cases(const scene& sc, std::size_t scene_index, int stride,
                                                                    std::size_t max_cases = 0) {
    std::vector<open_loop_case_ref> all;
    for (std::size_t e = 0; e < sc.agents.size(); ++e)
        if (can_be_ego(sc.agents[e]))
            for (int step : planning_steps(sc, e, 10, 30, stride)) all.push_back({scene_index, e, step});
    const std::size_t n = all.size(), keep = max_cases ? std::min(n, max_cases) : n;
    if (keep == n) return all;
    std::vector<open_loop_case_ref> out;
    out.reserve(keep);
    for (std::size_t k = 0; k < keep; ++k) out.push_back(all[k * n / keep]);
    return out;
}

/// What one method did in one case: its metrics, stage times and plan cost, or, when it could not plan
/// the case (it threw hype::invalid_argument), the message.
struct open_loop_row {
    std::string method;
    std::optional<open_loop_metrics> metrics;  ///< empty: the method failed (error says why)
    stage_timings timings;
    double cost = std::numeric_limits<double>::quiet_NaN();  ///< the plan's cost (NaN for methods without one)
    std::string error;
};

/// The rows of one case (`pc` of scene `sc`, `ego` its ego's index): first "log-replay", the logged
/// future scored as a plan (its collisions are overlaps in the recording), then one row per method in
/// order. Each method is reset (every open-loop case stands alone), plans along the ego's logged route
/// and is scored by evaluate_open_loop. A method that throws hype::invalid_argument gets a row with the
/// message; any other exception propagates.
[[nodiscard]] inline std::vector<open_loop_row> evaluate_case(const scene& sc, std::size_t ego, const planning_case& pc,
                                                              std::span<const std::unique_ptr<planning_method>> methods) {
    std::vector<open_loop_row> rows;
    rows.reserve(methods.size() + 1);
    const route rt = logged_route(pc);
    std::vector<pose2> logged{pc.current().pose()};
    for (const auto& s : pc.future) logged.push_back(s.pose());
    rows.push_back({"log-replay", evaluate_open_loop(pc, logged), {}, std::numeric_limits<double>::quiet_NaN(), {}});
    for (const auto& mp : methods) {
        planning_method& m = *mp;
        open_loop_row row;
        row.method = m.name();
        try {
            m.reset(sc, ego);
            const method_output out = m.plan(pc, rt);
            row.metrics = evaluate_open_loop(pc, world_poses(out.plan, pc.ego_frame));
            row.timings = out.timings;
            row.cost = out.cost;
        } catch (const invalid_argument& e) {
            row.error = e.what();
        }
        rows.push_back(std::move(row));
    }
    return rows;
}

/// A cell of the open-loop tables (one group of cases and one method): the metric sums, the stage
/// times summed over the cases, and the cases the method failed.
struct open_loop_totals {
    metric_summary metrics;
    stage_timings time;  ///< sums, s
    std::size_t failures = 0;

    void add(const open_loop_row& r) {
        if (!r.metrics) {
            ++failures;
            return;
        }
        metrics.add(*r.metrics);
        time.proposal += r.timings.proposal;
        time.rasterization += r.timings.rasterization;
        time.occupancy += r.timings.occupancy;
        time.mcts += r.timings.mcts;
        time.total += r.timings.total;
    }
    /// Mean total planning time per scored case, ms.
    [[nodiscard]] double mean_total_ms() const noexcept {
        return 1e3 * time.total / (metrics.cases ? static_cast<double>(metrics.cases) : 1.0);
    }
};

/// The collision classes of a case in one cell, e.g. "active_front;active_rear*" (* marks a collision
/// the recording has too).
[[nodiscard]] inline std::string collision_classes(const open_loop_metrics& m) {
    std::string out;
    for (const auto& e : m.collisions) {
        if (!out.empty()) out += ';';
        out += to_string(e.type);
        if (e.in_recording) out += '*';
    }
    return out;
}

}  // namespace hype
