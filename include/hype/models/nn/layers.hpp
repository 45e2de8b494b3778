#pragma once
/// \file
/// Inference layers of hype's reference networks, with PyTorch's parameter layouts and names, so that
/// weights from a PyTorch state_dict() load as they are (see safetensors.hpp):
///   linear             weight [out, in], bias [out]                         y = x W^T + b, x: [N, in]
///   layer_norm         weight [dim], bias [dim], eps 1e-5                    over the last dimension
///   mlp                torch.nn.Sequential(Linear, LayerNorm, ReLU, ..., Linear), names "<i>.weight"
///   multihead_attention  in_proj_weight [3E, E], in_proj_bias [3E], out_proj.weight [E, E], out_proj.bias [E]
///                      (torch.nn.MultiheadAttention, batch of one, with key padding or full boolean masks)
///   conv2d             weight [out, in, k, k], bias [out]; stride, zero padding; x: [C, H, W]
///   conv_transpose2d   weight [in, out, 2, 2], bias [out]; kernel 2, stride 2 (upsampling by 2)
///   max_pool2d         kernel = stride = factor (2 for U-Net stages)
///   relu, gelu (exact, erf), sigmoid, concat_channels
/// Every forward writes into an output tensor the caller keeps, and layers keep their workspaces, so a
/// network reused across calls allocates nothing after its first call with the largest shapes.
/// Convolutions run as tiled im2col + matrix products (Eigen), optionally on a thread_pool.

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <limits>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/models/nn/safetensors.hpp"
#include "hype/models/nn/tensor.hpp"

namespace hype::nn {

/// A small fixed pool of worker threads for parallel_for; with 1 thread everything runs on the caller.
class thread_pool {
public:
    explicit thread_pool(unsigned threads = 1) : n_(std::max(1u, threads)) {
        for (unsigned i = 1; i < n_; ++i) workers_.emplace_back([this, i] { work(i); });
    }
    ~thread_pool() {
        {
            std::lock_guard<std::mutex> lk(m_);
            stop_ = true;
        }
        cv_.notify_all();
        for (auto& w : workers_) w.join();
    }
    thread_pool(const thread_pool&) = delete;
    thread_pool& operator=(const thread_pool&) = delete;

    [[nodiscard]] unsigned size() const noexcept { return n_; }

    /// Calls fn(begin, end) on disjoint ranges covering [0, n), one per thread, and waits.
    void parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t)>& fn) {
        if (n_ == 1 || n < 2) {
            fn(0, n);
            return;
        }
        {
            std::unique_lock<std::mutex> lk(m_);
            job_ = &fn;
            total_ = n;
            pending_ = n_ - 1;
            ++generation_;
        }
        cv_.notify_all();
        run_share(0, fn, n);
        std::unique_lock<std::mutex> lk(m_);
        done_cv_.wait(lk, [this] { return pending_ == 0; });
        job_ = nullptr;
    }

private:
    void run_share(unsigned index, const std::function<void(std::size_t, std::size_t)>& fn, std::size_t n) const {
        const std::size_t b = n * index / n_, e = n * (index + 1) / n_;
        if (e > b) fn(b, e);
    }
    void work(unsigned index) {
        std::size_t seen = 0;
        while (true) {
            const std::function<void(std::size_t, std::size_t)>* job;
            std::size_t n;
            {
                std::unique_lock<std::mutex> lk(m_);
                cv_.wait(lk, [&] { return stop_ || generation_ != seen; });
                if (stop_) return;
                seen = generation_;
                job = job_;
                n = total_;
            }
            run_share(index, *job, n);
            {
                std::lock_guard<std::mutex> lk(m_);
                if (--pending_ == 0) done_cv_.notify_one();
            }
        }
    }

    unsigned n_;
    std::vector<std::thread> workers_;
    std::mutex m_;
    std::condition_variable cv_, done_cv_;
    const std::function<void(std::size_t, std::size_t)>* job_ = nullptr;
    std::size_t total_ = 0, generation_ = 0;
    unsigned pending_ = 0;
    bool stop_ = false;
};

/// A row-vector view of n values.
[[nodiscard]] inline Eigen::Map<const Eigen::RowVectorXf> row_vector(const float* p, std::size_t n) {
    return Eigen::Map<const Eigen::RowVectorXf>(p, static_cast<Eigen::Index>(n));
}

// ---- element-wise ----------------------------------------------------------------------------------

