// The field tables of the planner's configuration structs and set_config_field (hype/experiments/config_fields.hpp).

#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "hype/experiments/config_fields.hpp"

namespace {

using hype::planner_config;
using hype::set_config_field;

static_assert(hype::config_struct<planner_config>);
static_assert(hype::config_struct<hype::grid_spec>);
static_assert(!hype::config_struct<double>);
static_assert(std::tuple_size_v<std::remove_cvref_t<decltype(hype::config_fields<planner_config>::fields)>> == 26);

// A leaf's value as text that set_config_field reads back to the same value (shortest round-trip form).
template <class T>
std::string cf_print(const T& v) {
    if constexpr (std::is_same_v<T, bool>) {
        return v ? "true" : "false";
    } else if constexpr (std::is_arithmetic_v<T>) {
        char buf[64];
        const auto r = std::to_chars(buf, buf + sizeof buf, v);
        return std::string(buf, r.ptr);
    } else {
        std::string out;
        for (const double x : v) {
            if (!out.empty()) out += ',';
            out += cf_print(x);
        }
        return out;
    }
}

// Every leaf of `cfg` as (key, printed value), in table order.
std::vector<std::pair<std::string, std::string>> cf_snapshot(const planner_config& cfg) {
    std::vector<std::pair<std::string, std::string>> out;
    hype::for_each_config_leaf(cfg, [&out](std::string_view key, const auto& v) { out.emplace_back(key, cf_print(v)); });
    return out;
}

// `cfg` with every leaf changed (a bool flipped, a number moved, a list one entry longer).
planner_config cf_nudged(planner_config cfg) {
    hype::for_each_config_leaf(cfg, [](std::string_view, auto& v) {
        using T = std::remove_cvref_t<decltype(v)>;
        if constexpr (std::is_same_v<T, bool>) v = !v;
        else if constexpr (std::is_floating_point_v<T>) v = v + static_cast<T>(0.75);
        else if constexpr (std::is_integral_v<T>) v = static_cast<T>(v + 1);
        else v.push_back(-1.25);
    });
    return cfg;
}

// The message of the hype::invalid_argument that set_config_field throws (empty if it throws none).
std::string cf_error(std::string_view key, std::string_view value) {
    planner_config cfg;
    const auto before = cf_snapshot(cfg);
    try {
        set_config_field(cfg, key, value);
    } catch (const hype::invalid_argument& e) {
        EXPECT_EQ(cf_snapshot(cfg), before) << "a refused value changed the configuration: " << key << " = " << value;
        return e.what();
    }
    return {};
}

// "'key' = 'value'" as the messages name a key and its value (appended, not "'" + std::string: GCC 12
// warns wrongly about that, -Wrestrict).
std::string cf_named(std::string_view key, std::string_view value) {
    std::string out = "'";
    out += key;
    out += "' = '";
    out += value;
    out += "'";
    return out;
}

// The names of S's fields in table order.
template <class S>
std::vector<std::string> cf_names() {
    std::vector<std::string> out;
    hype::for_each_config_field<S>([&out](const auto& f) { out.emplace_back(f.name); });
    return out;
}

}  // namespace

