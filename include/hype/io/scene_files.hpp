#pragma once
/// \file
/// Scene files as the tools and the Python module's runs read them: a CommonRoad file made ready to plan
/// on (read_planning_scene: refused when there is nothing to plan, resampled to the planner's step) and
/// the site of a file for the per-site tables (site_of_benchmark_id).

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>

#include "hype/core/error.hpp"
#include "hype/io/commonroad.hpp"
#include "hype/scene/resample.hpp"
#include "hype/scene/scene.hpp"

namespace hype::io {

/// A file read by read_planning_scene: the scene at the planner's step and what the reading changed.
struct planning_scene_file {
    scene sc;
    double file_dt = 0.0;            ///< the file's own time step, s
    bool resampled = false;          ///< the scene was resampled from file_dt (resample_scene)
    std::size_t dropped_agents = 0;  ///< tracks too short to hold a step at the new rate, dropped
};

/// Reads CommonRoad file `file` (read_commonroad) for planning at time step `dt`:
/// - a file with no lanelets (nothing to plan along) or no obstacle with a track (nobody to plan for)
///   throws hype::parse_error naming it;
/// - a scene at another step is resampled to `dt` (hype::resample_scene: steps within [0.01, 1] s); one
///   it cannot resample (a gap in a track, a step out of range) throws hype::parse_error naming the file.
/// A scene at `dt` already comes back as read.
[[nodiscard]] inline planning_scene_file read_planning_scene(const std::filesystem::path& file, double dt = planner_time_step) {
    scene sc = read_commonroad(file);
    if (sc.map.lanes().empty())
        throw parse_error(file.string() + ": no lanelets: hype plans along lanes and cannot plan this scene");
    if (sc.agents.empty()) throw parse_error(file.string() + ": no obstacles: there is nobody to plan for");
    planning_scene_file out;
    out.file_dt = sc.dt;
    resample_result r;
    try {
        r = resample_scene(std::move(sc), dt);
    } catch (const invalid_argument& e) {
        throw parse_error(file.string() + ": " + e.what());
    }
    out.sc = std::move(r.sc);
    out.resampled = r.resampled;
    out.dropped_agents = r.dropped_agents;
    return out;
}

/// The site of a CommonRoad benchmark id (or a file name without its extension), by the id's grammar
/// [C-]COUNTRY_SCENE-CONFIGURATION_PREDICTION[-VERSION]: COUNTRY_SCENE, without the "C-" that marks a
/// cooperative scenario. USA_US101-3_3_T-1 -> USA_US101, C-DEU_B471-1_1_T-1 -> DEU_B471. A name with no
/// '-' after the prefix is its own site.
[[nodiscard]] inline std::string site_of_benchmark_id(std::string_view id) {
    if (id.size() > 2 && id.starts_with("C-")) id.remove_prefix(2);
    const auto dash = id.find('-');
    return std::string(dash == std::string_view::npos || dash == 0 ? id : id.substr(0, dash));
}

/// The site of file `file`: site_of_benchmark_id of its name without the extension.
[[nodiscard]] inline std::string site_of_file(const std::filesystem::path& file) { return site_of_benchmark_id(file.stem().string()); }

}  // namespace hype::io
