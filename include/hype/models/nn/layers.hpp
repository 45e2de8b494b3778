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
/// Stride-1 convolutions run as a register-blocked direct convolution on Eigen's SIMD packets (inputs
/// may be a list of channel blocks, a concatenation that is never copied; the ReLU can be fused), other
/// strides as tiled im2col + matrix products (Eigen); both optionally on a thread_pool.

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

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__) && !defined(HYPE_NN_NO_DISPATCH)
#include <immintrin.h>
#endif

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
    Eigen::Map<Eigen::ArrayXf> a(x.data(), static_cast<Eigen::Index>(x.size()));
    a = a.max(0.0f);
}
/// GELU, the exact form x * Phi(x) (PyTorch's default approximate='none').
inline void gelu(tensor& x) noexcept {
    for (float& v : x.values()) v = 0.5f * v * (1.0f + std::erf(v * 0.70710678118654752f));
}
/// The logistic function 1 / (1 + exp(-x)), vectorized (Eigen's rational approximation, within a
/// few ulp of the exact value).
inline void sigmoid(float* x, std::size_t n) noexcept {
    Eigen::Map<Eigen::ArrayXf> a(x, static_cast<Eigen::Index>(n));
    a = a.logistic();
}
inline void sigmoid(tensor& x) noexcept { sigmoid(x.data(), x.size()); }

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

/// One block of channels of a convolution's input: `channels` planes of H x W floats at `data` (CHW).
/// A list of parts is their concatenation along channels, in order, read in place (no copy of the
/// concatenation is ever made: a U-Net decoder passes [upsampled, skip, E] this way).
struct conv_part {
    const float* data = nullptr;
    std::size_t channels = 0;
};

/// The instruction set of the direct (stride-1) convolution kernel. `automatic` picks, at run time, the
/// widest one the CPU supports among AVX-512F and AVX2 + FMA (x86-64 with GCC or Clang; the kernels are
/// compiled for those targets whatever the build's flags, as PyTorch's are), else `portable`: Eigen's
/// SIMD packets of the build's own flags (SSE2 on a default x86-64 build). Every choice gives the same
/// result up to float rounding (summation order within a block is the same; FMA versus mul + add).
enum class conv_simd { automatic, portable, avx2, avx512 };

/// An activation applied to a convolution's output as part of it.
enum class conv_activation { none, relu, sigmoid };