TEST(ConfigFields, KnownAnswersForEveryLeafType) {
    planner_config cfg;
    set_config_field(cfg, "cost.alpha", "12.5");
    EXPECT_EQ(cfg.cost.alpha, 12.5);
    set_config_field(cfg, "footprint_margin", "-1e-1");
    EXPECT_EQ(cfg.footprint_margin, -0.1);
    set_config_field(cfg, "cost.outside_occupancy", "0.3");
    EXPECT_EQ(cfg.cost.outside_occupancy, 0.3f);
    set_config_field(cfg, "search.iterations", "1000");
    EXPECT_EQ(cfg.search.iterations, 1000u);
    set_config_field(cfg, "perturbation_levels", "-3");
    EXPECT_EQ(cfg.perturbation_levels, -3);
    set_config_field(cfg, "threads", "4");
    EXPECT_EQ(cfg.threads, 4u);
    set_config_field(cfg, "seed", "18446744073709551615");
    EXPECT_EQ(cfg.seed, UINT64_MAX);
    set_config_field(cfg, "hold_fallback", "false");
    EXPECT_FALSE(cfg.hold_fallback);
    set_config_field(cfg, "hold_fallback", "1");
    EXPECT_TRUE(cfg.hold_fallback);
    set_config_field(cfg, "tie_nominal", "0");
    EXPECT_FALSE(cfg.tie_nominal);
    set_config_field(cfg, "tie_nominal", "true");
    EXPECT_TRUE(cfg.tie_nominal);
    set_config_field(cfg, "brake_offsets", "-1,-2.5,-3");
    EXPECT_EQ(cfg.brake_offsets, (std::vector<double>{-1.0, -2.5, -3.0}));
    set_config_field(cfg, "stop_decels", "-7");
    EXPECT_EQ(cfg.stop_decels, std::vector<double>{-7.0});
    set_config_field(cfg, "stop_decels", "");
    EXPECT_TRUE(cfg.stop_decels.empty());
    set_config_field(cfg, "brake_offsets", "-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1");
    EXPECT_EQ(cfg.brake_offsets.size(), 16u);
    // Nested two levels deep.
    set_config_field(cfg, "cost.footprint.length", "5.25");
    EXPECT_EQ(cfg.cost.footprint.length, 5.25);
    set_config_field(cfg, "layout.grid.rows", "200");
    EXPECT_EQ(cfg.layout.grid.rows, 200);
    EXPECT_EQ(cfg.layout.grid.cols, 400);  // its neighbour untouched
}

