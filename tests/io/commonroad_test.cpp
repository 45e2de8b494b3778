// Tests of the CommonRoad reader (hype/io/commonroad.hpp): the bundled scenario files with counts and
// values checked against the XML by hand, the optional shared data sets, and malformed documents.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "hype/io/commonroad.hpp"

namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::filesystem::path data_dir = std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad";

std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::size_t count(std::string_view text, std::string_view what) {
    std::size_t n = 0;
    for (std::size_t pos = text.find(what); pos != std::string_view::npos; pos = text.find(what, pos + what.size())) ++n;
    return n;
}

/// The number of elements <name ...> or <name> in the text (not <nameSomething>).
std::size_t count_elements(std::string_view text, std::string_view name) {
    const std::string open = "<" + std::string(name);
    std::size_t n = 0;
    for (std::size_t pos = text.find(open); pos != std::string_view::npos; pos = text.find(open, pos + 1)) {
        const char next = pos + open.size() < text.size() ? text[pos + open.size()] : '\0';
        if (next == ' ' || next == '>' || next == '/' || next == '\n' || next == '\t') ++n;
    }
    return n;
}

/// Every reference of the map names a lane of the map.
void expect_references_resolve(const hype::scene& sc) {
    for (const hype::lane& l : sc.map.lanes()) {
        for (std::int64_t id : l.predecessors) EXPECT_TRUE(sc.map.find(id)) << "lane " << l.id << " predecessor " << id;
        for (std::int64_t id : l.successors) EXPECT_TRUE(sc.map.find(id)) << "lane " << l.id << " successor " << id;
        if (l.left_neighbor.exists()) {
            EXPECT_TRUE(sc.map.find(l.left_neighbor.id)) << "lane " << l.id;
        }
        if (l.right_neighbor.exists()) {
            EXPECT_TRUE(sc.map.find(l.right_neighbor.id)) << "lane " << l.id;
        }
    }
    for (const hype::planning_problem& p : sc.problems)
        for (std::int64_t id : p.goal_lanes) EXPECT_TRUE(sc.map.find(id)) << "goal lane " << id;
}

/// Every track is non-empty and made of consecutive steps; states are finite.
void expect_tracks_consecutive(const hype::scene& sc) {
    for (const hype::agent& a : sc.agents) {
        ASSERT_FALSE(a.track.empty()) << "agent " << a.id;
        for (std::size_t k = 1; k < a.track.size(); ++k)
            EXPECT_EQ(a.track[k].step, a.track[k - 1].step + 1) << "agent " << a.id << " state " << k;
        for (const hype::agent_state& s : a.track) {
            EXPECT_TRUE(std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.heading) && std::isfinite(s.speed));
        }
        EXPECT_GT(a.length, 0.0);
        EXPECT_GT(a.width, 0.0);
    }
}

/// Checks that hold for every CommonRoad file, against counts taken from the XML text.
void expect_consistent_with_text(const hype::scene& sc, const std::string& text) {
    const bool v2018 = text.find("commonRoadVersion=\"2018b\"") != std::string::npos;
    EXPECT_EQ(sc.map.size(), count_elements(text, "lanelet") - count(text, "<lanelet ref="));
    const std::size_t obstacles =
        v2018 ? count_elements(text, "obstacle") : count_elements(text, "dynamicObstacle") + count_elements(text, "staticObstacle");
    EXPECT_EQ(sc.agents.size(), obstacles);
    std::size_t states = 0;
    for (const hype::agent& a : sc.agents) states += a.track.size();
    // Every obstacle has one initial state plus its trajectory states (no static obstacles in these files).
    EXPECT_EQ(states, obstacles + count(text, "<state>"));
    EXPECT_EQ(sc.problems.size(), count_elements(text, "planningProblem"));
    EXPECT_DOUBLE_EQ(sc.dt, 0.1);
    expect_references_resolve(sc);
    expect_tracks_consecutive(sc);
}

// ---------------------------------------------------------------------------------------------------
// The bundled files.

TEST(CommonRoadBundled, ListsTheFourFilesSorted) {
    const auto files = hype::io::list_commonroad_files(data_dir);
    ASSERT_EQ(files.size(), 4u);
    EXPECT_EQ(files[0].filename(), "USA_Lanker-1_1_T-1.xml");
    EXPECT_EQ(files[1].filename(), "USA_Peach-4_8_T-1.xml");
    EXPECT_EQ(files[2].filename(), "USA_US101-3_3_T-1.xml");
    EXPECT_EQ(files[3].filename(), "USA_US101-4_1_T-1.xml");
}

TEST(CommonRoadBundled, EveryFileIsConsistentWithItsText) {
    for (const auto& f : hype::io::list_commonroad_files(data_dir)) {
        SCOPED_TRACE(f.string());
        const hype::scene sc = hype::io::read_commonroad(f);
        EXPECT_EQ(sc.source, f.string());
        EXPECT_EQ(sc.id, f.stem().string());
        expect_consistent_with_text(sc, slurp(f));
    }
}

TEST(CommonRoadBundled, Lankershim2018bCounts) {
    const hype::scene sc = hype::io::read_commonroad(data_dir / "USA_Lanker-1_1_T-1.xml");
    EXPECT_EQ(sc.id, "USA_Lanker-1_1_T-1");
    EXPECT_EQ(sc.map.size(), 91u);
    EXPECT_EQ(sc.agents.size(), 24u);
    EXPECT_EQ(sc.steps(), 41);
    EXPECT_EQ(hype::ego_candidates(sc).size(), 22u);
    // Speed limits: every lanelet has one, 17 at 11.176 m/s and 74 at 13.4112 m/s (25 and 30 mph).
    int slow = 0, fast = 0;
    for (const hype::lane& l : sc.map.lanes()) {
        ASSERT_TRUE(l.speed_limit) << l.id;
        slow += *l.speed_limit == 11.176;
        fast += *l.speed_limit == 13.4112;
        // 2018b has neither line markings nor lanelet types.
        EXPECT_EQ(l.left_marking, hype::line_marking::unknown);
        EXPECT_EQ(l.right_marking, hype::line_marking::unknown);
        EXPECT_TRUE(l.type.empty());
    }
    EXPECT_EQ(slow, 17);
    EXPECT_EQ(fast, 74);
    for (const hype::agent& a : sc.agents) {
        EXPECT_EQ(a.cls, hype::agent_class::car);
        EXPECT_EQ(a.first_step(), 0);
        for (const hype::agent_state& s : a.track) EXPECT_TRUE(s.has_accel);
    }
}

