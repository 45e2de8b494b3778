// Python bindings of the planner: its configuration (attributes, presets, pickling), the plug-ins (the
// rule-based ones, the shipped networks, or Python callables), plan() and its result as numpy arrays,
// the occupancy as a zero-copy view, and the open-loop metrics.

#include <pybind11/functional.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <hype/cost/grid_cost.hpp>
#include <hype/eval/metrics.hpp>
#include <hype/experiments/config_fields.hpp>
#include <hype/io/commonroad_solution.hpp>
#include <hype/models/concepts.hpp>
#include <hype/models/constant_velocity.hpp>
#include <hype/models/lane_following.hpp>
#include <hype/nn/safetensors.hpp>
#include <hype/nn/unet.hpp>
#include <hype/models/proposal_net_model.hpp>
#include <hype/models/unet_occupancy.hpp>
#include <hype/planner/network_planner.hpp>
#include <hype/planner/planner.hpp>
#include <hype/raster/inputs.hpp>

#include "common.hpp"

namespace hype::python {

namespace {

// ---------------------------------------------------------------------------------------------------
// Configuration structs: one class per field table of hype/experiments/config_fields.hpp, every field an
// attribute (the table's names and docs), and the same field list drives to_dict, pickling, equality and
// repr.

template <config_struct T>
py::class_<T> bind_config(py::module_& m) {
    using table = config_fields<T>;
    // The table's strings are literals, so data() is NUL-terminated.
    py::class_<T> cls(m, table::name.data(), table::doc.data());
    cls.def(py::init<>());
    auto names = std::make_shared<std::vector<std::string>>();
    for_each_config_field<T>([&](const auto& field) {
        cls.def_readwrite(field.name.data(), field.member, field.doc.data());
        names->emplace_back(field.name);
    });
    auto state = [names](const py::object& self) {
        py::dict d;
        for (const std::string& n : *names) d[py::str(n)] = self.attr(n.c_str());
        return d;
    };
    cls.def("to_dict", state, "The fields as a dict (nested configurations as objects).");
    cls.def(py::pickle(state, [names](const py::dict& d) {
        T t{};
        py::object o = py::cast(&t, py::return_value_policy::reference);
        for (const auto& [k, v] : d) {
            const std::string key = py::str(k);
            bool known = false;
            for (const std::string& n : *names) known = known || n == key;
            if (!known) throw invalid_argument("unpickling: unknown field '" + key + "'");
            o.attr(key.c_str()) = v;
        }
        return t;
    }));
    cls.def("__eq__", [state](const py::object& a, const py::object& b) {
        return py::type::of(a).is(py::type::of(b)) && state(a).equal(state(b));
    });
    cls.def("__repr__", [names, state](const py::object& self) {
        std::string s = std::string(py::str(py::type::of(self).attr("__name__"))) + "(";
        const py::dict d = state(self);
        bool first = true;
        for (const std::string& n : *names) {
            s += (first ? "" : ", ") + n + "=" + std::string(py::repr(d[py::str(n)]));
            first = false;
        }
        return s + ")";
    });
    return cls;
}

void bind_configs(py::module_& m) {
    // Nested configurations first, so that the attributes holding them show their Python types.
    bind_config<grid_spec>(m);
    bind_config<input_layout>(m);
    bind_config<mcts_config>(m);
    bind_config<vehicle_footprint>(m);
    bind_config<grid_cost_config>(m);
    bind_config<kinematic_bicycle_config>(m);
    bind_config<gaussian_control_noise>(m);
    py::class_<planner_config> pc = bind_config<planner_config>(m);
    pc.def_static(
        "preset",
        [](const std::string& name) { return planner_config::preset(name); },
        py::arg("name"), "A preset: 'hype' (the default: the paper plus hype's extensions) or 'paper' (the method as published).");
    pc.def("validate", &planner_config::validate, "Raises ValueError naming the first bad field.");
}

// ---------------------------------------------------------------------------------------------------
// Plug-ins behind std::function: one planner type serves the rule-based models, the networks and Python
// callables (the planner's code is the same; tests check the plans equal the C++ planner's bit for bit).

struct any_proposals {
    std::function<std::vector<proposal>(const planning_case&, const route&, std::size_t)> fn;
    [[nodiscard]] std::vector<proposal> propose(const planning_case& c, const route& r, std::size_t k) { return fn(c, r, k); }
};

struct any_occupancy {
    std::function<void(const occupancy_context&)> encode_fn;  // empty: nothing shared by the proposals
    std::function<void(const occupancy_context&, const proposal&, const raster_tensor*, occupancy_volume&)> decode_fn;
    /// A split C++ model (SplitOccupancyModel) behind the two functions, shared by them.
    template <SplitOccupancyModel M>
    [[nodiscard]] static any_occupancy of(std::shared_ptr<M> model) {
        any_occupancy o;
        o.encode_fn = [model](const occupancy_context& ctx) { model->encode(ctx); };
        o.decode_fn = [model](const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
            model->decode(ctx, p, e, out);
        };
        return o;
    }
    void encode(const occupancy_context& ctx) {
        if (encode_fn) encode_fn(ctx);
    }
    void decode(const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
        decode_fn(ctx, p, e, out);
    }
    void predict(const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
        encode(ctx);
        decode(ctx, p, e, out);
    }
};

using any_planner = planner<any_proposals, any_occupancy, fast_grid_cost>;

std::filesystem::path default_models_dir() { return package_data().models; }

py::dict grid_dict(const grid_spec& g) {
    py::dict d;
    d["rows"] = g.rows;
    d["cols"] = g.cols;
    d["resolution"] = g.resolution;
    d["x_min"] = g.x_min;
    d["y_min"] = g.y_min;
    return d;
}

// A raster as a read-only (C, H, W) float32 view, valid during the plug-in call.
py::object raster_view(const raster_tensor* t) {
    if (!t || t->empty()) return py::none();
    return readonly_view(t->data().data(), {t->channels(), t->rows(), t->cols()}, py::capsule(t, [](void*) {}));
}

class py_planner;

// A Python callable as the proposal model: called with a dict of the case's arrays, returns a
// (K', T+1, 4 or 6) float64 array of ego-frame states (x, y, heading, speed[, accel, steer]) and
// optionally (K',) scores.
std::vector<proposal> call_python_proposals(const py::object& fn, const py::object& case_obj, const planning_case& c,
                                            const route& r, std::size_t k, std::size_t horizon, double dt) {
    py::gil_scoped_acquire gil;
    py::dict in;
    in["case"] = case_obj;
    in["k"] = k;
    in["steps"] = horizon;
    in["dt"] = dt;
    in["history"] = case_obj.attr("history")("ego");
    py::array_t<double> pts({static_cast<py::ssize_t>(r.centerline.size()), py::ssize_t{2}});
    auto pv = pts.mutable_unchecked<2>();
    for (std::size_t i = 0; i < r.centerline.size(); ++i) {
        const vec2 q = c.ego_frame.to_local(r.centerline[i]);
        pv(static_cast<py::ssize_t>(i), 0) = q.x();
        pv(static_cast<py::ssize_t>(i), 1) = q.y();
    }
    in["route"] = pts;
    py::object out = fn(in);
    py::object traj = out, scores = py::none();
    if (py::isinstance<py::tuple>(out)) {
        const py::tuple t = out;
        if (t.size() != 2) throw invalid_argument("proposal model: return an array or a (trajectories, scores) pair");
        traj = t[0];
        scores = t[1];
    }
    const std::string what = "proposal model: the trajectories";
    if (!py::isinstance<py::array>(traj)) throw invalid_argument(what + " must be a numpy array");
    const py::array a = py::reinterpret_borrow<py::array>(traj);
    if (!has_dtype<double>(a)) throw invalid_argument(what + " must be float64, got " + std::string(py::str(a.dtype())));
    if (a.ndim() != 3 || a.shape(0) < 1 || a.shape(0) > static_cast<py::ssize_t>(k) ||
        a.shape(1) < static_cast<py::ssize_t>(horizon + 1) || (a.shape(2) != 4 && a.shape(2) != 6))
        throw invalid_argument(what + " must have shape (K', T+1, 4 or 6) with 1 <= K' <= " + std::to_string(k) +
                               " and T+1 >= " + std::to_string(horizon + 1) + ", got " + std::string(py::str(py::tuple(traj.attr("shape")))));
    const auto v = a.unchecked<double, 3>();
    std::vector<proposal> props(static_cast<std::size_t>(a.shape(0)));
    for (py::ssize_t i = 0; i < a.shape(0); ++i) {
        proposal& p = props[static_cast<std::size_t>(i)];
        p.traj.dt = dt;
        p.label = "python proposal " + std::to_string(i);
        p.score = 1.0 / static_cast<double>(a.shape(0));
        for (py::ssize_t t = 0; t < a.shape(1); ++t) {
            double f[6] = {0, 0, 0, 0, 0, 0};
            for (py::ssize_t j = 0; j < a.shape(2); ++j) {
                f[j] = v(i, t, j);
                if (!std::isfinite(f[j]))
                    throw invalid_argument(what + ": element (" + std::to_string(i) + ", " + std::to_string(t) + ", " +
                                           std::to_string(j) + ") is not finite");
            }
            if (f[3] < 0.0)
                throw invalid_argument(what + ": speed (" + std::to_string(i) + ", " + std::to_string(t) + ", 3) is negative");
            for (int j = 0; j < 2; ++j)
                if (!(std::abs(f[j]) < max_proposal_distance))
                    throw invalid_argument(what + ": element (" + std::to_string(i) + ", " + std::to_string(t) + ", " + std::to_string(j) +
                                           ") lies farther than 1e6 m from the ego");
            p.traj.states.push_back({f[0], f[1], f[2], f[3], f[4], f[5]});
        }
        const ego_state& s0 = p.traj.states.front();
        if (std::hypot(s0.x, s0.y) > 1.0)
            throw invalid_argument(what + ": proposal " + std::to_string(i) +
                                   " does not start at the ego (states are in the ego frame, state 0 is the ego now)");
    }
    if (!scores.is_none()) {
        if (!py::isinstance<py::array>(scores)) throw invalid_argument("proposal model: the scores must be a numpy array");
        const py::array s = py::reinterpret_borrow<py::array>(scores);
        if (!has_dtype<double>(s))
            throw invalid_argument("proposal model: the scores must be float64, got " + std::string(py::str(s.dtype())));
        if (s.ndim() != 1 || s.shape(0) != a.shape(0))
            throw invalid_argument("proposal model: the scores must have shape (" + std::to_string(a.shape(0)) + ",)");
        const auto sv = s.unchecked<double, 1>();
        for (py::ssize_t i = 0; i < s.shape(0); ++i) {
            if (!std::isfinite(sv(i))) throw invalid_argument("proposal model: score " + std::to_string(i) + " is not finite");
            props[static_cast<std::size_t>(i)].score = sv(i);
        }
    }
    return props;
}

// A Python callable as the occupancy model: called with a dict (the proposal, the rasters X and E as
// read-only views, the grid, steps, dt, the case), returns a (T, H, W) float32 array in [0, 1].
void call_python_occupancy(const py::object& fn, const py::object& case_obj, const occupancy_context& ctx, const proposal& p,
                           const raster_tensor* e, occupancy_volume& out) {
    py::gil_scoped_acquire gil;
    py::dict in;
    in["case"] = case_obj;
    in["proposal"] = states_array(p.traj.states, p.traj.dt);
    in["x"] = raster_view(ctx.inputs);
    in["e"] = raster_view(e);
    in["grid"] = grid_dict(ctx.grid);
    in["steps"] = ctx.steps;
    in["dt"] = ctx.dt;
    py::object res = fn(in);
    const std::string what = "occupancy model: the result";
    if (!py::isinstance<py::array>(res)) throw invalid_argument(what + " must be a numpy array");
    const py::array a = py::reinterpret_borrow<py::array>(res);
    if (!has_dtype<float>(a))
        throw invalid_argument(what + " must be float32, got " + std::string(py::str(a.dtype())) + " (use .astype(numpy.float32))");
    const auto T = static_cast<py::ssize_t>(ctx.steps), H = static_cast<py::ssize_t>(ctx.grid.rows), W = static_cast<py::ssize_t>(ctx.grid.cols);
    if (a.ndim() != 3 || a.shape(0) != T || a.shape(1) != H || a.shape(2) != W)
        throw invalid_argument(what + " must have shape (" + std::to_string(T) + ", " + std::to_string(H) + ", " + std::to_string(W) +
                               "), got " + std::string(py::str(py::tuple(res.attr("shape")))));
    const auto v = a.unchecked<float, 3>();
    const std::span<float> dst = out.mutable_data();
    std::size_t i = 0;
    for (py::ssize_t t = 0; t < T; ++t)
        for (py::ssize_t r = 0; r < H; ++r)
            for (py::ssize_t c = 0; c < W; ++c, ++i) {
                const float x = v(t, r, c);
                if (!(x >= 0.0f && x <= 1.0f))
                    throw invalid_argument(what + ": element (" + std::to_string(t) + ", " + std::to_string(r) + ", " +
                                           std::to_string(c) + ") = " + std::to_string(x) + " is not a probability in [0, 1]");
                dst[i] = x;
            }
}

// The planner as Python sees it: one any_planner, what its plug-ins are, and a lock (one plan at a time
// per planner; plan() releases the GIL, so planners of different threads run in parallel).
class py_planner {
public:
    py_planner(planner_config cfg, const py::object& proposals, const py::object& occupancy,
               const std::optional<std::filesystem::path>& models_dir) {
        const std::filesystem::path dir = models_dir ? *models_dir : default_models_dir();
        any_proposals pm;
        any_occupancy om;
        cfg.validate();
        if (py::isinstance<py::str>(proposals)) {
            const std::string name = py::str(proposals);
            if (name == "lane-following") {
                auto model = std::make_shared<lane_following_proposals>();
                pm.fn = [model](const planning_case& c, const route& r, std::size_t k) { return model->propose(c, r, k); };
            } else if (name == "learned") {
                auto model = std::make_shared<proposal_net_model>(make_proposal_net_model(dir / network_files::proposal_file, cfg));
                check_proposal_net_config(cfg, model->network().config());
                pm.fn = [model](const planning_case& c, const route& r, std::size_t k) { return model->propose(c, r, k); };
            } else {
                throw invalid_argument("Planner: proposals must be 'lane-following', 'learned' or a callable, got '" + name + "'");
            }
            proposals_name_ = name;
        } else if (PyCallable_Check(proposals.ptr())) {
            py_proposals_ = proposals;
            const std::size_t horizon = cfg.search.horizon;
            const double dt = cfg.search.dt;
            pm.fn = [this, horizon, dt](const planning_case& c, const route& r, std::size_t k) {
                return call_python_proposals(py_proposals_, current_case_, c, r, k, horizon, dt);
            };
            proposals_name_ = "python";
        } else {
            throw invalid_argument("Planner: proposals must be 'lane-following', 'learned' or a callable");
        }
        if (py::isinstance<py::str>(occupancy)) {
            const std::string name = py::str(occupancy);
            if (name == "constant-velocity") {
                om = any_occupancy::of(std::make_shared<constant_velocity_occupancy>());
            } else if (name == "learned") {
                const unet_weights uw = read_unet_weights(dir / network_files::unet_file);
                check_unet_config(cfg, uw.config);
                om = any_occupancy::of(std::make_shared<unet_occupancy>(uw.config, uw.file, 1u));
            } else {
                throw invalid_argument("Planner: occupancy must be 'constant-velocity', 'learned' or a callable, got '" + name + "'");
            }
            occupancy_name_ = name;
        } else if (PyCallable_Check(occupancy.ptr())) {
            py_occupancy_ = occupancy;
            om.decode_fn = [this](const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
                call_python_occupancy(py_occupancy_, current_case_, ctx, p, e, out);
            };
            occupancy_name_ = "python";
        } else {
            throw invalid_argument("Planner: occupancy must be 'constant-velocity', 'learned' or a callable");
        }
        p_ = std::make_unique<any_planner>(std::move(cfg), std::move(pm), std::move(om));
    }

