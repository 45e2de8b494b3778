// Tests of the CommonRoad solution writer (hype/io/commonroad_solution.hpp) and of planning for a
// scenario's planning problem (hype/scene/problem.hpp): the document read back with pugixml, the
// center / rear-axle convention, and the KS feasibility of a real plan checked by an independent replay
// of the KS model (RK4) with the CommonRoad checker's tolerances.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <pugixml.hpp>

#include "hype/core/geometry.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/io/commonroad.hpp"
#include "hype/io/commonroad_solution.hpp"
#include "hype/planner/planner.hpp"
#include "hype/scene/problem.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace {

using ::testing::HasSubstr;

const std::filesystem::path solution_data_dir = std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad";

// ---------------------------------------------------------------------------------------------------
// Reading a solution document back.

/// One <ksState> as written: the six fields as doubles (time as an integer) and the element names.
struct ks_state {
    double x = 0, y = 0, orientation = 0, velocity = 0, steering = 0;
    long long time = 0;
    std::vector<std::string> fields;  ///< the child element names, in document order
};

struct ks_trajectory {
    std::string planning_problem;
    std::vector<ks_state> states;
};

struct solution_doc {
    std::string root;
    std::string benchmark_id;
    bool has_date = false, has_computation_time = false, has_processor_name = false;
    std::string date, computation_time, processor_name;
    std::vector<std::string> children;  ///< names of the root's child elements
    std::vector<ks_trajectory> trajectories;
};

/// The exact double a decimal text reads as (whole text, no whitespace allowed).
double number(const char* text) {
    const std::string_view s(text);
    double v = std::numeric_limits<double>::quiet_NaN();
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    EXPECT_TRUE(ec == std::errc{} && end == s.data() + s.size()) << "not a number: '" << s << "'";
    return v;
}

long long integer(const char* text) {
    const std::string_view s(text);
    long long v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    EXPECT_TRUE(ec == std::errc{} && end == s.data() + s.size()) << "not an integer: '" << s << "'";
    return v;
}

solution_doc parse(const std::string& xml) {
    pugi::xml_document doc;
    const pugi::xml_parse_result r = doc.load_buffer(xml.data(), xml.size());
    EXPECT_TRUE(r) << r.description() << "\n" << xml.substr(0, 400);
    solution_doc out;
    const pugi::xml_node root = doc.document_element();
    out.root = root.name();
    out.benchmark_id = root.attribute("benchmark_id").value();
    if (const auto a = root.attribute("date")) out.has_date = true, out.date = a.value();
    if (const auto a = root.attribute("computation_time")) out.has_computation_time = true, out.computation_time = a.value();
    if (const auto a = root.attribute("processor_name")) out.has_processor_name = true, out.processor_name = a.value();
    for (const pugi::xml_node t : root.children()) {
        out.children.push_back(t.name());
        if (std::string_view(t.name()) != "ksTrajectory") continue;
        ks_trajectory kt;
        kt.planning_problem = t.attribute("planningProblem").value();
        for (const pugi::xml_node s : t.children()) {
            EXPECT_STREQ(s.name(), "ksState");
            ks_state ks;
            for (const pugi::xml_node f : s.children()) ks.fields.push_back(f.name());
            ks.x = number(s.child("x").text().get());
            ks.y = number(s.child("y").text().get());
            ks.orientation = number(s.child("orientation").text().get());
            ks.velocity = number(s.child("velocity").text().get());
            ks.steering = number(s.child("steeringAngle").text().get());
            ks.time = integer(s.child("time").text().get());
            kt.states.push_back(std::move(ks));
        }
        out.trajectories.push_back(std::move(kt));
    }
    return out;
}

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

// ---------------------------------------------------------------------------------------------------
// An independent replay of the CommonRoad KS model (commonroad-vehicle-models, vehicle_dynamics_ks) as the
// drivability checker's feasibility check uses it: state (rear-axle x, y, steering angle, velocity,
// orientation), inputs (steering velocity, acceleration). The inputs of each transition are reconstructed
// as differences of the written values over dt (a conservative choice: the checker searches for the best
// inputs), integrated with RK4 in small substeps, and the next center position and orientation compared.

struct replay_report {
    std::size_t transitions = 0;
    double max_dx = 0, max_dy = 0, max_dpsi = 0;  ///< worst |error| of the replayed next state
    double max_steer_rate = 0;                     ///< worst |reconstructed steering velocity|, rad/s
    double max_abs_steer = 0;                      ///< worst |steering angle|, rad
    double max_abs_accel = 0;                      ///< worst |reconstructed acceleration|, m/s^2
    double max_accel_excess = -std::numeric_limits<double>::infinity();  ///< worst a - a_max v_switch / v above v_switch
    double max_friction = 0;                       ///< worst sqrt(a^2 + (v psi')^2), m/s^2
    double min_v = std::numeric_limits<double>::infinity(), max_v = -std::numeric_limits<double>::infinity();
    std::size_t worst_transition = 0;              ///< index of the transition with the largest position error

    /// Within the checker's tolerances (2e-2 m, 3e-2 rad) and the vehicle's input and state bounds.
    [[nodiscard]] bool feasible(const hype::io::commonroad_vehicle& p) const {
        constexpr double eps = 1e-9;
        return max_dx < 2e-2 && max_dy < 2e-2 && max_dpsi < 3e-2 && max_steer_rate <= p.max_steer_rate + eps &&
               max_abs_steer <= p.max_steer + eps && max_abs_accel <= p.a_max + eps && max_accel_excess <= eps &&
               max_friction <= p.a_max + eps && min_v >= p.v_min && max_v <= p.v_max;
    }
};

