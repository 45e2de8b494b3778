#pragma once
/// \file
/// A scene at another time step: hype plans, scores and simulates at 0.1 s (planner_time_step), and
/// recordings come at 0.04 s (25 Hz), 0.1 s or 0.2 s and more. resample_scene() gives a scene at any
/// step from 0.01 s to 1 s, so that every case, episode and metric keeps its meaning in seconds: 1 s of
/// history and 3 s of future are 10 and 30 steps of the resampled scene, whatever the file's step.
///
/// The rules:
/// - **Times.** The resampled scene has step `dt`; its step k is time k dt. An agent's track, which
///   covers the times [first dt0, last dt0] of the source (step dt0), covers the new steps k with k dt in
///   that interval (to within 1e-6 of a step). A track that holds no such time (a state or two between
///   two new steps) is dropped and counted (resample_result::dropped_agents).
/// - **States.** At a new time that falls on a source sample (to within 1e-6 of a source step) the state
///   is that sample, exactly. Between two samples, position, speed and acceleration are interpolated
///   linearly, and the heading along the shorter arc from one sample's heading to the next (unwrapped:
///   h_i + w wrap(h_(i+1) - h_i)). The acceleration is kept only where both samples have one.
/// - **Gaps.** A track whose steps are not consecutive is refused (hype::invalid_argument naming the
///   agent and the steps), never bridged: the CommonRoad reader already refuses such files.
/// - **Planning problems.** The initial state's time goes to the nearest new step (its state is kept
///   as is); a goal time interval [a, b] (steps of the source) becomes the new steps inside [a dt0,
///   b dt0], or the nearest one where none is inside.
/// - The map, ids, classes, sizes, `id`, `source` and `format_version` are kept.
/// A scene already at `dt` (to within 1e-9 s) is returned unchanged, so 0.1 s files are read as before.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// The planner's, the controller's and the metrics' time step: 0.1 s (10 Hz). Tools resample every scene
/// read from a file to it.
inline constexpr double planner_time_step = 0.1;

/// The time steps resample_scene accepts, for the source and the result: [0.01 s, 1 s].
inline constexpr double min_time_step = 0.01;
inline constexpr double max_time_step = 1.0;

/// At most this many agent states in a resampled scene (a 1 s scene of 2,000,000 states would become
/// 20,000,000 at 0.1 s): past it, resample_scene throws instead of allocating gigabytes.
inline constexpr std::size_t max_resampled_states = 4'000'000;

/// What resample_scene returns: the scene and what it dropped.
struct resample_result {
    scene sc;
    bool resampled = false;          ///< false: the source was already at the step and is returned as is
    std::size_t dropped_agents = 0;  ///< tracks that held no time of the new step (see the file comment)
};

namespace resample_detail {

// Whether u lies within tol of an integer, and which (in k).
inline bool near_integer(double u, double tol, long long& k) {
    const double r = std::round(u);
    if (std::abs(u - r) > tol) return false;
    k = static_cast<long long>(r);
    return true;
}

inline agent_state interpolate(const agent_state& a, const agent_state& b, double w) {
    agent_state s;
    s.x = a.x + w * (b.x - a.x);
    s.y = a.y + w * (b.y - a.y);
    s.heading = a.heading + w * wrap_angle(b.heading - a.heading);
    s.speed = a.speed + w * (b.speed - a.speed);
    s.has_accel = a.has_accel && b.has_accel;
    s.accel = s.has_accel ? a.accel + w * (b.accel - a.accel) : 0.0;
    return s;
}

}  // namespace resample_detail