namespace detail {

// Arguments of one kernel call: conv_ob(isa) output channels x nx output columns of one output row.
// `in` points at the first needed cell of input channel 0 in a zero-padded band (channels `cs` floats
// apart, rows `rs`), `w` at the packed weights [C][k][k][ob] of the channel block, `b` at its ob
// biases. The kernel writes `no` channels (planes `ps` floats apart) and `nx` columns at `y`, reading
// up to a whole number of vectors past nx (the band is padded for that).
struct conv_block_args {
    const float* in;
    std::size_t cs, rs, C, k;
    const float* w;
    const float* b;
    float* y;
    std::size_t ps, no, nx;
    bool relu;
};
using conv_block_fn = void (*)(const conv_block_args&);

// A kernel family: `ob` output channels per block, `ps` floats per vector, up to `nv` vectors of
// columns per block; fn[kernel variant: 0 any k, 1 k = 1, 2 k = 3][vectors - 1].
struct conv_kernels {
    std::size_t ob = 0, ps = 0, nv = 0;
    conv_block_fn fn[3][4] = {};
};

// The portable kernel: Eigen's widest float packet of the build (SSE: 4 floats, AVX: 8, AVX-512: 16).
using conv_packet = Eigen::internal::packet_traits<float>::type;
inline constexpr std::size_t conv_packet_size = sizeof(conv_packet) / sizeof(float);
inline constexpr std::size_t conv_portable_ob = (EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS) >= 32 ? 8 : 4;

template <std::size_t K, std::size_t NV>
void conv_block_portable(const conv_block_args& a) {
    namespace ei = Eigen::internal;
    constexpr std::size_t OB = conv_portable_ob, PS = conv_packet_size;
    const std::size_t k = K ? K : a.k, C = a.C, cs = a.cs, rs = a.rs;
    const float* w = a.w;
    conv_packet acc[OB][NV];
    for (std::size_t o = 0; o < OB; ++o)
        for (std::size_t v = 0; v < NV; ++v) acc[o][v] = ei::pset1<conv_packet>(a.b[o]);
    const float* in = a.in;
    for (std::size_t c = 0; c < C; ++c, in += cs) {
        const float* row = in;
        for (std::size_t ky = 0; ky < k; ++ky, row += rs)
            for (std::size_t kx = 0; kx < k; ++kx, w += OB) {
                conv_packet xv[NV];
                for (std::size_t v = 0; v < NV; ++v) xv[v] = ei::ploadu<conv_packet>(row + kx + v * PS);
                for (std::size_t o = 0; o < OB; ++o) {
                    const conv_packet wv = ei::pset1<conv_packet>(w[o]);
                    for (std::size_t v = 0; v < NV; ++v) acc[o][v] = ei::pmadd(wv, xv[v], acc[o][v]);
                }
            }
    }
    if (a.relu) {
        const conv_packet zero = ei::pset1<conv_packet>(0.0f);
        for (std::size_t o = 0; o < OB; ++o)
            for (std::size_t v = 0; v < NV; ++v) acc[o][v] = ei::pmax(acc[o][v], zero);
    }
    // Constant indices into acc (OB is a constant, the break is the tail) keep it in registers: an
    // index bounded by a run-time count makes some compilers (Clang) spill the accumulators to memory.
#pragma GCC unroll 8
    for (std::size_t o = 0; o < OB; ++o) {
        if (o >= a.no) break;
        float* y = a.y + o * a.ps;
        if (a.nx == NV * PS) {
            for (std::size_t v = 0; v < NV; ++v) ei::pstoreu(y + v * PS, acc[o][v]);
        } else {
            float tmp[NV * PS];
            for (std::size_t v = 0; v < NV; ++v) ei::pstoreu(tmp + v * PS, acc[o][v]);
            std::copy(tmp, tmp + a.nx, y);
        }
    }
}

inline const conv_kernels& portable_kernels() {
    static const conv_kernels k = [] {
        conv_kernels t;
        t.ob = conv_portable_ob;
        t.ps = conv_packet_size;
        t.nv = 2;
        t.fn[0][0] = conv_block_portable<0, 1>;
        t.fn[0][1] = conv_block_portable<0, 2>;
        t.fn[1][0] = conv_block_portable<1, 1>;
        t.fn[1][1] = conv_block_portable<1, 2>;
        t.fn[2][0] = conv_block_portable<3, 1>;
        t.fn[2][1] = conv_block_portable<3, 2>;
        return t;
    }();
    return k;
}

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__) && !defined(HYPE_NN_NO_DISPATCH)
#define HYPE_NN_X86_KERNELS 1

// AVX-512F: 8 output channels x up to 2 vectors of 16 columns (16 of the 32 registers accumulate).
template <std::size_t K, std::size_t NV>
__attribute__((target("avx512f"))) void conv_block_avx512(const conv_block_args& a) {
    constexpr std::size_t OB = 8, PS = 16;
    const std::size_t k = K ? K : a.k, C = a.C, cs = a.cs, rs = a.rs;
    const float* w = a.w;
    __m512 acc[OB][NV];
#pragma GCC unroll 8
    for (std::size_t o = 0; o < OB; ++o)
#pragma GCC unroll 4
        for (std::size_t v = 0; v < NV; ++v) acc[o][v] = _mm512_set1_ps(a.b[o]);
    const float* in = a.in;
    for (std::size_t c = 0; c < C; ++c, in += cs) {
        const float* row = in;
        for (std::size_t ky = 0; ky < k; ++ky, row += rs)
            for (std::size_t kx = 0; kx < k; ++kx, w += OB) {
                __m512 xv[NV];
#pragma GCC unroll 4
                for (std::size_t v = 0; v < NV; ++v) xv[v] = _mm512_loadu_ps(row + kx + v * PS);
#pragma GCC unroll 8
                for (std::size_t o = 0; o < OB; ++o) {
                    const __m512 wv = _mm512_set1_ps(w[o]);
#pragma GCC unroll 4
                    for (std::size_t v = 0; v < NV; ++v) acc[o][v] = _mm512_fmadd_ps(wv, xv[v], acc[o][v]);
                }
            }
    }
    if (a.relu) {
        const __m512 zero = _mm512_setzero_ps();
#pragma GCC unroll 8
        for (std::size_t o = 0; o < OB; ++o)
#pragma GCC unroll 4
            for (std::size_t v = 0; v < NV; ++v) acc[o][v] = _mm512_maskz_max_ps(static_cast<__mmask16>(0xffffu), acc[o][v], zero);  // (maskz: GCC 12 warns on max_ps)
    }
    // Constant indices into acc (OB is a constant, the break is the tail) keep it in registers: an
    // index bounded by a run-time count makes some compilers (Clang) spill the accumulators to memory.
#pragma GCC unroll 8
    for (std::size_t o = 0; o < OB; ++o) {
        if (o >= a.no) break;
        float* y = a.y + o * a.ps;
#pragma GCC unroll 4
        for (std::size_t v = 0; v < NV; ++v) {
            const std::size_t done = v * PS;
            if (done >= a.nx) break;
            const std::size_t n = std::min(PS, a.nx - done);
            const __mmask16 m = static_cast<__mmask16>(n == PS ? 0xffffu : (1u << n) - 1u);
            _mm512_mask_storeu_ps(y + done, m, acc[o][v]);
        }
    }
}

