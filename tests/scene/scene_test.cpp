// Tests of the scene model (hype/scene/*.hpp): lane map queries against a brute-force scan over all
// lanes (the check that the grid index is right), routes, ego choice, planning cases and frames, on
// small hand-made maps and on the bundled CommonRoad scenes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/geometry.hpp"
#include "hype/core/rng.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

#if __has_include(<pugixml.hpp>)
#include "hype/io/commonroad.hpp"
#define HYPE_SCENE_TEST_HAS_IO 1
#endif

namespace {

using hype::vec2;
using std::numbers::pi;
constexpr double inf = std::numeric_limits<double>::infinity();
constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

hype::lane make_lane(std::int64_t id, std::vector<vec2> left, std::vector<vec2> right) {
    hype::lane l;
    l.id = id;
    l.left = std::move(left);
    l.right = std::move(right);
    return l;
}

/// Lane 1: x 0..20, y 0..4 (+x); lane 2: x 20..40, y 0..4, successor of 1; lane 3: x 0..20, y 4..8, left
/// neighbour of 1; lane 4: x 20..0, y -4..0, driven in -x (the opposite neighbour on the right of 1).
hype::lane_map small_map() {
    hype::lane_map m;
    hype::lane l1 = make_lane(1, {{0, 4}, {10, 4}, {20, 4}}, {{0, 0}, {10, 0}, {20, 0}});
    l1.successors = {2};
    l1.left_neighbor = {3, true};
    l1.right_neighbor = {4, false};
    m.add(l1);
    hype::lane l2 = make_lane(2, {{20, 4}, {40, 4}}, {{20, 0}, {40, 0}});
    l2.predecessors = {1};
    m.add(l2);
    hype::lane l3 = make_lane(3, {{0, 8}, {20, 8}}, {{0, 4}, {20, 4}});
    l3.right_neighbor = {1, true};
    m.add(l3);
    hype::lane l4 = make_lane(4, {{20, -4}, {0, -4}}, {{20, 0}, {0, 0}});
    l4.right_neighbor = {1, false};
    m.add(l4);
    return m;
}

// ---------------------------------------------------------------------------------------------------
// Brute-force references: a linear scan over all lanes, in index order.

std::vector<std::size_t> bf_lanes_containing(const hype::lane_map& m, const vec2& p) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < m.size(); ++i)
        if (hype::contains(m[i].polygon, p)) out.push_back(i);
    return out;
}

double centerline_distance(const hype::lane& l, const vec2& p) { return hype::project_onto(l.center, l.center_s, p).distance; }

/// Smallest centerline distance within max_distance, and the lanes that attain it.
struct bf_nearest_result {
    double distance = inf;
    std::vector<std::size_t> lanes;
};
bf_nearest_result bf_nearest(const hype::lane_map& m, const vec2& p, double max_distance = inf) {
    bf_nearest_result r;
    for (std::size_t i = 0; i < m.size(); ++i) {
        const double d = centerline_distance(m[i], p);
        if (d > max_distance) continue;
        if (d < r.distance) {
            r.distance = d;
            r.lanes = {i};
        } else if (d == r.distance) {
            r.lanes.push_back(i);
        }
    }
    return r;
}

/// lane_of by its documented rule: among the lanes containing the position, the smallest heading error
/// (ties within 1e-9 by distance); otherwise the nearest heading-matching centerline within reach.
/// Returns the acceptable lanes (one, unless the fallback has equally near candidates), empty if none.
std::vector<std::size_t> bf_lane_of(const hype::lane_map& m, const hype::pose2& pose, double max_heading_error = pi / 2,
                                    double max_distance = 3.0) {
    const vec2 p{pose.x, pose.y};
    std::optional<std::size_t> best;
    double best_err = 0.0, best_dist = 0.0;
    for (std::size_t i : bf_lanes_containing(m, p)) {
        const auto pr = hype::project_onto(m[i].center, m[i].center_s, p);
        const double err = std::abs(hype::wrap_angle(pose.heading - m[i].at(pr.s).heading));
        if (err > max_heading_error) continue;
        if (!best || err < best_err - 1e-9 || (std::abs(err - best_err) <= 1e-9 && pr.distance < best_dist)) {
            best = i;
            best_err = err;
            best_dist = pr.distance;
        }
    }
    if (best) return {*best};
    double nearest = inf;
    std::vector<std::size_t> lanes;
    for (std::size_t i = 0; i < m.size(); ++i) {
        const auto pr = hype::project_onto(m[i].center, m[i].center_s, p);
        if (pr.distance > max_distance) continue;
        if (std::abs(hype::wrap_angle(pose.heading - m[i].at(pr.s).heading)) > max_heading_error) continue;
        if (pr.distance < nearest) {
            nearest = pr.distance;
            lanes = {i};
        } else if (pr.distance == nearest) {
            lanes.push_back(i);
        }
    }
    return lanes;
}