inline void relu(tensor& x) noexcept {
    for (float& v : x.values()) v = std::max(v, 0.0f);
}
/// GELU, the exact form x * Phi(x) (PyTorch's default approximate='none').
inline void gelu(tensor& x) noexcept {
    for (float& v : x.values()) v = 0.5f * v * (1.0f + std::erf(v * 0.70710678118654752f));
}
inline void sigmoid(tensor& x) noexcept {
    for (float& v : x.values()) v = 1.0f / (1.0f + std::exp(-v));
}

// ---- linear layers ---------------------------------------------------------------------------------

struct linear {
    std::size_t in = 0, out = 0;
    bool has_bias = true;
    tensor weight, bias;

    linear() = default;
    linear(std::size_t in_features, std::size_t out_features, bool bias_ = true)
        : in(in_features), out(out_features), has_bias(bias_) {}

    /// Loads "<prefix>weight" [out, in] and "<prefix>bias" [out].
    void load(const safetensors_file& f, const std::string& prefix) {
        f.load_into(prefix + "weight", weight, {out, in});
        if (has_bias) f.load_into(prefix + "bias", bias, {out});
    }
    /// y [N, out] = x [N, in] W^T + b.
    void forward(const tensor& x, tensor& y) const {
        const std::size_t n = x.size() / in;
        if (n * in != x.size()) throw invalid_argument("linear: input of " + std::to_string(x.size()) + " values is not [N, " + std::to_string(in) + "]");
        y.resize({n, out});
        auto Y = y.as_matrix(n, out);
        Y.noalias() = x.as_matrix(n, in) * weight.as_matrix(out, in).transpose();
        if (has_bias) Y.rowwise() += row_vector(bias.data(), out);
    }
};

struct layer_norm {
    std::size_t dim = 0;
    float eps = 1e-5f;
    tensor weight, bias;

    layer_norm() = default;
    explicit layer_norm(std::size_t d, float e = 1e-5f) : dim(d), eps(e) {}
    void load(const safetensors_file& f, const std::string& prefix) {
        f.load_into(prefix + "weight", weight, {dim});
        f.load_into(prefix + "bias", bias, {dim});
    }
    /// Normalizes each row of x [N, dim] in place (biased variance, like PyTorch).
    void apply(tensor& x) const {
        const std::size_t n = x.size() / dim;
        float* p = x.data();
        for (std::size_t r = 0; r < n; ++r, p += dim) {
            double mean = 0.0, var = 0.0;
            for (std::size_t i = 0; i < dim; ++i) mean += p[i];
            mean /= static_cast<double>(dim);
            for (std::size_t i = 0; i < dim; ++i) var += (p[i] - mean) * (p[i] - mean);
            var /= static_cast<double>(dim);
            const float inv = static_cast<float>(1.0 / std::sqrt(var + eps));
            for (std::size_t i = 0; i < dim; ++i) p[i] = (p[i] - static_cast<float>(mean)) * inv * weight[i] + bias[i];
        }
    }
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
    void load(const safetensors_file& f, const std::string& prefix) {
        for (std::size_t i = 0; i < layers.size(); ++i) {
            layers[i].load(f, prefix + std::to_string(3 * i) + ".");
            if (i < norms.size()) norms[i].load(f, prefix + std::to_string(3 * i + 1) + ".");
        }
    }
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

/// torch.nn.MultiheadAttention (no dropout, no bias_kv, no zero_attn), for one batch element.
struct multihead_attention {
    std::size_t embed = 0, heads = 1;
    tensor in_proj_weight, in_proj_bias, out_weight, out_bias;

    multihead_attention() = default;
    multihead_attention(std::size_t e, std::size_t h) : embed(e), heads(h) {
        if (h == 0 || e % h != 0) throw invalid_argument("multihead_attention: embed must be a multiple of heads");
    }
    void load(const safetensors_file& f, const std::string& prefix) {
        f.load_into(prefix + "in_proj_weight", in_proj_weight, {3 * embed, embed});
        f.load_into(prefix + "in_proj_bias", in_proj_bias, {3 * embed});
        f.load_into(prefix + "out_proj.weight", out_weight, {embed, embed});
        f.load_into(prefix + "out_proj.bias", out_bias, {embed});
    }

