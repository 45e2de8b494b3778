#pragma once
/// \file
/// Dense layers of hype's reference networks, with PyTorch's parameter layouts and names, so that
/// weights from a PyTorch state_dict() load as they are (see safetensors.hpp):
///   linear               weight [out, in], bias [out]                        y = x W^T + b, x: [N, in]
///   layer_norm           weight [dim], bias [dim], eps 1e-5                   over the last dimension
///   mlp                  torch.nn.Sequential(Linear, LayerNorm, ReLU, ..., Linear), names "<i>.weight"
///   multihead_attention  in_proj_weight [3E, E], in_proj_bias [3E], out_proj.weight [E, E], out_proj.bias [E]
///                        (torch.nn.MultiheadAttention, batch of one, with key padding or full boolean masks)
///   relu, gelu (exact, erf), sigmoid
/// and the two primitives the attention blocks of transformer.hpp and proposal_net.hpp are made of:
/// linear_rows (a linear map of strided rows) and attend (softmax attention by heads).
///
/// Parameters. Every layer lists its parameters once, in visit_params(fn, prefix), which calls
/// fn(name, tensor, shape, param_kind, fan_in) for each; loading (load_params), saving and random
/// initialization of whole networks are visitors over those lists.
/// Every forward writes into an output tensor the caller keeps, and layers keep their workspaces.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "hype/core/eigen.hpp"
#include "hype/core/error.hpp"
#include "hype/nn/safetensors.hpp"
#include "hype/nn/tensor.hpp"

namespace hype::nn {

// ---- parameters ------------------------------------------------------------------------------------

/// What a parameter is, for initialization (see proposal_net::init_random, random_unet_parameters).
enum class param_kind { weight, bias, norm_weight, norm_bias, token };

/// Loads every parameter of `layer` (as its visit_params lists them under `prefix`) from `f`, checking
/// presence, shape and a float dtype (hype::parse_error naming the tensor otherwise).
template <class Layer>
void load_params(Layer& layer, const safetensors_file& f, const std::string& prefix) {
    layer.visit_params([&f](const std::string& name, tensor& t, const shape& s, param_kind, std::size_t) { f.load_into(name, t, s); },
                       prefix);
}

// ---- element-wise ----------------------------------------------------------------------------------

inline void relu(float* x, std::size_t n) noexcept {
    Eigen::Map<Eigen::ArrayXf> a(x, static_cast<Eigen::Index>(n));
    a = a.max(0.0f);
}
inline void relu(tensor& x) noexcept { relu(x.data(), x.size()); }
/// GELU, the exact form x * Phi(x) (PyTorch's default approximate='none').
inline void gelu(float* x, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; ++i) x[i] = 0.5f * x[i] * (1.0f + std::erf(x[i] * 0.70710678118654752f));
}
inline void gelu(tensor& x) noexcept { gelu(x.data(), x.size()); }
/// The logistic function 1 / (1 + exp(-x)), vectorized (Eigen's rational approximation, within a
/// few ulp of the exact value).
inline void sigmoid(float* x, std::size_t n) noexcept {
    Eigen::Map<Eigen::ArrayXf> a(x, static_cast<Eigen::Index>(n));
    a = a.logistic();
}
inline void sigmoid(tensor& x) noexcept { sigmoid(x.data(), x.size()); }

/// The activation of a feed-forward block.
enum class activation { relu, gelu };

inline void apply_activation(activation a, float* x, std::size_t n) noexcept {
    if (a == activation::relu)
        relu(x, n);
    else
        gelu(x, n);
}

// ---- linear layers ---------------------------------------------------------------------------------

/// y = x W^T (+ b) for `rows` rows of x (row stride ldx) into y (row stride ldy); W is [out, in]
/// (row-major, possibly the first `out` rows of a larger matrix); b may be null.
inline void linear_rows(const float* x, std::size_t ldx, std::size_t rows, const float* weight, const float* bias,
                        std::size_t out, std::size_t in, float* y, std::size_t ldy) {
    using Eigen::Index;
    if (rows == 0) return;
    const strided_map X(x, static_cast<Index>(rows), static_cast<Index>(in), Eigen::OuterStride<>(static_cast<Index>(ldx)));
    strided_mut_map Y(y, static_cast<Index>(rows), static_cast<Index>(out), Eigen::OuterStride<>(static_cast<Index>(ldy)));
    Y.noalias() = X * const_matrix_map(weight, static_cast<Index>(out), static_cast<Index>(in)).transpose();
    if (bias) Y.rowwise() += row_vector(bias, out);
}

