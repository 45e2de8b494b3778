#pragma once
/// \file
/// Road users and their recorded tracks.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"

namespace hype {

enum class agent_class : std::uint8_t { unknown, car, truck, bus, motorcycle, bicycle, pedestrian, other };

/// Name of an agent class ("car", "truck", ...).
[[nodiscard]] inline std::string_view to_string(agent_class c) noexcept {
    switch (c) {
        case agent_class::car: return "car";
        case agent_class::truck: return "truck";
        case agent_class::bus: return "bus";
        case agent_class::motorcycle: return "motorcycle";
        case agent_class::bicycle: return "bicycle";
        case agent_class::pedestrian: return "pedestrian";
        case agent_class::other: return "other";
        default: return "unknown";
    }
}

/// One timed state of a track. Position is the center of the agent's box; `speed` is along `heading`.
struct agent_state {
    int step = 0;          ///< time step index: time = step * scene.dt
    double x = 0.0;        ///< m
    double y = 0.0;        ///< m
    double heading = 0.0;  ///< rad
    double speed = 0.0;    ///< m/s
    double accel = 0.0;    ///< m/s^2, meaningful only if has_accel
    bool has_accel = false;

    [[nodiscard]] pose2 pose() const noexcept { return {x, y, heading}; }
    [[nodiscard]] vec2 position() const noexcept { return {x, y}; }
    /// Position, heading and speed are finite, and so is the acceleration when the state has one.
    [[nodiscard]] bool is_finite() const noexcept {
        return pose().is_finite() && std::isfinite(speed) && (!has_accel || std::isfinite(accel));
    }
    /// Velocity vector.
    [[nodiscard]] vec2 velocity() const noexcept { return {speed * std::cos(heading), speed * std::sin(heading)}; }
};

/// A road user: identity, class, box size and a track of states at consecutive steps (no gaps).
struct agent {
    std::int64_t id = 0;
    agent_class cls = agent_class::unknown;
    double length = 0.0;  ///< m, along the heading
    double width = 0.0;   ///< m
    std::vector<agent_state> track;

    [[nodiscard]] bool empty() const noexcept { return track.empty(); }
    [[nodiscard]] int first_step() const noexcept { return track.empty() ? 0 : track.front().step; }
    [[nodiscard]] int last_step() const noexcept { return track.empty() ? -1 : track.back().step; }
    [[nodiscard]] bool present_at(int step) const noexcept { return step >= first_step() && step <= last_step(); }
    /// The state at `step`, or nullptr if the agent is not present then. O(1): tracks have no gaps.
    [[nodiscard]] const agent_state* state_at(int step) const noexcept {
        if (!present_at(step)) return nullptr;
        return &track[static_cast<std::size_t>(step - first_step())];
    }
};

}  // namespace hype
