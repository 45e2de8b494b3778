#pragma once
/// \file
/// Reader of CommonRoad scenario files (XML, format versions 2018b and 2020a) into hype::scene.
///
/// Part of the optional component hype::io (CMake target `hype::io`), which depends on pugixml.
///
/// What is read:
/// - the root `<commonRoad>`: `commonRoadVersion` ("2018b" or "2020a", anything else is an error;
///   scene.format_version), `benchmarkID` (scene.id) and `timeStepSize` (scene.dt, s);
/// - every `<lanelet>`: bounds, line markings of the bounds, predecessors, successors, left and right
///   neighbours with their driving direction, speed limit, lanelet type(s). The speed limit is the
///   lanelet's `<speedLimit>` (2018b, m/s) and/or the value of the speed-limit signs it references
///   through `<trafficSignRef>` (2020a: a `<trafficSignElement>` whose `<trafficSignID>` is "R2-1"
///   (US) or "274" (Germany), its `<additionalValue>` in m/s); where several apply, the lowest wins.
///   Several `<laneletType>` elements are joined with ',' into lane::type;
/// - road users: `<obstacle>` (2018b, `<role>` dynamic or static) and `<dynamicObstacle>` /
///   `<staticObstacle>` (2020a), as hype::agent in file order. `<environmentObstacle>` and
///   `<phantomObstacle>` (buildings and the like, not road users) are ignored;
/// - every `<planningProblem>` as hype::planning_problem.
/// Other elements (intersections, traffic lights, stop lines, location, tags) are ignored.
///
/// Documented rules:
/// - **Values**: a state value (`<orientation>`, `<velocity>`, ...) is its `<exact>` child or, where the
///   file gives an interval (`<intervalStart>`/`<intervalEnd>`), the interval's midpoint. Numbers are
///   decimal floating point with optional surrounding whitespace and an optional leading '+'; anything
///   else in the element (trailing garbage, "nan", "inf", out-of-range values) is an error, and so is a
///   magnitude above commonroad_limits::max_abs_value (1e12), so that sums and midpoints stay finite.
/// - **Time**: a state's `<time>` is an integer step >= 0 (time = step * dt). Tracks must be consecutive
///   steps: the trajectory's states must follow the initial state at step + 1, + 2, ... without gaps;
///   a gap or a non-increasing time is an error.
/// - **Positions**: a state's `<position>` is a `<point>`; an uncertain position given as a `<rectangle>`
///   or `<circle>` is read as its `<center>`.
/// - **Shapes** (agent::length along the heading and agent::width, m): `<rectangle>` gives them directly;
///   a `<circle>` gives its diameter for both; a `<polygon>` gives the extents of its axis-aligned
///   bounding box (x extent as length, y extent as width) in the coordinates it is written in. Only the
///   first shape inside `<shape>` is used. Sizes must be positive.
/// - **Limits** (commonroad_limits; past one, a parse_error naming the element): files of at most 512 MB;
///   coordinates (points, positions) within +-1e8 m; obstacle sizes at most 1000 m; time steps at most
///   1e9; at most 2,000,000 agent states in the scene, counting the static obstacles' repeated poses (so a
///   static obstacle beside a track that starts at step 1e9 is an error, not a 56 GB allocation). Memory
///   the reader cannot get is a parse_error too: no other exception leaves it.
/// - **Static obstacles** become agents with speed 0 and acceleration 0 (has_accel = true), whose one
///   pose is repeated at every step from their initial step to the last step of the dynamic agents
///   (at least their initial step), so that they are present wherever traffic is. Nothing is added
///   when a file has no static obstacles. (Note: such an agent lasts the whole scene and so is an
///   ego candidate of hype::choose_ego, which however prefers the agent that travels farthest.)
/// - **Agent classes** (agent::cls; agent::type keeps the name as written, agent::is_static the role):
///   car, truck, bus, motorcycle, bicycle, pedestrian map to themselves; taxi and parkedVehicle to car;
///   priorityVehicle, train, constructionZone, roadBoundary, building, pillar, median_strip to other;
///   "unknown" and any unrecognised type to unknown.
/// - **Planning problems**: the initial state (position, orientation, velocity, time; acceleration if
///   given; yawRate and slipAngle are ignored). Over all `<goalState>` elements: the first `<time>`
///   interval (intervalStart/intervalEnd, or exact for both) and the union of the `<lanelet ref>` goal
///   lanes (first occurrence order, no duplicates).
/// - **Ids** are non-negative integers; lanelet, obstacle, traffic sign and planning problem ids must be
///   unique within their kind; every lanelet reference (predecessor, successor, adjacentLeft/Right, goal
///   lanelets) and traffic sign reference must name an element of the file.
///
/// Errors: every problem throws hype::parse_error whose message starts with the file name and names the
/// element, e.g. "USA_X.xml: lanelet 3419: leftBound: point 2: <x> is not a number: 'abc'" (element
/// numbers of repeated children such as points and states count from 1). No partially read scene is
/// ever returned.

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <new>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include <pugixml.hpp>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/io/commonroad_values.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/scene.hpp"

