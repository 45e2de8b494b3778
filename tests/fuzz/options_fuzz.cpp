// libFuzzer target: the values of the tools' options. The first line is a --set KEY=VALUE
// (hype::set_config_field, then planner_config::validate, then a planner built from the configuration);
// every line is also read as a whole number, a number, a comma list and a --shard I/N (tools/numbers.hpp).
// Every input must end in a value, nothing, or hype::invalid_argument; a crash, another exception, a
// large allocation (a validated configuration whose planner does not fit in memory) is a finding.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <hype/core/error.hpp>
#include <hype/experiments/config_fields.hpp>
#include <hype/planner/planner.hpp>

#include "numbers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    const std::string first = text.substr(0, text.find('\n'));
    if (const auto eq = first.find('='); eq != std::string::npos) {
        hype::planner_config cfg;
        try {
            hype::set_config_field(cfg, std::string_view(first).substr(0, eq), std::string_view(first).substr(eq + 1));
            cfg.validate();
            const hype::hype_planner planner(cfg);  // what a validated configuration allocates
            (void)planner;
        } catch (const hype::invalid_argument&) {
        }
    }
    for (std::size_t from = 0; from <= text.size();) {
        const std::size_t nl = text.find('\n', from);
        const std::string line = text.substr(from, nl == std::string::npos ? std::string::npos : nl - from);
        if (const auto w = hype_tools::parse_whole(line, 1, 1000); w && (*w < 1 || *w > 1000)) __builtin_trap();
        if (const auto x = hype_tools::parse_number(line); x && !std::isfinite(*x)) __builtin_trap();
        std::size_t chars = 0;
        for (const std::string& item : hype_tools::comma_items(line)) chars += item.size() + 1;
        if (!line.empty() && chars != line.size() + 1) __builtin_trap();  // the items and their commas are the line
        if (const auto s = hype_tools::parse_shard(line); s && (s->count == 0 || s->index >= s->count)) __builtin_trap();
        if (nl == std::string::npos) break;
        from = nl + 1;
    }
    return 0;
}