TEST(CommonRoadBundled, LankershimLanelet3419ByHand) {
    const hype::scene sc = hype::io::read_commonroad(data_dir / "USA_Lanker-1_1_T-1.xml");
    const hype::lane& l = sc.map.by_id(3419);
    ASSERT_EQ(l.left.size(), 3u);
    ASSERT_EQ(l.right.size(), 3u);
    EXPECT_EQ(l.left[0], hype::vec2(29.1793, 70.0118));
    EXPECT_EQ(l.left[1], hype::vec2(27.474, 66.4995));
    EXPECT_EQ(l.left[2], hype::vec2(25.7688, 62.9872));
    EXPECT_EQ(l.right[0], hype::vec2(26.4695, 71.4029));
    EXPECT_EQ(l.right[1], hype::vec2(24.7438, 67.9263));
    EXPECT_EQ(l.right[2], hype::vec2(23.0181, 64.4496));
    EXPECT_TRUE(l.predecessors.empty());
    EXPECT_EQ(l.successors, std::vector<std::int64_t>{3432});
    EXPECT_EQ(l.left_neighbor.id, 3464);
    EXPECT_FALSE(l.left_neighbor.same_direction);
    EXPECT_EQ(l.right_neighbor.id, 3422);
    EXPECT_TRUE(l.right_neighbor.same_direction);
    ASSERT_TRUE(l.speed_limit);
    EXPECT_DOUBLE_EQ(*l.speed_limit, 13.4112);
    EXPECT_DOUBLE_EQ(l.center[0].x(), 0.5 * (29.1793 + 26.4695));
    // Its successor 3432 starts where it ends and lists it as predecessor.
    const hype::lane& next = sc.map.by_id(3432);
    EXPECT_EQ(next.left.front(), l.left.back());
    EXPECT_EQ(next.predecessors, std::vector<std::int64_t>{3419});
}

TEST(CommonRoadBundled, LankershimObstacle1213ByHand) {
    const hype::scene sc = hype::io::read_commonroad(data_dir / "USA_Lanker-1_1_T-1.xml");
    const hype::agent* a = sc.find_agent(1213);
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(a->cls, hype::agent_class::car);
    EXPECT_DOUBLE_EQ(a->length, 3.1699);
    EXPECT_DOUBLE_EQ(a->width, 2.0726);
    const hype::agent_state* s0 = a->state_at(0);
    ASSERT_NE(s0, nullptr);
    EXPECT_DOUBLE_EQ(s0->x, 6.6928);
    EXPECT_DOUBLE_EQ(s0->y, 14.2381);
    EXPECT_DOUBLE_EQ(s0->heading, 1.1332);
    EXPECT_DOUBLE_EQ(s0->speed, 9.6378);
    EXPECT_TRUE(s0->has_accel);
    EXPECT_DOUBLE_EQ(s0->accel, 0.31699);
    const hype::agent_state* s2 = a->state_at(2);
    ASSERT_NE(s2, nullptr);
    EXPECT_EQ(s2->step, 2);
    EXPECT_DOUBLE_EQ(s2->x, 7.5626);
    EXPECT_DOUBLE_EQ(s2->y, 15.9603);
    EXPECT_DOUBLE_EQ(s2->heading, 1.1169);
    EXPECT_DOUBLE_EQ(s2->speed, 9.7566);
    EXPECT_DOUBLE_EQ(s2->accel, 1.8562);
}

TEST(CommonRoadBundled, LankershimPlanningProblemByHand) {
    const hype::scene sc = hype::io::read_commonroad(data_dir / "USA_Lanker-1_1_T-1.xml");
    ASSERT_EQ(sc.problems.size(), 1u);
    const hype::planning_problem& p = sc.problems[0];
    EXPECT_EQ(p.id, 1215);
    EXPECT_EQ(p.initial.x, 0.0);
    EXPECT_EQ(p.initial.y, 0.0);
    EXPECT_DOUBLE_EQ(p.initial.speed, 7.1171);
    EXPECT_DOUBLE_EQ(p.initial.heading, 1.1078);
    EXPECT_EQ(p.initial.step, 0);
    EXPECT_FALSE(p.initial.has_accel);
    EXPECT_EQ(p.goal_time_start, 30);
    EXPECT_EQ(p.goal_time_end, 40);
    EXPECT_TRUE(p.goal_lanes.empty());  // the goal is a rectangle, not lanelets
}

TEST(CommonRoadBundled, Peachtree2020aMarkingsSignsAndGoalLanes) {
    const hype::scene sc = hype::io::read_commonroad(data_dir / "USA_Peach-4_8_T-1.xml");
    EXPECT_EQ(sc.map.size(), 79u);
    EXPECT_EQ(sc.agents.size(), 9u);
    EXPECT_EQ(sc.steps(), 61);
    EXPECT_EQ(hype::ego_candidates(sc).size(), 5u);
    // Speed limits come from the R2-1 signs the lanelets reference: 41 at 11.176 m/s, 38 at 15.6464 m/s.
    int slow = 0, fast = 0, left_marked = 0, right_marked = 0, broad_solid = 0;
    for (const hype::lane& l : sc.map.lanes()) {
        ASSERT_TRUE(l.speed_limit) << l.id;
        slow += *l.speed_limit == 11.176;
        fast += *l.speed_limit == 15.6464;
        left_marked += l.left_marking != hype::line_marking::unknown;
        right_marked += l.right_marking != hype::line_marking::unknown;
        broad_solid += l.left_marking == hype::line_marking::broad_solid;
        EXPECT_EQ(l.type, "urban");
    }
    EXPECT_EQ(slow, 41);
    EXPECT_EQ(fast, 38);
    EXPECT_EQ(left_marked, 42);
    EXPECT_EQ(right_marked, 30);
    EXPECT_EQ(broad_solid, 16);

    const hype::lane& l = sc.map.by_id(43349);
    ASSERT_EQ(l.left.size(), 5u);
    EXPECT_EQ(l.left.front(), hype::vec2(5.293104, 81.34366));
    EXPECT_EQ(l.right.front(), hype::vec2(2.560245, 81.504523));
    EXPECT_EQ(l.left_marking, hype::line_marking::broad_solid);
    EXPECT_EQ(l.right_marking, hype::line_marking::solid);  // not the stop line's marking
    EXPECT_EQ(l.successors, std::vector<std::int64_t>{43590});
    EXPECT_EQ(l.left_neighbor.id, 43341);
    EXPECT_FALSE(l.left_neighbor.same_direction);
    EXPECT_EQ(l.right_neighbor.id, 43208);
    EXPECT_TRUE(l.right_neighbor.same_direction);
    EXPECT_DOUBLE_EQ(l.speed_limit.value_or(0.0), 15.6464);

    ASSERT_EQ(sc.problems.size(), 1u);
    const hype::planning_problem& p = sc.problems[0];
    EXPECT_EQ(p.id, 603);
    EXPECT_DOUBLE_EQ(p.initial.heading, 1.5217);
    EXPECT_DOUBLE_EQ(p.initial.speed, 0.012192);
    EXPECT_EQ(p.goal_time_start, 52);
    EXPECT_EQ(p.goal_time_end, 52);
    EXPECT_EQ(p.goal_lanes, (std::vector<std::int64_t>{43616, 43482, 43474, 43478}));
}

