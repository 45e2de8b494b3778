#pragma once
/// \file
/// The concepts that parameterize the generic search. Each is documented with a minimal
/// conforming type in hype/core/minimal.hpp (and in docs/concepts.md).
///
/// The search (hype/search/mcts.hpp) is written only against these concepts: it knows nothing
/// about vehicles, grids or roads.

#include <concepts>
#include <cstddef>

#include "hype/core/rng.hpp"

namespace hype {

/// A state with a planar pose: members x, y (m) and heading (rad). The grid cost volumes price any
/// such state.
template <class S>
concept PlanarState = requires(const S& s) {
    { s.x } -> std::convertible_to<double>;
    { s.y } -> std::convertible_to<double>;
    { s.heading } -> std::convertible_to<double>;
};

/// A discrete-time dynamical system: `step(s, a, dt)` returns the state reached from `s` by
/// holding action `a` for `dt` seconds. `step` must be deterministic and must not allocate.
template <class D>
concept Dynamics = requires {
    typename D::state_type;
    typename D::action_type;
} && std::copyable<typename D::state_type> && std::copyable<typename D::action_type> &&
                   requires(const D& d, const typename D::state_type& s, const typename D::action_type& a, double dt) {
                       { d.step(s, a, dt) } -> std::convertible_to<typename D::state_type>;
                   };

/// Dynamics that can also say which action is actually applied when `a` is requested in state
/// `s` (actuation limits, rate limits). The search records the constrained action, so the
/// controls it returns are the ones the dynamics really executed.
template <class D>
concept ConstrainedDynamics =
    Dynamics<D> && requires(const D& d, const typename D::state_type& s, const typename D::action_type& a, double dt) {
        { d.constrain(s, a, dt) } -> std::convertible_to<typename D::action_type>;
    };

/// The expansion heuristic of the search. The tree's children of a node at tree level `level`
/// are candidates 0, 1, ..., candidate_count(level)-1, expanded in that order (so the order is the
/// heuristic's priority: for HYPE, nearest to the guiding proposal first). `candidate(i, step)` is
/// the action candidate i applies at simulation step `step` (a candidate may vary over the steps of
/// one tree level, e.g. "the proposal's control at that step plus a fixed offset").
/// `nominal(step)` is the guiding action at `step`, used by rollouts and for the proposal's own cost.
template <class H, class D>
concept ProposalHeuristic =
    Dynamics<D> && requires(const H& h, std::size_t level, std::size_t index, std::size_t step) {
        { h.candidate_count(level) } -> std::convertible_to<std::size_t>;
        { h.candidate(index, step) } -> std::convertible_to<typename D::action_type>;
        { h.nominal(step) } -> std::convertible_to<typename D::action_type>;
    };

/// A cost volume over states and time steps: `step_cost(s, t)` is the non-negative cost of being in
/// state `s` at simulation step t (t = 1 is the first state after the root). `steps()` is the number
/// of steps the volume covers; a search whose horizon exceeds it is rejected. A trajectory's cost
/// is the maximum of its step costs (the HYPE cost, "the most critical moment").
template <class C, class State>
concept CostVolume = requires(const C& c, const State& s, std::size_t step) {
    { c.step_cost(s, step) } -> std::convertible_to<double>;
    { c.steps() } -> std::convertible_to<std::size_t>;
};

/// The simulation policy: the action to take in state `s` at simulation step `step`, drawing any
/// randomness from `g` only (so results are reproducible for a seed).
template <class R, class D>
concept RolloutPolicy =
    Dynamics<D> && requires(const R& r, const typename D::state_type& s, std::size_t step, rng& g) {
        { r.action(s, step, g) } -> std::convertible_to<typename D::action_type>;
    };

}  // namespace hype
