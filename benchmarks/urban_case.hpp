// The real urban planning case the benchmarks share: USA_Lanker-2_4_T-1 from the shared NGSIM set
// (Lankershim Blvd: 112 lanelets, 54 agents) when ../shared is there, else the bundled
// USA_Lanker-1_1_T-1 (91 lanelets, 24 agents); the default ego at step 10, its logged route.
#pragma once

#include <filesystem>

#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>

namespace hype_bench {

struct urban_case {
    hype::scene sc;
    hype::planning_case pc;
    hype::route rt;
    urban_case() {
        const std::filesystem::path shared = std::filesystem::path(HYPE_SHARED_DIR) / "data/commonroad-ngsim/USA_Lanker-2_4_T-1.xml";
        const std::filesystem::path bundled = std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad/USA_Lanker-1_1_T-1.xml";
        sc = hype::io::read_commonroad(std::filesystem::exists(shared) ? shared : bundled);
        pc = hype::make_case(sc, hype::choose_ego(sc), 10);
        rt = hype::logged_route(pc);
    }
};

/// Built once per process.
inline const urban_case& urban() {
    static const urban_case u;
    return u;
}

}  // namespace hype_bench
