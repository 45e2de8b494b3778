#pragma once
/// \file
/// The micro-kernel of the direct (stride-1) convolution of conv.hpp, written once as a template over
/// a SIMD traits type: the portable traits here (Eigen's packets of the build's own flags), the AVX2
/// and AVX-512 ones in simd_x86.hpp; and the run-time dispatch between them (conv_simd).
///
/// One kernel call computes a block of T::ob output channels x nx output columns of one output row:
/// it sums over the input channels and the k x k taps with the accumulators in registers, adds the
/// bias, applies the ReLU if asked, and stores. The kernel tables hold one function per kernel size
/// variant (any k, k = 1, k = 3) and number of column vectors.

#include <algorithm>
#include <cstddef>
#include <utility>

#include "hype/core/eigen.hpp"
#include "hype/core/error.hpp"
#include "hype/nn/simd_x86.hpp"

namespace hype::nn {

/// The instruction set of the direct (stride-1) convolution kernel. `automatic` picks, at run time, the
/// widest one the CPU supports among AVX-512F and AVX2 + FMA (x86-64 with GCC or Clang; the kernels are
/// compiled for those targets whatever the build's flags, as PyTorch's are), else `portable`: Eigen's
/// SIMD packets of the build's own flags (SSE2 on a default x86-64 build). Every choice gives the same
/// result up to float rounding (summation order within a block is the same; FMA versus mul + add).
enum class conv_simd { automatic, portable, avx2, avx512 };

namespace detail {

// Arguments of one kernel call: ob output channels x nx output columns of one output row. `in` points
// at the first needed cell of input channel 0 in a zero-padded band (channels `cs` floats apart, rows
// `rs`), `w` at the packed weights [C][k][k][ob] of the channel block, `b` at its ob biases. The kernel
// writes `no` channels (planes `ps` floats apart) and `nx` columns at `y`, reading up to a whole number
// of vectors past nx (the band is padded for that).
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

// The kernel: K taps per side (0: a.k at run time), NV vectors of T::ps columns.
template <class T, std::size_t K, std::size_t NV>
void conv_block(const conv_block_args& a) {
    using vec = typename T::vec;
    constexpr std::size_t OB = T::ob, PS = T::ps;
    const std::size_t k = K ? K : a.k, C = a.C, cs = a.cs, rs = a.rs;
    const float* w = a.w;
    vec acc[OB][NV];
#pragma GCC unroll 8
    for (std::size_t o = 0; o < OB; ++o)
#pragma GCC unroll 4
        for (std::size_t v = 0; v < NV; ++v) T::broadcast(acc[o][v], a.b + o);
    const float* in = a.in;
    for (std::size_t c = 0; c < C; ++c, in += cs) {
        const float* row = in;
        for (std::size_t ky = 0; ky < k; ++ky, row += rs)
            for (std::size_t kx = 0; kx < k; ++kx, w += OB) {
                vec xv[NV];
#pragma GCC unroll 4
                for (std::size_t v = 0; v < NV; ++v) T::load(xv[v], row + kx + v * PS);
#pragma GCC unroll 8
                for (std::size_t o = 0; o < OB; ++o) {
                    vec wv;
                    T::broadcast(wv, w + o);
#pragma GCC unroll 4
                    for (std::size_t v = 0; v < NV; ++v) T::fmadd(acc[o][v], wv, xv[v]);
                }
            }
    }
    if (a.relu) {
#pragma GCC unroll 8
        for (std::size_t o = 0; o < OB; ++o)
#pragma GCC unroll 4
            for (std::size_t v = 0; v < NV; ++v) T::relu(acc[o][v]);
    }
    // Constant indices into acc (OB is a constant, the break is the tail) keep it in registers: an
    // index bounded by a run-time count makes some compilers (Clang) spill the accumulators to memory.
#pragma GCC unroll 8
    for (std::size_t o = 0; o < OB; ++o) {
        if (o >= a.no) break;
        float* y = a.y + o * a.ps;
        if (a.nx == NV * PS) {
#pragma GCC unroll 4
            for (std::size_t v = 0; v < NV; ++v) T::store(y + v * PS, acc[o][v]);
        } else {
#pragma GCC unroll 4
            for (std::size_t v = 0; v < NV; ++v) {
                const std::size_t done = v * PS;
                if (done >= a.nx) break;
                T::store_n(y + done, acc[o][v], std::min(PS, a.nx - done));
            }
        }
    }
}

// The portable traits: Eigen's widest float packet of the build (SSE: 4 floats, AVX: 8, AVX-512: 16).
struct portable_traits {
    using vec = Eigen::internal::packet_traits<float>::type;
    static constexpr std::size_t ps = sizeof(vec) / sizeof(float), nv = 2;
    static constexpr std::size_t ob = (EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS) >= 32 ? 8 : 4;

