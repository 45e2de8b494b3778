#pragma once
// The closed-loop settings the tests use on the bundled CommonRoad scenes, which last 4 s: 1 s of
// history and episodes of 2 to 3 s.
#include <hype/sim/simulator.hpp>

namespace hype_test {

inline hype::sim::simulation_config bundled_scene_simulation() {
    hype::sim::simulation_config cfg;
    cfg.rule.history_steps = 10;
    cfg.rule.min_steps = 20;
    cfg.rule.max_steps = 30;
    return cfg;
}

}  // namespace hype_test