/// torch.nn.Linear(in, out, bias).
struct linear {
    std::size_t in = 0, out = 0;
    bool has_bias = true;
    tensor weight, bias;

    linear() = default;
    linear(std::size_t in_features, std::size_t out_features, bool bias_ = true)
        : in(in_features), out(out_features), has_bias(bias_) {}

    /// "<prefix>weight" [out, in] and "<prefix>bias" [out] (fan-in: in).
    template <class Fn>
    void visit_params(Fn&& fn, const std::string& prefix) {
        fn(prefix + "weight", weight, shape{out, in}, param_kind::weight, in);
        if (has_bias) fn(prefix + "bias", bias, shape{out}, param_kind::bias, in);
    }
    void load(const safetensors_file& f, const std::string& prefix) { load_params(*this, f, prefix); }

    /// y [N, out] = x [N, in] W^T + b.
    void forward(const tensor& x, tensor& y) const {
        const std::size_t n = x.size() / in;
        if (n * in != x.size()) throw invalid_argument("linear: input of " + std::to_string(x.size()) + " values is not [N, " + std::to_string(in) + "]");
        y.resize({n, out});
        forward_rows(x.data(), in, n, y.data(), out);
    }
    /// The same for `rows` rows of x (row stride ldx) into y (row stride ldy).
    void forward_rows(const float* x, std::size_t ldx, std::size_t rows, float* y, std::size_t ldy) const {
        linear_rows(x, ldx, rows, weight.data(), has_bias ? bias.data() : nullptr, out, in, y, ldy);
    }
};

/// torch.nn.LayerNorm(dim, eps) over the last dimension (biased variance, like PyTorch).
struct layer_norm {
    std::size_t dim = 0;
    float eps = 1e-5f;
    tensor weight, bias;

    layer_norm() = default;
    explicit layer_norm(std::size_t d, float e = 1e-5f) : dim(d), eps(e) {}

    /// "<prefix>weight" [dim] and "<prefix>bias" [dim].
    template <class Fn>
    void visit_params(Fn&& fn, const std::string& prefix) {
        fn(prefix + "weight", weight, shape{dim}, param_kind::norm_weight, dim);
        fn(prefix + "bias", bias, shape{dim}, param_kind::norm_bias, dim);
    }
    void load(const safetensors_file& f, const std::string& prefix) { load_params(*this, f, prefix); }

    /// Normalizes `rows` rows of dim values from src into dst (which may be src), with the mean and
    /// variance summed in Acc: float in the attention blocks, double in apply() (the MLPs).
    template <class Acc = float>
    void apply_rows(const float* src, float* dst, std::size_t rows) const {
        const std::size_t n = dim;
        const float* w = weight.data();
        const float* b = bias.data();
        for (std::size_t r = 0; r < rows; ++r, src += n, dst += n) {
            Acc mean = 0;
            for (std::size_t i = 0; i < n; ++i) mean += src[i];
            mean /= static_cast<Acc>(n);
            Acc var = 0;
            for (std::size_t i = 0; i < n; ++i) var += (src[i] - mean) * (src[i] - mean);
            var /= static_cast<Acc>(n);
            const float inv = static_cast<float>(Acc{1} / std::sqrt(var + static_cast<Acc>(eps)));
            const float m = static_cast<float>(mean);
            for (std::size_t i = 0; i < n; ++i) dst[i] = (src[i] - m) * inv * w[i] + b[i];
        }
    }
    /// Normalizes each row of x [N, dim] in place (sums in double).
    void apply(tensor& x) const { apply_rows<double>(x.data(), x.data(), x.size() / dim); }
};

/// torch.nn.Sequential(Linear(d0, d1), LayerNorm(d1), ReLU(), Linear(d1, d2), LayerNorm(d2), ReLU(), ...,
/// Linear(d_{n-1}, d_n)): every hidden layer is Linear + LayerNorm + ReLU, the last a plain Linear.
/// Parameters are named "<prefix><3 i>.weight" etc., as in the Sequential.
struct mlp {
    std::vector<linear> layers;
    std::vector<layer_norm> norms;

