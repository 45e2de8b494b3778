// The footprint cell set, the two cost policies and their agreement.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <utility>
#include <vector>

#include <hype/core/rng.hpp>
#include <hype/cost/footprint.hpp>
#include <hype/cost/grid_cost.hpp>
#include <hype/cost/occupancy_volume.hpp>

namespace {

using hype::grid_spec;
using hype::pose2;

std::set<std::pair<int, int>> spans_as_cells(const grid_spec& g, const pose2& c, double L, double W) {
    std::set<std::pair<int, int>> cells;
    hype::for_each_box_row(g, c, L, W, [&](int r, int c0, int c1) {
        EXPECT_LT(c0, c1);
        for (int k = c0; k < c1; ++k) cells.insert({r, k});
    });
    return cells;
}

// Literal reference: test every cell centre near the box.
std::set<std::pair<int, int>> brute_force_cells(const grid_spec& g, const pose2& c, double L, double W) {
    std::set<std::pair<int, int>> cells;
    const double reach = std::hypot(L, W);
    const int r0 = g.row_of(c.y - reach) - 1, r1 = g.row_of(c.y + reach) + 1;
    const int c0 = g.col_of(c.x - reach) - 1, c1 = g.col_of(c.x + reach) + 1;
    const double cs = std::cos(c.heading), sn = std::sin(c.heading);
    for (int r = r0; r <= r1; ++r)
        for (int k = c0; k <= c1; ++k) {
            const double dx = g.col_center(k) - c.x, dy = g.row_center(r) - c.y;
            const double u = dx * cs + dy * sn, v = -dx * sn + dy * cs;
            if (std::abs(u) <= L / 2 && std::abs(v) <= W / 2) cells.insert({r, k});
        }
    return cells;
}

TEST(Footprint, AxisAlignedBoxCoversTheExpectedCells) {
    grid_spec g;  // 0.25 m cells, cell edges at multiples of 0.25
    // A 1.0 x 0.5 box centred on a cell corner covers 4 x 2 cell centres.
    EXPECT_EQ(spans_as_cells(g, {0.0, 0.0, 0.0}, 1.0, 0.5).size(), 8u);
    // Rotated by 90 degrees it covers 2 x 4.
    const auto rotated = spans_as_cells(g, {0.0, 0.0, std::numbers::pi / 2}, 1.0, 0.5);
    EXPECT_EQ(rotated.size(), 8u);
    EXPECT_TRUE(rotated.count({g.row_of(0.45), g.col_of(0.2)}));
    EXPECT_FALSE(rotated.count({g.row_of(0.45), g.col_of(0.3)}));
}

TEST(Footprint, RowSpansEqualTheBruteForceCellSetForRandomPoses) {
    hype::rng rg(5);
    grid_spec g;
    for (int i = 0; i < 2000; ++i) {
        const pose2 c{rg.uniform(-60, 60), rg.uniform(-60, 60), rg.uniform(-4, 4)};
        const double L = rg.uniform(0.3, 6.0), W = rg.uniform(0.3, 3.0);
        ASSERT_EQ(spans_as_cells(g, c, L, W), brute_force_cells(g, c, L, W))
            << "pose " << c.x << " " << c.y << " " << c.heading << " size " << L << " x " << W;
    }
}

TEST(Footprint, CellCountApproximatesTheArea) {
    hype::rng rg(6);
    grid_spec g;
    for (int i = 0; i < 500; ++i) {
        const pose2 c{rg.uniform(-5, 5), rg.uniform(-5, 5), rg.uniform(-4, 4)};
        const double n = static_cast<double>(spans_as_cells(g, c, 4.5, 1.8).size());
        // Within one ring of cells around the perimeter (2 (L + W) / res cells).
        EXPECT_NEAR(n * g.cell_area(), 4.5 * 1.8, 2 * (4.5 + 1.8) * g.resolution);
    }
}

struct scene {
    grid_spec grid;
    hype::occupancy_volume occ;
    std::vector<hype::ego_state> reference;
};

scene random_scene(std::uint64_t seed, std::size_t steps = 5) {
    scene s;
    s.grid.rows = 120;
    s.grid.cols = 160;
    s.grid.x_min = -20;
    s.grid.y_min = -15;
    s.occ.reset(s.grid, steps);
    hype::rng rg(seed);
    for (std::size_t t = 1; t <= steps; ++t)
        for (float& v : s.occ.step(t)) v = static_cast<float>(rg.uniform());
    for (std::size_t t = 0; t <= steps; ++t)
        s.reference.push_back({rg.uniform(-10, 10), rg.uniform(-10, 10), rg.uniform(-3, 3), 5.0, 0.0, 0.0});
    return s;
}

TEST(GridCost, FastAgreesWithExactOnRandomGridsAndPoses) {
    // Stated tolerance: |fast - exact| <= 1e-5 * (1 + exact), from the float prefix sums.
    hype::grid_cost_params p;
    p.alpha = 3.0;
    p.beta = 0.2;
    p.footprint.center_offset = 1.3;
    p.outside_occupancy = 0.25f;
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        scene s = random_scene(seed);
        hype::exact_grid_cost exact(p);
        hype::fast_grid_cost fast(p);
        exact.set_occupancy(s.occ.view());
        fast.set_occupancy(s.occ.view());
        exact.set_reference(std::span<const hype::ego_state>(s.reference));
        fast.set_reference(std::span<const hype::ego_state>(s.reference));
        hype::rng rg(seed + 100);
        for (int i = 0; i < 3000; ++i) {
            // Poses inside, across the edge of, and outside the grid.
            const pose2 q{rg.uniform(-30, 30), rg.uniform(-25, 25), rg.uniform(-4, 4)};
            const std::size_t t = 1 + rg.below(5);
            const auto e = exact.footprint_terms(q, t);
            const auto f = fast.footprint_terms(q, t);
            ASSERT_NEAR(f.occupancy, e.occupancy, 1e-5 * (1.0 + e.occupancy));
            ASSERT_NEAR(f.deviation, e.deviation, 1e-5 * (1.0 + e.deviation));
        }
        EXPECT_GT(fast.rows_built(), 0u);
    }
}

