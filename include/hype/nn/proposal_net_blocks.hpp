#pragma once
/// \file
/// The building blocks of hype's proposal network (hype/nn/proposal_net.hpp): its pre-norm
/// cross-attention block and its input embeddings. Private to the network (namespace proposal_net_detail).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "hype/nn/dense.hpp"
#include "hype/nn/tensor.hpp"

namespace hype::nn {

namespace proposal_net_detail {

/// A pre-norm cross-attention block (its input projection split into query rows and key/value rows).
struct cross_block {
    std::size_t embed = 0, heads = 1;
    bool memory_norm = false;
    layer_norm norm_q, norm_m, norm_ff;
    multihead_attention attn;
    linear ffn0, ffn2;

    cross_block() = default;
    cross_block(std::size_t e, std::size_t h, std::size_t f, bool mem_norm)
        : embed(e), heads(h), memory_norm(mem_norm), norm_q(e), norm_m(e), norm_ff(e), attn(e, h),
          ffn0(e, f * e), ffn2(f * e, e) {}

    template <class Fn>
    void visit_params(Fn&& fn, const std::string& p) {
        norm_q.visit_params(fn, p + "norm_q.");
        if (memory_norm) norm_m.visit_params(fn, p + "norm_m.");
        attn.visit_params(fn, p + "attn.");
        norm_ff.visit_params(fn, p + "norm_ff.");
        ffn0.visit_params(fn, p + "ffn.0.");
        ffn2.visit_params(fn, p + "ffn.2.");
    }
    /// The key and value rows [2E, E] of the input projection, and their biases [2E].
    [[nodiscard]] const float* kv_weight() const noexcept { return attn.in_proj_weight.data() + embed * embed; }
    [[nodiscard]] const float* kv_bias() const noexcept { return attn.in_proj_bias.data() + embed; }

    struct workspace {
        tensor qn, qp, ctx, a, hidden;
        std::vector<float> scores;
        std::vector<std::uint8_t> has_keys;
    };

    /// x [rows, E] in place; query r's keys and values are rows [key_offsets[r], key_offsets[r + 1]) of
    /// kv [*, 2E] (keys in columns [0, E), values in [E, 2E)).
    void apply(float* x, std::size_t rows, const float* kv, std::span<const std::size_t> key_offsets, workspace& ws) const {
        const std::size_t E = embed;
        if (rows == 0) return;
        ws.qn.resize({rows, E});
        ws.qp.resize({rows, E});
        ws.ctx.resize({rows, E});
        ws.a.resize({rows, E});
        ws.has_keys.resize(rows);
        norm_q.apply_rows(x, ws.qn.data(), rows);
        // The query rows of the input projection.
        linear_rows(ws.qn.data(), E, rows, attn.in_proj_weight.data(), attn.in_proj_bias.data(), E, E, ws.qp.data(), E);
        for (std::size_t r = 0; r < rows; ++r) {
            const std::size_t k0 = key_offsets[r], n = key_offsets[r + 1] - k0;
            const float* base = kv + k0 * 2 * E;
            ws.has_keys[r] = attend(ws.qp.data() + r * E, E, 1, base, 2 * E, base + E, 2 * E, n, nullptr, heads, E / heads,
                                    ws.ctx.data() + r * E, E, ws.scores)
                                 ? 1
                                 : 0;
        }
        linear_rows(ws.ctx.data(), E, rows, attn.out_weight.data(), attn.out_bias.data(), E, E, ws.a.data(), E);
        for (std::size_t r = 0; r < rows; ++r)
            if (ws.has_keys[r])
                for (std::size_t e = 0; e < E; ++e) x[r * E + e] += ws.a[r * E + e];
        norm_ff.apply_rows(x, ws.qn.data(), rows);
        feed_forward(ffn0, ffn2, activation::relu, ws.qn.data(), rows, ws.hidden, ws.a.data());
        for (std::size_t i = 0; i < rows * E; ++i) x[i] += ws.a[i];
    }
};

/// An embedding MLP (in -> E -> E) evaluated as hidden = ReLU(LN(W1 f + b1)) per row; its last layer is
/// folded into whatever linear map consumes it (fused weights).
struct embedding {
    mlp m;
    tensor w1t;  // [in, E]: the first layer, transposed for row-wise evaluation

    embedding() = default;
    embedding(std::size_t in, std::size_t e) : m({in, e, e}) {}
    [[nodiscard]] std::size_t in() const noexcept { return m.in(); }
    [[nodiscard]] std::size_t hidden_dim() const noexcept { return m.layers[0].out; }
    void derive() {
        const linear& l = m.layers[0];
        w1t.resize({l.in, l.out});
        for (std::size_t o = 0; o < l.out; ++o)
            for (std::size_t i = 0; i < l.in; ++i) w1t[i * l.out + o] = l.weight[o * l.in + i];
    }
    /// h [hidden_dim] from features f [in].
    void hidden(const float* f, float* h) const {
        const std::size_t E = hidden_dim(), n = in();
        const float* b = m.layers[0].bias.data();
        for (std::size_t e = 0; e < E; ++e) h[e] = b[e];
        for (std::size_t k = 0; k < n; ++k) {
            const float fk = f[k];
            const float* w = w1t.data() + k * E;
            for (std::size_t e = 0; e < E; ++e) h[e] += fk * w[e];
        }
        m.norms[0].apply_rows(h, h, 1);
        relu(h, E);
    }
    /// fused = P W2 and fused_bias = P b2 + pb for a projection P [rows, E] (row-major) with bias pb
    /// (may be null), W2, b2 this MLP's last layer: P (W2 h + b2) + pb = fused h + fused_bias.
    void fuse(const float* P, const float* pb, std::size_t rows, tensor& fused, tensor& fused_bias) const {
        const linear& l2 = m.layers[1];
        const std::size_t E = l2.in, O = l2.out;
        fused.resize({rows, E});
        fused_bias.resize({rows});
        std::vector<double> acc(E);
        for (std::size_t r = 0; r < rows; ++r) {
            std::fill(acc.begin(), acc.end(), 0.0);
            double bsum = pb ? pb[r] : 0.0;
            for (std::size_t o = 0; o < O; ++o) {
                const double p = P[r * O + o];
                const float* w = l2.weight.data() + o * E;
                for (std::size_t e = 0; e < E; ++e) acc[e] += p * w[e];
                bsum += p * l2.bias[o];
            }
            for (std::size_t e = 0; e < E; ++e) fused[r * E + e] = static_cast<float>(acc[e]);
            fused_bias[r] = static_cast<float>(bsum);
        }
    }
};

inline void rotate(float c, float s, float x, float y, float* out) noexcept {
    out[0] = c * x + s * y;
    out[1] = -s * x + c * y;
}

}  // namespace proposal_net_detail

}  // namespace hype::nn
