#pragma once
/// \file
/// A reader of the safetensors format (the weight files PyTorch users exchange):
///   8 bytes   N, the header length, unsigned 64-bit little-endian;
///   N bytes   a JSON object: tensor name -> {"dtype": "F32", "shape": [..], "data_offsets": [begin, end]},
///             and optionally "__metadata__": {string: string};
///   the rest  the tensors' raw little-endian bytes; offsets are relative to its start.
/// Every structural problem is a hype::parse_error naming the file and what is wrong: a truncated file, a
/// header that is not JSON or not of that form (it is read with hype::nn::json_reader, hype/nn/json.hpp),
/// an unknown dtype, offsets out of range or not matching the shape, overlapping tensors or holes between
/// them (the format allows neither).
///
/// Limits (past one, a hype::parse_error): the file at most `safetensors_limits::max_file_bytes` (4 GiB),
/// the header at most `max_header_bytes` (100 MB, as the safetensors library), JSON nested at most
/// `max_json_depth` (64) levels, a tensor at most `max_tensor_elements` (2^40) elements.
///
/// Values load as float32: F32 directly, F64, F16, BF16 and the integer types converted (masks and indices
/// in fixtures); load_into, which loads weights, accepts only the float types. Names are those of PyTorch's
/// state_dict(). load_into() checks a tensor against the shape an architecture expects and names the
/// tensor and the expectation when it does not match.

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <new>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/nn/json.hpp"
#include "hype/nn/tensor.hpp"

namespace hype::nn {

/// The reader's bounds on what a file may ask for (see the file comment).
struct safetensors_limits {
    static constexpr std::uint64_t max_file_bytes = std::uint64_t{1} << 32;
    static constexpr std::uint64_t max_header_bytes = 100'000'000;
    static constexpr int max_json_depth = json_reader::max_depth;
    static constexpr std::uint64_t max_tensor_elements = std::uint64_t{1} << 40;
};

namespace detail {

inline float half_to_float(std::uint16_t h) noexcept {
    const std::uint32_t sign = (h >> 15) & 1u, exp = (h >> 10) & 0x1fu, man = h & 0x3ffu;
    float v;
    if (exp == 0) v = std::ldexp(static_cast<float>(man), -24);
    else if (exp == 31) v = man ? std::numeric_limits<float>::quiet_NaN() : std::numeric_limits<float>::infinity();
    else v = std::ldexp(static_cast<float>(man | 0x400u), static_cast<int>(exp) - 25);
    return sign ? -v : v;
}

}  // namespace detail

class safetensors_file {
public:
    struct entry {
        std::string dtype;   ///< "F32", "F64", "F16", "BF16", "I64", ...
        shape dims;
        std::size_t begin = 0, end = 0;  ///< byte offsets in the data section
    };

    /// Reads and validates a file.
    [[nodiscard]] static safetensors_file read(const std::filesystem::path& path) {
        std::error_code ec;
        if (std::filesystem::is_directory(path, ec)) throw parse_error(path.string() + ": is a directory, not a file");
        std::ifstream f(path, std::ios::binary);
        if (!f) throw parse_error(path.string() + ": cannot open");
        const std::uintmax_t size = std::filesystem::file_size(path, ec);
        if (!ec && size > safetensors_limits::max_file_bytes)
            throw parse_error(path.string() + ": " + std::to_string(size) + " bytes, more than the limit of " +
                              std::to_string(safetensors_limits::max_file_bytes));
        std::vector<std::uint8_t> bytes;
        try {
            bytes.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
        } catch (const std::bad_alloc&) {
            throw parse_error(path.string() + ": out of memory reading the file");
        } catch (const std::length_error&) {
            throw parse_error(path.string() + ": out of memory reading the file");
        }
        if (f.bad()) throw parse_error(path.string() + ": error while reading the file");
        return parse(std::move(bytes), path.string());
    }

