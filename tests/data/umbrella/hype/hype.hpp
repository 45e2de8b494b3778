#pragma once
// A fixture of tests/CMakeLists.txt (layering.umbrella_rejects_a_missing_header): an umbrella header
// that forgets hype/core/forgotten.hpp.
/// Not included: hype/core/optional.hpp (a dependency the core does not have)
#include "hype/core/kept.hpp"