// AVX2 + FMA: 4 output channels x up to 3 vectors of 8 columns (12 of the 16 registers accumulate).
template <std::size_t K, std::size_t NV>
__attribute__((target("avx2,fma"))) void conv_block_avx2(const conv_block_args& a) {
    constexpr std::size_t OB = 4, PS = 8;
    const std::size_t k = K ? K : a.k, C = a.C, cs = a.cs, rs = a.rs;
    const float* w = a.w;
    __m256 acc[OB][NV];
#pragma GCC unroll 4
    for (std::size_t o = 0; o < OB; ++o)
#pragma GCC unroll 4
        for (std::size_t v = 0; v < NV; ++v) acc[o][v] = _mm256_set1_ps(a.b[o]);
    const float* in = a.in;
    for (std::size_t c = 0; c < C; ++c, in += cs) {
        const float* row = in;
        for (std::size_t ky = 0; ky < k; ++ky, row += rs)
            for (std::size_t kx = 0; kx < k; ++kx, w += OB) {
                __m256 xv[NV];
#pragma GCC unroll 4
                for (std::size_t v = 0; v < NV; ++v) xv[v] = _mm256_loadu_ps(row + kx + v * PS);
#pragma GCC unroll 4
                for (std::size_t o = 0; o < OB; ++o) {
                    const __m256 wv = _mm256_broadcast_ss(w + o);
#pragma GCC unroll 4
                    for (std::size_t v = 0; v < NV; ++v) acc[o][v] = _mm256_fmadd_ps(wv, xv[v], acc[o][v]);
                }
            }
    }
    if (a.relu) {
        const __m256 zero = _mm256_setzero_ps();
#pragma GCC unroll 4
        for (std::size_t o = 0; o < OB; ++o)
#pragma GCC unroll 4
            for (std::size_t v = 0; v < NV; ++v) acc[o][v] = _mm256_max_ps(acc[o][v], zero);
    }
    // Constant indices into acc (OB is a constant, the break is the tail) keep it in registers: an
    // index bounded by a run-time count makes some compilers (Clang) spill the accumulators to memory.
#pragma GCC unroll 8
    for (std::size_t o = 0; o < OB; ++o) {
        if (o >= a.no) break;
        float* y = a.y + o * a.ps;
        if (a.nx == NV * PS) {
#pragma GCC unroll 4
            for (std::size_t v = 0; v < NV; ++v) _mm256_storeu_ps(y + v * PS, acc[o][v]);
        } else {
            alignas(32) float tmp[NV * PS];
#pragma GCC unroll 4
            for (std::size_t v = 0; v < NV; ++v) _mm256_store_ps(tmp + v * PS, acc[o][v]);
            std::copy(tmp, tmp + a.nx, y);
        }
    }
}

