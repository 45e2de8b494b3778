#pragma once
/// \file
/// The CommonRoad reader's value rules (part of hype::io, see hype/io/commonroad.hpp, whose file comment
/// states them): the limits on what a file may ask, where in the document a value is for the error
/// messages, and the parsing of numbers, ids, time steps, points, positions and states.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

#include <pugixml.hpp>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"

namespace hype::io {

/// Bounds on what a CommonRoad file may ask of the reader (see the file comment).
struct commonroad_limits {
    static constexpr std::uintmax_t max_file_bytes = 512u << 20;
    static constexpr double max_abs_value = 1e12;
    static constexpr double max_abs_coordinate = lane_map::max_coordinate;  ///< m (1e8)
    static constexpr double max_obstacle_size = 1000.0;  ///< m
    static constexpr std::size_t max_states = 2'000'000;
};

namespace detail {

/// Where in the document a value is: a chain of labels ("lanelet 3419", "leftBound", "point 2") below
/// the file name. Built on the stack as the reader descends, formatted only when an error is thrown.
struct where {
    const where* parent = nullptr;
    std::string_view label;
    std::optional<std::int64_t> number;  ///< printed after the label (an id or a 1-based position)

    /// A child location. It points to *this, so *this must outlive it: sub() of a temporary is deleted.
    [[nodiscard]] where sub(std::string_view l, std::optional<std::int64_t> n = std::nullopt) const& noexcept {
        return where{this, l, n};
    }
    where sub(std::string_view, std::optional<std::int64_t> = std::nullopt) const&& = delete;
    [[nodiscard]] std::string str() const {
        std::vector<const where*> chain;
        for (const where* w = this; w; w = w->parent) chain.push_back(w);
        std::string out;
        for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
            if (!out.empty()) out += ": ";
            out += (*it)->label;
            if ((*it)->number) {
                out += ' ';
                out += std::to_string(*(*it)->number);
            }
        }
        return out;
    }
};

/// Throws hype::parse_error "<where>: <what>".
[[noreturn]] inline void fail(const where& w, std::string_view what) {
    throw parse_error(w.str() + ": " + std::string(what));
}

/// The text quoted in an error message (shortened if long).
[[nodiscard]] inline std::string quote(std::string_view s) {
    constexpr std::size_t max_len = 40;
    if (s.size() > max_len) return "'" + std::string(s.substr(0, max_len)) + "...'";
    return "'" + std::string(s) + "'";
}

[[nodiscard]] inline std::string_view trim(std::string_view s) noexcept {
    auto space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; };
    while (!s.empty() && space(s.front())) s.remove_prefix(1);
    while (!s.empty() && space(s.back())) s.remove_suffix(1);
    return s;
}

/// Parses a finite decimal number (whitespace around it and a leading '+' allowed, nothing else).
/// `what` names the value in the error ("<x>", "attribute timeStepSize").
[[nodiscard]] inline double to_number(std::string_view raw, const where& w, std::string_view what) {
    std::string_view s = trim(raw);
    if (s.empty()) fail(w, std::string(what) + " is empty");
    std::string_view digits = s;
    if (digits.front() == '+') {
        digits.remove_prefix(1);
        if (digits.empty() || digits.front() == '+' || digits.front() == '-')
            fail(w, std::string(what) + " is not a number: " + quote(s));
    }
    double v = 0.0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if (ec == std::errc::invalid_argument || end != digits.data() + digits.size())
        fail(w, std::string(what) + " is not a number: " + quote(s));
    if (ec == std::errc::result_out_of_range) fail(w, std::string(what) + " is out of range: " + quote(s));
    if (!std::isfinite(v)) fail(w, std::string(what) + " is not finite: " + quote(s));
    if (std::abs(v) > commonroad_limits::max_abs_value)
        fail(w, std::string(what) + " is out of range (magnitude above 1e12): " + quote(s));
    return v;
}

/// Parses a non-negative decimal integer (an id), whitespace around it allowed.
[[nodiscard]] inline std::int64_t to_id(std::string_view raw, const where& w, std::string_view what) {
    const std::string_view s = trim(raw);
    if (s.empty()) fail(w, std::string(what) + " is empty");
    std::int64_t v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec == std::errc::result_out_of_range) fail(w, std::string(what) + " is out of range: " + quote(s));
    if (ec != std::errc{} || end != s.data() + s.size()) fail(w, std::string(what) + " is not an integer: " + quote(s));
    if (v < 0) fail(w, std::string(what) + " must not be negative: " + quote(s));
    return v;
}

