#pragma once
/// \file
/// Writer of CommonRoad solution files: a hype plan per planning problem as a `<ksTrajectory>` of the
/// kinematic single-track model (KS), with the benchmark id the CommonRoad tools expect.
///
/// Part of the optional component hype::io (CMake target `hype::io`), which depends on pugixml.
///
/// The document (CommonRoad's CommonRoadSolution schema):
///
///     <CommonRoadSolution benchmark_id="KS2:SM1:USA_Lanker-1_1_T-1:2018b" date="2026-12-17T10:00:00"
///                         computation_time="0.012" processor_name="...">
///       <ksTrajectory planningProblem="1215">
///         <ksState><x>..</x><y>..</y><orientation>..</orientation><velocity>..</velocity>
///                  <steeringAngle>..</steeringAngle><time>0</time></ksState>
///         ...
///
/// benchmark_id is vehicle model and vehicle type (KS1, KS2, KS3), cost function, scenario id and the
/// scenario file's CommonRoad version, separated by ':'; date, computation_time and processor_name are
/// optional. One `<ksTrajectory>` per planning problem; its states are at consecutive integer time steps
/// from the problem's initial step, the first being the problem's initial state.
///
/// Conventions (those of the CommonRoad vehicle models and the drivability checker's feasibility check):
/// - x, y are the vehicle's center. The KS model is the kinematic single-track model at the rear axle,
///   rear = center - b (cos psi, sin psi), with x' = v cos psi, y' = v sin psi, psi' = v tan(delta) / (a + b),
///   delta' = steering velocity, v' = acceleration, where v is the rear axle's speed.
/// - hype's kinematic bicycle with wheelbase a + b and rear_to_reference b (commonroad_bicycle) has its
///   states at the center and follows the KS model: its reference point moves at `speed` in the direction
///   heading + beta, tan(beta) = b tan(delta) / (a + b), and its heading turns at speed cos(beta) tan(delta)
///   / (a + b). So the velocity written is the rear axle's, speed cos(beta); orientation is the heading
///   and steeringAngle the steering angle of the state.
/// - hype holds the steering constant over a step where KS ramps it at the steering velocity, so a step
///   that changes the steering by r dt turns the heading by about v tan(r dt / 2) dt / (a + b) more than
///   KS does from the same state. The checker accepts 2e-2 m in x and y and 3e-2 rad in orientation: at
///   the vehicles' own 0.4 rad/s a step at the full rate stays within them up to about 12 m/s only, even
///   for the checker's fitted inputs (a zig-zag at the full rate: 0.010 m at 7 m/s, 0.016 m at 10 m/s,
///   0.028 m at 15 m/s). commonroad_bicycle therefore allows 0.2 rad/s by default
///   (commonroad_held_steer_rate), where KS can ramp at twice hype's rate and match (0.003 m at 15 m/s,
///   0.012 m at 30 m/s for fitted inputs; 0.014 m at 15 m/s with the inputs taken as differences of the
///   written states).
/// - hype's bicycle has no lateral acceleration limit and a constant accel_max, where KS has a friction
///   circle (a^2 + (v psi')^2 <= a_max^2) and, above v_switch, a <= a_max v_switch / v: a plan can break
///   those at highway speeds. The writer does not check feasibility.
///
/// Numbers are written as the shortest decimal text that reads back as the same double (std::to_chars).

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include <pugixml.hpp>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/scene/scene.hpp"