/// Compares every indexed query at p (and at pose {p, heading}) with the brute-force scan.
void expect_queries_match_scan(const hype::lane_map& m, const vec2& p, double heading) {
    const auto contained = bf_lanes_containing(m, p);
    EXPECT_EQ(m.lanes_containing(p), contained) << p.transpose();
    EXPECT_EQ(m.is_drivable(p), !contained.empty()) << p.transpose();

    const auto bf = bf_nearest(m, p);
    const auto nc = m.nearest_centerline(p);
    ASSERT_TRUE(nc) << p.transpose();
    EXPECT_EQ(nc->projection.distance, bf.distance) << p.transpose();
    EXPECT_THAT(bf.lanes, ::testing::Contains(nc->lane)) << p.transpose();

    const auto bf2 = bf_nearest(m, p, 2.0);
    const auto nc2 = m.nearest_centerline(p, 2.0);
    EXPECT_EQ(nc2.has_value(), !bf2.lanes.empty()) << p.transpose();
    if (nc2) {
        EXPECT_THAT(bf2.lanes, ::testing::Contains(nc2->lane)) << p.transpose();
    }

    const hype::pose2 pose{p.x(), p.y(), heading};
    const auto want = bf_lane_of(m, pose);
    const auto got = m.lane_of(pose);
    EXPECT_EQ(got.has_value(), !want.empty()) << p.transpose() << " heading " << heading;
    if (got) {
        EXPECT_THAT(want, ::testing::Contains(got->lane)) << p.transpose() << " heading " << heading;
    }

    // An unbounded fallback reach.
    const auto want_far = bf_lane_of(m, pose, pi / 2, inf);
    const auto got_far = m.lane_of(pose, pi / 2, inf);
    EXPECT_EQ(got_far.has_value(), !want_far.empty()) << p.transpose();
    if (got_far) {
        EXPECT_THAT(want_far, ::testing::Contains(got_far->lane)) << p.transpose();
    }
}

// ---------------------------------------------------------------------------------------------------
// Hand-made maps.

TEST(LaneMap, SmallMapKnownAnswers) {
    const hype::lane_map m = small_map();
    ASSERT_EQ(m.size(), 4u);
    EXPECT_EQ(m.lanes_containing({5, 2}), std::vector<std::size_t>{0});
    EXPECT_EQ(m.lanes_containing({5, 6}), std::vector<std::size_t>{2});
    EXPECT_EQ(m.lanes_containing({30, 2}), std::vector<std::size_t>{1});
    EXPECT_EQ(m.lanes_containing({5, -2}), std::vector<std::size_t>{3});
    EXPECT_TRUE(m.lanes_containing({30, 6}).empty());
    EXPECT_TRUE(m.is_drivable({39.9, 3.9}));
    EXPECT_FALSE(m.is_drivable({30, 6}));
    EXPECT_FALSE(m.is_drivable({50, 50}));

    // Lane 4 runs from x = 20 to x = 0 along y = -2: a point below it is on its left.
    const auto n = m.nearest_centerline({5, -10});
    ASSERT_TRUE(n);
    EXPECT_EQ(m[n->lane].id, 4);
    EXPECT_DOUBLE_EQ(n->projection.distance, 8.0);
    EXPECT_DOUBLE_EQ(n->projection.s, 15.0);
    EXPECT_DOUBLE_EQ(n->projection.lateral, 8.0);
    const auto n2 = m.nearest_centerline({30, 2.5});
    ASSERT_TRUE(n2);
    EXPECT_EQ(m[n2->lane].id, 2);
    EXPECT_DOUBLE_EQ(n2->projection.s, 10.0);
    EXPECT_DOUBLE_EQ(n2->projection.lateral, 0.5);
    EXPECT_FALSE(m.nearest_centerline({30, 2.5}, 0.1));

    const auto on1 = m.lane_of({5, 2, 0.1});
    ASSERT_TRUE(on1);
    EXPECT_EQ(m[on1->lane].id, 1);
    EXPECT_DOUBLE_EQ(on1->heading_error, 0.1);
    // Facing backwards on lane 1: no lane contains it with a matching heading, and lane 4's centerline
    // is 4 m away (more than the default 3 m).
    EXPECT_FALSE(m.lane_of({5, 2, pi}));
    EXPECT_EQ(m[m.lane_of({5, 2, pi}, pi / 2, 5.0)->lane].id, 4);
    // Inside lane 4 but heading +x: falls back to lane 1's centerline, 2.5 m away.
    const auto fb = m.lane_of({5, -0.5, 0.0});
    ASSERT_TRUE(fb);
    EXPECT_EQ(m[fb->lane].id, 1);
    EXPECT_DOUBLE_EQ(fb->projection.distance, 2.5);
    // Far away with an unbounded reach: the end of lane 2 is nearest.
    const auto far = m.lane_of({1000, 2, 0}, pi / 2, inf);
    ASSERT_TRUE(far);
    EXPECT_EQ(m[far->lane].id, 2);
    EXPECT_DOUBLE_EQ(far->projection.distance, 960.0);
}

TEST(LaneMap, NonFiniteAndFarPoints) {
    const hype::lane_map m = small_map();
    for (const vec2& p : {vec2(nan_v, 1.0), vec2(1.0, inf), vec2(-inf, -inf)}) {
        EXPECT_TRUE(m.lanes_containing(p).empty());
        EXPECT_FALSE(m.is_drivable(p));
        EXPECT_FALSE(m.nearest_centerline(p));
        EXPECT_FALSE(m.lane_of({p.x(), p.y(), 0.0}));
        EXPECT_FALSE(m.lane_of({p.x(), p.y(), 0.0}, pi, inf));
    }
    // Points far outside the map (up to beyond the index's clamped cell range) still find the nearest
    // centerline, and the same one as the scan.
    for (const vec2& p : {vec2(1e4, 3e4), vec2(-1e7, 5.0), vec2(2e9, -3e9), vec2(1e12, 1e12)}) {
        const auto n = m.nearest_centerline(p);
        ASSERT_TRUE(n) << p.transpose();
        const auto bf = bf_nearest(m, p);
        EXPECT_EQ(n->projection.distance, bf.distance);
        EXPECT_THAT(bf.lanes, ::testing::Contains(n->lane));
        EXPECT_FALSE(m.nearest_centerline(p, 100.0));
        EXPECT_FALSE(m.is_drivable(p));
        EXPECT_FALSE(m.lane_of({p.x(), p.y(), 0.0}));
    }
    const hype::lane_map empty;
    EXPECT_FALSE(empty.nearest_centerline({0, 0}));
    EXPECT_FALSE(empty.lane_of({0, 0, 0}));
    EXPECT_FALSE(empty.is_drivable({0, 0}));
}

