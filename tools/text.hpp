// The tools' text output: one JSON string escape and one RFC 4180 CSV field, shared by every tool.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace hype_tools {

/// `s` as the inside of a JSON string (RFC 8259): a quotation mark and a backslash escaped, every
/// control character as \u00XX (so a message with a newline stays one JSONL line).
inline std::string json_escape(std::string_view s) {
    std::string o;
    o.reserve(s.size());
    for (const char ch : s) {
        const auto u = static_cast<unsigned char>(ch);
        if (ch == '"' || ch == '\\') {
            o += '\\';
            o += ch;
        } else if (u < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(u));
            o += buf;
        } else {
            o += ch;
        }
    }
    return o;
}

/// `s` as one CSV field (RFC 4180): as it is, unless it holds a comma, a quotation mark, a CR or an LF
/// (or `always_quote`), then in quotation marks with each quotation mark doubled.
inline std::string csv_field(std::string_view s, bool always_quote = false) {
    if (!always_quote && s.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(s);
    std::string o = "\"";
    for (const char ch : s) {
        if (ch == '"') o += '"';
        o += ch;
    }
    o += '"';
    return o;
}

}  // namespace hype_tools