TEST(CommonRoadBundled, US101Freeways) {
    const hype::scene a = hype::io::read_commonroad(data_dir / "USA_US101-3_3_T-1.xml");
    EXPECT_EQ(a.map.size(), 12u);
    EXPECT_EQ(a.agents.size(), 12u);
    EXPECT_EQ(a.steps(), 32);
    for (const hype::agent& ag : a.agents)
        for (const hype::agent_state& s : ag.track) EXPECT_FALSE(s.has_accel);  // the file has no accelerations
    for (const hype::lane& l : a.map.lanes()) EXPECT_FALSE(l.speed_limit);
    ASSERT_EQ(a.problems.size(), 1u);
    EXPECT_EQ(a.problems[0].goal_lanes, std::vector<std::int64_t>{31});

    const hype::scene b = hype::io::read_commonroad(data_dir / "USA_US101-4_1_T-1.xml");
    EXPECT_EQ(b.map.size(), 12u);
    EXPECT_EQ(b.agents.size(), 22u);
    EXPECT_EQ(b.steps(), 101);
    for (const hype::lane& l : b.map.lanes()) {
        EXPECT_NE(l.left_marking, hype::line_marking::unknown) << l.id;
        EXPECT_NE(l.right_marking, hype::line_marking::unknown) << l.id;
    }
    const hype::lane& l4 = b.map.by_id(4);
    EXPECT_EQ(l4.left_marking, hype::line_marking::broad_solid);
    EXPECT_EQ(l4.right_marking, hype::line_marking::dashed);
    EXPECT_EQ(l4.left.back(), hype::vec2(49.7713129, -41.6701879));
    EXPECT_EQ(l4.predecessors, std::vector<std::int64_t>{2});
    EXPECT_EQ(l4.right_neighbor.id, 40);
    const hype::agent* o = b.find_agent(373);
    ASSERT_NE(o, nullptr);
    EXPECT_DOUBLE_EQ(o->length, 4.7244);
    EXPECT_DOUBLE_EQ(o->width, 2.1031);
    EXPECT_EQ(o->first_step(), 0);
    EXPECT_EQ(o->last_step(), 7);
    EXPECT_DOUBLE_EQ(o->track[0].x, 20.8465);
    EXPECT_DOUBLE_EQ(o->track[0].y, -38.8751);
    EXPECT_DOUBLE_EQ(o->track[0].heading, -0.74444);
    EXPECT_DOUBLE_EQ(o->track[0].speed, 16.322);
    EXPECT_DOUBLE_EQ(o->track[0].accel, 1.2527);
    EXPECT_DOUBLE_EQ(o->track[7].x, 29.3144);
    EXPECT_DOUBLE_EQ(o->track[7].speed, 16.7762);
}

// ---------------------------------------------------------------------------------------------------
// The optional shared data sets (skipped where they are absent).

/// Rows "| file | bytes | steps | agents | agents lasting | lanelets | ..." of the data set's SOURCE.md.
std::map<std::string, std::vector<long>> source_table(const std::filesystem::path& dir) {
    std::map<std::string, std::vector<long>> rows;
    std::istringstream in(slurp(dir / "SOURCE.md"));
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("| USA_", 0) != 0) continue;
        std::vector<std::string> cells;
        std::istringstream ls(line.substr(1));
        for (std::string c; std::getline(ls, c, '|');) {
            const auto b = c.find_first_not_of(' '), e = c.find_last_not_of(' ');
            cells.push_back(b == std::string::npos ? "" : c.substr(b, e - b + 1));
        }
        if (cells.size() < 6) continue;
        std::vector<long> v;
        for (std::size_t k = 1; k < 6; ++k) v.push_back(std::strtol(cells[k].c_str(), nullptr, 10));
        rows[cells[0]] = v;
    }
    return rows;
}

void check_shared_set(const char* name) {
    const std::filesystem::path dir = std::filesystem::path(HYPE_SHARED_DIR) / "data" / name;
    if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << "shared data set " << dir << " is not present";
    const auto files = hype::io::list_commonroad_files(dir);
    ASSERT_FALSE(files.empty()) << dir;
    const auto table = std::filesystem::exists(dir / "SOURCE.md") ? source_table(dir)
                                                                   : std::map<std::string, std::vector<long>>{};
    int compared = 0;
    for (const auto& f : files) {
        SCOPED_TRACE(f.string());
        const hype::scene sc = hype::io::read_commonroad(f);
        expect_consistent_with_text(sc, slurp(f));
        EXPECT_FALSE(hype::ego_candidates(sc).empty());
        const auto row = table.find(f.filename().string());
        if (row == table.end()) continue;
        ++compared;
        EXPECT_EQ(static_cast<long>(std::filesystem::file_size(f)), row->second[0]);
        EXPECT_EQ(sc.steps(), row->second[1]);
        EXPECT_EQ(static_cast<long>(sc.agents.size()), row->second[2]);
        EXPECT_EQ(static_cast<long>(hype::ego_candidates(sc).size()), row->second[3]);
        EXPECT_EQ(static_cast<long>(sc.map.size()), row->second[4]);
    }
    std::printf("%s: %zu files read, %d compared with SOURCE.md\n", name, files.size(), compared);
}

TEST(CommonRoadShared, EveryNgsimFileReads) { check_shared_set("commonroad-ngsim"); }
TEST(CommonRoadShared, EveryCommonroadIoFileReads) { check_shared_set("commonroad-io-bsd"); }

// ---------------------------------------------------------------------------------------------------
// Small hand-written documents: features and errors.

// Lanelet 1 (x 0..20, y 0..4) -> successor 2 (x 20..40); lanelet 3 (y 4..8) is the left neighbour of 1.
const std::string doc_2018b = R"(<?xml version="1.0" encoding="utf-8"?>
<commonRoad benchmarkID="TEST_2018" commonRoadVersion="2018b" timeStepSize="0.1">
  <lanelet id="1">
    <leftBound>
      <point><x>0</x><y>4</y></point>
      <point><x>10</x><y>4</y></point>
      <point><x>20</x><y>4</y></point>
    </leftBound>
    <rightBound>
      <point><x>0</x><y>0</y></point>
      <point><x>10</x><y>0</y></point>
      <point><x>20</x><y>0</y></point>
    </rightBound>
    <successor ref="2"/>
    <adjacentLeft ref="3" drivingDir="same"/>
    <speedLimit>10</speedLimit>
  </lanelet>
  <lanelet id="2">
    <leftBound><point><x>20</x><y>4</y></point><point><x>40</x><y>4</y></point></leftBound>
    <rightBound><point><x>20</x><y>0</y></point><point><x>40</x><y>0</y></point></rightBound>
    <predecessor ref="1"/>
  </lanelet>
  <lanelet id="3">
    <leftBound><point><x>0</x><y>8</y></point><point><x>20</x><y>8</y></point></leftBound>
    <rightBound><point><x>0</x><y>4</y></point><point><x>20</x><y>4</y></point></rightBound>
    <adjacentRight ref="1" drivingDir="same"/>
  </lanelet>
  <obstacle id="10">
    <role>dynamic</role>
    <type>car</type>
    <shape><rectangle><length>4.5</length><width>2</width></rectangle></shape>
    <initialState>
      <position><point><x>5</x><y>2</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>10</exact></velocity>
      <acceleration><exact>0.5</exact></acceleration>
    </initialState>
    <trajectory>
      <state>
        <position><point><x>6</x><y>2</y></point></position>
        <orientation><exact>0</exact></orientation>
        <time><exact>1</exact></time>
        <velocity><exact>10</exact></velocity>
      </state>
      <state>
        <position><point><x>7</x><y>2</y></point></position>
        <orientation><exact>0</exact></orientation>
        <time><exact>2</exact></time>
        <velocity><exact>10</exact></velocity>
      </state>
    </trajectory>
  </obstacle>
  <obstacle id="11">
    <role>dynamic</role>
    <type>truck</type>
    <shape><rectangle><length>12</length><width>2.5</width></rectangle></shape>
    <initialState>
      <position><point><x>15</x><y>6</y></point></position>
      <orientation><exact>0.1</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>5</exact></velocity>
    </initialState>
  </obstacle>
  <planningProblem id="100">
    <initialState>
      <position><point><x>0</x><y>2</y></point></position>
      <velocity><exact>8</exact></velocity>
      <orientation><exact>0</exact></orientation>
      <yawRate><exact>0</exact></yawRate>
      <slipAngle><exact>0</exact></slipAngle>
      <time><exact>0</exact></time>
    </initialState>
    <goalState>
      <position><lanelet ref="2"/></position>
      <time><intervalStart>20</intervalStart><intervalEnd>30</intervalEnd></time>
    </goalState>
  </planningProblem>
</commonRoad>
)";

// Two lanelets with line markings, types and speed-limit signs; a dynamic and a static obstacle; a
// planning problem with two goal states.
const std::string doc_2020a = R"(<?xml version="1.0" ?>
<commonRoad benchmarkID="TEST_2020" commonRoadVersion="2020a" timeStepSize="0.05">
  <location><geoNameId>0</geoNameId><gpsLatitude>0</gpsLatitude><gpsLongitude>0</gpsLongitude></location>
  <scenarioTags><urban/></scenarioTags>
  <lanelet id="1">
    <leftBound>
      <point><x>0</x><y>3.5</y></point>
      <point><x>50</x><y>3.5</y></point>
      <lineMarking>solid</lineMarking>
    </leftBound>
    <rightBound>
      <point><x>0</x><y>0</y></point>
      <point><x>50</x><y>0</y></point>
      <lineMarking>dashed</lineMarking>
    </rightBound>
    <successor ref="2"/>
    <stopLine><lineMarking>broad_solid</lineMarking></stopLine>
    <laneletType>urban</laneletType>
    <laneletType>mainCarriageWay</laneletType>
    <trafficSignRef ref="500"/>
  </lanelet>
  <lanelet id="2">
    <leftBound>
      <point><x>50</x><y>3.5</y></point>
      <point><x>100</x><y>3.5</y></point>
      <lineMarking>broad_dashed</lineMarking>
    </leftBound>
    <rightBound>
      <point><x>50</x><y>0</y></point>
      <point><x>100</x><y>0</y></point>
      <lineMarking>no_marking</lineMarking>
    </rightBound>
    <predecessor ref="1"/>
    <laneletType>urban</laneletType>
    <trafficSignRef ref="500"/>
    <trafficSignRef ref="501"/>
    <trafficSignRef ref="502"/>
  </lanelet>
  <trafficSign id="500">
    <trafficSignElement><trafficSignID>R2-1</trafficSignID><additionalValue>15.6464</additionalValue></trafficSignElement>
    <virtual>true</virtual>
  </trafficSign>
  <trafficSign id="501">
    <trafficSignElement><trafficSignID>274</trafficSignID><additionalValue>13.89</additionalValue></trafficSignElement>
  </trafficSign>
  <trafficSign id="502">
    <trafficSignElement><trafficSignID>206</trafficSignID></trafficSignElement>
  </trafficSign>
  <dynamicObstacle id="20">
    <type>bus</type>
    <shape><rectangle><length>12</length><width>2.5</width></rectangle></shape>
    <initialState>
      <position><point><x>10</x><y>1.75</y></point></position>
      <orientation><intervalStart>-0.1</intervalStart><intervalEnd>0.3</intervalEnd></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>+4.0</exact></velocity>
      <acceleration><exact> -1e-1 </exact></acceleration>
    </initialState>
    <trajectory>
      <state>
        <position><point><x>10.2</x><y>1.75</y></point></position>
        <orientation><exact>0.1</exact></orientation>
        <time><exact>1</exact></time>
        <velocity><exact>3.99</exact></velocity>
      </state>
      <state>
        <position><point><x>10.4</x><y>1.75</y></point></position>
        <orientation><exact>0.1</exact></orientation>
        <time><exact>2</exact></time>
        <velocity><exact>3.98</exact></velocity>
      </state>
    </trajectory>
  </dynamicObstacle>
  <staticObstacle id="21">
    <type>parkedVehicle</type>
    <shape><circle><radius>1.25</radius></circle></shape>
    <initialState>
      <position><point><x>60</x><y>1</y></point></position>
      <orientation><exact>0.5</exact></orientation>
      <time><exact>0</exact></time>
    </initialState>
  </staticObstacle>
  <planningProblem id="300">
    <initialState>
      <position><point><x>1</x><y>1.75</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>5</exact></velocity>
      <yawRate><exact>0</exact></yawRate>
      <slipAngle><exact>0</exact></slipAngle>
    </initialState>
    <goalState>
      <position><lanelet ref="2"/></position>
      <time><intervalStart>40</intervalStart><intervalEnd>60</intervalEnd></time>
    </goalState>
    <goalState>
      <position><lanelet ref="1"/><lanelet ref="2"/></position>
      <time><intervalStart>70</intervalStart><intervalEnd>80</intervalEnd></time>
    </goalState>
  </planningProblem>
</commonRoad>
)";

/// `text` with the one occurrence of `from` replaced by `to` (a test failure if `from` is not there
/// exactly once, so that no error case silently tests the unmodified document).
std::string edit(const std::string& text, std::string_view from, std::string_view to) {
    const std::size_t pos = text.find(from);
    if (pos == std::string::npos || text.find(from, pos + 1) != std::string::npos) {
        ADD_FAILURE() << "the document does not contain exactly one '" << from << "'";
        return text;
    }
    std::string out = text;
    out.replace(pos, from.size(), to);
    return out;
}

/// The message of the hype::parse_error that parsing `xml` (named "bad.xml") throws; a failure if it
/// throws nothing or something else.
std::string error_of(const std::string& xml) {
    EXPECT_THROW((void)hype::io::parse_commonroad(xml, "bad.xml"), hype::parse_error);
    try {
        (void)hype::io::parse_commonroad(xml, "bad.xml");
    } catch (const hype::parse_error& e) {
        return e.what();
    } catch (const std::exception& e) {
        return std::string("unexpected exception type: ") + e.what();
    }
    return "no exception";
}

