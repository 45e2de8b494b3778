// Python bindings of scenes, cases and routes: read a CommonRoad file, list egos and planning steps,
// make a case, take a route.

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <hype/io/commonroad.hpp>
#include <hype/io/commonroad_solution.hpp>
#include <hype/io/scene_files.hpp>
#include <hype/scene/agent.hpp>
#include <hype/scene/problem.hpp>
#include <hype/scene/route.hpp>
#include <hype/scene/scene.hpp>

#include "common.hpp"

namespace hype::python {

namespace {

// An (N, 5) float64 array of agent states: x, y, heading, speed, acceleration (NaN where the file has
// none), in the world frame or in the ego frame of `frame` (headings relative, speeds as they are).
py::array_t<double> agent_states(const std::vector<agent_state>& states, const frame2* frame) {
    py::array_t<double> a({static_cast<py::ssize_t>(states.size()), py::ssize_t{5}});
    auto m = a.mutable_unchecked<2>();
    for (std::size_t i = 0; i < states.size(); ++i) {
        const agent_state& s = states[i];
        const pose2 p = frame ? frame->to_local(s.pose()) : s.pose();
        const auto r = static_cast<py::ssize_t>(i);
        m(r, 0) = p.x;
        m(r, 1) = p.y;
        m(r, 2) = p.heading;
        m(r, 3) = s.speed;
        m(r, 4) = s.has_accel ? s.accel : std::numeric_limits<double>::quiet_NaN();
    }
    return a;
}

const frame2* frame_of(const py_case& c, const std::string& frame) {
    if (frame == "world") return nullptr;
    if (frame == "ego") return &c.c.ego_frame;
    throw invalid_argument("frame must be 'world' or 'ego', got '" + frame + "'");
}

std::size_t agent_index(const scene& sc, std::int64_t id) {
    for (std::size_t i = 0; i < sc.agents.size(); ++i)
        if (sc.agents[i].id == id) return i;
    throw invalid_argument("scene " + sc.id + ": no agent with id " + std::to_string(id));
}

}  // namespace

void bind_scene(py::module_& m) {
    py::class_<agent>(m, "Agent", "A road user of a scene: id, class, box and its track (read-only).")
        .def_readonly("id", &agent::id)
        .def_property_readonly("cls", [](const agent& a) { return std::string(to_string(a.cls)); },
                               "The class: 'car', 'truck', 'bus', 'motorcycle', 'bicycle', 'pedestrian', 'other' or 'unknown'.")
        .def_readonly("type", &agent::type, "The file's own type name ('car', 'parkedVehicle', 'pedestrian', ...).")
        .def_readonly("is_static", &agent::is_static, "A static obstacle of the file (never driven, never an ego).")
        .def_property_readonly("can_be_ego", [](const agent& a) { return can_be_ego(a); },
                               "Whether the tools plan for it: a vehicle that is not static and has a track.")
        .def_readonly("length", &agent::length, "m, along the heading")
        .def_readonly("width", &agent::width, "m")
        .def_property_readonly("first_step", &agent::first_step)
        .def_property_readonly("last_step", &agent::last_step)
        .def_property_readonly(
            "track", [](const agent& a) { return agent_states(a.track, nullptr); },
            "(N, 5) float64: x, y, heading, speed, acceleration (NaN where the file has none), world frame, "
            "steps first_step..last_step.")
        .def("__repr__", [](const agent& a) {
            return "<hype.Agent " + std::to_string(a.id) + " " + std::string(to_string(a.cls)) + ", steps " +
                   std::to_string(a.first_step()) + ".." + std::to_string(a.last_step()) + ">";
        });

    py::class_<planning_problem>(m, "PlanningProblem", "A planning problem of the file: id and initial state.")
        .def_readonly("id", &planning_problem::id)
        .def_property_readonly("initial", [](const planning_problem& p) { return agent_states({p.initial}, nullptr); },
                               "(1, 5) float64: x, y, heading, speed, acceleration of the initial state (world frame).")
        .def_property_readonly("initial_step", [](const planning_problem& p) { return p.initial.step; })
        .def_readonly("goal_lanes", &planning_problem::goal_lanes);

    py::class_<scene, std::shared_ptr<scene>>(m, "Scene", "A recorded scene: lanes, road users and planning problems.")
        .def_readonly("id", &scene::id, "The benchmark id of the file.")
        .def_readonly("source", &scene::source, "The file it was read from.")
        .def_readonly("dt", &scene::dt, "s per step")
        .def_property_readonly("steps", &scene::steps, "Steps covered by the tracks.")
        .def_property_readonly("lanes", [](const scene& s) { return s.map.size(); }, "Number of lanes.")
        .def_property_readonly(
            "agents", [](py::object self) {
                const scene& s = self.cast<const scene&>();
                py::list out;
                for (const agent& a : s.agents) out.append(py::cast(a, py::return_value_policy::reference_internal, self));
                return out;
            },
            "The road users, in file order (views that keep the scene alive).")
        .def_readonly("problems", &scene::problems, "The planning problems of the file.")
        .def_readonly("format_version", &scene::format_version, "The file's CommonRoad version ('2018b' or '2020a').")
        .def("agent_index", &agent_index, py::arg("id"), "Index of the agent with this id (ValueError if none).")
        .def("ego_candidates", &ego_candidates, "Indices of the agents present for the whole scene.")
        .def("choose_ego", &choose_ego, "The default ego: the candidate that travels farthest (ValueError if none).")
        .def(
            "planning_steps",
            [](const scene& s, std::size_t ego, int history, int future, int stride) {
                return planning_steps(s, ego, history, future, stride);
            },
            py::arg("ego"), py::arg("history") = 10, py::arg("future") = 30, py::arg("stride") = 10,
            "Steps at which agent index `ego` can be planned for with `history` past and `future` logged steps.")
        .def(
            "make_case",
            [](std::shared_ptr<scene> s, std::size_t ego, int step, int history, int future) {
                py_case c{s, {}, std::nullopt};
                c.c = make_case(*c.sc, ego, step, history, future);
                return c;
            },
            py::arg("ego"), py::arg("step"), py::arg("history") = 10, py::arg("future") = 30,
            "The planning case of agent index `ego` at `step` (ValueError if it is not present over the window).")
        .def(
            "problem_case",
            [](const scene& s, std::size_t problem, int vehicle_type, int history, int future) {
                // A copy of the scene with the problem's agent: agents of this scene (and their views) stay valid.
                auto copy = std::make_shared<scene>(s);
                problem_agent_options o;
                const io::commonroad_vehicle v = io::commonroad_vehicle_parameters(vehicle_type);
                o.length = v.length;
                o.width = v.width;
                o.history_steps = history;
                o.future_steps = future;
                py_case c{copy, {}, problem};
                c.c = make_problem_case(*copy, problem, o);
                return c;
            },
            py::arg("problem") = 0, py::arg("vehicle_type") = 2, py::arg("history") = 10, py::arg("future") = 30,
            "The case of planning problem `problem` (an index into `problems`), on a copy of this scene with the "
            "problem's vehicle added (the box of CommonRoad vehicle type `vehicle_type`), its history and future "
            "extrapolated at constant velocity: the future is not a log, so open-loop metrics against it mean nothing.")
        .def("__repr__", [](const scene& s) {
            return "<hype.Scene " + s.id + ": " + std::to_string(s.map.size()) + " lanes, " + std::to_string(s.agents.size()) +
                   " agents, " + std::to_string(s.steps()) + " steps>";
        });

    m.def(
        "read_commonroad",
        [](const std::filesystem::path& file) {
            py::gil_scoped_release release;
            return std::make_shared<scene>(io::read_commonroad(file));
        },
        py::arg("path"),
        "Reads a CommonRoad scenario file (2018b or 2020a). Raises hype.ParseError naming the file and element.");
    m.def(
        "read_scene",
        [](const std::filesystem::path& file, double dt) {
            py::gil_scoped_release release;
            return std::make_shared<scene>(io::read_planning_scene(file, dt).sc);
        },
        py::arg("path"), py::arg("dt") = planner_time_step,
        "Reads a CommonRoad file as the tools read it: a file without lanelets or obstacles is refused, and a scene at "
        "another time step is resampled to dt (0.1 s, the planner's; steps from 0.01 to 1 s). Raises hype.ParseError "
        "naming the file.");
    m.def(
        "parse_commonroad",
        [](const std::string& xml, const std::string& name) { return std::make_shared<scene>(io::parse_commonroad(xml, name)); },
        py::arg("xml"), py::arg("name") = "<string>", "Parses a CommonRoad document held in a string.");

    py::class_<route>(m, "Route", "A route: lane sequence and the centerline along it (world frame).")
        .def_property_readonly(
            "points",
            [](const route& r) {
                py::array_t<double> a({static_cast<py::ssize_t>(r.centerline.size()), py::ssize_t{2}});
                auto v = a.mutable_unchecked<2>();
                for (std::size_t i = 0; i < r.centerline.size(); ++i) {
                    v(static_cast<py::ssize_t>(i), 0) = r.centerline[i].x();
                    v(static_cast<py::ssize_t>(i), 1) = r.centerline[i].y();
                }
                return a;
            },
            "(M, 2) float64 centerline points, world frame.")
        .def_property_readonly("length", &route::length, "m")
        .def_readonly("lanes", &route::lanes, "Lane indices in driving order.")
        .def("__repr__", [](const route& r) {
            return "<hype.Route " + std::to_string(r.lanes.size()) + " lanes, " + std::to_string(r.length()) + " m>";
        });

    py::class_<py_case>(m, "Case", "A planning case: the ego at a step with its logged history and future (keeps its scene alive).")
        .def_property_readonly("scene", [](const py_case& c) { return std::const_pointer_cast<scene>(c.sc); })
        .def_property_readonly("ego", [](const py_case& c) { return c.c.ego; }, "Index of the ego agent.")
        .def_property_readonly("ego_id", [](const py_case& c) { return c.c.ego_agent().id; })
        .def_property_readonly("step", [](const py_case& c) { return c.c.step; })
        .def_property_readonly("others", [](const py_case& c) { return c.c.others; },
                               "Indices of the other agents present now.")
        .def_property_readonly(
            "ego_frame",
            [](const py_case& c) {
                const pose2& o = c.c.ego_frame.origin();
                return py::make_tuple(o.x, o.y, o.heading);
            },
            "(x, y, heading) of the ego frame's origin: the ego now, world frame.")
        .def(
            "history", [](const py_case& c, const std::string& frame) { return agent_states(c.c.history, frame_of(c, frame)); },
            py::arg("frame") = "world", "(H+1, 5) float64 ego history, oldest first (x, y, heading, speed, acceleration).")
        .def(
            "future", [](const py_case& c, const std::string& frame) { return agent_states(c.c.future, frame_of(c, frame)); },
            py::arg("frame") = "world", "(T, 5) float64 logged ego future.")
        .def(
            "logged_route", [](const py_case& c, double min_length) { return logged_route(c.c, min_length); },
            py::arg("min_length") = 120.0, "The route through the lanes of the ego's logged track (as hype_evaluate plans).")
        .def_property_readonly(
            "problem", [](const py_case& c) -> py::object {
                if (!c.problem) return py::none();
                return py::cast(c.sc->problems[*c.problem].id);
            },
            "The planning problem's id for a case of Scene.problem_case, else None.")
        .def(
            "problem_route",
            [](const py_case& c, double min_length) {
                if (!c.problem) throw invalid_argument("problem_route: the case is not a planning problem's (Scene.problem_case)");
                return problem_route(*c.sc, *c.problem, min_length);
            },
            py::arg("min_length") = 120.0,
            "The route of the case's planning problem: through its goal lanes where reachable, else straight on.")
        .def(
            "to_ego",
            [](const py_case& c, const py::object& obj) {
                // Any real array (float or integer dtype; a list as numpy reads it), read as float64.
                const std::string what = "to_ego: xy";
                const py::array raw = py::array::ensure(obj);
                if (!raw) throw invalid_argument(what + ": expected an (N, 2) array of numbers");
                const char kind = raw.dtype().kind();
                if (kind != 'f' && kind != 'i' && kind != 'u')
                    throw invalid_argument(what + ": dtype must be a real number type (float or integer), got " +
                                           std::string(py::str(raw.dtype())));
                if (raw.ndim() != 2 || raw.shape(1) != 2)
                    throw invalid_argument(what + ": shape must be (N, 2), got " + shape_string(raw));
                const auto xy = py::array_t<double, py::array::forcecast>::ensure(raw);
                if (!xy) throw invalid_argument(what + ": cannot be read as float64");
                py::array_t<double> out({xy.shape(0), py::ssize_t{2}});
                auto in = xy.unchecked<2>();
                auto o = out.mutable_unchecked<2>();
                for (py::ssize_t i = 0; i < xy.shape(0); ++i) {
                    for (py::ssize_t j = 0; j < 2; ++j)
                        if (!std::isfinite(in(i, j)))
                            throw invalid_argument(what + ": element (" + std::to_string(i) + ", " + std::to_string(j) +
                                                   ") is not finite");
                    const vec2 q = c.c.ego_frame.to_local(vec2(in(i, 0), in(i, 1)));
                    o(i, 0) = q.x();
                    o(i, 1) = q.y();
                }
                return out;
            },
            py::arg("xy"),
            "World-frame points (N, 2) in the ego frame: a float or integer array (or a list), NaN and infinity refused.")
        .def("__repr__", [](const py_case& c) {
            return "<hype.Case " + c.sc->id + " ego " + std::to_string(c.c.ego_agent().id) + " step " + std::to_string(c.c.step) + ">";
        });
}

}  // namespace hype::python