    /// out [L, E] = attention of queries q [L, E] over keys k [S, E] and values v [S, E]. `mask`, if not
    /// empty, is either S entries (key padding: true = ignore that key for every query) or L x S entries
    /// (true = query l ignores key s). A query with every key masked gets zeros (PyTorch gives NaN).
    void forward(const tensor& q, const tensor& k, const tensor& v, std::span<const bool> mask, tensor& out) {
        const std::size_t L = q.size() / embed, S = k.size() / embed, E = embed, d = E / heads;
        if (v.size() != S * E) throw invalid_argument("multihead_attention: keys and values differ in length");
        if (!mask.empty() && mask.size() != S && mask.size() != L * S)
            throw invalid_argument("multihead_attention: the mask must have S or L x S entries");
        const auto W = in_proj_weight.as_matrix(3 * E, E);
        qp_.resize({L, E});
        kp_.resize({S, E});
        vp_.resize({S, E});
        qp_.as_matrix(L, E).noalias() = q.as_matrix(L, E) * W.topRows(static_cast<Eigen::Index>(E)).transpose();
        qp_.as_matrix(L, E).rowwise() += row_vector(in_proj_bias.data(), E);
        kp_.as_matrix(S, E).noalias() = k.as_matrix(S, E) * W.middleRows(static_cast<Eigen::Index>(E), static_cast<Eigen::Index>(E)).transpose();
        kp_.as_matrix(S, E).rowwise() += row_vector(in_proj_bias.data() + E, E);
        vp_.as_matrix(S, E).noalias() = v.as_matrix(S, E) * W.bottomRows(static_cast<Eigen::Index>(E)).transpose();
        vp_.as_matrix(S, E).rowwise() += row_vector(in_proj_bias.data() + 2 * E, E);
        ctx_.resize({L, E});
        scores_.resize({L, S});
        const float scale = 1.0f / std::sqrt(static_cast<float>(d));
        for (std::size_t h = 0; h < heads; ++h) {
            const auto Q = qp_.as_matrix(L, E).middleCols(static_cast<Eigen::Index>(h * d), static_cast<Eigen::Index>(d));
            const auto K = kp_.as_matrix(S, E).middleCols(static_cast<Eigen::Index>(h * d), static_cast<Eigen::Index>(d));
            const auto V = vp_.as_matrix(S, E).middleCols(static_cast<Eigen::Index>(h * d), static_cast<Eigen::Index>(d));
            auto A = scores_.as_matrix(L, S);
            A.noalias() = (Q * K.transpose()) * scale;
            for (std::size_t l = 0; l < L; ++l) {
                float mx = -std::numeric_limits<float>::infinity();
                for (std::size_t s = 0; s < S; ++s) {
                    const bool masked = !mask.empty() && (mask.size() == S ? mask[s] : mask[l * S + s]);
                    if (masked) A(static_cast<Eigen::Index>(l), static_cast<Eigen::Index>(s)) = -std::numeric_limits<float>::infinity();
                    mx = std::max(mx, A(static_cast<Eigen::Index>(l), static_cast<Eigen::Index>(s)));
                }
                float sum = 0.0f;
                for (std::size_t s = 0; s < S; ++s) {
                    float& a = A(static_cast<Eigen::Index>(l), static_cast<Eigen::Index>(s));
                    a = std::isfinite(mx) ? std::exp(a - mx) : 0.0f;
                    sum += a;
                }
                const float inv = sum > 0.0f ? 1.0f / sum : 0.0f;
                for (std::size_t s = 0; s < S; ++s) A(static_cast<Eigen::Index>(l), static_cast<Eigen::Index>(s)) *= inv;
            }
            ctx_.as_matrix(L, E).middleCols(static_cast<Eigen::Index>(h * d), static_cast<Eigen::Index>(d)).noalias() = A * V;
        }
        out.resize({L, E});
        out.as_matrix(L, E).noalias() = ctx_.as_matrix(L, E) * out_weight.as_matrix(E, E).transpose();
        out.as_matrix(L, E).rowwise() += row_vector(out_bias.data(), E);
    }

private:
    tensor qp_, kp_, vp_, ctx_, scores_;
};

// ---- images [C, H, W] ------------------------------------------------------------------------------

struct conv2d {
    std::size_t in = 0, out = 0, kernel = 3, stride = 1, padding = 1;
    tensor weight, bias;

