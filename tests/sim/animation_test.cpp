// The episode animation and still (hype/sim/animation.hpp): a real simulated episode written as SVG,
// parsed back with pugixml, and its frames, ego, traffic, plans and clock compared with the history.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <hype/sim/animation.hpp>
#include <hype/sim/episode.hpp>
#include <hype/sim/simulator.hpp>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#include <pugixml.hpp>
#define HYPE_ANIMATION_TEST_IO 1
#endif

namespace {

#ifdef HYPE_ANIMATION_TEST_IO
using hype::sim::animation_options;
using hype::sim::episode_result;

const hype::scene& animation_lankershim() {
    static const hype::scene sc = hype::io::read_commonroad(std::string(HYPE_TEST_DATA_DIR) + "/commonroad/USA_Lanker-1_1_T-1.xml");
    return sc;
}

// Among the bundled scene's 3 s episodes, the one with the most traffic tracks that start or end
// during it, driven by constant velocity with the plans recorded.
const episode_result& real_episode() {
    static const episode_result r = [] {
        const hype::scene& sc = animation_lankershim();
        hype::sim::simulation_config c;
        c.rule.history_steps = 10;  // the bundled scenes last 4 s
        c.rule.min_steps = 20;
        c.rule.max_steps = 30;
        c.record_plans = true;
        hype::sim::simulator sim(c);
        hype::constant_velocity_method cv;
        episode_result best;
        int best_changes = -1;
        for (const auto& ep : hype::sim::find_episodes(sc, c.rule)) {
            episode_result res = sim.run(sc, ep, cv);
            std::set<std::int64_t> first, last;
            for (const auto& a : res.history.traffic.front()) first.insert(a.id);
            for (const auto& a : res.history.traffic.back()) last.insert(a.id);
            std::set<std::int64_t> all;
            for (const auto& f : res.history.traffic)
                for (const auto& a : f) all.insert(a.id);
            int changes = 0;
            for (std::int64_t id : all) changes += (!first.count(id)) + (!last.count(id));
            if (!res.failed && changes > best_changes) {
                best_changes = changes;
                best = std::move(res);
            }
        }
        return best;
    }();
    return r;
}

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::string cur;
    for (char ch : s) {
        if (ch == sep) {
            out.push_back(cur);
            cur.clear();
        } else {
            cur += ch;
        }
    }
    out.push_back(cur);
    return out;
}

// "x,y" -> {x, y}
std::pair<double, double> xy(const std::string& s) {
    const auto p = split(s, ',');
    EXPECT_EQ(p.size(), 2u) << s;
    return {std::stod(p.at(0)), std::stod(p.at(1))};
}

std::vector<std::pair<double, double>> points_of(const pugi::xml_node& n) {
    std::vector<std::pair<double, double>> out;
    for (const std::string& s : split(n.attribute("points").as_string(), ' ')) out.push_back(xy(s));
    return out;
}

double angle_gap_deg(double a, double b) {
    const double d = std::fmod(std::abs(a - b), 360.0);
    return std::min(d, 360.0 - d);
}

std::string animation(const episode_result& r, const animation_options& o = {}) {
    std::ostringstream s;
    hype::sim::write_episode_animation(s, animation_lankershim().map, r, o);
    return s.str();
}

std::string still(const episode_result& r, int step, const animation_options& o = {}) {
    std::ostringstream s;
    hype::sim::write_episode_still(s, animation_lankershim().map, r, step, o);
    return s.str();
}

struct parsed {
    pugi::xml_document doc;
    explicit parsed(const std::string& text) {
        const pugi::xml_parse_result res = doc.load_string(text.c_str());
        EXPECT_TRUE(res) << res.description() << " at " << res.offset;
    }
    pugi::xml_node one(const char* xpath) const {
        const pugi::xpath_node_set s = doc.select_nodes(xpath);
        EXPECT_EQ(s.size(), 1u) << xpath;
        return s.empty() ? pugi::xml_node() : s.first().node();
    }
    std::size_t count(const char* xpath) const { return doc.select_nodes(xpath).size(); }
};

