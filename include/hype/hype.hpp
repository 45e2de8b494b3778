#pragma once
/// \file
/// Umbrella header: the whole header-only core of hype (everything but the optional components that
/// need extra dependencies, such as hype/io/).

#include "hype/core/concepts.hpp"
#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/math.hpp"
#include "hype/core/minimal.hpp"
#include "hype/core/rng.hpp"
#include "hype/core/types.hpp"
#include "hype/cost/footprint.hpp"
#include "hype/cost/grid_cost.hpp"
#include "hype/cost/occupancy_volume.hpp"
#include "hype/dynamics/controls.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/search/mcts.hpp"
#include "hype/search/perturbation_heuristic.hpp"
#include "hype/search/structured_rollout.hpp"
#include "hype/planner/bicycle_search.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"
