// The split file of the tools (--split FILE --part NAME; tools/train/split.json): JSON read by
// nlohmann/json. Fuzzed by tests/fuzz/split_fuzz.cpp.
#pragma once

#include <cstddef>
#include <set>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include <hype/core/error.hpp>

namespace hype_tools {

/// The largest split file the tools read: 1 MiB.
inline constexpr std::size_t split_file_max_bytes = std::size_t{1} << 20;

/// The names of list `part` of the text of split file `file` (JSON: {"validation": [names], "train":
/// [names], ...}). Values other than the lists' names are skipped; values nested deeper than a list's
/// names are dropped while parsing, so a deeply nested file builds nothing deep. Throws hype::parse_error
/// naming `file` if the text is over split_file_max_bytes, not JSON, not an object, has no list `part`,
/// or `part` is not a list of strings.
inline std::set<std::string> parse_split(std::string_view text, const std::string& file, const std::string& part) {
    if (text.size() > split_file_max_bytes) throw hype::parse_error("the split file " + file + " is over 1 MiB");
    const std::string bad = file + ": the split file is not valid JSON of the expected form: ";
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text, [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) { return depth <= 2; });
    } catch (const nlohmann::json::exception& e) {
        throw hype::parse_error(bad + e.what());
    }
    if (!j.is_object()) throw hype::parse_error(bad + "not an object of lists of names");
    const auto it = j.find(part);
    if (it == j.end()) throw hype::parse_error("the split file " + file + " has no list '" + part + "'");
    if (!it->is_array()) throw hype::parse_error(bad + "'" + part + "' is not a list of names");
    std::set<std::string> names;
    for (std::size_t i = 0; i < it->size(); ++i) {
        if (!(*it)[i].is_string()) throw hype::parse_error(bad + "entry " + std::to_string(i) + " of '" + part + "' is not a name (a string)");
        names.insert((*it)[i].get<std::string>());
    }
    return names;
}

}  // namespace hype_tools
