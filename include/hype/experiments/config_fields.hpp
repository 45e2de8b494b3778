#pragma once
/// \file
/// One field table for the planner's configuration structs (planner_config and the seven structs it
/// holds): for each struct its Python class name, its doc and its fields (name, member pointer, doc).
/// The Python module builds its configuration classes from these tables (python/src/bind_planner.cpp),
/// and hype::set_config_field sets a field by its dotted key ("cost.alpha", "layout.grid.rows") from a
/// command-line value, so both name the same fields the same way.

#include <charconv>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"
#include "hype/cost/footprint.hpp"
#include "hype/cost/grid_cost.hpp"
#include "hype/dynamics/controls.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/planner/planner.hpp"
#include "hype/raster/inputs.hpp"
#include "hype/search/mcts.hpp"

namespace hype {

/// One field of the configuration struct S: its name, the member it is and its doc (the Python
/// attribute's name and docstring). Built from string literals only, so name.data() and doc.data() are
/// NUL-terminated.
template <class S, class M>
struct config_field {
    using struct_type = S;  ///< the struct the field belongs to
    using value_type = M;   ///< the field's type: a leaf (number, bool, list) or a struct with a table

    std::string_view name;  ///< the field's name, as Python spells the attribute
    M S::*member;           ///< the member
    std::string_view doc;   ///< one line: what the field is, with its unit

