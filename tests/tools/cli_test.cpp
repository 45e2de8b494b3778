// The tools' command lines (tools/cli.hpp): the number rules, the shared options, the one-line errors
// with exit code 2, and the optional value of --learned.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "../../tools/cli.hpp"
#include "../../tools/inputs.hpp"
#include "../../tools/progress.hpp"

namespace {

// Parses `args` (the tool name first) with the shared options of every tool.
struct parsed_common {
    std::vector<std::filesystem::path> inputs;
    hype_tools::shard_option shard;
    bool strict = false, quiet = false;
    std::filesystem::path split;
    std::string part;
    std::size_t max_cases = 0;
    std::vector<std::string> methods;
    int stride = 10;
};

parsed_common parse_common(std::vector<std::string> args) {
    parsed_common p;
    hype_tools::command_line cl("hype_tool", "a tool");
    cl.add_inputs(p.inputs, "inputs");
    cl.add_shard(p.shard, "cases");
    cl.add_strict_quiet(p.strict, p.quiet);
    cl.add_split(p.split, p.part);
    cl.add_max_cases(p.max_cases, "cases");
    cl.add_methods(p.methods, "methods");
    cl.add_whole("--stride", p.stride, 1, 1000, "stride");
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    cl.parse(static_cast<int>(args.size()), argv.data());
    return p;
}

TEST(ToolsCli, WholeNumbersAreDigitsInRange) {
    using hype_tools::parse_whole;
    EXPECT_EQ(parse_whole("0", 0, 5), 0u);
    EXPECT_EQ(parse_whole("5", 0, 5), 5u);
    EXPECT_EQ(parse_whole("18446744073709551615", 0, ~0ull), ~0ull);
    EXPECT_FALSE(parse_whole("6", 0, 5));
    EXPECT_FALSE(parse_whole("0", 1, 5));
    EXPECT_FALSE(parse_whole("-1", 0, ~0ull));
    EXPECT_FALSE(parse_whole("+1", 0, 5));
    EXPECT_FALSE(parse_whole("1e3", 0, 10000));
    EXPECT_FALSE(parse_whole(" 1", 0, 5));
    EXPECT_FALSE(parse_whole("", 0, 5));
    EXPECT_FALSE(parse_whole("18446744073709551616", 0, ~0ull));  // one past the largest
}

TEST(ToolsCli, NumbersAndCommaItems) {
    EXPECT_EQ(hype_tools::parse_number("2.5"), 2.5);
    EXPECT_EQ(hype_tools::parse_number("-1e2"), -100.0);
    EXPECT_FALSE(hype_tools::parse_number("nan"));
    EXPECT_FALSE(hype_tools::parse_number("inf"));
    EXPECT_FALSE(hype_tools::parse_number("1x"));
    EXPECT_FALSE(hype_tools::parse_number(""));
    EXPECT_EQ(hype_tools::comma_items("a,b,,c,"), (std::vector<std::string>{"a", "b", "", "c", ""}));
    EXPECT_TRUE(hype_tools::comma_items("").empty());
}

TEST(ToolsCli, TheSharedOptionsParse) {
    const parsed_common p = parse_common({"hype_tool", "a.xml", "--shard", "2/5", "--strict", "--max-cases", "7", "--methods",
                                          "hype,pdm-closed", "b", "--split", "s.json", "--part", "train", "--stride=3"});
    EXPECT_EQ(p.inputs, (std::vector<std::filesystem::path>{"a.xml", "b"}));
    EXPECT_EQ(p.shard.index, 2u);
    EXPECT_EQ(p.shard.count, 5u);
    EXPECT_TRUE(p.shard.mine(7));
    EXPECT_FALSE(p.shard.mine(8));
    EXPECT_TRUE(p.strict);
    EXPECT_FALSE(p.quiet);
    EXPECT_EQ(p.max_cases, 7u);
    EXPECT_EQ(p.methods, (std::vector<std::string>{"hype", "pdm-closed"}));
    EXPECT_EQ(p.split, "s.json");
    EXPECT_EQ(p.part, "train");
    EXPECT_EQ(p.stride, 3);
    const parsed_common d = parse_common({"hype_tool"});
    EXPECT_EQ(d.shard.count, 1u);
    EXPECT_TRUE(d.shard.mine(12));
    EXPECT_TRUE(d.inputs.empty());
}

TEST(ToolsCliDeathTest, ABadCommandLineIsOneLineAndExitCode2) {
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    const auto fails = [](std::vector<std::string> args) { parse_common(std::move(args)); };
    EXPECT_EXIT(fails({"t", "--frobnicate"}), ::testing::ExitedWithCode(2), "^hype_tool: unknown option --frobnicate\nusage: hype_tool");
    EXPECT_EXIT(fails({"t", "--shard", "3/3"}), ::testing::ExitedWithCode(2), "^hype_tool: --shard: '3/3': takes I/N");
    EXPECT_EXIT(fails({"t", "--shard", "1"}), ::testing::ExitedWithCode(2), "--shard: '1': takes I/N");
    EXPECT_EXIT(fails({"t", "--shard", "0/100001"}), ::testing::ExitedWithCode(2), "--shard: '0/100001'");
    EXPECT_EXIT(fails({"t", "--max-cases", "0"}), ::testing::ExitedWithCode(2), "--max-cases: '0' is not a whole number in \\[1, 100000000\\]");
    EXPECT_EXIT(fails({"t", "--stride", "-1"}), ::testing::ExitedWithCode(2), "--stride: '-1' is not a whole number");
    EXPECT_EXIT(fails({"t", "--methods", "hype,,x"}), ::testing::ExitedWithCode(2), "^hype_tool: --methods: an empty name\n");
    std::string many;
    for (std::size_t i = 0; i <= hype_tools::max_method_names; ++i) many += "m,";
    many += "m";
    EXPECT_EXIT(fails({"t", "--methods", many}), ::testing::ExitedWithCode(2), "--methods: more than 256 names");
    EXPECT_EXIT(fails({"t", "--split", "s.json"}), ::testing::ExitedWithCode(2), "^hype_tool: --split and --part go together\n");
    EXPECT_EXIT(fails({"t", "--split", "s.json", "--part", "a/b"}), ::testing::ExitedWithCode(2), "--part: must be a name");
    EXPECT_EXIT(fails({"t", "--max-cases"}), ::testing::ExitedWithCode(2), "^hype_tool: --max-cases");
    EXPECT_EXIT(fails({"t", "--help"}), ::testing::ExitedWithCode(0), "");
}

TEST(ToolsCli, AnOptionalValueJoinsItsOptionOnlyWhenItIsOne) {
    auto joined = [](std::vector<std::string> args) {
        std::vector<char*> argv;
        for (std::string& a : args) argv.push_back(a.data());
        hype_tools::joined_arguments j(static_cast<int>(args.size()), argv.data(), "--learned",
                                       [](const std::string& v) { return v.starts_with("weights"); }, "shipped");
        std::vector<std::string> out;
        for (int i = 0; i < j.argc(); ++i) out.emplace_back(j.argv()[i]);
        EXPECT_EQ(j.argv()[j.argc()], nullptr);
        return out;
    };
    EXPECT_EQ(joined({"t", "--learned", "weights1", "scenes"}), (std::vector<std::string>{"t", "--learned=weights1", "scenes"}));
    EXPECT_EQ(joined({"t", "--learned", "scenes"}), (std::vector<std::string>{"t", "--learned=shipped", "scenes"}));
    EXPECT_EQ(joined({"t", "scenes", "--learned"}), (std::vector<std::string>{"t", "scenes", "--learned=shipped"}));
    EXPECT_EQ(joined({"t", "--learned", "--quiet"}), (std::vector<std::string>{"t", "--learned=shipped", "--quiet"}));
    EXPECT_EQ(joined({"--learned", "weights"}), (std::vector<std::string>{"--learned", "weights"}));  // argv[0] is the program
}

TEST(ToolsCli, TheProgressBarIsOffWhenUnwantedOrStderrIsNoTerminal) {
    EXPECT_FALSE(hype_tools::progress_bar(10, false).on());
    hype_tools::progress_bar bar(10, true);
    EXPECT_EQ(bar.on(), isatty(fileno(stderr)) == 1);
    if (!bar.on()) {
        bar.update(3, "x");
        EXPECT_STREQ(bar.line_break(), "");  // nothing drawn, so nothing to leave
    }
}

std::filesystem::path split_scratch(const std::string& name, const std::string& text) {
    const auto p = std::filesystem::temp_directory_path() / ("hype_tools_split_" + name);
    std::ofstream(p, std::ios::binary) << text;
    return p;
}

TEST(ToolsCli, TheSplitFileGivesTheNamesOfOnePart) {
    const auto p = split_scratch("good.json", R"({"validation": ["a", "b"], "train": ["c"], "note": {"deep": [[1]]}})");
    EXPECT_EQ(hype_tools::split_part(p, "validation", "t"), (std::set<std::string>{"a", "b"}));
    EXPECT_EQ(hype_tools::split_part(p, "train", "t"), (std::set<std::string>{"c"}));
    std::filesystem::remove(p);
}

TEST(ToolsCliDeathTest, ABadSplitFileIsOneLineNamingIt) {
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    const auto truncated = split_scratch("truncated.json", R"({"train": ["a", )");
    EXPECT_EXIT(hype_tools::split_part(truncated, "train", "t"), ::testing::ExitedWithCode(2),
                "^t: [^\n]*truncated.json: the split file is not valid JSON of the expected form: ");
    const auto not_names = split_scratch("numbers.json", R"({"train": ["a", 3]})");
    EXPECT_EXIT(hype_tools::split_part(not_names, "train", "t"), ::testing::ExitedWithCode(2),
                "numbers.json: the split file is not valid JSON of the expected form: entry 1 of 'train' is not a name");
    EXPECT_EXIT(hype_tools::split_part(not_names, "validation", "t"), ::testing::ExitedWithCode(2), "numbers.json has no list 'validation'");
    const auto list = split_scratch("list.json", R"(["train"])");
    EXPECT_EXIT(hype_tools::split_part(list, "train", "t"), ::testing::ExitedWithCode(2), "list.json: [^\n]*not an object of lists of names");
    const auto deep = split_scratch("deep.json", "{\"x\": " + std::string(100000, '[') + std::string(100000, ']') + ", \"train\": [\"a\"]}");
    EXPECT_EQ(hype_tools::split_part(deep, "train", "t"), (std::set<std::string>{"a"}));
    const auto big = split_scratch("big.json", "{\"train\": [\"" + std::string(1u << 20, 'a') + "\"]}");
    EXPECT_EXIT(hype_tools::split_part(big, "train", "t"), ::testing::ExitedWithCode(2), "big.json is over 1 MiB");
    for (const auto& p : {truncated, not_names, list, deep, big}) std::filesystem::remove(p);
}

}  // namespace
