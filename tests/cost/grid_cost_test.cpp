// The footprint cell set, the two cost policies and their agreement.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <span>
#include <utility>
#include <vector>

#include <hype/core/rng.hpp>
#include <hype/cost/footprint.hpp>
#include <hype/cost/grid_cost.hpp>
#include <hype/grid/occupancy.hpp>

namespace {

// The planner's cost policy concept: both shipped policies; a bare cost volume or one that cannot take a
// new occupancy is not one.
struct volume_only {
    double step_cost(const hype::ego_state&, std::size_t) const { return 0.0; }
    std::size_t steps() const { return 30; }
};
struct no_occupancy : volume_only {
    explicit no_occupancy(const hype::grid_cost_config& p = {}) : p_(p) {}
    const hype::grid_cost_config& config() const { return p_; }
    void set_config(const hype::grid_cost_config& p) { p_ = p; }
    void set_reference(std::span<const hype::ego_state>) {}
    hype::grid_cost_config p_;
};
static_assert(hype::GridCostPolicy<hype::exact_grid_cost> && hype::GridCostPolicy<hype::fast_grid_cost>);
static_assert(hype::CostVolume<volume_only, hype::ego_state> && !hype::GridCostPolicy<volume_only>);
static_assert(!hype::GridCostPolicy<no_occupancy>);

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

// Literal reference: test every cell center near the box.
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
    // A 1.0 x 0.5 box centered on a cell corner covers 4 x 2 cell centers.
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

TEST(Footprint, TheBoxCenterLiesCenterOffsetAheadAlongTheHeading) {
    const hype::vehicle_footprint f{4.0, 2.0, 1.3};
    const pose2 north = f.center({1.0, 2.0, std::numbers::pi / 2});
    EXPECT_NEAR(north.x, 1.0, 1e-12);
    EXPECT_NEAR(north.y, 3.3, 1e-12);
    EXPECT_EQ(north.heading, std::numbers::pi / 2);
    const pose2 east = f.center({0.0, 0.0, 0.0});
    EXPECT_NEAR(east.x, 1.3, 1e-12);
    EXPECT_NEAR(east.y, 0.0, 1e-12);
    const pose2 turned = f.center({-2.0, 5.0, std::numbers::pi / 6});
    EXPECT_NEAR(turned.x, -2.0 + 1.3 * std::sqrt(3.0) / 2, 1e-12);
    EXPECT_NEAR(turned.y, 5.0 + 0.65, 1e-12);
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
        for (float& v : s.occ.mutable_step(t)) v = static_cast<float>(rg.uniform());
    for (std::size_t t = 0; t <= steps; ++t)
        s.reference.push_back({rg.uniform(-10, 10), rg.uniform(-10, 10), rg.uniform(-3, 3), 5.0, 0.0, 0.0});
    return s;
}

TEST(GridCost, ExactEqualsALiteralSumOverTheBruteForceCellSet) {
    // The reference against the definition itself: (1/N) sum over the cells whose centers are inside the
    // box of alpha O + beta D, with off-grid cells at the outside value. Tolerance: rounding (1e-6
    // relative for the occupancy, summed in float within a row; 1e-9 for the deviation).
    hype::grid_cost_config p;
    p.alpha = 2.5;
    p.beta = 0.4;
    p.footprint = {4.2, 1.9, 0.8};
    p.outside_occupancy = 0.3f;
    scene s = random_scene(12);
    hype::exact_grid_cost exact(p);
    exact.set_occupancy(s.occ.view());
    exact.set_reference(s.reference);
    hype::rng rg(21);
    for (int i = 0; i < 2000; ++i) {
        const pose2 q{rg.uniform(-28, 28), rg.uniform(-22, 22), rg.uniform(-4, 4)};
        const std::size_t t = 1 + rg.below(5);
        const pose2 c = p.footprint.center(q);
        const auto cells = brute_force_cells(s.grid, c, p.footprint.length, p.footprint.width);
        double occ = 0.0, dev = 0.0;
        // D is measured to the proposal's box center, which is offset like the ego's.
        const pose2 ref = p.footprint.center(s.reference[t].pose());
        for (const auto& [r, k] : cells) {
            occ += s.grid.contains_cell(r, k) ? s.occ.at(t, r, k) : p.outside_occupancy;
            const double dx = s.grid.col_center(k) - ref.x, dy = s.grid.row_center(r) - ref.y;
            dev += dx * dx + dy * dy;
        }
        const double n = static_cast<double>(cells.size());
        const auto e = exact.footprint_terms(q, t);
        ASSERT_NEAR(e.occupancy, p.alpha * occ / n, 1e-6 * (1.0 + e.occupancy));
        ASSERT_NEAR(e.deviation, p.beta * dev / n, 1e-9 * (1.0 + e.deviation));
    }
}

TEST(GridCost, FastAgreesWithExactOnRandomGridsAndPoses) {
    // The fast policy quantizes the pose (center to a quarter cell, heading to 1.4 degree bins), which
    // moves cells on the footprint's boundary. Stated tolerance, on white-noise grids (the worst case)
    // and on grids of random blobs, for poses inside, across the edge of and outside the grid:
    //   occupancy term: |fast - exact| <= 0.08 alpha for every pose, <= 0.02 alpha for 99% of poses;
    //   deviation term: relative difference <= 8% for every pose, <= 3% for 99% of poses.
    hype::grid_cost_config p;
    p.alpha = 3.0;
    p.beta = 0.2;
    p.footprint.center_offset = 1.3;
    p.outside_occupancy = 0.25f;
    for (std::uint64_t seed : {1u, 2u, 3u})
        for (bool blobs : {false, true}) {
            scene s = random_scene(seed);
            if (blobs) {
                hype::rng rb(seed + 7);
                for (std::size_t t = 1; t <= 5; ++t) {
                    for (float& v : s.occ.mutable_step(t)) v = 0.0f;
                    for (int k = 0; k < 30; ++k)
                        s.occ.add_disk(t, rb.uniform(-20, 20), rb.uniform(-15, 15), rb.uniform(0.5, 3.0),
                                       static_cast<float>(rb.uniform()));
                }
            }
            hype::exact_grid_cost exact(p);
            hype::fast_grid_cost fast(p);
            exact.set_occupancy(s.occ.view());
            fast.set_occupancy(s.occ.view());
            exact.set_reference(s.reference);
            fast.set_reference(s.reference);
            hype::rng rg(seed + 100);
            std::vector<double> occ_err, dev_err;
            for (int i = 0; i < 5000; ++i) {
                const pose2 q{rg.uniform(-30, 30), rg.uniform(-25, 25), rg.uniform(-4, 4)};
                const std::size_t t = 1 + rg.below(5);
                const auto e = exact.footprint_terms(q, t);
                const auto f = fast.footprint_terms(q, t);
                occ_err.push_back(std::abs(f.occupancy - e.occupancy) / p.alpha);
                dev_err.push_back(std::abs(f.deviation - e.deviation) / e.deviation);
            }
            std::sort(occ_err.begin(), occ_err.end());
            std::sort(dev_err.begin(), dev_err.end());
            const std::size_t p99 = occ_err.size() * 99 / 100;
            EXPECT_LE(occ_err.back(), 0.08) << "seed " << seed << " blobs " << blobs;
            EXPECT_LE(occ_err[p99], 0.02) << "seed " << seed << " blobs " << blobs;
            EXPECT_LE(dev_err.back(), 0.08) << "seed " << seed << " blobs " << blobs;
            EXPECT_LE(dev_err[p99], 0.03) << "seed " << seed << " blobs " << blobs;
            EXPECT_GT(fast.blocks_built(), 0u);
        }
}

// Both policies with beta = 0.3 on scene s.
struct policy_pair {
    hype::grid_cost_config p;
    hype::exact_grid_cost exact;
    hype::fast_grid_cost fast;
    explicit policy_pair(const scene& s) : p(with_beta(0.3)), exact(p), fast(p) {
        exact.set_occupancy(s.occ.view());
        fast.set_occupancy(s.occ.view());
        exact.set_reference(s.reference);
        fast.set_reference(s.reference);
    }
    static hype::grid_cost_config with_beta(double beta) {
        hype::grid_cost_config c;
        c.beta = beta;
        return c;
    }
};

// A random pose on the fast policy's quantization lattice of grid g: center on a quarter-cell point,
// heading on one of 256 bin centers.
pose2 lattice_pose(hype::rng& rg, const grid_spec& g) {
    const int col = 20 + static_cast<int>(rg.below(120)), row = 20 + static_cast<int>(rg.below(80));
    const int sx = static_cast<int>(rg.below(4)), sy = static_cast<int>(rg.below(4));
    const int bin = static_cast<int>(rg.below(256));
    return {g.x_min + (col + (sx + 0.5) / 4.0) * g.resolution, g.y_min + (row + (sy + 0.5) / 4.0) * g.resolution,
            bin * (2.0 * std::numbers::pi / 256.0)};
}

TEST(GridCost, FastEqualsExactWhenThePoseIsOnTheQuantizationLattice) {
    // Center on a quarter-cell lattice point and heading on a bin center: same cells, so the two
    // policies agree to float rounding (both terms).
    scene s = random_scene(4);
    policy_pair pp(s);
    hype::exact_grid_cost& exact = pp.exact;
    hype::fast_grid_cost& fast = pp.fast;
    hype::rng rg(8);
    for (int i = 0; i < 500; ++i) {
        const pose2 q = lattice_pose(rg, s.grid);
        const std::size_t t = 1 + rg.below(5);
        const auto e = exact.footprint_terms(q, t);
        const auto f = fast.footprint_terms(q, t);
        ASSERT_NEAR(f.occupancy, e.occupancy, 1e-5 * (1.0 + e.occupancy));
        ASSERT_NEAR(f.deviation, e.deviation, 1e-9 * (1.0 + e.deviation));
    }
}

TEST(GridCost, FastDeviationNextToTheLatticeMovesThePatternRigidly) {
    // A center d = 1/100 cell off a lattice point keeps the lattice point's pattern, moved rigidly by d.
    // With E0 = beta w sum |c_i - p|^2 at the lattice pose (the exact term: same cells), the fast term is
    // E0 + beta (2 w d . sum (c_i - p) + |d|^2), so by Cauchy-Schwarz
    //   |fast - E0| <= 2 |d| sqrt(beta E0) + beta |d|^2,
    // far tighter than the stated 3% / 8% agreement; the term's cross part 2 (b - q) . (sx, sy) is what
    // makes it hold.
    scene s = random_scene(9);
    policy_pair pp(s);
    const hype::grid_cost_config& p = pp.p;
    hype::exact_grid_cost& exact = pp.exact;
    hype::fast_grid_cost& fast = pp.fast;
    hype::rng rg(17);
    const double res = s.grid.resolution;
    double worst_ratio = 0.0;
    for (int i = 0; i < 2000; ++i) {
        const pose2 q = lattice_pose(rg, s.grid);
        const double a = rg.uniform(-std::numbers::pi, std::numbers::pi), d = 0.01 * res;
        const pose2 moved{q.x + d * std::cos(a), q.y + d * std::sin(a), q.heading};
        const std::size_t t = 1 + rg.below(5);
        const double e0 = exact.footprint_terms(q, t).deviation;
        const double f = fast.footprint_terms(moved, t).deviation;
        const double bound = 2.0 * d * std::sqrt(p.beta * e0) + p.beta * d * d;
        ASSERT_LE(std::abs(f - e0), bound + 1e-9 * (1.0 + e0)) << "pose " << i;
        worst_ratio = std::max(worst_ratio, std::abs(f - e0) / e0);
    }
    EXPECT_LT(worst_ratio, 0.005);  // measured 0.0018
}

TEST(GridCost, FullOccupancyCostsAlphaAndTheOutsideRuleAppliesOffGrid) {
    grid_spec g;
    hype::occupancy_volume occ(g, 3);
    for (std::size_t t = 1; t <= 3; ++t)
        for (float& v : occ.mutable_step(t)) v = 1.0f;
    hype::grid_cost_config p;
    p.alpha = 2.0;
    p.beta = 0.0;
    p.outside_occupancy = 0.5f;
    hype::exact_grid_cost exact(p);
    hype::fast_grid_cost fast(p);
    exact.set_occupancy(occ.view());
    fast.set_occupancy(occ.view());
    const std::vector<hype::ego_state> ref(4);
    exact.set_reference(ref);
    fast.set_reference(ref);
    // W_ego sums to one: a fully occupied footprint costs alpha wherever it is and however it is turned.
    for (double h : {0.0, 0.3, 1.2, -2.0}) {
        EXPECT_NEAR(exact.footprint_cost({3.1, -7.4, h}, 1), 2.0, 1e-12);
        EXPECT_NEAR(fast.footprint_cost({3.1, -7.4, h}, 1), 2.0, 1e-6);
    }
    // Entirely off the grid every cell has the outside value; straddling the edge, a blend.
    EXPECT_NEAR(exact.footprint_cost({500.0, 0.0, 0.3}, 2), 2.0 * 0.5, 1e-12);
    EXPECT_NEAR(fast.footprint_cost({500.0, 0.0, 0.3}, 2), 2.0 * 0.5, 1e-6);
    const double edge = exact.footprint_cost({50.0, 0.0, 0.0}, 3);  // half the box beyond x_max = 50
    EXPECT_NEAR(edge, 2.0 * 0.75, 1e-12);
    EXPECT_NEAR(fast.footprint_cost({50.0, 0.0, 0.0}, 3), edge, 0.02);
}

TEST(GridCost, DeviationTermIsZeroOffsetSecondMomentPlusSquaredOffset) {
    grid_spec g;
    hype::occupancy_volume occ(g, 1);
    hype::grid_cost_config p;
    p.alpha = 0.0;
    p.beta = 1.0;
    p.footprint = {4.0, 2.0, 0.0};  // a multiple of the cell size: the cell set is exactly symmetric
    hype::exact_grid_cost exact(p);
    exact.set_occupancy(occ.view());
    const std::vector<hype::ego_state> ref{{}, {0.0, 0.0, 0.0, 0, 0, 0}};
    exact.set_reference(ref);
    // Discrete second moment of the 16 x 8 cell centers, weighted by res^2 / (L W) = 1/128.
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
    for (float& v : occ.mutable_step(1)) v = 0.5f;
    hype::grid_cost_config p;
    p.beta = 0.0;
    p.alpha = 1.0;
    p.outside_occupancy = 1.0f;
    hype::exact_grid_cost exact(p);
    hype::fast_grid_cost fast(p);
    const std::vector<hype::ego_state> ref(2);
    for (auto* c : std::initializer_list<hype::detail::grid_cost_base*>{&exact, &fast})
        c->set_reference(ref);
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
    exact.set_reference(s.reference);
    EXPECT_EQ(exact.steps(), 3u);
    EXPECT_THROW((void)exact.footprint_cost({0, 0, 0}, 0), hype::invalid_argument);
    EXPECT_THROW((void)exact.footprint_cost({0, 0, 0}, 4), hype::invalid_argument);
    auto bad = s.reference;
    bad[1].y = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(exact.set_reference(bad), hype::invalid_argument);
    hype::grid_cost_config p;
    p.alpha = -1.0;
    EXPECT_THROW(hype::exact_grid_cost{p}, hype::invalid_argument);
    p = {};
    p.footprint.width = 0.0;
    EXPECT_THROW(hype::fast_grid_cost{p}, hype::invalid_argument);
    p = {};
    p.outside_occupancy = 2.0f;
    EXPECT_THROW(hype::fast_grid_cost{p}, hype::invalid_argument);
}

TEST(GridCost, RebindingAnOccupancyVolumeInvalidatesTheFastCaches) {
    grid_spec g;
    hype::occupancy_volume a(g, 2), b(g, 2);
    a.add_disk(1, 5.0, 0.0, 3.0, 1.0f);  // occupied where b is empty, and the other way round
    b.add_disk(1, -5.0, 0.0, 3.0, 1.0f);
    const std::vector<hype::ego_state> ref(3);
    hype::fast_grid_cost fast;
    hype::exact_grid_cost exact;
    fast.set_reference(ref);
    exact.set_reference(ref);
    const pose2 left{-5.0, 0.0, 0.0}, right{5.0, 0.0, 0.0};
    for (int round = 0; round < 3; ++round) {
        fast.set_occupancy(a.view());
        exact.set_occupancy(a.view());
        EXPECT_NEAR(fast.footprint_terms(right, 1).occupancy, exact.footprint_terms(right, 1).occupancy, 1e-5);
        EXPECT_EQ(fast.footprint_terms(left, 1).occupancy, 0.0);
        fast.set_occupancy(b.view());
        exact.set_occupancy(b.view());
        EXPECT_EQ(fast.footprint_terms(right, 1).occupancy, 0.0);
        EXPECT_NEAR(fast.footprint_terms(left, 1).occupancy, exact.footprint_terms(left, 1).occupancy, 1e-5);
        EXPECT_GT(fast.footprint_terms(left, 1).occupancy, 50.0);
    }
    // Writing into a bound volume and re-binding it is seen, too.
    fast.set_occupancy(a.view());
    EXPECT_EQ(fast.footprint_terms(left, 2).occupancy, 0.0);
    a.add_disk(2, -5.0, 0.0, 3.0, 1.0f);
    fast.set_occupancy(a.view());
    EXPECT_GT(fast.footprint_terms(left, 2).occupancy, 50.0);
}

TEST(GridCost, RejectsNanAndFarAwayPosesAndTooSmallFootprints) {
    scene s = random_scene(2, 2);
    hype::exact_grid_cost exact;
    hype::fast_grid_cost fast;
    exact.set_occupancy(s.occ.view());
    fast.set_occupancy(s.occ.view());
    exact.set_reference(s.reference);
    fast.set_reference(s.reference);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (const pose2& bad : {pose2{nan, 0, 0}, pose2{0, 0, nan}, pose2{1e9, 0, 0}, pose2{0, -1e9, 0}}) {
        EXPECT_THROW((void)exact.footprint_cost(bad, 1), hype::invalid_argument);
        EXPECT_THROW((void)fast.footprint_cost(bad, 1), hype::invalid_argument);
    }
    hype::grid_cost_config tiny;
    tiny.footprint = {0.3, 0.3, 0.0};  // less than 1.5 cells of 0.25 m
    hype::fast_grid_cost f2(tiny);
    EXPECT_THROW(f2.set_occupancy(s.occ.view()), hype::invalid_argument);
    EXPECT_THROW((hype::fast_grid_cost{{}, 100, 4}), hype::invalid_argument);  // bins not a power of two
    EXPECT_THROW((hype::footprint_table{4.5, 1.8, 0.25, 256, 0}), hype::invalid_argument);
}

TEST(FootprintTable, PatternsMatchTheExactCellSetAtTheirOwnPoses) {
    const hype::footprint_table table(4.5, 1.8, 0.25, 64, 2);
    grid_spec g;
    hype::rng rg(3);
    for (int i = 0; i < 300; ++i) {
        const int col = static_cast<int>(rg.below(300)) + 50, row = static_cast<int>(rg.below(300)) + 50;
        const int sx = static_cast<int>(rg.below(2)), sy = static_cast<int>(rg.below(2)), h = static_cast<int>(rg.below(64));
        const pose2 c{g.x_min + (col + (sx + 0.5) / 2) * 0.25, g.y_min + (row + (sy + 0.5) / 2) * 0.25,
                      h * 2 * std::numbers::pi / 64};
        const auto lk = table.find(g, c);
        EXPECT_EQ(lk.row, row);
        EXPECT_EQ(lk.col, col);
        std::set<std::pair<int, int>> from_table;
        for (std::uint32_t k = 0; k < lk.pat->count; ++k) {
            const auto& sp = table.spans()[lk.pat->first + k];
            for (int cc = sp.c0; cc < sp.c1; ++cc) from_table.insert({row + sp.dr, col + cc});
        }
        EXPECT_EQ(from_table, spans_as_cells(g, c, 4.5, 1.8));
        EXPECT_EQ(lk.pat->n, static_cast<double>(from_table.size()));
    }
}

// Binds `occ` and a reference standing at the origin to each cost policy.
template <class... Cost>
void bind(const hype::occupancy_volume& occ, Cost&... costs) {
    static const std::vector<hype::ego_state> ref(2);
    (costs.set_occupancy(occ.view()), ...);
    (costs.set_reference(ref), ...);
}

// The contact term: the largest occupancy over the cells of the ego's own box (the footprint less
// contact_inset), so a box whose margin covers another road user but whose body does not costs nothing,
// and one whose body touches it costs the weight times the occupancy there.
TEST(GridCost, ContactTermTellsTouchingFromBeingClose) {
    grid_spec g;
    hype::occupancy_volume occ(g, 1);
    // Another road user: the cells with centers in y in [1.5, 3.5], x in [-1, 1], occupancy 0.4.
    auto slab = occ.mutable_step(1);
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c)
            if (g.row_center(r) >= 1.5 && g.row_center(r) <= 3.5 && std::abs(g.col_center(c)) <= 1.0)
                slab[g.index(r, c)] = 0.4f;
    hype::grid_cost_config p;
    p.alpha = 100.0;
    p.beta = 0.0;
    p.contact_weight = 10.0;
    p.contact_inset = 0.3;
    p.footprint = {4.6, 2.6, 0.0};  // a 4.0 m x 2.0 m vehicle with a 0.3 m margin
    hype::exact_grid_cost exact(p);
    hype::fast_grid_cost fast(p);
    bind(occ, exact, fast);
    // Far away: neither term.
    EXPECT_EQ(exact.footprint_terms({0.0, -3.0, 0.0}, 1).contact, 0.0);
    EXPECT_EQ(fast.footprint_terms({0.0, -3.0, 0.0}, 1).contact, 0.0);
    // Close (the body's edge at y = 1.4, below the occupied row centered at 1.625; the margin's at 1.7,
    // above it): the mean occupancy sees the margin's overlap, the contact term does not.
    const hype::cost_terms close = exact.footprint_terms({0.0, 0.4, 0.0}, 1);
    EXPECT_GT(close.occupancy, 0.0);
    EXPECT_EQ(close.contact, 0.0);
    EXPECT_EQ(fast.footprint_terms({0.0, 0.4, 0.0}, 1).contact, 0.0);
    // Touching (the body's edge at 1.7 covers the row at 1.625): the weight times the occupancy.
    const hype::cost_terms touch = exact.footprint_terms({0.0, 0.7, 0.0}, 1);
    EXPECT_NEAR(touch.contact, 4.0, 1e-6);
    EXPECT_NEAR(fast.footprint_terms({0.0, 0.7, 0.0}, 1).contact, 4.0, 1e-6);
    EXPECT_NEAR(touch.total(), touch.occupancy + touch.contact, 1e-12);  // it enters the total
    // Turned by 90 degrees, the body's front edge (2 m ahead of its center) covers the occupied row at
    // y = 1.7 and stops short of it at 1.55.
    EXPECT_NEAR(exact.footprint_terms({0.0, -0.3, std::numbers::pi / 2.0}, 1).contact, 4.0, 1e-6);
    EXPECT_EQ(exact.footprint_terms({0.0, -0.45, std::numbers::pi / 2.0}, 1).contact, 0.0);
    // Off the grid, cells read outside_occupancy.
    p.outside_occupancy = 0.5f;
    hype::exact_grid_cost outside(p);
    hype::fast_grid_cost fast_outside(p);
    bind(occ, outside, fast_outside);
    EXPECT_NEAR(outside.footprint_terms({-50.0, 0.0, 0.0}, 1).contact, 5.0, 1e-6);
    EXPECT_NEAR(fast_outside.footprint_terms({-50.0, 0.0, 0.0}, 1).contact, 5.0, 1e-6);
    // Weight 0: no term. An inset that leaves no box is refused.
    p.contact_weight = 0.0;
    hype::exact_grid_cost off(p);
    bind(occ, off);
    EXPECT_EQ(off.footprint_terms({0.0, 0.7, 0.0}, 1).contact, 0.0);
    p.contact_inset = 1.26;
    EXPECT_THROW(hype::exact_grid_cost{p}, hype::invalid_argument);
}

