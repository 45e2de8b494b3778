#pragma once
// A fixture of the layering check (cmake/check_layers.cmake): a cost header that includes the planner,
// a module above it. The check must reject this tree. Not a real header: nothing compiles it.
#include "hype/core/grid.hpp"
#include "hype/planner/planner.hpp"
