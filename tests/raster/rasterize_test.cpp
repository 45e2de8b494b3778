// Rasterization primitives against hand-computed rasters and brute-force per-cell tests.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <hype/raster/rasterize.hpp>

#include "../support/geometry_oracles.hpp"

namespace {

using hype::grid_spec;
using hype::pose2;
using hype::raster_op;
using hype::vec2;

// A 10 x 10 grid of 1 m cells with its lower-left corner at the origin: cell (r, c) has its center at
// (c + 0.5, r + 0.5), which keeps hand-computed rasters readable.
grid_spec unit_grid() {
    grid_spec g;
    g.rows = 10;
    g.cols = 10;
    g.resolution = 1.0;
    g.x_min = 0.0;
    g.y_min = 0.0;
    return g;
}

// An irregular grid (rows != cols, odd origin) for the randomized tests.
grid_spec odd_grid() {
    grid_spec g;
    g.rows = 70;
    g.cols = 90;
    g.resolution = 0.5;
    g.x_min = -13.3;
    g.y_min = 7.1;
    return g;
}

using cell_set = std::set<std::pair<int, int>>;

cell_set cells_of(const grid_spec& g, const std::vector<float>& img) {
    cell_set s;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c)
            if (img[g.index(r, c)] != 0.0f) s.insert({r, c});
    return s;
}

cell_set polygon_cells(const grid_spec& g, const std::vector<vec2>& poly) {
    cell_set s;
    hype::for_each_polygon_span(g, poly, [&](int r, int c0, int c1) {
        for (int c = c0; c < c1; ++c) EXPECT_TRUE(s.insert({r, c}).second) << "cell reported twice";
    });
    return s;
}

// Rows drawn as strings, top row (largest y) first, '#' for covered cells.
std::vector<std::string> picture(const grid_spec& g, const cell_set& s) {
    std::vector<std::string> out;
    for (int r = g.rows - 1; r >= 0; --r) {
        std::string row;
        for (int c = 0; c < g.cols; ++c) row += s.count({r, c}) ? '#' : '.';
        out.push_back(row);
    }
    return out;
}

using hype_test::segment_distance;

// Brute-force even-odd test (ray to +x), independent of the rasterizer's code.
bool even_odd(const std::vector<vec2>& poly, const vec2& p) {
    bool in = false;
    for (std::size_t i = 0, n = poly.size(); i < n; ++i) {
        const vec2& a = poly[i];
        const vec2& b = poly[(i + 1) % n];
        if ((a.y() <= p.y()) != (b.y() <= p.y())) {
            const double x = a.x() + (p.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
            if (x > p.x()) in = !in;
        }
    }
    return in;
}

double edge_distance(const std::vector<vec2>& poly, const vec2& p) {
    double d = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0, n = poly.size(); i < n; ++i) d = std::min(d, segment_distance(p, poly[i], poly[(i + 1) % n]));
    return d;
}

double perimeter(const std::vector<vec2>& poly) {
    double p = 0.0;
    for (std::size_t i = 0, n = poly.size(); i < n; ++i) p += (poly[(i + 1) % n] - poly[i]).norm();
    return p;
}

// A star-shaped (generally concave) polygon around `c`: sorted random angles, random radii.
std::vector<vec2> random_star(std::mt19937& rng, const vec2& c, double rmin, double rmax, int n) {
    std::uniform_real_distribution<double> ang(0.0, 2.0 * std::numbers::pi), rad(rmin, rmax);
    std::vector<double> a(static_cast<std::size_t>(n));
    for (double& v : a) v = ang(rng);
    std::sort(a.begin(), a.end());
    std::vector<vec2> poly;
    for (double v : a) {
        const double r = rad(rng);
        poly.push_back(c + r * vec2{std::cos(v), std::sin(v)});
    }
    return poly;
}

void expect_matches_brute_force(const grid_spec& g, const std::vector<vec2>& poly) {
    const cell_set got = polygon_cells(g, poly);
    int compared = 0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const vec2 p{g.col_center(c), g.row_center(r)};
            if (edge_distance(poly, p) < 1e-9) continue;  // on an edge: the convention decides
            ++compared;
            ASSERT_EQ(got.count({r, c}) == 1, even_odd(poly, p)) << "cell " << r << ", " << c;
        }
    EXPECT_GT(compared, g.rows * g.cols / 2);
}

