#pragma once
/// \file
/// Road users and their recorded tracks.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hype/core/error.hpp"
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
    /// The obstacle type as the file names it (CommonRoad's `<type>`: "parkedVehicle", "train",
    /// "roadBoundary", ...), which `cls` groups; empty for agents built in code.
    std::string type;
    /// A static obstacle of the file (its one pose repeated at every step): traffic, never an ego, and
    /// never driven by the reactive traffic.
    bool is_static = false;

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

/// Whether a class is a vehicle hype can plan for or drive as reactive traffic: car, truck, bus,
/// motorcycle, and unknown (as a vehicle). Bicycles, pedestrians and the rest (trains, road boundaries,
/// buildings, ...) are traffic only.
[[nodiscard]] inline bool is_vehicle(agent_class c) noexcept {
    return c == agent_class::car || c == agent_class::truck || c == agent_class::bus || c == agent_class::motorcycle ||
           c == agent_class::unknown;
}

/// Whether an agent can be an ego (planned for, in open and closed loop): a vehicle (is_vehicle) with a
/// track that is not a static obstacle.
[[nodiscard]] inline bool can_be_ego(const agent& a) noexcept { return is_vehicle(a.cls) && !a.is_static && !a.empty(); }

/// Largest length and width (m) of a box the planner takes as its ego's footprint: a road vehicle's,
/// with room to spare (an articulated bus is 18 m long, a road train 53 m).
inline constexpr double max_vehicle_box = 100.0;

/// Throws hype::invalid_argument, naming the agent, unless its box is a vehicle's: length and width in
/// (0, max_vehicle_box] m. The planner's footprint is the ego's box, and a box far larger than the grid
/// would make every cost evaluation pay for it (found by hype_fuzz_planner_case: 24 s for one plan of a
/// 10^6 m ego).
inline void require_vehicle_box(const agent& a) {
    if (!(a.length > 0.0 && a.length <= max_vehicle_box && a.width > 0.0 && a.width <= max_vehicle_box))
        throw invalid_argument("planner: the ego's box (agent " + std::to_string(a.id) + ", " + std::to_string(a.length) + " x " +
                               std::to_string(a.width) + " m) is not a vehicle's: each side must be in (0, 100] m");
}

/// Which recent states recent_motion_of measures the heading change and the distance over.
struct recent_motion_options {
    /// Steps back from the current state (the window has window_steps + 1 states); clipped to the states
    /// there are unless `require_full_window`.
    std::size_t window_steps = 10;
    /// With fewer than window_steps + 1 states: no window at all (heading change and distance 0, so a
    /// caller's `distance > 1` test gives no steering) instead of the states there are.
    bool require_full_window = false;
};

/// What an initial ego state takes from a road user's recent states: its speed, its acceleration, and the
/// heading change and distance over a window of its last steps (the curvature heading_change / distance,
/// from which a caller derives the steering atan(L kappa)). Callers keep their own clamps and frames.
struct recent_motion {
    double speed = 0.0;           ///< m/s: the current speed, clipped at 0
    double accel = 0.0;           ///< m/s^2: logged, else (v_now - v_prev) / dt, else 0; not clamped, maybe not finite
    double heading_change = 0.0;  ///< rad: wrap_angle(current heading - the window's first state's heading)
    double distance = 0.0;        ///< m: the path length over the window (sum of the steps' straight lengths)
};

/// The recent motion of `states` (consecutive states, oldest first; the last is the current one, so
/// `states` must not be empty) at time step `dt` s: speed and acceleration from the last one or two
/// states, heading change and distance over the last `opt.window_steps` steps (recent_motion_options).
/// E.g. states at (0, 0), (3, 4), (6, 8) with headings 0, 0.1, 0.3: distance 10 and heading change 0.3 over
/// the window of 2 steps (or more), 5 and 0.2 over 1 step.
[[nodiscard]] inline recent_motion recent_motion_of(std::span<const agent_state> states, double dt,
                                                     const recent_motion_options& opt = {}) {
    if (states.empty()) throw invalid_argument("recent_motion_of: no states");
    const std::size_t n = states.size();
    const agent_state& now = states[n - 1];
    recent_motion m;
    m.speed = std::max(0.0, now.speed);
    if (now.has_accel)
        m.accel = now.accel;
    else if (n >= 2)
        m.accel = (now.speed - states[n - 2].speed) / dt;
    if (opt.require_full_window && n - 1 < opt.window_steps) return m;
    const std::size_t back = std::min(opt.window_steps, n - 1);
    for (std::size_t k = n - 1 - back; k + 1 < n; ++k)
        m.distance += std::hypot(states[k + 1].x - states[k].x, states[k + 1].y - states[k].y);
    m.heading_change = wrap_angle(now.heading - states[n - 1 - back].heading);
    return m;
}

}  // namespace hype