TEST(ConfigFields, RefusesAStructKeyNamingItsKeys) {
    for (const char* key : {"cost", "layout.grid", "search"}) {
        const std::string msg = cf_error(key, "1");
        ASSERT_FALSE(msg.empty()) << key;
        EXPECT_NE(msg.find(cf_named(key, "1")), std::string::npos) << msg;
        EXPECT_NE(msg.find("a group of fields"), std::string::npos) << msg;
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
    const std::string msg = cf_error("cost", "1");
    EXPECT_NE(msg.find("cost.footprint.length"), std::string::npos) << msg;
    EXPECT_EQ(msg.find("search.iterations"), std::string::npos) << msg;
}

TEST(ConfigFields, RefusesAnUnknownKeyListingTheSettableKeys) {
    for (const char* key : {"nope", "", "cost.alpha.x", "alpha", "cost.", ".cost.alpha", "Cost.alpha", "layout.grid.row"}) {
        const std::string msg = cf_error(key, "2");
        ASSERT_FALSE(msg.empty()) << key;
        EXPECT_NE(msg.find(cf_named(key, "2") + ": unknown key"), std::string::npos) << msg;
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        for (const std::string& k : hype::config_field_keys()) EXPECT_NE(msg.find(k), std::string::npos) << k;
    }
}

TEST(ConfigFields, RefusesBadValuesNamingKeyAndValue) {
    const std::vector<std::pair<const char*, std::vector<const char*>>> bad{
        {"cost.alpha", {"", "abc", "1.5x", " 1", "1 ", "+1", "inf", "-inf", "nan", "1e999", "0x10", "1,2"}},
        {"cost.outside_occupancy", {"1e39", "nan", ""}},
        {"search.iterations", {"", "1.5", "1e3", "-1", "+5", "18446744073709551616", " 7", "x"}},
        {"perturbation_levels", {"2147483648", "-2147483649", "1.0", ""}},
        {"threads", {"-1", "4294967296"}},
        {"hold_fallback", {"2", "-1", "yes", "True", "", "0.0", "1.5"}},
        {"brake_offsets", {"1,,2", ",1", "1,", ",", "a", "-1;-2", "-1, -2", "inf",
                           "-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1"}},
    };
    for (const auto& [key, values] : bad)
        for (const char* value : values) {
            const std::string msg = cf_error(key, value);
            ASSERT_FALSE(msg.empty()) << key << " = '" << value << "' was accepted";
            EXPECT_NE(msg.find(cf_named(key, value) + ": bad value, expected "), std::string::npos) << msg;
            EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        }
    // More than 16 entries: the message says what a list may hold.
    EXPECT_NE(cf_error("stop_decels", "-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1").find("at most 16"), std::string::npos);
    EXPECT_NE(cf_error("threads", "-1").find("[0, 4294967295]"), std::string::npos);
    // Control characters are escaped, so the message stays one line.
    const std::string msg = cf_error("cost.alpha", "1\n2");
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_NE(msg.find("'1\\x0a2'"), std::string::npos) << msg;
}

TEST(ConfigFields, LeavesTheDomainToValidate) {
    planner_config cfg;
    set_config_field(cfg, "search.iterations", "0");  // the right type: accepted here
    EXPECT_THROW(cfg.validate(), hype::invalid_argument);
    set_config_field(cfg, "search.iterations", "10000001");
    EXPECT_THROW(cfg.validate(), hype::invalid_argument);
    set_config_field(cfg, "search.iterations", "10000000");
    EXPECT_NO_THROW(cfg.validate());
    set_config_field(cfg, "search.iterations", "1");
    EXPECT_NO_THROW(cfg.validate());
    set_config_field(cfg, "footprint_margin", "-1");
    EXPECT_THROW(cfg.validate(), hype::invalid_argument);
}

TEST(ConfigFields, KeepsTheKeysOfTheEvaluationToolsSet) {
    // The keys hype_evaluate's --set took before the table (tools/evaluate.cpp, apply_set).
    const std::vector<std::string> keys = hype::config_field_keys();
    for (const char* k : {"footprint_margin", "contact_clearance", "tie_margin", "brake_offsets", "stop_decels", "stop_jerk",
                          "hold_fallback", "path_steering", "refine_margin", "tie_nominal", "lane_change_margin",
                          "search.mean_weight", "search.iterations", "cost.deviation_cap", "cost.off_road_weight",
                          "cost.contact_weight", "cost.alpha", "cost.beta", "vehicle.max_jerk", "vehicle.accel_min",
                          "vehicle.max_steer_rate"})
        EXPECT_NE(std::find(keys.begin(), keys.end(), k), keys.end()) << k;
}

TEST(ConfigFields, KeysAreEveryLeafInTableOrder) {
    const std::vector<std::string> keys = hype::config_field_keys();
    ASSERT_EQ(keys.size(), 59u);
    EXPECT_EQ(keys.front(), "proposals");
    EXPECT_EQ(keys[1], "search.iterations");
    EXPECT_EQ(keys.back(), "threads");
    EXPECT_NE(std::find(keys.begin(), keys.end(), "layout.grid.y_min"), keys.end());
    EXPECT_EQ(std::set<std::string>(keys.begin(), keys.end()).size(), keys.size());
    // Each key is a distinct member.
    planner_config cfg;
    std::set<const void*> members;
    hype::for_each_config_leaf(cfg, [&members](std::string_view, const auto& v) { members.insert(&v); });
    EXPECT_EQ(members.size(), keys.size());
}

TEST(ConfigFields, EveryKeyRoundTripsItsPrintedValue) {
    for (const planner_config& from : {planner_config{}, cf_nudged(planner_config{})}) {
        const auto printed = cf_snapshot(from);
        ASSERT_EQ(printed.size(), hype::config_field_keys().size());
        planner_config to;
        for (const auto& [key, value] : printed) {
            SCOPED_TRACE(key + " = " + value);
            EXPECT_NO_THROW(set_config_field(to, key, value));
        }
        EXPECT_EQ(cf_snapshot(to), printed);
    }
}

TEST(ConfigFields, EveryKeySetsItsOwnMemberOnly) {
    const planner_config defaults;
    const auto before = cf_snapshot(defaults);
    const auto after = cf_snapshot(cf_nudged(defaults));
    for (std::size_t i = 0; i < before.size(); ++i) {
        SCOPED_TRACE(before[i].first);
        ASSERT_NE(before[i].second, after[i].second);
        planner_config cfg = defaults;
        set_config_field(cfg, before[i].first, after[i].second);
        auto expected = before;
        expected[i].second = after[i].second;
        EXPECT_EQ(cf_snapshot(cfg), expected);
    }
}

TEST(ConfigFields, NamesEveryFieldThePythonModuleNamed) {
    // The classes and fields python/src/bind_planner.cpp listed before the table (and the Python API keeps).
    using hype::config_fields;
    EXPECT_EQ(config_fields<hype::grid_spec>::name, "GridSpec");
    EXPECT_EQ(cf_names<hype::grid_spec>(), (std::vector<std::string>{"rows", "cols", "resolution", "x_min", "y_min"}));
    EXPECT_EQ(config_fields<hype::input_layout>::name, "InputLayout");
    EXPECT_EQ(cf_names<hype::input_layout>(), (std::vector<std::string>{"grid", "history_steps", "future_steps", "marking_width"}));
    EXPECT_EQ(config_fields<hype::mcts_config>::name, "SearchConfig");
    EXPECT_EQ(cf_names<hype::mcts_config>(),
              (std::vector<std::string>{"iterations", "time_budget_s", "horizon", "dt", "steps_per_level", "exploration",
                                        "widening_k", "widening_gamma", "cost_scale", "mean_weight"}));
    EXPECT_EQ(config_fields<hype::vehicle_footprint>::name, "Footprint");
    EXPECT_EQ(cf_names<hype::vehicle_footprint>(), (std::vector<std::string>{"length", "width", "center_offset"}));
    EXPECT_EQ(config_fields<hype::grid_cost_config>::name, "CostConfig");
    EXPECT_EQ(cf_names<hype::grid_cost_config>(),
              (std::vector<std::string>{"alpha", "beta", "footprint", "outside_occupancy", "deviation_cap", "off_road_weight",
                                        "contact_weight", "contact_inset"}));
    EXPECT_EQ(config_fields<hype::kinematic_bicycle_config>::name, "VehicleConfig");
    EXPECT_EQ(cf_names<hype::kinematic_bicycle_config>(),
              (std::vector<std::string>{"wheelbase", "rear_to_reference", "accel_min", "accel_max", "max_steer",
                                        "max_steer_rate", "max_jerk", "max_speed"}));
    EXPECT_EQ(config_fields<hype::gaussian_control_noise>::name, "RolloutNoise");
    EXPECT_EQ(cf_names<hype::gaussian_control_noise>(), (std::vector<std::string>{"accel_sd", "steer_sd"}));
    EXPECT_EQ(config_fields<planner_config>::name, "PlannerConfig");
    EXPECT_EQ(cf_names<planner_config>(),
              (std::vector<std::string>{"proposals", "search", "cost", "vehicle", "accel_step", "steer_step",
                                        "perturbation_levels", "noise", "layout", "rasterize", "use_ego_size",
                                        "max_map_distance", "tie_margin", "footprint_margin", "contact_clearance",
                                        "brake_offsets", "stop_decels", "stop_jerk", "hold_fallback", "path_steering",
                                        "refine_margin", "tie_nominal", "lane_change_margin", "cycle_budget_s", "seed",
                                        "threads"}));
    // Every doc is one line, and every name and doc a NUL-terminated literal (the Python module passes data()).
    const auto literal = [](std::string_view s) { return s.data()[s.size()] == '\0'; };
    EXPECT_TRUE(literal(config_fields<hype::grid_spec>::name) && literal(config_fields<hype::grid_spec>::doc));
    EXPECT_TRUE(literal(config_fields<planner_config>::name) && literal(config_fields<planner_config>::doc));
    hype::for_each_config_field<planner_config>([](const auto& f) {
        EXPECT_FALSE(f.doc.empty()) << f.name;
        EXPECT_EQ(f.doc.find('\n'), std::string_view::npos) << f.name;
        EXPECT_EQ(f.name.data()[f.name.size()], '\0') << f.name;
        EXPECT_EQ(f.doc.data()[f.doc.size()], '\0') << f.name;
    });
}
