// The tools' HTML report (--report DIR): one page, DIR/index.html, with the run, tables whose best values
// are marked, bar charts and figures. Self-contained: CSS in the page, no script, no network, links only
// inside DIR. The charts are SVG files beside it (DIR/charts/), shown with <img>: an HTML4 parser such as
// `xmllint --html` (libxml2 2.9) knows no inline <svg>, and the page must pass it without a word.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include <hype/core/error.hpp>

namespace hype_tools {

/// Which value of a column is best (marked in the table): none, the highest, the lowest.
enum class report_best { none, high, low };

/// A column of a report_table.
struct report_column {
    std::string name;   ///< header text
    std::string title;  ///< tooltip (the title attribute), may be empty
    int digits = 3;     ///< decimals shown (0 to 20)
    report_best best = report_best::none;
};

/// A row of a report_table.
struct report_row {
    std::string label;                          ///< first cell (a method name)
    std::string link;                           ///< relative href of the label ("#worst-hype", "cases/x.svg"); empty: no link
    std::vector<std::optional<double>> values;  ///< one per column; nullopt or NaN shows as an en dash and is never best
    bool reference = false;  ///< a reference, not a contender (the log in the open loop): shown in italics, never best
};

/// A table of numbers, one row per method; in each column with a `best` the best values are marked.
struct report_table {
    std::string caption;
    std::string label_header = "method";
    std::vector<report_column> columns;
    std::vector<report_row> rows;
};

/// Grouped bar chart: one group per site, one bar per series (method) in each group.
struct report_bars {
    std::string title;
    std::vector<std::string> groups;          ///< x axis groups (sites, "all")
    std::vector<std::string> series;          ///< legend entries (methods)
    std::vector<std::vector<double>> values;  ///< [series][group]; NaN: no bar; below lo (or -inf): at lo, above hi (or inf): at hi
    double lo = 0.0, hi = 0.0;                ///< value axis (finite); hi <= lo: 0 to the largest value (at least 1e-9), rounded up to a round number
    int digits = 3;                           ///< decimals of the value printed above each bar (0 to 20)
};

/// A figure of a report: an image with a caption, or a caption only.
struct report_figure {
    std::string caption;
    std::string image;  ///< relative path of an SVG or PNG shown with <img> (may be empty: caption and link only)
    std::string link;   ///< relative href around the image/caption (e.g. an SVG animation); empty: the image itself
};

/// A file of the report beside index.html: its path relative to the report's folder, and its text.
struct report_file {
    std::string path;
    std::string text;
};

/// `s` as HTML (or XML) text or attribute value: &, <, >, " and ' as character references; a byte that is
/// not part of UTF-8, and a control character other than tab, LF and CR, as U+FFFD (so the page stays
/// valid whatever it is given).
inline std::string html_escape(std::string_view s) {
    std::string o;
    o.reserve(s.size() + s.size() / 8);
    const auto byte = [&](std::size_t i) { return i < s.size() ? static_cast<unsigned char>(s[i]) : 0u; };
    const auto trail = [&](std::size_t i, unsigned lo = 0x80, unsigned hi = 0xBF) { return byte(i) >= lo && byte(i) <= hi; };
    for (std::size_t i = 0; i < s.size();) {
        const unsigned c = byte(i);
        std::size_t n = 0;  // bytes of the UTF-8 sequence at i; 0: not UTF-8, or a control character
        switch (c) {
            case '&': o += "&amp;"; ++i; continue;
            case '<': o += "&lt;"; ++i; continue;
            case '>': o += "&gt;"; ++i; continue;
            case '"': o += "&quot;"; ++i; continue;
            case '\'': o += "&#39;"; ++i; continue;
            default: break;
        }
        if (c < 0x80) n = (c >= 0x20 && c != 0x7F) || c == '\t' || c == '\n' || c == '\r' ? 1 : 0;
        else if (c == 0xC2) n = trail(i + 1, 0xA0) ? 2 : 0;  // U+0080 to U+009F are C1 control characters
        else if (c > 0xC2 && c <= 0xDF) n = trail(i + 1) ? 2 : 0;
        else if (c >= 0xE0 && c <= 0xEF) n = trail(i + 1, c == 0xE0 ? 0xA0 : 0x80, c == 0xED ? 0x9F : 0xBF) && trail(i + 2) ? 3 : 0;
        else if (c >= 0xF0 && c <= 0xF4)
            n = trail(i + 1, c == 0xF0 ? 0x90 : 0x80, c == 0xF4 ? 0x8F : 0xBF) && trail(i + 2) && trail(i + 3) ? 4 : 0;
        if (n == 0) o += "&#65533;";
        else o.append(s.substr(i, n));
        i += std::max<std::size_t>(n, 1);
    }
    return o;
}

/// `x` with `digits` decimals ("{:.{}f}"), without the sign of a value that rounds to zero ("0.000",
/// not "-0.000"). `x` is finite.
inline std::string report_fixed(double x, int digits) {
    std::string t = fmt::format("{:.{}f}", x, digits);
    if (t.front() == '-' && t.find_first_not_of("-0.") == std::string::npos) t.erase(0, 1);
    return t;
}

/// An id fit for heading()/links from any text: lower case, runs of other characters replaced by '-'.
/// Letters, digits and '_' are kept (ASCII); no '-' at either end; "section" for a text with none of them.
inline std::string report_id(std::string_view text) {
    std::string id;
    for (const char ch : text) {
        const char lower = ch >= 'A' && ch <= 'Z' ? static_cast<char>(ch - 'A' + 'a') : ch;
        if ((lower >= 'a' && lower <= 'z') || (lower >= '0' && lower <= '9') || lower == '_') id += lower;
        else if (!id.empty() && id.back() != '-') id += '-';
    }
    if (!id.empty() && id.back() == '-') id.pop_back();
    return id.empty() ? "section" : id;
}

/// Throws hype::invalid_argument unless `link` is a relative reference inside the report's folder: not
/// empty; no scheme ("https:", "data:", "javascript:", "file:", "c:"); not absolute ("/x", "//host"); no
/// ".." path segment (nor "%2e%2e"); no backslash, control character or space at either end. "#id" (a
/// place in the page) only where `fragment_ok`. `what` names the link in the message.
inline void require_report_link(std::string_view link, std::string_view what, bool fragment_ok = true) {
    const auto refuse = [&](std::string_view why) {
        throw hype::invalid_argument(fmt::format("report: {} \"{}\" {}; the report links only inside its folder", what, link, why));
    };
    if (link.empty()) refuse("is empty");
    if (link.front() == ' ' || link.back() == ' ') refuse("starts or ends with a space");
    for (const char ch : link)
        if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7F || ch == '\\') refuse("holds a backslash or a control character");
    if (link.front() == '#') {
        if (!fragment_ok) refuse("is a place in the page, not a file");
        return;
    }
    if (link.front() == '/') refuse("is absolute");
    if (link.find("://") != std::string_view::npos) refuse("has a scheme");
    // A scheme: a letter, then letters, digits, '+', '-' or '.', then ':' (the URL standard's rule).
    const std::size_t colon = link.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789+-.");
    const bool alpha = (link.front() >= 'a' && link.front() <= 'z') || (link.front() >= 'A' && link.front() <= 'Z');
    if (alpha && colon != std::string_view::npos && link[colon] == ':') refuse("has a scheme");
    const std::string_view path = link.substr(0, link.find_first_of("?#"));
    for (std::size_t b = 0; b <= path.size();) {
        std::size_t e = path.find('/', b);
        if (e == std::string_view::npos) e = path.size();
        std::string segment;  // "%2e" is a '.' to a browser
        for (std::size_t k = b; k < e; ++k) {
            const bool dot = path[k] == '%' && k + 2 < e && path[k + 1] == '2' && (path[k + 2] == 'e' || path[k + 2] == 'E');
            segment += dot ? '.' : path[k];
            if (dot) k += 2;
        }
        if (segment == "..") refuse("goes up a folder (\"..\")");
        b = e + 1;
    }
}