TEST(GridCost, FullOccupancyGivesAlphaTimesTheCoveredFraction) {
    grid_spec g;
    hype::occupancy_volume occ(g, 3);
    for (std::size_t t = 1; t <= 3; ++t)
        for (float& v : occ.step(t)) v = 1.0f;
    hype::grid_cost_params p;
    p.alpha = 2.0;
    p.beta = 0.0;
    hype::exact_grid_cost exact(p);
    exact.set_occupancy(occ.view());
    const std::vector<hype::ego_state> ref(4);
    exact.set_reference(std::span<const hype::ego_state>(ref));
    // An axis-aligned 4.5 x 1.8 box centred on a cell corner covers the centres at |x| <= 2.25
    // (18 columns) and |y| <= 0.9 (8 rows: +-0.125 .. +-0.875).
    const double expected = 2.0 * (18 * 8) * g.cell_area() / (4.5 * 1.8);
    EXPECT_NEAR(exact.footprint_cost({0.0, 0.0, 0.0}, 1), expected, 1e-12);
    // Off the grid the rule applies: outside_occupancy = 0 by default.
    EXPECT_DOUBLE_EQ(exact.footprint_cost({500.0, 0.0, 0.3}, 2), 0.0);
}

TEST(GridCost, DeviationTermIsZeroOffsetSecondMomentPlusSquaredOffset) {
    grid_spec g;
    hype::occupancy_volume occ(g, 1);
    hype::grid_cost_params p;
    p.alpha = 0.0;
    p.beta = 1.0;
    p.footprint = {4.0, 2.0, 0.0};  // a multiple of the cell size: the cell set is exactly symmetric
    hype::exact_grid_cost exact(p);
    exact.set_occupancy(occ.view());
    const std::vector<hype::ego_state> ref{{}, {0.0, 0.0, 0.0, 0, 0, 0}};
    exact.set_reference(std::span<const hype::ego_state>(ref));
    // Discrete second moment of the 16 x 8 cell centres, weighted by res^2 / (L W) = 1/128.
    double m2 = 0.0;
    for (int i = 0; i < 16; ++i)
        for (int j = 0; j < 8; ++j) {
            const double x = -2.0 + (i + 0.5) * 0.25, y = -1.0 + (j + 0.5) * 0.25;
            m2 += x * x + y * y;
        }
    m2 /= 128.0;
    EXPECT_NEAR(exact.footprint_cost({0.0, 0.0, 0.0}, 1), m2, 1e-12);
    EXPECT_NEAR(m2, exact.minimum_deviation_term(), 0.02);
    // Shifted by an exact number of cells, the kernel sum gains exactly the squared offset.
    EXPECT_NEAR(exact.footprint_cost({0.0, 1.5, 0.0}, 1), m2 + 1.5 * 1.5, 1e-12);
    EXPECT_NEAR(exact.footprint_cost({-2.0, 1.0, 0.0}, 1), m2 + 5.0, 1e-12);
}

