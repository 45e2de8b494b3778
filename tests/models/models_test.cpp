// The non-learned plug-ins on hand-made scenes with known answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include <hype/models/constant_velocity.hpp>
#include <hype/models/idm.hpp>
#include <hype/models/lane_following.hpp>
#include <hype/models/oracle_occupancy.hpp>
#include <hype/cost/footprint.hpp>

namespace {

// The model concepts: the shipped plug-ins satisfy them, incomplete types do not; the OccupancyModel of
// docs/concepts.md compiles and fills a volume (ConstantVelocity tests below use the same context).
struct doc_disk_occupancy {
    void predict(const hype::occupancy_context& ctx, const hype::proposal&, const hype::raster_tensor*,
                 hype::occupancy_volume& out) {
        const hype::planning_case& c = *ctx.scene_case;
        for (std::size_t i : c.others)
            if (const auto* s = c.source->agents[i].state_at(c.step))
                for (std::size_t t = 1; t <= ctx.steps; ++t) {
                    const hype::pose2 p = c.ego_frame.to_local(s->pose());
                    out.add_disk(t, p.x, p.y, 2.0, 1.0f);
                }
    }
};
struct propose_returns_one {
    hype::proposal propose(const hype::planning_case&, const hype::route&, std::size_t) { return {}; }
};
struct predict_without_output {
    void predict(const hype::occupancy_context&, const hype::proposal&, const hype::raster_tensor*) {}
};
struct encode_only {
    void encode(const hype::occupancy_context&) {}
};
static_assert(hype::ProposalModel<hype::lane_following_proposals>);
static_assert(!hype::ProposalModel<propose_returns_one>);
static_assert(!hype::ProposalModel<doc_disk_occupancy>);
static_assert(hype::OccupancyModel<doc_disk_occupancy> && !hype::SplitOccupancyModel<doc_disk_occupancy>);
static_assert(hype::SplitOccupancyModel<hype::constant_velocity_occupancy>);
static_assert(hype::SplitOccupancyModel<hype::oracle_occupancy>);
static_assert(!hype::OccupancyModel<predict_without_output>);
static_assert(!hype::OccupancyModel<encode_only>);

using hype::agent;
using hype::agent_state;
using hype::vec2;

// Two parallel lanes along +x from x = -100 to 300 (3.5 m wide: lane 1 centered on y = 0, lane 2 on
// y = 3.5, same direction), speed limit 15 m/s (none: `limit` empty).
hype::scene two_lane_road(std::optional<double> limit = 15.0) {
    hype::scene sc;
    sc.id = "two-lane";
    for (int k = 0; k < 2; ++k) {
        hype::lane l;
        l.id = k + 1;
        const double yc = 3.5 * k;
        for (double x = -100.0; x <= 300.0; x += 20.0) {
            l.left.push_back({x, yc + 1.75});
            l.right.push_back({x, yc - 1.75});
        }
        l.speed_limit = limit;
        if (k == 0) l.left_neighbor = {2, true};
        if (k == 1) l.right_neighbor = {1, true};
        sc.map.add(l);
    }
    sc.map.build_index();
    return sc;
}

// An agent driving along +x at constant speed v from x0 (steps 0..steps-1), or turning at yaw rate w.
agent straight_agent(std::int64_t id, double x0, double y0, double v, int steps, double w = 0.0) {
    agent a;
    a.id = id;
    a.cls = hype::agent_class::car;
    a.length = 4.5;
    a.width = 1.8;
    double x = x0, y = y0, h = 0.0;
    for (int k = 0; k < steps; ++k) {
        a.track.push_back({k, x, y, h, v, 0.0, true});
        x += v * 0.1 * std::cos(h + 0.05 * w);
        y += v * 0.1 * std::sin(h + 0.05 * w);
        h += w * 0.1;
    }
    return a;
}

TEST(Idm, KnownAccelerations) {
    // a = a_max (1 - (v / v_des)^4 - (s* / gap)^2), s* = s0 + v T + v (v - v_lead) / (2 sqrt(a_max b)), with
    // the defaults a_max 1.5, b 2, T 1.5 s, s0 2 m; values computed by hand (Python, double).
    const hype::idm_config p;
    EXPECT_DOUBLE_EQ(hype::idm_accel(p, 10.0, 20.0, std::numeric_limits<double>::infinity()), 1.40625);  // free road
    EXPECT_NEAR(hype::idm_accel(p, 10.0, 20.0, 30.0, 8.0), 0.5418626252369898, 1e-12);   // closing on a slower leader
    EXPECT_NEAR(hype::idm_accel(p, 10.0, 20.0, 30.0, 14.0), 1.356691416192687, 1e-12);   // a faster leader pulls away
    EXPECT_DOUBLE_EQ(hype::idm_accel(p, 10.0, 20.0, 0.5, 0.0), -p.max_decel);             // clamped
    EXPECT_DOUBLE_EQ(hype::idm_accel(p, 30.0, 20.0, std::numeric_limits<double>::infinity()), -6.09375);  // above v_des: 1.5 (1 - 1.5^4)
}

TEST(LaneFollowing, ProposesKeepLaneAndLaneChangeWithDistinctSpeeds) {
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 10.0, 60));  // the ego
    const auto c = hype::make_case(sc, 0, 10);
    const auto r = hype::straight_route(sc.map, 0, 200.0);
    hype::lane_following_proposals model;
    const auto props = model.propose(c, r, 3);
    ASSERT_EQ(props.size(), 3u);
    double total = 0.0;
    for (std::size_t i = 0; i < props.size(); ++i) {
        const auto& st = props[i].traj.states;
        ASSERT_EQ(st.size(), 31u);
        EXPECT_NEAR(st[0].x, 0.0, 1e-12);
        EXPECT_NEAR(st[0].y, 0.0, 1e-12);
        total += props[i].score;
        if (i > 0) {
            EXPECT_LE(props[i].score, props[i - 1].score);
        }
    }
    EXPECT_NEAR(total, 1.0, 1e-12);
    // Best: keep the lane at the speed limit (free road): straight ahead, speeding up from 10 m/s.
    const auto& keep = props[0].traj.states;
    for (const auto& s : keep) EXPECT_NEAR(s.y, 0.0, 1e-6);
    EXPECT_GT(keep.back().x, 30.0);
    EXPECT_GT(keep.back().speed, 10.0);
    EXPECT_LE(keep.back().speed, 15.0 + 1e-9);
    // A lane change into the left lane ends on its centerline (y = 3.5 in the ego frame).
    bool saw_change = false;
    for (const auto& p : props)
        if (p.label.find("left lane") != std::string::npos) {
            saw_change = true;
            EXPECT_NEAR(p.traj.states.back().y, 3.5, 1e-6);
        }
    EXPECT_TRUE(saw_change);
}