/// argv as one line a POSIX shell would read back (arguments quoted with '' when they need it).
inline std::string shell_command_line(int argc, const char* const* argv) {
    std::string line;
    for (int i = 0; argv != nullptr && i < argc && argv[i] != nullptr; ++i) {
        const std::string_view a = argv[i];
        if (i > 0) line += ' ';
        const bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                             "0123456789_@%+=:,./-") == std::string_view::npos;
        if (plain) {
            line += a;
            continue;
        }
        line += '\'';
        for (const char ch : a) line += ch == '\'' ? std::string_view("'\\''") : std::string_view(&ch, 1);
        line += '\'';
    }
    return line;
}

/// `t` (seconds since 1970, UTC) as ISO 8601: 2026-12-24T23:40:00Z.
inline std::string utc_iso8601(std::time_t t) {
    std::tm tm{};
    if (gmtime_r(&t, &tm) == nullptr) throw hype::invalid_argument(fmt::format("utc_iso8601: {} is no time", static_cast<long long>(t)));
    return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec);
}

/// Now, UTC, as ISO 8601 (2026-12-24T23:40:00Z).
inline std::string utc_now_iso8601() { return utc_iso8601(std::time(nullptr)); }

/// The line a tool prints once its report is written: where, how long the writing took and how long the
/// run before it (the tools keep the first under a tenth of the second; docs/evaluation.md).
inline void print_report_written(const std::filesystem::path& dir, std::chrono::steady_clock::time_point run_start,
                                 std::chrono::steady_clock::time_point report_start) {
    const auto now = std::chrono::steady_clock::now();
    fmt::print("\nreport written to {} in {:.2f} s (the run took {:.2f} s)\n", (dir / "index.html").string(),
               std::chrono::duration<double>(now - report_start).count(), std::chrono::duration<double>(report_start - run_start).count());
}

