#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <set>

#include <hype/core/rng.hpp>

TEST(Rng, SameSeedSameStream) {
    hype::rng a(42), b(42), c(43);
    bool differs = false;
    for (int i = 0; i < 1000; ++i) {
        const auto x = a(), y = b(), z = c();
        EXPECT_EQ(x, y);
        differs |= (x != z);
    }
    EXPECT_TRUE(differs);
}

TEST(Rng, KnownFirstOutputsArePinned) {
    // Pins the engine, so that seeded results stay reproducible across versions. The words come from an
    // independent implementation of splitmix64 seeding and xoshiro256++ (Blackman and Vigna's reference
    // algorithm, written again in Python); splitmix64's first output for seed 0, 0xe220a8397b1dcdaf, is
    // the published one and is the engine's first state word.
    const std::uint64_t seed0[4] = {0x53175d61490b23dfULL, 0x61da6f3dc380d507ULL, 0x5c0fdf91ec9a7bfcULL, 0x02eebf8c3bbe5e1aULL};
    const std::uint64_t seed42[4] = {0xd0764d4f4476689fULL, 0x519e4174576f3791ULL, 0xfbe07cfb0c24ed8cULL, 0xb37d9f600cd835b8ULL};
    hype::rng g(0), h(42);
    for (int i = 0; i < 4; ++i) {
        EXPECT_EQ(g(), seed0[i]) << i;
        EXPECT_EQ(h(), seed42[i]) << i;
    }
    hype::rng z(42);
    z.reseed(0);
    EXPECT_EQ(z(), seed0[0]);
    // uniform() takes the top 53 bits, below(n) the top word of the 128-bit product (same reference).
    hype::rng u(7);
    EXPECT_EQ(u.uniform(), 0.05536043647833311);
    EXPECT_EQ(u.uniform(), 0.17211585444811772);
    hype::rng b(7);
    for (std::uint64_t want : {0u, 1u, 7u, 4u, 9u}) EXPECT_EQ(b.below(10), want);
    // The ziggurat's normal draws and a derived stream, pinned as this version computes them.
    hype::rng n(11);
    for (double want : {1.1047800737944227, 0.85468181053242132, 1.9435099367532136, 0.57614462046003456})
        EXPECT_EQ(n.normal(), want);
    EXPECT_EQ(hype::rng::derive(5, 2)(), 0xab26fd89c2bf3235ULL);
}

TEST(Rng, UniformInRangeAndMeanHalf) {
    hype::rng g(7);
    double sum = 0.0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const double u = g.uniform();
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        sum += u;
    }
    EXPECT_NEAR(sum / n, 0.5, 0.005);
}

TEST(Rng, NormalMomentsMatch) {
    hype::rng g(11);
    const int n = 400000;
    double s1 = 0.0, s2 = 0.0, s4 = 0.0;
    for (int i = 0; i < n; ++i) {
        const double x = g.normal();
        s1 += x;
        s2 += x * x;
        s4 += x * x * x * x;
    }
    EXPECT_NEAR(s1 / n, 0.0, 0.01);
    EXPECT_NEAR(s2 / n, 1.0, 0.01);
    EXPECT_NEAR(s4 / n, 3.0, 0.05);  // kurtosis of a Gaussian
    EXPECT_NEAR(g.normal(5.0, 0.0), 5.0, 0.0);
}

TEST(Rng, BelowCoversRangeAndDeriveGivesDistinctStreams) {
    hype::rng g(1);
    std::set<std::uint64_t> seen;
    for (int i = 0; i < 1000; ++i) {
        const auto v = g.below(6);
        ASSERT_LT(v, 6u);
        seen.insert(v);
    }
    EXPECT_EQ(seen.size(), 6u);
    auto s0 = hype::rng::derive(9, 0), s1 = hype::rng::derive(9, 1), s0b = hype::rng::derive(9, 0);
    EXPECT_NE(s0(), s1());
    EXPECT_EQ(hype::rng::derive(9, 0)(), s0b());
}

TEST(Rng, SatisfiesUniformRandomBitGenerator) {
    static_assert(std::uniform_random_bit_generator<hype::rng>);
    hype::rng g(5);
    std::uniform_int_distribution<int> d(1, 3);
    const int v = d(g);
    EXPECT_GE(v, 1);
    EXPECT_LE(v, 3);
}

TEST(Rng, NormalTailProbabilitiesMatchTheGaussian) {
    // Exercises the ziggurat's wedges and its tail beyond r = 3.654.
    hype::rng g(13);
    const int n = 2'000'000;
    int beyond1 = 0, beyond2 = 0, beyond3 = 0, beyond_r = 0, negative = 0;
    for (int i = 0; i < n; ++i) {
        const double x = g.normal();
        const double a = std::abs(x);
        beyond1 += a > 1.0;
        beyond2 += a > 2.0;
        beyond3 += a > 3.0;
        beyond_r += a > 3.6541528853610088;
        negative += x < 0.0;
    }
    auto expect_fraction = [&](int count, double p, const char* what) {
        const double sd = std::sqrt(p * (1 - p) / n);
        EXPECT_NEAR(static_cast<double>(count) / n, p, 5 * sd) << what;
    };
    expect_fraction(beyond1, 0.31731050786291415, "|x| > 1");
    expect_fraction(beyond2, 0.04550026389635842, "|x| > 2");
    expect_fraction(beyond3, 0.0026997960632601866, "|x| > 3");
    expect_fraction(beyond_r, 0.00025803248765, "|x| > r");
    expect_fraction(negative, 0.5, "x < 0");
}
