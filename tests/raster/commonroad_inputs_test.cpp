// The input builders on the bundled real scene (CommonRoad NGSIM Lankershim), checked cell by cell
// against brute-force geometry on the scene's own lanes and tracks. Needs the optional hype::io reader;
// without it the file is one skipped test.
#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <hype/io/commonroad.hpp>
#include <hype/raster/inputs.hpp>

#include "../support/geometry_oracles.hpp"

namespace {

using hype::grid_spec;
using hype::input_layout;
using hype::pose2;
using hype::raster_tensor;
using hype::vec2;

using hype_test::polyline_distance;
using hype_test::ring_distance;
using hype_test::segment_distance;

std::size_t count(const raster_tensor& t, int k) {
    std::size_t n = 0;
    for (float v : t.channel(k)) n += v != 0.0f;
    return n;
}

bool all_zero_tensor(const raster_tensor& t) {
    return std::all_of(t.data().begin(), t.data().end(), [](float v) { return v == 0.0f; });
}

// The real scene, its default ego at its first planning step, and the complete input of that cycle.
struct real_cycle {
    hype::scene sc;
    hype::planning_case c;
    input_layout layout;  // the paper's: 400 x 400 x 0.25 m, 10 + 1 past steps, 30 future steps
    raster_tensor x, e;
    std::vector<pose2> proposal;  // the logged future in the ego frame

