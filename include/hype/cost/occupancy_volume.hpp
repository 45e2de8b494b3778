#pragma once
// TEMPORARY during the refactor: moved to hype/grid/occupancy.hpp.
#include "hype/grid/occupancy.hpp"