    conv2d() = default;
    conv2d(std::size_t in_ch, std::size_t out_ch, std::size_t k = 3, std::size_t s = 1, std::size_t pad = 1)
        : in(in_ch), out(out_ch), kernel(k), stride(s), padding(pad) {
        if (k == 0 || s == 0) throw invalid_argument("conv2d: kernel and stride must be positive");
    }
    void load(const safetensors_file& f, const std::string& prefix) {
        f.load_into(prefix + "weight", weight, {out, in, kernel, kernel});
        f.load_into(prefix + "bias", bias, {out});
    }
    [[nodiscard]] std::size_t out_size(std::size_t n) const noexcept { return (n + 2 * padding - kernel) / stride + 1; }

    /// y [out, H', W'] from x [in, H, W] (x may be a view of a larger tensor: pass its data and dims).
    void forward(const float* x, std::size_t H, std::size_t W, tensor& y, thread_pool* pool = nullptr) {
        if (H + 2 * padding < kernel || W + 2 * padding < kernel) throw invalid_argument("conv2d: input smaller than the kernel");
        const std::size_t Ho = out_size(H), Wo = out_size(W), K = in * kernel * kernel;
        y.resize({out, Ho, Wo});
        const auto Wm = weight.as_matrix(out, K);
        // Tiles of output rows; each tile's im2col block is [K, rows * Wo].
        const std::size_t rows_per_tile = std::max<std::size_t>(1, std::min<std::size_t>(Ho, (1u << 15) / std::max<std::size_t>(1, Wo)));
        const std::size_t tiles = (Ho + rows_per_tile - 1) / rows_per_tile;
        const unsigned threads = pool ? pool->size() : 1;
        if (cols_.size() < threads) cols_.resize(threads);
        if (part_.size() < threads) part_.resize(threads);
        auto run = [&](std::size_t t0, std::size_t t1, unsigned slot) {
            tensor& cols = cols_[slot];
            tensor& part = part_[slot];
            for (std::size_t t = t0; t < t1; ++t) {
                const std::size_t r0 = t * rows_per_tile, r1 = std::min(Ho, r0 + rows_per_tile), n = (r1 - r0) * Wo;
                cols.resize({K, n});
                float* c = cols.data();
                for (std::size_t ci = 0; ci < in; ++ci)
                    for (std::size_t ky = 0; ky < kernel; ++ky)
                        for (std::size_t kx = 0; kx < kernel; ++kx, c += n) {
                            const float* xc = x + ci * H * W;
                            for (std::size_t oy = r0; oy < r1; ++oy) {
                                float* dst = c + (oy - r0) * Wo;
                                const long iy = static_cast<long>(oy * stride + ky) - static_cast<long>(padding);
                                if (iy < 0 || iy >= static_cast<long>(H)) {
                                    std::fill(dst, dst + Wo, 0.0f);
                                    continue;
                                }
                                const float* src = xc + static_cast<std::size_t>(iy) * W;
                                for (std::size_t ox = 0; ox < Wo; ++ox) {
                                    const long ix = static_cast<long>(ox * stride + kx) - static_cast<long>(padding);
                                    dst[ox] = (ix >= 0 && ix < static_cast<long>(W)) ? src[ix] : 0.0f;
                                }
                            }
                        }
                part.resize({out, n});
                auto P = part.as_matrix(out, n);
                P.noalias() = Wm * cols.as_matrix(K, n);
                for (std::size_t o = 0; o < out; ++o) {
                    float* yrow = y.data() + o * Ho * Wo + r0 * Wo;
                    const float* prow = part.data() + o * n;
                    const float b = bias[o];
                    for (std::size_t i = 0; i < n; ++i) yrow[i] = prow[i] + b;
                }
            }
        };
        if (pool && pool->size() > 1 && tiles > 1) {
            pool->parallel_for(pool->size(), [&](std::size_t b, std::size_t e) {
                for (std::size_t s = b; s < e; ++s) run(tiles * s / pool->size(), tiles * (s + 1) / pool->size(), static_cast<unsigned>(s));
            });
        } else {
            run(0, tiles, 0);
        }
    }
    void forward(const tensor& x, tensor& y, thread_pool* pool = nullptr) {
        if (x.rank() != 3 || x.dim(0) != in) throw invalid_argument("conv2d: input is " + x.dims().str() + ", expected [" + std::to_string(in) + ", H, W]");
        forward(x.data(), x.dim(1), x.dim(2), y, pool);
    }

private:
    std::vector<tensor> cols_, part_;
};

/// torch.nn.ConvTranspose2d(in, out, kernel_size=2, stride=2): doubles the resolution.
struct conv_transpose2d {
    std::size_t in = 0, out = 0;
    tensor weight, bias;

