#pragma once
/// \file
/// An explicit, seedable random number generator. hype never uses global random state: every
/// stochastic component takes an `rng&` (or a seed) so that the same seed gives the same result.
///
/// The engine is xoshiro256++ (Blackman and Vigna), seeded through splitmix64. Normal variates use a
/// 256-layer ziggurat (Marsaglia and Tsang, 2000) implemented here, so the stream of draws does not
/// depend on the standard library's distribution implementations; 99% of draws cost one 64-bit word,
/// a multiply and a compare.

#include <cmath>
#include <cstdint>
#include <limits>

namespace hype {
namespace detail {

/// Tables of the 256-layer ziggurat for the standard normal (right half, f(x) = exp(-x^2 / 2)).
/// Layer i spans [0, x[i]) horizontally (x[0] is the base strip's equivalent width) and
/// [f(x[i]), f(x[i+1])) vertically; all layers have the same area v.
struct ziggurat_tables {
    static constexpr int layers = 256;
    static constexpr double r = 3.6541528853610088;  // start of the tail
    static constexpr double v = 0.00492867323399;     // area of each layer
    double x[layers + 1];
    double f[layers + 1];
    double ratio[layers];  // x[i+1] / x[i]: inside this fraction of a layer the point is under the curve

    ziggurat_tables() noexcept {
        const double fr = std::exp(-0.5 * r * r);
        x[0] = v / fr;
        x[1] = r;
        for (int i = 2; i < layers; ++i) x[i] = std::sqrt(-2.0 * std::log(v / x[i - 1] + std::exp(-0.5 * x[i - 1] * x[i - 1])));
        x[layers] = 0.0;
        for (int i = 0; i <= layers; ++i) f[i] = std::exp(-0.5 * x[i] * x[i]);
        for (int i = 0; i < layers; ++i) ratio[i] = x[i + 1] / x[i];
    }
};

/// The tables, built on first use (a function-local static: safe during static initialization).
inline const ziggurat_tables& zig() noexcept {
    static const ziggurat_tables tables;
    return tables;
}

}  // namespace detail

class rng {
public:
    using result_type = std::uint64_t;

    /// Seeds the four words of state from `seed` with splitmix64 (any seed, including 0, is valid).
    explicit rng(std::uint64_t seed = 0x9e3779b97f4a7c15ULL) noexcept { reseed(seed); }

    void reseed(std::uint64_t seed) noexcept {
        std::uint64_t z = seed;
        for (auto& w : s_) w = splitmix64(z);
    }

    static constexpr result_type min() noexcept { return 0; }
    static constexpr result_type max() noexcept { return std::numeric_limits<result_type>::max(); }

    /// Next 64 random bits.
    result_type operator()() noexcept {
        const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
        const std::uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    /// Uniform double in [0, 1) with 53 random bits.
    double uniform() noexcept { return static_cast<double>((*this)() >> 11) * 0x1.0p-53; }

    /// Uniform double in [lo, hi).
    double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }

    /// Uniform integer in [0, n) for n > 0 (Lemire's multiply-shift; negligible bias for small n).
    std::uint64_t below(std::uint64_t n) noexcept {
        __extension__ using u128 = unsigned __int128;
        return static_cast<std::uint64_t>((static_cast<u128>((*this)()) * n) >> 64);
    }

    /// Standard normal variate (mean 0, standard deviation 1), by the ziggurat method.
    double normal() noexcept {
        const auto& z = detail::zig();
        while (true) {
            const std::uint64_t bits = (*this)();
            const int i = static_cast<int>(bits & 0xff);
            // A uniform in (-1, 1) from the upper 53 bits (never exactly 0 or +-1).
            const double u = (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-52 - 1.0;
            const double x = u * z.x[i];
            if (std::abs(u) < z.ratio[i]) return x;  // inside the layer's rectangle under the curve
            if (i == 0) {                             // the tail beyond r (Marsaglia's method)
                double tx, ty;
                do {
                    tx = -std::log(1.0 - uniform()) / detail::ziggurat_tables::r;
                    ty = -std::log(1.0 - uniform());
                } while (2.0 * ty < tx * tx);
                return u < 0.0 ? -(detail::ziggurat_tables::r + tx) : detail::ziggurat_tables::r + tx;
            }
            // The wedge between the rectangle and the curve.
            const double y = z.f[i] + uniform() * (z.f[i + 1] - z.f[i]);
            if (y < std::exp(-0.5 * x * x)) return x;
        }
    }

    /// Normal variate with the given mean and standard deviation.
    double normal(double mean, double sd) noexcept { return mean + sd * normal(); }

    /// A new generator whose stream is independent of this one's for practical purposes: seeded
    /// from `seed` and `stream` (e.g. the index of a parallel search), without touching this one.
    [[nodiscard]] static rng derive(std::uint64_t seed, std::uint64_t stream) noexcept {
        std::uint64_t z = seed ^ (0xd1b54a32d192ed03ULL * (stream + 1));
        return rng(splitmix64(z));
    }

private:
    static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
    static constexpr std::uint64_t splitmix64(std::uint64_t& z) noexcept {
        std::uint64_t r = (z += 0x9e3779b97f4a7c15ULL);
        r = (r ^ (r >> 30)) * 0xbf58476d1ce4e5b9ULL;
        r = (r ^ (r >> 27)) * 0x94d049bb133111ebULL;
        return r ^ (r >> 31);
    }

    std::uint64_t s_[4]{};
};

}  // namespace hype