    /// Validates bytes already in memory; `name` is used in error messages.
    [[nodiscard]] static safetensors_file parse(std::vector<std::uint8_t> bytes, std::string name) {
        safetensors_file out;
        out.name_ = std::move(name);
        const std::string& nm = out.name_;
        if (bytes.size() < 8) throw parse_error(nm + ": truncated: " + std::to_string(bytes.size()) + " bytes, not even the header length");
        std::uint64_t n = 0;
        for (int i = 7; i >= 0; --i) n = (n << 8) | bytes[static_cast<std::size_t>(i)];
        if (n > safetensors_limits::max_header_bytes)
            throw parse_error(nm + ": the header length " + std::to_string(n) + " is more than the limit of " +
                              std::to_string(safetensors_limits::max_header_bytes) + " bytes");
        if (n > bytes.size() - 8) throw parse_error(nm + ": truncated: the header says " + std::to_string(n) + " bytes, the file has " + std::to_string(bytes.size() - 8) + " after the length");
        const std::string_view header(reinterpret_cast<const char*>(bytes.data() + 8), static_cast<std::size_t>(n));
        out.data_offset_ = 8 + static_cast<std::size_t>(n);
        const std::size_t data_size = bytes.size() - out.data_offset_;
        json_reader j(header, nm, "safetensors header");
        j.expect('{');
        if (!j.peek('}')) {
            do {
                const std::string key = j.string();
                j.expect(':');
                if (key == "__metadata__") {
                    j.expect('{');
                    if (!j.peek('}')) {
                        do {
                            const std::string k = j.string();
                            j.expect(':');
                            out.metadata_[k] = j.string();
                        } while (j.comma());
                    }
                    j.expect('}');
                    continue;
                }
                if (out.entries_.count(key)) throw parse_error(nm + ": tensor '" + key + "' appears twice");
                entry e;
                bool has_dtype = false, has_shape = false, has_offsets = false;
                j.expect('{');
                if (!j.peek('}')) {
                    do {
                        const std::string field = j.string();
                        j.expect(':');
                        if (field == "dtype") {
                            e.dtype = j.string();
                            has_dtype = true;
                        } else if (field == "shape") {
                            j.expect('[');
                            std::vector<std::uint64_t> dims;
                            if (!j.peek(']')) {
                                do dims.push_back(j.integer());
                                while (j.comma());
                            }
                            j.expect(']');
                            if (dims.size() > 4) throw parse_error(nm + ": tensor '" + key + "' has " + std::to_string(dims.size()) + " dimensions (at most 4 supported)");
                            // The element count, checked before it is multiplied out (no overflow).
                            std::uint64_t count = 1;
                            for (std::uint64_t d : dims) {
                                if (d != 0 && count > safetensors_limits::max_tensor_elements / d)
                                    throw parse_error(nm + ": tensor '" + key + "' has more than 2^40 elements");
                                count *= d;
                            }
                            e.dims.rank = dims.size();
                            for (std::size_t i = 0; i < dims.size(); ++i) e.dims.d[i] = static_cast<std::size_t>(dims[i]);
                            has_shape = true;
                        } else if (field == "data_offsets") {
                            j.expect('[');
                            e.begin = static_cast<std::size_t>(j.integer());
                            j.expect(',');
                            e.end = static_cast<std::size_t>(j.integer());
                            j.expect(']');
                            has_offsets = true;
                        } else {
                            j.skip_value();
                        }
                    } while (j.comma());
                }
                j.expect('}');
                if (!has_dtype || !has_shape || !has_offsets)
                    throw parse_error(nm + ": tensor '" + key + "' lacks dtype, shape or data_offsets");
                const std::size_t width = dtype_size(e.dtype);
                if (width == 0) throw parse_error(nm + ": tensor '" + key + "' has unknown dtype '" + e.dtype + "'");
                if (e.end < e.begin || e.end > data_size)
                    throw parse_error(nm + ": tensor '" + key + "' has data offsets [" + std::to_string(e.begin) + ", " +
                                      std::to_string(e.end) + "] outside the " + std::to_string(data_size) + " data bytes");
                const std::size_t numel = e.dims.rank == 0 ? 1 : e.dims.numel();
                if (e.end - e.begin != numel * width)
                    throw parse_error(nm + ": tensor '" + key + "' has " + std::to_string(e.end - e.begin) + " bytes but shape " +
                                      e.dims.str() + " of " + e.dtype + " needs " + std::to_string(numel * width));
                out.entries_.emplace(key, e);
            } while (j.comma());
        }
        j.expect('}');
        if (!j.at_end()) j.fail("trailing characters after the header object");
        // The tensors must tile the data section: no overlap, no hole.
        std::vector<std::pair<std::size_t, const std::string*>> spans;
        for (const auto& [k, e] : out.entries_)
            if (e.end > e.begin) spans.emplace_back(e.begin, &k);
        std::sort(spans.begin(), spans.end());
        std::size_t at = 0;
        for (const auto& [b, k] : spans) {
            const entry& e = out.entries_.at(*k);
            if (b < at) throw parse_error(nm + ": tensor '" + *k + "' overlaps the tensor before it (bytes " + std::to_string(b) + " < " + std::to_string(at) + ")");
            if (b > at) throw parse_error(nm + ": a hole of " + std::to_string(b - at) + " bytes before tensor '" + *k + "'");
            at = e.end;
        }
        if (at != data_size) throw parse_error(nm + ": " + std::to_string(data_size - at) + " data bytes after the last tensor");
        out.bytes_ = std::move(bytes);
        return out;
    }