std::ostream& operator<<(std::ostream& os, const replay_report& r) {
    return os << r.transitions << " transitions: worst dx " << r.max_dx << " m, dy " << r.max_dy << " m, dpsi " << r.max_dpsi
              << " rad (transition " << r.worst_transition << "); steering rate " << r.max_steer_rate << " rad/s, |steer| "
              << r.max_abs_steer << " rad, |a| " << r.max_abs_accel << " m/s^2, a above the v_switch limit by "
              << r.max_accel_excess << ", friction " << r.max_friction << " m/s^2, v in [" << r.min_v << ", " << r.max_v << "]";
}

/// The angle between two orientations, in [0, pi].
double angle_between(double a, double b) { return std::abs(std::remainder(a - b, 2.0 * std::numbers::pi)); }

replay_report ks_replay(std::span<const ks_state> s, const hype::io::commonroad_vehicle& p, double dt,
                        std::vector<double>* position_errors = nullptr) {
    replay_report r;
    const double L = p.a + p.b;
    for (const ks_state& k : s) {
        r.max_abs_steer = std::max(r.max_abs_steer, std::abs(k.steering));
        r.min_v = std::min(r.min_v, k.velocity);
        r.max_v = std::max(r.max_v, k.velocity);
    }
    for (std::size_t k = 0; k + 1 < s.size(); ++k) {
        const ks_state& s0 = s[k];
        const ks_state& s1 = s[k + 1];
        const double accel = (s1.velocity - s0.velocity) / dt;
        const double steer_rate = (s1.steering - s0.steering) / dt;
        r.max_steer_rate = std::max(r.max_steer_rate, std::abs(steer_rate));
        r.max_abs_accel = std::max(r.max_abs_accel, std::abs(accel));
        if (s0.velocity > p.v_switch) r.max_accel_excess = std::max(r.max_accel_excess, accel - p.a_max * p.v_switch / s0.velocity);
        const double yaw_rate = s0.velocity / L * std::tan(s0.steering);
        r.max_friction = std::max(r.max_friction, std::hypot(accel, s0.velocity * yaw_rate));

        // z = (rear x, rear y, steering, velocity, orientation).
        using z_t = std::array<double, 5>;
        z_t z{s0.x - p.b * std::cos(s0.orientation), s0.y - p.b * std::sin(s0.orientation), s0.steering, s0.velocity, s0.orientation};
        auto f = [&](const z_t& q) {
            return z_t{q[3] * std::cos(q[4]), q[3] * std::sin(q[4]), steer_rate, accel, q[3] / L * std::tan(q[2])};
        };
        constexpr int substeps = 100;
        const double h = dt / substeps;
        for (int i = 0; i < substeps; ++i) {
            auto add = [](const z_t& a, const z_t& b, double w) {
                z_t o;
                for (std::size_t j = 0; j < 5; ++j) o[j] = a[j] + w * b[j];
                return o;
            };
            const z_t k1 = f(z), k2 = f(add(z, k1, h / 2)), k3 = f(add(z, k2, h / 2)), k4 = f(add(z, k3, h));
            for (std::size_t j = 0; j < 5; ++j) z[j] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
        }
        const double cx = z[0] + p.b * std::cos(z[4]), cy = z[1] + p.b * std::sin(z[4]);
        const double dx = std::abs(cx - s1.x), dy = std::abs(cy - s1.y), dpsi = angle_between(z[4], s1.orientation);
        if (position_errors) position_errors->push_back(std::max(dx, dy));
        if (std::max(dx, dy) > std::max(r.max_dx, r.max_dy)) r.worst_transition = k;
        r.max_dx = std::max(r.max_dx, dx);
        r.max_dy = std::max(r.max_dy, dy);
        r.max_dpsi = std::max(r.max_dpsi, dpsi);
        ++r.transitions;
    }
    return r;
}

// ---------------------------------------------------------------------------------------------------
// Plans.

/// hype states from constant requested controls, simulated with `bicycle` (world frame from `start`).
std::vector<hype::ego_state> simulated(const hype::kinematic_bicycle& bicycle, const hype::ego_state& start,
                                       const hype::control& request, std::size_t steps, double dt = 0.1) {
    const std::vector<hype::control> controls(steps, request);
    return hype::simulate(bicycle, start, std::span<const hype::control>(controls), dt);
}

/// The KS states hype's states would be if written as they are (velocity = speed, no slip angle), the
/// naive conversion of a plan made with a bicycle at its rear axle.
std::vector<ks_state> naive_ks(std::span<const hype::ego_state> states) {
    std::vector<ks_state> out;
    for (std::size_t k = 0; k < states.size(); ++k) {
        const hype::ego_state& s = states[k];
        out.push_back({s.x, s.y, s.heading, s.speed, s.steer, static_cast<long long>(k), {}});
    }
    return out;
}

/// A plan for the first planning problem of a bundled scene, as a CommonRoad solution of vehicle `type`.
struct planned_problem {
    hype::scene sc;
    hype::plan_result result;
    hype::io::solution_trajectory trajectory;
    std::string xml;
};

planned_problem plan_problem(const std::filesystem::path& file, int type) {
    planned_problem out;
    out.sc = hype::io::read_commonroad(file);
    EXPECT_FALSE(out.sc.problems.empty()) << file;
    const hype::io::commonroad_vehicle v = hype::io::commonroad_vehicle_parameters(type);
    hype::problem_agent_options ao;
    ao.length = v.length;
    ao.width = v.width;
    const hype::planning_case pc = hype::make_problem_case(out.sc, 0, ao);
    const hype::planning_problem& pp = out.sc.problems.front();
    EXPECT_EQ(pc.ego, out.sc.agents.size() - 1);
    EXPECT_EQ(pc.step, pp.initial.step);
    const hype::route rt = hype::problem_route(out.sc, 0);
    EXPECT_FALSE(rt.empty()) << file;
    hype::planner_config cfg;
    cfg.vehicle = hype::io::commonroad_bicycle(type);
    hype::hype_planner planner(cfg);
    out.result = planner.plan(pc, rt);
    out.trajectory = hype::io::make_solution_trajectory(pp, out.result.plan, pc.ego_frame);
    hype::io::solution_options opt;
    opt.vehicle_type = type;
    out.xml = hype::io::commonroad_solution_xml(out.sc.id, out.sc.format_version, std::span(&out.trajectory, 1), opt, cfg.vehicle);
    return out;
}

