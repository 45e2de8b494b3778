// The tools' HTML report (tools/report.hpp): escaping, best marking, refused links, the charts' SVG, the
// files written, the run's command line and time. HYPE_REPORT_SAMPLE_DIR=DIR writes a sample report to
// DIR for tools/check_report.py.
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "../../tools/report.hpp"

namespace {

using hype_tools::html_report;
using hype_tools::report_bars;
using hype_tools::report_best;
using hype_tools::report_table;

constexpr double report_nan = std::numeric_limits<double>::quiet_NaN();
constexpr double report_inf = std::numeric_limits<double>::infinity();

// The bytes of the file at `p` ("" when there is none).
std::string report_text_of(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A path for scratch files of this run (the seed keeps runs side by side apart).
std::filesystem::path report_scratch(const std::string& name) {
    return std::filesystem::temp_directory_path() / fmt::format("hype_tools_report_{}_{}", ::testing::UnitTest::GetInstance()->random_seed(), name);
}

std::size_t report_count(const std::string& haystack, const std::string& needle) {
    std::size_t n = 0;
    for (std::size_t at = haystack.find(needle); at != std::string::npos; at = haystack.find(needle, at + needle.size())) ++n;
    return n;
}

// The page of a report holding just `t` (as the table with id "t").
std::string report_page_of(const report_table& t) {
    html_report r("t");
    r.table(t, "t");
    return r.html();
}

// The cells of row `row` of the one table of `page`, as written ("<td ...>text</td>").
std::vector<std::string> report_cells(const std::string& page, std::size_t row) {
    const std::size_t body = page.find("<tbody>");
    std::size_t at = body;
    for (std::size_t i = 0; i <= row; ++i) at = page.find("<tr", at + 1);
    const std::size_t end = page.find("</tr>", at);
    std::vector<std::string> cells;
    for (std::size_t c = page.find("<td", at); c < end; c = page.find("<td", c + 1)) cells.push_back(page.substr(c, page.find("</td>", c) + 5 - c));
    return cells;
}

// A table of one column (best `best`, `digits` decimals) with one row per value.
report_table report_column_table(std::vector<std::optional<double>> values, report_best best, int digits = 3) {
    report_table t;
    t.columns = {{"score", "", digits, best}};
    for (std::size_t i = 0; i < values.size(); ++i) t.rows.push_back({fmt::format("m{}", i), "", {values[i]}});
    return t;
}

// Which rows of `report_column_table(values, best, digits)` are marked best.
std::vector<bool> report_best_rows(std::vector<std::optional<double>> values, report_best best, int digits = 3) {
    const std::size_t n = values.size();
    const std::string page = report_page_of(report_column_table(std::move(values), best, digits));
    std::vector<bool> marked;
    for (std::size_t i = 0; i < n; ++i) marked.push_back(report_cells(page, i).at(0).find("class=\"num best\"") != std::string::npos);
    return marked;
}

// Whether `text` names no NaN or infinity the way a number formatter writes them (nan, -nan, inf, ...).
// (Plain scanning: GCC 12's <regex> trips -Wmaybe-uninitialized in the instrumented -O1 -Werror build.)
bool report_free_of_nan_inf(const std::string& text) {
    std::string low = text;
    for (char& ch : low) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    const auto letter = [&](std::size_t i) { return i < low.size() && low[i] >= 'a' && low[i] <= 'z'; };
    for (const std::string word : {"nan", "inf", "infinity"})
        for (std::size_t at = low.find(word); at != std::string::npos; at = low.find(word, at + 1))
            if ((at == 0 || !letter(at - 1)) && !letter(at + word.size())) return false;
    return true;
}

// The values of the attributes `name`="..." in `text`, in order.
std::vector<std::string> report_attribute_values(const std::string& text, const std::string& name) {
    std::vector<std::string> out;
    const std::string key = " " + name + "=\"";
    for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
        const std::size_t from = at + key.size(), to = text.find('"', from);
        if (to == std::string::npos) break;
        out.push_back(text.substr(from, to - from));
    }
    return out;
}

// Every number in the attributes of `svg`'s elements parses as a finite number.
bool report_svg_numbers_finite(const std::string& svg) {
    for (const char* name : {"x", "y", "x1", "x2", "y1", "y2", "width", "height", "font-size"})
        for (const std::string& v : report_attribute_values(svg, name)) {
            if (v.empty() || v.back() == '%') continue;
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            if (*end != '\0' || !std::isfinite(x)) return false;
        }
    return true;
}

TEST(ToolsReport, EscapesEverySpecialCharacter) {
    using hype_tools::html_escape;
    EXPECT_EQ(html_escape("a&b<c>d\"e'f"), "a&amp;b&lt;c&gt;d&quot;e&#39;f");
    EXPECT_EQ(html_escape("&amp;"), "&amp;amp;");
    EXPECT_EQ(html_escape("plain text, 1.5 m/s"), "plain text, 1.5 m/s");
    EXPECT_EQ(html_escape("Z\xC3\xBCrich \xE2\x80\x93 \xF0\x9F\x9A\x97"), "Z\xC3\xBCrich \xE2\x80\x93 \xF0\x9F\x9A\x97");  // UTF-8 stays
    EXPECT_EQ(html_escape("tab\tLF\nCR\r"), "tab\tLF\nCR\r");
    EXPECT_EQ(html_escape("bell\x07" "del\x7F"), "bell&#65533;del&#65533;");
    EXPECT_EQ(html_escape("\xFF" "a\xC3"), "&#65533;a&#65533;");      // not UTF-8; cut short
    EXPECT_EQ(html_escape("\xC2\x85"), "&#65533;&#65533;");           // a C1 control character
    EXPECT_EQ(html_escape("\xED\xA0\x80"), "&#65533;&#65533;&#65533;");  // a surrogate

    // Every text of a page goes through it.
    const std::string evil = "<b>&\"'</b>";
    const std::string escaped = "&lt;b&gt;&amp;&quot;&#39;&lt;/b&gt;";
    html_report r(evil);
    r.run_info({{evil, evil}});
    r.heading(evil);
    r.paragraph(evil);
    report_table t;
    t.caption = evil;
    t.label_header = evil;
    t.columns = {{evil, evil, 3, report_best::none}};
    t.rows = {{evil, "cases/a&b's.svg", {1.0}}};
    r.table(t);
    r.figures({{evil, "a&b.svg", "x\"y.svg"}, {evil, "", ""}});
    report_bars b;
    b.title = evil;
    b.groups = {evil};
    b.series = {evil};
    b.values = {{1.0}};
    r.bars(b);
    const std::string page = r.html();
    EXPECT_EQ(page.find("<b>"), std::string::npos);
    EXPECT_EQ(page.find("'</b>"), std::string::npos);
    // Title (2), run (2), heading, paragraph, caption, header, column's name and title, label, the figures' captions (3) and
    // alt, the chart's alt.
    EXPECT_EQ(report_count(page, escaped), 15u);
    EXPECT_EQ(report_count(page, "alt=\"" + escaped + "\""), 2u);  // the first figure and the chart
    EXPECT_EQ(report_count(page, "<p class=\"caption\">" + escaped + "</p>"), 2u);
    EXPECT_NE(page.find("href=\"cases/a&amp;b&#39;s.svg\""), std::string::npos);
    EXPECT_NE(page.find("src=\"a&amp;b.svg\""), std::string::npos);
    EXPECT_NE(page.find("href=\"x&quot;y.svg\""), std::string::npos);
    const std::string& svg = r.files().at(0).text;
    EXPECT_EQ(svg.find("<b>"), std::string::npos);
    EXPECT_EQ(report_count(svg, escaped), 6u);  // <title>, the title, the legend, the group, the bar's tooltip (2)
}

TEST(ToolsReport, MarksTheHighestOrTheLowestValue) {
    EXPECT_EQ(report_best_rows({0.5, 0.9, 0.1}, report_best::high), (std::vector<bool>{false, true, false}));
    EXPECT_EQ(report_best_rows({0.5, 0.9, 0.1}, report_best::low), (std::vector<bool>{false, false, true}));
    EXPECT_EQ(report_best_rows({-2.0, -1.0}, report_best::high), (std::vector<bool>{false, true}));
    EXPECT_EQ(report_best_rows({-2.0, -1.0}, report_best::low), (std::vector<bool>{true, false}));
    EXPECT_EQ(report_best_rows({0.5, 0.9, 0.1}, report_best::none), (std::vector<bool>{false, false, false}));
    EXPECT_EQ(report_best_rows({7.0}, report_best::high), (std::vector<bool>{true}));
    // Ties: all of them.
    EXPECT_EQ(report_best_rows({0.2, 0.7, 0.7, 0.1}, report_best::high), (std::vector<bool>{false, true, true, false}));
    EXPECT_EQ(report_best_rows({0.0, 0.3, 0.0}, report_best::low), (std::vector<bool>{true, false, true}));
    EXPECT_EQ(report_best_rows({-0.0, 0.0, 1.0}, report_best::low), (std::vector<bool>{true, true, false}));

    // The marked cell is bold on a light background, and shows its number.
    const std::string page = report_page_of(report_column_table({0.5, 0.25}, report_best::low, 2));
    EXPECT_EQ(report_cells(page, 1).at(0), "<td class=\"num best\">0.25</td>");
    EXPECT_EQ(report_cells(page, 0).at(0), "<td class=\"num\">0.50</td>");
    EXPECT_NE(page.find("td.best { font-weight: 700; background:"), std::string::npos);
    EXPECT_NE(page.find("title=\"lower is better\""), std::string::npos);
    EXPECT_NE(report_page_of(report_column_table({1.0}, report_best::high)).find("title=\"higher is better\""), std::string::npos);
    EXPECT_EQ(report_page_of(report_column_table({1.0}, report_best::none)).find("is better"), std::string::npos);
}

TEST(ToolsReport, AColumnWhereEveryContenderTiesMarksNone) {
    EXPECT_EQ(report_best_rows({0.0, 0.0, 0.0}, report_best::low), (std::vector<bool>{false, false, false}));
    EXPECT_EQ(report_best_rows({0.5, 0.5}, report_best::high), (std::vector<bool>{false, false}));
    EXPECT_EQ(report_best_rows({0.0301, 0.0302}, report_best::low), (std::vector<bool>{false, false}));  // both 0.030
    EXPECT_EQ(report_best_rows({0.5, 0.5, report_nan}, report_best::high), (std::vector<bool>{false, false, false}));
    EXPECT_EQ(report_best_rows({0.5, 0.5, 0.4}, report_best::high), (std::vector<bool>{true, true, false}));
}

TEST(ToolsReport, AReferenceRowIsShownButNeverBest) {
    report_table t = report_column_table({0.0, 0.2, 0.1}, report_best::low);
    t.rows[0].reference = true;  // the log: zero error by construction
    const std::string page = report_page_of(t);
    EXPECT_EQ(report_cells(page, 0).at(0), "<td class=\"num\">0.000</td>");
    EXPECT_EQ(report_cells(page, 1).at(0), "<td class=\"num\">0.200</td>");
    EXPECT_EQ(report_cells(page, 2).at(0), "<td class=\"num best\">0.100</td>");
    EXPECT_NE(page.find("<tr class=\"reference\">"), std::string::npos);
    // The contenders alone decide a tie: the reference's better value does not break it.
    report_table tie = report_column_table({0.0, 0.1, 0.1}, report_best::low);
    tie.rows[0].reference = true;
    const std::string tied = report_page_of(tie);
    EXPECT_EQ(report_cells(tied, 1).at(0), "<td class=\"num\">0.100</td>");
    EXPECT_EQ(report_cells(tied, 2).at(0), "<td class=\"num\">0.100</td>");
}

TEST(ToolsReport, ComparesTheValuesAsRoundedToTheColumnsDigits) {
    EXPECT_EQ(report_best_rows({0.0301, 0.0302, 0.0}, report_best::high), (std::vector<bool>{true, true, false}));  // both 0.030
    EXPECT_EQ(report_best_rows({0.0301, 0.0302, 0.9}, report_best::low), (std::vector<bool>{true, true, false}));
    EXPECT_EQ(report_best_rows({0.0301, 0.0302}, report_best::high, 4), (std::vector<bool>{false, true}));
    EXPECT_EQ(report_best_rows({0.0304, 0.0306}, report_best::low), (std::vector<bool>{true, false}));  // 0.030 and 0.031
    EXPECT_EQ(report_best_rows({1.4, 0.6, 0.2}, report_best::high, 0), (std::vector<bool>{true, true, false}));  // both 1
    EXPECT_EQ(report_best_rows({-0.0004, 0.0004, 0.5}, report_best::low), (std::vector<bool>{true, true, false}));  // both 0.000
    const std::string page = report_page_of(report_column_table({0.0301, 0.0302, -0.0004, 12.5}, report_best::none));
    EXPECT_EQ(report_cells(page, 0).at(0), "<td class=\"num\">0.030</td>");
    EXPECT_EQ(report_cells(page, 2).at(0), "<td class=\"num\">0.000</td>");  // no "-0.000"
    EXPECT_EQ(report_cells(page, 3).at(0), "<td class=\"num\">12.500</td>");
}

TEST(ToolsReport, NoValueOrNaNShowsAsAnEnDashAndIsNeverBest) {
    EXPECT_EQ(report_best_rows({report_nan, 0.5, std::nullopt}, report_best::high), (std::vector<bool>{false, true, false}));
    EXPECT_EQ(report_best_rows({report_nan, 0.5, std::nullopt}, report_best::low), (std::vector<bool>{false, true, false}));
    EXPECT_EQ(report_best_rows({report_nan, std::nullopt}, report_best::high), (std::vector<bool>{false, false}));
    EXPECT_EQ(report_best_rows({report_inf, 0.5}, report_best::high), (std::vector<bool>{false, true}));  // the best finite value
    EXPECT_EQ(report_best_rows({-report_inf, 0.5}, report_best::low), (std::vector<bool>{false, true}));
    const std::string page = report_page_of(report_column_table({report_nan, std::nullopt, report_inf, -report_inf}, report_best::high));
    EXPECT_EQ(report_cells(page, 0).at(0), "<td class=\"num\">&#8211;</td>");
    EXPECT_EQ(report_cells(page, 1).at(0), "<td class=\"num\">&#8211;</td>");
    EXPECT_EQ(report_cells(page, 2).at(0), "<td class=\"num\">&#8734;</td>");
    EXPECT_EQ(report_cells(page, 3).at(0), "<td class=\"num\">&#8722;&#8734;</td>");
    EXPECT_TRUE(report_free_of_nan_inf(page));
}

TEST(ToolsReport, EachColumnHasItsOwnBestAndDigits) {
    report_table t;
    t.columns = {{"success", "plans that reach the goal", 2, report_best::high}, {"at-fault rate", "", 3, report_best::low}, {"time", "", 1, report_best::none}};
    t.rows = {{"hype", "#worst-hype", {0.91, 0.020, 1.25}}, {"idm", "", {0.80, 0.010, 0.5}}, {"pdm", "cases/pdm.svg", {0.91, std::nullopt, 3.0}}};
    const std::string page = report_page_of(t);
    EXPECT_EQ(report_cells(page, 0), (std::vector<std::string>{"<td class=\"num best\">0.91</td>", "<td class=\"num\">0.020</td>", "<td class=\"num\">1.2</td>"}));
    EXPECT_EQ(report_cells(page, 1), (std::vector<std::string>{"<td class=\"num\">0.80</td>", "<td class=\"num best\">0.010</td>", "<td class=\"num\">0.5</td>"}));
    EXPECT_EQ(report_cells(page, 2), (std::vector<std::string>{"<td class=\"num best\">0.91</td>", "<td class=\"num\">&#8211;</td>", "<td class=\"num\">3.0</td>"}));
    EXPECT_NE(page.find("<th scope=\"row\"><a href=\"#worst-hype\">hype</a></th>"), std::string::npos);
    EXPECT_NE(page.find("<th scope=\"row\">idm</th>"), std::string::npos);
    EXPECT_NE(page.find("<th scope=\"col\" class=\"num\" title=\"plans that reach the goal\">success"), std::string::npos);
    EXPECT_NE(page.find("<th scope=\"col\">method</th>"), std::string::npos);
    // A header wraps at its spaces, not at a hyphen, and keeps its arrow on its last line.
    EXPECT_NE(page.find(">success&#160;<span class=\"better\" title=\"higher is better\">&#8593;</span></th>"), std::string::npos);
    EXPECT_NE(page.find("><span class=\"nobreak\">at-fault</span> rate&#160;<span class=\"better\" title=\"lower is better\">"), std::string::npos);
    EXPECT_NE(page.find(">time</th>"), std::string::npos);
    EXPECT_NE(page.find("<table id=\"t\">"), std::string::npos);
}

TEST(ToolsReport, RefusesLinksThatLeaveTheFolder) {
    const auto row_link = [](const std::string& link) {
        report_table t = report_column_table({1.0}, report_best::none);
        t.rows[0].link = link;
        html_report r("t");
        r.table(t);
    };
    const auto image = [](const std::string& path) { html_report("t").figures({{"c", path, ""}}); };
    const auto figure_link = [](const std::string& link) { html_report("t").figures({{"c", "", link}}); };
    for (const std::string bad : {"/etc/passwd", "//example.com/x.png", "https://example.com/x.png", "http://x", "javascript:alert(1)", "JavaScript:alert(1)",
                                  "data:image/png;base64,AAAA", "file:///etc/passwd", "FILE:x", "mailto:a@b", "c:/x.png", "..", "../x.svg", "cases/../../x.svg",
                                  "cases/..", "a/%2e%2e/b", "%2E%2E/x", "a\\b.svg", " x.svg", "x.svg ", "java\tscript:x", "x\n.svg"}) {
        EXPECT_THROW(row_link(bad), hype::invalid_argument) << bad;
        EXPECT_THROW(image(bad), hype::invalid_argument) << bad;
        EXPECT_THROW(figure_link(bad), hype::invalid_argument) << bad;
    }
    for (const std::string good : {"cases/x.svg", "x.svg?v=1", "./x.svg", "a..b.svg", "cases/x..svg", "...", "a/.../b", "x%20y.svg", "cases/x.svg#frame-2"}) {
        EXPECT_NO_THROW(row_link(good)) << good;
        EXPECT_NO_THROW(image(good)) << good;
        EXPECT_NO_THROW(figure_link(good)) << good;
    }
    EXPECT_NO_THROW(row_link("#worst-hype"));
    EXPECT_NO_THROW(figure_link("#worst-hype"));
    EXPECT_THROW(image("#worst-hype"), hype::invalid_argument);  // an image is a file
    try {
        image("../up.png");
        FAIL() << "no exception";
    } catch (const hype::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("\"../up.png\""), std::string::npos) << e.what();
    }
}