    [[nodiscard]] const std::string& name() const noexcept { return name_; }
    [[nodiscard]] const std::map<std::string, entry>& entries() const noexcept { return entries_; }
    [[nodiscard]] const std::map<std::string, std::string>& metadata() const noexcept { return metadata_; }
    [[nodiscard]] bool contains(const std::string& key) const { return entries_.count(key) != 0; }

    /// The tensor `key` as float32. Throws hype::parse_error if it is missing or not a float dtype.
    [[nodiscard]] tensor get(const std::string& key) const {
        const entry& e = find(key);
        tensor t;
        try {
            t = tensor(e.dims.rank == 0 ? shape{1} : e.dims);
        } catch (const std::bad_alloc&) {
            throw parse_error(name_ + ": tensor '" + key + "': out of memory for " + e.dims.str() + " as float32");
        }
        copy_floats(key, e, t.data());
        return t;
    }

    /// The stored little-endian bytes of tensor `key` (of its entry's dtype and shape). Throws
    /// hype::parse_error if it is missing.
    [[nodiscard]] std::span<const std::uint8_t> bytes(const std::string& key) const {
        const entry& e = find(key);
        return {bytes_.data() + data_offset_ + e.begin, e.end - e.begin};
    }
    /// The entry (dtype, shape, offsets) of tensor `key`. Throws hype::parse_error if it is missing.
    [[nodiscard]] const entry& info(const std::string& key) const { return find(key); }

    /// Loads tensor `key` into `dst`, which must have the shape the architecture expects; records the
    /// name as used. Errors name the tensor and the expectation.
    void load_into(const std::string& key, tensor& dst, const shape& expected) const {
        const auto it = entries_.find(key);
        if (it == entries_.end())
            throw parse_error(name_ + ": missing tensor '" + key + "' (expected F32 " + expected.str() + ")");
        const entry& e = it->second;
        if (!(e.dims == expected))
            throw parse_error(name_ + ": tensor '" + key + "' has shape " + e.dims.str() + ", expected " + expected.str());
        if (e.dtype != "F32" && e.dtype != "F64" && e.dtype != "F16" && e.dtype != "BF16")
            throw parse_error(name_ + ": tensor '" + key + "' has dtype " + e.dtype + ", expected F32");
        dst.resize(expected);
        copy_floats(key, e, dst.data());
        used_.insert(key);
    }