    template <std::size_t N, std::size_t D>
    consteval config_field(const char (&field_name)[N], M S::*field_member, const char (&field_doc)[D])
        : name(field_name, N - 1), member(field_member), doc(field_doc, D - 1) {}
};

/// The field table of a configuration struct S: specialized for each of the planner's configuration
/// structs with `static constexpr std::string_view name` (the Python class name), `doc` (its docstring)
/// and `fields` (a std::tuple of config_field<S, M>, in the order Python lists them). The primary
/// template is empty: a struct without a table is not a config_struct.
template <class S>
struct config_fields {};

/// A struct with a field table (config_fields<S> specialized).
template <class S>
concept config_struct = requires {
    { config_fields<S>::name } -> std::convertible_to<std::string_view>;
    { config_fields<S>::doc } -> std::convertible_to<std::string_view>;
    std::tuple_size<std::remove_cvref_t<decltype(config_fields<S>::fields)>>::value;
};

template <>
struct config_fields<grid_spec> {
    static constexpr std::string_view name = "GridSpec";
    static constexpr std::string_view doc = "An ego-centric grid: rows x cols square cells, lower-left corner (x_min, y_min).";
    static constexpr auto fields = std::tuple{
        config_field{"rows", &grid_spec::rows, "cells along y"},
        config_field{"cols", &grid_spec::cols, "cells along x"},
        config_field{"resolution", &grid_spec::resolution, "m per cell"},
        config_field{"x_min", &grid_spec::x_min, "m"},
        config_field{"y_min", &grid_spec::y_min, "m"},
    };
};

template <>
struct config_fields<input_layout> {
    static constexpr std::string_view name = "InputLayout";
    static constexpr std::string_view doc = "The raster inputs: grid, history and future steps.";
    static constexpr auto fields = std::tuple{
        config_field{"grid", &input_layout::grid, "the grid of every channel"},
        config_field{"history_steps", &input_layout::history_steps, "past steps in P besides the current one"},
        config_field{"future_steps", &input_layout::future_steps, "proposal steps in E"},
        config_field{"marking_width", &input_layout::marking_width, "m, width of a drawn lane bound"},
    };
};

template <>
struct config_fields<mcts_config> {
    static constexpr std::string_view name = "SearchConfig";
    static constexpr std::string_view doc = "The MCTS of each proposal.";
    static constexpr auto fields = std::tuple{
        config_field{"iterations", &mcts_config::iterations, "iteration budget (the paper: 200)"},
        config_field{"time_budget_s", &mcts_config::time_budget_s, "optional wall-clock budget, s (0: none)"},
        config_field{"horizon", &mcts_config::horizon, "simulation steps (30: 3 s at 10 Hz)"},
        config_field{"dt", &mcts_config::dt, "s per step"},
        config_field{"steps_per_level", &mcts_config::steps_per_level, "simulation steps per tree level"},
        config_field{"exploration", &mcts_config::exploration, "UCB constant c"},
        config_field{"widening_k", &mcts_config::widening_k, "progressive widening k"},
        config_field{"widening_gamma", &mcts_config::widening_gamma, "progressive widening gamma"},
        config_field{"cost_scale", &mcts_config::cost_scale, "reward = cost_scale / (cost_scale + cost)"},
        config_field{"mean_weight", &mcts_config::mean_weight, "weight of the mean-over-time term"},
    };
};

template <>
struct config_fields<vehicle_footprint> {
    static constexpr std::string_view name = "Footprint";
    static constexpr std::string_view doc = "The ego's box in the cost.";
    static constexpr auto fields = std::tuple{
        config_field{"length", &vehicle_footprint::length, "m"},
        config_field{"width", &vehicle_footprint::width, "m"},
        config_field{"center_offset", &vehicle_footprint::center_offset, "m, box center ahead of the reference point"},
    };
};

template <>
struct config_fields<grid_cost_config> {
    static constexpr std::string_view name = "CostConfig";
    static constexpr std::string_view doc = "The grid cost: occupancy, deviation and the optional terms.";
    static constexpr auto fields = std::tuple{
        config_field{"alpha", &grid_cost_config::alpha, "weight of the occupancy term"},
        config_field{"beta", &grid_cost_config::beta, "weight of the deviation term, 1/m^2"},
        config_field{"footprint", &grid_cost_config::footprint, "the ego's box (the planner uses the ego agent's by default)"},
        config_field{"outside_occupancy", &grid_cost_config::outside_occupancy, "occupancy of cells outside the grid"},
        config_field{"deviation_cap", &grid_cost_config::deviation_cap, "bound of the weighted deviation term (inf: none)"},
        config_field{"off_road_weight", &grid_cost_config::off_road_weight, "weight of the drivable-area term (0: off)"},
        config_field{"contact_weight", &grid_cost_config::contact_weight, "weight of the contact term (0: off)"},
        config_field{"contact_inset", &grid_cost_config::contact_inset, "m removed from each side for the contact term"},
    };
};

template <>
struct config_fields<kinematic_bicycle_config> {
    static constexpr std::string_view name = "VehicleConfig";
    static constexpr std::string_view doc = "The kinematic bicycle's geometry and limits.";
    static constexpr auto fields = std::tuple{
        config_field{"wheelbase", &kinematic_bicycle_config::wheelbase, "L, m"},
        config_field{"rear_to_reference", &kinematic_bicycle_config::rear_to_reference, "m from the rear axle to the reference point"},
        config_field{"accel_min", &kinematic_bicycle_config::accel_min, "m/s^2"},
        config_field{"accel_max", &kinematic_bicycle_config::accel_max, "m/s^2"},
        config_field{"max_steer", &kinematic_bicycle_config::max_steer, "rad"},
        config_field{"max_steer_rate", &kinematic_bicycle_config::max_steer_rate, "rad/s"},
        config_field{"max_jerk", &kinematic_bicycle_config::max_jerk, "m/s^3"},
        config_field{"max_speed", &kinematic_bicycle_config::max_speed, "m/s"},
    };
};

template <>
struct config_fields<gaussian_control_noise> {
    static constexpr std::string_view name = "RolloutNoise";
    static constexpr std::string_view doc = "The rollouts' control noise.";
    static constexpr auto fields = std::tuple{
        config_field{"accel_sd", &gaussian_control_noise::accel_sd, "m/s^2"},
        config_field{"steer_sd", &gaussian_control_noise::steer_sd, "rad"},
    };
};

template <>
struct config_fields<planner_config> {
    static constexpr std::string_view name = "PlannerConfig";
    static constexpr std::string_view doc =
        "The planner's configuration (hype's preset by default; PlannerConfig.preset('paper') "
        "for the paper's method). Fields as in include/hype/planner/planner.hpp.";
    static constexpr auto fields = std::tuple{
        config_field{"proposals", &planner_config::proposals, "K"},
        config_field{"search", &planner_config::search, "the MCTS"},
        config_field{"cost", &planner_config::cost, "the grid cost"},
        config_field{"vehicle", &planner_config::vehicle, "the kinematic bicycle"},
        config_field{"accel_step", &planner_config::accel_step, "candidate perturbation of the acceleration, m/s^2"},
        config_field{"steer_step", &planner_config::steer_step, "candidate perturbation of the steering, rad"},
        config_field{"perturbation_levels", &planner_config::perturbation_levels, "offsets -n..n of each step"},
        config_field{"noise", &planner_config::noise, "rollout noise"},
        config_field{"layout", &planner_config::layout, "grid and raster channels"},
        config_field{"rasterize", &planner_config::rasterize, "build the raster inputs X and E"},
        config_field{"use_ego_size", &planner_config::use_ego_size, "footprint = the ego agent's box"},
        config_field{"max_map_distance", &planner_config::max_map_distance, "m: farther from every lane is off the map"},
        config_field{"tie_margin", &planner_config::tie_margin, "refined costs this close to the lowest are ties"},
        config_field{"footprint_margin", &planner_config::footprint_margin, "m added to each side of the ego box"},
        config_field{"contact_clearance", &planner_config::contact_clearance, "m around the ego box for the contact term"},
        config_field{"brake_offsets", &planner_config::brake_offsets, "extra acceleration offsets (a list; assign a new list)"},
        config_field{"stop_decels", &planner_config::stop_decels, "stop fallbacks' decelerations (a list; assign a new list)"},
        config_field{"stop_jerk", &planner_config::stop_jerk, "jerk limit of the stop fallbacks, m/s^3"},
        config_field{"hold_fallback", &planner_config::hold_fallback, "the hold-speed fallback"},
        config_field{"path_steering", &planner_config::path_steering, "steer along the proposal's path by position"},
        config_field{"refine_margin", &planner_config::refine_margin, "a refinement must lower the cost by more than this"},
        config_field{"tie_nominal", &planner_config::tie_nominal, "ties must also tie in their nominal cost"},
        config_field{"lane_change_margin", &planner_config::lane_change_margin,
                     "a lane change must cost less than keeping the lane by more than this"},
        config_field{"cycle_budget_s", &planner_config::cycle_budget_s, "wall-clock budget of a cycle, s (0: none, deterministic)"},
        config_field{"seed", &planner_config::seed, "searches draw from rng::derive(seed, k)"},
        config_field{"threads", &planner_config::threads, "> 1: the K searches in parallel (same result)"},
    };
};

/// Calls `f(field)` for every config_field of S's table, in table order.
template <config_struct S, class F>
constexpr void for_each_config_field(F&& f) {
    std::apply([&f](const auto&... field) { (f(field), ...); }, config_fields<S>::fields);
}

/// Calls `f(key, value)` for every leaf of `object` (a field whose type has no table of its own), in
/// table order, nested tables in place: `key` is the dotted path from `object` ("cost.footprint.length"
/// from a planner_config), prefixed by `prefix` and a dot when `prefix` is not empty; `value` is a
/// reference to the member (const when `object` is).
template <class S, class F>
    requires config_struct<std::remove_const_t<S>>
void for_each_config_leaf(S& object, F&& f, std::string_view prefix = {}) {
    for_each_config_field<std::remove_const_t<S>>([&](const auto& field) {
        std::string key = prefix.empty() ? std::string(field.name) : std::string(prefix) + "." + std::string(field.name);
        auto& value = object.*field.member;
        if constexpr (config_struct<std::remove_cvref_t<decltype(value)>>)
            for_each_config_leaf(value, f, key);
        else
            f(std::string_view(key), value);
    });
}

/// Every key hype::set_config_field takes: each leaf of planner_config's table as a dotted key, in table
/// order ("proposals", "search.iterations", ..., "cost.footprint.length", ..., "threads").
[[nodiscard]] inline std::vector<std::string> config_field_keys() {
    std::vector<std::string> keys;
    const planner_config defaults{};
    for_each_config_leaf(defaults, [&keys](std::string_view key, const auto&) { keys.emplace_back(key); });
    return keys;
}

namespace detail {

/// At most this many entries in a list value of set_config_field (planner_config::validate's bound of
/// brake_offsets and stop_decels).
inline constexpr std::size_t config_list_max = 16;

// `text` in single quotes for a one-line message: control characters as \xNN.
inline std::string config_quoted(std::string_view text) {
    static constexpr char hex[] = "0123456789abcdef";
    std::string out = "'";
    for (const char c : text) {
        const auto u = static_cast<unsigned char>(c);
        if (u < 0x20 || u == 0x7f) {
            out += "\\x";
            out += hex[u >> 4];
            out += hex[u & 0xf];
        } else {
            out += c;
        }
    }
    return out + "'";
}

// The whole of `text` as a T (a finite number or an integer in T's range); false when it is not one.
template <class T>
[[nodiscard]] bool parse_config_number(std::string_view text, T& out) {
    const char* const end = text.data() + text.size();
    T x{};
    std::from_chars_result r;
    if constexpr (std::is_floating_point_v<T>)
        r = std::from_chars(text.data(), end, x, std::chars_format::general);
    else
        r = std::from_chars(text.data(), end, x, 10);
    if (text.empty() || r.ec != std::errc{} || r.ptr != end) return false;
    if constexpr (std::is_floating_point_v<T>)
        if (!std::isfinite(x)) return false;
    out = x;
    return true;
}

// The whole of `text` as a value of a leaf of type T; false (and `out` unchanged) when it is not one, and
// `expected` then says what was expected.
template <class T>
[[nodiscard]] bool parse_config_value(std::string_view text, T& out, std::string& expected) {
    if constexpr (std::is_same_v<T, bool>) {
        expected = "1, 0, true or false";
        if (text == "1" || text == "true") out = true;
        else if (text == "0" || text == "false") out = false;
        else return false;
        return true;
    } else if constexpr (std::is_floating_point_v<T>) {
        expected = "a finite decimal number";
        return parse_config_number(text, out);
    } else if constexpr (std::is_integral_v<T>) {
        expected = "a decimal integer in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                   std::to_string(std::numeric_limits<T>::max()) + "]";
        return parse_config_number(text, out);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
        expected = "a comma list of at most " + std::to_string(config_list_max) +
                   " finite decimal numbers, with no empty item (empty: no entries)";
        std::vector<double> list;
        for (std::size_t from = 0; !text.empty();) {
            const std::size_t comma = text.find(',', from);
            const std::string_view item = text.substr(from, comma == std::string_view::npos ? std::string_view::npos : comma - from);
            double x = 0.0;
            if (list.size() == config_list_max || !parse_config_number(item, x)) return false;
            list.push_back(x);
            if (comma == std::string_view::npos) break;
            from = comma + 1;
        }
        out = std::move(list);
        return true;
    } else {
        static_assert(sizeof(T) == 0, "hype::set_config_field: a leaf type it cannot parse");
    }
}

}  // namespace detail

