#pragma once
/// \file
/// Attention building blocks of hype's reference networks, in PyTorch's layouts:
///   attend             softmax attention of projected queries over projected keys and values, by heads
///                      (the core of torch.nn.MultiheadAttention after its input projection);
///   transformer_encoder_layer  torch.nn.TransformerEncoderLayer (dropout 0, ReLU or exact GELU,
///                      post-norm or norm_first), over a batch of sequences of possibly different
///                      lengths, with key padding masks; forward_last computes only the last token of
///                      every sequence (what a CLS-token encoder needs from its final layer).
/// Parameter names are those of the PyTorch module's state_dict() under a prefix:
///   self_attn.in_proj_weight [3E, E], self_attn.in_proj_bias [3E], self_attn.out_proj.weight [E, E],
///   self_attn.out_proj.bias [E], linear1.weight [F, E], linear1.bias [F], linear2.weight [E, F],
///   linear2.bias [E], norm1.weight/bias [E], norm2.weight/bias [E].
/// A query whose keys are all masked receives no message: its attention term is 0 (PyTorch gives NaN).
/// The layers are const during inference; every forward takes a workspace, which keeps its capacity, so
/// one workspace per thread makes repeated calls allocation-free.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/models/nn/layers.hpp"
#include "hype/models/nn/safetensors.hpp"
#include "hype/models/nn/tensor.hpp"