    /// Throws unless every tensor of the file was loaded by load_into (catches a file made for another
    /// architecture or configuration).
    void require_all_used() const {
        for (const auto& [k, e] : entries_)
            if (!used_.count(k)) throw parse_error(name_ + ": unexpected tensor '" + k + "' (not part of the architecture)");
    }

private:
    static std::size_t dtype_size(const std::string& d) noexcept {
        if (d == "F64" || d == "I64" || d == "U64") return 8;
        if (d == "F32" || d == "I32" || d == "U32") return 4;
        if (d == "F16" || d == "BF16" || d == "I16" || d == "U16") return 2;
        if (d == "I8" || d == "U8" || d == "BOOL") return 1;
        return 0;
    }
    const entry& find(const std::string& key) const {
        const auto it = entries_.find(key);
        if (it == entries_.end()) throw parse_error(name_ + ": missing tensor '" + key + "'");
        return it->second;
    }
    void copy_floats(const std::string& key, const entry& e, float* out) const {
        const std::uint8_t* p = bytes_.data() + data_offset_ + e.begin;
        const std::size_t n = e.dims.rank == 0 ? 1 : e.dims.numel();
        auto u = [&](std::size_t i, int w) {
            std::uint64_t v = 0;
            for (int b = w - 1; b >= 0; --b) v = (v << 8) | p[i * static_cast<std::size_t>(w) + static_cast<std::size_t>(b)];
            return v;
        };
        if (e.dtype == "F32") {
            for (std::size_t i = 0; i < n; ++i) out[i] = std::bit_cast<float>(static_cast<std::uint32_t>(u(i, 4)));
        } else if (e.dtype == "F64") {
            for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(std::bit_cast<double>(u(i, 8)));
        } else if (e.dtype == "F16") {
            for (std::size_t i = 0; i < n; ++i) out[i] = detail::half_to_float(static_cast<std::uint16_t>(u(i, 2)));
        } else if (e.dtype == "BF16") {
            for (std::size_t i = 0; i < n; ++i) out[i] = std::bit_cast<float>(static_cast<std::uint32_t>(u(i, 2) << 16));
        } else if (e.dtype == "U8" || e.dtype == "BOOL") {
            for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(p[i]);
        } else if (e.dtype == "I8") {
            for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(static_cast<std::int8_t>(p[i]));
        } else if (e.dtype == "I16" || e.dtype == "I32" || e.dtype == "I64") {
            const int w = e.dtype == "I16" ? 2 : (e.dtype == "I32" ? 4 : 8);
            for (std::size_t i = 0; i < n; ++i) {
                std::uint64_t v = u(i, w);
                if (w < 8 && (v >> (8 * w - 1)) & 1u) v |= ~std::uint64_t{0} << (8 * w);  // sign-extend
                out[i] = static_cast<float>(static_cast<std::int64_t>(v));
            }
        } else {
            throw parse_error(name_ + ": tensor '" + key + "' has dtype " + e.dtype + ", which does not convert to float");
        }
    }