/// Expects parsing to fail with a message that starts with the file name and contains every part.
void expect_error(const std::string& xml, std::initializer_list<std::string_view> parts) {
    const std::string msg = error_of(xml);
    EXPECT_THAT(msg, StartsWith("bad.xml: "));
    for (std::string_view p : parts) EXPECT_THAT(msg, HasSubstr(std::string(p)));
}

TEST(CommonRoadDocuments, Small2018bDocument) {
    const hype::scene sc = hype::io::parse_commonroad(doc_2018b, "small.xml");
    EXPECT_EQ(sc.id, "TEST_2018");
    EXPECT_TRUE(sc.source.empty());
    EXPECT_DOUBLE_EQ(sc.dt, 0.1);
    ASSERT_EQ(sc.map.size(), 3u);
    const hype::lane& l1 = sc.map.by_id(1);
    EXPECT_EQ(l1.center, (std::vector<hype::vec2>{{0, 2}, {10, 2}, {20, 2}}));
    EXPECT_DOUBLE_EQ(l1.length(), 20.0);
    EXPECT_EQ(l1.speed_limit, 10.0);
    EXPECT_EQ(l1.left_neighbor.id, 3);
    EXPECT_TRUE(l1.left_neighbor.same_direction);
    EXPECT_FALSE(l1.right_neighbor.exists());
    EXPECT_FALSE(sc.map.by_id(2).speed_limit);
    ASSERT_EQ(sc.agents.size(), 2u);
    const hype::agent& a = sc.agents[0];
    EXPECT_EQ(a.id, 10);
    EXPECT_EQ(a.track.size(), 3u);
    EXPECT_TRUE(a.track[0].has_accel);
    EXPECT_DOUBLE_EQ(a.track[0].accel, 0.5);
    EXPECT_FALSE(a.track[1].has_accel);
    EXPECT_EQ(a.track[2].x, 7.0);
    EXPECT_EQ(sc.agents[1].cls, hype::agent_class::truck);
    EXPECT_EQ(sc.agents[1].track.size(), 1u);  // an obstacle without trajectory: its initial state only
    EXPECT_EQ(sc.steps(), 3);
    ASSERT_EQ(sc.problems.size(), 1u);
    EXPECT_EQ(sc.problems[0].goal_time_start, 20);
    EXPECT_EQ(sc.problems[0].goal_time_end, 30);
    EXPECT_EQ(sc.problems[0].goal_lanes, std::vector<std::int64_t>{2});
    EXPECT_DOUBLE_EQ(sc.problems[0].initial.speed, 8.0);
    // The spatial index is built and answers.
    EXPECT_EQ(sc.map.lanes_containing({5, 2}), std::vector<std::size_t>{0});
}

TEST(CommonRoadDocuments, Small2020aDocument) {
    const hype::scene sc = hype::io::parse_commonroad(doc_2020a, "small.xml");
    EXPECT_EQ(sc.id, "TEST_2020");
    EXPECT_DOUBLE_EQ(sc.dt, 0.05);
    ASSERT_EQ(sc.map.size(), 2u);
    const hype::lane& l1 = sc.map.by_id(1);
    EXPECT_EQ(l1.left_marking, hype::line_marking::solid);
    EXPECT_EQ(l1.right_marking, hype::line_marking::dashed);
    EXPECT_EQ(l1.type, "urban,mainCarriageWay");
    EXPECT_EQ(l1.speed_limit, 15.6464);
    const hype::lane& l2 = sc.map.by_id(2);
    EXPECT_EQ(l2.left_marking, hype::line_marking::broad_dashed);
    EXPECT_EQ(l2.right_marking, hype::line_marking::none);
    EXPECT_EQ(l2.speed_limit, 13.89);  // the lower of the two limits; sign 502 is no speed limit
    ASSERT_EQ(sc.agents.size(), 2u);
    const hype::agent& bus = sc.agents[0];
    EXPECT_EQ(bus.cls, hype::agent_class::bus);
    EXPECT_DOUBLE_EQ(bus.track[0].heading, 0.1);  // midpoint of [-0.1, 0.3]
    EXPECT_DOUBLE_EQ(bus.track[0].speed, 4.0);    // "+4.0"
    EXPECT_DOUBLE_EQ(bus.track[0].accel, -0.1);   // " -1e-1 "
    // The static obstacle: a parked car, circle of radius 1.25 -> 2.5 x 2.5, at rest for steps 0..2.
    const hype::agent& parked = sc.agents[1];
    EXPECT_EQ(parked.id, 21);
    EXPECT_EQ(parked.cls, hype::agent_class::car);
    EXPECT_DOUBLE_EQ(parked.length, 2.5);
    EXPECT_DOUBLE_EQ(parked.width, 2.5);
    ASSERT_EQ(parked.track.size(), 3u);
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(parked.track[k].step, k);
        EXPECT_EQ(parked.track[k].x, 60.0);
        EXPECT_EQ(parked.track[k].y, 1.0);
        EXPECT_EQ(parked.track[k].heading, 0.5);
        EXPECT_EQ(parked.track[k].speed, 0.0);
    }
    // Two goal states: the first time interval, the union of the lanelets in order of appearance.
    ASSERT_EQ(sc.problems.size(), 1u);
    EXPECT_EQ(sc.problems[0].goal_time_start, 40);
    EXPECT_EQ(sc.problems[0].goal_time_end, 60);
    EXPECT_EQ(sc.problems[0].goal_lanes, (std::vector<std::int64_t>{2, 1}));
}

