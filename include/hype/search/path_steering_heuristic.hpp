#pragma once
/// \file
/// A proposal heuristic whose steering follows the proposal's path by position, not by time.
///
/// perturbation_heuristic applies the proposal's action of step t at step t. When a candidate brakes
/// below the proposal's speed, it then steers at step t the way the proposal steers where the proposal
/// is at step t, which is further along: a braking plan that should stay in its lane cuts the
/// proposal's curve (or its lane change) short and swerves, and a stop along a turning proposal turns
/// on the spot. path_steering_heuristic keeps the proposal's speed profile in time (its acceleration
/// of step t) but takes the steering from the point of the proposal's path nearest to the state that
/// is being advanced: candidate i in state s at step t applies
///     {nominal(t).accel, steer along the path at s} + offsets[i].
/// The steering along the path at s: s is projected onto the polyline of the proposal's positions
/// (segments 0 .. min(t + lookahead, n - 1), as a state cannot run far ahead of its step), and the
/// nominal steering of the two ends of the nearest segment is interpolated at the projection.
///
/// The search (hype::mcts) and hype::structured_rollout use the state-aware overloads
/// `candidate(index, step, state)` and `nominal(step, state)` when a heuristic has them; the overloads
/// without a state (which ProposalHeuristic requires) return the time-indexed actions. Without a path
/// (set_path not called, or called with an empty range) the heuristic is perturbation_heuristic.

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <ranges>
#include <span>
#include <string>
#include <vector>

#include "hype/core/concepts.hpp"
#include "hype/core/error.hpp"
#include "hype/search/perturbation_heuristic.hpp"

namespace hype {

/// An offset action with a steering component `steer` (e.g. hype::control).
template <class A>
concept SteeredAction = OffsetAction<A> && requires(A a) {
    { a.steer } -> std::convertible_to<double>;
    a.steer = 0.0;
};

template <SteeredAction Action>
class path_steering_heuristic {
public:
    using action_type = Action;
    /// Segments past the state's step that the projection may reach (a candidate that accelerates
    /// beyond the proposal gets ahead of it by a few steps at most within the horizon).
    static constexpr std::size_t lookahead = 4;

    path_steering_heuristic() = default;

    void set_offsets(std::span<const Action> offsets) { base_.set_offsets(offsets); }
    /// The guiding proposal's actions, one per simulation step (see perturbation_heuristic).
    void set_nominal(std::span<const Action> nominal) { base_.set_nominal(nominal); }
    /// The guiding proposal's states (states[0] = now), whose positions the steering follows; an empty
    /// range turns the path off (time-indexed steering). Reuses the buffer's capacity. Throws
    /// hype::invalid_argument for a NaN or infinite position (and leaves the path off).
    template <std::ranges::contiguous_range R>
        requires PlanarState<std::ranges::range_value_t<R>>
    void set_path(const R& states) {
        const auto n = static_cast<std::size_t>(std::ranges::size(states));
        const auto* s = std::ranges::data(states);
        path_.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            path_[i] = {static_cast<double>(s[i].x), static_cast<double>(s[i].y)};
            if (!std::isfinite(path_[i].x) || !std::isfinite(path_[i].y)) {
                path_.clear();
                throw invalid_argument("path_steering_heuristic: path state " + std::to_string(i) + " is NaN or infinite");
            }
        }
    }
    /// Drops the path: time-indexed steering, as perturbation_heuristic.
    void clear_path() noexcept { path_.clear(); }
    [[nodiscard]] bool has_path() const noexcept { return path_.size() >= 2; }

    [[nodiscard]] std::size_t candidate_count(std::size_t level) const noexcept { return base_.candidate_count(level); }
    /// Time-indexed (ProposalHeuristic).
    [[nodiscard]] Action candidate(std::size_t index, std::size_t step) const noexcept {
        return base_.candidate(index, step);
    }
    [[nodiscard]] Action nominal(std::size_t step) const noexcept { return base_.nominal(step); }

    /// Candidate `index` applied in `state` at `step`: steering from the path at the state's position.
    template <PlanarState State>
    [[nodiscard]] Action candidate(std::size_t index, std::size_t step, const State& state) const noexcept {
        return nominal(step, state) + base_.offsets()[index];
    }
    /// The guide's action in `state` at `step`: the proposal's acceleration of that step, its steering
    /// where the state is along its path.
    template <PlanarState State>
    [[nodiscard]] Action nominal(std::size_t step, const State& state) const noexcept {
        Action a = base_.nominal(step);
        if (!has_path() || base_.nominal_actions().empty()) return a;
        a.steer = steer_at(static_cast<double>(state.x), static_cast<double>(state.y), step);
        return a;
    }

    [[nodiscard]] std::span<const Action> offsets() const noexcept { return base_.offsets(); }
    [[nodiscard]] std::span<const Action> nominal_actions() const noexcept { return base_.nominal_actions(); }

    /// The nominal steering at the point of the path nearest to (x, y): a descent from the segment of
    /// `step` towards the nearer neighbour until the distance stops falling (the path of a 3 s proposal
    /// does not come back near itself, so this is the nearest segment), within segments
    /// 0 .. step + lookahead.
    [[nodiscard]] double steer_at(double x, double y, std::size_t step) const noexcept {
        const std::size_t segments = path_.size() - 1;
        const std::size_t last = std::min(segments, step + lookahead);  // segments [0, last)
        std::size_t j = std::min(step, last - 1);
        double u = 0.0;
        double d = project(j, x, y, u);
        double u_try = 0.0;
        while (j > 0) {  // backwards while not farther (equal: across the standing part of a stopping path)
            const double dt = project(j - 1, x, y, u_try);
            if (dt > d) break;
            --j;
            d = dt;
            u = u_try;
        }
        while (j + 1 < last) {
            const double dt = project(j + 1, x, y, u_try);
            if (dt >= d) break;
            ++j;
            d = dt;
            u = u_try;
        }
        const double s0 = base_.nominal(j).steer, s1 = base_.nominal(j + 1).steer;
        return s0 + u * (s1 - s0);
    }

private:
    struct point {
        double x, y;
    };
    // Squared distance from (x, y) to segment j, and the projection's fraction u along it.
    double project(std::size_t j, double x, double y, double& u) const noexcept {
        const double ax = path_[j].x, ay = path_[j].y;
        const double dx = path_[j + 1].x - ax, dy = path_[j + 1].y - ay;
        const double len2 = dx * dx + dy * dy;
        u = len2 > 0.0 ? std::clamp(((x - ax) * dx + (y - ay) * dy) / len2, 0.0, 1.0) : 0.0;
        const double ex = ax + u * dx - x, ey = ay + u * dy - y;
        return ex * ex + ey * ey;
    }
    perturbation_heuristic<Action> base_;
    std::vector<point> path_;
};

}  // namespace hype
