// The tracked grid stack and the occupancy volume built on it: what clear() zeroes, what marks a layer
// as written (and what does not), assign, the views' indexing, and bad ranges.
#include <gtest/gtest.h>

#include <limits>

#include <cstddef>
#include <numbers>
#include <thread>
#include <utility>
#include <array>
#include <vector>

#include "hype/grid/box_scan.hpp"
#include "hype/grid/grid_stack.hpp"
#include "hype/grid/occupancy.hpp"

namespace {

using hype::grid_spec;

grid_spec small_grid() {
    grid_spec g;
    g.rows = 50;
    g.cols = 60;
    g.x_min = -5;
    g.y_min = -5;
    return g;
}

bool all_zero(std::span<const float> v) {
    for (float x : v)
        if (x != 0.0f) return false;
    return true;
}

TEST(GridStack, ClearZeroesWhatWasRecordedAndOnlyThat) {
    const grid_spec g = small_grid();
    hype::grid_stack s(3, g);
    EXPECT_EQ(s.layers(), 3u);
    EXPECT_EQ(s.layer_size(), g.cells());
    EXPECT_EQ(s.written_cells(), 0u);
    float* r = s.row(1, 7, 2, 6);
    for (int c = 2; c < 6; ++c) r[c] = 1.0f;
    s.mark_written(2, 9, -4, 3);   // clamped to [0, 3)
    s.mark_written(2, 99, 0, 10);  // a row off the grid: ignored
    s.raw_layer(2)[g.index(9, 1)] = 2.0f;
    s.raw_layer(0)[g.index(0, 0)] = 3.0f;  // written but not reported
    EXPECT_EQ(s.written_cells(), 4u + 3u);
    EXPECT_EQ(s.written_rows(1), std::make_pair(7, 8));
    EXPECT_EQ(s.written_rows(2), std::make_pair(9, 10));
    EXPECT_GE(s.written_rows(0).first, s.written_rows(0).second);
    EXPECT_FLOAT_EQ(s.at(1, 7, 3), 1.0f);
    s.clear();
    EXPECT_EQ(s.written_cells(), 0u);
    EXPECT_TRUE(all_zero(s.layer(1)));
    EXPECT_TRUE(all_zero(s.layer(2)));
    EXPECT_FLOAT_EQ(s.at(0, 0, 0), 3.0f);  // the contract: unreported writes are not cleared
}

TEST(GridStack, ConstReadsMarkNothingMutableAccessorsMarkWholeLayers) {
    const grid_spec g = small_grid();
    hype::grid_stack s(2, g);
    float sum = 0.0f;
    for (float v : s.layer(1)) sum += v;  // s is not const: still a read
    for (float v : s.data()) sum += v;
    sum += s.at(0, 1, 1) + s.view().at(1, 2, 2);
    EXPECT_EQ(sum, 0.0f);
    EXPECT_EQ(s.written_cells(), 0u);
    auto l = s.mutable_layer(1);
    EXPECT_EQ(s.written_cells(), g.cells());
    l[5] = 1.0f;
    s.clear_layers(0, 1);  // layer 0 only: layer 1 keeps its value and its mark
    EXPECT_FLOAT_EQ(s.layer(1)[5], 1.0f);
    EXPECT_EQ(s.written_cells(), g.cells());
    (void)s.mutable_data();
    EXPECT_EQ(s.written_cells(), 2 * g.cells());
    s.clear();
    EXPECT_TRUE(all_zero(s.data()));
    EXPECT_THROW((void)s.layer(2), hype::invalid_argument);
    EXPECT_THROW((void)s.mutable_layer(2), hype::invalid_argument);
    EXPECT_THROW(s.clear_layers(1, 2), hype::invalid_argument);
    EXPECT_NO_THROW(s.clear_layers(2, 0));
    EXPECT_THROW(hype::grid_stack(hype::grid_stack::max_layers + 1, g), hype::invalid_argument);
}

TEST(GridStack, AssignCopiesWhatEitherWroteAndNeedsTheSameShape) {
    const grid_spec g = small_grid();
    hype::grid_stack a(2, g), b(2, g);
    b.row(0, 3, 0, 60)[10] = 5.0f;  // b's own write, which a does not have
    a.row(1, 4, 8, 12)[9] = 0.5f;
    b.assign(a);
    EXPECT_FLOAT_EQ(b.at(0, 3, 10), 0.0f);
    EXPECT_FLOAT_EQ(b.at(1, 4, 9), 0.5f);
    EXPECT_EQ(b.written_cells(), 4u);
    hype::grid_stack c(3, g);
    EXPECT_THROW(c.assign(a), hype::invalid_argument);
}

TEST(GridStack, RowsOfOneLayerCanBeWrittenConcurrently) {
    const grid_spec g = small_grid();
    hype::grid_stack s(1, g);
    auto fill = [&](int first) {
        for (int r = first; r < g.rows; r += 2) {
            float* p = s.row(0, r, 0, g.cols);
            for (int c = 0; c < g.cols; ++c) p[c] = 1.0f;
        }
    };
    std::thread t0(fill, 0), t1(fill, 1);
    t0.join();
    t1.join();
    EXPECT_EQ(s.written_cells(), g.cells());
    s.clear();
    EXPECT_TRUE(all_zero(s.data()));
}

TEST(OccupancyVolume, StepsAreNumberedFromOneOverTheLayers) {
    const grid_spec g = small_grid();
    hype::occupancy_volume occ(g, 3);
    occ.row(2, 5, 6, 7)[6] = 0.75f;
    const hype::occupancy_view v = occ.view();
    EXPECT_EQ(v.steps(), 3u);
    EXPECT_EQ(v.grid(), g);
    EXPECT_EQ(v.size(), 3 * g.cells());
    EXPECT_FLOAT_EQ(v.at(2, 5, 6), 0.75f);
    EXPECT_FLOAT_EQ(v.layers().at(1, 5, 6), 0.75f);
    EXPECT_FLOAT_EQ(v.step(2)[g.index(5, 6)], 0.75f);
    EXPECT_FLOAT_EQ(occ.at(2, 5, 6), 0.75f);
    EXPECT_FLOAT_EQ(occ.step(2)[g.index(5, 6)], 0.75f);
    EXPECT_EQ(v.data() + g.cells(), v.step(2).data());
    EXPECT_THROW((void)occ.step(0), hype::invalid_argument);
    EXPECT_THROW((void)occ.step(4), hype::invalid_argument);
    EXPECT_THROW((void)occ.mutable_step(4), hype::invalid_argument);
}

TEST(OccupancyVolume, DiskAndMass) {
    grid_spec g;
    hype::occupancy_volume occ(g, 2);
    occ.add_disk(2, 10.0, -3.0, 2.0, 1.0f);
    EXPECT_DOUBLE_EQ(occ.mass(1), 0.0);
    EXPECT_NEAR(occ.mass(2), std::numbers::pi * 4.0, 0.6);
    EXPECT_FLOAT_EQ(occ.at(2, g.row_of(-3.0), g.col_of(10.0)), 1.0f);
    occ.add_disk(1, 1000.0, 0.0, 2.0, 1.0f);  // entirely off the grid: ignored
    EXPECT_DOUBLE_EQ(occ.mass(1), 0.0);
    EXPECT_THROW((void)occ.step(3), hype::invalid_argument);
}

TEST(OccupancyVolume, ClearZeroesExactlyWhatWasWrittenAndAssignCopiesIt) {
    const grid_spec g = small_grid();
    hype::occupancy_volume a(g, 3), b(g, 3);
    a.add_disk(1, 0.0, 0.0, 1.0, 0.7f);
    float* r = a.row(3, 10, 5, 9);
    for (int c = 5; c < 9; ++c) r[c] = 0.25f;
    EXPECT_GT(a.written_cells(), 0u);
    EXPECT_NEAR(a.mass(3), 4 * 0.25 * g.cell_area(), 1e-9);
    b.assign(a);
    for (std::size_t t = 1; t <= 3; ++t)
        for (std::size_t i = 0; i < g.cells(); ++i) ASSERT_EQ(a.step(t)[i], b.step(t)[i]);
    a.clear();
    EXPECT_EQ(a.written_cells(), 0u);
    EXPECT_TRUE(all_zero(a.data()));
    // Reading a non-const volume marks nothing; a full-step write through mutable_step() marks the step.
    double m = 0.0;
    for (float v : a.step(2)) m += v;
    EXPECT_EQ(m, 0.0);
    EXPECT_EQ(a.written_cells(), 0u);
    for (float& v : a.mutable_step(2)) v = 1.0f;
    EXPECT_EQ(a.written_cells(), g.cells());
    a.clear();
    EXPECT_TRUE(all_zero(a.data()));
    hype::occupancy_volume other(g, 2);
    EXPECT_THROW(b.assign(other), hype::invalid_argument);
}

TEST(BoxScan, CoversTheCellCentersInsideTheBox) {
    // A 2.1 m x 1.1 m box at the center of cell (20, 20) of a 0.25 m grid, heading 0: the centers within
    // 4.2 columns and 2.2 rows, i.e. 9 x 5 cells.
    const grid_spec g = small_grid();
    const hype::pose2 c{g.col_center(20), g.row_center(20), 0.0};
    std::size_t cells = 0;
    hype::for_each_box_row(g, c, 2.1, 1.1, [&](int r, int c0, int c1) {
        EXPECT_GE(r, 18);
        EXPECT_LE(r, 22);
        EXPECT_EQ(c0, 16);
        EXPECT_EQ(c1, 25);
        cells += static_cast<std::size_t>(c1 - c0);
    });
    EXPECT_EQ(cells, 9u * 5u);
    EXPECT_THROW(hype::for_each_box_row(g, {1e300, 0.0, 0.0}, 1.0, 1.0, [](int, int, int) {}), hype::invalid_argument);
}

TEST(BoxScan, ARowRangeVisitsThoseRowsWithTheSameSpans) {
    const grid_spec g = small_grid();
    for (const double heading : {0.0, 0.3, 1.2, -2.5}) {
        const hype::pose2 c{g.col_center(20) + 0.1, g.row_center(20) - 0.07, heading};
        std::vector<std::array<int, 3>> all, some;
        hype::for_each_box_row(g, c, 6.3, 2.1, [&](int r, int c0, int c1) { all.push_back({r, c0, c1}); });
        hype::for_each_box_row(g, c, 6.3, 2.1, 19, 23, [&](int r, int c0, int c1) { some.push_back({r, c0, c1}); });
        std::vector<std::array<int, 3>> want;
        for (const auto& s : all)
            if (s[0] >= 19 && s[0] < 23) want.push_back(s);
        EXPECT_EQ(some, want) << heading;
        EXPECT_FALSE(want.empty());
    }
    // A box a million metres long across the grid (found by hype_fuzz_planner_case: 24 s of rows off the
    // grid): clipped to the grid's rows, the scan visits at most those.
    const hype::pose2 across{g.col_center(20), g.row_center(20), 1.5707963};
    std::size_t rows = 0;
    hype::for_each_box_row(g, across, 1e6, 2.0, 0, g.rows, [&](int r, int, int) {
        EXPECT_GE(r, 0);
        EXPECT_LT(r, g.rows);
        ++rows;
    });
    EXPECT_EQ(rows, static_cast<std::size_t>(g.rows));
}

TEST(BoxScan, RefusesBoxesWhoseCellsWouldOverflowAnIndex) {
    // Found by hype_fuzz_planner_case: an agent 1e137 m long made the row range overflow an int (UBSan).
    const grid_spec g = small_grid();
    const hype::pose2 c{g.col_center(20), g.row_center(20), 0.3};
    const auto none = [](int, int, int) {};
    for (const double bad : {1.78e137, -1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 1.1e7}) {
        EXPECT_THROW(hype::for_each_box_row(g, c, bad, 1.0, none), hype::invalid_argument) << bad;
        EXPECT_THROW(hype::for_each_box_row(g, c, 1.0, bad, none), hype::invalid_argument) << bad;
    }
    EXPECT_NO_THROW(hype::for_each_box_row(g, c, 0.0, 0.0, none));
    EXPECT_NO_THROW(hype::for_each_box_row(g, c, 1e6, 1.0, none));  // large, but its cells fit an int
    grid_spec fine = g;
    fine.resolution = 1e-4;  // 1e9 cells are 1e5 m: a box 2e5 m away is refused, not overflowed
    EXPECT_THROW(hype::for_each_box_row(fine, {2e5, 0.0, 0.0}, 1.0, 1.0, none), hype::invalid_argument);
}

}  // namespace
