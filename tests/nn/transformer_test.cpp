// transformer_encoder_layer against torch.nn.TransformerEncoderLayer (post-norm ReLU and pre-norm GELU,
// with and without key padding; fixtures from tools/nn/export_proposal_fixtures.py), within 1e-5.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <vector>

#include <hype/nn/transformer.hpp>

namespace {

using hype::nn::safetensors_file;
using hype::nn::tensor;
using hype::nn::transformer_encoder_layer;

const safetensors_file& transformer_fixtures() {
    static const safetensors_file f =
        safetensors_file::read(std::filesystem::path(HYPE_TEST_DATA_DIR) / "nn/transformer_layers.safetensors");
    return f;
}

double worst(const float* a, const float* b, std::size_t n) {
    double w = 0.0;
    for (std::size_t i = 0; i < n; ++i) w = std::max(w, static_cast<double>(std::abs(a[i] - b[i])));
    return w;
}

struct case_data {
    transformer_encoder_layer layer;
    tensor x, y, y_none;
    std::unique_ptr<bool[]> pad;
};

case_data load(const char* name, bool norm_first, hype::nn::activation act) {
    const auto& f = transformer_fixtures();
    case_data c{transformer_encoder_layer(12, 3, 20, norm_first, act), f.get(std::string(name) + ".x"),
                f.get(std::string(name) + ".y"), f.get(std::string(name) + ".y_none"), nullptr};
    c.layer.load(f, std::string(name) + ".");
    const tensor p = f.get(std::string(name) + ".pad");
    c.pad.reset(new bool[p.size()]);
    for (std::size_t i = 0; i < p.size(); ++i) c.pad[i] = p[i] != 0.0f;
    return c;
}

TEST(NnTransformer, EncoderLayerMatchesPyTorchPostAndPreNorm) {
    for (const bool pre : {false, true}) {
        case_data c = load(pre ? "pre" : "post", pre, pre ? hype::nn::activation::gelu : hype::nn::activation::relu);
        transformer_encoder_layer::workspace ws;
        tensor x = c.x;
        c.layer.forward(x, 3, 5, std::span<const bool>(c.pad.get(), 15), ws);
        EXPECT_LE(worst(x.data(), c.y.data(), x.size()), 1e-5) << (pre ? "pre" : "post");
        x = c.x;
        c.layer.forward(x, 3, 5, {}, ws);
        EXPECT_LE(worst(x.data(), c.y_none.data(), x.size()), 1e-5) << (pre ? "pre" : "post");
        // Only the last token of every sequence.
        tensor last;
        c.layer.forward_last(c.x, 3, 5, std::span<const bool>(c.pad.get(), 15), last, ws);
        ASSERT_EQ(last.size(), 3u * 12u);
        for (std::size_t b = 0; b < 3; ++b)
            EXPECT_LE(worst(last.data() + b * 12, c.y.data() + (b * 5 + 4) * 12, 12), 1e-5) << b;
    }
}

TEST(NnTransformer, RaggedSequencesEqualTheirPaddedForm) {
    // Sequence 1 of the fixture has its tokens 0 and 3 padded: dropping them gives the same outputs for
    // the remaining tokens (padding only masks keys).
    case_data c = load("pre", true, hype::nn::activation::gelu);
    transformer_encoder_layer::workspace ws;
    tensor x({3 * 12, 12});
    const std::vector<std::size_t> keep{0, 1, 2, 3, 4, 6, 7, 9, 10, 11, 12, 13};  // rows of sequences 0, 1, 2 (not 14)
    for (std::size_t r = 0; r < keep.size(); ++r) std::copy(c.x.data() + keep[r] * 12, c.x.data() + (keep[r] + 1) * 12, x.data() + r * 12);
    x.resize({keep.size(), 12});
    const std::vector<std::size_t> offsets{0, 5, 8, 12};
    c.layer.forward_ragged(x, offsets, {}, ws);
    for (std::size_t r = 0; r < keep.size(); ++r)
        EXPECT_LE(worst(x.data() + r * 12, c.y.data() + keep[r] * 12, 12), 1e-5) << r;
}

TEST(NnTransformer, QueriesWithoutKeysGetNoMessageAndBadShapesThrow) {
    case_data c = load("pre", true, hype::nn::activation::gelu);
    transformer_encoder_layer::workspace ws;
    tensor x({5, 12});
    std::copy(c.x.data(), c.x.data() + 60, x.data());
    const tensor x0 = x;
    bool all[5] = {true, true, true, true, true};
    c.layer.forward(x, 1, 5, std::span<const bool>(all, 5), ws);
    for (float v : x.values()) EXPECT_TRUE(std::isfinite(v));
    // Without keys the block is x + ffn(norm2(x)): compare with a manual evaluation of that.
    tensor h;
    tensor n2 = x0;
    c.layer.norm2.apply(n2);
    c.layer.linear1.forward(n2, h);
    hype::nn::gelu(h);
    tensor f;
    c.layer.linear2.forward(h, f);
    for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(x[i], x0[i] + f[i], 1e-5);
    tensor bad({7, 12});
    EXPECT_THROW(c.layer.forward(bad, 2, 5, {}, ws), hype::invalid_argument);
    const std::vector<std::size_t> backwards{0, 3, 2};
    EXPECT_THROW(c.layer.forward_ragged(x, backwards, {}, ws), hype::invalid_argument);
    EXPECT_THROW(transformer_encoder_layer(12, 5, 20, true), hype::invalid_argument);
}

}  // namespace
