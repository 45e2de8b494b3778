#pragma once
/// \file
/// Named aliases for the HYPE search with the kinematic bicycle: the generic MCTS instantiated with
/// the proposal-perturbation heuristic and the structured rollout over bicycle controls.

#include "hype/dynamics/controls.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/search/mcts.hpp"
#include "hype/search/perturbation_heuristic.hpp"
#include "hype/search/structured_rollout.hpp"

namespace hype {

/// Candidates: the proposal's control plus an ordered list of offsets (see control_perturbations).
using bicycle_heuristic = perturbation_heuristic<control>;
/// Rollouts: the proposal's control plus Gaussian noise, clipped by the bicycle's limits.
using bicycle_rollout = structured_rollout<bicycle_heuristic, gaussian_control_noise>;
/// The HYPE search over a cost volume policy (exact_grid_cost, fast_grid_cost or your own).
template <class Cost>
using bicycle_mcts = mcts<kinematic_bicycle, bicycle_heuristic, Cost, bicycle_rollout>;
/// Its result: states, applied controls, cost and statistics.
using bicycle_search_result = search_result<ego_state, control>;

}  // namespace hype