inline const conv_kernels& avx512_kernels() {
    static const conv_kernels k = [] {
        conv_kernels t;
        t.ob = 8;
        t.ps = 16;
        t.nv = 2;
        t.fn[0][0] = conv_block_avx512<0, 1>;
        t.fn[0][1] = conv_block_avx512<0, 2>;
        t.fn[1][0] = conv_block_avx512<1, 1>;
        t.fn[1][1] = conv_block_avx512<1, 2>;
        t.fn[2][0] = conv_block_avx512<3, 1>;
        t.fn[2][1] = conv_block_avx512<3, 2>;
        return t;
    }();
    return k;
}
inline const conv_kernels& avx2_kernels() {
    static const conv_kernels k = [] {
        conv_kernels t;
        t.ob = 4;
        t.ps = 8;
        t.nv = 3;
        t.fn[0][0] = conv_block_avx2<0, 1>;
        t.fn[0][1] = conv_block_avx2<0, 2>;
        t.fn[0][2] = conv_block_avx2<0, 3>;
        t.fn[1][0] = conv_block_avx2<1, 1>;
        t.fn[1][1] = conv_block_avx2<1, 2>;
        t.fn[1][2] = conv_block_avx2<1, 3>;
        t.fn[2][0] = conv_block_avx2<3, 1>;
        t.fn[2][1] = conv_block_avx2<3, 2>;
        t.fn[2][2] = conv_block_avx2<3, 3>;
        return t;
    }();
    return k;
}
#endif

}  // namespace detail

/// Whether this build and CPU can run the direct convolution with `s` (automatic and portable: always).
[[nodiscard]] inline bool conv_simd_supported(conv_simd s) noexcept {
#if defined(HYPE_NN_X86_KERNELS)
    if (s == conv_simd::avx512) return __builtin_cpu_supports("avx512f");
    if (s == conv_simd::avx2) return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return true;
#else
    return s == conv_simd::automatic || s == conv_simd::portable;
#endif
}

namespace detail {
inline const conv_kernels& select_kernels(conv_simd s) {
    if (!conv_simd_supported(s)) throw invalid_argument("conv2d: the requested SIMD kernel is not supported by this build or CPU");
#if defined(HYPE_NN_X86_KERNELS)
    if (s == conv_simd::avx512) return avx512_kernels();
    if (s == conv_simd::avx2) return avx2_kernels();
    if (s == conv_simd::automatic) {
        static const conv_kernels* best = conv_simd_supported(conv_simd::avx512) ? &avx512_kernels()
                                          : conv_simd_supported(conv_simd::avx2) ? &avx2_kernels()
                                                                                 : &portable_kernels();
        return *best;
    }
#endif
    return portable_kernels();
}
}  // namespace detail

/// torch.nn.Conv2d(in, out, kernel, stride, padding) for one image, with zero padding.
///
/// Stride 1 (the U-Net's 3x3 and 1x1 convolutions) runs a direct convolution: the input rows that a
/// band of output rows needs are copied, zero-padded, into a small per-thread buffer (reading the
/// input as a list of conv_part, so a concatenation costs nothing), and a register-blocked SIMD kernel
/// (see conv_simd) sums over the input channels and taps for a block of output channels and columns,
/// adding the bias and, if asked, applying the ReLU as it stores. Other strides run as tiled im2col +
/// matrix products (Eigen). With a thread_pool, the output rows are split between the threads. The
/// workspaces (packed weights, bands, im2col tiles) are kept, so repeated calls with the same sizes
/// allocate nothing.
struct conv2d {
    std::size_t in = 0, out = 0, kernel = 3, stride = 1, padding = 1;
    tensor weight, bias;
    conv_simd simd = conv_simd::automatic;  ///< kernel of the stride-1 path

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
        const conv_part part{x, in};
        forward(std::span<const conv_part>(&part, 1), H, W, y, pool, conv_activation::none);
    }
    void forward(const tensor& x, tensor& y, thread_pool* pool = nullptr) {
        if (x.rank() != 3 || x.dim(0) != in) throw invalid_argument("conv2d: input is " + x.dims().str() + ", expected [" + std::to_string(in) + ", H, W]");
        forward(x.data(), x.dim(1), x.dim(2), y, pool);
    }

    /// y [out, H', W'] from the concatenation of `parts` along channels (each [channels, H, W]; their
    /// channels must add up to `in`), followed by the activation `act` (fused: the ReLU into the kernel's
    /// stores, the sigmoid into each band of rows while it is in cache).
    /// Throws hype::invalid_argument for a channel count that does not match, an input smaller than the
    /// kernel, or weights of the wrong size.
    void forward(std::span<const conv_part> parts, std::size_t H, std::size_t W, tensor& y, thread_pool* pool = nullptr,
                 conv_activation act = conv_activation::none) {
        std::size_t channels = 0;
        for (const conv_part& p : parts) {
            if (!p.data && p.channels) throw invalid_argument("conv2d: an input part has no data");
            channels += p.channels;
        }
        if (channels != in)
            throw invalid_argument("conv2d: the input has " + std::to_string(channels) + " channels, expected " + std::to_string(in));
        if (H + 2 * padding < kernel || W + 2 * padding < kernel || H == 0 || W == 0)
            throw invalid_argument("conv2d: input smaller than the kernel");
        if (weight.size() != out * in * kernel * kernel || bias.size() != out)
            throw invalid_argument("conv2d: the weights are not loaded");
        if (stride == 1) {
            forward_direct(parts, H, W, y, pool, act);
            return;
        }
        const float* x = parts.size() == 1 ? parts[0].data : nullptr;
        if (!x) {  // the im2col path reads one contiguous input: concatenate
            concat_.resize({in, H, W});
            float* d = concat_.data();
            for (const conv_part& p : parts) d = std::copy(p.data, p.data + p.channels * H * W, d);
            x = concat_.data();
        }
        forward_im2col(x, H, W, y, pool);
        if (act == conv_activation::relu) relu(y);
        if (act == conv_activation::sigmoid) sigmoid(y);
    }