/// Helpers of the report writer (not for the tools).
namespace report_detail {

/// Throws hype::invalid_argument unless `digits` is 0 to 20; `what` names it in the message.
inline void require_digits(int digits, std::string_view what) {
    if (digits < 0 || digits > 20) throw hype::invalid_argument(fmt::format("report: {} must be 0 to 20 decimals, got {}", what, digits));
}

/// A table cell's text (escaped): the number with `digits` decimals; an en dash for none or NaN; infinity signs.
inline std::string cell_text(std::optional<double> v, int digits) {
    if (!v || std::isnan(*v)) return "&#8211;";
    if (std::isinf(*v)) return *v > 0 ? "&#8734;" : "&#8722;&#8734;";
    return report_fixed(*v, digits);
}

/// A column's name for its header (escaped): it may wrap at spaces, never at a hyphen ("at-fault").
inline std::string header_text(std::string_view name) {
    std::string o;
    for (std::size_t b = 0; b <= name.size();) {
        const std::size_t e = std::min(name.find(' ', b), name.size());
        const std::string word = html_escape(name.substr(b, e - b));
        o += (b > 0 ? " " : "") + (word.find('-') == std::string::npos ? word : "<span class=\"nobreak\">" + word + "</span>");
        b = e + 1;
    }
    return o;
}

/// An SVG coordinate: one decimal; 0 for what is not finite (never "nan" or "inf" in a file).
inline std::string num(double x) { return std::isfinite(x) ? report_fixed(x, 1) : std::string("0"); }

/// The number of characters (UTF-8 code points) of `s`.
inline std::size_t chars(std::string_view s) {
    return static_cast<std::size_t>(std::count_if(s.begin(), s.end(), [](char ch) { return (static_cast<unsigned char>(ch) & 0xC0) != 0x80; }));
}

/// `s` cut to at most `n` characters (at least 2), an ellipsis at the end where it was cut; escaped.
inline std::string shortened(std::string_view s, std::size_t n) {
    n = std::max<std::size_t>(n, 2);
    if (chars(s) <= n) return html_escape(s);
    std::size_t kept = 0, end = 0;
    for (; end < s.size(); ++end)
        if ((static_cast<unsigned char>(s[end]) & 0xC0) != 0x80 && kept++ == n - 1) break;
    return html_escape(s.substr(0, end)) + "&#8230;";
}

/// A value printed in a chart (escaped): `digits` decimals, or 3 significant digits when that is long.
inline std::string chart_value(double v, int digits) {
    if (std::isinf(v)) return v > 0 ? "&#8734;" : "&#8722;&#8734;";
    std::string t = report_fixed(v, digits);
    return t.size() > 10 ? fmt::format("{:.3g}", v) : t;
}

/// Characters of a label the width estimate counts: "&#8734;" is one.
inline std::size_t label_chars(std::string_view escaped) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < escaped.size(); ++i, ++n)
        if (escaped[i] == '&') i = std::min(escaped.find(';', i), escaped.size() - 1);
    return n;
}

/// The estimated width in px of `n` characters of a sans-serif font of `size` px (generous: DejaVu Sans).
inline double text_width(std::size_t n, double size) { return 0.62 * size * static_cast<double>(n); }

/// The colour of series `i` in a chart: the Okabe-Ito palette (colour-blind safe), cycling.
inline const char* colour(std::size_t i) {
    static constexpr const char* palette[] = {"#0072B2", "#E69F00", "#009E73", "#D55E00", "#56B4E9", "#CC79A7", "#F0E442", "#000000"};
    return palette[i % std::size(palette)];
}

/// The fill of series `i`: its colour, striped (one way, then the other) once the palette has cycled.
inline std::string fill(std::size_t i) { return i < 8 || (i / 8) % 3 == 0 ? std::string(colour(i)) : fmt::format("url(#s{})", i); }

/// The value axis of a chart: lo, hi (lo < hi, both finite). Without one (hi <= lo): 0 to the largest
/// finite value rounded up to 4 round steps (1, 2, 2.5, 3, 4 or 5 times a power of ten), at
/// least 1e-9; 0 to 1 when no value is above 0.
inline std::pair<double, double> value_axis(const report_bars& b) {
    if (b.hi > b.lo) return {b.lo, b.hi};
    double top = 0;
    for (const auto& s : b.values)
        for (const double v : s)
            if (std::isfinite(v)) top = std::max(top, v);
    if (!(top > 0)) return {0.0, 1.0};
    top = std::max(top, 1e-9);
    const double power = std::pow(10.0, std::floor(std::log10(top / 4)));
    for (const double m : {1.0, 2.0, 2.5, 3.0, 4.0, 5.0, 10.0})
        if (4 * m * power >= top * (1 - 1e-12) && std::isfinite(4 * m * power)) return {0.0, 4 * m * power};
    return {0.0, top};  // near the largest double
}