TEST(LaneMap, SmallMapMatchesScanAtRandomPoints) {
    const hype::lane_map m = small_map();
    hype::rng g(7);
    for (int k = 0; k < 3000; ++k) {
        const vec2 p{g.uniform(-15.0, 55.0), g.uniform(-20.0, 25.0)};
        expect_queries_match_scan(m, p, g.uniform(-pi, pi));
    }
}

TEST(LaneMap, RejectsInvalidLanes) {
    hype::lane_map m;
    EXPECT_THROW(m.add(make_lane(1, {{0, 0}}, {{0, 1}})), hype::invalid_argument);
    EXPECT_THROW(m.add(make_lane(1, {{0, 0}, {1, 0}}, {{0, 1}, {1, 1}, {2, 1}})), hype::invalid_argument);
    EXPECT_THROW(m.add(make_lane(1, {{0, 0}, {nan_v, 0}}, {{0, 1}, {1, 1}})), hype::invalid_argument);
    m.add(make_lane(1, {{0, 1}, {1, 1}}, {{0, 0}, {1, 0}}));
    EXPECT_THROW(m.add(make_lane(1, {{0, 1}, {1, 1}}, {{0, 0}, {1, 0}})), hype::invalid_argument);
    EXPECT_THROW((void)m.by_id(2), hype::invalid_argument);
}

TEST(LaneMap, HeadingAtTheEndOfACenterlineWithARepeatedLastPoint) {
    // A lane heading north whose bounds end with a repeated point (as some CommonRoad files do): the
    // last centerline segment has zero length and must not turn the end heading to 0.
    hype::lane_map m;
    m.add(make_lane(1, {{-2, 0}, {-2, 10}, {-2, 20}, {-2, 20}}, {{2, 0}, {2, 10}, {2, 20}, {2, 20}}));
    const hype::lane& l = m[0];
    EXPECT_DOUBLE_EQ(l.length(), 20.0);
    EXPECT_DOUBLE_EQ(l.at(l.length()).heading, pi / 2);
    EXPECT_DOUBLE_EQ(l.at(10.0).heading, pi / 2);
    EXPECT_DOUBLE_EQ(l.at(0.0).heading, pi / 2);
    // Repeated first points likewise.
    hype::lane_map m2;
    m2.add(make_lane(2, {{0, 1}, {0, 1}, {5, 1}}, {{0, -1}, {0, -1}, {5, -1}}));
    EXPECT_DOUBLE_EQ(m2[0].at(0.0).heading, 0.0);
    EXPECT_DOUBLE_EQ(m2[0].at(5.0).heading, 0.0);
    hype::lane_map m3;
    m3.add(make_lane(3, {{1, 0}, {1, -5}, {1, -5}}, {{-1, 0}, {-1, -5}, {-1, -5}}));
    EXPECT_DOUBLE_EQ(m3[0].at(m3[0].length()).heading, -pi / 2);
}

// ---------------------------------------------------------------------------------------------------
// Routes on hand-made maps.

/// A -> B straight on, A -> C turning left; D follows B and loops back to A.
hype::lane_map fork_map() {
    hype::lane_map m;
    hype::lane a = make_lane(10, {{0, 4}, {10, 4}, {20, 4}}, {{0, 0}, {10, 0}, {20, 0}});
    a.successors = {12, 11};
    m.add(a);
    hype::lane b = make_lane(11, {{20, 4}, {40, 4}}, {{20, 0}, {40, 0}});
    b.predecessors = {10};
    b.successors = {13};
    m.add(b);
    hype::lane c = make_lane(12, {{20, 4}, {24, 12}}, {{20, 0}, {28, 10}});
    c.predecessors = {10};
    m.add(c);
    hype::lane d = make_lane(13, {{40, 4}, {0, 4.5}}, {{40, 0}, {0, 0.5}});
    d.predecessors = {11};
    d.successors = {10};
    m.add(d);
    return m;
}

TEST(Route, StraightRouteTakesTheStraightSuccessor) {
    const hype::lane_map m = fork_map();
    const hype::route r = hype::straight_route(m, 0, 30.0);
    EXPECT_EQ(r.lanes, (std::vector<std::size_t>{0, 1}));
    EXPECT_EQ(r.centerline, (std::vector<vec2>{{0, 2}, {10, 2}, {20, 2}, {40, 2}}));  // the junction point once
    EXPECT_EQ(r.s, (std::vector<double>{0, 10, 20, 40}));
    EXPECT_DOUBLE_EQ(r.length(), 40.0);
    const hype::pose2 at25 = r.at(25.0);
    EXPECT_DOUBLE_EQ(at25.x, 25.0);
    EXPECT_DOUBLE_EQ(at25.y, 2.0);
    EXPECT_DOUBLE_EQ(at25.heading, 0.0);
    EXPECT_EQ(hype::straight_route(m, 0, 10.0).lanes, std::vector<std::size_t>{0});
    // It never visits a lane twice: A, B, D and then the map is used up.
    EXPECT_EQ(hype::straight_route(m, 0, 1e6).lanes, (std::vector<std::size_t>{0, 1, 3}));
    EXPECT_THROW((void)hype::straight_route(m, 4, 10.0), hype::invalid_argument);
}

/// Two parallel lanes, x 0..100 with a vertex every 10 m: R (y 0..4) and L (y 4..8), L on R's left.
hype::lane_map two_lane_road() {
    std::vector<vec2> y0, y4, y8;
    for (int x = 0; x <= 100; x += 10) {
        y0.emplace_back(x, 0.0);
        y4.emplace_back(x, 4.0);
        y8.emplace_back(x, 8.0);
    }
    hype::lane_map m;
    hype::lane r = make_lane(1, y4, y0);
    r.left_neighbor = {2, true};
    m.add(r);
    hype::lane l = make_lane(2, y8, y4);
    l.right_neighbor = {1, true};
    m.add(l);
    return m;
}

