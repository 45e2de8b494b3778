// What every ProposalModel owes the planner, checked the same way for each model.
#pragma once

#include <cstddef>
#include <vector>

#include <gtest/gtest.h>

#include <hype/models/concepts.hpp>

namespace hype_test {

/// Every proposal has `states` states, starts at the ego-frame origin and is finite, and the scores add
/// up to 1. Fatal failures end only this function: call it inside ASSERT_NO_FATAL_FAILURE.
inline void expect_ego_frame_proposals(const std::vector<hype::proposal>& props, std::size_t states = 31) {
    double total = 0.0;
    for (const auto& p : props) {
        total += p.score;
        ASSERT_EQ(p.traj.states.size(), states);
        EXPECT_EQ(p.traj.states[0].x, 0.0);
        EXPECT_EQ(p.traj.states[0].y, 0.0);
        for (const auto& s : p.traj.states) ASSERT_TRUE(s.is_finite());
    }
    EXPECT_NEAR(total, 1.0, 1e-9);
}

}  // namespace hype_test
