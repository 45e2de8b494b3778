// The fuzz targets' reader of the fuzzer's bytes as values: counts, ids, doubles of any bits.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace hype_fuzz {

/// Reads the fuzzer's bytes in order, as values of trivially copyable types; zeros once they run out.
struct fuzz_bytes {
    const std::uint8_t* p;
    std::size_t n;
    template <class T>
    T take() {
        T v{};
        const std::size_t k = std::min(sizeof(T), n);
        std::memcpy(&v, p, k);
        p += k;
        n -= k;
        return v;
    }
};

}  // namespace hype_fuzz