/// The child element `name` of `node`; throws if it is missing.
[[nodiscard]] inline pugi::xml_node child(const pugi::xml_node& node, const char* name, const where& w) {
    const pugi::xml_node c = node.child(name);
    if (!c) fail(w, std::string("missing <") + name + ">");
    return c;
}

/// The number in the text of the child element `name` (required).
[[nodiscard]] inline double child_number(const pugi::xml_node& node, const char* name, const where& w) {
    const pugi::xml_node c = child(node, name, w);
    return to_number(c.text().get(), w, std::string("<") + name + ">");
}

/// The id in attribute `name` (required).
[[nodiscard]] inline std::int64_t attr_id(const pugi::xml_node& node, const char* name, const where& w) {
    const pugi::xml_attribute a = node.attribute(name);
    if (!a) fail(w, std::string("missing attribute ") + name);
    return to_id(a.value(), w, std::string("attribute ") + name);
}

/// The value of a state element: `<exact>` or the midpoint of `<intervalStart>`/`<intervalEnd>`.
[[nodiscard]] inline double value_of(const pugi::xml_node& v, const where& w) {
    if (const pugi::xml_node e = v.child("exact")) return to_number(e.text().get(), w, "<exact>");
    const pugi::xml_node lo = v.child("intervalStart"), hi = v.child("intervalEnd");
    if (!lo || !hi) fail(w, "has neither <exact> nor <intervalStart> and <intervalEnd>");
    const double a = to_number(lo.text().get(), w, "<intervalStart>");
    const double b = to_number(hi.text().get(), w, "<intervalEnd>");
    if (a > b) fail(w, "<intervalStart> is greater than <intervalEnd>");
    return 0.5 * (a + b);
}

/// The value of the state element `name` of `state`, if present.
[[nodiscard]] inline std::optional<double> optional_value(const pugi::xml_node& state, const char* name, const where& w) {
    const pugi::xml_node v = state.child(name);
    if (!v) return std::nullopt;
    return value_of(v, w.sub(name));
}

/// The value of the state element `name` of `state` (required).
[[nodiscard]] inline double required_value(const pugi::xml_node& state, const char* name, const where& w) {
    return value_of(child(state, name, w), w.sub(name));
}

/// The shortest decimal text that reads back as `v`.
[[nodiscard]] inline std::string format(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

/// A number that must be an integer step in [0, 1e9].
[[nodiscard]] inline int to_step(double t, const where& w) {
    if (!(t >= 0.0 && t <= 1e9) || t != std::floor(t)) fail(w, "must be an integer step >= 0, got " + format(t));
    return static_cast<int>(t);
}

/// A `<point>` with `<x>` and `<y>`.
[[nodiscard]] inline vec2 point_of(const pugi::xml_node& p, const where& w) {
    const vec2 v{child_number(p, "x", w), child_number(p, "y", w)};
    if (std::abs(v.x()) > commonroad_limits::max_abs_coordinate || std::abs(v.y()) > commonroad_limits::max_abs_coordinate)
        fail(w, "is more than 1e8 m from the origin");
    return v;
}

/// A state's `<position>`: a point, or the center of a rectangle or circle.
[[nodiscard]] inline vec2 position_of(const pugi::xml_node& state, const where& w) {
    const pugi::xml_node pos = child(state, "position", w);
    const where wp = w.sub("position");
    if (const pugi::xml_node p = pos.child("point")) return point_of(p, wp.sub("point"));
    for (const char* shape : {"rectangle", "circle"})
        if (const pugi::xml_node s = pos.child(shape)) {
            const where ws = wp.sub(shape);
            return point_of(child(s, "center", ws), ws.sub("center"));
        }
    fail(wp, "has no <point> (nor a <rectangle> or <circle> with a <center>)");
}

/// Options of state_of.
struct state_fields {
    bool velocity = true;     ///< <velocity> required
    bool orientation = true;  ///< <orientation> required
};

/// A state (initialState, trajectory/state): position, orientation, time, velocity, acceleration.
[[nodiscard]] inline agent_state state_of(const pugi::xml_node& s, const where& w, state_fields req = {}) {
    agent_state st;
    const vec2 p = position_of(s, w);
    st.x = p.x();
    st.y = p.y();
    if (req.orientation) st.heading = required_value(s, "orientation", w);
    else st.heading = optional_value(s, "orientation", w).value_or(0.0);
    st.step = to_step(required_value(s, "time", w), w.sub("time"));
    if (req.velocity) st.speed = required_value(s, "velocity", w);
    else st.speed = optional_value(s, "velocity", w).value_or(0.0);
    if (const auto a = optional_value(s, "acceleration", w)) {
        st.accel = *a;
        st.has_accel = true;
    }
    return st;
}

}  // namespace detail

}  // namespace hype::io