    bool load() {
        const std::filesystem::path p = std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad" / "USA_Lanker-1_1_T-1.xml";
        if (!std::filesystem::exists(p)) return false;
        sc = hype::io::read_commonroad(p);
        const std::size_t ego = hype::choose_ego(sc);
        const auto steps = hype::planning_steps(sc, ego);
        if (steps.empty()) return false;
        c = hype::make_case(sc, ego, steps.front());
        x = hype::make_input_tensor(layout);
        e = hype::make_proposal_tensor(layout);
        for (const auto& s : c.future) proposal.push_back(c.ego_frame.to_local(s.pose()));
        hype::build_input(c, layout, x);
        hype::build_ego_proposal(proposal, c.ego_agent().length, c.ego_agent().width, layout, e);
        return true;
    }
};

const real_cycle* cycle() {
    static real_cycle rc;
    static const bool ok = rc.load();
    return ok ? &rc : nullptr;
}

#define REQUIRE_CYCLE()                                                               \
    const real_cycle* rc = cycle();                                                   \
    if (rc == nullptr) GTEST_SKIP() << "tests/data/commonroad/USA_Lanker-1_1_T-1.xml missing"; \
    const input_layout& L = rc->layout;                                               \
    [[maybe_unused]] const grid_spec& g = L.grid

TEST(RealScene, EgoChannelIsTheEgoBoxAtTheOrigin) {
    REQUIRE_CYCLE();
    const hype::agent& ego = rc->c.ego_agent();
    const std::size_t n = count(rc->x, L.ego_channel(0));
    const double area = ego.length * ego.width;
    const double perim = 2.0 * (ego.length + ego.width);
    EXPECT_LE(std::abs(static_cast<double>(n) * g.cell_area() - area), perim * g.resolution);
    // Exactly the cells of the box at the origin, heading 0 (the ego frame's own pose).
    std::vector<float> want(g.cells(), 0.0f);
    hype::fill_box(g, {0.0, 0.0, 0.0}, ego.length, ego.width, want, 1.0f);
    const auto ch = rc->x.channel(L.ego_channel(0));
    EXPECT_TRUE(std::equal(want.begin(), want.end(), ch.begin()));
    // Older ego channels hold boxes of the same size behind (the ego drives forward).
    for (int age = 1; age <= L.history_steps; ++age) {
        const std::size_t m = count(rc->x, L.ego_channel(age));
        EXPECT_LE(std::abs(static_cast<double>(m) * g.cell_area() - area), perim * g.resolution) << age;
    }
}

TEST(RealScene, OtherAgentChannelsHoldTheirBoxes) {
    REQUIRE_CYCLE();
    const hype::frame2& f = rc->c.ego_frame;
    int checked = 0;
    for (int age = 0; age <= L.history_steps; ++age) {
        const auto ch = rc->x.channel(L.others_channel(age));
        std::vector<float> want(g.cells(), 0.0f);
        for (std::size_t i : rc->c.others) {
            const hype::agent& a = rc->sc.agents[i];
            const hype::agent_state* s = a.state_at(rc->c.step - age);
            if (!s) continue;
            hype::fill_box(g, f.to_local(s->pose()), a.length, a.width, want, 1.0f);
            const pose2 p = f.to_local(s->pose());
            if (g.contains_point(p.x, p.y)) {
                EXPECT_EQ(ch[g.index(g.row_of(p.y), g.col_of(p.x))], 1.0f) << "agent " << a.id << " age " << age;
                ++checked;
            }
        }
        EXPECT_TRUE(std::equal(want.begin(), want.end(), ch.begin())) << "age " << age;
    }
    EXPECT_GT(checked, 50);  // the scene is busy: 22 others around the ego
}

TEST(RealScene, DrivableAreaIsTheUnionOfLanePolygons) {
    REQUIRE_CYCLE();
    const hype::lane_map& map = rc->sc.map;
    const hype::frame2& f = rc->c.ego_frame;
    const std::size_t n = count(rc->x, L.drivable_channel());
    const double fraction = static_cast<double>(n) / static_cast<double>(g.cells());
    EXPECT_GT(fraction, 0.15);  // an urban intersection: a good part of the grid is road
    EXPECT_LT(fraction, 0.75);
    // Brute force on a sample of cells: a cell is drivable iff its center (in the world) lies in some
    // lane polygon, except centers within 1e-6 m of a lane edge.
    int in = 0, out = 0;
    for (int r = 0; r < g.rows; r += 3)
        for (int c = 0; c < g.cols; c += 3) {
            const vec2 w = f.to_world(vec2{g.col_center(c), g.row_center(r)});
            bool inside = false, near = false;
            for (const hype::lane& l : map.lanes()) {
                if (!(w.x() >= l.box.min.x() - 1e-6 && w.x() <= l.box.max.x() + 1e-6 && w.y() >= l.box.min.y() - 1e-6 &&
                      w.y() <= l.box.max.y() + 1e-6))
                    continue;
                if (ring_distance(l.polygon, w) < 1e-6) near = true;
                if (hype::contains(l.polygon, w)) inside = true;
            }
            if (near) continue;
            ASSERT_EQ(rc->x.at(L.drivable_channel(), r, c) == 1.0f, inside) << r << ", " << c;
            (inside ? in : out)++;
        }
    EXPECT_GT(in, 1000);
    EXPECT_GT(out, 1000);
}

TEST(RealScene, DirectionsAreUnitVectorsAlongTheLanes) {
    REQUIRE_CYCLE();
    const hype::lane_map& map = rc->sc.map;
    const hype::frame2& f = rc->c.ego_frame;
    const double ego_heading = f.origin().heading;
    int unique = 0, overlapped = 0;
    double worst = 0.0;
    std::vector<double> errors;  // |direction - centerline heading at the projection|, single-lane cells
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const float cs = rc->x.at(L.direction_cos_channel(), r, c), sn = rc->x.at(L.direction_sin_channel(), r, c);
            if (rc->x.at(L.drivable_channel(), r, c) == 0.0f) {
                ASSERT_EQ(cs, 0.0f);
                ASSERT_EQ(sn, 0.0f);
                continue;
            }
            ASSERT_NEAR(std::hypot(cs, sn), 1.0, 1e-6) << r << ", " << c;
            if (r % 2 || c % 2) continue;  // the geometric checks on a sample
            const vec2 w = f.to_world(vec2{g.col_center(c), g.row_center(r)});
            // Per lane, the directions (in the ego frame) of its quads strictly containing the center.
            std::vector<double> all_cos, single_cos;  // all such quads; lanes with exactly one such quad
            double heading_at_projection = 0.0;
            bool near = false;
            for (const hype::lane& l : map.lanes()) {
                if (!l.box.contains(w)) continue;
                int found = 0;
                double found_cos = 0.0;
                for (std::size_t i = 0; i + 1 < l.left.size(); ++i) {
                    const std::vector<vec2> q{l.left[i], l.left[i + 1], l.right[i + 1], l.right[i]};
                    if (ring_distance(q, w) < 1e-6) near = true;
                    if (!hype::contains(q, w)) continue;
                    const vec2 d = f.rotate_to_local(l.center[i + 1] - l.center[i]).normalized();
                    all_cos.push_back(d.x());
                    found_cos = d.x();
                    ++found;
                }
                if (found == 1) {
                    single_cos.push_back(found_cos);
                    const auto pr = hype::project_onto(l.center, l.center_s, w);
                    heading_at_projection = hype::wrap_angle(l.at(pr.s).heading - ego_heading);
                }
            }
            if (near || all_cos.empty()) continue;
            // The direction is that of a quad holding the center.
            const bool from_a_quad = std::any_of(all_cos.begin(), all_cos.end(),
                                                 [&](double v) { return std::abs(v - cs) < 1e-5; });
            ASSERT_TRUE(from_a_quad) << r << ", " << c;
            if (all_cos.size() == 1) {
                ++unique;
                const double err = std::abs(hype::wrap_angle(std::atan2(sn, cs) - heading_at_projection));
                worst = std::max(worst, err);
                errors.push_back(err);
            } else if (!single_cos.empty()) {
                ++overlapped;
                // Overlapping lanes: the direction closest to the ego's heading wins (the largest cos).
                ASSERT_GE(cs, *std::max_element(single_cos.begin(), single_cos.end()) - 1e-5) << r << ", " << c;
            }
        }
    EXPECT_GT(unique, 1000);
    EXPECT_GT(overlapped, 50);  // the intersection's lanelets overlap
    std::sort(errors.begin(), errors.end());
    const auto q = [&](double f) { return errors[static_cast<std::size_t>(f * static_cast<double>(errors.size() - 1))]; };
    // Straight lanelets match exactly; the segments of sharply curved lanelets are coarse, and the quads on
    // the inside of a tight turn are thin wedges whose direction can differ from the heading at the
    // centerline projection (up to 0.95 rad in this scene, in a handful of cells).
    EXPECT_LT(q(0.99), 0.1);
    EXPECT_LT(q(0.999), 0.35);
    RecordProperty("worst_heading_error_rad", std::to_string(worst));
}

