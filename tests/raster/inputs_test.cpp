// The raster tensor and the input builders on small hand-made scenes with hand-computed rasters.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <set>
#include <utility>
#include <vector>

#include <hype/raster/inputs.hpp>

namespace {

using hype::grid_spec;
using hype::input_layout;
using hype::pose2;
using hype::raster_tensor;
using hype::vec2;

using cell_set = std::set<std::pair<int, int>>;

cell_set cells_of(const raster_tensor& t, int k) {
    cell_set s;
    for (int r = 0; r < t.rows(); ++r)
        for (int c = 0; c < t.cols(); ++c)
            if (t.at(k, r, c) != 0.0f) s.insert({r, c});
    return s;
}

cell_set rect(int r0, int r1, int c0, int c1) {  // inclusive
    cell_set s;
    for (int r = r0; r <= r1; ++r)
        for (int c = c0; c <= c1; ++c) s.insert({r, c});
    return s;
}

bool all_zero(const raster_tensor& t) {
    for (float v : t.data())
        if (v != 0.0f) return false;
    return true;
}

// 80 x 80 cells of 0.5 m centered on the ego: center of row r at y = -19.75 + 0.5 r, of column c at
// x = -19.75 + 0.5 c. Three past steps, four future steps, markings one cell wide.
input_layout small_layout() {
    input_layout l;
    l.grid.rows = 80;
    l.grid.cols = 80;
    l.grid.resolution = 0.5;
    l.grid.x_min = -20.0;
    l.grid.y_min = -20.0;
    l.history_steps = 3;
    l.future_steps = 4;
    l.marking_width = 0.5;
    return l;
}

TEST(Layout, PaperDefaults) {
    constexpr input_layout l{};
    static_assert(l.pose_steps() == 11 && l.input_channels() == 26 && l.proposal_channels() == 30);
    EXPECT_EQ(l.grid, grid_spec{});
    EXPECT_EQ(l.ego_channel(10), 0);  // oldest first
    EXPECT_EQ(l.ego_channel(0), 10);  // the current step
    EXPECT_EQ(l.others_channel(10), 11);
    EXPECT_EQ(l.others_channel(0), 21);
    EXPECT_EQ(l.drivable_channel(), 22);
    EXPECT_EQ(l.direction_cos_channel(), 23);
    EXPECT_EQ(l.direction_sin_channel(), 24);
    EXPECT_EQ(l.marking_channel(), 25);
    EXPECT_EQ(l.proposal_channel(1), 0);
    EXPECT_EQ(l.proposal_channel(30), 29);
    const input_layout s = small_layout();
    EXPECT_EQ(s.input_channels(), 2 * 4 + 4);
    EXPECT_EQ(s.others_channel(0), 7);
    input_layout bad = s;
    bad.future_steps = 0;
    EXPECT_THROW(bad.validate(), hype::invalid_argument);
    bad = s;
    bad.history_steps = -1;
    EXPECT_THROW(bad.validate(), hype::invalid_argument);
    bad = s;
    bad.marking_width = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(bad.validate(), hype::invalid_argument);
}

TEST(Tensor, LayoutIsChannelMajorAndClearZeroesWhatWasWritten) {
    grid_spec g;
    g.rows = 6;
    g.cols = 7;
    raster_tensor t(3, g);
    EXPECT_EQ(t.size(), 3u * 6u * 7u);
    EXPECT_EQ(t.channel_size(), 42u);
    EXPECT_TRUE(all_zero(t));
    t.write_span(1, 2, 3, 6, 5.0f);
    t.write_span(1, 4, 0, 2, 1.0f, hype::raster_op::add);
    t.write_span(1, 4, 1, 3, 1.0f, hype::raster_op::add);
    EXPECT_EQ(t.data()[1 * 42 + 2 * 7 + 3], 5.0f);  // (k, r, c) at k*H*W + r*W + c
    EXPECT_EQ(t.at(1, 2, 5), 5.0f);
    EXPECT_EQ(t.at(1, 2, 6), 0.0f);
    EXPECT_EQ(t.at(1, 4, 1), 2.0f);
    EXPECT_EQ(t.channel(1)[4 * 7 + 2], 1.0f);
    EXPECT_EQ(t.written_rows(1), std::make_pair(2, 5));
    EXPECT_EQ(t.written_rows(0).first >= t.written_rows(0).second, true);
    EXPECT_EQ(t.tracked_cells(), 3u + 3u);
    t.clear();
    EXPECT_TRUE(all_zero(t));
    EXPECT_EQ(t.tracked_cells(), 0u);
    // Raw writes reported with mark_written are cleared; unreported ones are not (that is the contract).
    t.raw_channel(2)[g.index(5, 6)] = 3.0f;
    t.mark_written(2, 5, 6, 7);
    t.raw_channel(0)[g.index(0, 0)] = 1.0f;  // not reported
    t.clear();
    EXPECT_EQ(t.at(2, 5, 6), 0.0f);
    EXPECT_EQ(t.at(0, 0, 0), 1.0f);
    // mutable_channel marks the whole channel.
    auto ch = t.mutable_channel(0);
    std::fill(ch.begin(), ch.end(), 7.0f);
    EXPECT_EQ(t.tracked_cells(), 42u);
    t.clear();
    EXPECT_TRUE(all_zero(t));
    // clear_channels touches only its range.
    t.write_span(0, 1, 1, 2, 1.0f);
    t.write_span(2, 1, 1, 2, 1.0f);
    t.clear_channels(1, 2);
    EXPECT_EQ(t.at(0, 1, 1), 1.0f);
    EXPECT_EQ(t.at(2, 1, 1), 0.0f);
    // Bad arguments.
    EXPECT_THROW(t.write_span(3, 0, 0, 1, 1.0f), hype::invalid_argument);
    EXPECT_THROW(t.write_span(0, 6, 0, 1, 1.0f), hype::invalid_argument);
    EXPECT_THROW(t.write_span(0, 0, 5, 8, 1.0f), hype::invalid_argument);
    EXPECT_THROW(t.write_span(0, 0, -1, 2, 1.0f), hype::invalid_argument);
    EXPECT_THROW(t.clear_channels(2, 2), hype::invalid_argument);
    EXPECT_THROW((void)t.channel(-1), hype::invalid_argument);
    EXPECT_THROW(raster_tensor(0, g), hype::invalid_argument);
    grid_spec bad = g;
    bad.rows = 0;
    EXPECT_THROW(raster_tensor(1, bad), hype::invalid_argument);
}

// ------------------------------------------------------------------------------------------------
// A hand-made scene. The ego drives north (+y in the world) at 1 m/s along x = 100: at step k it is at
// (100, 200 + k), heading pi/2. At the current step 10 the ego frame has its origin at (100, 210) and
// its x axis along world +y, its y axis along world -x: world (X, Y) -> ego (Y - 210, 100 - X).

hype::scene make_scene() {
    hype::scene sc;
    sc.id = "hand-made";
    hype::agent ego;
    ego.id = 1;
    ego.length = 4.0;
    ego.width = 2.0;
    for (int k = 0; k <= 20; ++k) ego.track.push_back({k, 100.0, 200.0 + k, std::numbers::pi / 2, 1.0});
    sc.agents.push_back(ego);
    // Parked at world (96, 220) facing north from step 8 on: ego frame (10, 4), heading 0.
    hype::agent parked;
    parked.id = 2;
    parked.length = 4.0;
    parked.width = 2.0;
    for (int k = 8; k <= 20; ++k) parked.track.push_back({k, 96.0, 220.0, std::numbers::pi / 2, 0.0});
    sc.agents.push_back(parked);
    // Gone before the current step: never drawn.
    hype::agent gone;
    gone.id = 3;
    gone.length = 4.0;
    gone.width = 2.0;
    for (int k = 0; k <= 8; ++k) gone.track.push_back({k, 100.0, 212.0, 0.0, 0.0});
    sc.agents.push_back(gone);
    // Far away: culled (no throw, nothing drawn).
    hype::agent far;
    far.id = 4;
    far.length = 4.0;
    far.width = 2.0;
    for (int k = 0; k <= 20; ++k) far.track.push_back({k, 5e9, -5e9, 0.0, 0.0});
    sc.agents.push_back(far);
    return sc;
}

// Cells of the 4 x 2 box centered at ego-frame (x, 0) heading 0 on the small grid, x an integer:
// y in [-1, 1] holds centers -0.75 .. 0.75 (rows 38..41), x in [x - 2, x + 2] columns 2x + 36 .. 2x + 43.
cell_set ego_box_cells(int x) { return rect(38, 41, 36 + 2 * x, 43 + 2 * x); }

TEST(PoseHistory, HandMadeSceneGivesTheHandComputedBoxes) {
    const hype::scene sc = make_scene();
    const input_layout l = small_layout();
    const hype::planning_case c = hype::make_case(sc, 0, 10, l.history_steps, l.future_steps);
    raster_tensor x = hype::make_input_tensor(l);
    hype::build_pose_history(c, l, x);
    for (int age = 0; age <= 3; ++age) EXPECT_EQ(cells_of(x, l.ego_channel(age)), ego_box_cells(-age)) << age;
    // The parked car at ego (10, 4): x in [8, 12] -> columns 56..63, y in [3, 5] -> rows 46..49, at
    // ages 0..2 (steps 10, 9, 8); absent at step 7.
    for (int age = 0; age <= 2; ++age) EXPECT_EQ(cells_of(x, l.others_channel(age)), rect(46, 49, 56, 63)) << age;
    EXPECT_TRUE(cells_of(x, l.others_channel(3)).empty());
    for (int k = l.static_offset(); k < l.input_channels(); ++k) EXPECT_TRUE(cells_of(x, k).empty());
    // Rebuilding at another step replaces the history (the builder clears its channels first).
    const hype::planning_case c2 = hype::make_case(sc, 0, 14, l.history_steps, l.future_steps);
    hype::build_pose_history(c2, l, x);
    for (int age = 0; age <= 3; ++age) EXPECT_EQ(cells_of(x, l.ego_channel(age)), ego_box_cells(-age)) << age;
    // Step 14: the parked car is at ego (6, 4) -> columns 48..55.
    for (int age = 0; age <= 3; ++age) EXPECT_EQ(cells_of(x, l.others_channel(age)), rect(46, 49, 48, 55)) << age;
}

TEST(PoseHistory, BadInput) {
    hype::scene sc = make_scene();
    const input_layout l = small_layout();
    raster_tensor x = hype::make_input_tensor(l);
    hype::planning_case c = hype::make_case(sc, 0, 10, 3, 4);
    raster_tensor wrong(l.input_channels() - 1, l.grid);
    EXPECT_THROW(hype::build_pose_history(c, l, wrong), hype::invalid_argument);
    input_layout other = l;
    other.grid.resolution = 0.25;
    EXPECT_THROW(hype::build_pose_history(c, other, x), hype::invalid_argument);
    sc.agents[1].track[3].x = std::numeric_limits<double>::quiet_NaN();  // step 11: not drawn, no error
    EXPECT_NO_THROW(hype::build_pose_history(c, l, x));
    sc.agents[1].track[1].y = std::numeric_limits<double>::quiet_NaN();  // step 9: drawn, error
    EXPECT_THROW(hype::build_pose_history(c, l, x), hype::invalid_argument);
    hype::planning_case none;
    EXPECT_THROW(hype::build_pose_history(none, l, x), hype::invalid_argument);
}

// ------------------------------------------------------------------------------------------------
// A hand-made map around the same ego frame (origin (100, 210), x along world +y, y along world -x).
//   A: northbound, x in [98.2, 101.8] (ego y in [-1.8, 1.8]): centers rows 36..43, direction (1, 0).
//   B: southbound, x in [94.6, 98.2] (ego y in [1.8, 5.4]): rows 44..50, direction (-1, 0). A and B are
//      each other's left neighbour (opposite direction), so the bound x = 98.2 is no road edge.
//   C: westbound, world y in [204.9, 208.4] (ego x in [-5.1, -1.6]): columns 30..36, direction (0, 1).
//   D: far away (5e7 m, within the lane map's 1e8 m limit): must be culled by its box.
hype::lane straight_lane(std::int64_t id, double x_left, double x_right, double y0, double y1) {
    hype::lane l;
    l.id = id;
    for (int i = 0; i <= 10; ++i) {
        const double y = y0 + (y1 - y0) * i / 10.0;
        l.left.push_back({x_left, y});
        l.right.push_back({x_right, y});
    }
    return l;
}

hype::lane_map make_map(bool paint_center_line) {
    hype::lane_map m;
    hype::lane a = straight_lane(1, 98.2, 101.8, 150.0, 260.0);
    a.left_neighbor = {2, false};
    if (paint_center_line) a.left_marking = hype::line_marking::dashed;
    hype::lane b = straight_lane(2, 98.2, 94.6, 260.0, 150.0);
    b.left_neighbor = {1, false};
    hype::lane c;
    c.id = 3;
    for (int i = 0; i <= 6; ++i) {
        const double x = 130.0 - 10.0 * i;
        c.left.push_back({x, 204.9});   // left of westbound is south
        c.right.push_back({x, 208.4});
    }
    hype::lane d = straight_lane(4, 5e7, 5e7 + 3.5, 5e7, 5e7 + 50.0);
    m.add(a);
    m.add(b);
    m.add(c);
    m.add(d);
    return m;
}

TEST(StaticWorld, HandMadeMapGivesTheHandComputedChannels) {
    const input_layout l = small_layout();
    const hype::frame2 f(pose2{100.0, 210.0, std::numbers::pi / 2});
    raster_tensor x = hype::make_input_tensor(l);
    hype::build_static_world(make_map(false), f, l, x);
    cell_set drivable = rect(36, 50, 0, 79);
    for (const auto& cell : rect(0, 79, 30, 36)) drivable.insert(cell);
    EXPECT_EQ(cells_of(x, l.drivable_channel()), drivable);
    constexpr float eps = 1e-6f;
    for (int r = 0; r < 80; ++r)
        for (int c = 0; c < 80; ++c) {
            const float cs = x.at(l.direction_cos_channel(), r, c), sn = x.at(l.direction_sin_channel(), r, c);
            float want_c = 0.0f, want_s = 0.0f;
            if (r >= 36 && r <= 43) want_c = 1.0f;  // A wins over C (cos 1 > 0)
            else if (c >= 30 && c <= 36) want_s = 1.0f;  // C wins over B (cos 0 > -1) and alone elsewhere
            else if (r >= 44 && r <= 50) want_c = -1.0f;
            ASSERT_NEAR(cs, want_c, eps) << r << ", " << c;
            ASSERT_NEAR(sn, want_s, eps) << r << ", " << c;
        }
    // Markings: the road edges only. A's right edge at ego y = -1.8 (row 36, center -1.75), B's right
    // edge at y = 5.4 (row 50, center 5.25), C's edges at x = -5.1 (column 29) and x = -1.6 (column 36).
    cell_set marks = rect(36, 36, 0, 79);
    for (const auto& cell : rect(50, 50, 0, 79)) marks.insert(cell);
    for (const auto& cell : rect(0, 79, 29, 29)) marks.insert(cell);
    for (const auto& cell : rect(0, 79, 36, 36)) marks.insert(cell);
    EXPECT_EQ(cells_of(x, l.marking_channel()), marks);
    for (int k = 0; k < l.static_offset(); ++k) EXPECT_TRUE(cells_of(x, k).empty());

    // A painted center line is drawn too (ego y = 1.8: row 43, center 1.75).
    hype::build_static_world(make_map(true), f, l, x);
    for (const auto& cell : rect(43, 43, 0, 79)) marks.insert(cell);
    EXPECT_EQ(cells_of(x, l.marking_channel()), marks);
    EXPECT_EQ(cells_of(x, l.drivable_channel()), drivable);  // rebuilt, not accumulated

    // An empty map clears the static channels.
    hype::build_static_world(hype::lane_map{}, f, l, x);
    EXPECT_TRUE(all_zero(x));
}

TEST(StaticWorld, CurvedLaneDirectionsFollowTheCenterline) {
    // A quarter annulus around the origin, radii 18.25 (left bound) and 21.75 (right bound), run
    // counter-clockwise from angle -pi/2 to 0 in 16 segments, on the identity ego frame. Quad i spans the
    // angles [a_i, a_i+1] (the rungs are radial) and its direction is the chord's, the circle's tangent at
    // the middle angle: every drivable cell's direction is within half a segment's turn of the tangent
    // of the circle at the cell.
    input_layout l = small_layout();
    l.grid.x_min = -5.0;
    l.grid.y_min = -25.0;
    hype::lane q;
    q.id = 7;
    const int n = 16;
    for (int i = 0; i <= n; ++i) {
        const double a = -std::numbers::pi / 2 + (std::numbers::pi / 2) * i / n;
        q.left.push_back(18.25 * vec2{std::cos(a), std::sin(a)});
        q.right.push_back(21.75 * vec2{std::cos(a), std::sin(a)});
    }
    hype::lane_map m;
    m.add(q);
    raster_tensor x = hype::make_input_tensor(l);
    hype::build_static_world(m, hype::frame2{}, l, x);
    const grid_spec& g = l.grid;
    int drivable = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const vec2 p{g.col_center(c), g.row_center(r)};
            if (x.at(l.drivable_channel(), r, c) == 0.0f) {
                ASSERT_FALSE(hype::contains(m[0].polygon, p) && hype::contains(m[0].polygon, p + vec2{1e-6, 1e-6}));
                continue;
            }
            ++drivable;
            const double cs = x.at(l.direction_cos_channel(), r, c), sn = x.at(l.direction_sin_channel(), r, c);
            ASSERT_NEAR(std::hypot(cs, sn), 1.0, 1e-6);
            const vec2 t = vec2{-p.y(), p.x()}.normalized();  // counter-clockwise tangent at p
            const double err = std::acos(std::clamp(cs * t.x() + sn * t.y(), -1.0, 1.0));
            EXPECT_LT(err, 0.5 * (std::numbers::pi / 2) / n + 1e-4) << r << ", " << c;
        }
    const double area = std::abs(hype::signed_area(m[0].polygon));  // about 110 m^2
    EXPECT_NEAR(drivable * g.cell_area(), area, 0.05 * area);
}

