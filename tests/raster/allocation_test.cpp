// The builders allocate nothing in steady state: once a first planning cycle has sized the tensors'
// and the workspace's buffers, further cycles (other steps, other proposals) perform no heap allocation.
#include <gtest/gtest.h>

#include <numbers>
#include <vector>

#include <hype/raster/inputs.hpp>
#include <hype/scene/synthetic.hpp>

#include "../support/allocation_counter.hpp"

namespace {

TEST(Allocation, BuildersAllocateNothingInSteadyState) {
    const hype::scene sc = hype::synthetic_town(3, 30);
    const hype::input_layout layout;  // the paper's
    hype::raster_tensor x = hype::make_input_tensor(layout), e = hype::make_proposal_tensor(layout);
    hype::raster_workspace ws;
    std::vector<hype::pose2> proposal(30);
    auto cycle = [&](int step, double curve) {
        const hype::planning_case c = hype::make_case(sc, 3, step, 10, 30);
        hype_test::counting = true;  // the case above allocates (it is the caller's); the builders must not
        hype::build_input(c, layout, x, ws);
        for (std::size_t i = 0; i < proposal.size(); ++i) {
            const double t = 0.1 * static_cast<double>(i + 1);
            proposal[i] = {8.0 * t, curve * t * t, 2.0 * curve * t};
        }
        hype::build_ego_proposal(proposal, 4.5, 1.8, layout, e);
        hype_test::counting = false;
    };
    cycle(10, 0.0);  // sizes every buffer
    hype_test::allocations = 0;
    for (int step = 11; step <= 30; ++step) cycle(step, 0.1 * (step - 20));
    EXPECT_EQ(hype_test::allocations.load(), 0);
    EXPECT_GT(x.tracked_cells(), 10000u);  // something was drawn
}

}  // namespace