TEST(LaneFollowing, WithoutASpeedLimitTheDesiredSpeedIsTheTraffics) {
    // A map without speed limits; the ego at 8 m/s, free road ahead in its lane, and beside it in the left
    // lane cars at 18 and 20 m/s (the median of 8, 18 and 20 is 18), one car 80 m away (outside the 50 m
    // radius) and one driving the other way, which do not count (either would make the median 20).
    hype::scene sc = two_lane_road(std::nullopt);
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 8.0, 60));  // the ego
    sc.agents.push_back(straight_agent(10, -30.0, 3.5, 18.0, 60));
    sc.agents.push_back(straight_agent(11, -15.0, 3.5, 20.0, 60));
    sc.agents.push_back(straight_agent(40, 80.0, 3.5, 30.0, 60));
    hype::agent back = straight_agent(41, 0.0, 3.5, 30.0, 60);  // 22 m from the ego at step 10
    for (auto& st : back.track) st.heading = 3.14159;  // oncoming, heading -x
    sc.agents.push_back(back);
    const auto c = hype::make_case(sc, 0, 10);
    const auto r = hype::straight_route(sc.map, 0, 300.0);
    auto keep_speed = [&](const hype::lane_following_config& cfg) {
        const auto props = hype::lane_following_proposals(cfg).propose(c, r, 3);
        for (const auto& p : props)
            if (p.label.starts_with("route, 1.00")) return p.label;
        return std::string("none");
    };
    hype::lane_following_config cfg;
    EXPECT_EQ(keep_speed(cfg), "route, 1.00 x 18.0 m/s");
    cfg.traffic_radius = 3.0;  // every other car is farther (the left lane is 3.5 m away): the ego's own speed
    EXPECT_EQ(keep_speed(cfg), "route, 1.00 x 8.0 m/s");
    cfg.min_traffic_speed = 9.0;
    EXPECT_EQ(keep_speed(cfg), "route, 1.00 x 9.0 m/s");
    cfg = {};
    cfg.traffic_speed = false;  // the fixed default
    EXPECT_EQ(keep_speed(cfg), "route, 1.00 x 13.4 m/s");
    // Lane changes say so.
    for (const auto& p : hype::lane_following_proposals{}.propose(c, r, 3))
        EXPECT_EQ(p.lane_change, p.label.find("lane,") != std::string::npos) << p.label;
    cfg = {};
    cfg.traffic_radius = 0.0;
    EXPECT_THROW(cfg.validate(), hype::invalid_argument);
    cfg = {};
    cfg.min_traffic_speed = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(cfg.validate(), hype::invalid_argument);
}