// ------------------------------------------------------------------------------------------------

TEST(Polygon, UnitAlignedSquareCoversTheCellsWhoseCentersItContains) {
    const grid_spec g = unit_grid();
    std::vector<float> img(g.cells(), 0.0f);
    // x in [2, 5], y in [3, 7]: centers x = 2.5, 3.5, 4.5 (cols 2..4) and y = 3.5 .. 6.5 (rows 3..6).
    const std::vector<vec2> sq{{2, 3}, {5, 3}, {5, 7}, {2, 7}};
    EXPECT_EQ(hype::fill_polygon(g, sq, img, 1.0f), 12u);
    cell_set want;
    for (int r = 3; r <= 6; ++r)
        for (int c = 2; c <= 4; ++c) want.insert({r, c});
    EXPECT_EQ(cells_of(g, img), want);
}

TEST(Polygon, CentersOnEdgesFollowTheHalfOpenRule) {
    const grid_spec g = unit_grid();
    // Edges through cell centers: x = 2.5 and 5.5, y = 3.5 and 6.5. Left and lower edges are in, right
    // and upper edges are out: cols 2..4, rows 3..5.
    const std::vector<vec2> sq{{2.5, 3.5}, {5.5, 3.5}, {5.5, 6.5}, {2.5, 6.5}};
    cell_set want;
    for (int r = 3; r <= 5; ++r)
        for (int c = 2; c <= 4; ++c) want.insert({r, c});
    EXPECT_EQ(polygon_cells(g, sq), want);
    // The same square clockwise gives the same cells.
    const std::vector<vec2> cw(sq.rbegin(), sq.rend());
    EXPECT_EQ(polygon_cells(g, cw), want);
}

TEST(Polygon, PolygonsSharingAnEdgeThroughCentersTileWithoutOverlapOrGap) {
    const grid_spec g = unit_grid();
    // Two quads sharing the slanted edge (4.5, 1.5)-(5.5, 8.5), which passes through centers.
    const std::vector<vec2> left{{1.5, 1.5}, {4.5, 1.5}, {5.5, 8.5}, {1.5, 8.5}};
    const std::vector<vec2> right{{4.5, 1.5}, {8.5, 1.5}, {8.5, 8.5}, {5.5, 8.5}};
    const std::vector<vec2> whole{{1.5, 1.5}, {8.5, 1.5}, {8.5, 8.5}, {1.5, 8.5}};
    const cell_set a = polygon_cells(g, left), b = polygon_cells(g, right), w = polygon_cells(g, whole);
    cell_set u = a;
    for (const auto& c : b) EXPECT_TRUE(u.insert(c).second) << "both cover " << c.first << ", " << c.second;
    EXPECT_EQ(u, w);
    EXPECT_EQ(w.size(), 49u);  // rows 1..7, cols 1..7
}

TEST(Polygon, Triangle) {
    const grid_spec g = unit_grid();
    // Centers (c + 0.5, r + 0.5) with x + y < 4: r + c <= 2. Those with r + c = 3 lie on the hypotenuse,
    // at the right end of their row's interval: excluded.
    const std::vector<vec2> tri{{0, 0}, {4, 0}, {0, 4}};
    const std::vector<std::string> want{
        "..........", "..........", "..........", "..........", "..........",
        "..........", "..........", "#.........", "##........", "###.......",
    };
    EXPECT_EQ(picture(g, polygon_cells(g, tri)), want);
}

TEST(Polygon, RotatedSquareMatchesTheDiamond) {
    grid_spec g = unit_grid();
    g.x_min = -5.0;
    g.y_min = -5.0;
    // |x| + |y| <= 2.5 around the origin: centers with |x| + |y| in {1, 2}.
    const std::vector<vec2> diamond{{2.5, 0}, {0, 2.5}, {-2.5, 0}, {0, -2.5}};
    const std::vector<std::string> want{
        "..........", "..........", "..........", "....##....", "...####...",
        "...####...", "....##....", "..........", "..........", "..........",
    };
    EXPECT_EQ(picture(g, polygon_cells(g, diamond)), want);
}

