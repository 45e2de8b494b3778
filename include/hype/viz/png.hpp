#pragma once
/// \file
/// A minimal PNG encoder (8-bit grayscale, RGB or RGBA, no compression: zlib "stored" blocks), so that
/// examples and tools can write images without an imaging library. Files are valid PNG that any viewer
/// opens; they are larger than compressed ones.

#include <array>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"

namespace hype::viz {

namespace detail {

inline std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0) noexcept {
    static const std::array<std::uint32_t, 256> table = [] {
        std::array<std::uint32_t, 256> t{};
        for (std::uint32_t n = 0; n < 256; ++n) {
            std::uint32_t c = n;
            for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xedb88320u ^ (c >> 1) : c >> 1;
            t[n] = c;
        }
        return t;
    }();
    crc = ~crc;
    for (std::uint8_t b : bytes) crc = table[(crc ^ b) & 0xffu] ^ (crc >> 8);
    return ~crc;
}

inline void put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
    out.push_back(static_cast<std::uint8_t>(v >> 24));
    out.push_back(static_cast<std::uint8_t>(v >> 16));
    out.push_back(static_cast<std::uint8_t>(v >> 8));
    out.push_back(static_cast<std::uint8_t>(v));
}

inline void chunk(std::vector<std::uint8_t>& out, const char type[5], std::span<const std::uint8_t> data) {
    put32(out, static_cast<std::uint32_t>(data.size()));
    const std::size_t start = out.size();
    out.insert(out.end(), type, type + 4);
    out.insert(out.end(), data.begin(), data.end());
    put32(out, crc32(std::span<const std::uint8_t>(out).subspan(start)));
}

}  // namespace detail

/// Encodes a `width` x `height` image with `channels` (1 gray, 3 RGB, 4 RGBA) 8-bit samples per pixel,
/// rows top to bottom, as PNG bytes. Throws hype::invalid_argument on inconsistent sizes.
[[nodiscard]] inline std::vector<std::uint8_t> encode_png(std::span<const std::uint8_t> pixels, int width, int height,
                                                          int channels) {
    if (width <= 0 || height <= 0 || (channels != 1 && channels != 3 && channels != 4))
        throw invalid_argument("encode_png: bad image size or channel count");
    const std::size_t row_bytes = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
    if (pixels.size() != row_bytes * static_cast<std::size_t>(height))
        throw invalid_argument("encode_png: pixel buffer size does not match width x height x channels");
    std::vector<std::uint8_t> out{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    std::vector<std::uint8_t> ihdr;
    detail::put32(ihdr, static_cast<std::uint32_t>(width));
    detail::put32(ihdr, static_cast<std::uint32_t>(height));
    const std::uint8_t color_type = channels == 1 ? 0 : (channels == 3 ? 2 : 6);
    ihdr.insert(ihdr.end(), {8, color_type, 0, 0, 0});
    detail::chunk(out, "IHDR", ihdr);
    // Raw scanlines, each prefixed with filter type 0, wrapped in zlib stored blocks (<= 65535 bytes).
    std::vector<std::uint8_t> raw;
    raw.reserve((row_bytes + 1) * static_cast<std::size_t>(height));
    for (int y = 0; y < height; ++y) {
        raw.push_back(0);
        const auto* row = pixels.data() + static_cast<std::size_t>(y) * row_bytes;
        raw.insert(raw.end(), row, row + row_bytes);
    }
    std::vector<std::uint8_t> z{0x78, 0x01};
    std::uint32_t a = 1, b = 0;  // Adler-32
    for (std::uint8_t v : raw) {
        a = (a + v) % 65521u;
        b = (b + a) % 65521u;
    }
    for (std::size_t pos = 0; pos < raw.size() || pos == 0;) {
        const std::size_t n = std::min<std::size_t>(65535, raw.size() - pos);
        const bool last = pos + n >= raw.size();
        z.push_back(last ? 1 : 0);
        z.push_back(static_cast<std::uint8_t>(n & 0xff));
        z.push_back(static_cast<std::uint8_t>(n >> 8));
        z.push_back(static_cast<std::uint8_t>(~n & 0xff));
        z.push_back(static_cast<std::uint8_t>((~n >> 8) & 0xff));
        z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos), raw.begin() + static_cast<std::ptrdiff_t>(pos + n));
        pos += n;
        if (last) break;
    }
    detail::put32(z, (b << 16) | a);
    detail::chunk(out, "IDAT", z);
    detail::chunk(out, "IEND", {});
    return out;
}

/// Writes PNG bytes to a file; throws hype::invalid_argument if it cannot be written.
inline void write_file(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
    std::ofstream f(path, std::ios::binary);
    if (!f) throw invalid_argument("cannot open " + path.string() + " for writing");
    f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!f) throw invalid_argument("cannot write " + path.string());
}

/// Base64 (RFC 4648) of bytes, e.g. to embed a PNG in an SVG as a data URI.
[[nodiscard]] inline std::string base64(std::span<const std::uint8_t> bytes) {
    static constexpr char alphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    std::size_t i = 0;
    for (; i + 3 <= bytes.size(); i += 3) {
        const std::uint32_t v = (std::uint32_t{bytes[i]} << 16) | (std::uint32_t{bytes[i + 1]} << 8) | bytes[i + 2];
        for (int k = 3; k >= 0; --k) out.push_back(alphabet[(v >> (6 * k)) & 63u]);
    }
    if (i < bytes.size()) {
        std::uint32_t v = std::uint32_t{bytes[i]} << 16;
        if (i + 1 < bytes.size()) v |= std::uint32_t{bytes[i + 1]} << 8;
        out.push_back(alphabet[(v >> 18) & 63u]);
        out.push_back(alphabet[(v >> 12) & 63u]);
        out.push_back(i + 1 < bytes.size() ? alphabet[(v >> 6) & 63u] : '=');
        out.push_back('=');
    }
    return out;
}

}  // namespace hype::viz