TEST(LaneFollowing, SlowLeadMakesTheLaneChangeBestAndKeepLaneNeverReachesIt) {
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 10.0, 60));   // ego
    sc.agents.push_back(straight_agent(8, 25.0, 0.0, 3.0, 60));   // slow lead in the ego's lane
    const auto c = hype::make_case(sc, 0, 10);
    const auto r = hype::straight_route(sc.map, 0, 200.0);
    hype::lane_following_proposals model;
    const auto props = model.propose(c, r, 4);
    EXPECT_NE(props[0].label.find("left lane"), std::string::npos) << props[0].label;
    // The keep-lane proposals brake behind the lead: the gap to it stays positive.
    const agent& lead = sc.agents[1];
    for (const auto& p : props) {
        if (p.label.find("route") == std::string::npos) continue;
        for (std::size_t t = 0; t < p.traj.states.size(); ++t) {
            const auto* ls = lead.state_at(10 + static_cast<int>(t));
            const vec2 lead_ego = c.ego_frame.to_local(ls->position());
            EXPECT_GT(lead_ego.x() - p.traj.states[t].x, 4.5) << p.label << " t=" << t;
        }
    }
}

TEST(LaneFollowing, AStoppingProposalDoesNotSlideSideways) {
    // The ego, 1 m left of its lane's center at 5 m/s, behind a car standing 10 m ahead: the keep-lane
    // proposals stop within a few meters. Their re-centering waits for the ego to move (at most
    // max_lateral_slope meters sideways per meter driven), so no state heads across the road; a
    // time-only decay would slide the stopped ego 1 m sideways (headings near 90 degrees).
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 1.0, 5.0, 60));   // ego
    sc.agents.push_back(straight_agent(8, 10.0, 0.0, 0.0, 60));  // standing car
    const auto c = hype::make_case(sc, 0, 10);
    const auto r = hype::straight_route(sc.map, 0, 200.0);
    hype::lane_following_config cfg;
    cfg.lane_changes = false;
    const hype::lane_following_proposals model(cfg);
    const double slope = cfg.max_lateral_slope;
    int stopped = 0;
    for (const auto& p : model.propose(c, r, 3)) {
        const auto& st = p.traj.states;
        if (st.back().speed < 0.05) ++stopped;
        for (std::size_t t = 1; t < st.size(); ++t) {
            const double dx = st[t].x - st[t - 1].x, dy = st[t].y - st[t - 1].y;
            EXPECT_LE(std::abs(dy), slope * std::abs(dx) + 1e-9) << p.label << " t=" << t;
            EXPECT_LT(std::abs(st[t].heading), std::atan(slope) + 1e-6) << p.label << " t=" << t;
        }
    }
    EXPECT_GE(stopped, 1);
    cfg.max_lateral_slope = 0.0;
    EXPECT_THROW(hype::lane_following_proposals{cfg}, hype::invalid_argument);
}