    static void broadcast(vec& r, const float* p) { r = Eigen::internal::pset1<vec>(*p); }
    static void load(vec& r, const float* p) { r = Eigen::internal::ploadu<vec>(p); }
    static void fmadd(vec& acc, const vec& w, const vec& x) { acc = Eigen::internal::pmadd(w, x, acc); }
    static void relu(vec& r) { r = Eigen::internal::pmax(r, Eigen::internal::pset1<vec>(0.0f)); }
    static void store(float* p, const vec& r) { Eigen::internal::pstoreu(p, r); }
    static void store_n(float* p, const vec& r, std::size_t n) {
        float tmp[ps];
        Eigen::internal::pstoreu(tmp, r);
        std::copy(tmp, tmp + n, p);
    }
    template <auto Fn, class Arg>
    static void call(Arg a) {
        Fn(a);
    }
};

template <class T, std::size_t K, std::size_t... V>
void fill_kernels(conv_block_fn* row, std::index_sequence<V...>) {
    ((row[V] = &T::template call<&conv_block<T, K, V + 1>, const conv_block_args&>), ...);
}

// The kernel family of traits T.
template <class T>
const conv_kernels& kernel_table() {
    static const conv_kernels table = [] {
        conv_kernels t;
        t.ob = T::ob;
        t.ps = T::ps;
        t.nv = T::nv;
        fill_kernels<T, 0>(t.fn[0], std::make_index_sequence<T::nv>{});
        fill_kernels<T, 1>(t.fn[1], std::make_index_sequence<T::nv>{});
        fill_kernels<T, 3>(t.fn[2], std::make_index_sequence<T::nv>{});
        return t;
    }();
    return table;
}

}  // namespace detail

// ---- run-time dispatch (its definition depends on HYPE_NN_NO_DISPATCH: see simd_x86.hpp) -----------

inline namespace HYPE_NN_KERNELS_ABI {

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

}  // namespace HYPE_NN_KERNELS_ABI

namespace detail {
inline namespace HYPE_NN_KERNELS_ABI {

// The kernels of `s` (automatic: the widest the CPU supports); throws if `s` is not supported.
inline const conv_kernels& select_kernels(conv_simd s) {
    if (!conv_simd_supported(s)) throw invalid_argument("conv2d: the requested SIMD kernel is not supported by this build or CPU");
#if defined(HYPE_NN_X86_KERNELS)
    if (s == conv_simd::avx512) return kernel_table<avx512_traits>();
    if (s == conv_simd::avx2) return kernel_table<avx2_traits>();
    if (s == conv_simd::automatic) {
        static const conv_kernels* best = conv_simd_supported(conv_simd::avx512) ? &kernel_table<avx512_traits>()
                                          : conv_simd_supported(conv_simd::avx2) ? &kernel_table<avx2_traits>()
                                                                                 : &kernel_table<portable_traits>();
        return *best;
    }
#endif
    return kernel_table<portable_traits>();
}

}  // namespace HYPE_NN_KERNELS_ABI
}  // namespace detail

}  // namespace hype::nn
