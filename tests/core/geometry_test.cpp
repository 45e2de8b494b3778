// Box and polygon geometry of core/geometry.hpp, and the Savitzky-Golay filter of core/savgol.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

#include <hype/core/geometry.hpp>
#include <hype/core/rng.hpp>
#include <hype/core/savgol.hpp>

namespace {

// The two box intersection tests (from poses, and of precomputed oriented boxes) agree on random pairs,
// touching ones included, and the distance is 0 exactly when they intersect.
TEST(Geometry, OrientedBoxesAgreeWithThePoseTestAndTheirDistance) {
    hype::rng r(7);
    int hits = 0;
    for (int i = 0; i < 4000; ++i) {
        const hype::pose2 a{r.uniform(-3.0, 3.0), r.uniform(-3.0, 3.0), r.uniform(-3.2, 3.2)};
        const hype::pose2 b{r.uniform(-3.0, 3.0), r.uniform(-3.0, 3.0), r.uniform(-3.2, 3.2)};
        const double la = r.uniform(0.5, 5.0), wa = r.uniform(0.3, 2.5), lb = r.uniform(0.5, 5.0), wb = r.uniform(0.3, 2.5);
        const bool by_pose = hype::boxes_intersect(a, la, wa, b, lb, wb);
        const auto ba = hype::oriented_box::of(a, la, wa), bb = hype::oriented_box::of(b, lb, wb);
        EXPECT_EQ(hype::boxes_intersect(ba, bb), by_pose) << i;
        EXPECT_EQ(hype::box_distance(ba, bb) == 0.0, by_pose) << i;
        hits += by_pose ? 1 : 0;
    }
    EXPECT_GT(hits, 400);
    EXPECT_LT(hits, 3600);
}

TEST(Geometry, DistancesToSegmentsPolygonsAndBoundsHaveKnownAnswers) {
    using hype::vec2;
    EXPECT_DOUBLE_EQ(hype::point_segment_distance_squared({0.0, 2.0}, {-1.0, 0.0}, {1.0, 0.0}), 4.0);   // above the middle
    EXPECT_DOUBLE_EQ(hype::point_segment_distance_squared({4.0, 4.0}, {-1.0, 0.0}, {1.0, 0.0}), 25.0);  // past the end
    EXPECT_DOUBLE_EQ(hype::point_segment_distance_squared({0.0, 3.0}, {1.0, -1.0}, {1.0, -1.0}), 17.0); // a point segment
    const std::vector<vec2> square{{0.0, 0.0}, {2.0, 0.0}, {2.0, 2.0}, {0.0, 2.0}};
    EXPECT_EQ(hype::polygon_distance(square, {1.0, 1.0}), 0.0);
    EXPECT_DOUBLE_EQ(hype::polygon_distance(square, {5.0, 1.0}), 3.0);
    EXPECT_DOUBLE_EQ(hype::polygon_distance(square, {5.0, 6.0}), 5.0);  // to the corner (2, 2)
    hype::aabb b;
    b.extend({0.0, 0.0});
    b.extend({2.0, 1.0});
    EXPECT_EQ(hype::aabb_distance(b, {1.0, 0.5}), 0.0);
    EXPECT_DOUBLE_EQ(hype::aabb_distance(b, {5.0, 5.0}), 5.0);
    EXPECT_DOUBLE_EQ(hype::aabb_distance(b, {-1.0, 0.5}), 1.0);
    hype::aabb far;
    far.extend({3.0, 3.0});
    EXPECT_FALSE(hype::aabbs_overlap(b, far));
    far.extend({2.0, 1.0});  // touching at a corner
    EXPECT_TRUE(hype::aabbs_overlap(b, far));
}

// The allocation-free kernel gives savgol_filter's outputs bit for bit (odd and even windows, derivatives),
// and a polynomial of the fit's degree comes back unchanged.
TEST(Savgol, KernelEqualsTheFilterAndKeepsPolynomials) {
    hype::rng r(3);
    std::vector<double> x(41);
    for (double& v : x) v = r.uniform(-2.0, 2.0);
    for (int window : {1, 2, 5, 8, 15, 41})
        for (int poly : {0, 1, 2, 3})
            for (int deriv : {0, 1, 2}) {
                if (poly >= window) continue;
                const std::vector<double> want = hype::savgol_filter(x, window, poly, deriv, 0.1);
                std::vector<double> got(x.size());
                hype::savgol_kernel(x.size(), window, poly, deriv, 0.1).apply(x, got);
                for (std::size_t i = 0; i < x.size(); ++i) ASSERT_EQ(got[i], want[i]) << window << " " << poly << " " << deriv << " " << i;
            }
    std::vector<double> q(20);
    for (std::size_t i = 0; i < q.size(); ++i) q[i] = 0.5 * static_cast<double>(i * i) - 3.0 * static_cast<double>(i) + 1.0;
    const std::vector<double> same = hype::savgol_filter(q, 7, 2);
    const std::vector<double> slope = hype::savgol_filter(q, 7, 2, 1, 1.0);
    for (std::size_t i = 0; i < q.size(); ++i) {
        EXPECT_NEAR(same[i], q[i], 1e-9) << i;
        EXPECT_NEAR(slope[i], static_cast<double>(i) - 3.0, 1e-9) << i;
    }
    // A kernel's window shrinks to the samples; the filter refuses a window longer than them.
    std::vector<double> y(3);
    hype::savgol_kernel(3, 8, 1, 0, 1.0).apply(std::vector<double>{1.0, 2.0, 3.0}, y);
    EXPECT_NEAR(y[0], 1.0, 1e-12);
    EXPECT_NEAR(y[2], 3.0, 1e-12);
    EXPECT_THROW((void)hype::savgol_filter(std::vector<double>{1.0, 2.0, 3.0}, 8, 1), hype::invalid_argument);
    EXPECT_THROW(hype::savgol_kernel(0, 5, 2, 0, 1.0), hype::invalid_argument);
}

}  // namespace