TEST(Route, LaneChangeGoesAcrossNotBack) {
    const hype::lane_map m = two_lane_road();
    // Drive on the right lane to x = 40, change lanes over x 40..60, go on in the left lane.
    std::vector<hype::pose2> poses;
    for (int x = 0; x <= 100; ++x) {
        const double y = x <= 40 ? 2.0 : (x >= 60 ? 6.0 : 2.0 + 0.2 * (x - 40));
        const double h = (x > 40 && x <= 60) ? std::atan(0.2) : 0.0;
        poses.push_back({static_cast<double>(x), y, h});
    }
    const hype::route r = hype::route_through(m, poses, 50.0);
    EXPECT_EQ(r.lanes, (std::vector<std::size_t>{0, 1}));
    // The first pose on the left lane is x = 51 (y 4.2): the route leaves the right lane at (51, 2) and
    // joins the left one 4 m further, at (55, 6).
    EXPECT_NEAR(r.length(), 51.0 + std::sqrt(32.0) + 45.0, 1e-9);
    double prev_s = -1.0;
    for (const hype::pose2& p : poses) {
        const auto pr = r.project({p.x, p.y});
        EXPECT_LE(std::abs(pr.lateral), 2.0 + 1e-9) << p.x;
        EXPECT_GE(pr.s, prev_s) << p.x;
        prev_s = pr.s;
    }
    // Without change points the change happens where the new lane starts.
    const hype::route d = hype::route::along(m, {0, 1});
    EXPECT_EQ(d.centerline.front(), vec2(0, 2));
    EXPECT_EQ(d.centerline[1], vec2(4, 6));
    EXPECT_EQ(d.centerline.back(), vec2(100, 6));
    EXPECT_NEAR(d.length(), std::sqrt(32.0) + 96.0, 1e-9);
    EXPECT_THROW((void)hype::route::along(m, {0, 5}), hype::invalid_argument);
}

TEST(Route, RouteThroughSkipsPositionsOffTheMap) {
    const hype::lane_map m = two_lane_road();
    const std::vector<hype::pose2> poses{{-50, 2, 0}, {10, 2, 0}, {20, 2, 0}};
    const hype::route r = hype::route_through(m, poses, 10.0);
    EXPECT_EQ(r.lanes, std::vector<std::size_t>{0});
    const std::vector<hype::pose2> off{{-50, 2, 0}, {500, 2, 0}};
    EXPECT_TRUE(hype::route_through(m, off, 10.0).empty());
}

// ---------------------------------------------------------------------------------------------------
// Scenes, egos, planning cases and frames on hand-made scenes.

hype::agent straight_agent(std::int64_t id, int first, int last, double speed, double y = 2.0) {
    hype::agent a;
    a.id = id;
    a.cls = hype::agent_class::car;
    a.length = 4.5;
    a.width = 1.8;
    for (int k = first; k <= last; ++k) a.track.push_back({k, speed * 0.1 * k, y, 0.0, speed, 0.0, false});
    return a;
}

TEST(Scene, ChooseEgoOnAHandMadeScene) {
    hype::scene sc;
    sc.id = "hand";
    sc.agents = {straight_agent(5, 0, 20, 8.0), straight_agent(3, 0, 20, 10.0), straight_agent(4, 0, 20, 10.0, 6.0),
                 straight_agent(1, 2, 20, 30.0), straight_agent(2, 0, 15, 30.0)};
    EXPECT_EQ(sc.steps(), 21);
    EXPECT_EQ(hype::ego_candidates(sc), (std::vector<std::size_t>{0, 1, 2}));
    // Agents 3 and 4 travel equally far (20 m), farther than 5; the tie goes to the lower id, 3.
    EXPECT_EQ(hype::choose_ego(sc), 1u);
    EXPECT_EQ(sc.find_agent(4), &sc.agents[2]);
    EXPECT_EQ(sc.find_agent(42), nullptr);
    EXPECT_EQ(hype::agents_present_between(sc, 2, 15), (std::vector<std::size_t>{0, 1, 2, 3, 4}));
    EXPECT_EQ(hype::agents_present_between(sc, 0, 16), (std::vector<std::size_t>{0, 1, 2}));

    hype::scene none;
    none.id = "none";
    none.agents = {straight_agent(1, 0, 5, 1.0), straight_agent(2, 3, 9, 1.0)};
    EXPECT_THROW((void)hype::choose_ego(none), hype::invalid_argument);
    EXPECT_THROW((void)hype::choose_ego(hype::scene{}), hype::invalid_argument);
}

TEST(Scene, AgentStateIsFiniteChecksTheAccelerationOnlyWhenThereIsOne) {
    hype::agent_state s{3, 1.0, 2.0, 0.5, 4.0, nan_v, false};
    EXPECT_TRUE(s.is_finite());
    s.has_accel = true;
    EXPECT_FALSE(s.is_finite());
    s.accel = 1.0;
    EXPECT_TRUE(s.is_finite());
    for (double hype::agent_state::*f : {&hype::agent_state::x, &hype::agent_state::y, &hype::agent_state::heading,
                                         &hype::agent_state::speed}) {
        hype::agent_state b = s;
        b.*f = inf;
        EXPECT_FALSE(b.is_finite());
    }
}

// A planning case points at its scene, so a temporary scene is refused at compile time.
template <class S>
concept can_make_case = requires(S&& s) { hype::make_case(std::forward<S>(s), std::size_t{0}, 0); };
static_assert(can_make_case<const hype::scene&>);
static_assert(can_make_case<hype::scene&>);
static_assert(!can_make_case<hype::scene>);
static_assert(!can_make_case<const hype::scene>);

