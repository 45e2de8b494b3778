#pragma once
/// \file
/// The transformer layer of hype's reference networks, in PyTorch's layout (on the dense layers and the
/// attention primitive `attend` of dense.hpp):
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
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "hype/core/eigen.hpp"
#include "hype/core/error.hpp"
#include "hype/nn/dense.hpp"
#include "hype/nn/safetensors.hpp"
#include "hype/nn/tensor.hpp"

namespace hype::nn {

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

    /// "<prefix>self_attn.*", "<prefix>linear1.*", "<prefix>linear2.*", "<prefix>norm1.*", "<prefix>norm2.*".
    template <class Fn>
    void visit_params(Fn&& fn, const std::string& prefix) {
        self_attn.visit_params(fn, prefix + "self_attn.");
        linear1.visit_params(fn, prefix + "linear1.");
        linear2.visit_params(fn, prefix + "linear2.");
        norm1.visit_params(fn, prefix + "norm1.");
        norm2.visit_params(fn, prefix + "norm2.");
    }
    void load(const safetensors_file& f, const std::string& prefix) { load_params(*this, f, prefix); }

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
            norm1.apply_rows(x.data(), ws.y.data(), rows);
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
            norm1.apply_rows(x.data(), ws.y.data(), rows);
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
        if (!norm_first) norm1.apply_rows(x, x, rows);
        const float* src = x;
        if (norm_first) {
            norm2.apply_rows(x, a, rows);
            src = a;
        }
        feed_forward(linear1, linear2, act, src, rows, ws.hidden, a);
        for (std::size_t i = 0; i < n; ++i) x[i] += a[i];
        if (!norm_first) norm2.apply_rows(x, x, rows);
    }
};

}  // namespace hype::nn