// ------------------------------------------------------------------------------------------------

TEST(EgoProposal, BoxesAtThePosesOneChannelPerStep) {
    const input_layout l = small_layout();
    raster_tensor e = hype::make_proposal_tensor(l);
    const std::vector<pose2> poses{{1, 0, 0}, {2, 0, 0}, {3, 0, 0}, {4, 0, 0}};
    hype::build_ego_proposal(poses, 4.0, 2.0, l, e);
    for (int step = 1; step <= 4; ++step) EXPECT_EQ(cells_of(e, l.proposal_channel(step)), ego_box_cells(step));
    // A turned proposal: boxes along +y at (0, 2 step), x in [-1, 1] (columns 38..41), y in [2s - 2, 2s + 2].
    const std::vector<pose2> turned{{0, 2, std::numbers::pi / 2}, {0, 4, std::numbers::pi / 2},
                                    {0, 6, std::numbers::pi / 2}, {0, 8, std::numbers::pi / 2}};
    hype::build_ego_proposal(turned, 4.0, 2.0, l, e);
    for (int step = 1; step <= 4; ++step)
        EXPECT_EQ(cells_of(e, l.proposal_channel(step)), rect(36 + 4 * step, 43 + 4 * step, 38, 41)) << step;
    // Errors.
    EXPECT_THROW(hype::build_ego_proposal(std::span<const pose2>(poses).first(3), 4.0, 2.0, l, e),
                 hype::invalid_argument);
    EXPECT_THROW(hype::build_ego_proposal(poses, 0.0, 2.0, l, e), hype::invalid_argument);
    std::vector<pose2> bad = poses;
    bad[2].heading = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(hype::build_ego_proposal(bad, 4.0, 2.0, l, e), hype::invalid_argument);
    raster_tensor x = hype::make_input_tensor(l);
    EXPECT_THROW(hype::build_ego_proposal(poses, 4.0, 2.0, l, x), hype::invalid_argument);
}

TEST(Builders, FullInputThenClearLeavesEverythingZero) {
    const hype::scene base = make_scene();
    hype::scene sc = base;
    sc.map = make_map(true);
    const input_layout l = small_layout();
    const hype::planning_case c = hype::make_case(sc, 0, 10, l.history_steps, l.future_steps);
    raster_tensor x = hype::make_input_tensor(l), e = hype::make_proposal_tensor(l);
    hype::raster_workspace ws;
    hype::build_input(c, l, x, ws);
    std::vector<pose2> poses;
    for (const auto& s : c.future) poses.push_back(c.ego_frame.to_local(s.pose()));
    hype::build_ego_proposal(poses, 4.0, 2.0, l, e);
    EXPECT_FALSE(all_zero(x));
    EXPECT_FALSE(all_zero(e));
    // The logged future is the same straight drive: E step s is the box at (s, 0).
    for (int step = 1; step <= 4; ++step) EXPECT_EQ(cells_of(e, l.proposal_channel(step)), ego_box_cells(step));
    x.clear();
    e.clear();
    EXPECT_TRUE(all_zero(x));
    EXPECT_TRUE(all_zero(e));
}

}  // namespace