// The form ^KS[123]:(JB1|SA1|WX1|SM1|SM2|SM3|MW1|TR1|TR2):[^:]+:(2018b|2020a)$, checked by hand (GCC 12's
// std::regex trips -Wmaybe-uninitialized in the sanitizer build).
bool is_benchmark_id(const std::string& id) {
    std::vector<std::string> parts;
    std::size_t from = 0;
    while (true) {
        const std::size_t colon = id.find(':', from);
        parts.push_back(id.substr(from, colon == std::string::npos ? std::string::npos : colon - from));
        if (colon == std::string::npos) break;
        from = colon + 1;
    }
    if (parts.size() != 4) return false;
    const bool model = parts[0] == "KS1" || parts[0] == "KS2" || parts[0] == "KS3";
    bool cost = false;
    for (const char* c : {"JB1", "SA1", "WX1", "SM1", "SM2", "SM3", "MW1", "TR1", "TR2"}) cost = cost || parts[1] == c;
    return model && cost && !parts[2].empty() && (parts[3] == "2018b" || parts[3] == "2020a");
}

// ---------------------------------------------------------------------------------------------------

TEST(CommonRoadSolution, VehicleParameters) {
    const auto v1 = hype::io::commonroad_vehicle_parameters(1);
    EXPECT_STREQ(v1.name, "FORD_ESCORT");
    EXPECT_EQ(v1.b, 1.50876);
    EXPECT_EQ(v1.v_switch, 4.755);
    const auto v2 = hype::io::commonroad_vehicle_parameters(2);
    EXPECT_STREQ(v2.name, "BMW_320i");
    EXPECT_EQ(v2.length, 4.508);
    EXPECT_EQ(v2.a, 1.156196);
    EXPECT_EQ(v2.max_steer, 1.066);
    const auto v3 = hype::io::commonroad_vehicle_parameters(3);
    EXPECT_STREQ(v3.name, "VW_VANAGON");
    EXPECT_EQ(v3.width, 1.844);
    EXPECT_EQ(v3.v_max, 41.7);
    for (int t : {1, 2, 3}) {
        const auto v = hype::io::commonroad_vehicle_parameters(t);
        EXPECT_EQ(v.type, t);
        EXPECT_EQ(v.max_steer_rate, 0.4);
        EXPECT_EQ(v.a_max, 11.5);
        EXPECT_LT(v.v_min, 0.0);
    }
    for (int bad : {0, 4, -1}) {
        try {
            (void)hype::io::commonroad_vehicle_parameters(bad);
            ADD_FAILURE() << "type " << bad << " accepted";
        } catch (const hype::invalid_argument& e) {
            EXPECT_THAT(e.what(), HasSubstr("vehicle type " + std::to_string(bad)));
        }
    }
    // The problem agent's default box is the solution writer's default vehicle's.
    const hype::problem_agent_options ao;
    EXPECT_EQ(ao.length, v2.length);
    EXPECT_EQ(ao.width, v2.width);
    EXPECT_EQ(hype::io::solution_options{}.vehicle_type, 2);
}

TEST(CommonRoadSolution, BicycleOfAVehicleType) {
    const auto v = hype::io::commonroad_vehicle_parameters(2);
    const hype::kinematic_bicycle_config c = hype::io::commonroad_bicycle(2);
    EXPECT_EQ(c.wheelbase, v.a + v.b);
    EXPECT_EQ(c.rear_to_reference, v.b);
    EXPECT_EQ(c.max_steer, 0.6);       // hype's default is below the vehicle's 1.066
    EXPECT_EQ(c.max_steer_rate, 0.2);  // commonroad_held_steer_rate, below the vehicle's 0.4 and hype's 1 rad/s
    EXPECT_EQ(c.max_speed, 50.0);
    EXPECT_EQ(c.accel_min, -6.0);
    EXPECT_EQ(c.accel_max, 3.0);
    EXPECT_EQ(c.max_jerk, hype::kinematic_bicycle_config{}.max_jerk);

    hype::kinematic_bicycle_config wide;
    wide.max_steer = 1.4;
    wide.max_steer_rate = 3.0;
    wide.max_speed = 80.0;
    wide.accel_min = -20.0;
    wide.accel_max = 15.0;
    const auto c1 = hype::io::commonroad_bicycle(1, wide, 0.4);
    EXPECT_EQ(c1.max_steer, 0.910);
    EXPECT_EQ(c1.max_steer_rate, 0.4);
    EXPECT_EQ(c1.max_speed, 45.8);
    EXPECT_EQ(c1.accel_min, -11.5);
    EXPECT_EQ(c1.accel_max, 11.5);
    EXPECT_NO_THROW(hype::kinematic_bicycle{c1});

    EXPECT_THROW((void)hype::io::commonroad_bicycle(4), hype::invalid_argument);
    hype::kinematic_bicycle_config bad;
    bad.max_jerk = -1.0;
    EXPECT_THROW((void)hype::io::commonroad_bicycle(2, bad), hype::invalid_argument);
}

TEST(CommonRoadSolution, WritesTheDocumentOfTheSchema) {
    const hype::kinematic_bicycle_config vehicle = hype::io::commonroad_bicycle(3);
    const auto v3 = hype::io::commonroad_vehicle_parameters(3);
    // Awkward numbers: they must read back as the same doubles.
    hype::io::solution_trajectory a{17, 5, {}};
    a.states.push_back({1.0 / 3.0, -123456.78901234567, std::numbers::pi - 1e-12, 7.1171, 0.25, 0.0});
    a.states.push_back({1e-20, 2.0 / 3.0, -2.5, 0.1 + 0.2, -0.5, 0.03125});
    a.states.push_back({-0.0, 5e8 + 0.1, 0.0, 0.0, 0.0, -0.3});
    hype::io::solution_trajectory b{3, 0, {{10.0, 20.0, 1.0, 2.0, 0.0, 0.0}}};
    const std::vector<hype::io::solution_trajectory> both{a, b};

    hype::io::solution_options opt;
    opt.vehicle_type = 3;
    opt.cost_function = "WX1";
    opt.computation_time = 0.012;
    opt.date = "2026-12-17T10:00:00";
    opt.processor_name = "test <cpu> & \"co\"";
    const solution_doc d = parse(hype::io::commonroad_solution_xml("USA_Lanker-1_1_T-1", "2020a", both, opt, vehicle));
    EXPECT_EQ(d.root, "CommonRoadSolution");
    EXPECT_EQ(d.benchmark_id, "KS3:WX1:USA_Lanker-1_1_T-1:2020a");
    EXPECT_TRUE(is_benchmark_id(d.benchmark_id)) << d.benchmark_id;
    for (const char* bad : {"KS4:SM1:X:2020a", "KS2:SM1:X", "KS2:XX1:X:2020a", "KS2:SM1::2020a", "KS2:SM1:X:2019a", "KS2:SM1:X:Y:2020a"})
        EXPECT_FALSE(is_benchmark_id(bad)) << bad;
    EXPECT_EQ(d.date, "2026-12-17T10:00:00");
    EXPECT_EQ(number(d.computation_time.c_str()), 0.012);
    EXPECT_EQ(d.processor_name, opt.processor_name);
    EXPECT_EQ(d.children, (std::vector<std::string>{"ksTrajectory", "ksTrajectory"}));
    ASSERT_EQ(d.trajectories.size(), 2u);
    EXPECT_EQ(d.trajectories[0].planning_problem, "17");
    EXPECT_EQ(d.trajectories[1].planning_problem, "3");
    for (std::size_t t = 0; t < 2; ++t) {
        const hype::io::solution_trajectory& in = both[t];
        const ks_trajectory& out = d.trajectories[t];
        ASSERT_EQ(out.states.size(), in.states.size());
        for (std::size_t k = 0; k < in.states.size(); ++k) {
            const ks_state& w = out.states[k];
            const hype::ego_state& s = in.states[k];
            EXPECT_EQ(w.fields, (std::vector<std::string>{"x", "y", "orientation", "velocity", "steeringAngle", "time"}));
            EXPECT_EQ(w.time, in.initial_step + static_cast<long long>(k)) << "consecutive steps from the initial step";
            EXPECT_TRUE(same_bits(w.x, s.x)) << w.x << " " << s.x;
            EXPECT_TRUE(same_bits(w.y, s.y)) << w.y << " " << s.y;
            EXPECT_TRUE(same_bits(w.orientation, s.heading));
            EXPECT_TRUE(same_bits(w.steering, s.steer));
            // The rear axle's speed: speed cos(beta), tan(beta) = b tan(delta) / (a + b).
            const double beta = std::atan(v3.b * std::tan(s.steer) / (v3.a + v3.b));
            EXPECT_NEAR(w.velocity, s.speed * std::cos(beta), 1e-15 * std::max(1.0, s.speed));
        }
    }

    // The optional attributes are left out by default.
    const solution_doc plain = parse(hype::io::commonroad_solution_xml("X", "2018b", std::span(&b, 1), {}, hype::io::commonroad_bicycle(2)));
    EXPECT_EQ(plain.benchmark_id, "KS2:SM1:X:2018b");
    EXPECT_FALSE(plain.has_date);
    EXPECT_FALSE(plain.has_computation_time);
    EXPECT_FALSE(plain.has_processor_name);

    // commonroad_date writes the format the document needs.
    const std::string date = hype::io::commonroad_date(std::chrono::sys_days{std::chrono::year{2026} / 12 / 17} + std::chrono::hours{10} +
                                                       std::chrono::minutes{5} + std::chrono::seconds{9});
    EXPECT_EQ(date, "2026-12-17T10:05:09");
    opt.date = hype::io::commonroad_date(std::chrono::system_clock::now());
    EXPECT_NO_THROW((void)hype::io::commonroad_solution_xml("X", "2018b", std::span(&b, 1), opt, vehicle));
}

TEST(CommonRoadSolution, WritesAFile) {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "hype_commonroad_solution_test";
    std::filesystem::create_directories(dir);
    const hype::io::solution_trajectory t{1, 0, {{0.0, 0.0, 0.0, 1.0, 0.0, 0.0}, {0.1, 0.0, 0.0, 1.0, 0.0, 0.0}}};
    const auto vehicle = hype::io::commonroad_bicycle(2);
    const std::filesystem::path file = dir / "solution.xml";
    hype::io::write_commonroad_solution(file, "S", "2020a", std::span(&t, 1), {}, vehicle);
    std::ifstream in(file, std::ios::binary);
    const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    EXPECT_EQ(text, hype::io::commonroad_solution_xml("S", "2020a", std::span(&t, 1), {}, vehicle));
    EXPECT_THAT(text, ::testing::StartsWith("<?xml version=\"1.0\""));
    try {
        hype::io::write_commonroad_solution(dir / "no such folder" / "s.xml", "S", "2020a", std::span(&t, 1), {}, vehicle);
        ADD_FAILURE() << "wrote into a missing folder";
    } catch (const hype::invalid_argument& e) {
        EXPECT_THAT(e.what(), HasSubstr("s.xml"));
    }
    std::filesystem::remove_all(dir);
}

/// The message of the hype::invalid_argument that `f` throws ("" and a failure if none).
template <class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const hype::invalid_argument& e) {
        return e.what();
    }
    ADD_FAILURE() << "no hype::invalid_argument";
    return "";
}

TEST(CommonRoadSolution, RefusesBadInput) {
    const auto vehicle = hype::io::commonroad_bicycle(2);
    const hype::io::solution_trajectory good{7, 0, {{0.0, 0.0, 0.0, 1.0, 0.0, 0.0}}};
    auto xml = [&](std::vector<hype::io::solution_trajectory> ts, hype::io::solution_options o = {}, std::string id = "S",
                   std::string version = "2020a", hype::kinematic_bicycle_config v = hype::io::commonroad_bicycle(2)) {
        return [=] { (void)hype::io::commonroad_solution_xml(id, version, ts, o, v); };
    };
    EXPECT_NO_THROW(xml({good})());

    hype::io::solution_trajectory nan = good;
    nan.states.push_back({0.1, std::numeric_limits<double>::quiet_NaN(), 0.0, 1.0, 0.0, 0.0});
    EXPECT_THAT(error_of(xml({nan})), HasSubstr("planning problem 7: state 1 (time step 1) has a NaN or infinite field"));
    hype::io::solution_trajectory inf = good;
    inf.states[0].steer = std::numeric_limits<double>::infinity();
    EXPECT_THAT(error_of(xml({inf})), HasSubstr("state 0"));
    hype::io::solution_trajectory empty{7, 0, {}};
    EXPECT_THAT(error_of(xml({empty})), HasSubstr("planning problem 7: the trajectory has no states"));
    EXPECT_THAT(error_of(xml({})), HasSubstr("no trajectories"));
    hype::io::solution_trajectory negative_step = good;
    negative_step.initial_step = -1;
    EXPECT_THAT(error_of(xml({negative_step})), HasSubstr("initial_step -1"));
    hype::io::solution_trajectory negative_id = good;
    negative_id.planning_problem = -3;
    EXPECT_THAT(error_of(xml({negative_id})), HasSubstr("planning problem -3"));
    hype::io::solution_trajectory late = good;
    late.initial_step = std::numeric_limits<int>::max();
    late.states.push_back(good.states[0]);
    EXPECT_THAT(error_of(xml({late})), HasSubstr("range of int"));
    EXPECT_THAT(error_of(xml({good, good})), HasSubstr("planning problem 7: more than one trajectory"));

    hype::io::solution_options o;
    o.vehicle_type = 4;
    EXPECT_THAT(error_of(xml({good}, o, "S", "2020a", vehicle)), HasSubstr("vehicle type 4"));
    o = {};
    o.cost_function = "XY1";
    EXPECT_THAT(error_of(xml({good}, o)), HasSubstr("unknown cost function 'XY1'"));
    o = {};
    o.cost_function = "sm1";
    EXPECT_THAT(error_of(xml({good}, o)), HasSubstr("'sm1'"));
    EXPECT_THAT(error_of(xml({good}, {}, "S", "2019a")), HasSubstr("version '2019a'"));
    EXPECT_THAT(error_of(xml({good}, {}, "S", "")), HasSubstr("version ''"));
    EXPECT_THAT(error_of(xml({good}, {}, "")), HasSubstr("scenario id is empty"));
    EXPECT_THAT(error_of(xml({good}, {}, "A:B")), HasSubstr("scenario id 'A:B'"));
    EXPECT_THAT(error_of(xml({good}, {}, "A\nB")), HasSubstr("control character"));
    o = {};
    o.date = "2026-12-17";
    EXPECT_THAT(error_of(xml({good}, o)), HasSubstr("date '2026-12-17'"));
    o.date = "2026-13-17T10:00:00";
    EXPECT_THAT(error_of(xml({good}, o)), HasSubstr("date '2026-13-17T10:00:00'"));
    o = {};
    o.computation_time = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THAT(error_of(xml({good}, o)), HasSubstr("computation time"));
    o = {};
    o.processor_name = "a\x01";
    EXPECT_THAT(error_of(xml({good}, o)), HasSubstr("processor name"));
    // A bicycle of another geometry than the vehicle type's: hype's default (rear axle, 2.7 m).
    EXPECT_THAT(error_of(xml({good}, {}, "S", "2020a", hype::kinematic_bicycle_config{})),
                HasSubstr("plan with hype::io::commonroad_bicycle(2)"));
    o = {};
    o.vehicle_type = 1;
    EXPECT_THAT(error_of(xml({good}, o, "S", "2020a", vehicle)), HasSubstr("vehicle type 1 (FORD_ESCORT"));
    hype::kinematic_bicycle_config broken = vehicle;
    broken.max_steer = 2.0;
    EXPECT_THAT(error_of(xml({good}, {}, "S", "2020a", broken)), HasSubstr("max_steer"));
}