TEST(Scene, PlanningCaseWindows) {
    hype::scene sc;
    sc.agents = {straight_agent(1, 0, 40, 10.0), straight_agent(2, 5, 12, 5.0, 6.0)};
    const hype::planning_case c = hype::make_case(sc, 0, 10);
    ASSERT_EQ(c.history.size(), 11u);
    ASSERT_EQ(c.future.size(), 30u);
    EXPECT_EQ(c.history.front().step, 0);
    EXPECT_EQ(c.current().step, 10);
    EXPECT_EQ(c.future.front().step, 11);
    EXPECT_EQ(c.future.back().step, 40);
    EXPECT_EQ(c.others, std::vector<std::size_t>{1});
    EXPECT_EQ(&c.ego_agent(), &sc.agents[0]);
    EXPECT_EQ(c.ego_frame.origin(), c.current().pose());
    EXPECT_EQ(hype::make_case(sc, 0, 13, 3, 5).others, std::vector<std::size_t>{});
    try {
        (void)hype::make_case(sc, 0, 11);
        ADD_FAILURE() << "no exception";
    } catch (const hype::invalid_argument& e) {
        EXPECT_THAT(e.what(), ::testing::HasSubstr("agent 1 is not present over steps [1, 41]"));
    }
    EXPECT_THROW((void)hype::make_case(sc, 0, 9), hype::invalid_argument);
    EXPECT_THROW((void)hype::make_case(sc, 0, 10, -1, 5), hype::invalid_argument);
    EXPECT_THROW((void)hype::make_case(sc, 2, 10), hype::invalid_argument);
    EXPECT_NO_THROW((void)hype::make_case(sc, 0, 0, 0, 40));
    EXPECT_EQ(hype::planning_steps(sc, 0), std::vector<int>{10});
    EXPECT_EQ(hype::planning_steps(sc, 0, 5, 10, 10), (std::vector<int>{5, 15, 25}));
    EXPECT_THROW((void)hype::planning_steps(sc, 2), hype::invalid_argument);  // not std::out_of_range
    EXPECT_TRUE(hype::planning_steps(sc, 1).empty());
    EXPECT_THROW((void)hype::planning_steps(sc, 0, 10, 30, 0), hype::invalid_argument);
}

TEST(Frame, KnownAnswersAndRoundTrips) {
    const hype::frame2 f({1.0, 2.0, pi / 2});
    EXPECT_NEAR(f.to_local(vec2(1, 3)).x(), 1.0, 1e-12);
    EXPECT_NEAR(f.to_local(vec2(1, 3)).y(), 0.0, 1e-12);
    EXPECT_NEAR(f.to_local(vec2(0, 2)).x(), 0.0, 1e-12);
    EXPECT_NEAR(f.to_local(vec2(0, 2)).y(), 1.0, 1e-12);
    EXPECT_NEAR(f.rotate_to_local(vec2(0, 1)).x(), 1.0, 1e-12);
    EXPECT_NEAR(f.to_local(hype::pose2{1, 2, pi}).heading, pi / 2, 1e-12);
    EXPECT_NEAR(f.to_world(hype::pose2{0, 0, pi}).heading, -pi / 2, 1e-12);

    hype::rng g(11);
    for (int k = 0; k < 2000; ++k) {
        const hype::frame2 fr({g.uniform(-1e3, 1e3), g.uniform(-1e3, 1e3), g.uniform(-4.0, 4.0)});
        const vec2 p{g.uniform(-1e3, 1e3), g.uniform(-1e3, 1e3)};
        EXPECT_LT((fr.to_world(fr.to_local(p)) - p).norm(), 1e-9);
        EXPECT_LT((fr.to_local(fr.to_world(p)) - p).norm(), 1e-9);
        EXPECT_NEAR((fr.to_local(p)).norm(), (p - vec2(fr.origin().x, fr.origin().y)).norm(), 1e-9);
        const hype::pose2 q{p.x(), p.y(), g.uniform(-10.0, 10.0)};
        const hype::pose2 back = fr.to_world(fr.to_local(q));
        EXPECT_NEAR(back.x, q.x, 1e-9);
        EXPECT_NEAR(back.y, q.y, 1e-9);
        EXPECT_NEAR(hype::wrap_angle(back.heading - q.heading), 0.0, 1e-9);
        EXPECT_GT(back.heading, -pi);
        EXPECT_LE(back.heading, pi);
    }
}

// ---------------------------------------------------------------------------------------------------
// The bundled CommonRoad scenes.

// recent_motion_of: the one primitive behind the planner's, the simulator's and PDM-Closed's initial
// ego state. Three states 0.5 s apart at (0, 0), (3, 4), (6, 8): steps of 5 m.
std::vector<hype::agent_state> three_states() {
    return {{0, 0.0, 0.0, 0.0, 1.0, 0.0, false}, {1, 3.0, 4.0, 0.1, 2.0, 0.0, false}, {2, 6.0, 8.0, 0.3, 4.0, 0.0, false}};
}