TEST(Polygon, CrossingTheGridEdgeIsClipped) {
    const grid_spec g = unit_grid();
    std::vector<float> img(g.cells(), 0.0f);
    // x in [-2, 3], y in [-1, 2]: inside the grid cols 0..2, rows 0..1.
    const std::vector<vec2> rect{{-2, -1}, {3, -1}, {3, 2}, {-2, 2}};
    EXPECT_EQ(hype::fill_polygon(g, rect, img, 1.0f), 6u);
    cell_set want;
    for (int r = 0; r <= 1; ++r)
        for (int c = 0; c <= 2; ++c) want.insert({r, c});
    EXPECT_EQ(cells_of(g, img), want);
    // A polygon much larger than the grid covers all of it, once.
    std::fill(img.begin(), img.end(), 0.0f);
    const std::vector<vec2> big{{-1e6, -1e6}, {1e6, -1e6}, {1e6, 1e6}, {-1e6, 1e6}};
    EXPECT_EQ(hype::fill_polygon(g, big, img, 1.0f, raster_op::add), g.cells());
    for (float v : img) EXPECT_EQ(v, 1.0f);
}

TEST(Polygon, ConcaveUShape) {
    const grid_spec g = unit_grid();
    // U: outer [1, 9] x [1, 9], notch [3, 7] x [3, 9] open at the top.
    const std::vector<vec2> u{{1, 1}, {9, 1}, {9, 9}, {7, 9}, {7, 3}, {3, 3}, {3, 9}, {1, 9}};
    const std::vector<std::string> want{
        "..........", ".##....##.", ".##....##.", ".##....##.", ".##....##.",
        ".##....##.", ".##....##.", ".########.", ".########.", "..........",
    };
    const cell_set s = polygon_cells(g, u);
    EXPECT_EQ(picture(g, s), want);
    EXPECT_EQ(static_cast<double>(s.size()) * g.cell_area(), std::abs(hype::signed_area(u)));  // 40
}

TEST(Polygon, ConcaveLShapeRotated) {
    grid_spec g = unit_grid();
    g.x_min = -5.0;
    g.y_min = -5.0;
    // An L of unit-cell blocks, rotated by 90 degrees about the origin: the cells rotate with it.
    const std::vector<vec2> l{{-3, -3}, {1, -3}, {1, -1}, {-1, -1}, {-1, 3}, {-3, 3}};
    std::vector<vec2> rot;
    for (const vec2& p : l) rot.push_back({-p.y(), p.x()});
    const cell_set a = polygon_cells(g, l), b = polygon_cells(g, rot);
    EXPECT_EQ(a.size(), 16u);  // 4 x 2 + 2 x 4 blocks of area 1
    cell_set a_rot;
    for (const auto& [r, c] : a) {
        // center (x, y) -> (-y, x); x = c - 4.5, y = r - 4.5
        const double x = c - 4.5, y = r - 4.5;
        a_rot.insert({g.row_of(x), g.col_of(-y)});
    }
    EXPECT_EQ(a_rot, b);
}

TEST(Polygon, EntirelyOutsideWritesNothing) {
    const grid_spec g = unit_grid();
    std::vector<float> img(g.cells(), 0.0f);
    for (const std::vector<vec2>& p : {std::vector<vec2>{{11, 2}, {15, 2}, {13, 6}},
                                       std::vector<vec2>{{2, -8}, {6, -8}, {4, -0.6}},
                                       std::vector<vec2>{{-30, 40}, {30, 40}, {0, 50}},
                                       std::vector<vec2>{{-1e8, -1e8}, {-1e8 + 1, -1e8}, {-1e8, -1e8 + 1}}}) {
        EXPECT_EQ(hype::fill_polygon(g, p, img, 1.0f), 0u);
    }
    for (float v : img) EXPECT_EQ(v, 0.0f);
}

