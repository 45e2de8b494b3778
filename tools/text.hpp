// The tools' text output, shared by every tool: one RFC 4180 CSV writer, JSON lines by nlohmann/json
// (Debian's nlohmann-json3-dev), and numbers rounded to the digits a table prints.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <hype/core/error.hpp>

namespace hype_tools {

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

/// A number as a CSV or table cell: `x` formatted by fmt's `spec` (e.g. "{:.4f}").
struct cell {
    std::string text;
    cell(std::string_view spec, double x) : text(fmt::format(fmt::runtime(spec), x)) {}
};

/// A text field written in quotation marks whatever it holds (csv_field's always_quote).
struct quoted {
    std::string_view text;
};

/// A CSV file (RFC 4180) with a header: rows of fields, text quoted where it needs it (csv_field),
/// integers as they are, numbers as cells. A writer without a file drops its rows.
class csv_writer {
public:
    csv_writer() = default;
    /// Writes the header line to `path`; throws hype::invalid_argument naming the file if it cannot.
    csv_writer(const std::filesystem::path& path, std::string_view header) : out_(path), path_(path) {
        if (!out_) throw hype::invalid_argument("cannot write " + path.string());
        out_ << header << '\n';
    }
    [[nodiscard]] explicit operator bool() const { return out_.is_open(); }

    /// One row: each field a string (csv_field), a quoted string, a cell, a bool (1 or 0) or an integer.
    template <class... F>
    void row(const F&... fields) {
        if (!out_.is_open()) return;
        std::string line;
        bool first = true;
        ((line += (first ? "" : ","), first = false, append(line, fields)), ...);
        line += '\n';
        out_ << line;
        if (!out_) throw hype::invalid_argument("cannot write " + path_.string());
    }

private:
    template <class F>
    static void append(std::string& line, const F& f) {
        if constexpr (std::is_same_v<F, cell>) line += f.text;
        else if constexpr (std::is_same_v<F, quoted>) line += csv_field(f.text, true);
        else if constexpr (std::is_same_v<F, bool>) line += f ? '1' : '0';
        else if constexpr (std::is_integral_v<F>) line += fmt::format("{}", f);
        else line += csv_field(std::string_view(f));
    }
    std::ofstream out_;
    std::filesystem::path path_;
};

/// `x` as the number that "{:.<digits>f}" prints, read back: a JSON value with a table's digits (NaN stays
/// NaN, which a JSON line writes as null).
inline double fixed_digits(double x, int digits) { return std::strtod(fmt::format("{:.{}f}", x, digits).c_str(), nullptr); }

/// `x` with `digits` significant digits ("{:.<digits>g}", as an ostream prints a double by default), read back.
inline double significant_digits(double x, int digits) { return std::strtod(fmt::format("{:.{}g}", x, digits).c_str(), nullptr); }

/// A file of JSON lines (one object per line; keys in the order they were set). A writer without a file
/// drops its lines.
class jsonl_writer {
public:
    jsonl_writer() = default;
    /// Opens `path` for writing; throws hype::invalid_argument naming the file if it cannot.
    explicit jsonl_writer(const std::filesystem::path& path) : out_(path), path_(path) {
        if (!out_) throw hype::invalid_argument("cannot write " + path.string());
    }
    [[nodiscard]] explicit operator bool() const { return out_.is_open(); }

    /// One line: `j` compact, with text that is not UTF-8 replaced rather than refused.
    void line(const nlohmann::ordered_json& j) {
        if (!out_.is_open()) return;
        out_ << j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << '\n';
        if (!out_) throw hype::invalid_argument("cannot write " + path_.string());
    }

private:
    std::ofstream out_;
    std::filesystem::path path_;
};

}  // namespace hype_tools