    mlp() = default;
    explicit mlp(std::vector<std::size_t> dims) {
        if (dims.size() < 2) throw invalid_argument("mlp: needs at least an input and an output size");
        for (std::size_t i = 0; i + 1 < dims.size(); ++i) {
            layers.emplace_back(dims[i], dims[i + 1]);
            if (i + 2 < dims.size()) norms.emplace_back(dims[i + 1]);
        }
    }
    [[nodiscard]] std::size_t in() const noexcept { return layers.front().in; }
    [[nodiscard]] std::size_t out() const noexcept { return layers.back().out; }

    template <class Fn>
    void visit_params(Fn&& fn, const std::string& prefix) {
        for (std::size_t i = 0; i < layers.size(); ++i) {
            layers[i].visit_params(fn, prefix + std::to_string(3 * i) + ".");
            if (i < norms.size()) norms[i].visit_params(fn, prefix + std::to_string(3 * i + 1) + ".");
        }
    }
    void load(const safetensors_file& f, const std::string& prefix) { load_params(*this, f, prefix); }

    /// y [N, out] from x [N, in]; `tmp` is a workspace.
    void forward(const tensor& x, tensor& y, tensor& tmp) const {
        const tensor* cur = &x;
        for (std::size_t i = 0; i < layers.size(); ++i) {
            tensor& dst = (layers.size() - 1 - i) % 2 == 0 ? y : tmp;
            layers[i].forward(*cur, dst);
            if (i < norms.size()) {
                norms[i].apply(dst);
                relu(dst);
            }
            cur = &dst;
        }
    }
};

/// out [rows, l2.out] = l2(act(l1(x))) for `rows` rows of x [rows, l1.in] (a transformer's feed-forward
/// block); `hidden` is a workspace.
inline void feed_forward(const linear& l1, const linear& l2, activation act, const float* x, std::size_t rows, tensor& hidden,
                         float* out) {
    hidden.resize({rows, l1.out});
    l1.forward_rows(x, l1.in, rows, hidden.data(), l1.out);
    apply_activation(act, hidden.data(), rows * l1.out);
    l2.forward_rows(hidden.data(), l2.in, rows, out, l2.out);
}

// ---- attention -------------------------------------------------------------------------------------

/// Multi-head softmax attention of nq projected queries over nk projected keys and values (rows of E
/// floats, E = heads * d, with row strides ldq, ldk, ldv and ldc for the context): for each head h,
/// ctx[:, h] = softmax(Q_h K_h^T / sqrt(d)) V_h, over the keys not ignored. `ignore`, when not null,
/// holds flags (true: not a key): nk shared by every query when ignore_ld is 0, else nq rows of nk
/// flags ignore_ld apart. A query left without keys gets a context of zeros; the return value is false
/// then (the caller drops its message). `scores` is a workspace.
inline bool attend(const float* q, std::size_t ldq, std::size_t nq, const float* k, std::size_t ldk, const float* v,
                   std::size_t ldv, std::size_t nk, const bool* ignore, std::size_t heads, std::size_t d, float* ctx,
                   std::size_t ldc, std::vector<float>& scores, std::size_t ignore_ld = 0) {
    using Eigen::Index;
    const std::size_t E = heads * d;
    std::size_t live = nk;
    if (ignore && ignore_ld == 0)
        for (std::size_t s = 0; s < nk; ++s) live -= ignore[s] ? 1 : 0;
    if (live == 0) {
        for (std::size_t r = 0; r < nq; ++r) std::fill(ctx + r * ldc, ctx + r * ldc + E, 0.0f);
        return false;
    }
    if (scores.size() < nq * nk) scores.resize(nq * nk);
    const float scale = 1.0f / std::sqrt(static_cast<float>(d));
    const auto iq = static_cast<Index>(nq), ik = static_cast<Index>(nk), id = static_cast<Index>(d);
    Eigen::Map<row_matrix> S(scores.data(), iq, ik);
    bool keyed = true;
    for (std::size_t h = 0; h < heads; ++h) {
        const strided_map Q(q + h * d, iq, id, Eigen::OuterStride<>(static_cast<Index>(ldq)));
        const strided_map K(k + h * d, ik, id, Eigen::OuterStride<>(static_cast<Index>(ldk)));
        const strided_map V(v + h * d, ik, id, Eigen::OuterStride<>(static_cast<Index>(ldv)));
        S.noalias() = (Q * scale).lazyProduct(K.transpose());  // coefficient-wise: small, no allocation
        for (std::size_t r = 0; r < nq; ++r) {
            float* row = scores.data() + r * nk;
            const bool* ig = ignore ? ignore + r * ignore_ld : nullptr;
            float mx = -std::numeric_limits<float>::infinity();
            for (std::size_t s = 0; s < nk; ++s)
                if (!(ig && ig[s])) mx = std::max(mx, row[s]);
            float sum = 0.0f;
            for (std::size_t s = 0; s < nk; ++s) {
                row[s] = (ig && ig[s]) ? 0.0f : std::exp(row[s] - mx);
                sum += row[s];
            }
            keyed = keyed && sum > 0.0f;
            const float inv = sum > 0.0f ? 1.0f / sum : 0.0f;
            for (std::size_t s = 0; s < nk; ++s) row[s] *= inv;
        }
        strided_mut_map C(ctx + h * d, iq, id, Eigen::OuterStride<>(static_cast<Index>(ldc)));
        C.noalias() = S.lazyProduct(V);
    }
    return keyed;
}