TEST(RecentMotion, SpeedAccelerationHeadingChangeAndDistanceOverTheWindow) {
    std::vector<hype::agent_state> s = three_states();
    const hype::recent_motion all = hype::recent_motion_of(s, 0.5);  // window 10, clipped to the 2 steps there are
    EXPECT_DOUBLE_EQ(all.speed, 4.0);
    EXPECT_DOUBLE_EQ(all.accel, 4.0);  // (4 - 2) / 0.5
    EXPECT_DOUBLE_EQ(all.distance, 10.0);
    EXPECT_DOUBLE_EQ(all.heading_change, 0.3);
    const hype::recent_motion one = hype::recent_motion_of(s, 0.5, {1, false});
    EXPECT_DOUBLE_EQ(one.distance, 5.0);
    EXPECT_DOUBLE_EQ(one.heading_change, 0.3 - 0.1);
    const hype::recent_motion none = hype::recent_motion_of(s, 0.5, {0, false});
    EXPECT_EQ(none.distance, 0.0);
    EXPECT_EQ(none.heading_change, 0.0);
    // A full window required: 3 steps asked, 2 there, so no window; the speed and acceleration stay.
    const hype::recent_motion short_track = hype::recent_motion_of(s, 0.5, {3, true});
    EXPECT_EQ(short_track.distance, 0.0);
    EXPECT_EQ(short_track.heading_change, 0.0);
    EXPECT_DOUBLE_EQ(short_track.accel, 4.0);
    EXPECT_DOUBLE_EQ(hype::recent_motion_of(s, 0.5, {2, true}).distance, 10.0);
    // The heading change is wrapped.
    s[0].heading = 3.0;
    s[2].heading = -3.0;
    EXPECT_NEAR(hype::recent_motion_of(s, 0.5).heading_change, 2 * pi - 6.0, 1e-12);
    // A logged acceleration wins; a single state has acceleration 0; the speed is clipped at 0.
    s[2].has_accel = true;
    s[2].accel = -1.5;
    s[2].speed = -0.5;
    const hype::recent_motion logged = hype::recent_motion_of(s, 0.5);
    EXPECT_EQ(logged.accel, -1.5);
    EXPECT_EQ(logged.speed, 0.0);
    const hype::recent_motion single = hype::recent_motion_of(std::span<const hype::agent_state>(s.data() + 1, 1), 0.5);
    EXPECT_EQ(single.accel, 0.0);
    EXPECT_EQ(single.speed, 2.0);
    EXPECT_EQ(single.distance, 0.0);
    EXPECT_THROW((void)hype::recent_motion_of({}, 0.5), hype::invalid_argument);
}

// logged_future_trajectory, world_poses and progress_along on a hand-made case: the ego at (10, 5) facing
// +y, its logged future one and two meters ahead.
TEST(LoggedFuture, TheLoggedFutureInTheEgoFrame) {
    hype::scene sc;
    sc.dt = 0.1;
    hype::agent a;
    a.id = 7;
    a.track = {{0, 10.0, 5.0, pi / 2, -0.25, 0.0, false}, {1, 10.0, 6.0, pi / 2, 3.0, 0.0, false},
               {2, 10.0, 7.0, pi / 2, -1.0, 0.0, false}};
    sc.agents.push_back(a);
    const hype::planning_case c = hype::make_case(sc, 0, 0, 0, 2);
    const hype::trajectory t = hype::logged_future_trajectory(c);
    ASSERT_EQ(t.states.size(), 3u);
    EXPECT_EQ(t.dt, 0.1);
    EXPECT_TRUE(t.controls.empty());
    EXPECT_EQ(t.states[0], (hype::ego_state{0.0, 0.0, 0.0, 0.0, 0.0, 0.0}));  // speed -0.25 clipped
    EXPECT_NEAR(t.states[1].x, 1.0, 1e-12);
    EXPECT_NEAR(t.states[1].y, 0.0, 1e-12);
    EXPECT_NEAR(t.states[1].heading, 0.0, 1e-12);
    EXPECT_EQ(t.states[1].speed, 3.0);
    EXPECT_NEAR(t.states[2].x, 2.0, 1e-12);
    EXPECT_EQ(t.states[2].speed, 0.0);
    const hype::trajectory raw = hype::logged_future_trajectory(c, {1, 0.2, false});
    ASSERT_EQ(raw.states.size(), 2u);
    EXPECT_EQ(raw.dt, 0.2);
    EXPECT_EQ(raw.states[0].speed, -0.25);
    EXPECT_EQ(raw.states[1].speed, 3.0);
    // Into a trajectory that held something else.
    hype::trajectory into;
    into.t0 = 4.0;
    into.states.resize(9);
    into.controls.resize(8);
    hype::logged_future_trajectory(c, {}, into);
    EXPECT_EQ(into.t0, 0.0);
    EXPECT_TRUE(into.controls.empty());
    EXPECT_EQ(into.states, t.states);

    // Back to the world: the logged poses.
    const std::vector<hype::pose2> w = hype::world_poses(t, c.ego_frame);
    ASSERT_EQ(w.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
        EXPECT_NEAR(w[k].x, 10.0, 1e-12);
        EXPECT_NEAR(w[k].y, 5.0 + static_cast<double>(k), 1e-12);
        EXPECT_NEAR(w[k].heading, pi / 2, 1e-12);
    }
    EXPECT_EQ(hype::world_poses(std::span<const hype::ego_state>(t.states).subspan(1), c.ego_frame)[0], w[1]);
    EXPECT_TRUE(hype::world_poses(hype::trajectory{}, c.ego_frame).empty());
}

TEST(Polyline, ProgressAlongIsTheDifferenceOfTheProjectionsArcLengths) {
    const std::vector<vec2> pts{{0.0, 0.0}, {10.0, 0.0}, {10.0, 10.0}};
    const std::vector<double> s = hype::arc_lengths(pts);
    EXPECT_DOUBLE_EQ(hype::progress_along(pts, s, {2.0, 1.0}, {7.0, -3.0}), 5.0);
    EXPECT_DOUBLE_EQ(hype::progress_along(pts, s, {7.0, -3.0}, {2.0, 1.0}), -5.0);
    EXPECT_DOUBLE_EQ(hype::progress_along(pts, s, {2.0, 0.0}, {11.0, 4.0}), 12.0);  // round the corner: 8 + 4
    EXPECT_DOUBLE_EQ(hype::progress_along(pts, s, {-5.0, 0.0}, {20.0, 20.0}), 20.0);  // clamped to the ends
}

#ifdef HYPE_SCENE_TEST_HAS_IO

const std::filesystem::path data_dir = std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad";

std::vector<hype::scene> bundled_scenes() {
    std::vector<hype::scene> out;
    for (const auto& f : hype::io::list_commonroad_files(data_dir)) out.push_back(hype::io::read_commonroad(f));
    return out;
}