TEST(CommonRoadDocuments, StaticObstacle2018bAndOtherShapes) {
    // A 2018b static obstacle with a polygon shape (bounding extents 4 x 3) and a pedestrian with a circle.
    const std::string statics = R"(<obstacle id="12">
    <role>static</role>
    <type>constructionZone</type>
    <shape><polygon><point><x>-2</x><y>-1</y></point><point><x>2</x><y>-1.5</y></point><point><x>0</x><y>1.5</y></point></polygon></shape>
    <initialState>
      <position><point><x>30</x><y>2</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>1</exact></time>
    </initialState>
  </obstacle>
  <obstacle id="13">
    <role>dynamic</role>
    <type>pedestrian</type>
    <shape><circle><radius>0.3</radius></circle></shape>
    <initialState>
      <position><point><x>30</x><y>-1</y></point></position>
      <orientation><exact>1.5</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>1.2</exact></velocity>
    </initialState>
  </obstacle>
  <planningProblem id="100">)";
    const hype::scene sc = hype::io::parse_commonroad(edit(doc_2018b, "<planningProblem id=\"100\">", statics), "s.xml");
    ASSERT_EQ(sc.agents.size(), 4u);
    const hype::agent& zone = *sc.find_agent(12);
    EXPECT_EQ(zone.cls, hype::agent_class::other);
    EXPECT_DOUBLE_EQ(zone.length, 4.0);
    EXPECT_DOUBLE_EQ(zone.width, 3.0);
    EXPECT_EQ(zone.first_step(), 1);  // from its initial step to the last dynamic step (2)
    EXPECT_EQ(zone.last_step(), 2);
    EXPECT_EQ(zone.state_at(2)->speed, 0.0);
    const hype::agent& walker = *sc.find_agent(13);
    EXPECT_EQ(walker.cls, hype::agent_class::pedestrian);
    EXPECT_DOUBLE_EQ(walker.length, 0.6);
    EXPECT_DOUBLE_EQ(walker.width, 0.6);
    // The names as written and the static role; neither can be an ego, and neither can a static car.
    EXPECT_EQ(zone.type, "constructionZone");
    EXPECT_TRUE(zone.is_static);
    EXPECT_EQ(walker.type, "pedestrian");
    EXPECT_FALSE(walker.is_static);
    EXPECT_FALSE(hype::can_be_ego(zone));
    EXPECT_FALSE(hype::can_be_ego(walker));
    hype::agent parked = zone;
    parked.cls = hype::agent_class::car;
    EXPECT_FALSE(hype::can_be_ego(parked));
    parked.is_static = false;
    EXPECT_TRUE(hype::can_be_ego(parked));
    EXPECT_TRUE(hype::can_be_ego(*sc.find_agent(10)));
}

TEST(CommonRoadDocuments, AgentClasses) {
    const std::pair<const char*, hype::agent_class> cases[] = {
        {"car", hype::agent_class::car},           {"taxi", hype::agent_class::car},
        {"parkedVehicle", hype::agent_class::car}, {"truck", hype::agent_class::truck},
        {"bus", hype::agent_class::bus},           {"motorcycle", hype::agent_class::motorcycle},
        {"bicycle", hype::agent_class::bicycle},   {"pedestrian", hype::agent_class::pedestrian},
        {"priorityVehicle", hype::agent_class::other}, {"train", hype::agent_class::other},
        {"unknown", hype::agent_class::unknown},   {"hovercraft", hype::agent_class::unknown},
    };
    for (const auto& [type, cls] : cases) {
        const std::string xml = edit(doc_2018b, "<type>truck</type>", std::string("<type>") + type + "</type>");
        const hype::scene sc = hype::io::parse_commonroad(xml, "t.xml");
        const hype::agent& a = sc.agents[1];
        EXPECT_EQ(a.cls, cls) << type;
        EXPECT_EQ(a.type, type);
    }
}

TEST(CommonRoadErrors, EmptyAndNotWellFormed) {
    expect_error("", {"empty document"});
    expect_error(" \n\t ", {"empty document"});
    // Truncated in the middle of an element: pugixml's description and where it stopped.
    const std::string truncated = doc_2018b.substr(0, doc_2018b.find("<obstacle id=\"10\">") + 30);
    expect_error(truncated, {"not well-formed XML", "byte offset", "line "});
    expect_error(edit(doc_2018b, "</leftBound>\n    <rightBound>\n      <point><x>0</x><y>0</y></point>", "<rightBound><point><x>0</x><y>0</y></point>"),
                 {"not well-formed XML", "mismatch"});
    expect_error("<commonRoad benchmarkID=\"x\" <lanelet/>", {"not well-formed XML"});
}

TEST(CommonRoadErrors, RootVersionAndAttributes) {
    expect_error("<?xml version=\"1.0\"?>\n<!-- nothing -->\n", {"no root element"});
    expect_error("<scenario commonRoadVersion=\"2018b\"/>", {"root element is <scenario>", "expected <commonRoad>"});
    expect_error(edit(doc_2018b, "commonRoadVersion=\"2018b\"", "commonRoadVersion=\"2017a\""),
                 {"bad.xml: <commonRoad>: unsupported commonRoadVersion '2017a' (supported: 2018b, 2020a)"});
    expect_error(edit(doc_2018b, "commonRoadVersion=\"2018b\"", ""), {"<commonRoad>: missing attribute commonRoadVersion"});
    expect_error(edit(doc_2018b, "benchmarkID=\"TEST_2018\"", ""), {"missing attribute benchmarkID"});
    expect_error(edit(doc_2018b, "timeStepSize=\"0.1\"", "timeStepSize=\"0\""), {"timeStepSize must be positive"});
    expect_error(edit(doc_2018b, "timeStepSize=\"0.1\"", "timeStepSize=\"0.1s\""), {"attribute timeStepSize is not a number: '0.1s'"});
    // Obstacle elements of the other version.
    expect_error(edit(doc_2018b, "commonRoadVersion=\"2018b\"", "commonRoadVersion=\"2020a\""),
                 {"<obstacle> is not an element of format 2020a"});
    expect_error(edit(doc_2020a, "commonRoadVersion=\"2020a\"", "commonRoadVersion=\"2018b\""),
                 {"<dynamicObstacle> is not an element of format 2018b"});
}

TEST(CommonRoadErrors, MissingElements) {
    // A lanelet without rightBound.
    const std::size_t a = doc_2018b.find("<rightBound>"), b = doc_2018b.find("</rightBound>") + 13;
    expect_error(doc_2018b.substr(0, a) + doc_2018b.substr(b), {"lanelet 1: missing <rightBound>"});
    // A point without <y>.
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x>10</x></point>"),
                 {"lanelet 1: leftBound: point 2: missing <y>"});
    // An obstacle without shape, without type, without initial state; a state without time or velocity.
    expect_error(edit(doc_2018b, "<shape><rectangle><length>4.5</length><width>2</width></rectangle></shape>", ""),
                 {"obstacle 10: missing <shape>"});
    expect_error(edit(doc_2018b, "<shape><rectangle><length>4.5</length><width>2</width></rectangle></shape>",
                      "<shape><ellipse/></shape>"),
                 {"obstacle 10: shape: has no <rectangle>, <circle> or <polygon>"});
    expect_error(edit(doc_2018b, "<rectangle><length>4.5</length><width>2</width></rectangle>", "<rectangle><length>4.5</length></rectangle>"),
                 {"obstacle 10: shape: rectangle: missing <width>"});
    expect_error(edit(doc_2018b, "<type>car</type>", ""), {"obstacle 10: missing <type>"});
    expect_error(edit(doc_2018b, "<role>dynamic</role>\n    <type>car</type>", "<type>car</type>"), {"obstacle 10: missing <role>"});
    expect_error(edit(doc_2018b, "<time><exact>2</exact></time>", ""), {"obstacle 10: trajectory: state 2: missing <time>"});
    expect_error(edit(doc_2018b, "<time><exact>2</exact></time>\n        <velocity><exact>10</exact></velocity>", "<time><exact>2</exact></time>"),
                 {"obstacle 10: trajectory: state 2: missing <velocity>"});
    expect_error(edit(doc_2018b, "<orientation><exact>0.1</exact></orientation>", "<orientation><approx>0.1</approx></orientation>"),
                 {"obstacle 11: initialState: orientation: has neither <exact> nor <intervalStart> and <intervalEnd>"});
    expect_error(edit(doc_2018b, "<position><point><x>6</x><y>2</y></point></position>", ""),
                 {"obstacle 10: trajectory: state 1: missing <position>"});
    expect_error(edit(doc_2018b, "<position><point><x>0</x><y>2</y></point></position>", "<position></position>"),
                 {"planningProblem 100: initialState: position: has no <point>"});
    expect_error(edit(doc_2018b, "<lanelet id=\"2\">", "<lanelet>"), {"lanelet: missing attribute id"});
    expect_error(edit(doc_2018b, "<adjacentLeft ref=\"3\" drivingDir=\"same\"/>", "<adjacentLeft ref=\"3\"/>"),
                 {"lanelet 1: adjacentLeft: missing attribute drivingDir"});
    // A signs' speed limit without value.
    expect_error(edit(doc_2020a, "<additionalValue>13.89</additionalValue>", ""),
                 {"trafficSign 501: trafficSignElement 1: missing <additionalValue>"});
}

