#pragma once
/// \file
/// Detail of the convolution kernels (conv_kernel.hpp): the x86 SIMD traits, AVX2 + FMA and AVX-512F,
/// compiled for those targets whatever the build's flags (GCC or Clang on x86-64), so that the CPU can
/// be asked at run time which one to use.
///
/// A traits type T gives a kernel written once (detail::conv_block<T, ...>) its vector type and sizes
/// (T::vec, T::ps floats per vector, T::ob output channels and up to T::nv vectors of columns per
/// block) and its operations, on references (no vector is passed by value, so a kernel instantiated in
/// a function compiled without the target sees no ABI change). T::call<Fn> is the kernel's entry point:
/// a function compiled for T's target into which Fn and every operation is inlined (flatten).
///
/// HYPE_NN_NO_DISPATCH (define it before including any hype header) leaves the x86 kernels out: only
/// the portable one remains. Everything whose definition depends on that choice lives in the inline
/// namespace HYPE_NN_KERNELS_ABI, whose name says the choice, so translation units built with and
/// without the macro link together without two definitions of one inline function.

#include <cstddef>

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__) && !defined(HYPE_NN_NO_DISPATCH)
#define HYPE_NN_X86_KERNELS 1
#define HYPE_NN_KERNELS_ABI kernels_x86_dispatch
#else
#define HYPE_NN_KERNELS_ABI kernels_portable_only
#endif

#if defined(HYPE_NN_X86_KERNELS)
#include <immintrin.h>

namespace hype::nn::detail {

// AVX2 + FMA: 4 output channels x up to 3 vectors of 8 columns (12 of the 16 registers accumulate).
struct avx2_traits {
    using vec = __m256;
    static constexpr std::size_t ps = 8, ob = 4, nv = 3;

    __attribute__((target("avx2,fma"))) static void broadcast(vec& r, const float* p) { r = _mm256_broadcast_ss(p); }
    __attribute__((target("avx2,fma"))) static void load(vec& r, const float* p) { r = _mm256_loadu_ps(p); }
    /// acc += w x
    __attribute__((target("avx2,fma"))) static void fmadd(vec& acc, const vec& w, const vec& x) { acc = _mm256_fmadd_ps(w, x, acc); }
    __attribute__((target("avx2,fma"))) static void relu(vec& r) { r = _mm256_max_ps(r, _mm256_setzero_ps()); }
    __attribute__((target("avx2,fma"))) static void store(float* p, const vec& r) { _mm256_storeu_ps(p, r); }
    /// The first n <= ps floats of r.
    __attribute__((target("avx2,fma"))) static void store_n(float* p, const vec& r, std::size_t n) {
        alignas(32) float tmp[ps];
        _mm256_store_ps(tmp, r);
        for (std::size_t i = 0; i < n; ++i) p[i] = tmp[i];
    }
    template <auto Fn, class Arg>
    __attribute__((target("avx2,fma"), flatten)) static void call(Arg a) {
        Fn(a);
    }
};

// AVX-512F: 8 output channels x up to 2 vectors of 16 columns (16 of the 32 registers accumulate).
struct avx512_traits {
    using vec = __m512;
    static constexpr std::size_t ps = 16, ob = 8, nv = 2;

    __attribute__((target("avx512f"))) static void broadcast(vec& r, const float* p) { r = _mm512_set1_ps(*p); }
    __attribute__((target("avx512f"))) static void load(vec& r, const float* p) { r = _mm512_loadu_ps(p); }
    /// acc += w x
    __attribute__((target("avx512f"))) static void fmadd(vec& acc, const vec& w, const vec& x) { acc = _mm512_fmadd_ps(w, x, acc); }
    // maskz_max with a full mask: GCC 12 warns falsely on _mm512_max_ps.
    __attribute__((target("avx512f"))) static void relu(vec& r) {
        r = _mm512_maskz_max_ps(static_cast<__mmask16>(0xffffu), r, _mm512_setzero_ps());
    }
    __attribute__((target("avx512f"))) static void store(float* p, const vec& r) { _mm512_storeu_ps(p, r); }
    /// The first n <= ps floats of r (a masked store).
    __attribute__((target("avx512f"))) static void store_n(float* p, const vec& r, std::size_t n) {
        _mm512_mask_storeu_ps(p, static_cast<__mmask16>(n >= ps ? 0xffffu : (1u << n) - 1u), r);
    }
    template <auto Fn, class Arg>
    __attribute__((target("avx512f"), flatten)) static void call(Arg a) {
        Fn(a);
    }
};

}  // namespace hype::nn::detail
#endif
