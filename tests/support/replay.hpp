// Checks that a trajectory is what its controls produce through the kinematic bicycle.
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <hype/dynamics/kinematic_bicycle.hpp>

namespace hype_test {

/// The states (horizon + 1, states[0] the start) replayed from their controls with `bicycle`, to `tol`
/// m, rad and m/s; `what` names the trajectory in a failure.
inline void expect_replays(const hype::kinematic_bicycle& bicycle, const std::vector<hype::ego_state>& states,
                           const std::vector<hype::control>& controls, double dt, const std::string& what,
                           double tol = 1e-9) {
    ASSERT_EQ(states.size(), controls.size() + 1) << what;
    const auto replay = hype::simulate(bicycle, states[0], std::span<const hype::control>(controls), dt);
    ASSERT_EQ(replay.size(), states.size()) << what;
    for (std::size_t t = 1; t < states.size(); ++t) {
        ASSERT_NEAR(replay[t].x, states[t].x, tol) << what << ", step " << t;
        ASSERT_NEAR(replay[t].y, states[t].y, tol) << what << ", step " << t;
        ASSERT_NEAR(replay[t].heading, states[t].heading, tol) << what << ", step " << t;
        ASSERT_NEAR(replay[t].speed, states[t].speed, tol) << what << ", step " << t;
    }
}

}  // namespace hype_test
