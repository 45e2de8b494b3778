#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include <hype/core/grid.hpp>
#include <hype/core/types.hpp>

TEST(Types, WrapAngle) {
    using std::numbers::pi;
    EXPECT_DOUBLE_EQ(hype::wrap_angle(0.5), 0.5);
    EXPECT_NEAR(hype::wrap_angle(3 * pi), pi, 1e-12);
    EXPECT_NEAR(hype::wrap_angle(-pi), pi, 1e-12);
    EXPECT_NEAR(hype::wrap_angle(2 * pi + 0.25), 0.25, 1e-12);
    EXPECT_NEAR(hype::wrap_angle(-2 * pi - 0.25), -0.25, 1e-12);
    for (double a = -20.0; a < 20.0; a += 0.37) {
        const double w = hype::wrap_angle(a);
        EXPECT_GT(w, -pi);
        EXPECT_LE(w, pi);
        EXPECT_NEAR(std::remainder(w - a, 2 * pi), 0.0, 1e-9);
    }
}

TEST(Types, ValidateRejectsNanAndNegativeSpeed) {
    hype::ego_state s{1, 2, 0.1, 5, 0, 0};
    EXPECT_NO_THROW(hype::validate(s));
    s.heading = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(hype::validate(s), hype::invalid_argument);
    s.heading = 0.0;
    s.x = std::numeric_limits<double>::infinity();
    EXPECT_THROW(hype::validate(s), hype::invalid_argument);
    s.x = 0.0;
    s.speed = -1.0;
    EXPECT_THROW(hype::validate(s), hype::invalid_argument);
}

TEST(Types, ControlArithmetic) {
    const hype::control a{1.0, 0.1}, b{0.5, -0.2};
    EXPECT_EQ(a + b, (hype::control{1.5, 0.1 + -0.2}));
    EXPECT_EQ(a - b, (hype::control{0.5, 0.1 - -0.2}));
}

TEST(Grid, DefaultIsThePapersEgoCentricGrid) {
    hype::grid_spec g;
    EXPECT_EQ(g.rows, 400);
    EXPECT_EQ(g.cols, 400);
    EXPECT_DOUBLE_EQ(g.resolution, 0.25);
    EXPECT_DOUBLE_EQ(g.x_max(), 50.0);
    EXPECT_EQ(g.col_of(0.0), 200);
    EXPECT_EQ(g.row_of(-0.01), 199);
    EXPECT_DOUBLE_EQ(g.col_center(200), 0.125);
    EXPECT_TRUE(g.contains_point(-50.0, 49.99));
    EXPECT_FALSE(g.contains_point(50.0, 0.0));
    EXPECT_NO_THROW(g.validate());
    g.resolution = 0.0;
    EXPECT_THROW(g.validate(), hype::invalid_argument);
    g.resolution = 0.25;
    g.rows = 0;
    EXPECT_THROW(g.validate(), hype::invalid_argument);
}

#include <hype/core/math.hpp>

TEST(Math, SinCosMatchesTheCLibrary) {
    // Tolerance: 4e-16 absolute for |x| <= 20 (a few ulps of values of magnitude <= 1).
    for (double x = -20.0; x <= 20.0; x += 0.000731) {
        double s, c;
        hype::sin_cos(x, s, c);
        ASSERT_NEAR(s, std::sin(x), 4e-16) << x;
        ASSERT_NEAR(c, std::cos(x), 4e-16) << x;
    }
    for (double x : {0.0, -0.0, 1e-300, std::numbers::pi / 4, std::numbers::pi / 2, std::numbers::pi, 9999.5, 1e5, -3e7}) {
        double s, c;
        hype::sin_cos(x, s, c);
        EXPECT_NEAR(s, std::sin(x), 1e-12) << x;
        EXPECT_NEAR(c, std::cos(x), 1e-12) << x;
    }
    double s, c;
    hype::sin_cos(std::numeric_limits<double>::quiet_NaN(), s, c);
    EXPECT_TRUE(std::isnan(s) && std::isnan(c));
}

TEST(Types, PoseIsFiniteChecksEveryField) {
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    EXPECT_TRUE((hype::pose2{1.0, -2.0, 3.0}.is_finite()));
    EXPECT_FALSE((hype::pose2{nan, 0.0, 0.0}.is_finite()));
    EXPECT_FALSE((hype::pose2{0.0, inf, 0.0}.is_finite()));
    EXPECT_FALSE((hype::pose2{0.0, 0.0, -inf}.is_finite()));
}