TEST(LaneFollowing, AnUnsafeLaneChangeLosesToKeepingTheLane) {
    // A slow lead makes the lane change the best proposal (test above); a car beside the ego in the left
    // lane makes that change unsafe (its box meets the ego's): the penalty puts keeping the lane first.
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 10.0, 60));   // ego
    sc.agents.push_back(straight_agent(8, 25.0, 0.0, 3.0, 60));   // slow lead in the ego's lane
    sc.agents.push_back(straight_agent(9, 0.0, 3.5, 10.0, 60));   // beside the ego in the left lane
    const auto c = hype::make_case(sc, 0, 10);
    const auto r = hype::straight_route(sc.map, 0, 200.0);
    const auto props = hype::lane_following_proposals{}.propose(c, r, 4);
    EXPECT_EQ(props[0].label.find("left lane"), std::string::npos) << props[0].label;
    hype::lane_following_config no_penalty;
    no_penalty.unsafe_penalty = 0.0;
    const auto unpenalized = hype::lane_following_proposals(no_penalty).propose(c, r, 4);
    EXPECT_NE(unpenalized[0].label.find("left lane"), std::string::npos) << unpenalized[0].label;
}

TEST(LaneFollowing, ScoresAreASoftmaxOfTheUtilitiesAtTheTemperature) {
    // The utilities do not depend on the temperature T, so T log(score_k / score_0) = u_k - u_0 is the same
    // for every T (and below 0: the proposals come sorted by utility).
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 10.0, 60));
    sc.agents.push_back(straight_agent(8, 25.0, 0.0, 3.0, 60));
    const auto c = hype::make_case(sc, 0, 10);
    const auto r = hype::straight_route(sc.map, 0, 200.0);
    auto gaps = [&](double temperature) {
        hype::lane_following_config cfg;
        cfg.score_temperature = temperature;
        const auto props = hype::lane_following_proposals(cfg).propose(c, r, 4);
        std::vector<double> g;
        for (const auto& p : props) g.push_back(temperature * std::log(p.score / props[0].score));
        return g;
    };
    const auto a = gaps(0.1), b = gaps(0.5);
    ASSERT_EQ(a.size(), 4u);
    ASSERT_EQ(b.size(), 4u);
    for (std::size_t k = 1; k < 4; ++k) {
        EXPECT_LT(a[k], -1e-3) << k;
        EXPECT_NEAR(a[k], b[k], 1e-9) << k;
    }
}

TEST(LaneFollowing, FallsBackOffTheRouteAndOffTheMapAndRejectsBadInput) {
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 50.0, 8.0, 60));  // 50 m beside the road: on no lane
    const auto c = hype::make_case(sc, 0, 10);
    hype::lane_following_proposals model;
    const auto props = model.propose(c, hype::route{}, 2);
    ASSERT_EQ(props.size(), 2u);
    EXPECT_NE(props[0].label.find("straight"), std::string::npos);
    for (const auto& s : props[0].traj.states) EXPECT_NEAR(s.y, 0.0, 1e-9);
    EXPECT_THROW((void)model.propose(c, hype::route{}, 0), hype::invalid_argument);
    hype::scene bad = two_lane_road();
    bad.agents.push_back(straight_agent(7, 0.0, 0.0, 8.0, 60));
    bad.agents[0].track[10].speed = std::numeric_limits<double>::quiet_NaN();
    const auto cb = hype::make_case(bad, 0, 10);
    EXPECT_THROW((void)model.propose(cb, hype::route{}, 1), hype::invalid_argument);
    hype::lane_following_config p;
    p.speed_fractions.clear();
    EXPECT_THROW(hype::lane_following_proposals{p}, hype::invalid_argument);
}

hype::occupancy_context context_for(const hype::planning_case& c) {
    hype::occupancy_context ctx;
    ctx.scene_case = &c;
    return ctx;
}

// Mass-weighted centroid of step t.
vec2 centroid(const hype::occupancy_volume& o, std::size_t t) {
    const auto& g = o.grid();
    double m = 0.0, x = 0.0, y = 0.0;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
            const double v = o.at(t, r, c);
            m += v;
            x += v * g.col_center(c);
            y += v * g.row_center(r);
        }
    return {x / m, y / m};
}

// The constant-velocity prediction without ego conditioning (the default conditions on the proposal).
hype::constant_velocity_config plain_config() {
    hype::constant_velocity_config p;
    p.ego_conditioned = false;
    return p;
}