TEST(GridCost, OffGridPosesUseTheOutsideValueOnBothPolicies) {
    grid_spec g;
    g.rows = 40;
    g.cols = 40;
    g.x_min = -5;
    g.y_min = -5;
    hype::occupancy_volume occ(g, 1);
    for (float& v : occ.step(1)) v = 0.5f;
    hype::grid_cost_params p;
    p.beta = 0.0;
    p.alpha = 1.0;
    p.outside_occupancy = 1.0f;
    hype::exact_grid_cost exact(p);
    hype::fast_grid_cost fast(p);
    const std::vector<hype::ego_state> ref(2);
    for (auto* c : std::initializer_list<hype::detail::grid_cost_base*>{&exact, &fast})
        c->set_reference(std::span<const hype::ego_state>(ref));
    exact.set_occupancy(occ.view());
    fast.set_occupancy(occ.view());
    const pose2 far{100.0, -100.0, 0.7};
    const double full = exact.footprint_cost(far, 1);
    EXPECT_NEAR(full, 1.0, 0.15);  // covered-cell fraction, all at outside_occupancy = 1
    EXPECT_NEAR(fast.footprint_cost(far, 1), full, 1e-9);
    // Straddling the right edge: between the inside value and the outside value.
    const pose2 edge{5.0, 0.0, 0.0};
    const double e = exact.footprint_cost(edge, 1);
    EXPECT_GT(e, 0.5 * 0.8);
    EXPECT_LT(e, 1.0 * 1.2);
    EXPECT_NEAR(fast.footprint_cost(edge, 1), e, 1e-6);
}

TEST(GridCost, RejectsBadStepsReferenceAndParameters) {
    scene s = random_scene(9, 3);
    hype::exact_grid_cost exact;
    exact.set_occupancy(s.occ.view());
    EXPECT_EQ(exact.steps(), 0u);  // no reference yet
    exact.set_reference(std::span<const hype::ego_state>(s.reference));
    EXPECT_EQ(exact.steps(), 3u);
    EXPECT_THROW((void)exact.footprint_cost({0, 0, 0}, 0), hype::invalid_argument);
    EXPECT_THROW((void)exact.footprint_cost({0, 0, 0}, 4), hype::invalid_argument);
    auto bad = s.reference;
    bad[1].y = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(exact.set_reference(std::span<const hype::ego_state>(bad)), hype::invalid_argument);
    hype::grid_cost_params p;
    p.alpha = -1.0;
    EXPECT_THROW(hype::exact_grid_cost{p}, hype::invalid_argument);
    p = {};
    p.footprint.width = 0.0;
    EXPECT_THROW(hype::fast_grid_cost{p}, hype::invalid_argument);
    p = {};
    p.outside_occupancy = 2.0f;
    EXPECT_THROW(hype::fast_grid_cost{p}, hype::invalid_argument);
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

}  // namespace