    // Plans one cycle; the GIL is released while the planner runs (Python plug-ins take it back).
    plan_result plan(const py::object& case_obj, const route& r) {
        const py_case& c = case_obj.cast<const py_case&>();
        refuse_reentry("Planner.plan");
        plan_result res;
        {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(mutex_);
            planning_thread_ = std::this_thread::get_id();
            {
                py::gil_scoped_acquire gil;
                current_case_ = case_obj;
            }
            struct reset_case {
                py_planner* self;
                ~reset_case() {
                    self->planning_thread_ = std::thread::id{};
                    py::gil_scoped_acquire gil;
                    self->current_case_ = py::none();
                }
            } reset{this};
            res = p_->plan(c.c, r);
        }
        return res;
    }

    /// A plug-in runs on the thread that holds the lock: calling its own planner from there would wait
    /// for itself forever, so it is refused.
    void refuse_reentry(const char* what) const {
        if (planning_thread_.load() == std::this_thread::get_id())
            throw invalid_argument(std::string(what) +
                                   ": called from a plug-in of this planner while it plans (one plan at a time per planner)");
    }

    [[nodiscard]] const any_planner& inner() const { return *p_; }
    [[nodiscard]] std::mutex& mutex() { return mutex_; }
    [[nodiscard]] const std::string& proposals_name() const { return proposals_name_; }
    [[nodiscard]] const std::string& occupancy_name() const { return occupancy_name_; }

private:
    std::unique_ptr<any_planner> p_;
    std::mutex mutex_;
    std::atomic<std::thread::id> planning_thread_{};  ///< the thread in plan(), while it plans
    py::object py_proposals_, py_occupancy_;
    py::object current_case_ = py::none();
    std::string proposals_name_, occupancy_name_;
};

py::array_t<double> costs_of(const plan_result& r, bool nominal) {
    py::array_t<double> a(static_cast<py::ssize_t>(r.candidates.size()));
    auto v = a.mutable_unchecked<1>();
    for (std::size_t k = 0; k < r.candidates.size(); ++k)
        v(static_cast<py::ssize_t>(k)) = nominal ? r.candidates[k].refined.nominal_cost : r.candidates[k].refined.cost;
    return a;
}

py::dict metrics_dict(const open_loop_metrics& m) {
    py::dict d;
    d["collision"] = m.collision;
    d["at_fault_collision"] = m.at_fault_collision;
    d["recorded_collision"] = m.recorded_collision;
    d["first_collision_step"] = m.first_collision_step;
    d["first_at_fault_step"] = m.first_at_fault_step;
    d["collided_with"] = m.collided_with;
    d["off_road"] = m.off_road;
    d["progress"] = m.progress;
    d["planned_progress"] = m.planned_progress;
    d["logged_progress"] = m.logged_progress;
    d["ade"] = m.ade;
    d["fde"] = m.fde;
    py::list events;
    for (const collision_event& e : m.collisions) {
        py::dict ev;
        ev["step"] = e.step;
        ev["agent"] = e.agent;
        ev["type"] = std::string(to_string(e.type));
        ev["at_fault"] = e.charged();
        ev["in_recording"] = e.in_recording;
        events.append(ev);
    }
    d["collisions"] = events;
    return d;
}

// The CommonRoad solution of a problem case's plan (a PlanResult or an (N, 7) ego-frame array): the
// trajectory and options to write, then `emit(scenario id, version, trajectories, options)`.
template <class Emit>
auto solution(const py_case& c, const py::object& plan, int vehicle_type, const std::string& cost_function,
              std::optional<double> computation_time, const std::optional<std::string>& date,
              const std::optional<std::string>& processor, Emit emit) {
    if (!c.problem) throw invalid_argument("CommonRoad solution: the case is not a planning problem's (Scene.problem_case)");
    trajectory t;
    if (py::isinstance<plan_result>(plan)) {
        t = plan.cast<const plan_result&>().plan;
    } else {
        t.states = states_from_array(plan, true, "CommonRoad solution: plan");
        t.dt = c.sc->dt;
    }
    const planning_problem& pp = c.sc->problems[*c.problem];
    const io::solution_trajectory st = io::make_solution_trajectory(pp, t, c.c.ego_frame);
    io::solution_options o;
    o.vehicle_type = vehicle_type;
    o.cost_function = cost_function;
    o.computation_time = computation_time.value_or(-1.0);
    o.date = date.value_or("");
    o.processor_name = processor.value_or("");
    return emit(c.sc->id, c.sc->format_version, std::span(&st, 1), o);
}

}  // namespace

void bind_planner(py::module_& m) {
    bind_configs(m);

    py::class_<plan_candidate>(m, "Candidate", "One proposal and what the planner made of it (ego frame).")
        .def_property_readonly("label", [](const plan_candidate& c) { return c.prop.label; })
        .def_property_readonly("score", [](const plan_candidate& c) { return c.prop.score; }, "the proposal model's score")
        .def_property_readonly("proposal", [](const plan_candidate& c) { return states_array(c.prop.traj.states, c.prop.traj.dt); },
                               "(N, 7) float64: the proposal as proposed (t, x, y, heading, speed, acceleration, steering)")
        .def_property_readonly("refined", [](const plan_candidate& c) { return states_array(c.refined.states, c.prop.traj.dt); },
                               "(N, 7) float64: the refined trajectory")
        .def_property_readonly("cost", [](const plan_candidate& c) { return c.refined.cost; }, "the refined trajectory's cost")
        .def_property_readonly("nominal_cost", [](const plan_candidate& c) { return c.refined.nominal_cost; }, "the proposal's own cost")
        .def_readonly("stopped", &plan_candidate::stopped, "the refined trajectory is a stop fallback")
        .def_property_readonly("nodes", [](const plan_candidate& c) { return c.refined.stats.nodes; }, "search tree nodes");

    py::class_<plan_result>(m, "PlanResult", "The result of a planning cycle (arrays are copies, in the ego frame).")
        .def_property_readonly("plan", [](const plan_result& r) { return states_array(r.plan.states, r.plan.dt); },
                               "(N, 7) float64: t, x, y, heading, speed, acceleration, steering; row 0 is the ego now")
        .def_readonly("best", &plan_result::best, "index of the plan among the candidates")
        .def_readonly("cost", &plan_result::cost, "the plan's cost")
        .def_readonly("candidates", &plan_result::candidates, "one per proposal, in proposal order")
        .def_property_readonly("costs", [](const plan_result& r) { return costs_of(r, false); }, "(K,) refined costs")
        .def_property_readonly("nominal_costs", [](const plan_result& r) { return costs_of(r, true); }, "(K,) the proposals' own costs")
        .def_property_readonly(
            "timings",
            [](const plan_result& r) {
                py::dict d;
                d["proposal"] = r.timings.proposal;
                d["rasterization"] = r.timings.rasterization;
                d["occupancy"] = r.timings.occupancy;
                d["mcts"] = r.timings.mcts;
                d["total"] = r.timings.total;
                return d;
            },
            "seconds per stage: proposal, rasterization, occupancy, mcts, total")
        .def(
            "world_plan",
            [](const plan_result& r, const py_case& c) {
                return states_array(world_states(r.plan, c.c.ego_frame), r.plan.dt);
            },
            py::arg("case"), "(N, 7) float64: the plan in the world frame of `case`.");

    py::class_<py_planner>(m, "Planner",
                           "HYPE's planner: K proposals, an occupancy per proposal, an MCTS refinement of each, the best "
                           "refined trajectory as the plan.")
        .def(py::init<planner_config, const py::object&, const py::object&, const std::optional<std::filesystem::path>&>(),
             py::arg("config") = planner_config{}, py::kw_only(), py::arg("proposals") = "lane-following",
             py::arg("occupancy") = "constant-velocity", py::arg("models_dir") = py::none(),
             "A planner. proposals: 'lane-following', 'learned' (the network of models_dir, default the shipped "
             "models/ngsim-realtime) or a callable; occupancy: 'constant-velocity', 'learned' or a callable "
             "(docs/python.md gives the callables' contract).")
        .def_static(
            "from_preset",
            [](const std::string& name, std::uint64_t seed) {
                planner_config cfg = name == "paper" ? planner_config::paper() : planner_config{};
                cfg.seed = seed;
                const bool learned = name == "learned";
                if (!learned && name != "hype" && name != "paper" && name != "rule-based")
                    throw invalid_argument("Planner.from_preset: unknown preset '" + name + "' (hype, rule-based, paper, learned)");
                return std::make_unique<py_planner>(cfg, py::str(learned ? "learned" : "lane-following"),
                                                    py::str(learned ? "learned" : "constant-velocity"), std::nullopt);
            },
            py::arg("name"), py::arg("seed") = 0,
            "'hype' or 'rule-based': hype's preset with the rule-based plug-ins; 'paper': the method as published; "
            "'learned': hype's preset with the shipped networks.")
        .def("plan", &py_planner::plan, py::arg("case"), py::arg("route"),
             "Plans one cycle for `case` along `route` (the GIL is released meanwhile). One plan at a time per planner.")
        .def_property_readonly("config", [](const py_planner& p) { return p.inner().config(); }, "A copy of the configuration.")
        .def_property_readonly("proposals", &py_planner::proposals_name, "'lane-following', 'learned' or 'python'")
        .def_property_readonly("occupancy_model", &py_planner::occupancy_name, "'constant-velocity', 'learned' or 'python'")
        .def(
            "occupancy",
            [](py::object self, std::size_t k) {
                py_planner& p = self.cast<py_planner&>();
                p.refuse_reentry("Planner.occupancy");
                const occupancy_volume* v = nullptr;
                {
                    py::gil_scoped_release release;
                    std::lock_guard<std::mutex> lock(p.mutex());
                    v = &p.inner().occupancy(k);
                }
                const grid_spec& g = v->grid();
                return readonly_view(v->data().data(), {static_cast<py::ssize_t>(v->steps()), g.rows, g.cols}, self);
            },
            py::arg("k"),
            "The occupancy predicted for candidate k in the last plan: a read-only (T, H, W) float32 view without a copy "
            "(it keeps the planner alive, and the next plan() overwrites it: copy it to keep it).");

    m.def(
        "evaluate_open_loop",
        [](const py_case& c, const py::object& plan) {
            std::vector<pose2> poses;
            if (py::isinstance<plan_result>(plan)) {
                poses = plan.cast<const plan_result&>().world_poses(c.c);
            } else {
                poses = world_poses(states_from_array(plan, true, "evaluate_open_loop: plan"), c.c.ego_frame);
            }
            return metrics_dict(evaluate_open_loop(c.c, poses));
        },
        py::arg("case"), py::arg("plan"),
        "The open-loop metrics of a plan (a PlanResult, or an (N, 7) ego-frame array as PlanResult.plan) against the "
        "case's logged future: collisions with their classes, off-road share, progress, ADE, FDE.");

    m.def(
        "commonroad_bicycle",
        [](int type, const kinematic_bicycle_config& base, double max_steer_rate) {
            return io::commonroad_bicycle(type, base, max_steer_rate);
        },
        py::arg("vehicle_type") = 2, py::arg("base") = kinematic_bicycle_config{},
        py::arg("max_steer_rate") = io::commonroad_held_steer_rate,
        "The VehicleConfig whose plans are KS trajectories of CommonRoad vehicle type 1, 2 or 3 at its center "
        "(wheelbase a + b, reference point b ahead of the rear axle, the vehicle's limits; steering rate at most "
        "max_steer_rate, 0.2 rad/s by default, which keeps hype's held steering within the checker's tolerances).");
    m.def(
        "commonroad_solution_xml",
        [](const py_case& c, const py::object& plan, const kinematic_bicycle_config& vehicle, int vehicle_type,
           const std::string& cost, std::optional<double> time, const std::optional<std::string>& date,
           const std::optional<std::string>& processor) {
            return solution(c, plan, vehicle_type, cost, time, date, processor, [&](const auto&... a) {
                return io::commonroad_solution_xml(a..., vehicle);
            });
        },
        py::arg("case"), py::arg("plan"), py::arg("vehicle"), py::kw_only(), py::arg("vehicle_type") = 2,
        py::arg("cost_function") = "SM1", py::arg("computation_time") = py::none(), py::arg("date") = py::none(),
        py::arg("processor_name") = py::none(),
        "The CommonRoad solution document (ksTrajectory, positions at the vehicle center, integer steps from the "
        "problem's initial step) of a plan for a case of Scene.problem_case; `vehicle` is the VehicleConfig the plan "
        "was made with (commonroad_bicycle(vehicle_type)).");
    m.def(
        "write_commonroad_solution",
        [](const std::filesystem::path& file, const py_case& c, const py::object& plan, const kinematic_bicycle_config& vehicle,
           int vehicle_type, const std::string& cost, std::optional<double> time, const std::optional<std::string>& date,
           const std::optional<std::string>& processor) {
            solution(c, plan, vehicle_type, cost, time, date, processor,
                     [&](const auto&... a) { io::write_commonroad_solution(file, a..., vehicle); });
        },
        py::arg("path"), py::arg("case"), py::arg("plan"), py::arg("vehicle"), py::kw_only(), py::arg("vehicle_type") = 2,
        py::arg("cost_function") = "SM1", py::arg("computation_time") = py::none(), py::arg("date") = py::none(),
        py::arg("processor_name") = py::none(), "commonroad_solution_xml written to `path` (ValueError naming the file if it cannot be).");
}

}  // namespace hype::python