namespace hype::nn {

enum class activation { relu, gelu };

using strided_map = Eigen::Map<const row_matrix, 0, Eigen::OuterStride<>>;
using strided_mut_map = Eigen::Map<row_matrix, 0, Eigen::OuterStride<>>;

/// Multi-head softmax attention of nq projected queries over nk projected keys and values (rows of E
/// floats, E = heads * d, with row strides ldq, ldk, ldv and ldc for the context): for each head h,
/// ctx[:, h] = softmax(Q_h K_h^T / sqrt(d)) V_h, over the keys not ignored. `ignore`, when not null,
/// holds nk flags (true: not a key, for every query). A query left without keys gets a context of
/// zeros; the return value is false then (the caller drops its message). `scores` is a workspace.
inline bool attend(const float* q, std::size_t ldq, std::size_t nq, const float* k, std::size_t ldk, const float* v,
                   std::size_t ldv, std::size_t nk, const bool* ignore, std::size_t heads, std::size_t d, float* ctx,
                   std::size_t ldc, std::vector<float>& scores) {
    using Eigen::Index;
    const std::size_t E = heads * d;
    std::size_t live = nk;
    if (ignore)
        for (std::size_t s = 0; s < nk; ++s) live -= ignore[s] ? 1 : 0;
    if (live == 0) {
        for (std::size_t r = 0; r < nq; ++r) std::fill(ctx + r * ldc, ctx + r * ldc + E, 0.0f);
        return false;
    }
    if (scores.size() < nq * nk) scores.resize(nq * nk);
    const float scale = 1.0f / std::sqrt(static_cast<float>(d));
    const auto iq = static_cast<Index>(nq), ik = static_cast<Index>(nk), id = static_cast<Index>(d);
    Eigen::Map<row_matrix> S(scores.data(), iq, ik);
    for (std::size_t h = 0; h < heads; ++h) {
        const strided_map Q(q + h * d, iq, id, Eigen::OuterStride<>(static_cast<Index>(ldq)));
        const strided_map K(k + h * d, ik, id, Eigen::OuterStride<>(static_cast<Index>(ldk)));
        const strided_map V(v + h * d, ik, id, Eigen::OuterStride<>(static_cast<Index>(ldv)));
        S.noalias() = (Q * scale).lazyProduct(K.transpose());  // coefficient-wise: small, no allocation
        for (std::size_t r = 0; r < nq; ++r) {
            float* row = scores.data() + r * nk;
            float mx = -std::numeric_limits<float>::infinity();
            for (std::size_t s = 0; s < nk; ++s)
                if (!(ignore && ignore[s])) mx = std::max(mx, row[s]);
            float sum = 0.0f;
            for (std::size_t s = 0; s < nk; ++s) {
                row[s] = (ignore && ignore[s]) ? 0.0f : std::exp(row[s] - mx);
                sum += row[s];
            }
            const float inv = 1.0f / sum;
            for (std::size_t s = 0; s < nk; ++s) row[s] *= inv;
        }
        strided_mut_map C(ctx + h * d, iq, id, Eigen::OuterStride<>(static_cast<Index>(ldc)));
        C.noalias() = S.lazyProduct(V);
    }
    return true;
}

/// y = x W^T (+ b) for `rows` rows of x (row stride ldx) into y (row stride ldy); W is [out, in]
/// (row-major, possibly the first `out` rows of a larger matrix).
inline void linear_rows(const float* x, std::size_t ldx, std::size_t rows, const float* weight, const float* bias,
                        std::size_t out, std::size_t in, float* y, std::size_t ldy) {
    using Eigen::Index;
    if (rows == 0) return;
    const strided_map X(x, static_cast<Index>(rows), static_cast<Index>(in), Eigen::OuterStride<>(static_cast<Index>(ldx)));
    strided_mut_map Y(y, static_cast<Index>(rows), static_cast<Index>(out), Eigen::OuterStride<>(static_cast<Index>(ldy)));
    Y.noalias() = X * const_matrix_map(weight, static_cast<Index>(out), static_cast<Index>(in)).transpose();
    if (bias) Y.rowwise() += row_vector(bias, out);
}

/// Layer normalization of `rows` rows of `dim` values (PyTorch's biased variance, eps of the layer):
/// src and dst may be the same.
inline void layer_norm_rows(const layer_norm& ln, const float* src, float* dst, std::size_t rows) {
    const std::size_t n = ln.dim;
    const float* w = ln.weight.data();
    const float* b = ln.bias.data();
    for (std::size_t r = 0; r < rows; ++r, src += n, dst += n) {
        float mean = 0.0f;
        for (std::size_t i = 0; i < n; ++i) mean += src[i];
        mean /= static_cast<float>(n);
        float var = 0.0f;
        for (std::size_t i = 0; i < n; ++i) var += (src[i] - mean) * (src[i] - mean);
        var /= static_cast<float>(n);
        const float inv = 1.0f / std::sqrt(var + ln.eps);
        for (std::size_t i = 0; i < n; ++i) dst[i] = (src[i] - mean) * inv * w[i] + b[i];
    }
}

inline void apply_activation(activation a, float* x, std::size_t n) noexcept {
    if (a == activation::relu)
        for (std::size_t i = 0; i < n; ++i) x[i] = std::max(x[i], 0.0f);
    else
        for (std::size_t i = 0; i < n; ++i) x[i] = 0.5f * x[i] * (1.0f + std::erf(x[i] * 0.70710678118654752f));
}

/// torch.nn.TransformerEncoderLayer(d_model = embed, nhead = heads, dim_feedforward = ffn, dropout = 0,
/// activation, norm_first) in inference.
struct transformer_encoder_layer {
    std::size_t embed = 0, heads = 1, ffn = 0;
    bool norm_first = false;
    activation act = activation::relu;
    multihead_attention self_attn;
    linear linear1, linear2;
    layer_norm norm1, norm2;

    /// Buffers of one forward; one per thread.
    struct workspace {
        tensor y, qkv, ctx, hidden, last;
        std::vector<float> scores;
        std::vector<std::size_t> offsets;
    };

    transformer_encoder_layer() = default;
    transformer_encoder_layer(std::size_t e, std::size_t h, std::size_t f, bool pre_norm, activation a = activation::relu)
        : embed(e), heads(h), ffn(f), norm_first(pre_norm), act(a), self_attn(e, h), linear1(e, f), linear2(f, e),
          norm1(e), norm2(e) {
        if (e == 0 || f == 0) throw invalid_argument("transformer_encoder_layer: embed and ffn must be positive");
    }

    /// Loads "<prefix>self_attn.*", "<prefix>linear1.*", "<prefix>linear2.*", "<prefix>norm1.*", "<prefix>norm2.*".
    void load(const safetensors_file& f, const std::string& prefix) {
        self_attn.load(f, prefix + "self_attn.");
        linear1.load(f, prefix + "linear1.");
        linear2.load(f, prefix + "linear2.");
        norm1.load(f, prefix + "norm1.");
        norm2.load(f, prefix + "norm2.");
    }