TEST(ConstantVelocity, MovesTheBoxAtConstantSpeedAndConservesItsArea) {
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 0.0, 60));   // ego, standing
    sc.agents.push_back(straight_agent(8, 10.0, 3.5, 8.0, 60));  // agent in the left lane at 8 m/s
    const auto c = hype::make_case(sc, 0, 10);
    hype::constant_velocity_occupancy model(plain_config());
    hype::occupancy_volume out(hype::grid_spec{}, 30);
    hype::proposal p;
    model.predict(context_for(c), p, nullptr, out);
    EXPECT_EQ(model.agent_count(), 1u);
    const vec2 start = c.ego_frame.to_local(sc.agents[1].state_at(10)->position());
    for (std::size_t t : {1u, 10u, 20u, 30u}) {
        // The spread conserves the box area (4.5 x 1.8 m), up to the grid's discretization.
        EXPECT_NEAR(out.mass(t), 4.5 * 1.8, 0.06 * 4.5 * 1.8) << t;
        const vec2 cg = centroid(out, t);
        EXPECT_NEAR(cg.x(), start.x() + 8.0 * 0.1 * t, 0.15) << t;
        EXPECT_NEAR(cg.y(), start.y(), 0.15) << t;
    }
    for (float v : out.data()) {
        ASSERT_GE(v, 0.0f);
        ASSERT_LE(v, 1.0f);
    }
    // Sharp at first, spread later: the peak drops with time.
    auto peak = [&](std::size_t t) {
        float m = 0.0f;
        for (float v : out.step(t)) m = std::max(m, v);
        return m;
    };
    EXPECT_GT(peak(1), 0.95f);
    // At 3 s the uniform spread is wider than the box on both axes: the peak is (L / 2 r_long) (W / 2 r_lat)
    // with r = sqrt(3) sigma, sigma_long = 0.3 + 0.5 * 3, sigma_lat = 0.2 + 0.15 * 3.
    const double rl = std::sqrt(3.0) * 1.8, rw = std::sqrt(3.0) * 0.65;
    EXPECT_NEAR(peak(30), (4.5 / (2 * rl)) * (1.8 / (2 * rw)), 1e-6);
}

TEST(ConstantVelocity, FollowsTheYawRate) {
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 0.0, 60));
    sc.agents.push_back(straight_agent(8, 10.0, -10.0, 8.0, 60, 0.3));  // turning left at 0.3 rad/s
    const auto c = hype::make_case(sc, 0, 10);
    hype::constant_velocity_occupancy model(plain_config());
    hype::occupancy_volume out(hype::grid_spec{}, 30);
    model.predict(context_for(c), hype::proposal{}, nullptr, out);
    // Expected center after 3 s on the arc of radius v / w through the current pose.
    const agent_state& s = *sc.agents[1].state_at(10);
    const double R = 8.0 / 0.3, th = s.heading + 0.3 * 3.0;
    const vec2 end_world{s.x + R * (std::sin(th) - std::sin(s.heading)), s.y - R * (std::cos(th) - std::cos(s.heading))};
    const vec2 end = c.ego_frame.to_local(end_world);
    const vec2 cg = centroid(out, 30);
    EXPECT_NEAR(cg.x(), end.x(), 0.3);
    EXPECT_NEAR(cg.y(), end.y(), 0.3);
}

