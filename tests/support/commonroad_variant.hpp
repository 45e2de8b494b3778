// Test support: a CommonRoad file rewritten at another time step, as a recording at another rate would
// give it (issue 29's fixtures: the bundled 0.1 s NGSIM scenes decimated to 0.2 s and interpolated to
// 0.04 s). Works on the XML itself, independently of hype's reader and of hype::resample_scene:
// - the root's timeStepSize becomes the new step;
// - every dynamic obstacle's states (initialState, then trajectory) are replaced by states at the new
//   steps k whose time k dt lies in the obstacle's logged time span: a state whose time falls on a logged
//   one is copied element for element, text included; between two, x, y, velocity and acceleration are
//   interpolated linearly and the orientation along the shorter arc (the values written in fixed
//   point with 12 decimals, as the schema's xs:decimal wants); an obstacle left with no state is removed;
// - planning problems' goal time intervals [a, b] become the new steps inside [a dt0, b dt0].
// Throws std::runtime_error on a file it cannot rewrite.
#pragma once

#include <pugixml.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace hype_test {

namespace variant_detail {

inline double number_of(const pugi::xml_node& state, const char* element) {
    return state.child(element).child("exact").text().as_double();
}

// Fixed-point decimal (xs:decimal has no exponent), 12 decimals, trailing zeros dropped.
inline std::string text_of(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.12f", v);
    std::string s = buf;
    while (s.size() > 1 && s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
    if (s == "-0") s = "0";
    return s;
}

inline void set_exact(pugi::xml_node state, const char* element, double v) {
    pugi::xml_node e = state.child(element).child("exact");
    if (e) e.text().set(text_of(v).c_str());
}

inline double wrap(double a) {
    a = std::fmod(a + std::numbers::pi, 2.0 * std::numbers::pi);
    if (a < 0.0) a += 2.0 * std::numbers::pi;
    return a - std::numbers::pi;
}

}  // namespace variant_detail

/// Writes `in` at time step `dt` to `out` (see the file comment).
inline void write_commonroad_variant(const std::filesystem::path& in, const std::filesystem::path& out, double dt) {
    using namespace variant_detail;
    pugi::xml_document doc;
    if (!doc.load_file(in.c_str())) throw std::runtime_error(in.string() + ": not readable XML");
    pugi::xml_node root = doc.child("commonRoad");
    const double dt0 = root.attribute("timeStepSize").as_double();
    if (!(dt0 > 0.0) || !(dt > 0.0)) throw std::runtime_error(in.string() + ": no time step");
    const double ratio = dt0 / dt;  // new steps per logged step
    constexpr double tol = 1e-6;
    root.attribute("timeStepSize").set_value(text_of(dt).c_str());
    std::vector<pugi::xml_node> obstacles;
    for (pugi::xml_node o : root.children()) {
        const std::string name = o.name();
        const bool dynamic = name == "dynamicObstacle" ||
                             (name == "obstacle" && std::string(o.child("role").text().get()) == "dynamic");
        if (dynamic) obstacles.push_back(o);
    }
    for (pugi::xml_node o : obstacles) {
        std::vector<pugi::xml_node> logged{o.child("initialState")};
        for (pugi::xml_node s : o.child("trajectory").children("state")) logged.push_back(s);
        const int first = logged.front().child("time").child("exact").text().as_int();
        const int last = first + static_cast<int>(logged.size()) - 1;
        const long k0 = static_cast<long>(std::ceil(first * ratio - tol)), k1 = static_cast<long>(std::floor(last * ratio + tol));
        // The new states, built in a scratch document from copies of the logged ones.
        pugi::xml_document scratch;
        pugi::xml_node made = scratch.append_child("states");
        for (long k = k0; k <= k1; ++k) {
            const double u = static_cast<double>(k) / ratio - first;  // index into `logged`, fractional
            const double r = std::round(u);
            pugi::xml_node s;
            if (std::abs(u - r) <= tol) {
                s = made.append_copy(logged[static_cast<std::size_t>(r)]);
            } else {
                const auto i = static_cast<std::size_t>(std::floor(u));
                const double w = u - static_cast<double>(i);
                const pugi::xml_node a = logged[i], b = logged[i + 1];
                s = made.append_copy(a);
                pugi::xml_node p = s.child("position").child("point");
                const pugi::xml_node pa = a.child("position").child("point"), pb = b.child("position").child("point");
                for (const char* c : {"x", "y"}) {
                    const double va = pa.child(c).text().as_double(), vb = pb.child(c).text().as_double();
                    p.child(c).text().set(text_of(va + w * (vb - va)).c_str());
                }
                const double ha = number_of(a, "orientation"), hb = number_of(b, "orientation");
                set_exact(s, "orientation", ha + w * wrap(hb - ha));
                for (const char* e : {"velocity", "acceleration"})
                    if (a.child(e) && b.child(e)) set_exact(s, e, number_of(a, e) + w * (number_of(b, e) - number_of(a, e)));
            }
            s.child("time").child("exact").text().set(static_cast<long long>(k));
        }
        std::vector<pugi::xml_node> states(made.children().begin(), made.children().end());
        if (states.empty()) {
            root.remove_child(o);
            continue;
        }
        // initialState: the first new state's children; trajectory: the rest.
        pugi::xml_node init = o.child("initialState");
        while (init.first_child()) init.remove_child(init.first_child());
        for (pugi::xml_node c : states.front().children()) init.append_copy(c);
        pugi::xml_node traj = o.child("trajectory");
        if (!traj) traj = o.insert_child_after("trajectory", init);
        while (traj.first_child()) traj.remove_child(traj.first_child());
        for (std::size_t i = 1; i < states.size(); ++i) {
            pugi::xml_node s = traj.append_child("state");
            for (pugi::xml_node c : states[i].children()) s.append_copy(c);
        }
        if (states.size() == 1) o.remove_child(traj);
    }
    for (pugi::xml_node p : root.children("planningProblem"))
        for (pugi::xml_node g : p.children("goalState")) {
            pugi::xml_node t = g.child("time");
            if (!t.child("intervalStart") || !t.child("intervalEnd")) continue;
            const double a = t.child("intervalStart").text().as_double() * ratio, b = t.child("intervalEnd").text().as_double() * ratio;
            t.child("intervalStart").text().set(static_cast<long long>(std::ceil(a - tol)));
            t.child("intervalEnd").text().set(static_cast<long long>(std::floor(b + tol)));
        }
    if (!doc.save_file(out.c_str(), "  ")) throw std::runtime_error(out.string() + ": cannot write");
}

}  // namespace hype_test
