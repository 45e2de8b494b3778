// The tools' text output (tools/text.hpp): JSON strings and RFC 4180 CSV fields.
#include <gtest/gtest.h>

#include <string>

#include "../../tools/text.hpp"

namespace {

TEST(ToolsText, JsonEscapeKeepsTextAndEscapesQuotesBackslashesAndControls) {
    using hype_tools::json_escape;
    EXPECT_EQ(json_escape("USA_US101-4_1_T-1"), "USA_US101-4_1_T-1");
    EXPECT_EQ(json_escape("a \"b\" \\c"), "a \\\"b\\\" \\\\c");
    EXPECT_EQ(json_escape("line\nnext\ttab"), "line\\u000anext\\u0009tab");
    EXPECT_EQ(json_escape(std::string("nul\0x", 5)), "nul\\u0000x");
    EXPECT_EQ(json_escape("esc\x1b"), "esc\\u001b");
    EXPECT_EQ(json_escape("\x7f"), "\x7f");  // DEL is no JSON control character
    EXPECT_EQ(json_escape("caf\xc3\xa9"), "caf\xc3\xa9");  // UTF-8 passes through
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

}  // namespace
