// The tools' text output (tools/text.hpp): RFC 4180 CSV fields and rows, JSON lines, rounded numbers.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "../../tools/text.hpp"

namespace {

std::string text_of(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

std::filesystem::path text_scratch(const std::string& name) {
    return std::filesystem::temp_directory_path() / ("hype_tools_text_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" + name);
}

TEST(ToolsText, CsvFieldQuotesOnlyWhatRfc4180Needs) {
    using hype_tools::csv_field;
    EXPECT_EQ(csv_field("USA_Lanker"), "USA_Lanker");
    EXPECT_EQ(csv_field(""), "");
    EXPECT_EQ(csv_field("", true), "\"\"");
    EXPECT_EQ(csv_field("a,b"), "\"a,b\"");
    EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
    EXPECT_EQ(csv_field("two\nlines"), "\"two\nlines\"");
    EXPECT_EQ(csv_field("cr\r"), "\"cr\r\"");
    EXPECT_EQ(csv_field("plain", true), "\"plain\"");
    EXPECT_EQ(csv_field("pdm-closed: agent 7 has a NaN state", true), "\"pdm-closed: agent 7 has a NaN state\"");
}

TEST(ToolsText, CsvWriterWritesTheHeaderAndEachKindOfField) {
    const auto path = text_scratch("rows.csv");
    {
        hype_tools::csv_writer w(path, "name,n,flag,x,quoted");
        ASSERT_TRUE(static_cast<bool>(w));
        w.row(std::string("a,b"), 42, true, hype_tools::cell("{:.4f}", 0.5), hype_tools::quoted{"err"});
        w.row("plain", -7LL, false, hype_tools::cell("{:.5g}", std::numeric_limits<double>::quiet_NaN()), hype_tools::quoted{""});
        w.row(std::string_view("x"), std::size_t{3}, false, hype_tools::cell("{:.3f}", 2.0 / 3.0), hype_tools::quoted{"say \"no\""});
    }
    EXPECT_EQ(text_of(path), "name,n,flag,x,quoted\n"
                             "\"a,b\",42,1,0.5000,\"err\"\n"
                             "plain,-7,0,nan,\"\"\n"
                             "x,3,0,0.667,\"say \"\"no\"\"\"\n");
    std::filesystem::remove(path);
    hype_tools::csv_writer none;  // no file: rows are dropped
    EXPECT_FALSE(static_cast<bool>(none));
    none.row("dropped", 1);
    EXPECT_THROW(hype_tools::csv_writer(std::filesystem::path("/nonexistent-dir/x.csv"), "a"), hype::invalid_argument);
}

TEST(ToolsText, JsonLinesKeepKeyOrderEscapeTextAndWriteNanAsNull) {
    const auto path = text_scratch("lines.jsonl");
    {
        hype_tools::jsonl_writer w(path);
        nlohmann::ordered_json j;
        j["z"] = 1;
        j["a"] = "say \"hi\"\n";
        j["nan"] = std::numeric_limits<double>::quiet_NaN();
        j["bad"] = std::string("caf\xc3");  // not UTF-8: replaced, not refused
        w.line(j);
    }
    EXPECT_EQ(text_of(path), "{\"z\":1,\"a\":\"say \\\"hi\\\"\\n\",\"nan\":null,\"bad\":\"caf\xef\xbf\xbd\"}\n");
    std::filesystem::remove(path);
}

TEST(ToolsText, RoundedNumbersAreThePrintedOnesReadBack) {
    using hype_tools::fixed_digits;
    using hype_tools::significant_digits;
    EXPECT_EQ(fixed_digits(0.123456, 4), 0.1235);
    EXPECT_EQ(fixed_digits(2.0 / 3.0, 3), 0.667);
    EXPECT_EQ(fixed_digits(-1.5, 0), -2.0);
    EXPECT_TRUE(std::isnan(fixed_digits(std::numeric_limits<double>::quiet_NaN(), 4)));
    EXPECT_EQ(significant_digits(0.123456789, 6), 0.123457);
    EXPECT_EQ(significant_digits(123456789.0, 6), 123457000.0);
    EXPECT_EQ(significant_digits(1.0, 6), 1.0);
}

}  // namespace
