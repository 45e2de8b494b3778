// The site of a CommonRoad benchmark id, for the tools' per-site tables.
#pragma once

#include <string>
#include <string_view>

namespace hype_tools {

/// The site of a CommonRoad benchmark id (or a file name without its extension), by the id's grammar
/// [C-]COUNTRY_SCENE-CONFIGURATION_PREDICTION[-VERSION]: COUNTRY_SCENE, without the "C-" that marks a
/// cooperative scenario. USA_US101-3_3_T-1 -> USA_US101, C-DEU_B471-1_1_T-1 -> DEU_B471. A name with no
/// '-' after the prefix is its own site.
inline std::string site_of_benchmark_id(std::string_view id) {
    if (id.size() > 2 && id.starts_with("C-")) id.remove_prefix(2);
    const auto dash = id.find('-');
    return std::string(dash == std::string_view::npos || dash == 0 ? id : id.substr(0, dash));
}

}  // namespace hype_tools