TEST(SceneData, IndexedQueriesMatchTheScanOnRealMaps) {
    hype::rng g(2024);
    for (const hype::scene& sc : bundled_scenes()) {
        SCOPED_TRACE(sc.id);
        const hype::lane_map& m = sc.map;
        const hype::aabb b = m.bounds();
        int drivable = 0;
        for (int k = 0; k < 3000; ++k) {
            const vec2 p{g.uniform(b.min.x() - 30.0, b.max.x() + 30.0), g.uniform(b.min.y() - 30.0, b.max.y() + 30.0)};
            // Headings: along the nearest lane (so lane_of mostly succeeds) or anything.
            double h = g.uniform(-pi, pi);
            if (k % 2 == 0) {
                const auto bf = bf_nearest(m, p);
                const hype::lane& l = m[bf.lanes.front()];
                h = l.at(hype::project_onto(l.center, l.center_s, p).s).heading + g.uniform(-0.3, 0.3);
            }
            drivable += !bf_lanes_containing(m, p).empty();
            expect_queries_match_scan(m, p, h);
        }
        EXPECT_GT(drivable, 100);  // the sample covers the road, not only the space around it
        // Near every centerline vertex (shared junction points give ties between lanes).
        for (const hype::lane& l : m.lanes())
            for (const vec2& c : l.center) {
                expect_queries_match_scan(m, c, l.at(0.0).heading);
                expect_queries_match_scan(m, c + vec2(g.uniform(-1.0, 1.0), g.uniform(-1.0, 1.0)), g.uniform(-pi, pi));
            }
        // Far outside the map.
        for (const vec2& p : {vec2(b.max.x() + 5e3, b.max.y() + 5e3), vec2(b.min.x() - 1e6, 0.0), vec2(0.0, -1e9)}) {
            EXPECT_TRUE(m.lanes_containing(p).empty());
            EXPECT_FALSE(m.is_drivable(p));
            EXPECT_FALSE(m.lane_of({p.x(), p.y(), 0.0}));
            const auto n = m.nearest_centerline(p);
            ASSERT_TRUE(n);
            const auto bf = bf_nearest(m, p);
            EXPECT_EQ(n->projection.distance, bf.distance);
            EXPECT_THAT(bf.lanes, ::testing::Contains(n->lane));
        }
    }
}

TEST(SceneData, RecordedAgentsDriveOnTheMap) {
    for (const hype::scene& sc : bundled_scenes()) {
        SCOPED_TRACE(sc.id);
        std::size_t states = 0, on_lane = 0;
        for (const hype::agent& a : sc.agents)
            for (const hype::agent_state& s : a.track) {
                ++states;
                on_lane += sc.map.lane_of(s.pose()).has_value();
            }
        EXPECT_GT(static_cast<double>(on_lane), 0.9 * static_cast<double>(states));
    }
}

TEST(SceneData, ChooseEgoIsTheFarthestTravellerPresentThroughout) {
    // The expected egos were found by summing the step lengths of the obstacles' tracks in the XML.
    const std::vector<std::pair<std::string, std::int64_t>> expected = {
        {"USA_Lanker-1_1_T-1", 1214}, {"USA_Peach-4_8_T-1", 569}, {"USA_US101-3_3_T-1", 402}, {"USA_US101-4_1_T-1", 475}};
    const auto scenes = bundled_scenes();
    ASSERT_EQ(scenes.size(), expected.size());
    for (std::size_t k = 0; k < scenes.size(); ++k) {
        const hype::scene& sc = scenes[k];
        SCOPED_TRACE(sc.id);
        EXPECT_EQ(sc.id, expected[k].first);
        const std::size_t e = hype::choose_ego(sc);
        const hype::agent& a = sc.agents[e];
        EXPECT_EQ(a.id, expected[k].second);
        EXPECT_EQ(a.first_step(), 0);
        EXPECT_EQ(a.last_step(), sc.steps() - 1);
        for (int s = 0; s < sc.steps(); ++s) EXPECT_NE(a.state_at(s), nullptr);
    }
}

TEST(SceneData, RouteThroughTheEgosLoggedFuture) {
    for (const hype::scene& sc : bundled_scenes()) {
        SCOPED_TRACE(sc.id);
        const std::size_t e = hype::choose_ego(sc);
        const hype::planning_case c = hype::make_case(sc, e, 10, 10, std::min(30, sc.steps() - 11));
        std::vector<hype::pose2> poses{c.current().pose()};
        for (const hype::agent_state& s : c.future) poses.push_back(s.pose());
        const hype::route r = hype::route_through(sc.map, poses, 100.0);
        ASSERT_FALSE(r.empty());
        double prev_s = -1.0, travelled = 0.0;
        const double s0 = r.project(vec2(poses.front().x, poses.front().y)).s;
        for (std::size_t k = 0; k < poses.size(); ++k) {
            const vec2 p{poses[k].x, poses[k].y};
            const auto pr = r.project(p);
            EXPECT_LT(std::abs(pr.lateral), 2.0) << "step " << c.step + static_cast<int>(k);
            EXPECT_GE(pr.s, prev_s - 0.1) << "step " << c.step + static_cast<int>(k);  // progress, never back
            prev_s = pr.s;
            if (k > 0) travelled += (p - vec2(poses[k - 1].x, poses[k - 1].y)).norm();
        }
        // Progress along the route matches the distance driven, and the route reaches the last position.
        EXPECT_NEAR(prev_s - s0, travelled, 0.1 * travelled + 1.0);
        EXPECT_LT(prev_s, r.length());
    }
}