TEST(ConstantVelocity, EgoConditionedAgentYieldsOnlyWhenTheProposalIsOnItsPathAhead) {
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 20.0, 0.0, 10.0, 60));  // ego at x = 20 (at step 10: x = 30)
    sc.agents.push_back(straight_agent(8, 0.0, 0.0, 10.0, 60));   // agent behind it in the same lane, faster
    const auto c = hype::make_case(sc, 0, 10);
    hype::constant_velocity_config cp;
    cp.ego_conditioned = true;
    hype::constant_velocity_occupancy cond(cp);
    hype::constant_velocity_occupancy plain(plain_config());
    hype::occupancy_volume a(hype::grid_spec{}, 30), b(hype::grid_spec{}, 30), d(hype::grid_spec{}, 30);
    // Proposal 1: the ego drives slowly in the lane (5 m/s): the agent behind catches up and must slow.
    hype::proposal slow;
    for (int t = 0; t <= 30; ++t) slow.traj.states.push_back({0.5 * t, 0.0, 0.0, 5.0, 0.0, 0.0});
    // Proposal 2: the ego moves to the other lane at once: the agent's lane is free.
    hype::proposal away;
    for (int t = 0; t <= 30; ++t) away.traj.states.push_back({0.5 * t, 3.5, 0.0, 5.0, 0.0, 0.0});
    cond.encode(context_for(c));
    cond.decode(context_for(c), slow, nullptr, a);
    EXPECT_EQ(cond.conditioned_agents().size(), 1u);
    cond.decode(context_for(c), away, nullptr, b);
    EXPECT_TRUE(cond.conditioned_agents().empty());
    plain.predict(context_for(c), slow, nullptr, d);
    // Unconditioned agent: at 10 m/s for 3 s it would end 30 m ahead, through the ego. Conditioned, it keeps
    // its speed for the reaction time (0.5 s by default), then brakes at no more than 4 m/s^2 and stays
    // behind the ego.
    const vec2 start = c.ego_frame.to_local(sc.agents[1].state_at(10)->position());
    EXPECT_NEAR(centroid(d, 30).x(), start.x() + 30.0, 0.3);
    EXPECT_LT(centroid(a, 30).x(), slow.traj.states[30].x - 4.5);
    EXPECT_NEAR(centroid(a, 5).x(), centroid(d, 5).x(), 0.3);  // no reaction within the reaction time
    EXPECT_LT(centroid(a, 10).x(), centroid(d, 10).x() - 0.3);  // a reaction right after it
    // With the ego out of its way the prediction equals the unconditioned one.
    for (std::size_t t = 1; t <= 30; ++t)
        for (std::size_t i = 0; i < b.grid().cells(); i += 97) ASSERT_EQ(b.step(t)[i], std::as_const(d).step(t)[i]);
    // predict == encode + decode.
    hype::occupancy_volume e(hype::grid_spec{}, 30);
    cond.predict(context_for(c), slow, nullptr, e);
    for (std::size_t t = 1; t <= 30; t += 7)
        for (std::size_t i = 0; i < e.grid().cells(); i += 31) ASSERT_EQ(std::as_const(e).step(t)[i], std::as_const(a).step(t)[i]);
}

// Largest cell difference of two volumes at step t.
float max_difference(const hype::occupancy_volume& a, const hype::occupancy_volume& b, std::size_t t) {
    float d = 0.0f;
    const auto sa = a.step(t), sb = b.step(t);
    for (std::size_t i = 0; i < sa.size(); ++i) d = std::max(d, std::abs(sa[i] - sb[i]));
    return d;
}

TEST(ConstantVelocity, OnlyAnEgoAheadOnTheAgentsPathConditionsItAndOnlyAfterTheReactionTime) {
    // The ego at x = 30 (world) at step 10, an agent at 10 m/s in the left or the right lane (y = 3.5 or 0),
    // 20 m behind or 10 m ahead of the ego; ego proposals at 5 m/s in one lane (local y = lane). The agent
    // yields only to an ego that is on its own lane ahead of it: not beside it on either side (half
    // widths plus margin 2.3 m < 3.5 m), not behind it.
    struct placement {
        const char* what;
        double agent_x0, agent_y, ego_lane;
        bool conditions;
    };
    const placement cases[] = {
        {"ego ahead in the agent's lane", 0.0, 3.5, 3.5, true},
        {"ego ahead, in the lane right of the agent", 0.0, 3.5, 0.0, false},
        {"ego ahead, in the lane left of the agent", 0.0, 0.0, 3.5, false},
        {"ego behind the agent in its lane", 30.0, 0.0, 0.0, false},
    };
    for (const placement& pl : cases)
        for (double reaction : {0.0, 0.5, 1.2}) {
            hype::scene sc = two_lane_road();
            sc.agents.push_back(straight_agent(7, 20.0, 0.0, 10.0, 60));  // ego
            sc.agents.push_back(straight_agent(8, pl.agent_x0, pl.agent_y, 10.0, 60));
            const auto c = hype::make_case(sc, 0, 10);
            hype::proposal p;
            for (int t = 0; t <= 30; ++t) p.traj.states.push_back({0.5 * t, pl.ego_lane, 0.0, 5.0, 0.0, 0.0});
            hype::constant_velocity_config cp;
            cp.reaction_time = reaction;
            hype::constant_velocity_occupancy cond(cp), plain(plain_config());
            hype::occupancy_volume a(hype::grid_spec{}, 30), d(hype::grid_spec{}, 30);
            cond.predict(context_for(c), p, nullptr, a);
            plain.predict(context_for(c), p, nullptr, d);
            EXPECT_EQ(cond.conditioned_agents().size(), pl.conditions ? 1u : 0u) << pl.what << ", reaction " << reaction;
            // Up to the reaction time (steps 1 .. reaction / dt) the prediction is the plain one; a conditioned
            // agent brakes from the step after it, an unconditioned one never.
            const auto react = static_cast<std::size_t>(std::lround(reaction / 0.1));
            for (std::size_t t = 1; t <= react; ++t)
                EXPECT_LT(max_difference(a, d, t), 1e-5f) << pl.what << ", reaction " << reaction << ", step " << t;
            if (pl.conditions)
                EXPECT_GT(max_difference(a, d, react + 1), 1e-3f) << pl.what << ", reaction " << reaction;
            else
                for (std::size_t t = 1; t <= 30; ++t) ASSERT_EQ(max_difference(a, d, t), 0.0f) << pl.what << ", step " << t;
        }
}