/// torch.nn.MultiheadAttention (no dropout, no bias_kv, no zero_attn), for one batch element.
struct multihead_attention {
    std::size_t embed = 0, heads = 1;
    tensor in_proj_weight, in_proj_bias, out_weight, out_bias;

    multihead_attention() = default;
    multihead_attention(std::size_t e, std::size_t h) : embed(e), heads(h) {
        if (h == 0 || e % h != 0) throw invalid_argument("multihead_attention: embed must be a multiple of heads");
    }

    /// "<prefix>in_proj_weight" [3E, E], "<prefix>in_proj_bias" [3E], "<prefix>out_proj.weight" [E, E],
    /// "<prefix>out_proj.bias" [E] (fan-in: E).
    template <class Fn>
    void visit_params(Fn&& fn, const std::string& prefix) {
        fn(prefix + "in_proj_weight", in_proj_weight, shape{3 * embed, embed}, param_kind::weight, embed);
        fn(prefix + "in_proj_bias", in_proj_bias, shape{3 * embed}, param_kind::bias, embed);
        fn(prefix + "out_proj.weight", out_weight, shape{embed, embed}, param_kind::weight, embed);
        fn(prefix + "out_proj.bias", out_bias, shape{embed}, param_kind::bias, embed);
    }
    void load(const safetensors_file& f, const std::string& prefix) { load_params(*this, f, prefix); }

    /// out [L, E] = attention of queries q [L, E] over keys k [S, E] and values v [S, E]. `mask`, if not
    /// empty, is either S entries (key padding: true = ignore that key for every query) or L x S entries
    /// (true = query l ignores key s). A query with every key masked gets a context of zeros (its output
    /// is the output projection's bias; PyTorch gives NaN).
    void forward(const tensor& q, const tensor& k, const tensor& v, std::span<const bool> mask, tensor& out) {
        const std::size_t L = q.size() / embed, S = k.size() / embed, E = embed;
        if (v.size() != S * E) throw invalid_argument("multihead_attention: keys and values differ in length");
        if (!mask.empty() && mask.size() != S && mask.size() != L * S)
            throw invalid_argument("multihead_attention: the mask must have S or L x S entries");
        const float* W = in_proj_weight.data();
        const float* b = in_proj_bias.data();
        qp_.resize({L, E});
        kp_.resize({S, E});
        vp_.resize({S, E});
        linear_rows(q.data(), E, L, W, b, E, E, qp_.data(), E);
        linear_rows(k.data(), E, S, W + E * E, b + E, E, E, kp_.data(), E);
        linear_rows(v.data(), E, S, W + 2 * E * E, b + 2 * E, E, E, vp_.data(), E);
        ctx_.resize({L, E});
        (void)attend(qp_.data(), E, L, kp_.data(), E, vp_.data(), E, S, mask.empty() ? nullptr : mask.data(), heads, E / heads,
                     ctx_.data(), E, scores_, mask.size() == S ? 0 : S);
        out.resize({L, E});
        linear_rows(ctx_.data(), E, L, out_weight.data(), out_bias.data(), E, E, out.data(), E);
    }

private:
    tensor qp_, kp_, vp_, ctx_;
    std::vector<float> scores_;
};

}  // namespace hype::nn