TEST(SceneData, RoutesOfEveryCandidateEgoProgressWithTheTrack) {
    // Over whole tracks, including the lane changes of some drivers: the route never runs backwards
    // under the logged positions and its progress matches the distance driven. (The widest lateral
    // offset, about 3.4 m, is a driver in USA_Peach-4_8 cutting the corner of a left turn off the lanes.)
    int lane_changes = 0;
    for (const hype::scene& sc : bundled_scenes()) {
        SCOPED_TRACE(sc.id);
        for (std::size_t e : hype::ego_candidates(sc)) {
            const hype::agent& a = sc.agents[e];
            std::vector<hype::pose2> poses;
            for (const hype::agent_state& s : a.track) poses.push_back(s.pose());
            const hype::route r = hype::route_through(sc.map, poses, 50.0);
            ASSERT_FALSE(r.empty()) << "agent " << a.id;
            for (std::size_t k = 1; k < r.lanes.size(); ++k) {
                const auto& succ = sc.map[r.lanes[k - 1]].successors;
                lane_changes += std::find(succ.begin(), succ.end(), sc.map[r.lanes[k]].id) == succ.end();
            }
            const double s0 = r.project(a.track.front().position()).s;
            double prev_s = s0, travelled = 0.0;
            for (std::size_t k = 1; k < a.track.size(); ++k) {
                const auto pr = r.project(a.track[k].position());
                EXPECT_LT(std::abs(pr.lateral), 4.0) << "agent " << a.id << " step " << a.track[k].step;
                EXPECT_GT(pr.s, prev_s - 0.5) << "agent " << a.id << " step " << a.track[k].step;
                prev_s = pr.s;
                travelled += (a.track[k].position() - a.track[k - 1].position()).norm();
            }
            EXPECT_NEAR(prev_s - s0, travelled, 0.1 * travelled + 1.0) << "agent " << a.id;
        }
    }
    EXPECT_GE(lane_changes, 2);  // the check covers lane changes (one in Lankershim, one on US-101)
}

TEST(SceneData, PlanningCasesOnRealScenes) {
    const auto scenes = bundled_scenes();
    const hype::scene& lanker = scenes[0];
    const std::size_t e = hype::choose_ego(lanker);
    const hype::planning_case c = hype::make_case(lanker, e, 10);
    EXPECT_EQ(c.history.size(), 11u);
    EXPECT_EQ(c.future.size(), 30u);
    EXPECT_EQ(c.future.back().step, 40);
    std::size_t present = 0;
    for (std::size_t i = 0; i < lanker.agents.size(); ++i) present += i != e && lanker.agents[i].present_at(10);
    EXPECT_EQ(c.others.size(), present);
    EXPECT_THROW((void)hype::make_case(lanker, e, 11), hype::invalid_argument);  // the scene ends at step 40
    EXPECT_EQ(hype::planning_steps(lanker, e), std::vector<int>{10});
    const hype::scene& us101 = scenes[3];
    EXPECT_EQ(hype::planning_steps(us101, hype::choose_ego(us101)), (std::vector<int>{10, 20, 30, 40, 50, 60, 70}));

    // In the ego frame the ego stands at the origin facing +x and its logged future lies ahead.
    EXPECT_LT(c.ego_frame.to_local(c.current().position()).norm(), 1e-9);
    EXPECT_GT(c.current().speed, 1.0);
    EXPECT_GT(c.ego_frame.to_local(c.future.front().position()).x(), 0.0);
    EXPECT_GT(c.ego_frame.to_local(c.future.back().position()).x(), 0.0);
    for (const hype::agent_state& s : c.future) {
        const hype::pose2 local = c.ego_frame.to_local(s.pose());
        const hype::pose2 world = c.ego_frame.to_world(local);
        EXPECT_NEAR(world.x, s.x, 1e-9);
        EXPECT_NEAR(world.y, s.y, 1e-9);
        EXPECT_NEAR(hype::wrap_angle(world.heading - s.heading), 0.0, 1e-9);
    }
}

#endif  // HYPE_SCENE_TEST_HAS_IO

}  // namespace

// speed_position_factor: 1 where the positions move as the stated speeds say, the ratio where they do
// not; nothing from slow or too few states, and a gap in a track is no step.
TEST(SpeedPositionFactor, TheMedianRatioOfTheMovedDistanceToTheStatedSpeed) {
    auto mover = [](std::int64_t id, double moved_per_step, double stated, int first, int last) {
        hype::agent a;
        a.id = id;
        for (int k = first; k <= last; ++k) {
            hype::agent_state s;
            s.step = k;
            s.x = moved_per_step * k;
            s.y = 3.0 * static_cast<double>(id);
            s.speed = stated;
            a.track.push_back(s);
        }
        return a;
    };
    hype::scene sc;
    sc.dt = 0.1;
    sc.agents.push_back(mover(1, 1.0, 10.0, 0, 30));  // 10 m/s, stated 10
    EXPECT_NEAR(*hype::speed_position_factor(sc), 1.0, 1e-12);
    sc.agents.push_back(mover(2, 2.0, 10.0, 0, 40));  // 20 m/s, stated 10: the majority of the steps
    EXPECT_NEAR(*hype::speed_position_factor(sc), 2.0, 1e-12);
    hype::scene slow;
    slow.dt = 0.1;
    slow.agents.push_back(mover(1, 0.1, 1.0, 0, 100));  // 1 m/s: below min_speed
    EXPECT_FALSE(hype::speed_position_factor(slow));
    hype::scene few;
    few.dt = 0.1;
    few.agents.push_back(mover(1, 1.0, 10.0, 0, 10));  // 10 steps < 20
    EXPECT_FALSE(hype::speed_position_factor(few));
    EXPECT_NEAR(*hype::speed_position_factor(few, 2.0, 10), 1.0, 1e-12);
    hype::scene gap;
    gap.dt = 0.1;
    hype::agent g = mover(1, 1.0, 10.0, 0, 40);
    for (auto& s : g.track) s.step *= 2;  // every other step missing: no two states are one step apart
    gap.agents.push_back(g);
    EXPECT_FALSE(hype::speed_position_factor(gap));
}
