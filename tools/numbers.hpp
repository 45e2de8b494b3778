// The tools' rules for numbers and lists on a command line, shared by every option that takes one
// (tools/cli.hpp) and fuzzed (tests/fuzz/options_fuzz.cpp). Needs only the standard library.
#pragma once

#include <cmath>
#include <cstddef>
#include <exception>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace hype_tools {

/// `v` as a whole decimal number in [lo, hi] (digits only: no sign, no exponent, no spaces), or nothing.
inline std::optional<unsigned long long> parse_whole(const std::string& v, unsigned long long lo, unsigned long long hi) {
    if (v.empty() || v.size() > 20 || v.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
    unsigned long long n = 0;
    for (const char c : v) {
        const auto d = static_cast<unsigned long long>(c - '0');
        if (n > (std::numeric_limits<unsigned long long>::max() - d) / 10) return std::nullopt;
        n = n * 10 + d;
    }
    if (n < lo || n > hi) return std::nullopt;
    return n;
}

/// The whole of `v` as a finite decimal number, or nothing (empty, trailing characters, NaN, infinite,
/// out of range).
inline std::optional<double> parse_number(const std::string& v) {
    std::size_t used = 0;
    double x = 0.0;
    try {
        x = std::stod(v, &used);
    } catch (const std::exception&) {
        return std::nullopt;
    }
    if (v.empty() || used != v.size() || !std::isfinite(x)) return std::nullopt;
    return x;
}

/// The comma-separated items of a command-line value ("a,b,c": a, b, c); an empty value has none, and an
/// empty item (",," or a trailing comma) is kept as "" for the caller to reject.
inline std::vector<std::string> comma_items(const std::string& v) {
    std::vector<std::string> out;
    if (v.empty()) return out;
    std::size_t from = 0;
    while (true) {
        const auto comma = v.find(',', from);
        out.push_back(v.substr(from, comma == std::string::npos ? std::string::npos : comma - from));
        if (comma == std::string::npos) return out;
        from = comma + 1;
    }
}

/// --shard I/N: this process takes the items (cases, episodes, samples) whose index % N == I.
struct shard_option {
    std::size_t index = 0, count = 1;
    [[nodiscard]] bool mine(std::size_t item) const { return item % count == index; }
};

/// "I/N" as a shard_option with 0 <= I < N <= 100000 (whole numbers, parse_whole), or nothing.
inline std::optional<shard_option> parse_shard(const std::string& v) {
    const auto slash = v.find('/');
    if (slash == std::string::npos) return std::nullopt;
    const auto i = parse_whole(v.substr(0, slash), 0, 99'999);
    const auto n = parse_whole(v.substr(slash + 1), 1, 100'000);
    if (!i || !n || *i >= *n) return std::nullopt;
    return shard_option{static_cast<std::size_t>(*i), static_cast<std::size_t>(*n)};
}

}  // namespace hype_tools
