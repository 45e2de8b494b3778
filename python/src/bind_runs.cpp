// Python bindings of the tools' runs: the open-loop evaluation (hype_evaluate) and the closed loop
// (hype_simulate), over folders of CommonRoad files. They call the code the tools call
// (hype/experiments/open_loop_run.hpp, closed_loop_run.hpp, hype/io/scene_files.hpp), so the numbers
// are the tools' own; the package's hype.evaluate and hype.simulate (python/hype/__init__.py) wrap them
// with a progress display.

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <Python.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <hype/core/error.hpp>
#include <hype/experiments/closed_loop_run.hpp>
#include <hype/experiments/methods.hpp>
#include <hype/experiments/open_loop_run.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/io/scene_files.hpp>
#include <hype/planner/planner.hpp>
#include <hype/sim/episode.hpp>
#include <hype/sim/simulator.hpp>

#include "common.hpp"

namespace hype::python {

namespace {

// Columns of a result table, filled row by row and handed to Python as numpy arrays (strings as numpy
// str arrays), in the order they were declared.
class columns {
public:
    std::vector<double>& real(const std::string& name) { return at(reals_, name); }
    std::vector<std::int64_t>& whole(const std::string& name) { return at(wholes_, name); }
    std::vector<bool>& flag(const std::string& name) { return at(flags_, name); }
    std::vector<std::string>& text(const std::string& name) { return at(texts_, name); }

