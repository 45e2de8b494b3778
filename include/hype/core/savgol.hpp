#pragma once
/// \file
/// The Savitzky-Golay filter as scipy.signal.savgol_filter(mode='interp') computes it: the coefficients
/// of a least-squares polynomial fit, a kernel that applies them to a fixed number of samples without
/// allocating, and the filter of one signal. nuPlan's comfort metrics (eval/closed_loop_metrics.hpp) and
/// PDM-Closed's comfort check (sim/pdm/scorer.hpp) filter with it.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"

namespace hype {

/// Coefficients (in dot order: y = sum_k c[k] x[k]) of the least-squares polynomial of degree `poly`
/// over `window` equally spaced samples at positions 0..window-1, evaluated (its `deriv`-th derivative,
/// sample spacing `delta`) at position `pos` (may be fractional). Throws hype::invalid_argument if
/// window < 1, poly < 0, poly >= window, deriv < 0 or delta <= 0.
[[nodiscard]] inline std::vector<double> savgol_coefficients(int window, int poly, int deriv, double delta, double pos) {
    if (window < 1) throw invalid_argument("savgol: window must be >= 1, got " + std::to_string(window));
    if (poly < 0 || poly >= window)
        throw invalid_argument("savgol: poly must be in [0, window), got " + std::to_string(poly) + " for window " +
                               std::to_string(window));
    if (deriv < 0) throw invalid_argument("savgol: deriv must be >= 0, got " + std::to_string(deriv));
    require_positive(delta, "savgol: delta");
    std::vector<double> c(static_cast<std::size_t>(window), 0.0);
    if (deriv > poly) return c;
    // Normal equations M z = e_deriv with M = A^T A, A[k][j] = (k - pos)^j; c = A z * deriv! / delta^deriv.
    const std::size_t m = static_cast<std::size_t>(poly) + 1;
    std::vector<double> M(m * m, 0.0), z(m, 0.0);
    for (int k = 0; k < window; ++k) {
        const double t = k - pos;
        double pi = 1.0;
        for (std::size_t i = 0; i < m; ++i, pi *= t) {
            double pj = 1.0;
            for (std::size_t j = 0; j < m; ++j, pj *= t) M[i * m + j] += pi * pj;
        }
    }
    z[static_cast<std::size_t>(deriv)] = 1.0;
    // Gaussian elimination with partial pivoting (M is small and symmetric positive definite).
    for (std::size_t col = 0; col < m; ++col) {
        std::size_t piv = col;
        for (std::size_t r = col + 1; r < m; ++r)
            if (std::abs(M[r * m + col]) > std::abs(M[piv * m + col])) piv = r;
        if (piv != col) {
            for (std::size_t j = 0; j < m; ++j) std::swap(M[col * m + j], M[piv * m + j]);
            std::swap(z[col], z[piv]);
        }
        for (std::size_t r = col + 1; r < m; ++r) {
            const double f = M[r * m + col] / M[col * m + col];
            for (std::size_t j = col; j < m; ++j) M[r * m + j] -= f * M[col * m + j];
            z[r] -= f * z[col];
        }
    }
    for (std::size_t i = m; i-- > 0;) {
        double v = z[i];
        for (std::size_t j = i + 1; j < m; ++j) v -= M[i * m + j] * z[j];
        z[i] = v / M[i * m + i];
    }
    double scale = 1.0;
    for (int d = 2; d <= deriv; ++d) scale *= d;
    scale /= std::pow(delta, deriv);
    for (int k = 0; k < window; ++k) {
        const double t = k - pos;
        double p = 1.0, v = 0.0;
        for (std::size_t j = 0; j < m; ++j, p *= t) v += z[j] * p;
        c[static_cast<std::size_t>(k)] = v * scale;
    }
    return c;
}

/// scipy.signal.savgol_filter(mode='interp') for a fixed number of samples, its coefficients computed
/// once: apply() gives what savgol_filter gives (the same sums in the same order), without allocating.
/// The window shrinks to the number of samples (min(window, n), as PDM-Closed's comfort check does).
class savgol_kernel {
public:
    /// Kernel for `n` samples (n >= 1). Throws hype::invalid_argument for n = 0 and as
    /// savgol_coefficients does.
    savgol_kernel(std::size_t n, int window, int poly, int deriv, double delta) : n_(n) {
        if (n == 0) throw invalid_argument("savgol_kernel: no samples");
        const int w = std::max(1, std::min(window, static_cast<int>(std::min<std::size_t>(n, 1u << 20))));
        w_ = static_cast<std::size_t>(w);
        half_ = w_ / 2;
        a_ = (w_ - 1) / 2;
        const double pos = static_cast<double>(a_) + (w_ % 2 == 0 ? 0.5 : 0.0);
        inner_ = savgol_coefficients(w, poly, deriv, delta, pos);
        lo_.reserve(half_ * w_);
        hi_.reserve(half_ * w_);
        for (std::size_t j = 0; j < half_; ++j) {
            const std::vector<double> e = savgol_coefficients(w, poly, deriv, delta, static_cast<double>(j));
            lo_.insert(lo_.end(), e.begin(), e.end());
            const std::vector<double> f = savgol_coefficients(w, poly, deriv, delta, static_cast<double>(w_ - half_ + j));
            hi_.insert(hi_.end(), f.begin(), f.end());
        }
    }
    /// The number of samples.
    [[nodiscard]] std::size_t samples() const noexcept { return n_; }
    /// y = the filtered x (both of samples() entries; not checked).
    void apply(std::span<const double> x, std::span<double> y) const noexcept {
        for (std::size_t i = half_; i + half_ < n_; ++i) {  // the window [i - a, i - a + w - 1] fits
            double v = 0.0;
            for (std::size_t k = 0; k < w_; ++k) v += inner_[k] * x[i - a_ + k];
            y[i] = v;
        }
        // Edges: the fits of the first and the last full window.
        for (std::size_t j = 0; j < half_; ++j) {
            double lo = 0.0, hi = 0.0;
            for (std::size_t k = 0; k < w_; ++k) {
                lo += lo_[j * w_ + k] * x[k];
                hi += hi_[j * w_ + k] * x[n_ - w_ + k];
            }
            y[j] = lo;
            y[n_ - half_ + j] = hi;
        }
    }

private:
    std::size_t n_ = 0, w_ = 1, half_ = 0, a_ = 0;
    std::vector<double> inner_, lo_, hi_;
};

/// scipy.signal.savgol_filter(x, window, poly, deriv, delta, mode='interp'), as scipy 1.10.1 computes it
/// (checked against it). Old scipy (0.14 to 1.x before even windows were allowed) raised for an even
/// window; nuPlan passes window 8 to it, so nuPlan's scipy accepts even windows, with these semantics:
///  - Inside: output i is the degree-`poly` least-squares fit over samples [i - a, i - a + window - 1],
///    a = (window - 1) / 2 (integer division), evaluated at position i for an odd window and at i + 0.5
///    for an even one (scipy's savgol_coeffs puts pos at window/2 - 0.5 and ndimage.convolve1d shifts an
///    even kernel by one): an even window shifts the inside outputs half a sample forward.
///  - Edges (mode='interp'): the first and last window/2 outputs are the fit over the first / last
///    `window` samples, evaluated at the outputs' own (integer) positions.
/// Throws hype::invalid_argument if window > x.size(), a sample is NaN or the savgol_coefficients
/// conditions fail.
[[nodiscard]] inline std::vector<double> savgol_filter(std::span<const double> x, int window, int poly, int deriv = 0,
                                                       double delta = 1.0) {
    const std::size_t n = x.size();
    if (window < 1 || static_cast<std::size_t>(window) > n)
        throw invalid_argument("savgol: window " + std::to_string(window) + " must be in [1, " + std::to_string(n) +
                               "] (the number of samples)");
    for (double v : x)
        if (!std::isfinite(v)) throw invalid_argument("savgol: a sample is NaN or infinite");
    std::vector<double> y(n, 0.0);
    savgol_kernel(n, window, poly, deriv, delta).apply(x, y);
    return y;
}

}  // namespace hype