// The clock's text at step k of an episode with steps of dt.
std::string clock_text(std::size_t k, double dt) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "t = %.1f s", static_cast<double>(k) * dt);
    return buf;
}

TEST(Animation, TheRealEpisodeHasPlansTrafficThatComesAndGoesAndIsScored) {
    const episode_result& r = real_episode();
    ASSERT_FALSE(r.failed) << r.error;
    EXPECT_GE(r.history.ego.size(), 21u);
    EXPECT_EQ(r.plans.size(), r.history.ego.size() - 1);
    EXPECT_FALSE(r.history.traffic.front().empty());
}

TEST(Animation, IsWellFormedWithOneFrameTimePerStepAndTheEgoWhereTheHistoryIs) {
    const episode_result& r = real_episode();
    const auto& h = r.history;
    const std::size_t n = h.ego.size();
    const std::string text = animation(r);
    parsed p(text);
    ASSERT_TRUE(p.doc.child("svg"));
    EXPECT_LT(text.size(), 400'000u);
    const pugi::xml_node move = p.one("//g[@id='ego']/animateTransform[@id='ego-move']");
    const pugi::xml_node turn = p.one("//g[@id='ego']/animateTransform[@id='ego-turn']");
    EXPECT_STREQ(move.attribute("type").as_string(), "translate");
    EXPECT_STREQ(turn.attribute("type").as_string(), "rotate");
    EXPECT_STREQ(turn.attribute("additive").as_string(), "sum");
    EXPECT_STREQ(move.attribute("calcMode").as_string(), "discrete");
    EXPECT_STREQ(move.attribute("repeatCount").as_string(), "indefinite");
    const auto values = split(move.attribute("values").as_string(), ';');
    const auto turns = split(turn.attribute("values").as_string(), ';');
    const auto times = split(move.attribute("keyTimes").as_string(), ';');
    ASSERT_EQ(values.size(), n);
    ASSERT_EQ(turns.size(), n);
    ASSERT_EQ(times.size(), n);
    EXPECT_EQ(split(turn.attribute("keyTimes").as_string(), ';'), times);
    // Frame k starts at k dt (real time); the last frame stays for end_pause_s (1 s).
    const double dur = std::stod(move.attribute("dur").as_string());
    EXPECT_NEAR(dur, static_cast<double>(n - 1) * h.dt + 1.0, 1e-3);
    for (std::size_t k = 0; k < n; ++k) {
        EXPECT_NEAR(std::stod(times[k]) * dur, static_cast<double>(k) * h.dt, 1e-4) << k;
        const auto [x, y] = xy(values[k]);
        EXPECT_NEAR(x, h.ego[k].x, 0.005 + 1e-9) << k;
        EXPECT_NEAR(y, h.ego[k].y, 0.005 + 1e-9) << k;
        EXPECT_LE(angle_gap_deg(std::stod(turns[k]), h.ego[k].heading * 180.0 / std::numbers::pi), 0.05 + 1e-9) << k;
    }
    // The expert's box moves with the log.
    const auto expert = split(p.one("//g[@id='expert-box']/animateTransform[@id='expert-move']").attribute("values").as_string(), ';');
    ASSERT_EQ(expert.size(), n);
    for (std::size_t k = 0; k < n; ++k) EXPECT_NEAR(xy(expert[k]).first, h.expert[k].x, 0.005 + 1e-9);
    // The expert's trace holds every logged pose.
    EXPECT_EQ(points_of(p.one("//polyline[@id='expert-trace']")).size(), n);
    // The lanes are drawn (the canvas's nested picture with the lane polygons).
    EXPECT_GT(p.count("//g[@id='lanes']/svg/polygon"), 3u);
    // The caption names the ego, the method and the score.
    const std::string caption = p.one("//g[@id='caption']/text").text().as_string();
    EXPECT_NE(caption.find("ego " + std::to_string(r.ego_id)), std::string::npos) << caption;
    EXPECT_NE(caption.find("constant-velocity"), std::string::npos) << caption;
    char score[32];
    std::snprintf(score, sizeof score, "score %.3f", r.report.score);
    EXPECT_NE(caption.find(score), std::string::npos) << caption;
}

TEST(Animation, TheWorldIsDrawnWithNorthUpAndTheViewHoldsTheEgoWithItsMargin) {
    const episode_result& r = real_episode();
    const auto& h = r.history;
    animation_options o;
    const hype::sim::animation_layout lay = hype::sim::animation_layout_of(h, o);
    for (const auto& e : h.ego) {
        EXPECT_GE(e.x - lay.view.min.x(), o.margin_m);
        EXPECT_GE(lay.view.max.y() - e.y, o.margin_m);
    }
    EXPECT_LE(std::max(lay.width_px, lay.height_px), o.max_size_px + 1e-9);
    EXPECT_GE(lay.width_px, o.min_width_px - 1e-9);
    EXPECT_NEAR(lay.view.max.y() - lay.view.min.y(), lay.height_px / lay.pixels_per_meter, 1e-9);
    EXPECT_NEAR(lay.view.max.x() - lay.view.min.x(), lay.width_px / lay.pixels_per_meter, 1e-9);
    parsed p(animation(r, o));
    const auto m = split(p.one("//g[@id='world']").attribute("transform").as_string(), ' ');
    ASSERT_EQ(m.size(), 6u);
    const double a = std::stod(m[0].substr(7)), d = std::stod(m[3]), e = std::stod(m[4]), f = std::stod(m[5].substr(0, m[5].size() - 1));
    EXPECT_GT(a, 0.0);  // east is right
    EXPECT_LT(d, 0.0);  // north is up: SVG's y grows downwards
    EXPECT_NEAR(a * lay.view.min.x() + e, 0.0, 0.01);  // the view's corner is the picture's top-left
    EXPECT_NEAR(d * lay.view.max.y() + f, 0.0, 0.01);
    EXPECT_NEAR(a * lay.view.max.x() + e, lay.width_px, 0.01);
    EXPECT_NEAR(d * lay.view.min.y() + f, lay.height_px, 0.01);
    EXPECT_NEAR(p.doc.child("svg").attribute("width").as_double(), lay.width_px, 0.01);
    // A smaller limit shrinks the scale.
    o.max_size_px = 200.0;
    const auto small = hype::sim::animation_layout_of(h, o);
    EXPECT_NEAR(std::max(small.width_px, small.height_px), 200.0, 1e-9);
    EXPECT_NEAR(small.width_px, 200.0, 1e-9);  // widened to the limit, not to min_width_px
    // A narrow view is widened evenly to min_width_px.
    o = {};
    o.min_width_px = 2000.0;
    o.max_size_px = 3000.0;
    const auto wide = hype::sim::animation_layout_of(h, o);
    EXPECT_NEAR(wide.width_px, 2000.0, 1e-6);
    EXPECT_NEAR(wide.view.min.x() + wide.view.max.x(), lay.view.min.x() + lay.view.max.x(), 1e-6);
    EXPECT_NEAR(wide.height_px, lay.height_px, 1e-6);
}

TEST(Animation, EveryTrafficVehicleIsDrawnWithItsPosesAndTheOnesOutOfViewAreLeftOut) {
    const episode_result& r = real_episode();
    const auto& h = r.history;
    const std::size_t n = h.ego.size();
    std::set<std::int64_t> ids, in_view;
    const auto lay = hype::sim::animation_layout_of(h);
    for (const auto& f : h.traffic)
        for (const auto& a : f) {
            ids.insert(a.id);
            const double rad = 0.5 * std::hypot(a.length, a.width);
            if (a.pose.x + rad >= lay.view.min.x() && a.pose.x - rad <= lay.view.max.x() && a.pose.y + rad >= lay.view.min.y() &&
                a.pose.y - rad <= lay.view.max.y())
                in_view.insert(a.id);
        }
    ASSERT_GT(ids.size(), in_view.size());  // the scene is larger than the view
    ASSERT_GT(in_view.size(), 3u);
    animation_options all;
    all.all_traffic = true;
    for (const bool every : {true, false}) {
        parsed p(animation(r, every ? all : animation_options{}));
        const auto groups = p.doc.select_nodes("//g[@id='traffic']/g[@class='traffic']");
        EXPECT_EQ(groups.size(), every ? ids.size() : in_view.size());
        std::set<std::int64_t> drawn;
        std::size_t moving = 0, coming_or_going = 0;
        for (const auto& g : groups) {
            const std::int64_t id = g.node().attribute("data-id").as_llong();
            drawn.insert(id);
            // Its frames in the history.
            std::vector<std::size_t> frames;
            std::vector<hype::pose2> poses;
            for (std::size_t k = 0; k < n; ++k)
                for (const auto& a : h.traffic[k])
                    if (a.id == id) {
                        frames.push_back(k);
                        poses.push_back(a.pose);
                    }
            ASSERT_FALSE(frames.empty()) << id;
            const pugi::xml_node move = g.node().find_child_by_attribute("animateTransform", "type", "translate");
            if (frames.size() > 1) {
                ASSERT_TRUE(move) << id;
                ++moving;
                const auto values = split(move.attribute("values").as_string(), ';');
                const auto times = split(move.attribute("keyTimes").as_string(), ';');
                ASSERT_EQ(values.size(), frames.back() - frames.front() + 1) << id;
                ASSERT_EQ(times.size(), values.size()) << id;
                EXPECT_EQ(times.front(), "0");
                for (std::size_t i = 0; i < frames.size(); ++i) {
                    const auto [x, y] = xy(values[frames[i] - frames.front()]);
                    EXPECT_NEAR(x, poses[i].x, 0.005 + 1e-9) << id;
                    EXPECT_NEAR(y, poses[i].y, 0.005 + 1e-9) << id;
                }
            }
            const pugi::xml_node shown = g.node().find_child_by_attribute("animate", "attributeName", "visibility");
            const bool whole = frames.front() == 0 && frames.back() == n - 1 && frames.size() == n;
            EXPECT_EQ(static_cast<bool>(shown), !whole) << id;
            if (!whole) ++coming_or_going;
        }
        EXPECT_EQ(drawn, every ? ids : in_view);
        EXPECT_GT(moving, 0u);
        EXPECT_GT(coming_or_going, 0u);
    }
}

TEST(Animation, TheClockCountsTheStepsAndEndsAtTheEpisodesDuration) {
    const episode_result& r = real_episode();
    const auto& h = r.history;
    const std::size_t n = h.ego.size();
    parsed p(animation(r));
    const auto texts = p.doc.select_nodes("//g[@id='clock']/text");
    ASSERT_EQ(texts.size(), n);
    const double duration = static_cast<double>(n - 1) * h.dt;
    EXPECT_EQ(std::string(texts[n - 1].node().text().as_string()), clock_text(n - 1, h.dt));
    EXPECT_NEAR(std::stod(std::string(texts[n - 1].node().text().as_string()).substr(4)), duration, 1e-9);
    const auto ego_times = split(p.one("//animateTransform[@id='ego-move']").attribute("keyTimes").as_string(), ';');
    for (std::size_t k = 0; k < n; ++k) {
        const pugi::xml_node t = texts[k].node();
        EXPECT_EQ(std::string(t.text().as_string()), clock_text(k, h.dt));
        const auto vis = split(t.child("animate").attribute("values").as_string(), ';');
        const auto times = split(t.child("animate").attribute("keyTimes").as_string(), ';');
        // Shown from its frame's time to the next frame's.
        ASSERT_EQ(vis.size(), times.size());
        for (std::size_t i = 0; i < vis.size(); ++i) {
            if (vis[i] == "visible") {
                EXPECT_EQ(times[i], k == 0 ? std::string("0") : ego_times[k]) << k;
            }
            if (vis[i] == "hidden" && i > 0) {
                EXPECT_EQ(times[i], ego_times[k + 1]) << k;
            }
        }
    }
}

TEST(Animation, EachPlanIsShownDuringItsStep) {
    const episode_result& r = real_episode();
    const std::size_t n = r.history.ego.size();
    parsed p(animation(r));
    const auto plans = p.doc.select_nodes("//g[@id='plans']/polyline[@class='plan']");
    ASSERT_EQ(plans.size(), n - 1);
    const auto ego_times = split(p.one("//animateTransform[@id='ego-move']").attribute("keyTimes").as_string(), ';');
    for (std::size_t k = 0; k < plans.size(); ++k) {
        const pugi::xml_node pl = plans[k].node();
        EXPECT_EQ(pl.attribute("data-step").as_ullong(), k);
        const auto pts = points_of(pl);
        ASSERT_EQ(pts.size(), r.plans[k].size());
        for (std::size_t i = 0; i < pts.size(); ++i) {
            EXPECT_NEAR(pts[i].first, r.plans[k][i].x, 0.005 + 1e-9);
            EXPECT_NEAR(pts[i].second, r.plans[k][i].y, 0.005 + 1e-9);
        }
        const auto vis = split(pl.child("animate").attribute("values").as_string(), ';');
        const auto times = split(pl.child("animate").attribute("keyTimes").as_string(), ';');
        if (k == 0) {
            EXPECT_EQ(vis, (std::vector<std::string>{"visible", "hidden"}));
            EXPECT_EQ(times, (std::vector<std::string>{"0", ego_times[1]}));
        } else {
            EXPECT_EQ(vis, (std::vector<std::string>{"hidden", "visible", "hidden"}));
            EXPECT_EQ(times, (std::vector<std::string>{"0", ego_times[k], ego_times[k + 1]}));
        }
        EXPECT_STREQ(pl.attribute("visibility").as_string(), k == 0 ? "visible" : "hidden");
    }
}

TEST(Animation, PlaybackSpeedAndTheEndPauseSetTheDuration) {
    const episode_result& r = real_episode();
    const std::size_t n = r.history.ego.size();
    animation_options o;
    o.speed = 2.0;
    o.end_pause_s = 0.0;
    parsed p(animation(r, o));
    const pugi::xml_node move = p.one("//animateTransform[@id='ego-move']");
    const double dur = std::stod(move.attribute("dur").as_string());
    EXPECT_NEAR(dur, static_cast<double>(n) * r.history.dt / 2.0, 1e-3);  // the last frame lasts a frame
    const auto times = split(move.attribute("keyTimes").as_string(), ';');
    EXPECT_NEAR(std::stod(times.back()) * dur, static_cast<double>(n - 1) * r.history.dt / 2.0, 1e-4);
}

TEST(Animation, TheStillShowsThePlanOfItsStepAndThePathDrivenSoFar) {
    const episode_result& r = real_episode();
    const auto& h = r.history;
    const int k = 12;
    const std::string text = still(r, k);
    parsed p(text);
    EXPECT_EQ(p.count("//animate"), 0u);
    EXPECT_EQ(p.count("//animateTransform"), 0u);
    const pugi::xml_node plan = p.one("//polyline[@class='plan']");
    EXPECT_EQ(plan.attribute("data-step").as_int(), k);
    const auto pts = points_of(plan);
    ASSERT_EQ(pts.size(), r.plans[k].size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
        EXPECT_NEAR(pts[i].first, r.plans[k][i].x, 0.005 + 1e-9);
        EXPECT_NEAR(pts[i].second, r.plans[k][i].y, 0.005 + 1e-9);
    }
    const auto driven = points_of(p.one("//polyline[@id='driven']"));
    ASSERT_EQ(driven.size(), static_cast<std::size_t>(k + 1));
    EXPECT_NEAR(driven.back().first, h.ego[k].x, 0.005 + 1e-9);
    const std::string ego = p.one("//g[@id='ego']").attribute("transform").as_string();
    const std::string at = "translate(" + hype::sim::animation_detail::anim_num(h.ego[k].x) + "," + hype::sim::animation_detail::anim_num(h.ego[k].y) + ")";
    EXPECT_EQ(ego.substr(0, at.size()), at);
    EXPECT_EQ(std::string(p.one("//g[@id='clock']/text").text().as_string()), clock_text(static_cast<std::size_t>(k), h.dt));
    // The traffic of that step (all of it with all_traffic).
    animation_options all;
    all.all_traffic = true;
    parsed q(still(r, k, all));
    EXPECT_EQ(q.count("//g[@class='traffic']"), h.traffic[k].size());
    // The last step has no plan; the first no driven path but its start.
    parsed last(still(r, static_cast<int>(h.ego.size() - 1)));
    EXPECT_EQ(last.count("//polyline[@class='plan']"), 0u);
    EXPECT_EQ(points_of(parsed(still(r, 0)).one("//polyline[@id='driven']")).size(), 1u);
}

// A small hand-made episode: vehicle 7 comes at step 2 and goes after step 4; vehicle 8 is missing at step 2.
episode_result small_episode() {
    episode_result r;
    r.ego_id = 1;
    r.method = "test";
    auto& h = r.history;
    for (int k = 0; k < 6; ++k) {
        h.ego.push_back({static_cast<double>(k), 0.0, 0.0});
        h.ego_speed.push_back(10.0);
        h.ego_accel.push_back(0.0);
        h.expert.push_back({static_cast<double>(k), 0.5, 0.0});
        auto& f = h.traffic.emplace_back();
        if (k >= 2 && k <= 4) f.push_back({7, hype::agent_class::truck, {10.0 + k, 3.5, 0.1}, 9.0, 2.5, 10.0});
        if (k != 2) f.push_back({8, hype::agent_class::car, {-10.0 + k, -3.5, 0.0}, 4.5, 1.8, 10.0});
        if (k < 5) r.plans.push_back({{static_cast<double>(k), 0.0, 0.0}, {k + 3.0, 0.0, 0.0}});
    }
    return r;
}

TEST(Animation, TracksAppearAndDisappearAsTheyStartAndEnd) {
    const episode_result r = small_episode();
    hype::lane_map empty;
    std::ostringstream s;
    hype::sim::write_episode_animation(s, empty, r);
    parsed p(s.str());
    const auto times = split(p.one("//animateTransform[@id='ego-move']").attribute("keyTimes").as_string(), ';');
    ASSERT_EQ(times.size(), 6u);
    const pugi::xml_node v7 = p.one("//g[@data-id='7']");
    EXPECT_STREQ(v7.attribute("visibility").as_string(), "hidden");
    EXPECT_STREQ(v7.attribute("data-class").as_string(), "truck");
    const pugi::xml_node s7 = v7.child("animate");
    EXPECT_EQ(split(s7.attribute("values").as_string(), ';'), (std::vector<std::string>{"hidden", "visible", "hidden"}));
    EXPECT_EQ(split(s7.attribute("keyTimes").as_string(), ';'), (std::vector<std::string>{"0", times[2], times[5]}));
    const auto m7 = split(v7.find_child_by_attribute("animateTransform", "type", "translate").attribute("values").as_string(), ';');
    EXPECT_EQ(m7, (std::vector<std::string>{"12,3.5", "13,3.5", "14,3.5"}));
    const pugi::xml_node v8 = p.one("//g[@data-id='8']");
    EXPECT_FALSE(v8.attribute("visibility"));
    const pugi::xml_node s8 = v8.child("animate");
    EXPECT_EQ(split(s8.attribute("values").as_string(), ';'), (std::vector<std::string>{"visible", "hidden", "visible"}));
    EXPECT_EQ(split(s8.attribute("keyTimes").as_string(), ';'), (std::vector<std::string>{"0", times[2], times[3]}));
    // Through the gap it keeps its pose before it (hidden).
    const auto m8 = split(v8.find_child_by_attribute("animateTransform", "type", "translate").attribute("values").as_string(), ';');
    EXPECT_EQ(m8, (std::vector<std::string>{"-10,-3.5", "-9,-3.5", "-9,-3.5", "-7,-3.5", "-6,-3.5", "-5,-3.5"}));
    // One box shape per size: the ego's (the history's default, the Pacifica's), the truck's and the car's.
    EXPECT_EQ(p.count("//defs/g"), 3u);
    EXPECT_EQ(p.count("//g[@class='traffic']/use"), 2u);
    // The lanes are left out where the map has none, the picture still has its background.
    EXPECT_EQ(p.count("//g[@id='lanes']/svg/polygon"), 0u);
    EXPECT_EQ(p.count("//g[@id='lanes']/svg/rect"), 1u);
}

TEST(Animation, TextIsEscaped) {
    episode_result r = small_episode();
    animation_options o;
    o.scene = "a<b&c";
    r.failed = true;
    r.error = "step 3: \"boom\"";
    std::ostringstream s;
    hype::sim::write_episode_animation(s, hype::lane_map{}, r, o);
    parsed p(s.str());
    const std::string caption = p.one("//g[@id='caption']/text").text().as_string();
    EXPECT_EQ(caption, "a<b&c | ego 1 | test | non-reactive | failed: step 3: \"boom\"");
}

// Runs f and expects a hype::invalid_argument whose message holds `what`.
template <class F>
void expect_error(F&& f, const std::string& what) {
    try {
        f();
        ADD_FAILURE() << "no error; expected one about '" << what << "'";
    } catch (const hype::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}

TEST(Animation, RefusesEpisodesItCannotDraw) {
    const hype::lane_map map;
    std::ostringstream s;
    auto both = [&](const episode_result& r, const std::string& what, const animation_options& o = {}) {
        expect_error([&] { hype::sim::write_episode_animation(s, map, r, o); }, what);
        expect_error([&] { hype::sim::write_episode_still(s, map, r, 0, o); }, what);
    };
    both(episode_result{}, "empty history");
    const episode_result good = small_episode();
    {
        episode_result r = good;
        r.history.traffic.pop_back();
        both(r, "history.traffic has 5 steps, history.ego 6");
    }
    {
        episode_result r = good;
        r.history.expert.push_back({});
        both(r, "history.expert has 7 steps");
    }
    {
        episode_result r = good;
        r.plans.push_back({});
        both(r, "plans has 6 entries, expected one per simulated step (5)");
        r.plans.clear();  // no plans: fine
        EXPECT_NO_THROW(hype::sim::write_episode_animation(s, map, r));
    }
    {
        episode_result r = good;
        r.history.ego[3].y = std::numeric_limits<double>::quiet_NaN();
        both(r, "ego pose at step 3");
    }
    {
        episode_result r = good;
        r.history.expert[2].heading = std::numeric_limits<double>::infinity();
        both(r, "expert pose at step 2");
    }
    {
        episode_result r = good;
        r.plans[4][1].x = std::numeric_limits<double>::quiet_NaN();
        both(r, "plan of step 4");
    }
    {
        episode_result r = good;
        r.history.traffic[1][0].pose.x = std::numeric_limits<double>::quiet_NaN();
        both(r, "traffic vehicle 8 at step 1");
        r = good;
        r.history.traffic[3][1].width = 0.0;
        both(r, "traffic vehicle 8 at step 3");
        r = good;
        r.history.traffic[4].push_back(r.history.traffic[4][0]);
        both(r, "traffic vehicle 7 appears twice at step 4");
    }
    {
        episode_result r = good;
        r.history.dt = 0.0;
        both(r, "history.dt");
    }
    {
        episode_result r;
        r.history.ego.assign(hype::sim::max_animation_steps + 1, hype::pose2{});
        r.history.traffic.resize(r.history.ego.size());
        both(r, "10001 steps, at most 10000");
    }
    {
        episode_result r = good;
        for (int i = 0; i < 5001; ++i) r.history.traffic[0].push_back({100 + i, hype::agent_class::car, {0.0, 0.0, 0.0}, 4.0, 2.0, 0.0});
        both(r, "more than 5000 traffic vehicles");
    }
    {
        animation_options o;
        o.speed = 0.0;
        both(good, "animation_options.speed", o);
        o = {};
        o.pixels_per_meter = std::numeric_limits<double>::quiet_NaN();
        both(good, "animation_options.pixels_per_meter", o);
    }
    expect_error([&] { hype::sim::write_episode_still(s, map, good, 6); }, "step 6 is outside the history's steps [0, 5]");
    expect_error([&] { hype::sim::write_episode_still(s, map, good, -1); }, "step -1 is negative");
    EXPECT_NO_THROW(hype::sim::write_episode_still(s, map, good, 5));
}
#else
TEST(Animation, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