/// Where `v` stands between lo and hi: 0 to 1, clamped (NaN-free whatever the numbers).
inline double fraction(double v, double lo, double hi) {
    const double span = hi / 2 - lo / 2, f = (std::clamp(v, lo, hi) / 2 - lo / 2) / span;
    return span > 0 && std::isfinite(f) ? std::clamp(f, 0.0, 1.0) : 0.0;
}

/// The decimals the axis ticks need: the fewest that print each tick as it is (at most 20).
inline int tick_digits(const std::vector<double>& ticks, double lo, double hi) {
    for (int d = 0; d < 20; ++d) {
        const bool exact = std::all_of(ticks.begin(), ticks.end(), [&](double t) {
            return std::abs(std::strtod(report_fixed(t, d).c_str(), nullptr) - t) <= 1e-9 * (std::abs(hi) + std::abs(lo));
        });
        if (exact) return d;
    }
    return 20;
}

}  // namespace report_detail

/// A chart drawn as a standalone SVG document: its text and its size in px.
struct report_svg {
    std::string text;
    double width = 0, height = 0;
};

/// A report_bars chart as a standalone SVG document, 900 px wide: the title, a legend (a colour per
/// series, striped once the palette has cycled), the bars with their values above them (left out on bars
/// narrower than 7 px) and a tooltip each, a value axis with 5 ticks (report_detail::value_axis) and the
/// groups' names under them (slanted when they are too long to stand level). Throws hype::invalid_argument when the values do not match the series and
/// groups, lo or hi is not finite, or digits is not 0 to 20.
inline report_svg report_bars_svg(const report_bars& b) {
    namespace d = report_detail;
    using d::num;
    if (b.values.size() != b.series.size())
        throw hype::invalid_argument(fmt::format("report: chart \"{}\" has {} series but values for {}", b.title, b.series.size(), b.values.size()));
    for (std::size_t s = 0; s < b.values.size(); ++s)
        if (b.values[s].size() != b.groups.size())
            throw hype::invalid_argument(fmt::format("report: chart \"{}\": series \"{}\" has {} values for {} groups", b.title, b.series[s],
                                                     b.values[s].size(), b.groups.size()));
    if (!std::isfinite(b.lo) || !std::isfinite(b.hi)) throw hype::invalid_argument(fmt::format("report: chart \"{}\": lo and hi must be finite", b.title));
    d::require_digits(b.digits, fmt::format("chart \"{}\" digits", b.title));

    const std::pair<double, double> axis = d::value_axis(b);
    const double lo = axis.first, hi = axis.second;
    const double width = 900, right = width - 16;
    const std::size_t n_series = b.series.size(), n_groups = b.groups.size();
    const double groups = static_cast<double>(std::max<std::size_t>(n_groups, 1)), series = static_cast<double>(std::max<std::size_t>(n_series, 1));

    // The value axis: 5 ticks, lo to hi, with the decimals they need, their labels left of the plot.
    std::vector<double> ticks;
    for (int k = 0; k <= 4; ++k) ticks.push_back(lo * (1 - k / 4.0) + hi * (k / 4.0));
    const int tick_dp = d::tick_digits(ticks, lo, hi);
    std::size_t tick_chars = 1;
    for (const double t : ticks) tick_chars = std::max(tick_chars, d::label_chars(d::chart_value(t, tick_dp)));
    double left = std::max(48.0, 18 + d::text_width(tick_chars, 11));

    // Group names: level under their groups, or slanted (35 degrees) when the longest does not fit its
    // group; then the plot starts far enough right for the first one.
    const double group_font = 12;
    std::size_t group_chars = 1;
    for (const auto& g : b.groups) group_chars = std::max(group_chars, std::min<std::size_t>(d::chars(g), 28));
    const double group_text_w = d::text_width(group_chars, group_font);
    const bool slanted = group_text_w > (right - left) / groups - 6;
    if (slanted) left = std::max(left, (0.819 * group_text_w + 8 - right / (2 * groups)) / (1 - 1 / (2 * groups)));  // cos 35 degrees
    const double bottom = slanted ? 24 + 0.574 * group_text_w + 8 : 30;                                            // sin 35 degrees
    const double plot_w = right - left, group_w = plot_w / groups;

    // The legend: entries left to right, as many to a line as fit (a name cut to fit a line alone).
    const double title_h = b.title.empty() ? 12 : 38, swatch = 12, legend_line = 20;
    const std::size_t name_cap = static_cast<std::size_t>(std::max(4.0, (plot_w - swatch - 24) / d::text_width(1, 12)));
    std::vector<std::pair<double, double>> legend_at;
    for (double x = left, y = title_h; const auto& name : b.series) {
        const double w = swatch + 6 + d::text_width(std::min(d::chars(name), name_cap), 12) + 18;
        if (x > left && x + w > right + 18) {
            x = left;
            y += legend_line;
        }
        legend_at.emplace_back(x, y);
        x += w;
    }
    const double legend_h = legend_at.empty() ? 0 : legend_at.back().second + legend_line - title_h;

    // Bars: in the middle of each group, 80 % of it (bars at most 64 px apart); their values above them,
    // level where they fit, else turned to read upwards, and left out on bars narrower than 7 px (the
    // tooltip has them).
    const double pitch = std::min(group_w * 0.8 / series, 64.0), inset = (group_w - pitch * series) / 2;
    std::vector<std::vector<std::string>> labels(n_series);
    std::size_t label_chars = 1;
    for (std::size_t s = 0; s < n_series; ++s)
        for (const double v : b.values[s]) {
            labels[s].push_back(std::isnan(v) ? std::string() : d::chart_value(v, b.digits));
            label_chars = std::max(label_chars, d::label_chars(labels[s].back()));
        }
    const bool values_shown = pitch >= 7, upright = d::text_width(label_chars, 11) > pitch + 2;
    const double value_font = upright ? std::clamp(pitch * 0.95, 7.0, 11.0) : 11;
    const double headroom = !values_shown ? 8 : upright ? d::text_width(label_chars, value_font) + 8 : 18;

    const double plot_top = title_h + legend_h + 4 + headroom, plot_h = 260, plot_bottom = plot_top + plot_h;
    const double height = std::ceil(plot_bottom + bottom);
    const auto y_of = [&](double v) { return plot_bottom - plot_h * d::fraction(v, lo, hi); };

    std::string o = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    o += fmt::format("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} {1}\" font-family=\"DejaVu Sans, "
                     "Liberation Sans, Helvetica, Arial, sans-serif\" font-size=\"12\" fill=\"#1f2937\">\n",
                     width, height);
    o += "<title>" + (b.title.empty() ? std::string("bar chart") : html_escape(b.title)) + "</title>\n";
    o += "<rect class=\"background\" width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n";
    std::string defs;
    for (std::size_t s = 0; s < n_series; ++s)
        if (d::fill(s).front() == 'u')
            defs += fmt::format("<pattern id=\"s{}\" width=\"6\" height=\"6\" patternUnits=\"userSpaceOnUse\" patternTransform=\"rotate({})\">"
                                "<rect width=\"6\" height=\"6\" fill=\"{}\"/><line x1=\"1.5\" y1=\"0\" x2=\"1.5\" y2=\"6\" stroke=\"#ffffff\" "
                                "stroke-width=\"2.5\" stroke-opacity=\"0.75\"/></pattern>\n",
                                s, (s / 8) % 3 == 1 ? 45 : -45, d::colour(s));
    if (!defs.empty()) o += "<defs>\n" + defs + "</defs>\n";
    if (!b.title.empty())
        o += fmt::format("<text x=\"{}\" y=\"24\" font-size=\"15\" font-weight=\"bold\">{}</text>\n", num(left), d::shortened(b.title, 90));

    // Legend.
    for (std::size_t s = 0; s < n_series; ++s) {
        const auto [x, y] = legend_at[s];
        o += fmt::format("<rect class=\"swatch\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" stroke=\"#000000\" stroke-opacity=\"0.3\"/>"
                         "<text x=\"{}\" y=\"{}\">{}</text>\n",
                         num(x), num(y), num(swatch), num(swatch), d::fill(s), num(x + swatch + 6), num(y + 10.5), d::shortened(b.series[s], name_cap));
    }

    // Grid lines and the value axis.
    for (const double t : ticks)
        o += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"#e5e7eb\"/><text x=\"{3}\" y=\"{4}\" font-size=\"11\" "
                         "text-anchor=\"end\" fill=\"#4b5563\">{5}</text>\n",
                         num(left), num(y_of(t)), num(right), num(left - 6), num(y_of(t) + 4), d::chart_value(t, tick_dp));
    o += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\" stroke=\"#6b7280\"/>\n", num(left), num(plot_top), num(plot_bottom));

    // Bars, their values and tooltips.
    for (std::size_t s = 0; s < n_series; ++s)
        for (std::size_t g = 0; g < n_groups; ++g) {
            const double v = b.values[s][g];
            if (std::isnan(v)) continue;
            const double x = left + static_cast<double>(g) * group_w + inset + static_cast<double>(s) * pitch;
            const double h = std::max(plot_bottom - y_of(v), 1.0), cx = x + pitch / 2, top = plot_bottom - h;
            o += fmt::format("<rect class=\"bar\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" stroke=\"#000000\" stroke-opacity=\"0.25\" "
                             "stroke-width=\"0.5\"><title>{}, {}: {}</title></rect>\n",
                             num(x + pitch * 0.08), num(top), num(std::max(pitch * 0.84, 0.5)), num(h), d::fill(s), html_escape(b.series[s]),
                             html_escape(b.groups[g]), labels[s][g]);
            if (!values_shown) continue;
            if (upright)
                o += fmt::format("<text x=\"{0}\" y=\"{1}\" font-size=\"{2}\" transform=\"rotate(-90 {0} {1})\" dy=\"0.35em\" fill=\"#374151\">{3}</text>\n",
                                 num(cx), num(top - 4), num(value_font), labels[s][g]);
            else
                o += fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"middle\" fill=\"#374151\">{}</text>\n", num(cx), num(top - 5),
                                 num(value_font), labels[s][g]);
        }
    o += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"#6b7280\"/>\n", num(left), num(plot_bottom), num(right));

    // Group names.
    for (std::size_t g = 0; g < n_groups; ++g) {
        const double cx = left + (static_cast<double>(g) + 0.5) * group_w, y = plot_bottom + 18;
        if (slanted)
            o += fmt::format("<text x=\"{0}\" y=\"{1}\" font-size=\"{2}\" text-anchor=\"end\" transform=\"rotate(-35 {0} {1})\">{3}</text>\n", num(cx),
                             num(y), num(group_font), d::shortened(b.groups[g], 28));
        else
            o += fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"middle\">{}</text>\n", num(cx), num(y), num(group_font),
                             d::shortened(b.groups[g], 28));
    }
    if (n_groups == 0 || n_series == 0)
        o += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" fill=\"#6b7280\">no data</text>\n", num(left + plot_w / 2),
                         num(plot_top + plot_h / 2));
    o += "</svg>\n";
    return {std::move(o), width, height};
}