private:
    struct direct_job {
        conv2d* self;
        const detail::conv_kernels* kern;
        std::span<const conv_part> parts;
        std::size_t H, W, Ho, Wo, bw, band, chunks, blocks, threads;
        tensor* y;
        conv_activation act;
    };

    // Stride 1: direct convolution over zero-padded bands of input rows.
    void forward_direct(std::span<const conv_part> parts, std::size_t H, std::size_t W, tensor& y, thread_pool* pool,
                        conv_activation act) {
        const detail::conv_kernels& kern = detail::select_kernels(simd);
        const std::size_t k = kernel, kk = k * k, Ho = out_size(H), Wo = out_size(W), ob = kern.ob;
        y.resize({out, Ho, Wo});
        // Weights packed as [channel block][in][ky][kx][ob] (zeros past `out`), biases [block][ob].
        const std::size_t blocks = (out + ob - 1) / ob;
        wpack_.resize({blocks * in * kk * ob});
        bpack_.resize({blocks * ob});
        wpack_.zero();
        bpack_.zero();
        for (std::size_t o = 0; o < out; ++o) {
            const std::size_t b = o / ob, oi = o % ob;
            bpack_[b * ob + oi] = bias[o];
            for (std::size_t c = 0; c < in; ++c)
                for (std::size_t t = 0; t < kk; ++t) wpack_[((b * in + c) * kk + t) * ob + oi] = weight[(o * in + c) * kk + t];
        }
        // A band holds rows of every input channel, zero-padded: `bw` columns (a block reads up to a
        // whole block of columns past the last output column) and `band + k - 1` rows for `band` output
        // rows (up to 32, within about 4 MB). The kernel's working set is k rows of the band whatever
        // its height, so tall bands cost no locality and copy few halo rows twice.
        const std::size_t xb = kern.ps * kern.nv, chunks = (Wo + xb - 1) / xb, bw = chunks * xb + k - 1;
        const std::size_t row_bytes = in * bw * sizeof(float), budget = std::size_t{1} << 22;
        const std::size_t band = std::clamp<std::size_t>(budget / std::max<std::size_t>(1, row_bytes), k, 32 + k - 1) - (k - 1);
        const unsigned threads = pool ? std::max(1u, std::min<unsigned>(pool->size(), static_cast<unsigned>(Ho))) : 1;
        if (bands_.size() < threads) bands_.resize(threads);
        const direct_job job{this, &kern, parts, H, W, Ho, Wo, bw, band, chunks, blocks, threads, &y, act};
        const direct_job* jp = &job;
        // One pointer captured: std::function keeps it without allocating.
        auto run = [jp](std::size_t s0, std::size_t s1) {
            for (std::size_t s = s0; s < s1; ++s) jp->self->direct_rows(*jp, s);
        };
        if (threads > 1)
            pool->parallel_for(threads, run);
        else
            run(0, 1);
    }

    // The output rows of thread `slot`, band by band.
    void direct_rows(const direct_job& j, std::size_t slot) {
        const detail::conv_kernels& kern = *j.kern;
        const std::size_t r_begin = j.Ho * slot / j.threads, r_end = j.Ho * (slot + 1) / j.threads;
        const std::size_t k = kernel, kk = k * k, rows_cap = j.band + k - 1, cs = rows_cap * j.bw, plane = j.Ho * j.Wo;
        const std::size_t ob = kern.ob, xb = kern.ps * kern.nv, variant = k == 1 ? 1 : (k == 3 ? 2 : 0);
        tensor& buf = bands_[slot];
        // The padding columns are zeroed when the band's geometry changes, and never written after.
        const shape geometry{in, rows_cap, j.bw};
        if (!(buf.dims() == geometry)) {
            buf.resize(geometry);
            buf.zero();
        }
        detail::conv_block_args a{};
        a.cs = cs;
        a.rs = j.bw;
        a.C = in;
        a.k = k;
        a.ps = plane;
        a.relu = j.act == conv_activation::relu;
        for (std::size_t r0 = r_begin; r0 < r_end; r0 += j.band) {
            const std::size_t r1 = std::min(r_end, r0 + j.band), nrows = r1 - r0 + k - 1;
            // Input rows r0 - padding .. r1 - 2 - padding + k of every channel, zero-padded.
            std::size_t c = 0;
            for (const conv_part& p : j.parts)
                for (std::size_t ci = 0; ci < p.channels; ++ci, ++c) {
                    float* dst = buf.data() + c * cs;
                    for (std::size_t rr = 0; rr < nrows; ++rr, dst += j.bw) {
                        const long iy = static_cast<long>(r0 + rr) - static_cast<long>(padding);
                        if (iy < 0 || iy >= static_cast<long>(j.H)) {
                            std::fill(dst, dst + j.bw, 0.0f);
                            continue;
                        }
                        const float* src = p.data + (ci * j.H + static_cast<std::size_t>(iy)) * j.W;
                        std::copy(src, src + j.W, dst + padding);
                    }
                }
            for (std::size_t r = r0; r < r1; ++r)
                for (std::size_t ch = 0; ch < j.chunks; ++ch) {
                    const std::size_t x0 = ch * xb;
                    a.nx = std::min(xb, j.Wo - x0);
                    a.in = buf.data() + (r - r0) * j.bw + x0;
                    const detail::conv_block_fn fn = kern.fn[variant][(a.nx + kern.ps - 1) / kern.ps - 1];
                    for (std::size_t b = 0; b < j.blocks; ++b) {
                        a.no = std::min(ob, out - b * ob);
                        a.w = wpack_.data() + b * in * kk * ob;
                        a.b = bpack_.data() + b * ob;
                        a.y = j.y->data() + b * ob * plane + r * j.Wo + x0;
                        fn(a);
                    }
                }
            if (j.act == conv_activation::sigmoid)
                for (std::size_t o = 0; o < out; ++o) sigmoid(j.y->data() + o * plane + r0 * j.Wo, (r1 - r0) * j.Wo);
        }
    }

    // Other strides: tiles of output rows as im2col blocks [K, rows * Wo] times the weights [out, K].
    void forward_im2col(const float* x, std::size_t H, std::size_t W, tensor& y, thread_pool* pool) {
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

    std::vector<tensor> cols_, part_, bands_;
    tensor wpack_, bpack_, concat_;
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
    /// Runs as one 1x1 convolution to 4 out channels ordered (a, b, o) (the direct kernel, on `pool`
    /// if given), then interleaves them.
    void forward(const tensor& x, tensor& y, thread_pool* pool = nullptr) {
        if (x.rank() != 3 || x.dim(0) != in) throw invalid_argument("conv_transpose2d: input is " + x.dims().str());
        forward(x.data(), x.dim(1), x.dim(2), y, pool);
    }
    /// The same from x [in, H, W] given by its data and sizes.
    void forward(const float* x, std::size_t H, std::size_t W, tensor& y, thread_pool* pool = nullptr) {
        if (weight.size() != in * out * 4 || bias.size() != out) throw invalid_argument("conv_transpose2d: the weights are not loaded");
        if (pointwise_.in != in || pointwise_.out != 4 * out) pointwise_ = conv2d(in, 4 * out, 1, 1, 0);
        pointwise_.simd = simd;
        pointwise_.weight.resize({4 * out, in, 1, 1});
        pointwise_.bias.resize({4 * out});
        for (std::size_t ab = 0; ab < 4; ++ab)
            for (std::size_t o = 0; o < out; ++o) {
                pointwise_.bias[ab * out + o] = bias[o];
                for (std::size_t c = 0; c < in; ++c) pointwise_.weight[(ab * out + o) * in + c] = weight[(c * out + o) * 4 + ab];
            }
        pointwise_.forward(x, H, W, tmp_, pool);
        y.resize({out, 2 * H, 2 * W});
        const std::size_t HW = H * W;
        for (std::size_t o = 0; o < out; ++o)
            for (std::size_t a = 0; a < 2; ++a) {
                const float* t0 = tmp_.data() + ((2 * a) * out + o) * HW;
                const float* t1 = tmp_.data() + ((2 * a + 1) * out + o) * HW;
                for (std::size_t i = 0; i < H; ++i) {
                    float* dst = y.data() + (o * 2 * H + 2 * i + a) * 2 * W;
                    const float* s0 = t0 + i * W;
                    const float* s1 = t1 + i * W;
                    for (std::size_t j = 0; j < W; ++j) {
                        dst[2 * j] = s0[j];
                        dst[2 * j + 1] = s1[j];
                    }
                }
            }
    }

    conv_simd simd = conv_simd::automatic;  ///< kernel of the 1x1 convolution

private:
    conv2d pointwise_;
    tensor tmp_;
};

