#pragma once
/// \file
/// hype::nn::json_reader: a minimal pull reader of JSON text (objects, arrays, strings, numbers,
/// true/false/null), the one the safetensors reader parses its header with and the tools read their
/// small JSON files (split files) with. The caller walks the text token by token (expect('{'), string(),
/// comma(), ...); every problem is a hype::parse_error that names the text's source and the byte.

#include <cctype>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include "hype/core/error.hpp"

namespace hype::nn {

/// A minimal JSON reader over a text it does not own. Errors are hype::parse_error with the message
/// "<name>: <subject> is not valid JSON of the expected form: <what> at byte <offset>".
///
/// Lifetimes: `name` and `subject` are copied (the reader owns them, so a temporary such as
/// `path.string()` is fine); the text is viewed, not copied, and must outlive the reader (a temporary
/// std::string is refused at compile time).
class json_reader {
public:
    /// How deeply skip_value() follows nested arrays and objects before it throws.
    static constexpr int max_depth = 64;

    /// Reads `text` (viewed: it must outlive the reader); `name` (the file's name or path) and `subject`
    /// (what the text is: "safetensors header", "the split file") name it in error messages.
    json_reader(std::string_view text, std::string name, std::string subject)
        : s_(text), name_(std::move(name)), subject_(std::move(subject)) {}
    /// The reader views its text, so the text cannot be a temporary std::string.
    template <class S>
        requires std::is_same_v<S, std::string>
    json_reader(S&& text, std::string name, std::string subject) = delete;

    /// The name given to the constructor (used in error messages).
    [[nodiscard]] const std::string& name() const noexcept { return name_; }
    /// The byte offset of the next character to read.
    [[nodiscard]] std::size_t position() const noexcept { return pos_; }

    /// Skips spaces, tabs and line ends.
    void skip_ws() {
        while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\n' || s_[pos_] == '\r' || s_[pos_] == '\t')) ++pos_;
    }
    /// Whether the next character after white space is `c` (not consumed).
    [[nodiscard]] bool peek(char c) {
        skip_ws();
        return pos_ < s_.size() && s_[pos_] == c;
    }
    /// Consumes the character `c` after white space; throws if the next character is another.
    void expect(char c) {
        skip_ws();
        if (pos_ >= s_.size() || s_[pos_] != c) fail(std::string("expected '") + c + "'");
        ++pos_;
    }
    /// Whether only white space is left.
    [[nodiscard]] bool at_end() {
        skip_ws();
        return pos_ >= s_.size();
    }
    /// A string value, its escapes decoded (\uXXXX as UTF-8; surrogate pairs kept as two code units).
    [[nodiscard]] std::string string() {
        expect('"');
        std::string out;
        while (true) {
            if (pos_ >= s_.size()) fail("unterminated string");
            const char c = s_[pos_++];
            if (c == '"') break;
            if (static_cast<unsigned char>(c) < 0x20) fail("control character in a string");
            if (c != '\\') {
                out += c;
                continue;
            }
            if (pos_ >= s_.size()) fail("unterminated escape");
            const char e = s_[pos_++];
            switch (e) {
                case '"': out += '"'; break;
                case '\\': out += '\\'; break;
                case '/': out += '/'; break;
                case 'b': out += '\b'; break;
                case 'f': out += '\f'; break;
                case 'n': out += '\n'; break;
                case 'r': out += '\r'; break;
                case 't': out += '\t'; break;
                case 'u': {
                    if (pos_ + 4 > s_.size()) fail("short \\u escape");
                    unsigned v = 0;
                    for (int k = 0; k < 4; ++k) {
                        const char h = s_[pos_++];
                        v <<= 4;
                        if (h >= '0' && h <= '9') v |= static_cast<unsigned>(h - '0');
                        else if (h >= 'a' && h <= 'f') v |= static_cast<unsigned>(h - 'a' + 10);
                        else if (h >= 'A' && h <= 'F') v |= static_cast<unsigned>(h - 'A' + 10);
                        else fail("bad \\u escape");
                    }
                    // UTF-8 encode (surrogate pairs are kept as two code units; names are ASCII in practice).
                    if (v < 0x80) out += static_cast<char>(v);
                    else if (v < 0x800) {
                        out += static_cast<char>(0xc0 | (v >> 6));
                        out += static_cast<char>(0x80 | (v & 0x3f));
                    } else {
                        out += static_cast<char>(0xe0 | (v >> 12));
                        out += static_cast<char>(0x80 | ((v >> 6) & 0x3f));
                        out += static_cast<char>(0x80 | (v & 0x3f));
                    }
                    break;
                }
                default: fail("bad escape");
            }
        }
        return out;
    }
    /// A non-negative integer of at most 19 digits (no fraction, no exponent).
    [[nodiscard]] std::uint64_t integer() {
        skip_ws();
        const std::size_t start = pos_;
        while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
        if (pos_ == start) fail("expected a non-negative integer");
        if (pos_ < s_.size() && (s_[pos_] == '.' || s_[pos_] == 'e' || s_[pos_] == 'E')) fail("expected an integer");
        if (pos_ - start > 19) fail("integer too large");
        std::uint64_t v = 0;
        for (std::size_t i = start; i < pos_; ++i) v = v * 10 + static_cast<std::uint64_t>(s_[i] - '0');
        return v;
    }
    /// Skips any JSON value (used for unknown keys), nested at most max_depth deep.
    void skip_value(int depth = 1) {
        skip_ws();
        if (pos_ >= s_.size()) fail("unexpected end");
        if (depth > max_depth) fail("nested deeper than " + std::to_string(max_depth) + " levels");
        const char c = s_[pos_];
        if (c == '"') {
            (void)string();
        } else if (c == '{') {
            expect('{');
            if (peek('}')) {
                expect('}');
                return;
            }
            do {
                (void)string();
                expect(':');
                skip_value(depth + 1);
            } while (comma());
            expect('}');
        } else if (c == '[') {
            expect('[');
            if (peek(']')) {
                expect(']');
                return;
            }
            do skip_value(depth + 1);
            while (comma());
            expect(']');
        } else if (s_.substr(pos_, 4) == "true" || s_.substr(pos_, 4) == "null") {
            pos_ += 4;
        } else if (s_.substr(pos_, 5) == "false") {
            pos_ += 5;
        } else if (c == '-' || (c >= '0' && c <= '9')) {
            ++pos_;
            while (pos_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '.' ||
                                        s_[pos_] == 'e' || s_[pos_] == 'E' || s_[pos_] == '+' || s_[pos_] == '-'))
                ++pos_;
        } else {
            fail("unexpected character");
        }
    }
    /// Consumes a ',' if one comes next (after white space) and says whether it did.
    bool comma() {
        if (peek(',')) {
            expect(',');
            return true;
        }
        return false;
    }
    /// Throws the reader's hype::parse_error for `what` at the current byte (also for the caller's own
    /// checks of the structure, e.g. "trailing characters").
    [[noreturn]] void fail(const std::string& what) const {
        throw parse_error(name_ + ": " + subject_ + " is not valid JSON of the expected form: " + what + " at byte " +
                          std::to_string(pos_));
    }

private:
    std::string_view s_;
    std::string name_;
    std::string subject_;
    std::size_t pos_ = 0;
};

}  // namespace hype::nn