/// An HTML report: a title, the run, then headings, paragraphs, tables, charts and figures in the order
/// they were added. html() is the page; write() puts it, with the charts' SVG files, into a folder.
class html_report {
public:
    explicit html_report(std::string title) : title_(std::move(title)) {}

    /// The run: pairs shown as a definition list at the top (e.g. {"command", ...}, {"commit", ...}, {"date", ...}).
    void run_info(std::vector<std::pair<std::string, std::string>> items) { run_ = std::move(items); }

    /// A section heading, <h2 id=...>; id (optional) must be [A-Za-z0-9_-]+ and new in the page (else
    /// hype::invalid_argument).
    void heading(const std::string& text, const std::string& id = {}) { body_ += "<h2" + id_attribute(id) + ">" + html_escape(text) + "</h2>\n"; }

    /// A paragraph of text.
    void paragraph(const std::string& text) { body_ += "<p>" + html_escape(text) + "</p>\n"; }

    /// A table (id optional, as heading's). In each column with a `best`, the cells whose value, rounded to
    /// the column's digits, is the best finite one (ties: all of them) get class "best"; reference rows
    /// take no part, and a column whose contenders all tie marks none (nothing to tell apart). Throws
    /// hype::invalid_argument when a row has not one value per column, a link leaves the folder
    /// (require_report_link), or a column's digits is not 0 to 20.
    void table(const report_table& t, const std::string& id = {}) {
        const std::size_t n = t.columns.size();
        for (const auto& c : t.columns) report_detail::require_digits(c.digits, fmt::format("column \"{}\" digits", c.name));
        for (const auto& r : t.rows) {
            if (r.values.size() != n)
                throw hype::invalid_argument(fmt::format("report: table \"{}\": row \"{}\" has {} values for {} columns", t.caption, r.label, r.values.size(), n));
            if (!r.link.empty()) require_report_link(r.link, "link of row \"" + r.label + "\"");
        }
        // The rounded values (as printed) and each column's best.
        std::vector<std::vector<std::optional<double>>> shown(t.rows.size(), std::vector<std::optional<double>>(n));
        std::vector<std::optional<double>> best(n);
        for (std::size_t j = 0; j < n; ++j) {
            std::size_t contenders = 0, at_best = 0;
            for (std::size_t i = 0; i < t.rows.size(); ++i) {
                const std::optional<double> v = t.rows[i].values[j];
                if (!v || !std::isfinite(*v)) continue;
                shown[i][j] = std::strtod(report_fixed(*v, t.columns[j].digits).c_str(), nullptr);
                const report_best want = t.columns[j].best;
                if (want == report_best::none || t.rows[i].reference) continue;
                ++contenders;
                if (!best[j] || (want == report_best::high ? *shown[i][j] > *best[j] : *shown[i][j] < *best[j])) {
                    best[j] = shown[i][j];
                    at_best = 0;
                }
                if (*shown[i][j] == *best[j]) ++at_best;
            }
            if (contenders > 1 && at_best == contenders) best[j].reset();  // all tie: nothing to mark
        }
        std::string o = "<div class=\"table-wrap\"><table" + id_attribute(id) + ">\n";
        if (!t.caption.empty()) o += "<caption>" + html_escape(t.caption) + "</caption>\n";
        o += "<thead><tr><th scope=\"col\">" + html_escape(t.label_header) + "</th>";
        for (const auto& c : t.columns) {
            o += "<th scope=\"col\" class=\"num\"" + (c.title.empty() ? std::string() : " title=\"" + html_escape(c.title) + "\"") + ">" + report_detail::header_text(c.name);
            if (c.best == report_best::high) o += "&#160;<span class=\"better\" title=\"higher is better\">&#8593;</span>";
            if (c.best == report_best::low) o += "&#160;<span class=\"better\" title=\"lower is better\">&#8595;</span>";
            o += "</th>";
        }
        o += "</tr></thead>\n<tbody>\n";
        for (std::size_t i = 0; i < t.rows.size(); ++i) {
            const report_row& r = t.rows[i];
            o += r.reference ? "<tr class=\"reference\"><th scope=\"row\">" : "<tr><th scope=\"row\">";
            o += r.link.empty() ? html_escape(r.label) : "<a href=\"" + html_escape(r.link) + "\">" + html_escape(r.label) + "</a>";
            o += "</th>";
            for (std::size_t j = 0; j < n; ++j) {
                const bool is_best = !r.reference && best[j] && shown[i][j] && *shown[i][j] == *best[j];
                o += is_best ? "<td class=\"num best\">" : "<td class=\"num\">";
                o += report_detail::cell_text(r.values[j], t.columns[j].digits) + "</td>";
            }
            o += "</tr>\n";
        }
        o += "</tbody>\n</table></div>\n";
        body_ += o;
    }

