// The command-line tools' inputs: files and folders of CommonRoad files.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include <hype/io/commonroad.hpp>
#include <hype/io/scene_files.hpp>
#include <hype/scene/resample.hpp>
#include <hype/scene/scene.hpp>

#include "split.hpp"

namespace hype_tools {

/// A file `tool` could not read: with --strict, says so and returns true (the tool stops with exit code
/// 1); otherwise reports it in one line and returns false (the tool skips it and goes on).
inline bool stop_at_unreadable(const char* tool, const std::filesystem::path& file, const std::exception& e, bool strict) {
    if (strict) {
        fmt::print(stderr, "{}: {} (--strict: stopping)\n", tool, e.what());
        return true;
    }
    fmt::print(stderr, "{}: skipping {}: {}\n", tool, file.string(), e.what());
    return false;
}

/// The last line of a tool that skipped `skipped` of `total` files (nothing when it skipped none).
inline void report_skipped(const char* tool, std::size_t skipped, std::size_t total) {
    if (skipped > 0) fmt::print(stderr, "{}: {} of {} files could not be read and were skipped\n", tool, skipped, total);
}

/// The CommonRoad files of `inputs` in order: a folder's files (hype::io::list_commonroad_files; a folder
/// that cannot be listed is reported on stderr and skipped), a file as it is. A path that does not exist
/// is reported and ends the tool with exit code 2.
inline std::vector<std::filesystem::path> files_of(const std::vector<std::filesystem::path>& inputs, const char* tool) {
    std::vector<std::filesystem::path> out;
    for (const auto& in : inputs) {
        std::error_code ec;
        if (std::filesystem::is_directory(in, ec)) {
            try {
                for (const auto& f : hype::io::list_commonroad_files(in)) out.push_back(f);
            } catch (const std::exception& e) {
                fmt::print(stderr, "{}: {}\n", tool, e.what());
            }
        } else if (std::filesystem::exists(in, ec)) {
            out.push_back(in);
        } else {
            fmt::print(stderr, "{}: {} does not exist\n", tool, in.string());
            std::exit(2);
        }
    }
    return out;
}

/// How far a file's positions may move from its stated speeds before a tool says so: 20 %.
inline constexpr double speed_mismatch_tolerance = 0.2;

/// One line on stderr when the positions of `sc` (read from `file`) move more than
/// speed_mismatch_tolerance off their stated speeds (hype::speed_position_factor), with the factor; the
/// tool then goes on with the speeds as stated. Returns whether it reported.
inline bool report_speed_mismatch(const char* tool, const std::filesystem::path& file, const hype::scene& sc) {
    const std::optional<double> k = hype::speed_position_factor(sc);
    if (!k || (*k <= 1.0 + speed_mismatch_tolerance && *k >= 1.0 / (1.0 + speed_mismatch_tolerance))) return false;
    fmt::print(stderr, "{}: {}: the positions move {:.2f} x the stated speeds (median over the tracks; more than {:.0f} % off): "
                 "planned and scored with the speeds as stated\n",
                 tool, file.string().c_str(), *k, 100.0 * speed_mismatch_tolerance);
    return true;
}

/// One line on stderr naming, by the file's own type names, the obstacles of `sc` that hype reads as
/// traffic but never plans for (hype::can_be_ego: pedestrians, bicycles, trains, road boundaries, static
/// obstacles, ...), with their counts, e.g. "3 pedestrian, 1 parkedVehicle (static)". Nothing when every
/// obstacle is a vehicle that can be an ego.
inline void report_traffic_only(const char* tool, const std::filesystem::path& file, const hype::scene& sc) {
    std::map<std::string, std::size_t> n;
    for (const hype::agent& a : sc.agents)
        if (!hype::can_be_ego(a)) ++n[(a.type.empty() ? std::string(hype::to_string(a.cls)) : a.type) + (a.is_static ? " (static)" : "")];
    if (n.empty()) return;
    std::string list;
    for (const auto& [type, count] : n) list += (list.empty() ? "" : ", ") + std::to_string(count) + " " + type;
    fmt::print(stderr, "{}: {}: {}: traffic only, never planned for\n", tool, file.string(), list);
}

/// Reads CommonRoad file `file` for `tool` as every tool reads one (hype::io::read_planning_scene):
/// - a scene whose time step is not hype::planner_time_step (0.1 s) is resampled to it
///   (hype::resample_scene: within [0.01, 1] s), in one line on stderr with the steps and the tracks
///   dropped;
/// - a file whose positions move off its stated speeds is reported (report_speed_mismatch), and so are
///   the obstacles it holds that are never egos (report_traffic_only);
/// - a file hype cannot plan on throws hype::parse_error naming it, which the tools report in one line
///   and skip like an unreadable one: no lanelets (nothing to plan on), or no agent with a track.
inline hype::scene read_scene(const char* tool, const std::filesystem::path& file) {
    hype::io::planning_scene_file r = hype::io::read_planning_scene(file, hype::planner_time_step);
    if (r.resampled)
        fmt::print(stderr, "{}: {}: time step {:g} s resampled to {:g} s ({} tracks too short for it dropped)\n", tool,
                     file.string().c_str(), r.file_dt, hype::planner_time_step, r.dropped_agents);
    report_speed_mismatch(tool, file, r.sc);
    report_traffic_only(tool, file, r.sc);
    return std::move(r.sc);
}

/// The site of a file: the site of its name (hype::io::site_of_file).
inline std::string site_of(const std::filesystem::path& file) { return hype::io::site_of_file(file); }

/// `msg` on stderr after the tool's name, then exit code 2.
[[noreturn]] inline void exit_with_usage_error(const char* tool, const std::string& msg) {
    fmt::print(stderr, "{}: {}\n", tool, msg);
    std::exit(2);
}

/// The names of list `part` of a split file (parse_split, tools/split.hpp). Reports on stderr and exits
/// with code 2 if the file is unreadable, over 1 MiB, or not what parse_split reads; every message names
/// the file.
inline std::set<std::string> split_part(const std::filesystem::path& file, const std::string& part, const char* tool) {
    const auto fail = [tool](const std::string& msg) { exit_with_usage_error(tool, msg); };
    std::ifstream in(file, std::ios::binary);
    if (!in) fail("cannot read the split file " + file.string());
    std::string text;
    char buf[65536];
    while (in.read(buf, sizeof buf) || in.gcount() > 0) {
        text.append(buf, static_cast<std::size_t>(in.gcount()));
        if (text.size() > split_file_max_bytes) fail("the split file " + file.string() + " is over 1 MiB");
    }
    try {
        return parse_split(text, file.string(), part);
    } catch (const hype::parse_error& e) {
        exit_with_usage_error(tool, e.what());
    }
}

/// The name under which a split's list holds a file: its stem, its file name or its scenario id
/// (`scene_id`), whichever `names` has; empty if none.
inline std::string split_name(const std::set<std::string>& names, const std::filesystem::path& file, const std::string& scene_id) {
    for (const std::string& n : {file.stem().string(), file.filename().string(), scene_id})
        if (names.count(n)) return n;
    return {};
}

/// Reports on stderr the names of a split part that matched no input file (`matched`: split_name's).
inline void report_unmatched(const std::set<std::string>& names, const std::set<std::string>& matched, const std::string& part,
                             const char* tool) {
    std::size_t missing = 0;
    const std::string* first = nullptr;
    for (const auto& w : names)
        if (!matched.count(w) && missing++ == 0) first = &w;
    if (missing)
        fmt::print(stderr, "{}: {} of the {} files of split part '{}' are not among the inputs ({}, ...)\n", tool, missing,
                     names.size(), part.c_str(), first->c_str());
}

}  // namespace hype_tools
