// Every nn layer against PyTorch's output for the same weights and inputs (golden fixtures exported by
// tools/nn/export_layer_fixtures.py). Tolerance: 1e-5 absolute (float32).
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <memory>
#include <type_traits>
#include <vector>

#include <hype/core/thread_pool.hpp>
#include <hype/nn/conv.hpp>
#include <hype/nn/dense.hpp>
#include <hype/nn/safetensors.hpp>
#include <hype/nn/tensor.hpp>

namespace {

using hype::nn::safetensors_file;
using hype::nn::tensor;

// The networks' interfaces name the pool hype::nn::thread_pool: the same class as hype::thread_pool.
static_assert(std::is_same_v<hype::nn::thread_pool, hype::thread_pool>);

const safetensors_file& layer_fixtures() {
    static const safetensors_file f =
        safetensors_file::read(std::filesystem::path(HYPE_TEST_DATA_DIR) / "nn/layers.safetensors");
    return f;
}

void expect_close(const tensor& got, const tensor& want, double tol = 1e-5) {
    ASSERT_EQ(got.size(), want.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, static_cast<double>(std::abs(got[i] - want[i])));
    EXPECT_LE(worst, tol);
}

std::vector<bool> mask_of(const tensor& t) {
    std::vector<bool> m;
    for (float v : t.values()) m.push_back(v != 0.0f);
    return m;
}

TEST(NnLayers, LinearLayerNormAndMlpMatchPyTorch) {
    const auto& f = layer_fixtures();
    hype::nn::linear lin(7, 5);
    lin.load(f, "linear.");
    tensor y;
    lin.forward(f.get("linear.x"), y);
    expect_close(y, f.get("linear.y"));

    hype::nn::layer_norm ln(6);
    ln.load(f, "layer_norm.");
    tensor x = f.get("layer_norm.x");
    ln.apply(x);
    expect_close(x, f.get("layer_norm.y"));

    hype::nn::mlp m({5, 8, 6, 3});
    m.load(f, "mlp.");
    tensor out, tmp;
    m.forward(f.get("mlp.x"), out, tmp);
    expect_close(out, f.get("mlp.y"));
}

TEST(NnLayers, MultiheadAttentionMatchesPyTorchWithAndWithoutMasks) {
    const auto& f = layer_fixtures();
    hype::nn::multihead_attention mha(8, 2);
    mha.load(f, "mha.");
    const tensor q = f.get("mha.q"), k = f.get("mha.k"), v = f.get("mha.v");
    tensor y;
    mha.forward(q, k, v, {}, y);
    expect_close(y, f.get("mha.y_none"));
    // The masks are stored as U8 (true = ignore the key).
    const auto pad = mask_of(f.get("mha.pad"));
    const std::unique_ptr<bool[]> pm(new bool[pad.size()]);
    std::copy(pad.begin(), pad.end(), pm.get());
    mha.forward(q, k, v, std::span<const bool>(pm.get(), pad.size()), y);
    expect_close(y, f.get("mha.y_pad"));
    const auto full = mask_of(f.get("mha.full"));
    ASSERT_EQ(full.size(), 15u);
    const std::unique_ptr<bool[]> fm(new bool[full.size()]);
    std::copy(full.begin(), full.end(), fm.get());
    mha.forward(q, k, v, std::span<const bool>(fm.get(), full.size()), y);
    expect_close(y, f.get("mha.y_full"));
}

TEST(NnLayers, ConvolutionsPoolingAndActivationsMatchPyTorch) {
    const auto& f = layer_fixtures();
    struct spec {
        const char* name;
        std::size_t in, out, k, s, p;
    };
    for (const spec& sp : {spec{"conv_a", 3, 4, 3, 1, 1}, spec{"conv_b", 2, 5, 3, 2, 1}, spec{"conv_c", 4, 3, 1, 1, 0},
                           spec{"conv_d", 3, 2, 5, 2, 2}}) {
        hype::nn::conv2d conv(sp.in, sp.out, sp.k, sp.s, sp.p);
        conv.load(f, std::string(sp.name) + ".");
        tensor y;
        conv.forward(f.get(std::string(sp.name) + ".x"), y);
        const tensor want = f.get(std::string(sp.name) + ".y");
        ASSERT_EQ(y.size(), want.size()) << sp.name;
        expect_close(y, want);
        // The same on a thread pool.
        hype::thread_pool pool(2);
        tensor y2;
        conv.forward(f.get(std::string(sp.name) + ".x"), y2, &pool);
        expect_close(y2, want);
    }
    hype::nn::conv_transpose2d up(4, 3);
    up.load(f, "up.");
    tensor y;
    up.forward(f.get("up.x"), y);
    expect_close(y, f.get("up.y"));

    const tensor x = f.get("pool.x");
    hype::nn::max_pool2d(x, 2, y);
    expect_close(y, f.get("pool.y2"), 0.0);
    hype::nn::max_pool2d(x, 4, y);
    expect_close(y, f.get("pool.y4"), 0.0);

    tensor a = f.get("act.x");
    hype::nn::gelu(a);
    expect_close(a, f.get("act.gelu"));
    a = f.get("act.x");
    hype::nn::sigmoid(a);
    expect_close(a, f.get("act.sigmoid"));
    a = f.get("act.x");
    hype::nn::relu(a);
    expect_close(a, f.get("act.relu"), 0.0);
}

}  // namespace
