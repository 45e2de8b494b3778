// The non-learned plug-ins on the bundled real scenes (skipped without the optional reader).
#include <gtest/gtest.h>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include <hype/io/commonroad.hpp>
#include <hype/models/constant_velocity.hpp>
#include <hype/models/lane_following.hpp>

#include "../support/proposals.hpp"

namespace {

std::vector<std::filesystem::path> bundled() {
    return hype::io::list_commonroad_files(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad");
}

TEST(RealScenes, TheBundledScenesAreThere) {
    // The tests below loop over these files: an empty folder would let them pass without checking anything.
    EXPECT_EQ(bundled().size(), 4u);
}

TEST(RealScenes, LaneFollowingProposalsStartAtTheEgoAndStayOnTheRoad) {
    std::size_t cases = 0;
    for (const auto& file : bundled()) {
        const hype::scene sc = hype::io::read_commonroad(file);
        hype::lane_following_proposals model;
        for (std::size_t ego : hype::ego_candidates(sc)) {
            for (int step : hype::planning_steps(sc, ego, 10, 30, 20)) {
                const auto pc = hype::make_case(sc, ego, step);
                const auto props = model.propose(pc, hype::logged_route(pc), 3);
                ASSERT_EQ(props.size(), 3u) << file;
                ASSERT_NO_FATAL_FAILURE(hype_test::expect_ego_frame_proposals(props)) << file;
                // The best proposal follows lane centerlines: at most a few of its points leave the
                // drivable area (lane polygons of real maps have gaps at junctions).
                int off = 0;
                for (const auto& s : props[0].traj.states) off += !sc.map.is_drivable(pc.ego_frame.to_world(hype::vec2{s.x, s.y}));
                EXPECT_LE(off, 6) << file << " ego " << sc.agents[ego].id << " step " << step;
                ++cases;
            }
        }
    }
    EXPECT_GT(cases, 20u);
}

TEST(RealScenes, ConstantVelocityOccupancyCoversEveryAgentAtTheFirstStep) {
    std::size_t scenes = 0;
    for (const auto& file : bundled()) {
        const hype::scene sc = hype::io::read_commonroad(file);
        const std::size_t ego = hype::choose_ego(sc);
        const auto steps = hype::planning_steps(sc, ego);
        if (steps.empty()) continue;
        ++scenes;
        const auto pc = hype::make_case(sc, ego, steps.front());
        hype::constant_velocity_occupancy model;  // ego-conditioned by default
        hype::occupancy_context ctx;
        ctx.scene_case = &pc;
        hype::occupancy_volume out(ctx.grid, ctx.steps);
        hype::lane_following_proposals proposer;
        const auto props = proposer.propose(pc, hype::logged_route(pc), 1);
        model.predict(ctx, props[0], nullptr, out);
        for (float v : out.data()) ASSERT_TRUE(v >= 0.0f && v <= 1.0f);
        // After 0.1 s every agent inside the grid is still where it was, to within its speed * 0.1 s:
        // the cell under its logged position one step later is occupied with high probability.
        int checked = 0;
        for (std::size_t i : pc.others) {
            const auto* next = sc.agents[i].state_at(pc.step + 1);
            if (!next) continue;
            const hype::vec2 q = pc.ego_frame.to_local(next->position());
            const int r = ctx.grid.row_of(q.y()), c = ctx.grid.col_of(q.x());
            if (!ctx.grid.contains_cell(r, c)) continue;
            EXPECT_GT(out.at(1, r, c), 0.5f) << file << " agent " << sc.agents[i].id;
            ++checked;
        }
        EXPECT_GT(checked, 0) << file;
        EXPECT_GT(out.mass(1), 0.0);
    }
    // Three of the four bundled scenes have a planning step (1 s of history, 3 s of future) for the ego
    // choose_ego picks; the fourth's is too short.
    EXPECT_EQ(scenes, 3u);
}

TEST(RealScenes, ConditionedDecodeEqualsRenderingEveryAgentAgain) {
    // decode() re-renders only the cells the conditioning changes; render_reference() renders every
    // agent again. They must agree to the bit, for every proposal of every case, with the output volume
    // reused from proposal to proposal as the planner does.
    std::size_t conditioned = 0, decodes = 0;
    for (const auto& file : bundled()) {
        const hype::scene sc = hype::io::read_commonroad(file);
        hype::constant_velocity_occupancy model;
        hype::lane_following_proposals proposer;
        hype::occupancy_volume out, ref;
        for (std::size_t ego : hype::ego_candidates(sc)) {
            for (int step : hype::planning_steps(sc, ego, 10, 30, 20)) {
                const auto pc = hype::make_case(sc, ego, step);
                hype::occupancy_context ctx;
                ctx.scene_case = &pc;
                model.encode(ctx);
                for (const auto& p : proposer.propose(pc, hype::logged_route(pc), 3)) {
                    model.decode(ctx, p, nullptr, out);
                    const bool any = !model.conditioned_agents().empty();
                    model.render_reference(ctx, p, ref);
                    ASSERT_EQ(out.data().size(), ref.data().size());
                    ASSERT_TRUE(std::equal(out.data().begin(), out.data().end(), ref.data().begin()))
                        << file << " ego " << sc.agents[ego].id << " step " << step;
                    conditioned += any;
                    ++decodes;
                }
            }
        }
    }
    EXPECT_GT(decodes, 60u);
    EXPECT_GT(conditioned, 10u);  // the partial re-render ran
}

}  // namespace
#else
TEST(RealScenes, SkippedWithoutTheReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif
