// libFuzzer target: the CommonRoad solution writer's inputs (hype/io/commonroad_solution.hpp
// commonroad_solution_xml): trajectories of any count and length with states of any bits (NaN, inf,
// huge), any planning problem ids and steps, scenario ids and dates of any bytes, each vehicle type.
// Every input must end in a document or in hype::invalid_argument: anything else is a finding.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <hype/core/error.hpp>
#include <hype/io/commonroad_solution.hpp>

#include "fuzz_bytes.hpp"

namespace {

// The fuzzer's bytes as values, and as text of at most `max` bytes.
struct solution_bytes : hype_fuzz::fuzz_bytes {
    std::string text(std::size_t max) {
        const std::size_t k = std::min<std::size_t>(take<std::uint8_t>() % (max + 1), n);
        std::string s(reinterpret_cast<const char*>(p), k);
        p += k;
        n -= k;
        return s;
    }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    solution_bytes in{{data, size}};
    const int type = 1 + in.take<std::uint8_t>() % 3;
    const std::string id = in.take<std::uint8_t>() % 2 ? in.text(40) : "USA_Lanker-1_1_T-1";
    const std::string version = in.take<std::uint8_t>() % 2 ? "2020a" : "2018b";
    hype::io::solution_options options;
    options.vehicle_type = type;
    options.computation_time = in.take<double>();
    options.processor_name = in.take<std::uint8_t>() % 2 ? in.text(16) : "";
    const char* costs[] = {"SM1", "JB1", "XX1"};
    options.cost_function = costs[in.take<std::uint8_t>() % 3];
    options.date = in.take<std::uint8_t>() % 2 ? in.text(24) : "2026-12-24T12:00:00";
    std::vector<hype::io::solution_trajectory> trajectories(in.take<std::uint8_t>() % 4);
    for (auto& t : trajectories) {
        t.planning_problem = in.take<std::int64_t>() % 3;
        t.initial_step = in.take<std::int32_t>();
        t.states.resize(in.take<std::uint8_t>() % 64);
        for (auto& s : t.states) {
            s.x = in.take<double>();
            s.y = in.take<double>();
            s.heading = in.take<double>();
            s.speed = in.take<double>();
            s.accel = in.take<double>();
            s.steer = in.take<double>();
        }
    }
    try {
        const std::string xml = hype::io::commonroad_solution_xml(id, version, trajectories, options, hype::io::commonroad_bicycle(type));
        if (xml.find("<CommonRoadSolution") == std::string::npos) __builtin_trap();
    } catch (const hype::invalid_argument&) {
    }
    return 0;
}