TEST(Polygon, DegenerateInputs) {
    const grid_spec g = unit_grid();
    std::vector<float> img(g.cells(), 0.0f);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    EXPECT_THROW(hype::fill_polygon(g, std::vector<vec2>{}, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::fill_polygon(g, std::vector<vec2>{{1, 1}}, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::fill_polygon(g, std::vector<vec2>{{1, 1}, {5, 5}}, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::fill_polygon(g, std::vector<vec2>{{1, 1}, {nan, 5}, {5, 1}}, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::fill_polygon(g, std::vector<vec2>{{1, 1}, {5, inf}, {5, 1}}, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::fill_polygon(g, std::vector<vec2>{{1, 1}, {5, 2e9}, {5, 1}}, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::for_each_polygon_span(g, std::vector<vec2>{{1, 1}, {nan, nan}, {5, 1}}, [](int, int, int) {}),
                 hype::invalid_argument);
    // Wrong image size, NaN value, bad grid.
    std::vector<float> small(g.cells() - 1, 0.0f);
    const std::vector<vec2> tri{{0, 0}, {4, 0}, {0, 4}};
    EXPECT_THROW(hype::fill_polygon(g, tri, small, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::fill_polygon(g, tri, img, std::numeric_limits<float>::quiet_NaN()), hype::invalid_argument);
    grid_spec bad = g;
    bad.resolution = 0.0;
    EXPECT_THROW(hype::for_each_polygon_span(bad, tri, [](int, int, int) {}), hype::invalid_argument);
    // Zero-area polygons (collinear, repeated points) cover nothing.
    EXPECT_EQ(hype::fill_polygon(g, std::vector<vec2>{{1, 1}, {5, 5}, {3, 3}}, img, 1.0f), 0u);
    EXPECT_EQ(hype::fill_polygon(g, std::vector<vec2>{{1, 1}, {1, 1}, {1, 1}}, img, 1.0f), 0u);
    EXPECT_EQ(hype::fill_polygon(g, std::vector<vec2>{{1, 2.5}, {8, 2.5}, {4, 2.5}}, img, 1.0f), 0u);
    for (float v : img) EXPECT_EQ(v, 0.0f);
}

TEST(Polygon, WriteModes) {
    const grid_spec g = unit_grid();
    std::vector<float> img(g.cells(), 0.0f);
    const std::vector<vec2> a{{0, 0}, {6, 0}, {6, 6}, {0, 6}};  // cols/rows 0..5
    const std::vector<vec2> b{{4, 4}, {10, 4}, {10, 10}, {4, 10}};  // cols/rows 4..9
    hype::fill_polygon(g, a, img, 2.0f, raster_op::assign);
    hype::fill_polygon(g, b, img, 1.0f, raster_op::max);
    EXPECT_EQ(img[g.index(5, 5)], 2.0f);  // overlap keeps the larger
    EXPECT_EQ(img[g.index(8, 8)], 1.0f);
    hype::fill_polygon(g, b, img, 3.0f, raster_op::add);
    EXPECT_EQ(img[g.index(5, 5)], 5.0f);
    EXPECT_EQ(img[g.index(8, 8)], 4.0f);
    EXPECT_EQ(img[g.index(1, 1)], 2.0f);
    hype::fill_polygon(g, a, img, 0.5f, raster_op::assign);
    EXPECT_EQ(img[g.index(5, 5)], 0.5f);
    EXPECT_EQ(img[g.index(8, 8)], 4.0f);
    EXPECT_EQ(img[g.index(9, 0)], 0.0f);
}

TEST(Polygon, RandomStarPolygonsMatchBruteForceAndArea) {
    const grid_spec g = odd_grid();
    std::mt19937 rng(12345);
    std::uniform_real_distribution<double> cx(g.x_min - 5.0, g.x_max() + 5.0), cy(g.y_min - 5.0, g.y_max() + 5.0);
    std::uniform_int_distribution<int> nv(3, 40);
    for (int trial = 0; trial < 60; ++trial) {
        const auto poly = random_star(rng, {cx(rng), cy(rng)}, 1.0, 18.0, nv(rng));
        expect_matches_brute_force(g, poly);
    }
    // Area: polygons inside the grid, filled cells x cell area within perimeter x resolution.
    for (int trial = 0; trial < 60; ++trial) {
        const vec2 c{g.x_min + 0.5 * (g.x_max() - g.x_min), g.y_min + 0.5 * (g.y_max() - g.y_min)};
        const auto poly = random_star(rng, c, 2.0, 16.0, nv(rng));
        std::vector<float> img(g.cells(), 0.0f);
        const std::size_t n = hype::fill_polygon(g, poly, img, 1.0f, raster_op::add);
        const double area = std::abs(hype::signed_area(poly));
        EXPECT_LE(std::abs(static_cast<double>(n) * g.cell_area() - area), perimeter(poly) * g.resolution)
            << "trial " << trial;
        EXPECT_EQ(*std::max_element(img.begin(), img.end()), 1.0f);  // spans are disjoint
    }
}

TEST(Polygon, RandomSelfIntersectingPolygonsFollowEvenOdd) {
    const grid_spec g = odd_grid();
    std::mt19937 rng(777);
    std::uniform_real_distribution<double> x(g.x_min - 8.0, g.x_max() + 8.0), y(g.y_min - 8.0, g.y_max() + 8.0);
    std::uniform_int_distribution<int> nv(3, 25);
    for (int trial = 0; trial < 40; ++trial) {
        std::vector<vec2> poly(static_cast<std::size_t>(nv(rng)));
        for (vec2& p : poly) p = {x(rng), y(rng)};
        expect_matches_brute_force(g, poly);
    }
}

TEST(Polygon, VerticesOnCellCentersMatchBruteForce) {
    // Vertices snapped to the center lattice: many centers lie on edges and vertices, the rest must agree.
    const grid_spec g = odd_grid();
    std::mt19937 rng(99);
    std::uniform_int_distribution<int> rr(-5, g.rows + 5), cc(-5, g.cols + 5);
    for (int trial = 0; trial < 40; ++trial) {
        std::vector<vec2> poly;
        for (int i = 0; i < 7; ++i) poly.push_back({g.col_center(cc(rng)), g.row_center(rr(rng))});
        expect_matches_brute_force(g, poly);
    }
}

// ------------------------------------------------------------------------------------------------

TEST(Box, RotatedBoxHandComputed) {
    grid_spec g = unit_grid();
    g.x_min = -5.0;
    g.y_min = -5.0;
    // A square of side 2.5 sqrt(2) turned by 45 degrees: the diamond |x| + |y| <= 2.5.
    std::vector<float> img(g.cells(), 0.0f);
    const double side = 2.5 * std::sqrt(2.0);
    EXPECT_EQ(hype::fill_box(g, {0.0, 0.0, std::numbers::pi / 4}, side, side, img, 1.0f), 12u);
    const std::vector<std::string> want{
        "..........", "..........", "..........", "....##....", "...####...",
        "...####...", "....##....", "..........", "..........", "..........",
    };
    EXPECT_EQ(picture(g, cells_of(g, img)), want);
    // A 4 x 2 box along +y at (1, 0): x in [0, 2], y in [-2, 2] -> cols 5..6, rows 3..6.
    std::fill(img.begin(), img.end(), 0.0f);
    EXPECT_EQ(hype::fill_box(g, {1.0, 0.0, std::numbers::pi / 2}, 4.0, 2.0, img, 1.0f), 8u);
    cell_set want2;
    for (int r = 3; r <= 6; ++r)
        for (int c = 5; c <= 6; ++c) want2.insert({r, c});
    EXPECT_EQ(cells_of(g, img), want2);
}

TEST(Box, RandomBoxesMatchTheClosedBoxAndAreClipped) {
    const grid_spec g = odd_grid();
    std::mt19937 rng(4242);
    std::uniform_real_distribution<double> x(g.x_min - 4.0, g.x_max() + 4.0), y(g.y_min - 4.0, g.y_max() + 4.0),
        h(-4.0, 4.0), len(0.5, 12.0);
    for (int trial = 0; trial < 100; ++trial) {
        const pose2 p{x(rng), y(rng), h(rng)};
        const double l = len(rng), w = len(rng);
        cell_set got;
        hype::for_each_box_span(g, p, l, w, [&](int r, int c0, int c1) {
            ASSERT_TRUE(r >= 0 && r < g.rows && c0 >= 0 && c1 <= g.cols && c0 < c1);
            for (int c = c0; c < c1; ++c) EXPECT_TRUE(got.insert({r, c}).second);
        });
        const double cs = std::cos(p.heading), sn = std::sin(p.heading);
        for (int r = 0; r < g.rows; ++r)
            for (int c = 0; c < g.cols; ++c) {
                const double dx = g.col_center(c) - p.x, dy = g.row_center(r) - p.y;
                const double u = std::abs(dx * cs + dy * sn) - 0.5 * l, v = std::abs(-dx * sn + dy * cs) - 0.5 * w;
                if (std::abs(u) < 1e-9 || std::abs(v) < 1e-9) continue;
                ASSERT_EQ(got.count({r, c}) == 1, u < 0.0 && v < 0.0) << "trial " << trial;
            }
    }
}

TEST(Box, OffGridBoxesAndBadInput) {
    const grid_spec g = unit_grid();
    int calls = 0;
    hype::for_each_box_span(g, {1e12, 5.0, 0.0}, 4.0, 2.0, [&](int, int, int) { ++calls; });  // far: culled
    hype::for_each_box_span(g, {-3.0, 5.0, 0.3}, 4.0, 2.0, [&](int, int, int) { ++calls; });
    EXPECT_EQ(calls, 0);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(hype::for_each_box_span(g, {nan, 1.0, 0.0}, 4.0, 2.0, [](int, int, int) {}), hype::invalid_argument);
    EXPECT_THROW(hype::for_each_box_span(g, {1.0, 1.0, nan}, 4.0, 2.0, [](int, int, int) {}), hype::invalid_argument);
    EXPECT_THROW(hype::for_each_box_span(g, {1.0, 1.0, 0.0}, -4.0, 2.0, [](int, int, int) {}), hype::invalid_argument);
    EXPECT_THROW(hype::for_each_box_span(g, {1.0, 1.0, 0.0}, 4.0, nan, [](int, int, int) {}), hype::invalid_argument);
}

// ------------------------------------------------------------------------------------------------

TEST(Polyline, HandComputedThickLine) {
    const grid_spec g = unit_grid();
    std::vector<float> img(g.cells(), 0.0f);
    // A horizontal line y = 5 from x = 2 to x = 7, width 2 (radius 1), round caps: centers within 1.
    // Rows 4 and 5 (y = 4.5, 5.5): x in [2 - sqrt(0.75), 7 + sqrt(0.75)] = [1.13, 7.87]: cols 1..7.
    const std::vector<vec2> line{{2, 5}, {7, 5}};
    EXPECT_EQ(hype::draw_polyline(g, line, 2.0, img, 1.0f), 14u);
    cell_set want;
    for (int r = 4; r <= 5; ++r)
        for (int c = 1; c <= 7; ++c) want.insert({r, c});
    EXPECT_EQ(cells_of(g, img), want);
}

TEST(Polyline, RoundJoinCoversTheCorner) {
    const grid_spec g = unit_grid();
    // An L-shaped polyline with a right-angle corner at (5, 5), radius 1.6. The centers (5.5, 5.5),
    // (6.5, 5.5) and (5.5, 6.5) lie beyond the ends of both segments, within 0.71 and 1.58 of the
    // vertex: only the round join covers them. (6.5, 6.5) is 2.12 from the vertex: out.
    const std::vector<vec2> l{{1, 5}, {5, 5}, {5, 1}};
    const cell_set s = [&] {
        cell_set out;
        hype::for_each_polyline_span(g, l, 3.2, [&](int r, int c0, int c1) {
            for (int c = c0; c < c1; ++c) out.insert({r, c});
        });
        return out;
    }();
    EXPECT_TRUE(s.count({5, 5}));
    EXPECT_FALSE(s.count({6, 6}));
    EXPECT_TRUE(s.count({5, 6}));
    EXPECT_TRUE(s.count({6, 5}));
}

TEST(Polyline, RandomPolylinesMatchDistanceTest) {
    const grid_spec g = odd_grid();
    std::mt19937 rng(2024);
    std::uniform_real_distribution<double> x(g.x_min - 3.0, g.x_max() + 3.0), y(g.y_min - 3.0, g.y_max() + 3.0),
        w(0.0, 4.0);
    std::uniform_int_distribution<int> np(1, 8);
    for (int trial = 0; trial < 80; ++trial) {
        std::vector<vec2> pts(static_cast<std::size_t>(np(rng)));
        for (vec2& p : pts) p = {x(rng), y(rng)};
        const double width = trial % 10 == 0 ? 0.3 : w(rng);
        cell_set merged;
        int last_row = -1, last_c1 = -1;
        hype::for_each_polyline_span(g, pts, width, [&](int r, int c0, int c1) {
            ASSERT_TRUE(r >= 0 && r < g.rows && c0 >= 0 && c1 <= g.cols && c0 < c1);
            ASSERT_TRUE(r > last_row || (r == last_row && c0 > last_c1)) << "spans sorted, disjoint, merged";
            last_row = r;
            last_c1 = c1;
            for (int c = c0; c < c1; ++c) merged.insert({r, c});
        });
        cell_set overlapping;
        hype::for_each_polyline_span_overlapping(g, pts, width, [&](int r, int c0, int c1) {
            for (int c = c0; c < c1; ++c) overlapping.insert({r, c});
        });
        EXPECT_EQ(merged, overlapping);
        for (int r = 0; r < g.rows; ++r)
            for (int c = 0; c < g.cols; ++c) {
                const vec2 p{g.col_center(c), g.row_center(r)};
                double d = pts.size() == 1 ? (p - pts[0]).norm() : std::numeric_limits<double>::infinity();
                for (std::size_t i = 0; i + 1 < pts.size(); ++i) d = std::min(d, segment_distance(p, pts[i], pts[i + 1]));
                if (std::abs(d - 0.5 * width) < 1e-9) continue;
                ASSERT_EQ(merged.count({r, c}) == 1, d < 0.5 * width) << "trial " << trial << " cell " << r << "," << c;
            }
        // add mode adds once per cell
        std::vector<float> img(g.cells(), 0.0f);
        const std::size_t n = hype::draw_polyline(g, pts, width, img, 1.0f, raster_op::add);
        EXPECT_EQ(n, merged.size());
        if (n > 0) {
            EXPECT_EQ(*std::max_element(img.begin(), img.end()), 1.0f);
        }
    }
}

TEST(Polyline, BadInput) {
    const grid_spec g = unit_grid();
    std::vector<float> img(g.cells(), 0.0f);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(hype::draw_polyline(g, std::vector<vec2>{}, 1.0, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::draw_polyline(g, std::vector<vec2>{{1, 1}, {nan, 2}}, 1.0, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::draw_polyline(g, std::vector<vec2>{{1, 1}, {2, 2}}, -1.0, img, 1.0f), hype::invalid_argument);
    EXPECT_THROW(hype::draw_polyline(g, std::vector<vec2>{{1, 1}, {2, 2}}, nan, img, 1.0f), hype::invalid_argument);
    // One point: a disk of radius 1 at (4.5, 4.5) covers the 5 centers within distance 1.
    EXPECT_EQ(hype::draw_polyline(g, std::vector<vec2>{{4.5, 4.5}}, 2.0 + 1e-9, img, 1.0f, raster_op::add), 5u);
}

// ------------------------------------------------------------------------------------------------

// A random curved lane: a smooth centerline with bounds at +-half_width along its normal.
void random_lane(std::mt19937& rng, const grid_spec& g, std::vector<vec2>& left, std::vector<vec2>& right) {
    std::uniform_real_distribution<double> x(g.x_min, g.x_max()), y(g.y_min, g.y_max()), h(-3.14, 3.14),
        curv(-0.25, 0.25), hw(0.5, 3.0), step(0.5, 5.0);
    std::uniform_int_distribution<int> n(2, 12);
    vec2 p{x(rng), y(rng)};
    double heading = h(rng);
    const double k = curv(rng), half = hw(rng);
    left.clear();
    right.clear();
    const int count = n(rng);
    for (int i = 0; i < count; ++i) {
        const vec2 nrm{-std::sin(heading), std::cos(heading)};
        left.push_back(p + half * nrm);
        right.push_back(p - half * nrm);
        const double s = step(rng);
        p += s * vec2{std::cos(heading), std::sin(heading)};
        heading += k * s;
    }
}

TEST(Lane, CellsEqualThePolygonsAndSegmentsTheQuads) {
    const grid_spec g = odd_grid();
    std::mt19937 rng(31337);
    std::vector<vec2> left, right;
    std::size_t cells = 0, unique = 0;
    for (int trial = 0; trial < 60; ++trial) {
        random_lane(rng, g, left, right);
        std::vector<vec2> poly(left);
        poly.insert(poly.end(), right.rbegin(), right.rend());
        const cell_set want = polygon_cells(g, poly);
        std::map<std::pair<int, int>, std::size_t> seg;
        hype::for_each_lane_span(g, left, right, [&](int r, int c0, int c1, std::size_t s) {
            ASSERT_LT(s, left.size() - 1);
            for (int c = c0; c < c1; ++c) EXPECT_TRUE(seg.emplace(std::make_pair(r, c), s).second);
        });
        cell_set got;
        for (const auto& [cell, s] : seg) got.insert(cell);
        ASSERT_EQ(got, want) << "trial " << trial;
        cells += got.size();
        // Where a center is strictly inside exactly one quad, that quad is reported.
        for (const auto& [cell, s] : seg) {
            const vec2 p{g.col_center(cell.second), g.row_center(cell.first)};
            int inside = 0;
            std::size_t which = 0;
            bool near = false;
            for (std::size_t i = 0; i + 1 < left.size(); ++i) {
                const std::vector<vec2> q{left[i], left[i + 1], right[i + 1], right[i]};
                if (edge_distance(q, p) < 1e-9) near = true;
                if (even_odd(q, p)) {
                    ++inside;
                    which = i;
                }
            }
            if (near || inside != 1) continue;
            ASSERT_EQ(s, which) << "trial " << trial;
            ++unique;
        }
    }
    EXPECT_GT(cells, 3000u);
    EXPECT_GT(unique, cells * 9 / 10);
}

TEST(Lane, StraightTwoQuadLaneHandComputed) {
    const grid_spec g = unit_grid();
    // Bounds y = 6 (left) and y = 2 (right), x from 0 to 10 with a rung at x = 5: rows 2..5; columns
    // 0..4 (centers 0.5 .. 4.5) in quad 0, columns 5..9 in quad 1.
    const std::vector<vec2> left{{0, 6}, {5, 6}, {10, 6}}, right{{0, 2}, {5, 2}, {10, 2}};
    std::vector<std::tuple<int, int, int, std::size_t>> spans;
    hype::for_each_lane_span(g, left, right, [&](int r, int c0, int c1, std::size_t s) { spans.emplace_back(r, c0, c1, s); });
    std::vector<std::tuple<int, int, int, std::size_t>> want;
    for (int r = 2; r <= 5; ++r) {
        want.emplace_back(r, 0, 5, 0);
        want.emplace_back(r, 5, 10, 1);
    }
    EXPECT_EQ(spans, want);
}

TEST(Scratch, CallbacksMayRasterizeAgain) {
    // The overloads without a scratch share one per thread; a callback that rasterizes again gets its own.
    const grid_spec g = unit_grid();
    std::vector<float> img(g.cells(), 0.0f);
    const std::vector<vec2> outer{{0, 0}, {10, 0}, {10, 3}, {0, 3}}, inner{{0, 5}, {2, 5}, {2, 7}};
    std::size_t inner_cells = 0, outer_cells = 0;
    hype::for_each_polygon_span(g, outer, [&](int, int c0, int c1) {
        outer_cells += static_cast<std::size_t>(c1 - c0);
        inner_cells += hype::fill_polygon(g, inner, img, 1.0f);
    });
    EXPECT_EQ(outer_cells, 30u);
    EXPECT_EQ(inner_cells, 3u * 3u);  // 3 cells, once per outer row
}

TEST(Lane, BadInput) {
    const grid_spec g = unit_grid();
    auto none = [](int, int, int, std::size_t) {};
    EXPECT_THROW(hype::for_each_lane_span(g, std::vector<vec2>{{1, 1}}, std::vector<vec2>{{1, 2}}, none),
                 hype::invalid_argument);
    EXPECT_THROW(hype::for_each_lane_span(g, std::vector<vec2>{{1, 1}, {5, 1}}, std::vector<vec2>{{1, 2}}, none),
                 hype::invalid_argument);
    EXPECT_THROW(hype::for_each_lane_span(g, std::vector<vec2>{{1, 1}, {5, 1}},
                                          std::vector<vec2>{{1, 2}, {std::numeric_limits<double>::quiet_NaN(), 2}}, none),
                 hype::invalid_argument);
}

}  // namespace