TEST(CommonRoadSolution, PositionsAtTheCenterAndTheRearAxleSpeed) {
    // A curve made with the bicycle of vehicle type 2 (reference point at the center, b ahead of the rear
    // axle): the steering ramps up at 0.4 rad/s to 0.3 rad and is then held.
    const auto p = hype::io::commonroad_vehicle_parameters(2);
    const hype::kinematic_bicycle bicycle(hype::io::commonroad_bicycle(2, {}, 0.4));
    const std::vector<hype::ego_state> states = simulated(bicycle, {100.0, -50.0, 0.7, 5.0, 0.0, 0.0}, {0.5, 0.3}, 30);
    ASSERT_EQ(states.back().steer, 0.3);
    const hype::io::solution_trajectory t{1, 0, states};
    const solution_doc d = parse(hype::io::commonroad_solution_xml("S", "2020a", std::span(&t, 1), {}, bicycle.config()));
    ASSERT_EQ(d.trajectories.size(), 1u);
    const std::vector<ks_state>& w = d.trajectories[0].states;
    ASSERT_EQ(w.size(), states.size());
    for (std::size_t k = 0; k < w.size(); ++k) {
        // Written x, y are hype's states (the center), as they are.
        EXPECT_TRUE(same_bits(w[k].x, states[k].x)) << k;
        EXPECT_TRUE(same_bits(w[k].y, states[k].y)) << k;
        const double beta = std::atan(p.b * std::tan(states[k].steer) / (p.a + p.b));
        EXPECT_NEAR(w[k].velocity, states[k].speed * std::cos(beta), 1e-14) << k;
        if (k > 0) {
            EXPECT_GT(beta, 0.0);
            EXPECT_LT(w[k].velocity, states[k].speed * (1.0 - 1e-5)) << "the rear axle is slower than the center on a curve";
        }
    }
    // The KS model reproduces every transition: exactly (to the integration's accuracy) where the steering
    // is held, within the checker's tolerances where hype holds what KS ramps.
    std::vector<double> errors;
    const replay_report r = ks_replay(w, p, 0.1, &errors);
    EXPECT_TRUE(r.feasible(p)) << r;
    std::size_t held = 0;
    for (std::size_t k = 0; k + 1 < w.size(); ++k)
        if (w[k].steering == w[k + 1].steering) {
            EXPECT_LT(errors[k], 1e-9) << "transition " << k;
            ++held;
        }
    EXPECT_GT(held, 15u);
    std::printf("curve of vehicle type 2: %s\n", ::testing::PrintToString(r).c_str());
}

TEST(CommonRoadSolution, WorldStatesOfAPlan) {
    const hype::frame2 frame({100.0, -20.0, 3.0});
    hype::trajectory plan;
    plan.states = {{0.0, 0.0, 0.0, 5.0, 0.5, 0.1}, {1.0, 2.0, 0.5, 6.0, -1.0, -0.2}};
    const std::vector<hype::ego_state> w = hype::world_states(plan, frame);
    ASSERT_EQ(w.size(), 2u);
    for (std::size_t k = 0; k < 2; ++k) {
        const hype::pose2 q = frame.to_world(plan.states[k].pose());
        EXPECT_EQ(w[k].pose(), q);
        EXPECT_EQ(w[k].speed, plan.states[k].speed);
        EXPECT_EQ(w[k].accel, plan.states[k].accel);
        EXPECT_EQ(w[k].steer, plan.states[k].steer);
    }
    EXPECT_EQ(w[0].x, 100.0);
    EXPECT_NEAR(w[1].heading, 3.5 - 2.0 * std::numbers::pi, 1e-12) << "wrapped to (-pi, pi]";
    EXPECT_TRUE(hype::world_states({}, frame).empty());
}

TEST(CommonRoadSolution, TheSolutionTrajectoryKeepsTheFilesFirstHeading) {
    // A problem whose initial heading is written as 4 rad (not wrapped): state 0 keeps 4, the others are
    // the plan's states in the world frame, wrapped; id and initial step come from the problem.
    hype::planning_problem pp;
    pp.id = 17;
    pp.initial.step = 6;
    pp.initial.x = 10.0;
    pp.initial.y = 5.0;
    pp.initial.heading = 4.0;
    const hype::frame2 frame(pp.initial.pose());
    hype::trajectory plan;
    plan.states = {{0.0, 0.0, 0.0, 5.0, 0.0, 0.0}, {0.5, 0.0, 0.01, 5.0, 0.0, 0.0}};
    const hype::io::solution_trajectory t = hype::io::make_solution_trajectory(pp, plan, frame);
    EXPECT_EQ(t.planning_problem, 17);
    EXPECT_EQ(t.initial_step, 6);
    ASSERT_EQ(t.states.size(), 2u);
    EXPECT_EQ(t.states[0].heading, 4.0);
    EXPECT_NEAR(t.states[1].heading, 4.01 - 2.0 * std::numbers::pi, 1e-12);
    EXPECT_EQ(t.states[1].pose(), hype::world_states(plan, frame)[1].pose());
    // A plan that does not start at the problem's heading keeps its own.
    plan.states[0].heading = 0.2;
    EXPECT_NEAR(hype::io::make_solution_trajectory(pp, plan, frame).states[0].heading, 4.2 - 2.0 * std::numbers::pi, 1e-12);
}

TEST(CommonRoadSolution, ARealPlanIsKsFeasible) {
    // The first planning problem of every bundled scene, planned by hype with the bicycle of vehicle type 2.
    const auto p = hype::io::commonroad_vehicle_parameters(2);
    std::size_t files = 0;
    for (const auto& file : hype::io::list_commonroad_files(solution_data_dir)) {
        const planned_problem pl = plan_problem(file, 2);
        ++files;
        const hype::planning_problem& pp = pl.sc.problems.front();
        const solution_doc d = parse(pl.xml);
        EXPECT_TRUE(is_benchmark_id(d.benchmark_id)) << d.benchmark_id;
        EXPECT_EQ(d.benchmark_id, "KS2:SM1:" + pl.sc.id + ":" + pl.sc.format_version);
        ASSERT_EQ(d.trajectories.size(), 1u);
        EXPECT_EQ(d.trajectories[0].planning_problem, std::to_string(pp.id));
        const std::vector<ks_state>& w = d.trajectories[0].states;
        ASSERT_EQ(w.size(), 31u) << "3 s at 0.1 s";
        for (std::size_t k = 0; k < w.size(); ++k) EXPECT_EQ(w[k].time, pp.initial.step + static_cast<long long>(k));
        // The first state is the problem's initial state (the checker allows 0.1, and 2.0 for velocity).
        EXPECT_NEAR(w[0].x, pp.initial.x, 1e-9) << file;
        EXPECT_NEAR(w[0].y, pp.initial.y, 1e-9) << file;
        EXPECT_LT(angle_between(w[0].orientation, pp.initial.heading), 1e-9) << file;
        EXPECT_NEAR(w[0].velocity, pp.initial.speed, 1e-9) << file;
        const replay_report r = ks_replay(w, p, pl.sc.dt);
        EXPECT_TRUE(r.feasible(p)) << file << ": " << r;
        std::printf("%s: plan %s, %s\n", file.filename().string().c_str(),
                    pl.result.candidates[pl.result.best].prop.label.c_str(), ::testing::PrintToString(r).c_str());
    }
    EXPECT_EQ(files, 4u);
}

TEST(CommonRoadSolution, ThePlanOfHypesDefaultBicycleFailsTheReplay) {
    // The replay can fail: a sharp turn of hype's default bicycle (rear axle reference, 2.7 m wheelbase,
    // steering rate 1 rad/s) written naively as KS states of vehicle type 2.
    const auto p = hype::io::commonroad_vehicle_parameters(2);
    const hype::kinematic_bicycle bicycle;
    const std::vector<hype::ego_state> states = simulated(bicycle, {0.0, 0.0, 0.0, 8.0, 0.0, 0.0}, {0.0, 0.6}, 20);
    const replay_report r = ks_replay(naive_ks(states), p, 0.1);
    EXPECT_FALSE(r.feasible(p)) << r;
    EXPECT_GT(std::max(r.max_dx, r.max_dy), 2e-2) << r;
    EXPECT_GT(r.max_steer_rate, 0.4 + 1e-6) << r;
    // And the writer refuses that bicycle for a KS file.
    const hype::io::solution_trajectory t{1, 0, states};
    EXPECT_THROW((void)hype::io::commonroad_solution_xml("S", "2020a", std::span(&t, 1), {}, bicycle.config()), hype::invalid_argument);
}

TEST(CommonRoadSolution, SteeringAtTheFullRateLimitsTheSpeed) {
    // hype holds the steering over a step, KS ramps it: a zig-zag at the vehicle's full 0.4 rad/s at 15 m/s
    // leaves the checker's tolerances; at commonroad_bicycle's default 0.2 rad/s it stays within them.
    const auto p = hype::io::commonroad_vehicle_parameters(2);
    auto zig_zag = [&](double cap) {
        hype::kinematic_bicycle_config base;  // 1 rad/s: the cap decides
        const hype::kinematic_bicycle bicycle(hype::io::commonroad_bicycle(2, base, cap));
        hype::io::solution_trajectory t{1, 0, {{0.0, 0.0, 0.0, 15.0, 0.0, 0.0}}};
        for (int k = 0; k < 30; ++k) t.states.push_back(bicycle.step(t.states.back(), {0.0, (k / 3) % 2 ? -0.03 : 0.03}, 0.1));
        const solution_doc d = parse(hype::io::commonroad_solution_xml("S", "2020a", std::span(&t, 1), {}, bicycle.config()));
        return ks_replay(d.trajectories.at(0).states, p, 0.1);
    };
    const replay_report fast = zig_zag(0.4);  // the vehicle's own limit
    EXPECT_NEAR(fast.max_steer_rate, 0.4, 1e-9);
    EXPECT_GT(std::max(fast.max_dx, fast.max_dy), 2e-2) << fast;
    const replay_report slow = zig_zag(hype::io::commonroad_held_steer_rate);
    EXPECT_NEAR(slow.max_steer_rate, 0.2, 1e-9);
    EXPECT_TRUE(slow.feasible(p)) << slow;
    EXPECT_EQ(hype::io::commonroad_bicycle(2).max_steer_rate, hype::io::commonroad_held_steer_rate);
    EXPECT_THROW((void)hype::io::commonroad_bicycle(2, {}, 0.5), hype::invalid_argument);  // above the vehicle's
    EXPECT_THROW((void)hype::io::commonroad_bicycle(2, {}, 0.0), hype::invalid_argument);
}

// ---------------------------------------------------------------------------------------------------
// The agent and route of a planning problem.

/// A scene of two straight lanes side by side (ids 1 and 2, 2 on the left of 1), each followed by a
/// successor (3 after 1, 4 after 2), and a planning problem on lane 1.
hype::scene two_lane_scene() {
    hype::scene sc;
    sc.id = "T";
    sc.dt = 0.1;
    auto add = [&](std::int64_t id, double x0, double x1, double y0) {
        hype::lane l;
        l.id = id;
        l.right = {{x0, y0}, {x1, y0}};
        l.left = {{x0, y0 + 3.5}, {x1, y0 + 3.5}};
        return l;
    };
    hype::lane l1 = add(1, 0, 100, 0), l2 = add(2, 0, 100, 3.5), l3 = add(3, 100, 200, 0), l4 = add(4, 100, 200, 3.5);
    l1.successors = {3};
    l2.successors = {4};
    l1.left_neighbor = {2, true};
    l2.right_neighbor = {1, true};
    l3.left_neighbor = {4, true};
    l4.right_neighbor = {3, true};
    for (hype::lane* l : {&l1, &l2, &l3, &l4}) sc.map.add(std::move(*l));
    hype::agent other;
    other.id = 7;
    other.length = 4.0;
    other.width = 2.0;
    for (int k = 0; k <= 40; ++k) other.track.push_back({k, 30.0 + 0.5 * k, 1.75, 0.0, 5.0});
    sc.agents.push_back(other);
    hype::planning_problem pp;
    pp.id = 7;  // the same id as the agent: the problem's agent must get another
    pp.initial = {5, 10.0, 1.5, 0.1, 4.0};
    sc.problems.push_back(pp);
    return sc;
}

TEST(ProblemAgent, ExtrapolatesTheInitialStateAtConstantVelocity) {
    hype::scene sc = two_lane_scene();
    const std::size_t i = hype::add_problem_agent(sc, 0);
    ASSERT_EQ(i, 1u);
    const hype::agent& a = sc.agents[i];
    EXPECT_NE(a.id, 7);
    EXPECT_EQ(a.id, 8) << "one above the largest id";
    EXPECT_EQ(a.length, 4.508);
    EXPECT_EQ(a.width, 1.610);
    EXPECT_EQ(a.cls, hype::agent_class::car);
    EXPECT_EQ(a.first_step(), -5);
    EXPECT_EQ(a.last_step(), 35);
    EXPECT_TRUE(a.present_at(-5));
    EXPECT_FALSE(a.present_at(-6));
    EXPECT_EQ(a.state_at(-6), nullptr);
    const hype::agent_state& s0 = sc.problems[0].initial;
    EXPECT_EQ(a.state_at(5)->x, s0.x);
    EXPECT_EQ(a.state_at(5)->has_accel, s0.has_accel);
    // 1 s before: 4 m back along the heading 0.1; 3 s after: 12 m ahead.
    const hype::agent_state& h = *a.state_at(-5);
    EXPECT_NEAR(h.x, 10.0 - 4.0 * std::cos(0.1), 1e-12);
    EXPECT_NEAR(h.y, 1.5 - 4.0 * std::sin(0.1), 1e-12);
    const hype::agent_state& f = *a.state_at(35);
    EXPECT_NEAR(f.x, 10.0 + 12.0 * std::cos(0.1), 1e-12);
    EXPECT_NEAR(f.y, 1.5 + 12.0 * std::sin(0.1), 1e-12);
    for (const hype::agent_state& s : a.track) {
        EXPECT_EQ(s.heading, 0.1);
        EXPECT_EQ(s.speed, 4.0);
        if (s.step != 5) {
            EXPECT_TRUE(s.has_accel && s.accel == 0.0);
        }
    }
    // make_case plans for it at the initial step.
    const hype::planning_case pc = hype::make_case(sc, i, 5);
    EXPECT_EQ(pc.history.size(), 11u);
    EXPECT_EQ(pc.future.size(), 30u);
    EXPECT_EQ(pc.current().x, 10.0);
    EXPECT_EQ(pc.others, (std::vector<std::size_t>{0}));

    // A second problem agent gets an id of its own too; the box and the steps are options.
    hype::problem_agent_options o;
    o.history_steps = 2;
    o.future_steps = 0;
    o.length = 5.0;
    o.width = 2.0;
    const std::size_t j = hype::add_problem_agent(sc, 0, o);
    EXPECT_EQ(sc.agents[j].id, 9);
    EXPECT_EQ(sc.agents[j].track.size(), 3u);
    EXPECT_EQ(sc.agents[j].length, 5.0);
    // Without a clash, the problem's id.
    hype::scene sc2 = two_lane_scene();
    sc2.agents.front().id = 3;
    EXPECT_EQ(sc2.agents[hype::add_problem_agent(sc2, 0)].id, 7);

    EXPECT_THROW((void)hype::add_problem_agent(sc, 1), hype::invalid_argument);
    o.width = 0.0;
    EXPECT_THROW((void)hype::add_problem_agent(sc, 0, o), hype::invalid_argument);
}

TEST(ProblemAgent, RouteThroughTheGoalLanesOrStraightOn) {
    hype::scene sc = two_lane_scene();
    // No goal lanes: straight on along the lane of the initial pose.
    const hype::route straight = hype::problem_route(sc, 0);
    EXPECT_EQ(straight.lanes, (std::vector<std::size_t>{*sc.map.find(1), *sc.map.find(3)}));
    // A goal on the left lane's successor: a lane change, then along it.
    sc.problems[0].goal_lanes = {4};
    const hype::route left = hype::problem_route(sc, 0);
    ASSERT_FALSE(left.lanes.empty());
    EXPECT_EQ(left.lanes.front(), *sc.map.find(1));
    EXPECT_EQ(left.lanes.back(), *sc.map.find(4));
    EXPECT_NEAR(left.centerline.back().y(), 3.5 + 1.75, 1e-9);
    // An unreachable goal (behind the ego's lanes): straight on.
    hype::lane back;
    back.id = 9;
    back.right = {{-100, 20}, {-50, 20}};
    back.left = {{-100, 23.5}, {-50, 23.5}};
    sc.map.add(std::move(back));
    sc.problems[0].goal_lanes = {9};
    EXPECT_EQ(hype::problem_route(sc, 0).lanes, straight.lanes);
    EXPECT_THROW((void)hype::problem_route(sc, 3), hype::invalid_argument);

    // The bundled scenes: the route starts at the initial position (it lies on the route's first lane).
    for (const auto& file : hype::io::list_commonroad_files(solution_data_dir)) {
        const hype::scene real = hype::io::read_commonroad(file);
        ASSERT_FALSE(real.problems.empty()) << file;
        const hype::route r = hype::problem_route(real, 0);
        ASSERT_FALSE(r.empty()) << file;
        EXPECT_LT(r.project(real.problems[0].initial.position()).distance, 3.0) << file;
        EXPECT_GT(r.length(), 60.0) << file;
        const auto& goals = real.problems[0].goal_lanes;
        if (!goals.empty()) {
            bool through = false;
            for (std::size_t li : r.lanes) through = through || std::find(goals.begin(), goals.end(), real.map[li].id) != goals.end();
            EXPECT_TRUE(through) << file << ": the route misses the goal lanes";
        }
    }
}

TEST(ProblemAgent, TheReaderRecordsTheFormatVersion) {
    EXPECT_EQ(hype::io::read_commonroad(solution_data_dir / "USA_Lanker-1_1_T-1.xml").format_version, "2018b");
    EXPECT_EQ(hype::io::read_commonroad(solution_data_dir / "USA_Peach-4_8_T-1.xml").format_version, "2020a");
    EXPECT_EQ(hype::scene{}.format_version, "");
}

}  // namespace