TEST(CommonRoadErrors, BadNumbers) {
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x>abc</x><y>4</y></point>"),
                 {"lanelet 1: leftBound: point 2: <x> is not a number: 'abc'"});
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x>10m</x><y>4</y></point>"),
                 {"lanelet 1: leftBound: point 2: <x> is not a number: '10m'"});
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x>1 0</x><y>4</y></point>"),
                 {"<x> is not a number: '1 0'"});
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x></x><y>4</y></point>"), {"point 2: <x> is empty"});
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x>+-10</x><y>4</y></point>"),
                 {"<x> is not a number: '+-10'"});
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x>nan</x><y>4</y></point>"),
                 {"lanelet 1: leftBound: point 2: <x> is not finite: 'nan'"});
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x>-inf</x><y>4</y></point>"),
                 {"<x> is not finite: '-inf'"});
    expect_error(edit(doc_2018b, "<point><x>10</x><y>4</y></point>", "<point><x>1e999</x><y>4</y></point>"),
                 {"<x> is out of range: '1e999'"});
    expect_error(edit(doc_2018b, "<velocity><exact>5</exact></velocity>", "<velocity><exact>fast</exact></velocity>"),
                 {"obstacle 11: initialState: velocity: <exact> is not a number: 'fast'"});
    expect_error(edit(doc_2018b, "<speedLimit>10</speedLimit>", "<speedLimit>-10</speedLimit>"), {"lanelet 1: <speedLimit> must be positive"});
    expect_error(edit(doc_2018b, "<time><exact>1</exact></time>", "<time><exact>1.5</exact></time>"),
                 {"obstacle 10: trajectory: state 1: time: must be an integer step >= 0, got 1.5"});
    expect_error(edit(doc_2018b, "<successor ref=\"2\"/>", "<successor ref=\"two\"/>"),
                 {"lanelet 1: successor: attribute ref is not an integer: 'two'"});
    expect_error(edit(doc_2018b, "<lanelet id=\"2\">", "<lanelet id=\"-2\">"), {"attribute id must not be negative"});
    expect_error(edit(doc_2018b, "<length>4.5</length>", "<length>0</length>"), {"obstacle 10: shape: rectangle: length and width must be positive"});
    expect_error(edit(doc_2018b, "<intervalStart>20</intervalStart>", "<intervalStart>35</intervalStart>"),
                 {"planningProblem 100: goalState 1: time: <intervalStart> is greater than <intervalEnd>"});
}

TEST(CommonRoadErrors, InvalidGeometryAndValues) {
    // Bounds with different point counts: lane_map::add's error, with the file and the lanelet.
    expect_error(edit(doc_2018b, "<point><x>10</x><y>0</y></point>", ""),
                 {"lanelet 1: left bound has 3 points, right bound 2"});
    // A bound with a single point.
    expect_error(edit(doc_2018b, "<leftBound><point><x>20</x><y>4</y></point><point><x>40</x><y>4</y></point></leftBound>",
                      "<leftBound><point><x>20</x><y>4</y></point></leftBound>"),
                 {"lanelet 2: a bound has fewer than two points"});
    expect_error(edit(doc_2018b, "<role>dynamic</role>\n    <type>car</type>", "<role>parked</role>\n    <type>car</type>"),
                 {"obstacle 10: <role> must be 'dynamic' or 'static', got 'parked'"});
    expect_error(edit(doc_2018b, "drivingDir=\"same\"/>\n    <speedLimit>", "drivingDir=\"sideways\"/>\n    <speedLimit>"),
                 {"lanelet 1: adjacentLeft: attribute drivingDir must be 'same' or 'opposite', got 'sideways'"});
    expect_error(edit(doc_2020a, "<lineMarking>solid</lineMarking>", "<lineMarking>zigzag</lineMarking>"),
                 {"lanelet 1: leftBound: unknown <lineMarking> 'zigzag'"});
}

TEST(CommonRoadErrors, DuplicatesAndDanglingReferences) {
    expect_error(edit(doc_2018b, "<lanelet id=\"3\">", "<lanelet id=\"2\">"), {"lanelet 2: duplicate lanelet id"});
    expect_error(edit(doc_2018b, "<obstacle id=\"11\">", "<obstacle id=\"10\">"), {"obstacle 10: duplicate obstacle id"});
    expect_error(edit(doc_2020a, "<trafficSign id=\"501\">", "<trafficSign id=\"500\">"), {"trafficSign 500: duplicate trafficSign id"});
    expect_error(edit(doc_2018b, "<successor ref=\"2\"/>", "<successor ref=\"99\"/>"),
                 {"lanelet 1: successor: ref 99 names no lanelet of the file"});
    expect_error(edit(doc_2018b, "<predecessor ref=\"1\"/>", "<predecessor ref=\"99\"/>"),
                 {"lanelet 2: predecessor: ref 99 names no lanelet of the file"});
    expect_error(edit(doc_2018b, "<adjacentLeft ref=\"3\"", "<adjacentLeft ref=\"99\""),
                 {"lanelet 1: adjacentLeft: ref 99 names no lanelet of the file"});
    expect_error(edit(doc_2018b, "<adjacentRight ref=\"1\"", "<adjacentRight ref=\"99\""),
                 {"lanelet 3: adjacentRight: ref 99 names no lanelet of the file"});
    expect_error(edit(doc_2018b, "<position><lanelet ref=\"2\"/></position>", "<position><lanelet ref=\"7\"/></position>"),
                 {"planningProblem 100: goalState 1: position: lanelet: ref 7 names no lanelet of the file"});
    expect_error(edit(doc_2020a, "<trafficSignRef ref=\"502\"/>", "<trafficSignRef ref=\"999\"/>"),
                 {"lanelet 2: trafficSignRef: ref 999 names no trafficSign of the file"});
    const std::size_t pp = doc_2018b.find("<planningProblem"), pe = doc_2018b.find("</planningProblem>") + 18;
    const std::string problem = doc_2018b.substr(pp, pe - pp);
    expect_error(edit(doc_2018b, problem, problem + problem), {"planningProblem 100: duplicate planningProblem id"});
}