    [[nodiscard]] py::dict to_python() const {
        const py::object np_array = py::module_::import("numpy").attr("array");
        py::dict d;
        for (const std::string& name : order_) {
            if (auto it = reals_.find(name); it != reals_.end()) {
                d[name.c_str()] = py::array_t<double>(static_cast<py::ssize_t>(it->second.size()), it->second.data());
            } else if (auto iw = wholes_.find(name); iw != wholes_.end()) {
                d[name.c_str()] = py::array_t<std::int64_t>(static_cast<py::ssize_t>(iw->second.size()), iw->second.data());
            } else if (auto ib = flags_.find(name); ib != flags_.end()) {
                py::array_t<bool> a(static_cast<py::ssize_t>(ib->second.size()));
                auto m = a.mutable_unchecked<1>();
                for (std::size_t i = 0; i < ib->second.size(); ++i) m(static_cast<py::ssize_t>(i)) = ib->second[i];
                d[name.c_str()] = a;
            } else {
                const std::vector<std::string>& v = texts_.at(name);
                py::list l;
                for (const std::string& s : v) l.append(py::str(s));
                d[name.c_str()] = np_array(l, py::arg("dtype") = "str");
            }
        }
        return d;
    }

private:
    template <class M>
    typename M::mapped_type& at(M& map, const std::string& name) {
        if (!map.count(name)) order_.push_back(name);
        return map[name];
    }
    std::vector<std::string> order_;
    std::map<std::string, std::vector<double>> reals_;
    std::map<std::string, std::vector<std::int64_t>> wholes_;
    std::map<std::string, std::vector<bool>> flags_;
    std::map<std::string, std::vector<std::string>> texts_;
};

// The files of `paths`, as the tools take them: a folder's CommonRoad files (hype::io::list_commonroad_files),
// a file as it is. A path that does not exist raises FileNotFoundError. Called with the GIL held.
std::vector<std::filesystem::path> input_files(const std::vector<std::filesystem::path>& paths) {
    std::vector<std::filesystem::path> out;
    for (const auto& p : paths) {
        std::error_code ec;
        if (std::filesystem::is_directory(p, ec)) {
            for (const auto& f : io::list_commonroad_files(p)) out.push_back(f);
        } else if (std::filesystem::exists(p, ec)) {
            out.push_back(p);
        } else {
            PyErr_SetString(PyExc_FileNotFoundError, (p.string() + " does not exist").c_str());
            throw py::error_already_set();
        }
    }
    return out;
}

// The scenes of `files` (hype::io::read_planning_scene, at the planner's step), with their files and
// sites; a file that cannot be read is listed in `skipped` (file, message), or with `strict` rethrown.
struct scene_set {
    std::vector<scene> scenes;
    std::vector<std::filesystem::path> files;
    std::vector<std::string> sites;
    py::list skipped;
};

scene_set read_scenes(const std::vector<std::filesystem::path>& files, bool strict) {
    scene_set s;
    for (const auto& f : files) {
        try {
            io::planning_scene_file r = [&] {
                py::gil_scoped_release release;
                return io::read_planning_scene(f, planner_time_step);
            }();
            s.scenes.push_back(std::move(r.sc));
            s.files.push_back(f);
            s.sites.push_back(io::site_of_file(f));
        } catch (const std::exception& e) {
            if (strict) throw;
            py::dict d;
            d["file"] = f.string();
            d["error"] = std::string(e.what());
            s.skipped.append(d);
        }
    }
    return s;
}

// The groups of a run's tables: its sites in order, then "all".
std::vector<std::string> table_groups(const std::vector<std::string>& sites) {
    std::set<std::string> names(sites.begin(), sites.end());
    std::vector<std::string> groups(names.begin(), names.end());
    groups.push_back("all");
    return groups;
}

// Reports progress to `progress(done, total, label)` (None: nothing), taking the GIL for the call, and
// lets a pending KeyboardInterrupt (or whatever the callable raises) end the run.
void report_progress(const py::object& progress, std::size_t done, std::size_t total, const std::string& label) {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (!progress.is_none()) progress(done, total, label);
}

planner_config run_config(const std::optional<planner_config>& config, const std::string& preset, const std::optional<std::uint64_t>& seed,
                          const std::optional<unsigned>& threads) {
    planner_config cfg = config ? *config : planner_config::preset(preset);
    if (seed) cfg.seed = *seed;
    if (threads) cfg.threads = *threads;
    cfg.validate();
    return cfg;
}

py::dict evaluate(const std::vector<std::filesystem::path>& paths, const std::vector<std::string>& method_names,
                  const std::optional<planner_config>& config, bool paper, const std::optional<std::uint64_t>& seed,
                  const std::optional<unsigned>& threads, int stride, std::size_t max_cases, std::size_t max_cases_per_file,
                  bool baselines, bool ablations, bool oracle_ablations, const std::optional<std::filesystem::path>& learned,
                  bool strict, const py::object& progress) {
    if (stride < 1 || stride > 1000) throw invalid_argument("evaluate: stride must be in [1, 1000], got " + std::to_string(stride));
    if (paper && config) throw invalid_argument("evaluate: give config or paper=True, not both");
    const planner_config cfg = run_config(config, paper ? "paper" : "hype", seed, threads);
    std::vector<std::unique_ptr<planning_method>> methods =
        evaluation_methods(cfg, {baselines, ablations, oracle_ablations, learned ? *learned : std::filesystem::path{}});
    keep_methods(methods, method_names);

    scene_set in = read_scenes(input_files(paths), strict);
    std::vector<open_loop_case_ref> cases;
    for (std::size_t f = 0; f < in.scenes.size(); ++f)
        for (const open_loop_case_ref& c : open_loop_cases(in.scenes[f], f, stride, max_cases_per_file)) cases.push_back(c);
    if (max_cases && cases.size() > max_cases) cases.resize(max_cases);

    columns rows, failures;
    std::map<std::string, std::map<std::string, open_loop_totals>> totals;  // group -> method
    {
        py::gil_scoped_release release;
        for (std::size_t ci = 0; ci < cases.size(); ++ci) {
            const open_loop_case_ref& cr = cases[ci];
            const scene& sc = in.scenes[cr.scene];
            const std::string& site = in.sites[cr.scene];
            report_progress(progress, ci, cases.size(), sc.id);
            const planning_case pc = make_case(sc, cr.ego, cr.step);
            for (const open_loop_row& row : evaluate_case(sc, cr.ego, pc, methods)) {
                for (const std::string& g : {site, std::string("all")}) totals[g][row.method].add(row);
                columns& out = row.metrics ? rows : failures;
                out.text("scene").push_back(sc.id);
                out.text("site").push_back(site);
                out.whole("ego").push_back(sc.agents[cr.ego].id);
                out.whole("step").push_back(cr.step);
                out.text("method").push_back(row.method);
                if (!row.metrics) {
                    out.text("error").push_back(row.error);
                    continue;
                }
                const open_loop_metrics& m = *row.metrics;
                out.flag("collision").push_back(m.collision);
                out.flag("at_fault_collision").push_back(m.at_fault_collision);
                out.flag("recorded_collision").push_back(m.recorded_collision);
                out.whole("first_collision_step").push_back(m.first_collision_step);
                out.whole("first_at_fault_step").push_back(m.first_at_fault_step);
                out.text("collision_classes").push_back(collision_classes(m));
                out.real("off_road").push_back(m.off_road);
                out.real("progress").push_back(m.progress);
                out.real("planned_progress_m").push_back(m.planned_progress);
                out.real("logged_progress_m").push_back(m.logged_progress);
                out.real("ade_m").push_back(m.ade);
                out.real("fde_m").push_back(m.fde);
                out.real("cost").push_back(row.cost);
                out.real("proposal_s").push_back(row.timings.proposal);
                out.real("rasterization_s").push_back(row.timings.rasterization);
                out.real("occupancy_s").push_back(row.timings.occupancy);
                out.real("mcts_s").push_back(row.timings.mcts);
                out.real("total_s").push_back(row.timings.total);
            }
        }
        report_progress(progress, cases.size(), cases.size(), "");
    }

    // The summary, as hype_evaluate's --summary-csv: per group (each site, then "all") and method.
    const std::vector<std::string> groups = table_groups(in.sites);
    std::vector<std::string> order{"log-replay"};
    for (const auto& m : methods) order.push_back(m->name());
    columns summary;
    for (const std::string& g : groups)
        for (const std::string& name : order) {
            auto it = totals[g].find(name);
            if (it == totals[g].end()) continue;
            const open_loop_totals& t = it->second;
            const metric_summary& ms = t.metrics;
            const auto& b = ms.by_type;
            summary.text("group").push_back(g);
            summary.text("method").push_back(name);
            summary.whole("cases").push_back(static_cast<std::int64_t>(ms.cases));
            summary.real("collision_rate").push_back(ms.collision_rate());
            summary.real("at_fault_rate").push_back(ms.at_fault_rate());
            summary.real("recorded_rate").push_back(ms.recorded_rate());
            summary.whole("active_front").push_back(static_cast<std::int64_t>(b[3]));
            summary.whole("active_lateral").push_back(static_cast<std::int64_t>(b[4]));
            summary.whole("active_rear").push_back(static_cast<std::int64_t>(b[2]));
            summary.whole("stopped_ego").push_back(static_cast<std::int64_t>(b[0]));
            summary.whole("stopped_track").push_back(static_cast<std::int64_t>(b[1]));
            summary.real("off_road").push_back(ms.mean_off_road());
            summary.real("progress").push_back(ms.mean_progress());
            summary.real("ade_m").push_back(ms.mean_ade());
            summary.real("fde_m").push_back(ms.mean_fde());
            summary.real("total_ms").push_back(t.mean_total_ms());
            summary.whole("failures").push_back(static_cast<std::int64_t>(t.failures));
        }
    py::dict out;
    out["cases"] = rows.to_python();
    out["failures"] = failures.to_python();
    out["summary"] = summary.to_python();
    out["skipped"] = in.skipped;
    return out;
}

py::dict simulate(const std::vector<std::filesystem::path>& paths, const std::vector<std::string>& method_names,
                  const std::vector<std::string>& mode_names, const std::optional<planner_config>& config,
                  const closed_loop_run_options& run, std::size_t max_episodes, const std::filesystem::path& models, bool strict,
                  const py::object& progress) {
    if (method_names.empty()) throw invalid_argument("simulate: no methods");
    if (mode_names.empty()) throw invalid_argument("simulate: no modes");
    std::vector<sim::traffic_mode> modes;
    for (const std::string& md : mode_names) {
        if (md == "non-reactive")
            modes.push_back(sim::traffic_mode::non_reactive);
        else if (md == "reactive")
            modes.push_back(sim::traffic_mode::reactive);
        else
            throw invalid_argument("simulate: mode must be 'non-reactive' or 'reactive', got '" + md + "'");
    }
    const bool reactive = std::find(modes.begin(), modes.end(), sim::traffic_mode::reactive) != modes.end();
    const planner_config cfg = run_config(config, "hype", std::nullopt, std::nullopt);
    std::vector<std::unique_ptr<planning_method>> methods;
    for (const std::string& name : method_names) {
        if (reactive && name.find("oracle") != std::string::npos)
            throw invalid_argument("simulate: " + name + ": the oracle reads the log's future, which is the truth only in non-reactive traffic");
        std::unique_ptr<planning_method> m = make_method(name, cfg, models);
        if (!m) throw invalid_argument("simulate: unknown method " + name + " (or its trained weights are not in " + models.string() + ")");
        methods.push_back(std::move(m));
    }
    const sim::simulation_config sim_cfg = closed_loop_setup(run, planner_time_step);
    sim_cfg.validate();
    sim::simulator simulator(sim_cfg);

    scene_set in = read_scenes(input_files(paths), strict);
    struct job {
        std::size_t scene;
        sim::episode ep;
    };
    std::vector<job> jobs;
    for (std::size_t f = 0; f < in.scenes.size(); ++f)
        for (const sim::episode& ep : sim::find_episodes(in.scenes[f], sim_cfg.rule)) jobs.push_back({f, ep});
    if (max_episodes > 0 && jobs.size() > max_episodes) jobs.resize(max_episodes);

    columns rows;
    std::map<std::string, std::map<std::string, std::map<std::string, closed_loop_totals>>> totals;  // mode -> group -> method
    {
        py::gil_scoped_release release;
        for (std::size_t j = 0; j < jobs.size(); ++j) {
            const job& jb = jobs[j];
            const scene& sc = in.scenes[jb.scene];
            const std::string& site = in.sites[jb.scene];
            report_progress(progress, j, jobs.size(), sc.id + " ego " + std::to_string(sc.agents[jb.ep.ego].id));
            for (auto& m : methods)
                for (const sim::traffic_mode mode : modes) {
                    const sim::episode_result r = simulator.run(sc, jb.ep, *m, mode);
                    const std::string md = sim::to_string(mode);
                    for (const std::string& g : {site, std::string("all")}) totals[md][g][r.method].add(r);
                    const closed_loop_report& rep = r.report;
                    const double steps = static_cast<double>(std::max<std::size_t>(1, simulated_steps(r)));
                    rows.text("file").push_back(in.files[jb.scene].filename().string());
                    rows.text("site").push_back(site);
                    rows.text("scene").push_back(sc.id);
                    rows.whole("ego").push_back(r.ego_id);
                    rows.whole("start_step").push_back(jb.ep.start_step);
                    rows.whole("steps").push_back(jb.ep.steps);
                    rows.text("method").push_back(r.method);
                    rows.text("mode").push_back(md);
                    rows.flag("failed").push_back(r.failed);
                    rows.real("score").push_back(episode_score(r));
                    rows.flag("at_fault_collision").push_back(episode_at_fault(r));
                    rows.real("no_ego_at_fault_collisions").push_back(rep.collisions.score);
                    rows.real("drivable_area_compliance").push_back(rep.drivable_area.score);
                    rows.real("ego_is_making_progress").push_back(rep.making_progress);
                    rows.real("driving_direction_compliance").push_back(rep.driving_direction.score);
                    rows.real("ego_progress_along_expert_route").push_back(rep.progress.ratio);
                    rows.real("time_to_collision_within_bound").push_back(rep.ttc.score);
                    rows.real("speed_limit_compliance").push_back(rep.speed_limit.score);
                    rows.real("ego_is_comfortable").push_back(rep.comfort.score);
                    rows.real("planner_ms_per_step").push_back(1e3 * r.planner_s / steps);
                    rows.real("simulator_ms_per_step").push_back(1e3 * r.simulator_s / steps);
                    rows.text("error").push_back(r.error);
                }
        }
        report_progress(progress, jobs.size(), jobs.size(), "");
    }

    // The tables of hype_simulate: per mode, group (each site, then "all") and method.
    const std::vector<std::string> groups = table_groups(in.sites);
    columns summary;
    for (const auto& [md, by_group] : totals)
        for (const std::string& g : groups) {
            auto ig = by_group.find(g);
            if (ig == by_group.end()) continue;
            for (const auto& m : methods) {
                auto it = ig->second.find(m->name());
                if (it == ig->second.end()) continue;
                const closed_loop_totals& t = it->second;
                summary.text("mode").push_back(md);
                summary.text("group").push_back(g);
                summary.text("method").push_back(m->name());
                summary.whole("episodes").push_back(static_cast<std::int64_t>(t.episodes()));
                summary.whole("failed").push_back(static_cast<std::int64_t>(t.failed));
                const double nan = std::numeric_limits<double>::quiet_NaN();
                const std::optional<closed_loop_summary> s =
                    t.reports.empty() ? std::nullopt : std::optional<closed_loop_summary>(summarize_closed_loop(t.reports));
                summary.real("score").push_back(s ? s->score : nan);
                summary.real("at_fault").push_back(s ? t.at_fault_share() : nan);
                summary.real("no_ego_at_fault_collisions").push_back(s ? s->collisions : nan);
                summary.real("drivable_area_compliance").push_back(s ? s->drivable_area : nan);
                summary.real("ego_is_making_progress").push_back(s ? s->making_progress : nan);
                summary.real("driving_direction_compliance").push_back(s ? s->driving_direction : nan);
                summary.real("ego_progress_along_expert_route").push_back(s ? s->progress : nan);
                summary.real("time_to_collision_within_bound").push_back(s ? s->ttc : nan);
                summary.real("speed_limit_compliance").push_back(s ? s->speed_limit : nan);
                summary.real("ego_is_comfortable").push_back(s ? s->comfort : nan);
                summary.real("planner_ms_per_step").push_back(t.planner_ms_per_step());
                summary.real("simulator_ms_per_step").push_back(t.simulator_ms_per_step());
            }
        }
    py::dict out;
    out["episodes"] = rows.to_python();
    out["summary"] = summary.to_python();
    out["skipped"] = in.skipped;
    return out;
}

}  // namespace

void bind_runs(py::module_& m) {
    m.def("_evaluate", &evaluate, py::arg("paths"), py::arg("methods"), py::arg("config"), py::arg("paper"), py::arg("seed"),
          py::arg("threads"), py::arg("stride"), py::arg("max_cases"), py::arg("max_cases_per_file"), py::arg("baselines"),
          py::arg("ablations"), py::arg("oracle_ablations"), py::arg("learned"), py::arg("strict"), py::arg("progress"),
          "hype_evaluate's run (use hype.evaluate).");
    m.def(
        "_simulate",
        [](const std::vector<std::filesystem::path>& paths, const std::vector<std::string>& methods,
           const std::vector<std::string>& modes, const std::optional<planner_config>& config, double history_s,
           double min_episode_s, double max_episode_s, double step_deadline_s, std::size_t max_episodes,
           const std::filesystem::path& models, bool strict, const py::object& progress) {
            closed_loop_run_options run;
            run.history_s = history_s;
            run.min_episode_s = min_episode_s;
            run.max_episode_s = max_episode_s;
            run.step_deadline_s = step_deadline_s;
            return simulate(paths, methods, modes, config, run, max_episodes, models, strict, progress);
        },
        py::arg("paths"), py::arg("methods"), py::arg("modes"), py::arg("config"), py::arg("history_s"), py::arg("min_episode_s"),
        py::arg("max_episode_s"), py::arg("step_deadline_s"), py::arg("max_episodes"), py::arg("models"), py::arg("strict"),
        py::arg("progress"), "hype_simulate's run (use hype.simulate).");
}

}  // namespace hype::python