    /// Every token of `batch` sequences of `seq` tokens: x [batch * seq, E] in place (sequence b is rows
    /// [b seq, (b + 1) seq)). `key_padding`, if not empty, has batch * seq flags (true: padding, not a key).
    void forward(tensor& x, std::size_t batch, std::size_t seq, std::span<const bool> key_padding, workspace& ws) const {
        uniform_offsets(batch, seq, ws);
        forward_ragged(x, ws.offsets, key_padding, ws);
    }
    /// The last token of each of `batch` sequences of `seq` tokens: out [batch, E].
    void forward_last(const tensor& x, std::size_t batch, std::size_t seq, std::span<const bool> key_padding, tensor& out,
                      workspace& ws) const {
        uniform_offsets(batch, seq, ws);
        forward_last_ragged(x, ws.offsets, key_padding, out, ws);
    }

    /// Sequences of different lengths: sequence b is rows [offsets[b], offsets[b + 1]) of x [rows, E]
    /// (offsets has batch + 1 non-decreasing entries, offsets[0] = 0, offsets[batch] = rows); in place.
    void forward_ragged(tensor& x, std::span<const std::size_t> offsets, std::span<const bool> key_padding, workspace& ws) const {
        const std::size_t rows = check(x, offsets, key_padding);
        const std::size_t E = embed;
        ws.y.resize({rows, E});
        ws.qkv.resize({rows, 3 * E});
        ws.ctx.resize({rows, E});
        // Self-attention block.
        const float* src = x.data();
        if (norm_first) {
            layer_norm_rows(norm1, x.data(), ws.y.data(), rows);
            src = ws.y.data();
        }
        linear_rows(src, E, rows, self_attn.in_proj_weight.data(), self_attn.in_proj_bias.data(), 3 * E, E, ws.qkv.data(), 3 * E);
        ws.hidden.resize({rows, 1});
        float* has_keys = ws.hidden.data();  // 1 where the query row had keys
        for (std::size_t b = 0; b + 1 < offsets.size(); ++b) {
            const std::size_t r0 = offsets[b], n = offsets[b + 1] - offsets[b];
            if (n == 0) continue;
            const float* base = ws.qkv.data() + r0 * 3 * E;
            const bool ok = attend(base, 3 * E, n, base + E, 3 * E, base + 2 * E, 3 * E, n,
                                   key_padding.empty() ? nullptr : key_padding.data() + r0, heads, E / heads,
                                   ws.ctx.data() + r0 * E, E, ws.scores);
            std::fill(has_keys + r0, has_keys + r0 + n, ok ? 1.0f : 0.0f);
        }
        // ws.y <- attention output (out_proj), zero for rows without keys.
        linear_rows(ws.ctx.data(), E, rows, self_attn.out_weight.data(), self_attn.out_bias.data(), E, E, ws.y.data(), E);
        for (std::size_t r = 0; r < rows; ++r)
            if (has_keys[r] == 0.0f) std::fill(ws.y.data() + r * E, ws.y.data() + (r + 1) * E, 0.0f);
        finish(x.data(), ws.y.data(), rows, ws);
    }

