#pragma once
/// \file
/// An explicit, seedable random number generator. hype never uses global random state: every
/// stochastic component takes an `rng&` (or a seed) so that the same seed gives the same result.
///
/// The engine is xoshiro256++ (Blackman and Vigna), seeded through splitmix64. Normal variates use
/// the Marsaglia polar method implemented here, so the stream of draws does not depend on the
/// standard library's distribution implementations.

#include <cmath>
#include <cstdint>
#include <limits>

namespace hype {

class rng {
public:
    using result_type = std::uint64_t;

    /// Seeds the four words of state from `seed` with splitmix64 (any seed, including 0, is valid).
    explicit rng(std::uint64_t seed = 0x9e3779b97f4a7c15ULL) noexcept { reseed(seed); }

    void reseed(std::uint64_t seed) noexcept {
        std::uint64_t z = seed;
        for (auto& w : s_) w = splitmix64(z);
        has_spare_ = false;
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

    /// Standard normal variate (mean 0, standard deviation 1).
    double normal() noexcept {
        if (has_spare_) {
            has_spare_ = false;
            return spare_;
        }
        double u, v, q;
        do {
            u = 2.0 * uniform() - 1.0;
            v = 2.0 * uniform() - 1.0;
            q = u * u + v * v;
        } while (q >= 1.0 || q == 0.0);
        const double f = std::sqrt(-2.0 * std::log(q) / q);
        spare_ = v * f;
        has_spare_ = true;
        return u * f;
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
    double spare_ = 0.0;
    bool has_spare_ = false;
};

}  // namespace hype