namespace hype::io {

/// A CommonRoad vehicle type's parameters (commonroad-vehicle-models, parameters_vehicle1..3), as the
/// KS model and the feasibility checker use them. SI units: m, rad, rad/s, m/s, m/s^2.
struct commonroad_vehicle {
    int type;               ///< CommonRoad vehicle type id (1, 2, 3)
    const char* name;       ///< CommonRoad's name of the type ("FORD_ESCORT", "BMW_320i", "VW_VANAGON")
    double length, width;   ///< the vehicle's box
    double a, b;            ///< distances from the center to the front and to the rear axle
    double max_steer;       ///< steering angle limit, |delta| <= max_steer
    double max_steer_rate;  ///< steering velocity limit, |delta'| <= max_steer_rate
    double v_min, v_max;    ///< longitudinal speed range (v_min < 0: reversing)
    double v_switch;        ///< speed above which the acceleration limit falls as a_max v_switch / v
    double a_max;           ///< acceleration limit, |a| <= a_max
};

/// The parameters of CommonRoad vehicle type `type`: 1 FORD_ESCORT, 2 BMW_320i, 3 VW_VANAGON.
/// \throws hype::invalid_argument for any other type (4, TRUCK, is not supported) naming it.
[[nodiscard]] inline commonroad_vehicle commonroad_vehicle_parameters(int type) {
    switch (type) {
        case 1: return {1, "FORD_ESCORT", 4.298, 1.674, 0.88392, 1.50876, 0.910, 0.4, -13.9, 45.8, 4.755, 11.5};
        case 2: return {2, "BMW_320i", 4.508, 1.610, 1.156196, 1.422717, 1.066, 0.4, -13.6, 50.8, 7.319, 11.5};
        case 3: return {3, "VW_VANAGON", 4.569, 1.844, 1.150792, 1.321116, 1.023, 0.4, -11.2, 41.7, 7.824, 11.5};
        default:
            throw invalid_argument("commonroad vehicle type " + std::to_string(type) +
                                   " is not supported (supported: 1 FORD_ESCORT, 2 BMW_320i, 3 VW_VANAGON)");
    }
}

/// The steering rate, rad/s, that commonroad_bicycle allows by default. hype holds the steering
/// constant over a step where KS ramps it; at the vehicles' own 0.4 rad/s a zig-zag at 15 m/s lands
/// 0.028 m from the KS state (the checker allows 0.02 m), at 0.2 rad/s at most 0.012 m up to 30 m/s
/// (tests/io/commonroad_solution_test.cpp, SteeringAtTheFullRateLimitsTheSpeed).
inline constexpr double commonroad_held_steer_rate = 0.2;

/// hype's kinematic bicycle for CommonRoad vehicle type `type`, so that a plan made with it is a KS
/// trajectory of that vehicle at its center (see the file comment): `base` with wheelbase a + b,
/// rear_to_reference b, max_steer = min(base's, the vehicle's), max_steer_rate = min(base's,
/// `max_steer_rate`), max_speed = min(base's, v_max) and accel_min, accel_max clipped into [-a_max,
/// a_max]. The jerk limit is base's. `max_steer_rate` (default commonroad_held_steer_rate) must be in
/// (0, the vehicle's 0.4 rad/s].
/// \throws hype::invalid_argument for an unsupported type, a bad `max_steer_rate` or an invalid `base`
/// (naming the field).
[[nodiscard]] inline kinematic_bicycle_config commonroad_bicycle(int type, kinematic_bicycle_config base = {},
                                                                 double max_steer_rate = commonroad_held_steer_rate) {
    const commonroad_vehicle v = commonroad_vehicle_parameters(type);
    base.validate();
    if (!(max_steer_rate > 0.0 && max_steer_rate <= v.max_steer_rate))
        throw invalid_argument("commonroad_bicycle: max_steer_rate " + std::to_string(max_steer_rate) + " outside (0, " +
                               std::to_string(v.max_steer_rate) + "] rad/s");
    kinematic_bicycle_config c = base;
    c.wheelbase = v.a + v.b;
    c.rear_to_reference = v.b;
    c.max_steer = std::min(base.max_steer, v.max_steer);
    c.max_steer_rate = std::min(base.max_steer_rate, max_steer_rate);
    c.max_speed = std::min(base.max_speed, v.v_max);
    c.accel_min = std::clamp(base.accel_min, -v.a_max, v.a_max);
    c.accel_max = std::clamp(base.accel_max, -v.a_max, v.a_max);
    c.validate();
    return c;
}

/// The cost function ids of CommonRoad benchmarks (the third part of a benchmark id is one of these).
inline constexpr std::array<std::string_view, 9> commonroad_cost_functions = {"JB1", "SA1", "WX1", "SM1", "SM2",
                                                                              "SM3", "MW1", "TR1", "TR2"};

/// What a solution file says besides the trajectories.
struct solution_options {
    int vehicle_type = 2;             ///< CommonRoad vehicle type: 1 FORD_ESCORT, 2 BMW_320i, 3 VW_VANAGON
    std::string cost_function = "SM1";  ///< one of commonroad_cost_functions
    double computation_time = -1.0;   ///< s, attribute computation_time; omitted when < 0
    std::string date;                 ///< attribute date, "%Y-%m-%dT%H:%M:%S" (commonroad_date); empty: omitted
    std::string processor_name;       ///< attribute processor_name; empty: omitted
};

/// The solution of one planning problem.
struct solution_trajectory {
    std::int64_t planning_problem = 0;  ///< the planning problem's id (planning_problem::id)
    int initial_step = 0;               ///< the time step of states[0]: the problem's initial step
    /// World-frame states at the vehicle's center, one per scenario step (the scene's dt) from initial_step;
    /// states[0] is the problem's initial state. E.g. hype::world_states(plan, case.ego_frame) of a plan made
    /// with commonroad_bicycle (the plan's dt must be the scene's). Headings are written as they are: the
    /// checker compares the first orientation with the problem's as numbers (within 0.1, not modulo 2 pi),
    /// so give states[0] the problem's heading where world_states wrapped it to (-pi, pi].
    std::vector<ego_state> states;
};

/// The solution trajectory of planning problem `problem` from a plan in the ego frame `ego_frame` of its
/// case (hype::make_problem_case): the plan's states in the world frame (hype::world_states), states[0] at
/// the problem's initial step. world_states wraps headings to (-pi, pi]; the checker compares the first
/// orientation with the problem's as plain numbers, so the first state keeps the file's heading value
/// where it is the same angle.
[[nodiscard]] inline solution_trajectory make_solution_trajectory(const planning_problem& problem, const trajectory& plan,
                                                                  const frame2& ego_frame) {
    solution_trajectory t{problem.id, problem.initial.step, world_states(plan, ego_frame)};
    if (!t.states.empty() && std::abs(wrap_angle(t.states.front().heading - problem.initial.heading)) < 1e-9)
        t.states.front().heading = problem.initial.heading;
    return t;
}

/// `t` as CommonRoad writes solution dates: "%Y-%m-%dT%H:%M:%S", in UTC.
[[nodiscard]] inline std::string commonroad_date(std::chrono::system_clock::time_point t) {
    const auto secs = std::chrono::floor<std::chrono::seconds>(t);
    const auto day = std::chrono::floor<std::chrono::days>(secs);
    const std::chrono::year_month_day ymd{day};
    const std::chrono::hh_mm_ss<std::chrono::seconds> hms{secs - day};
    char buf[64];
    std::snprintf(buf, sizeof buf, "%04d-%02u-%02uT%02d:%02d:%02d", static_cast<int>(ymd.year()),
                  static_cast<unsigned>(ymd.month()), static_cast<unsigned>(ymd.day()), static_cast<int>(hms.hours().count()),
                  static_cast<int>(hms.minutes().count()), static_cast<int>(hms.seconds().count()));
    return buf;
}

namespace detail {

/// The shortest decimal text that reads back as `v` (finite).
[[nodiscard]] inline std::string solution_number(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

/// Throws unless `s` has no control characters (they cannot stand in an XML attribute).
inline void require_plain_text(std::string_view s, const char* what) {
    for (const char ch : s)
        if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f)
            throw invalid_argument(std::string("commonroad_solution: ") + what + " has a control character");
}

/// True if `d` is "YYYY-MM-DDTHH:MM:SS" with a valid month, day, hour, minute and second.
[[nodiscard]] inline bool is_solution_date(std::string_view d) noexcept {
    if (d.size() != 19 || d[4] != '-' || d[7] != '-' || d[10] != 'T' || d[13] != ':' || d[16] != ':') return false;
    for (std::size_t i : {0u, 1u, 2u, 3u, 5u, 6u, 8u, 9u, 11u, 12u, 14u, 15u, 17u, 18u})
        if (d[i] < '0' || d[i] > '9') return false;
    auto two = [&](std::size_t i) { return (d[i] - '0') * 10 + (d[i + 1] - '0'); };
    const int month = two(5), day = two(8), hour = two(11), minute = two(14), second = two(17);
    return month >= 1 && month <= 12 && day >= 1 && day <= 31 && hour <= 23 && minute <= 59 && second <= 59;
}

/// Appends everything pugixml writes to a string.
struct string_writer final : pugi::xml_writer {
    std::string* out = nullptr;
    void write(const void* data, std::size_t size) override { out->append(static_cast<const char*>(data), size); }
};

}  // namespace detail

/// The benchmark id of a KS solution: "KS<type>:<cost function>:<scenario id>:<version>", e.g.
/// "KS2:SM1:USA_Lanker-1_1_T-1:2018b".
/// \throws hype::invalid_argument naming the bad value: an empty scenario id or one with ':' or a control
///         character, a version other than "2018b" and "2020a" (scene::format_version), an unsupported
///         vehicle type or an unknown cost function.
[[nodiscard]] inline std::string commonroad_benchmark_id(const std::string& scenario_id, const std::string& version,
                                                         const solution_options& options = {}) {
    if (scenario_id.empty()) throw invalid_argument("commonroad_solution: the scenario id is empty");
    if (scenario_id.find(':') != std::string::npos)
        throw invalid_argument("commonroad_solution: scenario id '" + scenario_id + "' has a ':' (the separator of benchmark ids)");
    detail::require_plain_text(scenario_id, "the scenario id");
    if (version != "2018b" && version != "2020a")
        throw invalid_argument("commonroad_solution: CommonRoad version '" + version + "' is not supported (supported: 2018b, 2020a)");
    (void)commonroad_vehicle_parameters(options.vehicle_type);
    if (std::find(commonroad_cost_functions.begin(), commonroad_cost_functions.end(), options.cost_function) ==
        commonroad_cost_functions.end())
        throw invalid_argument("commonroad_solution: unknown cost function '" + options.cost_function +
                               "' (known: JB1, SA1, WX1, SM1, SM2, SM3, MW1, TR1, TR2)");
    return "KS" + std::to_string(options.vehicle_type) + ":" + options.cost_function + ":" + scenario_id + ":" + version;
}

/// The CommonRoad solution document (see the file comment) of `trajectories`, one `<ksTrajectory>` each in
/// the order given, for scenario `scenario_id` (scene::id) of CommonRoad version `version`
/// (scene::format_version, "2018b" or "2020a").
///
/// `vehicle` must be the bicycle the plans were made with, commonroad_bicycle(options.vehicle_type) or one
/// with its geometry: each state's velocity is written as the rear axle's speed, speed cos(beta) with
/// beta = kinematic_bicycle(vehicle).slip_angle(steer). A bicycle of another geometry (e.g. hype's default,
/// at the rear axle of a 2.7 m wheelbase) would make the positions those of another point and the file
/// wrong for the checker, so it is refused.
///
/// Each state is written as x, y, orientation (the heading as it is), velocity, steeringAngle and time
/// (initial_step + index).
/// \throws hype::invalid_argument naming the bad value: see commonroad_benchmark_id; no trajectories; a
///         trajectory without states, with a negative planning problem id, initial_step < 0, a last step
///         past the range of int, or a state with a NaN or infinite field; two trajectories for the same
///         planning problem; a computation time that is NaN or infinite; a date not in the format
///         "%Y-%m-%dT%H:%M:%S"; a processor name with a control character; an invalid `vehicle` or one whose
///         wheelbase and rear_to_reference are not a + b and b of the vehicle type (within 1e-9 m).
[[nodiscard]] inline std::string commonroad_solution_xml(const std::string& scenario_id, const std::string& version,
                                                         std::span<const solution_trajectory> trajectories,
                                                         const solution_options& options,
                                                         const kinematic_bicycle_config& vehicle) {
    const std::string benchmark_id = commonroad_benchmark_id(scenario_id, version, options);
    const commonroad_vehicle cv = commonroad_vehicle_parameters(options.vehicle_type);
    const kinematic_bicycle bicycle(vehicle);  // validates it
    if (std::abs(vehicle.wheelbase - (cv.a + cv.b)) > 1e-9 || std::abs(vehicle.rear_to_reference - cv.b) > 1e-9)
        throw invalid_argument("commonroad_solution: the vehicle's wheelbase " + detail::solution_number(vehicle.wheelbase) +
                               " m and rear_to_reference " + detail::solution_number(vehicle.rear_to_reference) +
                               " m are not those of CommonRoad vehicle type " + std::to_string(cv.type) + " (" + cv.name +
                               ": a + b = " + detail::solution_number(cv.a + cv.b) + " m, b = " + detail::solution_number(cv.b) +
                               " m): plan with hype::io::commonroad_bicycle(" + std::to_string(cv.type) + ")");
    if (!std::isfinite(options.computation_time))
        throw invalid_argument("commonroad_solution: the computation time must be finite, got " +
                               std::to_string(options.computation_time));
    if (!options.date.empty() && !detail::is_solution_date(options.date))
        throw invalid_argument("commonroad_solution: date '" + options.date + "' is not in the format YYYY-MM-DDTHH:MM:SS");
    detail::require_plain_text(options.processor_name, "the processor name");
    if (trajectories.empty()) throw invalid_argument("commonroad_solution: no trajectories (one per planning problem is needed)");
    std::unordered_set<std::int64_t> ids;
    for (const solution_trajectory& t : trajectories) {
        const std::string which = "commonroad_solution: planning problem " + std::to_string(t.planning_problem);
        if (t.planning_problem < 0) throw invalid_argument(which + ": the id must not be negative");
        if (!ids.insert(t.planning_problem).second) throw invalid_argument(which + ": more than one trajectory for it");
        if (t.initial_step < 0) throw invalid_argument(which + ": initial_step " + std::to_string(t.initial_step) + " is negative");
        if (t.states.empty()) throw invalid_argument(which + ": the trajectory has no states");
        if (static_cast<std::uint64_t>(t.initial_step) + (t.states.size() - 1) >
            static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
            throw invalid_argument(which + ": the last time step is past the range of int");
        for (std::size_t k = 0; k < t.states.size(); ++k)
            if (!t.states[k].is_finite())
                throw invalid_argument(which + ": state " + std::to_string(k) + " (time step " +
                                       std::to_string(static_cast<std::int64_t>(t.initial_step) + static_cast<std::int64_t>(k)) +
                                       ") has a NaN or infinite field");
    }

    pugi::xml_document doc;
    pugi::xml_node decl = doc.append_child(pugi::node_declaration);
    decl.append_attribute("version") = "1.0";
    decl.append_attribute("encoding") = "utf-8";
    pugi::xml_node root = doc.append_child("CommonRoadSolution");
    root.append_attribute("benchmark_id") = benchmark_id.c_str();
    if (!options.date.empty()) root.append_attribute("date") = options.date.c_str();
    if (options.computation_time >= 0.0)
        root.append_attribute("computation_time") = detail::solution_number(options.computation_time).c_str();
    if (!options.processor_name.empty()) root.append_attribute("processor_name") = options.processor_name.c_str();
    for (const solution_trajectory& t : trajectories) {
        pugi::xml_node traj = root.append_child("ksTrajectory");
        traj.append_attribute("planningProblem") = std::to_string(t.planning_problem).c_str();
        for (std::size_t k = 0; k < t.states.size(); ++k) {
            const ego_state& s = t.states[k];
            pugi::xml_node st = traj.append_child("ksState");
            auto field = [&](const char* name, const std::string& text) { st.append_child(name).text().set(text.c_str()); };
            field("x", detail::solution_number(s.x));
            field("y", detail::solution_number(s.y));
            field("orientation", detail::solution_number(s.heading));
            field("velocity", detail::solution_number(s.speed * std::cos(bicycle.slip_angle(s.steer))));
            field("steeringAngle", detail::solution_number(s.steer));
            field("time", std::to_string(t.initial_step + static_cast<int>(k)));
        }
    }
    std::string out;
    detail::string_writer w;
    w.out = &out;
    doc.save(w, "  ", pugi::format_default, pugi::encoding_utf8);
    return out;
}

/// Writes commonroad_solution_xml(scenario_id, version, trajectories, options, vehicle) to `file`
/// (replacing it). The document is built, and checked, before the file is opened.
/// \throws hype::invalid_argument as commonroad_solution_xml, or naming the file when it cannot be written.
inline void write_commonroad_solution(const std::filesystem::path& file, const std::string& scenario_id,
                                      const std::string& version, std::span<const solution_trajectory> trajectories,
                                      const solution_options& options, const kinematic_bicycle_config& vehicle) {
    const std::string xml = commonroad_solution_xml(scenario_id, version, trajectories, options, vehicle);
    std::ofstream f(file, std::ios::binary | std::ios::trunc);
    if (!f) throw invalid_argument("write_commonroad_solution: cannot open " + file.string() + " for writing");
    f.write(xml.data(), static_cast<std::streamsize>(xml.size()));
    f.close();
    if (!f) throw invalid_argument("write_commonroad_solution: cannot write " + file.string());
}

}  // namespace hype::io