    /// Only the last token of each ragged sequence: out [batch, E] (a sequence must not be empty).
    void forward_last_ragged(const tensor& x, std::span<const std::size_t> offsets, std::span<const bool> key_padding,
                             tensor& out, workspace& ws) const {
        const std::size_t rows = check(x, offsets, key_padding);
        const std::size_t E = embed, batch = offsets.size() - 1;
        ws.y.resize({rows, E});
        ws.qkv.resize({rows, 3 * E});
        out.resize({batch, E});
        ws.last.resize({batch, E});
        ws.ctx.resize({batch, E});
        const float* src = x.data();
        if (norm_first) {
            layer_norm_rows(norm1, x.data(), ws.y.data(), rows);
            src = ws.y.data();
        }
        // Keys and values of every row, queries of the last rows only.
        const auto& W = self_attn.in_proj_weight;
        const float* bias = self_attn.in_proj_bias.data();
        linear_rows_of(src, rows, W, bias, E, ws.qkv.data());
        for (std::size_t b = 0; b < batch; ++b) {
            const std::size_t r0 = offsets[b], n = offsets[b + 1] - offsets[b];
            if (n == 0) throw invalid_argument("transformer_encoder_layer::forward_last: an empty sequence");
            const std::size_t last = offsets[b + 1] - 1;
            float* q = ws.qkv.data() + last * 3 * E;  // its first E columns are still free: the query goes there
            linear_rows(src + last * E, E, 1, W.data(), bias, E, E, q, 3 * E);
            const float* base = ws.qkv.data() + r0 * 3 * E;
            const bool ok = attend(q, 3 * E, 1, base + E, 3 * E, base + 2 * E, 3 * E, n,
                                   key_padding.empty() ? nullptr : key_padding.data() + r0, heads, E / heads,
                                   ws.ctx.data() + b * E, E, ws.scores);
            linear_rows(ws.ctx.data() + b * E, E, 1, self_attn.out_weight.data(), self_attn.out_bias.data(), E, E,
                        ws.last.data() + b * E, E);
            if (!ok) std::fill(ws.last.data() + b * E, ws.last.data() + (b + 1) * E, 0.0f);
            std::copy(x.data() + last * E, x.data() + (last + 1) * E, out.data() + b * E);
        }
        finish(out.data(), ws.last.data(), batch, ws);
    }

private:
    void uniform_offsets(std::size_t batch, std::size_t seq, workspace& ws) const {
        ws.offsets.resize(batch + 1);
        for (std::size_t b = 0; b <= batch; ++b) ws.offsets[b] = b * seq;
    }
    std::size_t check(const tensor& x, std::span<const std::size_t> offsets, std::span<const bool> key_padding) const {
        if (offsets.empty() || offsets.front() != 0) throw invalid_argument("transformer_encoder_layer: offsets must start at 0");
        for (std::size_t b = 1; b < offsets.size(); ++b)
            if (offsets[b] < offsets[b - 1]) throw invalid_argument("transformer_encoder_layer: offsets must not decrease");
        const std::size_t rows = offsets.back();
        if (x.size() != rows * embed)
            throw invalid_argument("transformer_encoder_layer: input of " + std::to_string(x.size()) + " values, expected " +
                                   std::to_string(rows) + " x " + std::to_string(embed));
        if (!key_padding.empty() && key_padding.size() != rows)
            throw invalid_argument("transformer_encoder_layer: the key padding mask must have one flag per token");
        return rows;
    }
    // Only the key and value columns of the input projection (queries come later for the last rows).
    static void linear_rows_of(const float* src, std::size_t rows, const tensor& W, const float* bias, std::size_t E,
                               float* qkv) {
        using Eigen::Index;
        const const_matrix_map X(src, static_cast<Index>(rows), static_cast<Index>(E));
        strided_mut_map Y(qkv + E, static_cast<Index>(rows), static_cast<Index>(2 * E), Eigen::OuterStride<>(static_cast<Index>(3 * E)));
        Y.noalias() = X * W.as_matrix(3 * E, E).middleRows(static_cast<Index>(E), static_cast<Index>(2 * E)).transpose();
        Y.rowwise() += row_vector(bias + E, 2 * E);
    }
    // x (rows x E) += attention term `a`, then the feed-forward block, norms as configured; `a` is clobbered.
    void finish(float* x, float* a, std::size_t rows, workspace& ws) const {
        const std::size_t E = embed, n = rows * E;
        for (std::size_t i = 0; i < n; ++i) x[i] += a[i];
        if (!norm_first) layer_norm_rows(norm1, x, x, rows);
        const float* src = x;
        if (norm_first) {
            layer_norm_rows(norm2, x, a, rows);
            src = a;
        }
        ws.hidden.resize({rows, ffn});
        linear_rows(src, E, rows, linear1.weight.data(), linear1.bias.data(), ffn, E, ws.hidden.data(), ffn);
        apply_activation(act, ws.hidden.data(), rows * ffn);
        linear_rows(ws.hidden.data(), ffn, rows, linear2.weight.data(), linear2.bias.data(), E, ffn, a, E);
        for (std::size_t i = 0; i < n; ++i) x[i] += a[i];
        if (!norm_first) layer_norm_rows(norm2, x, x, rows);
    }
};

}  // namespace hype::nn