// The fast policy takes the contact box's cells from its footprint table (the pose quantized as for the
// occupancy term) and skips them where the footprint covers only empty tiles. At every pose its term must
// equal the exact policy's at the quantized pose, for insets from none to most of the box.
TEST(GridCost, FastContactTermIsTheExactOneAtTheQuantizedPose) {
    grid_spec g;
    hype::occupancy_volume occ(g, 1);
    auto slab = occ.mutable_step(1);
    slab[g.index(g.row_of(0.1), g.col_of(0.1))] = 1.0f;  // two occupied cells
    slab[g.index(g.row_of(5.0), g.col_of(-7.0))] = 0.25f;
    for (double inset : {0.0, 0.1, 0.3, 0.8}) {
        hype::grid_cost_config p;
        p.beta = 0.0;
        p.contact_weight = 10.0;
        p.contact_inset = inset;
        p.footprint = {4.6 + 2.0 * inset, 2.0 + 2.0 * inset, 0.0};
        hype::exact_grid_cost exact(p);
        hype::fast_grid_cost fast(p);
        bind(occ, exact, fast);
        ASSERT_EQ(fast.table()->inner_inset(), inset);
        hype::rng r(7);
        int touching = 0;
        for (int i = 0; i < 20000; ++i) {
            const pose2 q{r.uniform(-10.0, 6.0), r.uniform(-4.0, 9.0), r.uniform(-std::numbers::pi, std::numbers::pi)};
            const auto lk = fast.table()->find(g, q);
            const int bin = static_cast<int>(std::floor(q.heading * 256.0 / (2.0 * std::numbers::pi) + 0.5)) & 255;
            const pose2 quantized{lk.qx, lk.qy, bin * (2.0 * std::numbers::pi / 256.0)};
            const double e = exact.footprint_terms(quantized, 1).contact;
            ASSERT_EQ(fast.footprint_terms(q, 1).contact, e) << "inset " << inset << " at " << q.x << ", " << q.y << ", " << q.heading;
            touching += e > 0.0;
        }
        EXPECT_GT(touching, 100);  // the poses do reach the occupied cells
    }
}

}  // namespace