TEST(ConstantVelocity, TheConditioningUsesTheCasesEgoBox) {
    // A proposal 2.5 m beside the agent's lane center: "on its path" when half the two widths plus the
    // yield margin (0.5 m) reach it. A 2.6 m wide bus does (0.5 (1.8 + 2.6) + 0.5 = 2.7 m), a car of the
    // default 1.8 m width does not (2.3 m); an ego agent without a box uses the configured one.
    hype::proposal beside;
    for (int t = 0; t <= 30; ++t) beside.traj.states.push_back({0.5 * t, 2.5, 0.0, 5.0, 0.0, 0.0});
    auto conditioned = [&](double length, double width, const hype::constant_velocity_config& cp) {
        hype::scene sc = two_lane_road();
        sc.agents.push_back(straight_agent(7, 20.0, 0.0, 10.0, 60));  // ego
        sc.agents.push_back(straight_agent(8, 0.0, 0.0, 10.0, 60));   // agent behind it
        sc.agents[0].length = length;
        sc.agents[0].width = width;
        const auto c = hype::make_case(sc, 0, 10);
        hype::constant_velocity_occupancy cv(cp);
        hype::occupancy_volume out(hype::grid_spec{}, 30);
        cv.predict(context_for(c), beside, nullptr, out);
        return cv.conditioned_agents().size();
    };
    const hype::constant_velocity_config defaults;
    EXPECT_EQ(conditioned(12.0, 2.6, defaults), 1u);
    EXPECT_EQ(conditioned(4.5, 1.8, defaults), 0u);
    hype::constant_velocity_config wide;
    wide.ego_width = 2.6;
    EXPECT_EQ(conditioned(0.0, 0.0, wide), 1u);
    EXPECT_EQ(conditioned(0.0, 0.0, defaults), 0u);
    EXPECT_EQ(conditioned(4.5, 1.8, wide), 0u);  // the case's box wins over the configured one
}

TEST(ConstantVelocity, RejectsMisuse) {
    hype::constant_velocity_occupancy model;
    hype::occupancy_volume out(hype::grid_spec{}, 30);
    hype::occupancy_context empty;
    EXPECT_THROW(model.encode(empty), hype::invalid_argument);
    EXPECT_THROW(model.decode(empty, hype::proposal{}, nullptr, out), hype::invalid_argument);
    hype::constant_velocity_config p;
    p.sigma0_long = 0.0;
    EXPECT_THROW(hype::constant_velocity_occupancy{p}, hype::invalid_argument);
}