namespace hype::io {

namespace detail {

/// A bound (leftBound / rightBound): its points and its line marking.
[[nodiscard]] inline std::vector<vec2> bound_of(const pugi::xml_node& lanelet, const char* name, const where& w,
                                                line_marking& marking) {
    const pugi::xml_node b = child(lanelet, name, w);
    const where wb = w.sub(name);
    std::vector<vec2> pts;
    std::int64_t k = 0;
    for (const pugi::xml_node p : b.children("point")) pts.push_back(point_of(p, wb.sub("point", ++k)));
    marking = line_marking::unknown;
    if (const pugi::xml_node m = b.child("lineMarking")) {
        const std::string_view t = trim(m.text().get());
        if (t == "dashed") marking = line_marking::dashed;
        else if (t == "solid") marking = line_marking::solid;
        else if (t == "broad_dashed") marking = line_marking::broad_dashed;
        else if (t == "broad_solid") marking = line_marking::broad_solid;
        else if (t == "no_marking") marking = line_marking::none;
        else if (t == "unknown") marking = line_marking::unknown;
        else fail(wb, "unknown <lineMarking> " + quote(t));
    }
    return pts;
}

/// Agent class of a CommonRoad obstacle type.
[[nodiscard]] inline agent_class class_of(std::string_view t) noexcept {
    if (t == "car" || t == "taxi" || t == "parkedVehicle") return agent_class::car;
    if (t == "truck") return agent_class::truck;
    if (t == "bus") return agent_class::bus;
    if (t == "motorcycle") return agent_class::motorcycle;
    if (t == "bicycle") return agent_class::bicycle;
    if (t == "pedestrian") return agent_class::pedestrian;
    if (t == "priorityVehicle" || t == "train" || t == "constructionZone" || t == "roadBoundary" || t == "building" ||
        t == "pillar" || t == "median_strip")
        return agent_class::other;
    return agent_class::unknown;
}

/// Length and width of an obstacle's `<shape>` (see the file comment for the rules).
inline void shape_of(const pugi::xml_node& obstacle, const where& w, double& length, double& width) {
    const pugi::xml_node shape = child(obstacle, "shape", w);
    const where ws = w.sub("shape");
    for (const pugi::xml_node s : shape.children()) {
        const std::string_view kind = s.name();
        const where wk = ws.sub(kind);
        if (kind == "rectangle") {
            length = child_number(s, "length", wk);
            width = child_number(s, "width", wk);
        } else if (kind == "circle") {
            length = width = 2.0 * child_number(s, "radius", wk);
        } else if (kind == "polygon") {
            aabb box;
            std::int64_t k = 0;
            for (const pugi::xml_node p : s.children("point")) {
                box.extend(point_of(p, wk.sub("point", ++k)));
            }
            if (k < 3) fail(wk, "has fewer than three points");
            length = box.max.x() - box.min.x();
            width = box.max.y() - box.min.y();
        } else {
            continue;
        }
        if (!(length > 0.0) || !(width > 0.0)) fail(wk, "length and width must be positive");
        if (length > commonroad_limits::max_obstacle_size || width > commonroad_limits::max_obstacle_size)
            fail(wk, "length and width must be at most 1000 m");
        return;
    }
    fail(ws, "has no <rectangle>, <circle> or <polygon>");
}

/// Speed-limit value of a `<trafficSign>`, if it has a speed-limit element (lowest of several).
[[nodiscard]] inline std::optional<double> sign_speed_limit(const pugi::xml_node& sign, const where& w) {
    std::optional<double> limit;
    std::int64_t k = 0;
    for (const pugi::xml_node e : sign.children("trafficSignElement")) {
        const where we = w.sub("trafficSignElement", ++k);
        const std::string_view id = trim(child(e, "trafficSignID", we).text().get());
        if (id != "R2-1" && id != "274") continue;
        const double v = child_number(e, "additionalValue", we);
        if (!(v > 0.0)) fail(we, "speed limit must be positive, got " + quote(trim(e.child("additionalValue").text().get())));
        limit = limit ? std::min(*limit, v) : v;
    }
    return limit;
}

/// Line and column (1-based) of a byte offset.
inline void line_column(std::string_view text, std::ptrdiff_t offset, std::size_t& line, std::size_t& column) {
    const std::size_t off = std::min(static_cast<std::size_t>(std::max<std::ptrdiff_t>(offset, 0)), text.size());
    line = 1;
    std::size_t line_start = 0;
    for (std::size_t i = 0; i < off; ++i)
        if (text[i] == '\n') {
            ++line;
            line_start = i + 1;
        }
    column = off - line_start + 1;
}

/// A lanelet as read, with the references checked once all lanelets are known.
struct pending_lane {
    lane l;
    std::vector<std::int64_t> sign_refs;
};

}  // namespace detail

/// Parses a CommonRoad scenario (format 2018b or 2020a) held in memory.
///
/// \param xml the document text (UTF-8, or any encoding pugixml detects from a BOM).
/// \param name_for_errors how the document is named in error messages (normally its file name).
/// \return the scene: id = benchmarkID, dt = timeStepSize (s), the lane map with its spatial index built,
///         the agents in file order, the planning problems; `source` is left empty (read_commonroad sets it).
/// \throws hype::parse_error on any problem (empty or not well-formed document, wrong root element,
///         unsupported version, missing element or attribute, bad number, duplicate id, dangling
///         reference, invalid lane geometry, gap in a track), with the name and the element in the message.
[[nodiscard]] inline scene parse_commonroad(std::string_view xml, std::string_view name_for_errors) try {
    using detail::fail;
    const detail::where file{nullptr, name_for_errors, std::nullopt};
    if (detail::trim(xml).empty()) fail(file, "empty document");

    pugi::xml_document doc;
    const pugi::xml_parse_result res = doc.load_buffer(xml.data(), xml.size(), pugi::parse_default, pugi::encoding_auto);
    if (res.status == pugi::status_no_document_element) fail(file, "no root element");
    if (!res) {
        std::size_t line = 0, column = 0;
        detail::line_column(xml, res.offset, line, column);
        fail(file, std::string("not well-formed XML: ") + res.description() + " at byte offset " +
                       std::to_string(res.offset) + " (line " + std::to_string(line) + ", column " + std::to_string(column) + ")");
    }
    const pugi::xml_node root = doc.document_element();
    if (!root) fail(file, "no root element");
    if (std::string_view(root.name()) != "commonRoad")
        fail(file, "root element is <" + std::string(root.name()) + ">, expected <commonRoad>");
    // Errors in the root's attributes name the root; errors below it name the element path from the file.
    const detail::where wroot = file.sub("<commonRoad>");
    const detail::where& wr = file;

    const pugi::xml_attribute version_attr = root.attribute("commonRoadVersion");
    if (!version_attr) fail(wroot, "missing attribute commonRoadVersion");
    const std::string_view version = detail::trim(version_attr.value());
    const bool v2018 = version == "2018b";
    if (!v2018 && version != "2020a")
        fail(wroot, "unsupported commonRoadVersion " + detail::quote(version) + " (supported: 2018b, 2020a)");

    scene sc;
    sc.format_version = std::string(version);
    const pugi::xml_attribute id_attr = root.attribute("benchmarkID");
    if (!id_attr) fail(wroot, "missing attribute benchmarkID");
    sc.id = std::string(detail::trim(id_attr.value()));
    if (sc.id.empty()) fail(wroot, "attribute benchmarkID is empty");
    const pugi::xml_attribute dt_attr = root.attribute("timeStepSize");
    if (!dt_attr) fail(wroot, "missing attribute timeStepSize");
    sc.dt = detail::to_number(dt_attr.value(), wroot, "attribute timeStepSize");
    if (!(sc.dt > 0.0)) fail(wroot, "attribute timeStepSize must be positive");

    // Element kinds of the other version are refused rather than silently dropped.
    static constexpr const char* elements_2020[] = {"dynamicObstacle", "staticObstacle"};
    static constexpr const char* elements_2018[] = {"obstacle"};
    for (const char* other : v2018 ? std::span<const char* const>(elements_2020) : std::span<const char* const>(elements_2018))
        if (root.child(other))
            fail(wroot, "<" + std::string(other) + "> is not an element of format " + std::string(version));

    // Traffic signs (2020a), referenced by lanelets: id -> speed limit, if the sign is one.
    std::unordered_map<std::int64_t, std::optional<double>> signs;
    for (const pugi::xml_node s : root.children("trafficSign")) {
        const std::int64_t id = detail::attr_id(s, "id", wr.sub("trafficSign"));
        const detail::where ws = wr.sub("trafficSign", id);
        if (signs.count(id)) fail(ws, "duplicate trafficSign id");
        signs.emplace(id, detail::sign_speed_limit(s, ws));
    }

    // Lanelets.
    std::vector<detail::pending_lane> lanes;
    std::unordered_map<std::int64_t, std::size_t> lane_index;
    for (const pugi::xml_node n : root.children("lanelet")) {
        detail::pending_lane pl;
        lane& l = pl.l;
        l.id = detail::attr_id(n, "id", wr.sub("lanelet"));
        const detail::where wl = wr.sub("lanelet", l.id);
        if (lane_index.count(l.id)) fail(wl, "duplicate lanelet id");
        l.left = detail::bound_of(n, "leftBound", wl, l.left_marking);
        l.right = detail::bound_of(n, "rightBound", wl, l.right_marking);
        for (const pugi::xml_node r : n.children("predecessor")) l.predecessors.push_back(detail::attr_id(r, "ref", wl.sub("predecessor")));
        for (const pugi::xml_node r : n.children("successor")) l.successors.push_back(detail::attr_id(r, "ref", wl.sub("successor")));
        for (auto [name, nb] : {std::pair{"adjacentLeft", &l.left_neighbor}, std::pair{"adjacentRight", &l.right_neighbor}}) {
            const pugi::xml_node a = n.child(name);
            if (!a) continue;
            const detail::where wa = wl.sub(name);
            nb->id = detail::attr_id(a, "ref", wa);
            const pugi::xml_attribute dir = a.attribute("drivingDir");
            if (!dir) fail(wa, "missing attribute drivingDir");
            const std::string_view d = detail::trim(dir.value());
            if (d == "same") nb->same_direction = true;
            else if (d == "opposite") nb->same_direction = false;
            else fail(wa, "attribute drivingDir must be 'same' or 'opposite', got " + detail::quote(d));
        }
        if (const pugi::xml_node sl = n.child("speedLimit")) {
            const double v = detail::to_number(sl.text().get(), wl, "<speedLimit>");
            if (!(v > 0.0)) fail(wl, "<speedLimit> must be positive");
            l.speed_limit = v;
        }
        for (const pugi::xml_node r : n.children("trafficSignRef")) pl.sign_refs.push_back(detail::attr_id(r, "ref", wl.sub("trafficSignRef")));
        for (const pugi::xml_node t : n.children("laneletType")) {
            const std::string_view ty = detail::trim(t.text().get());
            if (ty.empty()) fail(wl, "<laneletType> is empty");
            if (!l.type.empty()) l.type += ',';
            l.type += ty;
        }
        lane_index.emplace(l.id, lanes.size());
        lanes.push_back(std::move(pl));
    }

    // References between lanelets and to traffic signs.
    for (detail::pending_lane& pl : lanes) {
        lane& l = pl.l;
        const detail::where wl = wr.sub("lanelet", l.id);
        auto check = [&](std::int64_t ref, const char* element) {
            if (!lane_index.count(ref)) fail(wl.sub(element), "ref " + std::to_string(ref) + " names no lanelet of the file");
        };
        for (std::int64_t r : l.predecessors) check(r, "predecessor");
        for (std::int64_t r : l.successors) check(r, "successor");
        if (l.left_neighbor.exists()) check(l.left_neighbor.id, "adjacentLeft");
        if (l.right_neighbor.exists()) check(l.right_neighbor.id, "adjacentRight");
        for (std::int64_t r : pl.sign_refs) {
            const auto it = signs.find(r);
            if (it == signs.end()) fail(wl.sub("trafficSignRef"), "ref " + std::to_string(r) + " names no trafficSign of the file");
            if (it->second) l.speed_limit = l.speed_limit ? std::min(*l.speed_limit, *it->second) : *it->second;
        }
    }
    for (detail::pending_lane& pl : lanes) {
        const std::int64_t id = pl.l.id;
        try {
            sc.map.add(std::move(pl.l));
        } catch (const invalid_argument& e) {
            // lane_map names the lane itself ("lane <id>: ..."): keep only the reason.
            std::string_view msg = e.what();
            const std::string prefix = "lane " + std::to_string(id) + ": ";
            if (msg.substr(0, prefix.size()) == prefix) msg.remove_prefix(prefix.size());
            fail(wr.sub("lanelet", id), msg);
        }
    }

    // Obstacles.
    struct static_obstacle {
        std::size_t agent;
        agent_state state;
    };
    std::vector<static_obstacle> statics;
    int last_dynamic_step = -1;
    std::size_t states = 0;  // agent states so far, bounded by commonroad_limits::max_states
    auto count_state = [&](const detail::where& w) {
        if (++states > commonroad_limits::max_states)
            fail(w, "the scene has more than " + std::to_string(commonroad_limits::max_states) + " agent states");
    };
    std::unordered_set<std::int64_t> agent_ids;
    for (const pugi::xml_node o : root.children()) {
        const std::string_view element = o.name();
        if (element != "obstacle" && element != "dynamicObstacle" && element != "staticObstacle") continue;
        bool is_static = element == "staticObstacle";
        agent a;
        a.id = detail::attr_id(o, "id", wr.sub(element));
        const detail::where wo = wr.sub(element, a.id);
        if (!agent_ids.insert(a.id).second) fail(wo, "duplicate obstacle id");
        if (element == "obstacle") {
            const std::string_view role = detail::trim(detail::child(o, "role", wo).text().get());
            if (role == "static") is_static = true;
            else if (role != "dynamic") fail(wo, "<role> must be 'dynamic' or 'static', got " + detail::quote(role));
        }
        const std::string_view type = detail::trim(detail::child(o, "type", wo).text().get());
        if (type.empty()) fail(wo, "<type> is empty");
        a.cls = detail::class_of(type);
        a.type = std::string(type);
        a.is_static = is_static;
        detail::shape_of(o, wo, a.length, a.width);
        const pugi::xml_node init = detail::child(o, "initialState", wo);
        agent_state s0 = detail::state_of(init, wo.sub("initialState"), {!is_static, true});
        if (is_static) {
            s0.speed = 0.0;
            s0.accel = 0.0;
            s0.has_accel = true;
            statics.push_back({sc.agents.size(), s0});
            count_state(wo);
            a.track.push_back(s0);
            sc.agents.push_back(std::move(a));
            continue;
        }
        count_state(wo);
        a.track.push_back(s0);
        if (const pugi::xml_node traj = o.child("trajectory")) {
            const detail::where wt = wo.sub("trajectory");
            std::int64_t k = 0;
            for (const pugi::xml_node s : traj.children("state")) {
                const detail::where ws = wt.sub("state", ++k);
                agent_state st = detail::state_of(s, ws);
                const int prev = a.track.back().step;
                if (st.step <= prev)
                    fail(ws, "time " + std::to_string(st.step) + " does not increase (previous step " + std::to_string(prev) + ")");
                if (st.step != prev + 1)
                    fail(ws, "time " + std::to_string(st.step) + " leaves a gap after step " + std::to_string(prev) +
                                 " (tracks need consecutive steps)");
                count_state(ws);
                a.track.push_back(st);
            }
        }
        last_dynamic_step = std::max(last_dynamic_step, a.last_step());
        sc.agents.push_back(std::move(a));
    }
    // Static obstacles last as long as the dynamic traffic (counted before anything is allocated).
    for (const static_obstacle& so : statics) {
        const std::size_t extra = last_dynamic_step > so.state.step ? static_cast<std::size_t>(last_dynamic_step - so.state.step) : 0;
        states += extra;
        if (states > commonroad_limits::max_states)
            fail(wr.sub(v2018 ? "obstacle" : "staticObstacle", sc.agents[so.agent].id),
                 "repeating its pose up to step " + std::to_string(last_dynamic_step) + " (the last step of the traffic) gives the scene more than " +
                     std::to_string(commonroad_limits::max_states) + " agent states");
    }
    for (const static_obstacle& so : statics) {
        agent& a = sc.agents[so.agent];
        a.track.reserve(a.track.size() + static_cast<std::size_t>(std::max(0, last_dynamic_step - so.state.step)));
        for (int k = so.state.step + 1; k <= last_dynamic_step; ++k) {
            agent_state st = so.state;
            st.step = k;
            a.track.push_back(st);
        }
    }

    // Planning problems.
    std::unordered_set<std::int64_t> problem_ids;
    for (const pugi::xml_node p : root.children("planningProblem")) {
        planning_problem pp;
        pp.id = detail::attr_id(p, "id", wr.sub("planningProblem"));
        const detail::where wp = wr.sub("planningProblem", pp.id);
        if (!problem_ids.insert(pp.id).second) fail(wp, "duplicate planningProblem id");
        pp.initial = detail::state_of(detail::child(p, "initialState", wp), wp.sub("initialState"));
        std::int64_t k = 0;
        for (const pugi::xml_node g : p.children("goalState")) {
            const detail::where wg = wp.sub("goalState", ++k);
            if (const pugi::xml_node t = g.child("time"); t && !pp.goal_time_start) {
                const detail::where wt = wg.sub("time");
                if (const pugi::xml_node e = t.child("exact")) {
                    pp.goal_time_start = pp.goal_time_end = detail::to_step(detail::to_number(e.text().get(), wt, "<exact>"), wt);
                } else {
                    pp.goal_time_start = detail::to_step(detail::child_number(t, "intervalStart", wt), wt);
                    pp.goal_time_end = detail::to_step(detail::child_number(t, "intervalEnd", wt), wt);
                    if (*pp.goal_time_start > *pp.goal_time_end) fail(wt, "<intervalStart> is greater than <intervalEnd>");
                }
            }
            const detail::where wgp = wg.sub("position");
            const detail::where wlr = wgp.sub("lanelet");
            if (const pugi::xml_node pos = g.child("position"))
                for (const pugi::xml_node r : pos.children("lanelet")) {
                    const std::int64_t ref = detail::attr_id(r, "ref", wlr);
                    if (!sc.map.find(ref)) fail(wlr, "ref " + std::to_string(ref) + " names no lanelet of the file");
                    if (std::find(pp.goal_lanes.begin(), pp.goal_lanes.end(), ref) == pp.goal_lanes.end())
                        pp.goal_lanes.push_back(ref);
                }
        }
        sc.problems.push_back(std::move(pp));
    }

    sc.map.build_index();
    return sc;
} catch (const std::bad_alloc&) {
    throw parse_error(std::string(name_for_errors) + ": out of memory while reading the scene");
} catch (const std::length_error&) {
    throw parse_error(std::string(name_for_errors) + ": out of memory while reading the scene");
}

/// Reads a CommonRoad scenario file (format 2018b or 2020a); see parse_commonroad. scene::source is set
/// to `file` as given.
/// \throws hype::parse_error if the file cannot be read or does not parse; the message names the file.
[[nodiscard]] inline scene read_commonroad(const std::filesystem::path& file) {
    const std::string name = file.string();
    std::error_code ec;
    if (std::filesystem::is_directory(file, ec)) throw parse_error(name + ": is a directory, not a file");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw parse_error(name + ": cannot open the file");
    const std::uintmax_t size = std::filesystem::file_size(file, ec);
    if (!ec && size > commonroad_limits::max_file_bytes)
        throw parse_error(name + ": " + std::to_string(size) + " bytes, more than the limit of " +
                          std::to_string(commonroad_limits::max_file_bytes));
    std::string text;
    try {
        text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    } catch (const std::bad_alloc&) {
        throw parse_error(name + ": out of memory reading the file");
    } catch (const std::length_error&) {
        throw parse_error(name + ": out of memory reading the file");
    }
    if (in.bad()) throw parse_error(name + ": error while reading the file");
    scene sc = parse_commonroad(text, name);
    sc.source = name;
    return sc;
}

/// The CommonRoad files of a directory: its regular files (not subdirectories) whose extension is ".xml"
/// (any letter case), sorted by path. \throws hype::parse_error if `dir` is not a directory or cannot be listed.
[[nodiscard]] inline std::vector<std::filesystem::path> list_commonroad_files(const std::filesystem::path& dir) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) throw parse_error(dir.string() + ": not a directory");
    std::vector<std::filesystem::path> out;
    std::filesystem::directory_iterator it(dir, ec), end;
    if (ec) throw parse_error(dir.string() + ": cannot list the directory: " + ec.message());
    for (; it != end; it.increment(ec)) {
        if (ec) break;
        std::error_code fec;
        if (!it->is_regular_file(fec)) continue;
        std::string ext = it->path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        if (ext == ".xml") out.push_back(it->path());
    }
    if (ec) throw parse_error(dir.string() + ": cannot list the directory: " + ec.message());
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace hype::io