    std::string name_;
    std::vector<std::uint8_t> bytes_;
    std::size_t data_offset_ = 0;
    std::map<std::string, entry> entries_;
    std::map<std::string, std::string> metadata_;
    mutable std::set<std::string> used_;
};

/// One tensor of any safetensors dtype for write_safetensors: its dtype name ("F32", "U8", "I32", "I64",
/// ...), its shape (any rank; empty: a scalar) and its data as little-endian bytes, which must be
/// exactly the shape's element count times the dtype's width. The bytes are viewed, not copied: they
/// must outlive the write_safetensors call.
struct raw_tensor {
    std::string dtype;
    std::vector<std::size_t> shape;
    std::span<const std::uint8_t> bytes;
};

/// Writes tensors (name -> raw_tensor) as a safetensors file, in name order, the header padded to a
/// multiple of 8 bytes; `metadata` goes into "__metadata__". Throws hype::invalid_argument for an
/// unknown dtype, bytes that do not match the shape, or a file that cannot be written.
inline void write_safetensors(const std::filesystem::path& path, const std::map<std::string, raw_tensor>& tensors,
                              const std::map<std::string, std::string>& metadata = {}) {
    auto quoted = [](const std::string& v) {
        std::string o(1, '"');
        for (char c : v) {
            if (c == '"' || c == '\\') {
                o += '\\';
                o += c;
            } else if (c == '\n') {
                o += "\\n";
            } else if (static_cast<unsigned char>(c) < 0x20) {
                throw invalid_argument("write_safetensors: a control character in a name or metadata value");
            } else {
                o += c;
            }
        }
        o += '"';
        return o;
    };
    auto width = [](const std::string& d) -> std::size_t {
        if (d == "F64" || d == "I64" || d == "U64") return 8;
        if (d == "F32" || d == "I32" || d == "U32") return 4;
        if (d == "F16" || d == "BF16" || d == "I16" || d == "U16") return 2;
        if (d == "I8" || d == "U8" || d == "BOOL") return 1;
        return 0;
    };
    // Built with appends only (GCC 12 warns, wrongly, about some chains of string operator+).
    std::string header = "{";
    std::size_t offset = 0;
    bool first = true;
    for (const auto& [name, t] : tensors) {
        const std::size_t w = width(t.dtype);
        if (w == 0) throw invalid_argument("write_safetensors: tensor '" + name + "' has unknown dtype '" + t.dtype + "'");
        std::size_t numel = 1;
        for (std::size_t d : t.shape) numel *= d;
        if (numel * w != t.bytes.size())
            throw invalid_argument("write_safetensors: tensor '" + name + "' has " + std::to_string(t.bytes.size()) +
                                   " bytes, its shape needs " + std::to_string(numel * w));
        if (!first) header += ',';
        header += quoted(name);
        header += ":{\"dtype\":\"";
        header += t.dtype;
        header += "\",\"shape\":[";
        for (std::size_t i = 0; i < t.shape.size(); ++i) {
            if (i) header += ',';
            header += std::to_string(t.shape[i]);
        }
        header += "],\"data_offsets\":[";
        header += std::to_string(offset);
        header += ',';
        header += std::to_string(offset + t.bytes.size());
        header += "]}";
        offset += t.bytes.size();
        first = false;
    }
    if (!metadata.empty()) {
        if (!first) header += ',';
        header += "\"__metadata__\":{";
        bool f = true;
        for (const auto& [k, v] : metadata) {
            if (!f) header += ',';
            header += quoted(k);
            header += ':';
            header += quoted(v);
            f = false;
        }
        header += '}';
    }
    header += '}';
    header.append((8 - header.size() % 8) % 8, ' ');
    std::ofstream out(path, std::ios::binary);
    if (!out) throw invalid_argument("write_safetensors: cannot open " + path.string());
    const std::uint64_t n = header.size();
    for (int i = 0; i < 8; ++i) out.put(static_cast<char>((n >> (8 * i)) & 0xffu));
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    for (const auto& [name, t] : tensors)
        out.write(reinterpret_cast<const char*>(t.bytes.data()), static_cast<std::streamsize>(t.bytes.size()));
    if (!out) throw invalid_argument("write_safetensors: cannot write " + path.string());
}

/// The little-endian bytes of float32 values (for raw_tensor).
[[nodiscard]] inline std::vector<std::uint8_t> float_bytes(std::span<const float> values) {
    std::vector<std::uint8_t> b(values.size() * 4);
    for (std::size_t k = 0; k < values.size(); ++k) {
        const std::uint32_t u = std::bit_cast<std::uint32_t>(values[k]);
        for (std::size_t i = 0; i < 4; ++i) b[4 * k + i] = static_cast<std::uint8_t>((u >> (8 * i)) & 0xffu);
    }
    return b;
}

/// Writes float32 tensors (name -> tensor) as a safetensors file (see the raw_tensor overload).
inline void write_safetensors(const std::filesystem::path& path, const std::map<std::string, const tensor*>& tensors,
                              const std::map<std::string, std::string>& metadata = {}) {
    std::vector<std::vector<std::uint8_t>> bytes;
    bytes.reserve(tensors.size());
    std::map<std::string, raw_tensor> raw;
    for (const auto& [name, t] : tensors) {
        if (!t) throw invalid_argument("write_safetensors: tensor '" + name + "' is null");
        bytes.push_back(float_bytes(t->values()));
        raw_tensor r{"F32", {}, bytes.back()};
        for (std::size_t i = 0; i < t->rank(); ++i) r.shape.push_back(t->dim(i));
        raw.emplace(name, std::move(r));
    }
    write_safetensors(path, raw, metadata);
}

}  // namespace hype::nn