namespace {

TEST(GridCost, DeviationCapBoundsTheDeviationTermOnBothPolicies) {
    grid_spec g;
    hype::occupancy_volume occ(g, 1);
    hype::grid_cost_config p;
    p.alpha = 0.0;
    p.beta = 1.0;
    p.footprint = {4.0, 2.0, 0.0};
    hype::grid_cost_config capped = p;
    capped.deviation_cap = 3.0;
    const std::vector<hype::ego_state> ref{{}, {0.0, 0.0, 0.0, 0, 0, 0}};
    hype::exact_grid_cost e0(p), e1(capped);
    hype::fast_grid_cost f1(capped);
    for (auto* c : {static_cast<hype::detail::grid_cost_base*>(&e0), static_cast<hype::detail::grid_cost_base*>(&e1),
                    static_cast<hype::detail::grid_cost_base*>(&f1)})
        c->set_reference(ref);
    e0.set_occupancy(occ.view());
    e1.set_occupancy(occ.view());
    f1.set_occupancy(occ.view());
    // Near the reference the cap does not bind; 1.5 m off it does (the uncapped term is m2 + 2.25 > 3).
    EXPECT_DOUBLE_EQ(e1.footprint_cost({0.5, 0.0, 0.0}, 1), e0.footprint_cost({0.5, 0.0, 0.0}, 1));
    EXPECT_GT(e0.footprint_cost({0.0, 1.5, 0.0}, 1), 3.0);
    EXPECT_DOUBLE_EQ(e1.footprint_cost({0.0, 1.5, 0.0}, 1), 3.0);
    EXPECT_DOUBLE_EQ(f1.footprint_cost({0.0, 10.0, 0.0}, 1), 3.0);
    capped.deviation_cap = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(hype::exact_grid_cost{capped}, hype::invalid_argument);
}

TEST(GridCost, OffRoadTermIsTheWeightedShareOfCornersOutsideTheMask) {
    grid_spec g;
    hype::occupancy_volume occ(g, 1);
    // Drivable: the strip |y| <= 2 m.
    std::vector<float> mask(g.cells(), 0.0f);
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c)
            if (std::abs(g.row_center(r)) <= 2.0) mask[g.index(r, c)] = 1.0f;
    hype::grid_cost_config p;
    p.alpha = 0.0;
    p.beta = 0.0;
    p.off_road_weight = 8.0;
    p.footprint = {4.0, 2.0, 0.0};
    const std::vector<hype::ego_state> ref(2);
    hype::exact_grid_cost exact(p);
    hype::fast_grid_cost fast(p);
    exact.set_occupancy(occ.view());
    fast.set_occupancy(occ.view());
    exact.set_reference(ref);
    fast.set_reference(ref);
    // Without a mask there is no term.
    EXPECT_EQ(exact.footprint_terms({0.0, 1.8, 0.0}, 1).off_road, 0.0);
    exact.set_drivable_area(mask, g);
    fast.set_drivable_area(mask, g);
    // Inside the strip: 0. Two corners beyond y = 2 (the box's upper edge at 2.8): half the weight.
    // All four out: the weight. Corners off the grid count as drivable.
    EXPECT_EQ(exact.footprint_terms({0.0, 0.0, 0.0}, 1).off_road, 0.0);
    EXPECT_DOUBLE_EQ(exact.footprint_terms({0.0, 1.8, 0.0}, 1).off_road, 4.0);
    EXPECT_DOUBLE_EQ(fast.footprint_terms({0.0, 1.8, 0.0}, 1).off_road, 4.0);
    EXPECT_DOUBLE_EQ(exact.footprint_terms({0.0, 10.0, 0.0}, 1).off_road, 8.0);
    EXPECT_DOUBLE_EQ(fast.footprint_terms({0.0, 10.0, 0.0}, 1).off_road, 8.0);
    EXPECT_DOUBLE_EQ(exact.footprint_cost({0.0, 10.0, 0.0}, 1), 8.0);  // it enters the total
    EXPECT_EQ(exact.footprint_terms({500.0, 10.0, 0.0}, 1).off_road, 0.0);
    // A mask of the wrong size is refused, an empty one unbinds.
    EXPECT_THROW(exact.set_drivable_area(std::span<const float>(mask).first(10), g), hype::invalid_argument);
    exact.set_drivable_area({}, g);
    EXPECT_EQ(exact.footprint_terms({0.0, 10.0, 0.0}, 1).off_road, 0.0);
}

}  // namespace
