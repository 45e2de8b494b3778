// A translation unit built with HYPE_NN_NO_DISPATCH (portable kernels only), linked into the same test
// executable as the others, which dispatch to AVX2 / AVX-512 at run time. The entities whose definitions
// depend on the macro live in an inline namespace named after the choice, so each translation unit keeps
// its own: here no x86 kernel is supported, and `automatic` runs the portable kernel.
#define HYPE_NN_NO_DISPATCH 1

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>

#include <hype/nn/conv.hpp>
#include <hype/nn/conv_kernel.hpp>
#include <hype/nn/safetensors.hpp>
#include <hype/nn/tensor.hpp>
#include <hype/nn/unet.hpp>

namespace {

using hype::nn::conv_simd;

// The macro's choice is part of the names.
static_assert(sizeof(hype::nn::kernels_portable_only::conv2d) > 0);
static_assert(sizeof(hype::nn::kernels_portable_only::ego_unet) > 0);

TEST(NnNoDispatch, OnlyThePortableKernelIsCompiledIn) {
    EXPECT_TRUE(hype::nn::conv_simd_supported(conv_simd::automatic));
    EXPECT_TRUE(hype::nn::conv_simd_supported(conv_simd::portable));
    EXPECT_FALSE(hype::nn::conv_simd_supported(conv_simd::avx2));
    EXPECT_FALSE(hype::nn::conv_simd_supported(conv_simd::avx512));
    hype::nn::ego_unet net(hype::nn::unet_config{});
    EXPECT_THROW(net.set_simd(conv_simd::avx2), hype::invalid_argument);
}

TEST(NnNoDispatch, TheUNetMatchesPyTorchWithThePortableKernel) {
    const auto dir = std::filesystem::path(HYPE_TEST_DATA_DIR) / "nn";
    const auto weights = hype::nn::safetensors_file::read(dir / "unet_depth4.safetensors");
    const auto io = hype::nn::safetensors_file::read(dir / "unet_depth4_io.safetensors");
    const hype::nn::tensor x = io.get("x"), e0 = io.get("e0"), y0 = io.get("y0");
    hype::nn::ego_unet automatic(hype::nn::unet_config::from_metadata(weights)), portable(automatic.config());
    automatic.load(weights);
    portable.load(weights);
    portable.set_simd(conv_simd::portable);
    hype::nn::tensor a, p;
    automatic.forward(x.data(), e0.data(), x.dim(1), x.dim(2), a);
    portable.forward(x.data(), e0.data(), x.dim(1), x.dim(2), p);
    ASSERT_EQ(a.dims(), y0.dims());
    double worst = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, static_cast<double>(std::abs(a[i] - y0[i])));
    EXPECT_LE(worst, 1e-4);
    EXPECT_EQ(std::memcmp(a.data(), p.data(), a.size() * sizeof(float)), 0) << "automatic must be the portable kernel here";
}

}  // namespace
