// The tools' command lines, on CLI11 (Debian's libcli11-dev): one parser per tool, built from the
// options every tool shares, with the tools' one-line errors and exit codes.
//
//   --help / -h        the generated help on stdout, exit code 0
//   a bad command line "<tool>: <what is wrong>" and the usage line on stderr, exit code 2
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "numbers.hpp"

namespace hype_tools {

/// The most names --methods takes, in every tool.
inline constexpr std::size_t max_method_names = 256;

/// A CLI11 check: a whole number in [lo, hi] (parse_whole).
inline CLI::Validator whole_in(unsigned long long lo, unsigned long long hi) {
    return CLI::Validator(
        [lo, hi](std::string& v) -> std::string {
            if (parse_whole(v, lo, hi)) return {};
            return "'" + v + "' is not a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
        },
        "", "whole number");
}

/// A CLI11 check: a finite number x with lo < x <= hi (parse_number).
inline CLI::Validator number_above(double lo, double hi) {
    return CLI::Validator(
        [lo, hi](std::string& v) -> std::string {
            const std::optional<double> x = parse_number(v);
            if (x && *x > lo && *x <= hi) return {};
            return fmt::format("'{}' is not a number in ({}, {}]", v, lo, hi);
        },
        "", "number");
}

/// One tool's command line. Build it with the shared options (add_inputs, add_shard, ...) and the
/// tool's own (app().add_option / add_flag, checked with whole_in / number_above), then parse.
class command_line {
public:
    /// `tool` names the program in every message; `description` heads --help and `footer` ends it.
    command_line(std::string tool, const std::string& description, const std::string& footer = {})
        : tool_(std::move(tool)), app_(description, tool_), format_(std::make_shared<CLI::Formatter>()) {
        format_->label("Usage", "usage");
        format_->column_width(34);
        app_.formatter(format_);
        app_.allow_extras();  // unknown options are reported by parse, in the tools' words
        if (!footer.empty()) app_.footer(footer);
    }
    command_line(const command_line&) = delete;
    command_line& operator=(const command_line&) = delete;

    /// The CLI11 app, for the tool's own options.
    [[nodiscard]] CLI::App& app() { return app_; }
    [[nodiscard]] const std::string& tool() const { return tool_; }

    /// The positional DIR_OR_FILE arguments (folders of CommonRoad files, or files).
    void add_inputs(std::vector<std::filesystem::path>& inputs, const std::string& help) {
        app_.add_option("DIR_OR_FILE", inputs, help)->type_name("");
    }

    /// --shard I/N with 0 <= I < N <= 100000.
    void add_shard(shard_option& s, const std::string& what) {
        app_.add_option_function<std::string>(
                "--shard",
                [&s](const std::string& v) {
                    const std::optional<shard_option> p = parse_shard(v);
                    if (!p) throw CLI::ValidationError("--shard", "'" + v + "': takes I/N with 0 <= I < N <= 100000");
                    s = *p;
                },
                "only the " + what + " whose index % N == I (split a sweep over processes)")
            ->type_name("I/N");
    }

    /// Option `name` taking a whole number in [lo, hi] (whole_in) into `v`.
    template <class T>
    CLI::Option* add_whole(const std::string& name, T& v, unsigned long long lo, unsigned long long hi, const std::string& help) {
        return app_.add_option(name, v, help)->check(whole_in(lo, hi))->type_name("N");
    }

    /// Option `name` taking a number x with lo < x <= hi (number_above) into `v`.
    CLI::Option* add_number(const std::string& name, double& v, double lo, double hi, const std::string& help) {
        return app_.add_option(name, v, help)->check(number_above(lo, hi))->type_name("X");
    }

    /// --strict (stop at the first file that cannot be read) and --quiet (no progress bar, no per-case messages).
    void add_strict_quiet(bool& strict, bool& quiet) {
        app_.add_flag("--strict", strict, "stop at the first file that cannot be read (exit code 1)");
        app_.add_flag("--quiet", quiet, "no progress bar, no per-case messages");
    }

    /// --split FILE --part NAME: only the files that list NAME of the split file names (split_part).
    void add_split(std::filesystem::path& file, std::string& part) {
        app_.add_option("--split", file, "a split file (JSON: {\"train\": [names], ...}; tools/train/split.json)")->type_name("FILE");
        app_.add_option("--part", part, "the list of the split file to keep (by file stem, file name or scenario id)")
            ->type_name("NAME")
            ->check(CLI::Validator(
                [](std::string& v) -> std::string {
                    if (!v.empty() && v.size() <= 64 &&
                        v.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") == std::string::npos)
                        return {};
                    return "must be a name of at most 64 letters, digits, '_' or '-'";
                },
                "NAME"));
        checks_.push_back([this, &file, &part] {
            if (file.empty() != part.empty()) fail("--split and --part go together");
        });
    }

    /// --max-cases N (1 to 100000000): stop after N `what` of this shard.
    void add_max_cases(std::size_t& n, const std::string& what) {
        add_whole("--max-cases", n, 1, 100'000'000, "stop after N " + what + " of this shard");
    }

    /// --methods M,M,...: at most max_method_names names, none empty.
    void add_methods(std::vector<std::string>& methods, const std::string& help) {
        app_.add_option_function<std::string>(
                "--methods",
                [&methods](const std::string& v) {
                    methods = comma_items(v);
                    if (methods.empty() || std::ranges::find(methods, "") != methods.end())
                        throw CLI::ValidationError("--methods", "an empty name");
                    if (methods.size() > max_method_names)
                        throw CLI::ValidationError("--methods", "more than " + std::to_string(max_method_names) + " names");
                },
                help)
            ->type_name("M,M,...");
    }

    /// A check run after parsing, when every option has its value (call fail() in it).
    void add_check(std::function<void()> check) { checks_.push_back(std::move(check)); }

    /// Parses the command line: --help prints the help and exits with 0; a bad command line exits with 2
    /// (fail); an argument that starts with '-' and is no option is "unknown option ...". For an option
    /// with an optional value in the next argument, pass joined_arguments' argc and argv.
    void parse(int argc, char** argv) {
        try {
            app_.parse(argc, argv);
        } catch (const CLI::CallForHelp&) {
            std::printf("%s", app_.help().c_str());
            std::exit(0);
        } catch (const CLI::ParseError& e) {
            fail(e.what());
        }
        for (const std::string& extra : app_.remaining())
            if (extra.size() > 1 && extra[0] == '-') fail("unknown option " + extra);
        if (!app_.remaining().empty()) fail("unexpected argument " + app_.remaining().front());
        for (const auto& check : checks_) check();
    }

    /// A bad command line: "<tool>: <msg>" and the usage line on stderr; exit code 2.
    [[noreturn]] void fail(const std::string& msg) const {
        fmt::print(stderr, "{}: {}\n{}  (--help: every option)\n", tool_, msg,
                     format_->make_usage(&app_, tool_).c_str());
        std::exit(2);
    }

private:
    std::string tool_;
    CLI::App app_;
    std::shared_ptr<CLI::Formatter> format_;
    std::vector<std::function<void()>> checks_;
};

/// The arguments of a command line with an option that takes an optional value in the next argument
/// (`--learned [DIR]`): where `option` is followed by an argument that `is_value` accepts, the two become
/// one, "option=value"; a lone `option` becomes "option=<lone>". CLI11 then reads an option with one
/// value, and the next argument stays what it is (a positional input). argv() gives the rewritten array
/// for command_line::parse.
class joined_arguments {
public:
    joined_arguments(int argc, char** argv, const std::string& option, const std::function<bool(const std::string&)>& is_value,
                     const std::string& lone) {
        for (int i = 0; i < argc; ++i) {
            std::string a = argv[i];
            if (i > 0 && a == option) a += "=" + (i + 1 < argc && argv[i + 1][0] != '-' && is_value(argv[i + 1]) ? std::string(argv[++i]) : lone);
            args_.push_back(std::move(a));
        }
        for (std::string& a : args_) ptrs_.push_back(a.data());
        ptrs_.push_back(nullptr);
    }
    [[nodiscard]] int argc() const { return static_cast<int>(args_.size()); }
    [[nodiscard]] char** argv() { return ptrs_.data(); }

private:
    std::vector<std::string> args_;
    std::vector<char*> ptrs_;
};

}  // namespace hype_tools