namespace detail {
// One output row of max pooling by F (F = 0: by f at run time); branch-free so that it vectorizes.
template <std::size_t F>
inline void max_pool_row(const float* src, std::size_t W, std::size_t f_rt, std::size_t Wo, float* out) noexcept {
    const std::size_t f = F ? F : f_rt;
    for (std::size_t j = 0; j < Wo; ++j) {
        float m = src[j * f];
        for (std::size_t a = 0; a < f; ++a)
            for (std::size_t b = 0; b < f; ++b) {
                const float v = src[a * W + j * f + b];
                m = v > m ? v : m;
            }
        out[j] = m;
    }
}
}  // namespace detail

/// Max pooling with kernel = stride = `factor` of raw planes: dst [C, H/f, W/f] from src [C, H, W]
/// (floor of the sizes, like PyTorch), rows split between the threads of `pool` if given.
inline void max_pool2d(const float* src, std::size_t C, std::size_t H, std::size_t W, std::size_t factor, float* dst,
                       thread_pool* pool = nullptr) {
    if (factor == 0) throw invalid_argument("max_pool2d: factor must be >= 1");
    struct job_t {
        const float* src;
        float* dst;
        std::size_t H, W, f, Ho, Wo;
    } const job{src, dst, H, W, factor, H / factor, W / factor};
    const job_t* jp = &job;
    auto rows = [jp](std::size_t r0, std::size_t r1) {  // flattened (channel, output row) indices
        const job_t& j = *jp;
        for (std::size_t q = r0; q < r1; ++q) {
            const std::size_t c = q / j.Ho, i = q % j.Ho;
            const float* base = j.src + (c * j.H + i * j.f) * j.W;
            float* out = j.dst + q * j.Wo;
            if (j.f == 2)
                detail::max_pool_row<2>(base, j.W, 2, j.Wo, out);
            else if (j.f == 4)
                detail::max_pool_row<4>(base, j.W, 4, j.Wo, out);
            else
                detail::max_pool_row<0>(base, j.W, j.f, j.Wo, out);
        }
    };
    const std::size_t n = C * job.Ho;
    if (pool && pool->size() > 1 && n > 1)
        pool->parallel_for(n, rows);
    else
        rows(0, n);
}

/// Max pooling with kernel = stride = `factor` (floor of the size, like PyTorch): y [C, H/f, W/f].
inline void max_pool2d(const tensor& x, std::size_t factor, tensor& y, thread_pool* pool = nullptr) {
    if (x.rank() != 3 || factor == 0) throw invalid_argument("max_pool2d: expects [C, H, W] and factor >= 1");
    const std::size_t C = x.dim(0), H = x.dim(1), W = x.dim(2);
    y.resize({C, H / factor, W / factor});
    max_pool2d(x.data(), C, H, W, factor, y.data(), pool);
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
