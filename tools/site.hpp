// The site of a CommonRoad benchmark id, for the tools' per-site tables: hype::io::site_of_benchmark_id
// (hype/io/scene_files.hpp, which the Python module's runs share).
#pragma once

#include <hype/io/scene_files.hpp>

namespace hype_tools {

using hype::io::site_of_benchmark_id;

}  // namespace hype_tools