    /// A grouped bar chart (report_bars_svg): an SVG file charts/bars-<n>.svg beside the page, shown in it
    /// (and linked: opened alone, its bars show their values as tooltips). No script.
    void bars(const report_bars& b) {
        const report_svg svg = report_bars_svg(b);
        report_file f{fmt::format("charts/bars-{}.svg", files_.size() + 1), svg.text};
        body_ += fmt::format("<div class=\"chart\"><a href=\"{0}\"><img src=\"{0}\" width=\"{1}\" height=\"{2}\" alt=\"{3}\"></a></div>\n",
                             html_escape(f.path), svg.width, svg.height, b.title.empty() ? std::string("bar chart") : html_escape(b.title));
        files_.push_back(std::move(f));
    }

    /// A grid of figures: each an image (linked to `link`, or to itself) over its caption, or a caption
    /// only (linked when it has a link). Throws hype::invalid_argument when an image or link leaves the
    /// folder (require_report_link; an image is a file, never "#id").
    void figures(const std::vector<report_figure>& f) {
        if (f.empty()) return;
        std::string o = "<div class=\"figures\">\n";
        for (const auto& fig : f) {
            if (!fig.image.empty()) require_report_link(fig.image, "image of figure \"" + fig.caption + "\"", false);
            if (!fig.link.empty()) require_report_link(fig.link, "link of figure \"" + fig.caption + "\"");
            const std::string href = html_escape(fig.link.empty() ? fig.image : fig.link), caption = html_escape(fig.caption);
            o += "<div class=\"figure\">";
            if (!fig.image.empty())
                o += fmt::format("<a href=\"{}\"><img src=\"{}\" alt=\"{}\"></a><p class=\"caption\">{}</p>", href, html_escape(fig.image), caption, caption);
            else if (!href.empty())
                o += fmt::format("<p class=\"caption\"><a href=\"{}\">{}</a></p>", href, caption);
            else
                o += "<p class=\"caption\">" + caption + "</p>";
            o += "</div>\n";
        }
        o += "</div>\n";
        body_ += o;
    }