TEST(OracleOccupancy, WritesEveryOtherAgentsLoggedBoxAndNothingElse) {
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 10.0, 60));       // ego
    sc.agents.push_back(straight_agent(8, 15.0, 3.5, 6.0, 60));       // left lane, slower
    sc.agents.push_back(straight_agent(9, 30.0, 0.0, 0.0, 25));       // stopped ahead, leaves the log at step 24
    hype::agent turning = straight_agent(10, -20.0, 0.0, 12.0, 60, 0.3);
    sc.agents.push_back(turning);
    const auto c = hype::make_case(sc, 0, 10);
    hype::oracle_occupancy model;
    hype::occupancy_volume out(hype::grid_spec{}, 30);
    hype::proposal p;
    model.predict(context_for(c), p, nullptr, out);
    const hype::grid_spec& g = out.grid();
    for (std::size_t t : {1u, 7u, 14u, 15u, 30u}) {
        // The expected cells: those whose centers lie in some logged box at step 10 + t (brute force).
        std::vector<float> want(g.cells(), 0.0f);
        for (std::size_t i = 1; i < sc.agents.size(); ++i) {
            const hype::agent_state* s = sc.agents[i].state_at(10 + static_cast<int>(t));
            if (!s) continue;
            const hype::pose2 q = c.ego_frame.to_local(s->pose());
            for (int r = 0; r < g.rows; ++r)
                for (int k = 0; k < g.cols; ++k) {
                    const double dx = g.col_center(k) - q.x, dy = g.row_center(r) - q.y;
                    const double u = dx * std::cos(q.heading) + dy * std::sin(q.heading);
                    const double v = -dx * std::sin(q.heading) + dy * std::cos(q.heading);
                    if (std::abs(u) <= 2.25 + 1e-9 && std::abs(v) <= 0.9 + 1e-9) want[g.index(r, k)] = 1.0f;
                }
        }
        std::size_t differ = 0, ones = 0;
        const auto got = out.step(t);
        for (std::size_t k = 0; k < want.size(); ++k) {
            differ += (got[k] != want[k]);
            ones += got[k] > 0.0f;
        }
        EXPECT_LE(differ, 2u) << "step " << t;  // cell centers exactly on a box edge may go either way
        // The stopped car is there until step 24 (future step 14), gone from step 25 on.
        const std::size_t boxes = t <= 14 ? 3 : 2;
        EXPECT_NEAR(static_cast<double>(ones) * g.cell_area(), boxes * 4.5 * 1.8, 0.1 * boxes * 4.5 * 1.8) << "step " << t;
    }
    // The ego's own box is never written: the cells at the ego's logged position at step 11 are free.
    const hype::pose2 ego1 = c.ego_frame.to_local(sc.agents[0].state_at(11)->pose());
    EXPECT_EQ(out.at(1, g.row_of(ego1.y), g.col_of(ego1.x)), 0.0f);
    // A margin grows every box, and the value is what was asked for.
    hype::oracle_occupancy wide({0.5, 0.7f});
    hype::occupancy_volume out2(hype::grid_spec{}, 30);
    wide.predict(context_for(c), p, nullptr, out2);
    // Three boxes grown by 0.5 m on each side: (4.5 + 1) x (1.8 + 1) m each, written with the value 0.7.
    EXPECT_NEAR(out2.mass(1), 0.7 * 3 * 5.5 * 2.8, 0.07 * 0.7 * 3 * 5.5 * 2.8);  // up to the grid's discretization
    float peak = 0.0f;
    for (float v : out2.step(1)) peak = std::max(peak, v);
    EXPECT_EQ(peak, 0.7f);
    EXPECT_THROW(hype::oracle_occupancy({-1.0, 1.0f}), hype::invalid_argument);
    EXPECT_THROW(hype::oracle_occupancy({0.0, 0.0f}), hype::invalid_argument);
    hype::oracle_occupancy fresh;
    EXPECT_THROW(fresh.decode(context_for(c), p, nullptr, out), hype::invalid_argument);
}

TEST(ModelConcepts, TheOccupancyModelOfTheDocsFillsADiskPerAgent) {
    hype::scene sc = two_lane_road();
    sc.agents.push_back(straight_agent(7, 0.0, 0.0, 0.0, 60));
    sc.agents.push_back(straight_agent(8, 10.0, 3.5, 8.0, 60));
    const auto c = hype::make_case(sc, 0, 10);
    doc_disk_occupancy model;
    hype::occupancy_volume out(hype::grid_spec{}, 30);
    model.predict(context_for(c), hype::proposal{}, nullptr, out);
    for (std::size_t t = 1; t <= 30; ++t) EXPECT_NEAR(out.mass(t), 3.14159 * 4.0, 0.7) << "step " << t;
}

}  // namespace
