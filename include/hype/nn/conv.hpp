#pragma once
/// \file
/// Convolution layers of hype's reference networks, for one image [C, H, W], with PyTorch's parameter
/// layouts and names (see dense.hpp for the parameter visitors):
///   conv2d             weight [out, in, k, k], bias [out]; stride, zero padding
///   conv_transpose2d   weight [in, out, 2, 2], bias [out]; kernel 2, stride 2 (upsampling by 2)
///   max_pool2d         kernel = stride = factor (2 for U-Net stages)
///   concat_channels
/// Stride-1 convolutions run as a register-blocked direct convolution (the kernel of conv_kernel.hpp;
/// inputs may be a list of channel blocks, a concatenation that is never copied; the ReLU and the
/// sigmoid can be fused), other strides as tiled im2col + matrix products (Eigen); both optionally on a
/// hype::thread_pool. The layers keep their workspaces, so repeated calls with the same sizes allocate
/// nothing.

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "hype/core/eigen.hpp"
#include "hype/core/error.hpp"
#include "hype/core/thread_pool.hpp"
#include "hype/nn/conv_kernel.hpp"
#include "hype/nn/dense.hpp"
#include "hype/nn/safetensors.hpp"
#include "hype/nn/tensor.hpp"

namespace hype::nn {

/// The pool the layers split their rows over (hype::thread_pool, also known by this name).
using ::hype::thread_pool;

/// One block of channels of a convolution's input: `channels` planes of H x W floats at `data` (CHW).
/// A list of parts is their concatenation along channels, in order, read in place (no copy of the
/// concatenation is ever made: a U-Net decoder passes [upsampled, skip, E] this way). The data is not
/// owned: it must stay valid for the call the part is passed to.
struct conv_part {
    const float* data = nullptr;
    std::size_t channels = 0;
};

/// An activation applied to a convolution's output as part of it.
enum class conv_activation { none, relu, sigmoid };

// conv2d and conv_transpose2d call the kernel dispatch: they share its ABI namespace (simd_x86.hpp).
inline namespace HYPE_NN_KERNELS_ABI {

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
    /// "<prefix>weight" [out, in, k, k] and "<prefix>bias" [out] (fan-in: in k k).
    template <class Fn>
    void visit_params(Fn&& fn, const std::string& prefix) {
        fn(prefix + "weight", weight, shape{out, in, kernel, kernel}, param_kind::weight, in * kernel * kernel);
        fn(prefix + "bias", bias, shape{out}, param_kind::bias, in * kernel * kernel);
    }
    void load(const safetensors_file& f, const std::string& prefix) { load_params(*this, f, prefix); }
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
    /// "<prefix>weight" [in, out, 2, 2] and "<prefix>bias" [out] (fan-in as PyTorch computes it for the
    /// transposed convolution: dimension 1 of the weight x the kernel area, out 4).
    template <class Fn>
    void visit_params(Fn&& fn, const std::string& prefix) {
        fn(prefix + "weight", weight, shape{in, out, 2, 2}, param_kind::weight, out * 4);
        fn(prefix + "bias", bias, shape{out}, param_kind::bias, out * 4);
    }
    void load(const safetensors_file& f, const std::string& prefix) { load_params(*this, f, prefix); }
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


}  // namespace HYPE_NN_KERNELS_ABI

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
    const std::size_t cc = c ? c->dim(0) : 0;
    y.resize({a.dim(0) + b.dim(0) + cc, a.dim(1), a.dim(2)});
    std::copy(a.values().begin(), a.values().end(), y.data());
    std::copy(b.values().begin(), b.values().end(), y.data() + a.size());
    if (c) std::copy(c->values().begin(), c->values().end(), y.data() + a.size() + b.size());
}

}  // namespace hype::nn