TEST(ToolsReport, HeadingAndTableIdsAreCheckedAndUnique) {
    html_report r("t");
    r.heading("plain");
    r.heading("Worst cases", "worst-hype_2");
    EXPECT_NE(r.html().find("<h2>plain</h2>"), std::string::npos);
    EXPECT_NE(r.html().find("<h2 id=\"worst-hype_2\">Worst cases</h2>"), std::string::npos);
    for (const std::string bad : {"a b", "x\"y", "<x>", "caf\xC3\xA9", "a.b", "#a"}) EXPECT_THROW(r.heading("x", bad), hype::invalid_argument) << bad;
    EXPECT_THROW(r.heading("again", "worst-hype_2"), hype::invalid_argument);
    EXPECT_THROW(r.table(report_column_table({1.0}, report_best::none), "worst-hype_2"), hype::invalid_argument);
    EXPECT_NO_THROW(r.table(report_column_table({1.0}, report_best::none), "results"));
    EXPECT_THROW(r.heading("results", "results"), hype::invalid_argument);
}

TEST(ToolsReport, RowsAndBarsMustMatchTheirShape) {
    report_table t = report_column_table({1.0, 2.0}, report_best::high);
    t.rows[1].values.push_back(3.0);
    EXPECT_THROW(html_report("t").table(t), hype::invalid_argument);
    t.rows[1].values.clear();
    EXPECT_THROW(html_report("t").table(t), hype::invalid_argument);
    t = report_column_table({1.0}, report_best::high, -1);
    EXPECT_THROW(html_report("t").table(t), hype::invalid_argument);
    t = report_column_table({1.0}, report_best::high, 21);
    EXPECT_THROW(html_report("t").table(t), hype::invalid_argument);

    report_bars b;
    b.groups = {"a", "b"};
    b.series = {"x", "y"};
    b.values = {{1, 2}, {3, 4}};
    EXPECT_NO_THROW(html_report("t").bars(b));
    b.values = {{1, 2}};
    EXPECT_THROW(html_report("t").bars(b), hype::invalid_argument);  // a series short
    b.values = {{1, 2}, {3}};
    EXPECT_THROW(html_report("t").bars(b), hype::invalid_argument);  // a group short
    b.values = {{1, 2}, {3, 4, 5}};
    EXPECT_THROW(html_report("t").bars(b), hype::invalid_argument);
    b.values = {{1, 2}, {3, 4}, {5, 6}};
    EXPECT_THROW(html_report("t").bars(b), hype::invalid_argument);
    b.values = {{1, 2}, {3, 4}};
    b.lo = report_nan;
    EXPECT_THROW(html_report("t").bars(b), hype::invalid_argument);
    b.lo = 0;
    b.hi = report_inf;
    EXPECT_THROW(html_report("t").bars(b), hype::invalid_argument);
    b.hi = 0;
    b.digits = -1;
    EXPECT_THROW(html_report("t").bars(b), hype::invalid_argument);
}

TEST(ToolsReport, TheChartHasOneBarPerValueThatIsNotNaN) {
    report_bars b;
    b.title = "collision rate";
    b.groups = {"USA_US101", "DEU_Flensburg", "all"};
    b.series = {"hype", "idm", "pdm-closed"};
    b.values = {{0.1, 0.2, 0.15}, {report_nan, 0.3, 0.3}, {0.0, report_nan, report_inf}};
    const std::string svg = hype_tools::report_bars_svg(b).text;
    EXPECT_EQ(report_count(svg, "<rect class=\"bar\""), 7u);
    EXPECT_EQ(report_count(svg, "<rect class=\"swatch\""), 3u);
    EXPECT_EQ(report_count(svg, "<title>"), 8u);  // the chart's and one per bar
    EXPECT_NE(svg.find("<title>idm, DEU_Flensburg: 0.300</title>"), std::string::npos);
    EXPECT_NE(svg.find("<title>pdm-closed, all: &#8734;</title>"), std::string::npos);
    EXPECT_NE(svg.find(">0.150</text>"), std::string::npos);  // the value above its bar
    for (const std::string& g : b.groups) EXPECT_NE(svg.find(">" + g + "</text>"), std::string::npos) << g;
    for (const std::string& s : b.series) EXPECT_NE(svg.find(">" + s + "</text>"), std::string::npos) << s;
    EXPECT_TRUE(report_free_of_nan_inf(svg));
    EXPECT_TRUE(report_svg_numbers_finite(svg));
    // Each series its own colour, from the palette.
    EXPECT_EQ(report_count(svg, "fill=\"#0072B2\""), 3u + 1u);
    EXPECT_EQ(report_count(svg, "fill=\"#E69F00\""), 2u + 1u);
    EXPECT_EQ(report_count(svg, "fill=\"#009E73\""), 2u + 1u);
    EXPECT_EQ(svg.rfind("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"900\"", 0), 0u);
    EXPECT_EQ(svg.find("<script"), std::string::npos);
}

TEST(ToolsReport, TheValueAxisHasFiveTicks) {
    report_bars b;
    b.groups = {"all"};
    b.series = {"a", "b"};
    b.values = {{2.0}, {0.5}};
    std::string svg = hype_tools::report_bars_svg(b).text;  // 0 to the largest value
    for (const std::string tick : {">0.0</text>", ">0.5</text>", ">1.0</text>", ">1.5</text>", ">2.0</text>"}) EXPECT_EQ(report_count(svg, tick), 1u) << tick;
    EXPECT_EQ(report_count(svg, "text-anchor=\"end\" fill=\"#4b5563\""), 5u);
    b.lo = 1.0;
    b.hi = 3.0;
    b.digits = 2;
    svg = hype_tools::report_bars_svg(b).text;  // 0.5 is below lo: a bar at lo, its value printed as it is
    for (const std::string tick : {">1.0</text>", ">1.5</text>", ">2.0</text>", ">2.5</text>", ">3.0</text>"}) EXPECT_EQ(report_count(svg, tick), 1u) << tick;
    EXPECT_NE(svg.find(">0.50</text>"), std::string::npos);
    EXPECT_NE(svg.find(">2.00</text>"), std::string::npos);
    // The bar of 0.5 is 1 px high at the axis; the bar of 2.0 half the plot's 260 px.
    EXPECT_NE(svg.find("height=\"1.0\" fill=\"#E69F00\""), std::string::npos);
    EXPECT_NE(svg.find("height=\"130.0\" fill=\"#0072B2\""), std::string::npos);
    // Without an axis: 0 to the largest value rounded up to 4 round steps; 0 to 1 when none is above 0.
    const auto ticks_of = [&](std::vector<std::vector<double>> values) {
        report_bars auto_axis;
        auto_axis.groups = {"all"};
        auto_axis.series.assign(values.size(), "m");
        auto_axis.values = std::move(values);
        const std::string chart = hype_tools::report_bars_svg(auto_axis).text;
        std::vector<std::string> ticks;
        const std::string tick = "text-anchor=\"end\" fill=\"#4b5563\">";
        for (std::size_t at = chart.find(tick); at != std::string::npos; at = chart.find(tick, at + 1)) {
            const std::size_t from = at + tick.size();
            ticks.push_back(chart.substr(from, chart.find('<', from) - from));
        }
        return ticks;
    };
    EXPECT_EQ(ticks_of({{0.928}, {0.2}}), (std::vector<std::string>{"0.00", "0.25", "0.50", "0.75", "1.00"}));
    EXPECT_EQ(ticks_of({{0.3}}), (std::vector<std::string>{"0.0", "0.1", "0.2", "0.3", "0.4"}));
    EXPECT_EQ(ticks_of({{1.2}}), (std::vector<std::string>{"0.0", "0.3", "0.6", "0.9", "1.2"}));
    EXPECT_EQ(ticks_of({{1234.5}}), (std::vector<std::string>{"0", "400", "800", "1200", "1600"}));
    EXPECT_EQ(ticks_of({{0.0}, {report_nan}}), (std::vector<std::string>{"0.00", "0.25", "0.50", "0.75", "1.00"}));
    EXPECT_EQ(ticks_of({{-3.0}}), (std::vector<std::string>{"0.00", "0.25", "0.50", "0.75", "1.00"}));
    EXPECT_EQ(ticks_of({{report_inf}}), (std::vector<std::string>{"0.00", "0.25", "0.50", "0.75", "1.00"}));
    EXPECT_EQ(ticks_of({{1e-12}}), (std::vector<std::string>{"0", "2.5e-10", "5e-10", "7.5e-10", "1e-09"}));

    b.lo = 0;
    b.hi = 4;
    b.values = {{8.0}, {-1.0}};  // above hi: at hi
    svg = hype_tools::report_bars_svg(b).text;
    EXPECT_NE(svg.find("height=\"260.0\" fill=\"#0072B2\""), std::string::npos);
    EXPECT_NE(svg.find("height=\"1.0\" fill=\"#E69F00\""), std::string::npos);
    b.values = {{report_inf}, {-report_inf}};  // infinities too
    svg = hype_tools::report_bars_svg(b).text;
    EXPECT_NE(svg.find("height=\"260.0\" fill=\"#0072B2\""), std::string::npos);
    EXPECT_NE(svg.find("height=\"1.0\" fill=\"#E69F00\""), std::string::npos);
    EXPECT_NE(svg.find(">&#8734;</text>"), std::string::npos);
    EXPECT_NE(svg.find(">&#8722;&#8734;</text>"), std::string::npos);
}

TEST(ToolsReport, TheChartNeverWritesNaNOrInfinity) {
    std::vector<report_bars> charts;
    const auto add = [&](std::vector<std::string> groups, std::vector<std::string> series, std::vector<std::vector<double>> values, double lo = 0, double hi = 0) {
        report_bars b;
        b.title = "chart " + std::to_string(charts.size());
        b.groups = std::move(groups);
        b.series = std::move(series);
        b.values = std::move(values);
        b.lo = lo;
        b.hi = hi;
        charts.push_back(std::move(b));
    };
    add({}, {}, {});
    add({"a", "b"}, {}, {});
    add({}, {"x", "y"}, {{}, {}});
    add({"a", "b"}, {"x", "y"}, {{0, 0}, {0, 0}});
    add({"a", "b"}, {"x", "y"}, {{report_nan, report_nan}, {report_nan, report_nan}});
    add({"a"}, {"x"}, {{report_inf}});
    add({"a"}, {"x", "y"}, {{-report_inf}, {1e-300}});
    add({"a", "b"}, {"x", "y"}, {{1e308, -1e308}, {1.7e308, 5e-324}});
    add({"a"}, {"x", "y"}, {{1e308}, {-1e308}}, -1.7e308, 1.7e308);
    add({"a"}, {"x"}, {{5e-324}}, 0, 5e-324);
    add({"a"}, {"x"}, {{-5.0}});
    add({"one group"}, {"only"}, {{0.25}});
    std::vector<std::string> many_series, many_groups;
    std::vector<std::vector<double>> many_values;
    for (int g = 0; g < 12; ++g) many_groups.push_back("DEU_Site_with_a_long_name_" + std::to_string(g));
    for (int s = 0; s < 30; ++s) {
        many_series.push_back("hype-ablation-" + std::to_string(s));
        many_values.emplace_back(many_groups.size(), s * 1234.5678);
    }
    add(many_groups, many_series, many_values);
    html_report r("charts");
    for (const auto& b : charts) {
        const hype_tools::report_svg svg = hype_tools::report_bars_svg(b);
        EXPECT_TRUE(report_free_of_nan_inf(svg.text)) << b.title << "\n" << svg.text;
        EXPECT_TRUE(report_svg_numbers_finite(svg.text)) << b.title << "\n" << svg.text;
        EXPECT_TRUE(std::isfinite(svg.height) && svg.height > 100 && svg.height < 2000) << b.title << " " << svg.height;
        r.bars(b);
    }
    EXPECT_TRUE(report_free_of_nan_inf(r.html()));
    EXPECT_EQ(r.files().size(), charts.size());
    EXPECT_EQ(r.files().back().path, "charts/bars-" + std::to_string(charts.size()) + ".svg");
    EXPECT_NE(hype_tools::report_bars_svg(charts[0]).text.find(">no data</text>"), std::string::npos);
    // Past the palette's 8 colours, the series are striped.
    const std::string many = hype_tools::report_bars_svg(charts.back()).text;
    EXPECT_NE(many.find("fill=\"url(#s8)\""), std::string::npos);
    EXPECT_NE(many.find("<pattern id=\"s8\""), std::string::npos);
    EXPECT_EQ(report_count(many, "<rect class=\"bar\""), 30u * 12u);
    // Its bars are too thin for their values (the tooltips have them); a few wide bars have them level.
    EXPECT_EQ(report_count(many, "fill=\"#374151\""), 0u);
    const std::string few = hype_tools::report_bars_svg(charts[3]).text;
    EXPECT_EQ(report_count(few, "text-anchor=\"middle\" fill=\"#374151\">0.000</text>"), 4u);
}

TEST(ToolsReport, TheChartsGeometryStaysFiniteOnItsOwn) {
    // Each guard alone keeps NaN and infinity out of the SVG (the chart tests above pass with either).
    using hype_tools::report_detail::fraction;
    using hype_tools::report_detail::num;
    EXPECT_EQ(num(report_nan), "0");
    EXPECT_EQ(num(report_inf), "0");
    EXPECT_EQ(num(-report_inf), "0");
    EXPECT_EQ(num(12.34), "12.3");
    EXPECT_EQ(fraction(1.0, 0.0, 5e-324), 0.0);  // a span that halves to nothing
    EXPECT_EQ(fraction(0.0, 0.0, 0.0), 0.0);
    EXPECT_EQ(fraction(report_inf, 0.0, 2.0), 1.0);
    EXPECT_EQ(fraction(-report_inf, 0.0, 2.0), 0.0);
    EXPECT_EQ(fraction(1.5, 1.0, 2.0), 0.5);
    EXPECT_EQ(fraction(1.7e308, -1.7e308, 1.7e308), 1.0);
    EXPECT_EQ(fraction(0.0, -1.7e308, 1.7e308), 0.5);
}

TEST(ToolsReport, WriteCreatesTheFolderWithThePageAndItsCharts) {
    const auto dir = report_scratch("write") / "nested" / "report";
    std::filesystem::remove_all(dir.parent_path().parent_path());
    html_report r("a run");
    r.paragraph("hello");
    report_bars b;
    b.groups = {"all"};
    b.series = {"hype"};
    b.values = {{0.5}};
    r.bars(b);
    r.write(dir);
    EXPECT_EQ(report_text_of(dir / "index.html"), r.html());
    EXPECT_EQ(report_text_of(dir / "charts" / "bars-1.svg"), r.files().at(0).text);
    EXPECT_NE(r.html().find("<img src=\"charts/bars-1.svg\" width=\"900\" height=\""), std::string::npos);
    r.write(dir);  // again, over the old files
    EXPECT_EQ(report_text_of(dir / "index.html"), r.html());
    std::filesystem::remove_all(dir.parent_path().parent_path());
}

TEST(ToolsReport, WriteNamesTheFileItCannotWrite) {
    const auto root = report_scratch("unwritable");
    std::filesystem::create_directories(root);
    std::ofstream(root / "plain-file") << "not a folder";
    const auto dir = root / "plain-file" / "report";  // under a file: no folder can be made, even by root
    try {
        html_report("t").write(dir);
        FAIL() << "no exception";
    } catch (const hype::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find((dir / "index.html").string()), std::string::npos) << e.what();
    }
    try {
        html_report("t").write(root / "plain-file");
        FAIL() << "no exception";
    } catch (const hype::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find((root / "plain-file" / "index.html").string()), std::string::npos) << e.what();
    }
    std::filesystem::create_directories(root / "blocked" / "index.html");  // a folder where the page goes
    EXPECT_THROW(html_report("t").write(root / "blocked"), hype::invalid_argument);
    std::filesystem::remove_all(root);
}

TEST(ToolsReport, ShellCommandLineQuotesWhatAShellWouldSplit) {
    using hype_tools::shell_command_line;
    const char* plain[] = {"hype_evaluate", "--report", "out/report-1", "--methods=hype,idm", "-j", "4"};
    EXPECT_EQ(shell_command_line(6, plain), "hype_evaluate --report out/report-1 --methods=hype,idm -j 4");
    const char* odd[] = {"./hype_simulate", "two words", "it's", "", "$HOME", "a*b", "x;y", "\"q\"", "~", "tab\there"};
    EXPECT_EQ(shell_command_line(10, odd), "./hype_simulate 'two words' 'it'\\''s' '' '$HOME' 'a*b' 'x;y' '\"q\"' '~' 'tab\there'");
    EXPECT_EQ(shell_command_line(0, plain), "");
    EXPECT_EQ(shell_command_line(1, plain), "hype_evaluate");
    EXPECT_EQ(shell_command_line(3, nullptr), "");
    const char* ends[] = {"a", nullptr, "b"};
    EXPECT_EQ(shell_command_line(3, ends), "a");  // argv ends at its null pointer
}

TEST(ToolsReport, ReportIdMakesAnAnchorOfAnyText) {
    using hype_tools::report_id;
    EXPECT_EQ(report_id("worst hype"), "worst-hype");
    EXPECT_EQ(report_id("Worst cases: hype-learned (USA_US101)"), "worst-cases-hype-learned-usa_us101");
    EXPECT_EQ(report_id("  --a  b--  "), "a-b");
    EXPECT_EQ(report_id("Z\xC3\xBCrich"), "z-rich");
    EXPECT_EQ(report_id("ABC123"), "abc123");
    EXPECT_EQ(report_id(""), "section");
    EXPECT_EQ(report_id("!!!"), "section");
    html_report r("t");
    EXPECT_NO_THROW(r.heading("x", report_id("<all> & \"every\" site's")));
}

TEST(ToolsReport, TimesAreUtcIso8601) {
    EXPECT_EQ(hype_tools::utc_iso8601(1798155600), "2026-12-24T23:40:00Z");
    EXPECT_EQ(hype_tools::utc_iso8601(951786123), "2000-02-29T01:02:03Z");
    EXPECT_EQ(hype_tools::utc_iso8601(0), "1970-01-01T00:00:00Z");
    const std::time_t before = std::time(nullptr);
    const std::string now = hype_tools::utc_now_iso8601();
    const std::time_t after = std::time(nullptr);
    ASSERT_EQ(now.size(), 20u) << now;
    for (std::size_t i = 0; i < now.size(); ++i) {
        const char want = i == 4 || i == 7 ? '-' : i == 10 ? 'T' : i == 13 || i == 16 ? ':' : i == 19 ? 'Z' : '0';
        if (want == '0')
            EXPECT_TRUE(std::isdigit(static_cast<unsigned char>(now[i]))) << now;
        else
            EXPECT_EQ(now[i], want) << now;
    }
    EXPECT_TRUE(now == hype_tools::utc_iso8601(before) || now == hype_tools::utc_iso8601(after)) << now;
}

TEST(ToolsReport, ThePageIsOneSelfContainedDocument) {
    html_report r("Open-loop evaluation");
    r.run_info({{"command", "hype_evaluate --report out"}, {"commit", "f1bae72"}, {"date", "2026-12-24T23:40:00Z"}});
    r.heading("Results", "results");
    const std::string page = r.html();
    EXPECT_EQ(page.rfind("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n", 0), 0u);
    EXPECT_NE(page.find("<title>Open-loop evaluation</title>"), std::string::npos);
    EXPECT_NE(page.find("<h1>Open-loop evaluation</h1>"), std::string::npos);
    EXPECT_NE(page.find("<dl class=\"run\">\n<dt>command</dt><dd>hype_evaluate --report out</dd>\n<dt>commit</dt><dd>f1bae72</dd>\n<dt>date</dt>"),
              std::string::npos);
    EXPECT_LT(page.find("<dl class=\"run\">"), page.find("<h2 id=\"results\">"));
    EXPECT_EQ(report_count(page, "<style>"), 1u);
    EXPECT_NE(page.find("max-width: 1200px"), std::string::npos);
    EXPECT_NE(page.find("sans-serif"), std::string::npos);
    for (const std::string absent : {"<script", "javascript:", "http:", "https:", "@import", "url(", "<link", "@font-face"})
        EXPECT_EQ(page.find(absent), std::string::npos) << absent;
    EXPECT_TRUE(report_free_of_nan_inf(page));
    EXPECT_EQ(page.substr(page.size() - 8), "</html>\n");
}

// A report with everything in it: written to $HYPE_REPORT_SAMPLE_DIR when that is set (for
// tools/check_report.py and a look in a browser), and through xmllint --html when it is installed.
TEST(ToolsReport, WritesASampleReport) {
    const char* env = std::getenv("HYPE_REPORT_SAMPLE_DIR");
    const std::filesystem::path dir = env != nullptr && *env != '\0' ? std::filesystem::path(env) : report_scratch("sample");
    html_report r("Open-loop evaluation: 3 methods, 4 sites");
    const char* argv[] = {"hype_evaluate", "--data", "tests/data/commonroad", "--methods", "hype,idm-lane-following,pdm-closed", "--report", "out/report"};
    r.run_info({{"command", hype_tools::shell_command_line(7, argv)}, {"commit", "f1bae72 (modified)"}, {"date", hype_tools::utc_now_iso8601()}, {"cases", "120"}});
    r.heading("Results", "results");
    r.paragraph("Each method planned every case open-loop. Bold cells are the best of their column (rounded as shown); "
                "the arrows say whether higher or lower is better. A dash: the method has no value there.");
    report_table t;
    t.caption = "All sites (120 cases)";
    t.columns = {{"success", "share of plans that reach the goal", 3, report_best::high},
                 {"collision", "share of plans that collide", 3, report_best::low},
                 {"progress [m]", "distance along the route", 1, report_best::high},
                 {"jerk [m/s\xC2\xB3]", "mean absolute jerk", 2, report_best::low},
                 {"time [ms]", "planning time per case", 1, report_best::none}};
    t.rows = {{"hype", "#worst-hype", {0.917, 0.0301, 84.2, 1.31, 12.4}},
              {"idm-lane-following", "#worst-idm-lane-following", {0.850, 0.0302, 79.9, 0.87, 0.3}},
              {"pdm-closed", "cases/pdm-closed.svg", {0.917, 0.0583, 86.0, std::nullopt, 4.1}},
              {"constant-velocity", "", {0.612, report_nan, 70.3, 0.0, 0.1}}};
    r.table(t, "summary");
    report_bars b;
    b.title = "Success rate by site";
    b.groups = {"USA_US101", "USA_Lanker", "DEU_Flensburg", "ZAM_Tjunction", "all"};
    b.series = {"hype", "idm-lane-following", "pdm-closed", "constant-velocity"};
    b.values = {{0.95, 0.90, 0.88, 0.93, 0.917}, {0.86, 0.84, 0.80, report_nan, 0.850}, {0.96, 0.91, 0.86, 0.94, 0.917}, {0.70, 0.55, 0.58, 0.60, 0.612}};
    b.lo = 0;
    b.hi = 1;
    r.bars(b);
    report_bars c;
    c.title = "Collision rate by site (lower is better)";
    c.groups = b.groups;
    c.series = b.series;
    c.values = {{0.02, 0.04, 0.03, 0.0, 0.0301}, {0.03, 0.05, 0.02, report_nan, 0.0302}, {0.05, 0.08, 0.06, 0.04, 0.0583}, {0.2, 0.25, 0.3, 0.22, 0.24}};
    r.bars(c);
    r.heading("Worst cases: hype", "worst-hype");
    r.figures({{"USA_US101-3_3_T-1: closest approach 0.4 m", "cases/hype-1.svg", ""},
               {"DEU_Flensburg-1_1_T-1: late brake (animation)", "cases/hype-2.svg", "cases/hype-2.svg"},
               {"all worst cases as a list", "", "cases/pdm-closed.svg"}});
    r.heading("Worst cases: idm-lane-following", "worst-idm-lane-following");
    r.paragraph("No case failed.");
    std::filesystem::remove_all(dir);
    r.write(dir);
    std::filesystem::create_directories(dir / "cases");
    const auto scene = [&](const std::string& name, const char* colour) {
        std::ofstream(dir / "cases" / name) << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                                               "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"400\" height=\"200\" viewBox=\"0 0 400 200\">"
                                               "<rect width=\"400\" height=\"200\" fill=\"#eef2f7\"/>"
                                               "<rect x=\"0\" y=\"80\" width=\"400\" height=\"40\" fill=\"#9ca3af\"/>"
                                               "<rect x=\"60\" y=\"88\" width=\"40\" height=\"24\" rx=\"4\" fill=\""
                                            << colour
                                            << "\"/><rect x=\"250\" y=\"88\" width=\"40\" height=\"24\" rx=\"4\" fill=\"#374151\"/>"
                                               "<text x=\"10\" y=\"30\" font-family=\"sans-serif\" font-size=\"16\">"
                                            << name << "</text></svg>\n";
    };
    scene("hype-1.svg", "#0072B2");
    scene("hype-2.svg", "#D55E00");
    scene("pdm-closed.svg", "#009E73");
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / "index.html"));
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / "charts" / "bars-2.svg"));
    EXPECT_TRUE(report_free_of_nan_inf(r.html()));
    if (std::system("xmllint --version > /dev/null 2>&1") == 0) {
        const auto log = dir.string() + ".xmllint.log";
        const std::string command = "xmllint --html --noout '" + (dir / "index.html").string() + "' > '" + log + "' 2>&1";
        EXPECT_EQ(std::system(command.c_str()), 0);
        EXPECT_EQ(report_text_of(log), "");
        std::filesystem::remove(log);
    }
    if (env == nullptr || *env == '\0') std::filesystem::remove_all(dir);
}

}  // namespace