/// Sets the field of `cfg` named by the dotted `key` (one of config_field_keys(): "cost.alpha",
/// "search.iterations", "cost.footprint.length", "layout.grid.rows") from `value`, which the leaf's type
/// decides how to read:
///  - double, float: the whole value a finite decimal number ("0.5", "-2", "1e3"; no "inf", "nan", spaces
///    or "+");
///  - integers: the whole value a decimal integer in the type's range (unsigned types: no minus sign);
///  - bool: "1", "0", "true" or "false";
///  - std::vector<double> (brake_offsets, stop_decels): a comma list of such numbers ("-2,-4"), at most 16,
///    with no empty item; an empty value is the empty list.
/// Throws hype::invalid_argument, in one line naming the key and the value, for a key that names a struct
/// (such as "cost") rather than one of its fields (the message lists its keys), for an unknown key (the
/// message lists every settable key) and for a value the leaf cannot read; `cfg` is then unchanged. It
/// does not call planner_config::validate (the caller does, once all fields are set), so a value of the
/// right type but out of the field's domain passes here: so the bound [1, 1e7] of search.iterations is
/// mcts_config::validate's, which planner_config::validate calls.
inline void set_config_field(planner_config& cfg, std::string_view key, std::string_view value) {
    const std::string what = "set_config_field: " + detail::config_quoted(key) + " = " + detail::config_quoted(value);
    bool found = false;
    std::string expected, below, all;
    for_each_config_leaf(cfg, [&](std::string_view leaf, auto& member) {
        all += (all.empty() ? "" : ", ") + std::string(leaf);
        if (leaf == key) {
            found = true;
            if (!detail::parse_config_value(value, member, expected))
                throw invalid_argument(what + ": bad value, expected " + expected);
        } else if (leaf.size() > key.size() && leaf.starts_with(key) && leaf[key.size()] == '.') {
            below += (below.empty() ? "" : ", ") + std::string(leaf);
        }
    });
    if (found) return;
    if (!below.empty()) throw invalid_argument(what + ": a group of fields, not one; set one of " + below);
    throw invalid_argument(what + ": unknown key; the settable keys: " + all);
}

}  // namespace hype