TEST(RealScene, MarkingsLieOnDrawnBounds) {
    REQUIRE_CYCLE();
    const hype::lane_map& map = rc->sc.map;
    const hype::frame2& f = rc->c.ego_frame;
    // The file is 2018b: no markings, so exactly the road edges (bounds without a neighbour) are drawn.
    std::vector<const std::vector<vec2>*> drawn;
    for (const hype::lane& l : map.lanes()) {
        EXPECT_EQ(l.left_marking, hype::line_marking::unknown);
        if (!l.left_neighbor.exists()) drawn.push_back(&l.left);
        if (!l.right_neighbor.exists()) drawn.push_back(&l.right);
    }
    const double rad = 0.5 * L.marking_width;
    int on = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const vec2 w = f.to_world(vec2{g.col_center(c), g.row_center(r)});
            double d = std::numeric_limits<double>::infinity();
            for (const auto* b : drawn) d = std::min(d, polyline_distance(*b, w));
            if (std::abs(d - rad) < 1e-6) continue;
            ASSERT_EQ(rc->x.at(L.marking_channel(), r, c) == 1.0f, d < rad) << r << ", " << c;
            on += d < rad;
        }
    EXPECT_GT(on, 500);
}

TEST(RealScene, ProposalChannelsHoldTheBoxesAtThePoses) {
    REQUIRE_CYCLE();
    const hype::agent& ego = rc->c.ego_agent();
    ASSERT_EQ(rc->proposal.size(), 30u);
    for (int step = 1; step <= L.future_steps; ++step) {
        std::vector<float> want(g.cells(), 0.0f);
        const std::size_t n = hype::fill_box(g, rc->proposal[static_cast<std::size_t>(step - 1)], ego.length, ego.width,
                                             want, 1.0f);
        const auto ch = rc->e.channel(L.proposal_channel(step));
        EXPECT_TRUE(std::equal(want.begin(), want.end(), ch.begin())) << step;
        EXPECT_LE(std::abs(static_cast<double>(n) * g.cell_area() - ego.length * ego.width),
                  2.0 * (ego.length + ego.width) * g.resolution);
        // The box center's cell is set, and the ego moves forward.
        const pose2& p = rc->proposal[static_cast<std::size_t>(step - 1)];
        EXPECT_EQ(ch[g.index(g.row_of(p.y), g.col_of(p.x))], 1.0f);
    }
    EXPECT_GT(rc->proposal.back().x, 1.0);
}

TEST(RealScene, RebuildingIsIdenticalAndClearZeroesEverything) {
    REQUIRE_CYCLE();
    raster_tensor x = rc->x, e = rc->e;  // copies keep the write tracking
    // Another cycle (a later step) in the same tensors, then this cycle again: identical to the original.
    const hype::planning_case other = hype::make_case(rc->sc, rc->c.ego, rc->sc.steps() - 1, 10, 0);
    hype::build_input(other, L, x);
    hype::build_input(rc->c, L, x);
    EXPECT_TRUE(std::equal(x.data().begin(), x.data().end(), rc->x.data().begin()));
    // Fill, clear, all zero.
    EXPECT_FALSE(all_zero_tensor(x));
    EXPECT_FALSE(all_zero_tensor(e));
    x.clear();
    e.clear();
    EXPECT_TRUE(all_zero_tensor(x));
    EXPECT_TRUE(all_zero_tensor(e));
    EXPECT_EQ(x.tracked_cells(), 0u);
}

}  // namespace

#else
#include <gtest/gtest.h>
TEST(RasterOnARealScene, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif
