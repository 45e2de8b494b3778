// The tools' one progress bar: on stderr, and only when stderr is a terminal.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <string>
#include <unistd.h>

#include <fmt/format.h>

namespace hype_tools {

/// A progress bar of `total` items on stderr, drawn only when it is wanted (not --quiet) and stderr is a
/// terminal, so a log file or a pipe never gets carriage returns. Messages printed while it is drawn
/// start with line_break() to leave the bar's line.
class progress_bar {
public:
    progress_bar(std::size_t total, bool wanted) : total_(total), on_(wanted && isatty(fileno(stderr)) == 1) {}
    progress_bar(const progress_bar&) = delete;
    progress_bar& operator=(const progress_bar&) = delete;
    ~progress_bar() { finish(); }

    /// Whether the bar is drawn.
    [[nodiscard]] bool on() const { return on_; }

    /// `done` of the total items, and what is being worked on; drawn every `every`-th item and at the last.
    void update(std::size_t done, const std::string& what, std::size_t every = 1) {
        if (!on_ || (every > 1 && done % every != 0 && done + 1 < total_)) return;
        const std::size_t width = 30, filled = total_ ? width * std::min(done, total_) / total_ : width;
        fmt::print(stderr, "\r[{}{}] {}/{}  {:<40.40}", std::string(filled, '#'), std::string(width - filled, ' '), done, total_, what);
        std::fflush(stderr);
        drawn_ = true;
    }

    /// "\n" when the bar has been drawn on the current line (so that a message starts on its own), else "".
    [[nodiscard]] const char* line_break() {
        if (!drawn_) return "";
        drawn_ = false;
        return "\n";
    }

    /// Draws the bar full and ends its line (once; the destructor calls it too).
    void finish() {
        if (!on_ || finished_) return;
        finished_ = true;
        update(total_, "done");
        std::fputc('\n', stderr);
    }

private:
    std::size_t total_;
    bool on_;
    bool drawn_ = false, finished_ = false;
};

}  // namespace hype_tools