    /// The files beside the page that write() writes with it (the charts), paths relative to the folder.
    [[nodiscard]] const std::vector<report_file>& files() const { return files_; }

    /// The whole document (HTML5, CSS inline, no script); the charts it shows are files().
    [[nodiscard]] std::string html() const {
        std::string o = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
        o += "<title>" + html_escape(title_) + "</title>\n<style>\n" + std::string(style()) + "</style>\n</head>\n<body>\n<div class=\"page\">\n";
        o += "<h1>" + html_escape(title_) + "</h1>\n";
        if (!run_.empty()) {
            o += "<dl class=\"run\">\n";
            for (const auto& [key, value] : run_) o += "<dt>" + html_escape(key) + "</dt><dd>" + html_escape(value) + "</dd>\n";
            o += "</dl>\n";
        }
        o += body_;
        o += "</div>\n</body>\n</html>\n";
        return o;
    }

    /// Writes DIR/index.html and the charts beside it (creating DIR); throws hype::invalid_argument naming
    /// the file when it cannot.
    void write(const std::filesystem::path& dir) const {
        const std::filesystem::path index = dir / "index.html";
        std::error_code ec;
        std::filesystem::create_directories(dir, ec);
        if (ec || !std::filesystem::is_directory(dir)) throw hype::invalid_argument("cannot write " + index.string() + ": " + (ec ? ec.message() : "not a folder"));
        for (const auto& f : files_) {
            const std::filesystem::path p = dir / f.path;
            std::filesystem::create_directories(p.parent_path(), ec);
            if (ec) throw hype::invalid_argument("cannot write " + p.string() + ": " + ec.message());
            write_file(p, f.text);
        }
        write_file(index, html());
    }

private:
    /// The page's style sheet: a light theme, system sans-serif fonts (no web fonts).
    static std::string_view style() {
        return R"(:root { color-scheme: light; }
body { margin: 0; background: #f3f4f6; color: #1f2937;
  font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", "DejaVu Sans", Arial, sans-serif; }
.page { max-width: 1200px; margin: 0 auto; padding: 28px 32px 48px; background: #ffffff; min-height: 100vh; box-sizing: border-box;
  box-shadow: 0 0 0 1px #e5e7eb; }
h1 { font-size: 26px; line-height: 1.25; margin: 0 0 16px; }
h2 { font-size: 19px; margin: 36px 0 12px; padding-bottom: 6px; border-bottom: 2px solid #e5e7eb; }
p { margin: 8px 0 14px; max-width: 80ch; }
a { color: #1d4ed8; }
dl.run { display: grid; grid-template-columns: max-content 1fr; gap: 4px 18px; margin: 0 0 24px; padding: 12px 16px;
  background: #f9fafb; border: 1px solid #e5e7eb; border-radius: 6px; font-size: 14px; }
dl.run dt { font-weight: 600; color: #4b5563; }
dl.run dd { margin: 0; font-family: ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 13px; overflow-wrap: anywhere; }
.table-wrap { overflow-x: auto; margin: 12px 0 20px; }
table { border-collapse: collapse; font-size: 13.5px; }
caption { caption-side: top; text-align: left; font-weight: 600; padding: 0 0 6px; }
th, td { border: 1px solid #d1d5db; padding: 4px 8px; }
thead th { background: #eef2f7; text-align: left; vertical-align: bottom; }
thead th.num { text-align: right; }
tbody th { text-align: left; font-weight: 500; white-space: nowrap; }
tbody tr:nth-child(even) { background: #f9fafb; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.best { font-weight: 700; background: #dcfce7; }
tr.reference th, tr.reference td { font-style: italic; color: #4b5563; }
.better { color: #6b7280; font-weight: 400; }
.nobreak { white-space: nowrap; }
.chart { width: fit-content; max-width: 100%; box-sizing: border-box; margin: 12px 0 24px; padding: 8px; border: 1px solid #e5e7eb;
  border-radius: 6px; }
.chart img, .figure img { display: block; max-width: 100%; height: auto; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(280px, 1fr)); gap: 16px; align-items: start; margin: 12px 0 24px; }
.figure { border: 1px solid #e5e7eb; border-radius: 6px; padding: 10px; background: #ffffff; }
.figure img { width: 100%; aspect-ratio: 4 / 3; object-fit: contain; background: #f9fafb; }
.caption { margin: 8px 0 0; font-size: 14px; color: #374151; }
)";
    }

    /// ` id="..."` for a new valid id, "" for none; throws hype::invalid_argument for an invalid or used one.
    std::string id_attribute(const std::string& id) {
        if (id.empty()) return {};
        if (id.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") != std::string::npos)
            throw hype::invalid_argument("report: id \"" + id + "\" must be letters, digits, '_' and '-' (report_id makes one)");
        if (!ids_.insert(id).second) throw hype::invalid_argument("report: id \"" + id + "\" is used twice in the page");
        return " id=\"" + id + "\"";
    }

    /// Writes `text` to `path`; throws hype::invalid_argument naming the file when it cannot.
    static void write_file(const std::filesystem::path& path, const std::string& text) {
        std::ofstream out(path, std::ios::binary);
        if (out) out.write(text.data(), static_cast<std::streamsize>(text.size()));
        out.close();
        if (!out) throw hype::invalid_argument("cannot write " + path.string());
    }

    std::string title_;
    std::vector<std::pair<std::string, std::string>> run_;
    std::string body_;
    std::set<std::string, std::less<>> ids_;
    std::vector<report_file> files_;
};

}  // namespace hype_tools