// The reader's limits (commonroad_limits): each input below once made the reader allocate without bound,
// or accepted an infinite value, and is now a parse_error naming the element, before any allocation.
TEST(CommonRoadLimits, InputsThatAskForTooMuchAreErrors) {
    // A dynamic obstacle whose one state is at step 1e9, beside a static obstacle: repeating the static
    // pose up to that step would be ~1e9 states (56 GB).
    const std::string far_future = R"(<dynamicObstacle id="22">
    <type>car</type>
    <shape><rectangle><length>4</length><width>2</width></rectangle></shape>
    <initialState>
      <position><point><x>30</x><y>1.75</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>1000000000</exact></time>
      <velocity><exact>1</exact></velocity>
    </initialState>
  </dynamicObstacle>
  <staticObstacle id="21">)";
    // (The message is the limit's, not "out of memory": the check comes before any allocation.)
    expect_error(edit(doc_2020a, "<staticObstacle id=\"21\">", far_future),
                 {"staticObstacle 21: repeating its pose up to step 1000000000", "more than 2000000 agent states"});
    // Values large enough that a midpoint, a diameter or an extent overflows to infinity.
    expect_error(edit(doc_2020a, "<velocity><exact>+4.0</exact></velocity>",
                      "<velocity><intervalStart>1e308</intervalStart><intervalEnd>1.7e308</intervalEnd></velocity>"),
                 {"dynamicObstacle 20: initialState: velocity: <intervalStart> is out of range (magnitude above 1e12): '1e308'"});
    expect_error(edit(doc_2020a, "<circle><radius>1.25</radius></circle>", "<circle><radius>1e308</radius></circle>"),
                 {"staticObstacle 21: shape: circle: <radius> is out of range"});
    expect_error(edit(doc_2020a, "<circle><radius>1.25</radius></circle>", "<circle><radius>600</radius></circle>"),
                 {"staticObstacle 21: shape: circle: length and width must be at most 1000 m"});
    expect_error(edit(doc_2020a, "<position><point><x>60</x><y>1</y></point></position>",
                      "<position><point><x>2e8</x><y>1</y></point></position>"),
                 {"staticObstacle 21: initialState: position: point: is more than 1e8 m from the origin"});
    // A lane centerline at 1e308 (center infinite, length NaN before).
    expect_error(edit(doc_2020a, "<point><x>100</x><y>3.5</y></point>", "<point><x>1.7e308</x><y>3.5</y></point>"),
                 {"lanelet 2: leftBound: point 2: <x> is out of range"});
    expect_error(edit(doc_2020a, "<point><x>100</x><y>3.5</y></point>", "<point><x>1e9</x><y>3.5</y></point>"),
                 {"lanelet 2: leftBound: point 2: is more than 1e8 m from the origin"});
}

// A lane 2e8 m long (the largest extent the limits allow) once asked the lane map's index for 2e7 x 1
// cells of 10 m and more; the index now grows its cells until it fits, and queries still answer.
TEST(CommonRoadLimits, AHugeMapGetsACoarserIndex) {
    std::string xml = edit(doc_2020a, "<point><x>100</x><y>3.5</y></point>", "<point><x>99999999</x><y>3.5</y></point>");
    xml = edit(xml, "<point><x>100</x><y>0</y></point>", "<point><x>99999999</x><y>0</y></point>");
    xml = edit(xml, "<point><x>0</x><y>3.5</y></point>", "<point><x>-99999999</x><y>3.5</y></point>");
    xml = edit(xml, "<point><x>0</x><y>0</y></point>", "<point><x>-99999999</x><y>0</y></point>");
    const hype::scene sc = hype::io::parse_commonroad(xml, "huge.xml");
    const double cell = sc.map.index_cell_size();
    EXPECT_GT(cell, 10.0);
    EXPECT_LE(2e8 / cell, hype::lane_map::max_index_entries);
    const auto near = sc.map.nearest_centerline(hype::vec2{60.0, 1.0}, 10.0);
    ASSERT_TRUE(near.has_value());
    EXPECT_NEAR(near->projection.distance, 0.75, 1e-6);  // the centerline of lane 2 is at y = 1.75
    // The bundled maps keep the 10 m cells.
    for (const auto& f : hype::io::list_commonroad_files(data_dir))
        EXPECT_EQ(hype::io::read_commonroad(f).map.index_cell_size(), 10.0) << f;
}

TEST(CommonRoadErrors, TracksWithGapsOrDisorder) {
    expect_error(edit(doc_2018b, "<time><exact>2</exact></time>", "<time><exact>3</exact></time>"),
                 {"obstacle 10: trajectory: state 2: time 3 leaves a gap after step 1"});
    expect_error(edit(doc_2018b, "<time><exact>2</exact></time>", "<time><exact>1</exact></time>"),
                 {"obstacle 10: trajectory: state 2: time 1 does not increase (previous step 1)"});
    expect_error(edit(doc_2018b, "<time><exact>1</exact></time>", "<time><exact>0</exact></time>"),
                 {"obstacle 10: trajectory: state 1: time 0 does not increase"});
    expect_error(edit(doc_2018b, "<time><exact>1</exact></time>", "<time><exact>-1</exact></time>"),
                 {"obstacle 10: trajectory: state 1: time: must be an integer step >= 0, got -1"});
}

TEST(CommonRoadErrors, Files) {
    const std::filesystem::path missing = data_dir / "no_such_file.xml";
    try {
        (void)hype::io::read_commonroad(missing);
        ADD_FAILURE() << "no exception";
    } catch (const hype::parse_error& e) {
        EXPECT_THAT(e.what(), HasSubstr("no_such_file.xml: cannot open the file"));
    }
    EXPECT_THROW((void)hype::io::read_commonroad(data_dir), hype::parse_error);
    EXPECT_THROW((void)hype::io::list_commonroad_files(data_dir / "USA_Lanker-1_1_T-1.xml"), hype::parse_error);
    EXPECT_THROW((void)hype::io::list_commonroad_files(data_dir / "no_such_dir"), hype::parse_error);
    // A file's errors are named with its path.
    const std::filesystem::path tmp = std::filesystem::temp_directory_path() / "hype_io_test_bad.xml";
    {
        std::ofstream out(tmp, std::ios::binary);
        out << edit(doc_2018b, "<x>10</x><y>4</y>", "<x>10</x><y>four</y>");
    }
    try {
        (void)hype::io::read_commonroad(tmp);
        ADD_FAILURE() << "no exception";
    } catch (const hype::parse_error& e) {
        EXPECT_THAT(e.what(), StartsWith(tmp.string() + ": lanelet 1: leftBound: point 2: <y> is not a number: 'four'"));
    }
    std::filesystem::remove(tmp);
}

}  // namespace