    conv_transpose2d() = default;
    conv_transpose2d(std::size_t in_ch, std::size_t out_ch) : in(in_ch), out(out_ch) {}
    void load(const safetensors_file& f, const std::string& prefix) {
        f.load_into(prefix + "weight", weight, {in, out, 2, 2});
        f.load_into(prefix + "bias", bias, {out});
    }
    /// y [out, 2H, 2W] from x [in, H, W]: y[o, 2i+a, 2j+b] = b[o] + sum_c x[c, i, j] w[c, o, a, b].
    void forward(const tensor& x, tensor& y) {
        if (x.rank() != 3 || x.dim(0) != in) throw invalid_argument("conv_transpose2d: input is " + x.dims().str());
        const std::size_t H = x.dim(1), W = x.dim(2), HW = H * W;
        y.resize({out, 2 * H, 2 * W});
        // wt[(a b), o, c] so that each (a, b) is one product [out, in] x [in, HW].
        wab_.resize({4, out, in});
        for (std::size_t c = 0; c < in; ++c)
            for (std::size_t o = 0; o < out; ++o)
                for (std::size_t ab = 0; ab < 4; ++ab) wab_[(ab * out + o) * in + c] = weight[((c * out + o) * 4) + ab];
        tmp_.resize({out, HW});
        for (std::size_t ab = 0; ab < 4; ++ab) {
            const std::size_t a = ab / 2, b = ab % 2;
            auto T = tmp_.as_matrix(out, HW);
            T.noalias() = Eigen::Map<const row_matrix>(wab_.data() + ab * out * in, static_cast<Eigen::Index>(out),
                                                       static_cast<Eigen::Index>(in)) *
                          x.as_matrix(in, HW);
            for (std::size_t o = 0; o < out; ++o) {
                const float bo = bias[o];
                const float* t = tmp_.data() + o * HW;
                float* yo = y.data() + o * 4 * HW;
                for (std::size_t i = 0; i < H; ++i)
                    for (std::size_t j = 0; j < W; ++j) yo[(2 * i + a) * 2 * W + 2 * j + b] = t[i * W + j] + bo;
            }
        }
    }

private:
    tensor wab_, tmp_;
};

/// Max pooling with kernel = stride = `factor` (floor of the size, like PyTorch): y [C, H/f, W/f].
inline void max_pool2d(const tensor& x, std::size_t factor, tensor& y) {
    if (x.rank() != 3 || factor == 0) throw invalid_argument("max_pool2d: expects [C, H, W] and factor >= 1");
    const std::size_t C = x.dim(0), H = x.dim(1), W = x.dim(2), Ho = H / factor, Wo = W / factor;
    y.resize({C, Ho, Wo});
    for (std::size_t c = 0; c < C; ++c)
        for (std::size_t i = 0; i < Ho; ++i)
            for (std::size_t j = 0; j < Wo; ++j) {
                float m = -std::numeric_limits<float>::infinity();
                for (std::size_t a = 0; a < factor; ++a) {
                    const float* row = x.data() + (c * H + i * factor + a) * W + j * factor;
                    for (std::size_t b = 0; b < factor; ++b) m = std::max(m, row[b]);
                }
                y[(c * Ho + i) * Wo + j] = m;
            }
}

/// Concatenation along channels: y [Ca + Cb (+ Cc), H, W].
inline void concat_channels(const tensor& a, const tensor& b, tensor& y, const tensor* c = nullptr) {
    if (a.rank() != 3 || b.rank() != 3 || a.dim(1) != b.dim(1) || a.dim(2) != b.dim(2) ||
        (c && (c->rank() != 3 || c->dim(1) != a.dim(1) || c->dim(2) != a.dim(2))))
        throw invalid_argument("concat_channels: spatial sizes differ");
    const std::size_t hw = a.dim(1) * a.dim(2), cc = c ? c->dim(0) : 0;
    y.resize({a.dim(0) + b.dim(0) + cc, a.dim(1), a.dim(2)});
    std::copy(a.values().begin(), a.values().end(), y.data());
    std::copy(b.values().begin(), b.values().end(), y.data() + a.size());
    if (c) std::copy(c->values().begin(), c->values().end(), y.data() + a.size() + b.size());
    (void)hw;
}

}  // namespace hype::nn