/// `sc` at time step `dt` (see the file comment). Throws hype::invalid_argument when sc.dt or dt is
/// outside [min_time_step, max_time_step] or not finite, when a track has a gap or a state that is not
/// finite, or when the result would hold more than max_resampled_states states. `sc` is taken by value:
/// pass an rvalue to move a scene that needs no resampling (or its map) into the result.
[[nodiscard]] inline resample_result resample_scene(scene sc, double dt) {
    const auto step_ok = [](double v) { return std::isfinite(v) && v >= min_time_step - 1e-12 && v <= max_time_step + 1e-12; };
    if (!step_ok(sc.dt))
        throw invalid_argument("resample_scene: scene " + sc.id + ": time step " + std::to_string(sc.dt) +
                               " s is outside [0.01, 1] s");
    if (!step_ok(dt)) throw invalid_argument("resample_scene: time step " + std::to_string(dt) + " s is outside [0.01, 1] s");
    resample_result out;
    if (std::abs(sc.dt - dt) <= 1e-9) {
        out.sc = std::move(sc);
        return out;
    }
    const double dt0 = sc.dt;
    const double ratio = dt0 / dt;  // new steps per source step
    constexpr double tol = 1e-6;    // of a step
    out.resampled = true;
    out.sc.id = sc.id;
    out.sc.source = sc.source;
    out.sc.format_version = sc.format_version;
    out.sc.dt = dt;
    out.sc.map = std::move(sc.map);
    std::size_t total = 0;
    for (agent& a : sc.agents) {
        for (std::size_t i = 1; i < a.track.size(); ++i)
            if (a.track[i].step != a.track[i - 1].step + 1)
                throw invalid_argument("resample_scene: scene " + sc.id + ": agent " + std::to_string(a.id) +
                                       ": its track jumps from step " + std::to_string(a.track[i - 1].step) + " to " +
                                       std::to_string(a.track[i].step) + " (a gap is refused, not bridged)");
        for (const agent_state& s : a.track)
            if (!s.is_finite())
                throw invalid_argument("resample_scene: scene " + sc.id + ": agent " + std::to_string(a.id) + ": step " +
                                       std::to_string(s.step) + " has a NaN or infinite value");
        std::vector<agent_state> track;  // at the new step
        if (!a.track.empty()) {
            const double first = static_cast<double>(a.first_step()) * ratio, last = static_cast<double>(a.last_step()) * ratio;
            const long long k0 = static_cast<long long>(std::ceil(first - tol)), k1 = static_cast<long long>(std::floor(last + tol));
            if (k1 >= k0) {
                const auto n = static_cast<std::size_t>(k1 - k0 + 1);
                total += n;
                if (total > max_resampled_states)
                    throw invalid_argument("resample_scene: scene " + sc.id + ": more than " +
                                           std::to_string(max_resampled_states) + " states at " + std::to_string(dt) + " s");
                if (k0 < -1'000'000'000LL || k1 > 1'000'000'000LL)
                    throw invalid_argument("resample_scene: scene " + sc.id + ": agent " + std::to_string(a.id) +
                                           ": its steps leave [-1e9, 1e9] at " + std::to_string(dt) + " s");
                track.reserve(n);
                for (long long k = k0; k <= k1; ++k) {
                    const double u = static_cast<double>(k) / ratio;  // source step, fractional
                    long long j = 0;
                    agent_state s;
                    if (resample_detail::near_integer(u, tol, j)) {
                        j = std::clamp<long long>(j, a.first_step(), a.last_step());
                        s = a.track[static_cast<std::size_t>(j - a.first_step())];
                    } else if (a.track.size() == 1) {
                        s = a.track.front();
                    } else {
                        const double uc = std::clamp(u, static_cast<double>(a.first_step()), static_cast<double>(a.last_step()));
                        const long long fi = static_cast<long long>(std::floor(uc)) - a.first_step();
                        const std::size_t i = std::min(static_cast<std::size_t>(std::max(0LL, fi)), a.track.size() - 2);
                        const double w = std::clamp(uc - static_cast<double>(a.track[i].step), 0.0, 1.0);
                        s = resample_detail::interpolate(a.track[i], a.track[i + 1], w);
                    }
                    s.step = static_cast<int>(k);
                    track.push_back(s);
                }
            }
        }
        if (track.empty() && !a.track.empty()) {
            ++out.dropped_agents;
            continue;
        }
        a.track = std::move(track);
        out.sc.agents.push_back(std::move(a));
    }
    for (const planning_problem& p : sc.problems) {
        planning_problem q = p;
        q.initial.step = static_cast<int>(std::llround(static_cast<double>(p.initial.step) * ratio));
        if (p.goal_time_start && p.goal_time_end) {
            const double a = static_cast<double>(*p.goal_time_start) * ratio, b = static_cast<double>(*p.goal_time_end) * ratio;
            long long s = static_cast<long long>(std::ceil(a - tol)), e = static_cast<long long>(std::floor(b + tol));
            if (e < s) s = e = std::llround(0.5 * (a + b));
            q.goal_time_start = static_cast<int>(s);
            q.goal_time_end = static_cast<int>(e);
        } else {
            if (p.goal_time_start) q.goal_time_start = static_cast<int>(std::llround(static_cast<double>(*p.goal_time_start) * ratio));
            if (p.goal_time_end) q.goal_time_end = static_cast<int>(std::llround(static_cast<double>(*p.goal_time_end) * ratio));
        }
        out.sc.problems.push_back(std::move(q));
    }
    return out;
}

}  // namespace hype
