#pragma once
/// \file
/// The ego-conditioned occupancy U-Net of HYPE ("Ego-Conditioned Occupancy Prediction"), inference only,
/// on hype::nn layers, with the parameter names of the PyTorch reference tools/nn/unet.py (EgoUNet), so
/// that its state_dict() saved as safetensors loads as it is.
///
/// Tensors (one sample; CHW floats, the layout of hype::raster_tensor; H x W is the grid):
///   X  [in_channels, H, W]    pose history and static world, X = [P | S] (26 channels by default)
///   E  [ego_channels, H, W]   the ego proposal, one binary grid per future step (30 by default)
///   Y  [out_channels, H, W]   occupancy probabilities in [0, 1] of future steps 1 .. out_channels
///
/// Architecture (depth D = widths.size(); level l runs at (H / f) / 2^l x (W / f) / 2^l, f = downsample):
///   X' = max_pool(X, f)
///   encoder  F_0 = down[0](X'),  F_l = down[l](max_pool(F_{l-1}, 2)),  l = 1 .. D-1
///   decoder  G_{D-1} = F_{D-1};  G_l = dec[l](cat[up[l](G_{l+1}), F_l, E_l]),  l = D-2 .. 0,
///            E_l = max_pool(E, f 2^l) (left out of the concatenation when not conditioned)
///   Y' = sigmoid(head(G_0))   [out_channels, H / f, W / f]
///   Y  = nearest upsampling of Y' by f: each coarse cell's probability fills its f x f grid cells
/// down[l], dec[l]: Conv2d 3x3 (padding 1) + ReLU, twice; up[l]: ConvTranspose2d(w_{l+1}, w_l, 2, stride 2);
/// head: Conv2d(w_0, out_channels, 1). H and W must be multiples of f 2^(D-1) (see size_multiple()).
///
/// Parameters (safetensors names = state_dict keys, with l the level; w_l = widths[l]):
///   down.<l>.0.weight [w_l, c_l, 3, 3], down.<l>.0.bias [w_l]     c_0 = in_channels, c_l = w_{l-1}
///   down.<l>.2.weight [w_l, w_l, 3, 3], down.<l>.2.bias [w_l]
///   up.<l>.weight [w_{l+1}, w_l, 2, 2], up.<l>.bias [w_l]          l = 0 .. D-2
///   dec.<l>.0.weight [w_l, 2 w_l + e, 3, 3], dec.<l>.0.bias [w_l]  e = ego_channels (0 unconditioned);
///   dec.<l>.2.weight [w_l, w_l, 3, 3], dec.<l>.2.bias [w_l]        input order: up, skip, E
///   head.weight [out_channels, w_0, 1, 1], head.bias [out_channels]
///
/// Prior (unet_config::prior, an extension of hype, not the paper's network): the network corrects a
/// prior occupancy P [out_channels, H, W] (hype's constant-velocity occupancy, hype::unet_prior_config);
/// its head predicts the log odds ratio of the occupancy to the prior's, with no more parameters:
///   Y' = sigmoid(head(G_0) + logit(clamp(max_pool(P, f), prior_eps, 1 - prior_eps)))
///   Y  = sigmoid(up(head(G_0)) + logit(clamp(P, prior_eps, 1 - prior_eps)))   (up: nearest by f)
/// so that the prior keeps its detail at the grid's resolution; max-pooling Y by f gives Y' exactly (the
/// sigmoid and the logit are increasing). decode(E, P) gives Y'; head_logits(E) gives head(G_0), and
/// prior_probability() the combination of one cell (what hype::unet_occupancy writes on the grid).
/// A network trained to raise its prior only (unet_config::raise_only, metadata prior_correction =
/// raise_only; tools/train/train_unet.py --raise-only) floors head(G_0) at 0 in both formulas.
///
/// Split for the planner: encode(X) runs the encoder once per planning cycle and keeps F_0 .. F_{D-1};
/// decode(E) runs the decoder and the head for one proposal (any number of times per encode).
/// hype::unet_occupancy (hype/models/unet_occupancy.hpp) wraps it as a hype::SplitOccupancyModel. Nothing allocates after the first
/// encode / decode of a given grid size: every intermediate tensor is a kept workspace.

#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/rng.hpp"
#include "hype/core/thread_pool.hpp"
#include "hype/nn/conv.hpp"
#include "hype/nn/conv_kernel.hpp"
#include "hype/nn/dense.hpp"
#include "hype/nn/safetensors.hpp"
#include "hype/nn/tensor.hpp"
#include "hype/nn/unet_config.hpp"

namespace hype::nn {

/// A raster of CHW floats, such as hype::raster_tensor: channels(), rows() and cols() (ints) and data(),
/// a contiguous range of channels() x rows() x cols() floats.
template <class R>
concept chw_raster = requires(const R& r) {
    { r.channels() } -> std::convertible_to<int>;
    { r.rows() } -> std::convertible_to<int>;
    { r.cols() } -> std::convertible_to<int>;
    { r.data().data() } -> std::convertible_to<const float*>;
};

/// A chw_raster that also tells which cells may be nonzero: written_columns(k, r) gives the columns
/// [first, last) of row r of channel k outside which the row is 0 (hype::raster_tensor). ego_unet then
/// pools only those cells, which for the planner's mostly empty rasters is most of the pooling's cost.
template <class R>
concept tracked_chw_raster = chw_raster<R> && requires(const R& r, int k) {
    { r.written_columns(k, k) } -> std::convertible_to<std::pair<int, int>>;
};

// ego_unet and what is built on it hold convolutions: the kernel dispatch's ABI namespace (simd_x86.hpp).
inline namespace HYPE_NN_KERNELS_ABI {

/// The ego-conditioned U-Net (see the file comment for the architecture and the parameter names).
///
/// Threading: set_thread_pool() lets every convolution and pooling split its rows between the pool's
/// threads. The network is not safe for concurrent calls (its workspaces are shared); use one per thread.
class ego_unet {
public:
    /// A network of configuration `cfg` (validated; throws hype::invalid_argument) with unloaded weights.
    explicit ego_unet(unet_config cfg) : cfg_(std::move(cfg)) {
        cfg_.validate();
        const std::size_t D = cfg_.depth(), e = cfg_.conditioned ? cfg_.ego_channels : 0;
        levels_.resize(D);
        for (std::size_t l = 0; l < D; ++l) {
            level& L = levels_[l];
            const std::size_t w = cfg_.widths[l];
            L.down0 = conv2d(l == 0 ? cfg_.in_channels : cfg_.widths[l - 1], w);
            L.down1 = conv2d(w, w);
            if (l + 1 < D) {
                L.up = conv_transpose2d(cfg_.widths[l + 1], w);
                L.dec0 = conv2d(2 * w + e, w);
                L.dec1 = conv2d(w, w);
            }
        }
        head_ = conv2d(cfg_.widths[0], cfg_.out_channels, 1, 1, 0);
    }

    /// A prior network clamps the prior's probabilities to [prior_eps, 1 - prior_eps] before the logit.
    static constexpr float prior_eps = 1e-3f;
    /// One cell of a prior network's output, sigmoid(head + logit(clamp(prior))), computed as
    /// q / (1 + q) with q = exp(head) p / (1 - p), from `odds` = exp(head) (see head_odds()).
    [[nodiscard]] static float prior_probability(float odds, float prior) noexcept {
        const float p = std::clamp(prior, prior_eps, 1.0f - prior_eps);
        const float q = odds * (p / (1.0f - p));
        return q / (1.0f + q);
    }
    /// exp(head) for prior_probability(), the head's logit clamped to [-max_head_logit, max_head_logit]
    /// (beyond it the probability is 0 or 1 in float, and the odds stay finite).
    static constexpr float max_head_logit = 40.0f;
    [[nodiscard]] static float head_odds(float head) noexcept {
        return std::exp(std::clamp(head, -max_head_logit, max_head_logit));
    }

    [[nodiscard]] const unet_config& config() const noexcept { return cfg_; }
    [[nodiscard]] bool loaded() const noexcept { return loaded_; }

    /// Every parameter, in the order of the state_dict: fn(name, tensor, shape, param_kind, fan_in) with
    /// the names of the file comment under `prefix` (used by load, unet_parameter_shapes and
    /// parameter_count).
    template <class Fn>
    void visit_params(Fn&& fn, const std::string& prefix = "") {
        const std::size_t D = levels_.size();
        for (std::size_t l = 0; l < D; ++l) {
            levels_[l].down0.visit_params(fn, prefix + "down." + std::to_string(l) + ".0.");
            levels_[l].down1.visit_params(fn, prefix + "down." + std::to_string(l) + ".2.");
        }
        for (std::size_t l = 0; l + 1 < D; ++l) levels_[l].up.visit_params(fn, prefix + "up." + std::to_string(l) + ".");
        for (std::size_t l = 0; l + 1 < D; ++l) {
            levels_[l].dec0.visit_params(fn, prefix + "dec." + std::to_string(l) + ".0.");
            levels_[l].dec1.visit_params(fn, prefix + "dec." + std::to_string(l) + ".2.");
        }
        head_.visit_params(fn, prefix + "head.");
    }

    /// Loads every parameter "<prefix><name>" (names in the file comment) from `f`, checking presence,
    /// shape and dtype (a float type), and that every tensor of the file whose name starts with `prefix`
    /// belongs to the architecture. Throws hype::parse_error naming the tensor otherwise (the network
    /// then stays unloaded).
    void load(const safetensors_file& f, const std::string& prefix = "") {
        loaded_ = false;
        std::set<std::string> names;
        visit_params(
            [&](const std::string& name, tensor& t, const shape& s, param_kind, std::size_t) {
                f.load_into(name, t, s);
                names.insert(name);
            },
            prefix);
        for (const auto& [name, entry] : f.entries())
            if (name.compare(0, prefix.size(), prefix) == 0 && !names.count(name))
                throw parse_error(f.name() + ": unexpected tensor '" + name + "' (not part of the U-Net " +
                                  describe() + ")");
        split_ego_weights();
        loaded_ = true;
    }

    /// Kernel of every convolution (see hype::nn::conv_simd; automatic by default).
    void set_simd(conv_simd s) {
        if (!conv_simd_supported(s)) throw invalid_argument("ego_unet: the SIMD kernel is not supported by this build or CPU");
        for (level& L : levels_) {
            L.down0.simd = L.down1.simd = L.dec0.simd = L.dec1.simd = L.dec0_main.simd = s;
            L.up.simd = s;
        }
        head_.simd = s;
    }
    /// Whether a conditioned decoder adds E's part of its first convolutions from E's nonzero cells when
    /// they are few (at most an eighth of the cells, as for a planner's proposal: a box per step), on by
    /// default; off: always the dense convolution over the concatenation. The same function either way
    /// (to float rounding); the switch is for tests and benchmarks.
    void set_sparse_ego(bool on) noexcept { sparse_ego_ = on; }
    /// Threads for the convolutions and poolings (null: the calling thread only). Not owned: the pool
    /// must outlive the network's calls made while it is set (set null before destroying it).
    void set_thread_pool(thread_pool* pool) noexcept { pool_ = pool; }
    [[nodiscard]] thread_pool* pool() const noexcept { return pool_; }

    /// Runs the encoder on X [in_channels, H, W] (CHW floats at the grid's resolution). Throws
    /// hype::invalid_argument if the weights are not loaded or H, W are not positive multiples of
    /// config().size_multiple().
    void encode(const float* x, std::size_t H, std::size_t W) {
        if (!loaded_) throw invalid_argument("ego_unet: encode before load");
        if (!x) throw invalid_argument("ego_unet: X is null");
        check_size(H, W);
        encoded_ = false;
        const std::size_t f = cfg_.downsample;
        const float* in = x;
        if (f > 1) {
            xin_.resize({cfg_.in_channels, H / f, W / f});
            max_pool2d(x, cfg_.in_channels, H, W, f, xin_.data(), pool_);
            in = xin_.data();
        }
        encode_levels(in, H, W);
    }
    /// encode() of a raster (such as hype::raster_tensor) of config().in_channels channels; a
    /// tracked_chw_raster is pooled over its written cells only (the same values).
    template <chw_raster Raster>
    void encode(const Raster& x) {
        if (x.channels() != static_cast<int>(cfg_.in_channels))
            throw invalid_argument("ego_unet: X has " + std::to_string(x.channels()) + " channels, the network expects " +
                                   std::to_string(cfg_.in_channels));
        const auto H = static_cast<std::size_t>(x.rows()), W = static_cast<std::size_t>(x.cols());
        if constexpr (tracked_chw_raster<Raster>) {
            if (cfg_.downsample > 1 && loaded_) {
                check_size(H, W);
                encoded_ = false;
                xin_.resize({cfg_.in_channels, H / cfg_.downsample, W / cfg_.downsample});
                pool_written(x, xin_.data());
                encode_levels(xin_.data(), H, W);
                return;
            }
        }
        encode(x.data().data(), H, W);
    }

private:
    // The encoder on the input at the network's resolution (pooled by f already).
    void encode_levels(const float* in, std::size_t H, std::size_t W) {
        const std::size_t f = cfg_.downsample;
        H_ = H;
        W_ = W;
        std::size_t h = H / f, w = W / f;
        for (std::size_t l = 0; l < levels_.size(); ++l) {
            level& L = levels_[l];
            if (l > 0) {
                const tensor& prev = levels_[l - 1].feat;
                max_pool2d(prev, 2, L.pooled, pool_);
                in = L.pooled.data();
                h /= 2;
                w /= 2;
            }
            const conv_part p0{in, L.down0.in};
            L.down0.forward(std::span<const conv_part>(&p0, 1), h, w, L.mid, pool_, conv_activation::relu);
            const conv_part p1{L.mid.data(), L.down1.in};
            L.down1.forward(std::span<const conv_part>(&p1, 1), h, w, L.feat, pool_, conv_activation::relu);
        }
        encoded_ = true;
    }
    // Max pool by f of a tracked raster (C = its channels, the grid of the last check) into dst, reading
    // only the blocks its written cells touch: the other blocks are 0, as every cell of them is.
    template <tracked_chw_raster Raster>
    void pool_written(const Raster& src, float* dst) const {
        const std::size_t f = cfg_.downsample, C = static_cast<std::size_t>(src.channels());
        const std::size_t H = static_cast<std::size_t>(src.rows()), W = static_cast<std::size_t>(src.cols()), h = H / f, w = W / f;
        const float* x = src.data().data();
        for (std::size_t k = 0; k < C; ++k)
            for (std::size_t R = 0; R < h; ++R) {
                float* out = dst + (k * h + R) * w;
                int lo = static_cast<int>(W), hi = 0;
                for (std::size_t r = R * f; r < R * f + f; ++r) {
                    const auto [a, b] = src.written_columns(static_cast<int>(k), static_cast<int>(r));
                    if (b > a) {
                        lo = std::min(lo, a);
                        hi = std::max(hi, b);
                    }
                }
                if (hi <= lo) {
                    std::fill(out, out + w, 0.0f);
                    continue;
                }
                const std::size_t c0 = static_cast<std::size_t>(std::max(lo, 0)) / f;
                const std::size_t c1 = std::min(w, (static_cast<std::size_t>(hi) + f - 1) / f);
                std::fill(out, out + c0, 0.0f);
                std::fill(out + c1, out + w, 0.0f);
                for (std::size_t c = c0; c < c1; ++c) {
                    float m = x[(k * H + R * f) * W + c * f];
                    for (std::size_t r = R * f; r < R * f + f; ++r)
                        for (std::size_t q = c * f; q < c * f + f; ++q) m = std::max(m, x[(k * H + r) * W + q]);
                    out[c] = m;
                }
            }
    }

public:

    /// Runs the decoder and the head for the ego proposal E [ego_channels, H, W] (at the grid's
    /// resolution, the H x W of the last encode; ignored, and may be null, when not conditioned).
    /// Returns the probabilities at the network's resolution, [out_channels, H / f, W / f], valid until
    /// the next call. Throws hype::invalid_argument before encode() or for a null E when conditioned.
    const tensor& decode(const float* e) {
        if (cfg_.prior) throw invalid_argument("ego_unet: a prior network needs the prior P (decode(e, prior))");
        run_decoder(e, conv_activation::sigmoid);
        return prob_;
    }
    /// A prior network's decode: P [out_channels, H, W] at the grid's resolution (probabilities) is
    /// max-pooled by f and combined with the head's logits; returns Y' [out_channels, H / f, W / f].
    const tensor& decode(const float* e, const float* prior) {
        if (!cfg_.prior) throw invalid_argument("ego_unet: decode with a prior on a network without one");
        if (!prior) throw invalid_argument("ego_unet: the prior P is null");
        run_decoder(e, conv_activation::none);
        const std::size_t f = cfg_.downsample, n = (H_ / f) * (W_ / f);
        const float* pp = prior;
        if (f > 1) {
            prior_pool_.resize({cfg_.out_channels, H_ / f, W_ / f});
            max_pool2d(prior, cfg_.out_channels, H_, W_, f, prior_pool_.data(), pool_);
            pp = prior_pool_.data();
        }
        float* y = prob_.data();
        const float floor = cfg_.raise_only ? 0.0f : -max_head_logit;
        for (std::size_t i = 0; i < cfg_.out_channels * n; ++i)
            y[i] = prior_probability(head_odds(std::max(y[i], floor)), pp[i]);
        return prob_;
    }
    /// The decoder and the head without the output's sigmoid or prior: head(G_0) [out_channels, H / f,
    /// W / f], valid until the next call (for a prior network, the logits prior_probability() combines).
    const tensor& head_logits(const float* e) {
        run_decoder(e, conv_activation::none);
        return prob_;
    }

private:
    template <chw_raster Raster>
    void check_ego(const Raster& e) const {
        if (e.channels() != static_cast<int>(cfg_.ego_channels) || static_cast<std::size_t>(e.rows()) != H_ ||
            static_cast<std::size_t>(e.cols()) != W_)
            throw invalid_argument("ego_unet: E is " + std::to_string(e.channels()) + " x " + std::to_string(e.rows()) + " x " +
                                   std::to_string(e.cols()) + ", the network expects " + std::to_string(cfg_.ego_channels) +
                                   " x " + std::to_string(H_) + " x " + std::to_string(W_));
    }
    // E_0 = E pooled by f over its written cells, for the next run_decoder (true when done: conditioned,
    // encoded and f > 1).
    template <tracked_chw_raster Raster>
    bool prepool_ego(const Raster& e) {
        if (!cfg_.conditioned || !encoded_ || cfg_.downsample == 1) return false;
        levels_[0].epool.resize({cfg_.ego_channels, H_ / cfg_.downsample, W_ / cfg_.downsample});
        pool_written(e, levels_[0].epool.data());
        ego_prepooled_ = true;
        return true;
    }

    void run_decoder(const float* e, conv_activation head_act) {
        const bool prepooled = ego_prepooled_;
        ego_prepooled_ = false;
        if (!encoded_) throw invalid_argument("ego_unet: decode before encode");
        if (cfg_.conditioned && !e) throw invalid_argument("ego_unet: the conditioned network needs the ego proposal E");
        const std::size_t D = levels_.size(), f = cfg_.downsample, ec = cfg_.ego_channels;
        // E_l for every level that reads it (E_0 is E itself when f = 1).
        const float* e_level = e;
        if (cfg_.conditioned) {
            if (prepooled) {
                e_level = levels_[0].epool.data();
            } else if (f > 1) {
                levels_[0].epool.resize({ec, H_ / f, W_ / f});
                max_pool2d(e, ec, H_, W_, f, levels_[0].epool.data(), pool_);
                e_level = levels_[0].epool.data();
            }
            for (std::size_t l = 1; l + 1 < D; ++l) {
                const tensor* prev = &levels_[l - 1].epool;
                if (l == 1 && f == 1) {
                    levels_[1].epool.resize({ec, H_ / 2, W_ / 2});
                    max_pool2d(e, ec, H_, W_, 2, levels_[1].epool.data(), pool_);
                } else {
                    max_pool2d(*prev, 2, levels_[l].epool, pool_);
                }
            }
        }
        const tensor* g = &levels_[D - 1].feat;
        for (std::size_t l = D - 1; l-- > 0;) {
            level& L = levels_[l];
            const std::size_t h = (H_ / f) >> l, w = (W_ / f) >> l;
            L.up.forward(*g, L.upsampled, pool_);
            std::array<conv_part, 3> parts{conv_part{L.upsampled.data(), L.up.out}, conv_part{L.feat.data(), L.feat.dim(0)},
                                           conv_part{nullptr, 0}};
            std::size_t n = 2;
            const float* el = l == 0 ? e_level : L.epool.data();
            if (cfg_.conditioned && sparse_ego_ && sparse_cells(L, el, ec * h * w)) {
                // E_l is a few boxes: the up and skip channels densely, E's few cells added, then the ReLU.
                L.dec0_main.forward(std::span<const conv_part>(parts.data(), n), h, w, L.mid, pool_, conv_activation::none);
                add_sparse_ego(L, el, h, w);
                relu(L.mid);
            } else {
                if (cfg_.conditioned) parts[n++] = conv_part{el, ec};
                L.dec0.forward(std::span<const conv_part>(parts.data(), n), h, w, L.mid, pool_, conv_activation::relu);
            }
            const conv_part p1{L.mid.data(), L.dec1.in};
            L.dec1.forward(std::span<const conv_part>(&p1, 1), h, w, L.dec, pool_, conv_activation::relu);
            g = &L.dec;
        }
        const conv_part ph{g->data(), head_.in};
        head_.forward(std::span<const conv_part>(&ph, 1), g->dim(1), g->dim(2), prob_, pool_, head_act);
    }

public:
    /// decode() of a raster (such as hype::raster_tensor) of config().ego_channels channels on the
    /// encoded grid size.
    template <chw_raster Raster>
    const tensor& decode(const Raster& e) {
        check_ego(e);
        if constexpr (tracked_chw_raster<Raster>) {
            if (!cfg_.prior && prepool_ego(e)) {  // a prior network's decode(e) is an error, raised below
                run_decoder(e.data().data(), conv_activation::sigmoid);
                return prob_;
            }
        }
        return decode(e.data().data());
    }
    /// head_logits() and the prior decode of a raster E: a tracked_chw_raster is pooled over its written
    /// cells only (the same values). `e` is ignored when not conditioned.
    template <chw_raster Raster>
    const tensor& head_logits(const Raster& e) {
        check_ego(e);
        if constexpr (tracked_chw_raster<Raster>) prepool_ego(e);
        run_decoder(e.data().data(), conv_activation::none);
        return prob_;
    }

    /// decode() upsampled to the grid: y [out_channels, H, W] (nearest: each coarse cell fills f x f
    /// cells). Not for a prior network (whose grid-resolution output hype::unet_occupancy writes).
    void decode(const float* e, tensor& y) {
        const tensor& p = decode(e);
        const std::size_t f = cfg_.downsample, h = H_ / f, w = W_ / f;
        y.resize({cfg_.out_channels, H_, W_});
        for (std::size_t c = 0; c < cfg_.out_channels; ++c)
            for (std::size_t r = 0; r < H_; ++r) upsample_row(p.data() + (c * h + r / f) * w, w, f, y.data() + (c * H_ + r) * W_);
    }

    /// encode(x) then decode(e, y): one full forward, y [out_channels, H, W].
    void forward(const float* x, const float* e, std::size_t H, std::size_t W, tensor& y) {
        encode(x, H, W);
        decode(e, y);
    }

    /// H and W of the last encode (0 before).
    [[nodiscard]] std::size_t rows() const noexcept { return encoded_ ? H_ : 0; }
    [[nodiscard]] std::size_t cols() const noexcept { return encoded_ ? W_ : 0; }
    /// Encoder features F_l [widths[l], (H / f) / 2^l, (W / f) / 2^l] of the last encode.
    [[nodiscard]] const tensor& features(std::size_t l) const { return levels_.at(l).feat; }

    /// Writes one row of a coarse map upsampled by f (nearest): dst[c] = src[c / f], c < w f.
    static void upsample_row(const float* src, std::size_t w, std::size_t f, float* dst) noexcept {
        if (f == 1) {
            std::copy(src, src + w, dst);
            return;
        }
        for (std::size_t j = 0; j < w; ++j, dst += f) std::fill(dst, dst + f, src[j]);
    }

    /// The number of parameters (weights and biases).
    [[nodiscard]] std::size_t parameter_count() const {
        std::size_t n = 0;
        // The visitor only reads the shapes.
        const_cast<ego_unet&>(*this).visit_params(
            [&n](const std::string&, tensor&, const shape& s, param_kind, std::size_t) { n += s.numel(); });
        return n;
    }

private:
    struct level {
        conv2d down0, down1, dec0, dec1;
        conv2d dec0_main;  // dec0 on the up and skip channels only (conditioned): E's part is added sparsely
        tensor e_weight;   // dec0's weights on E's channels, [w_l, ego_channels, 3, 3]
        std::vector<std::uint32_t> e_nonzero;  // E_l's nonzero cells (channel-major flat index), capped
        conv_transpose2d up;
        tensor pooled;     // encoder input of the level (l >= 1)
        tensor mid;        // after the first convolution of a double convolution
        tensor feat;       // F_l
        tensor epool;      // E_l (when pooled)
        tensor upsampled;  // up[l](G_{l+1})
        tensor dec;        // G_l
    };

    // After load: each conditioned decoder level's first convolution split into its up and skip part
    // (dec0_main) and its weights on E (e_weight), for the sparse path of run_decoder.
    void split_ego_weights() {
        if (!cfg_.conditioned) return;
        const std::size_t ec = cfg_.ego_channels;
        for (std::size_t l = 0; l + 1 < levels_.size(); ++l) {
            level& L = levels_[l];
            const std::size_t w = cfg_.widths[l], main = 2 * w, in = main + ec;
            L.dec0_main = conv2d(main, w);
            L.dec0_main.simd = L.dec0.simd;
            L.dec0_main.weight.resize({w, main, 3, 3});
            L.dec0_main.bias = L.dec0.bias;
            L.e_weight.resize({w, ec, 3, 3});
            for (std::size_t o = 0; o < w; ++o) {
                const float* src = L.dec0.weight.data() + o * in * 9;
                std::copy(src, src + main * 9, L.dec0_main.weight.data() + o * main * 9);
                std::copy(src + main * 9, src + in * 9, L.e_weight.data() + o * ec * 9);
            }
        }
    }
    // Collects the nonzero cells of E_l (n values) into L.e_nonzero while they are at most an eighth of
    // the cells (a planner's proposal: a box per step); false (dense path) past that.
    static bool sparse_cells(level& L, const float* e, std::size_t n) {
        const std::size_t cap = n / 8;
        if (L.e_nonzero.capacity() < cap) L.e_nonzero.reserve(cap);
        L.e_nonzero.clear();
        for (std::size_t i = 0; i < n; ++i)
            if (e[i] != 0.0f) {
                if (L.e_nonzero.size() == cap) return false;
                L.e_nonzero.push_back(static_cast<std::uint32_t>(i));
            }
        return true;
    }
    // Adds the 3 x 3 convolution (padding 1) of E_l's nonzero cells with e_weight to L.mid [w_l, h, w].
    void add_sparse_ego(level& L, const float* e, std::size_t h, std::size_t w) const {
        const std::size_t out = L.mid.dim(0), ec = cfg_.ego_channels, plane = h * w;
        float* y = L.mid.data();
        for (const std::uint32_t i : L.e_nonzero) {
            const std::size_t c = i / plane, yy = (i % plane) / w, xx = i % w;
            const float v = e[i];
            for (std::size_t ky = 0; ky < 3; ++ky) {
                if (yy + 1 < ky || yy + 1 - ky >= h) continue;
                const std::size_t oy = yy + 1 - ky;
                for (std::size_t kx = 0; kx < 3; ++kx) {
                    if (xx + 1 < kx || xx + 1 - kx >= w) continue;
                    const std::size_t ox = xx + 1 - kx, at = oy * w + ox;
                    const float* wt = L.e_weight.data() + (c * 9 + ky * 3 + kx);
                    for (std::size_t o = 0; o < out; ++o) y[o * plane + at] += v * wt[o * ec * 9];
                }
            }
        }
    }

    [[nodiscard]] std::string describe() const {
        // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on some chained string concatenations.
        std::string s = "in ";
        s.append(std::to_string(cfg_.in_channels)).append(", widths");
        for (std::size_t w : cfg_.widths) s.append(" ").append(std::to_string(w));
        s.append(", out ").append(std::to_string(cfg_.out_channels));
        if (cfg_.conditioned)
            s.append(", conditioned on ").append(std::to_string(cfg_.ego_channels));
        else
            s.append(", unconditioned");
        if (cfg_.prior) s.append(cfg_.raise_only ? ", with a prior it only raises" : ", with a prior");
        return s;
    }
    void check_size(std::size_t H, std::size_t W) const {
        const std::size_t m = cfg_.size_multiple();
        if (H == 0 || W == 0 || H % m != 0 || W % m != 0)
            throw invalid_argument("ego_unet: the grid is " + std::to_string(H) + " x " + std::to_string(W) +
                                   "; rows and columns must be positive multiples of " + std::to_string(m) +
                                   " (downsample x 2^(depth - 1))");
    }

    unet_config cfg_;
    std::vector<level> levels_;
    conv2d head_;
    thread_pool* pool_ = nullptr;
    tensor xin_, prob_, prior_pool_;
    std::size_t H_ = 0, W_ = 0;
    bool loaded_ = false, encoded_ = false, sparse_ego_ = true, ego_prepooled_ = false;
};

/// Every parameter of a U-Net of configuration `cfg`: its name (the state_dict key) and shape, in the
/// order of the state_dict (levels of the encoder, transposed convolutions, decoder levels, head).
[[nodiscard]] inline std::vector<std::pair<std::string, shape>> unet_parameter_shapes(const unet_config& cfg) {
    std::vector<std::pair<std::string, shape>> out;
    ego_unet(cfg).visit_params(
        [&out](const std::string& name, tensor&, const shape& s, param_kind, std::size_t) { out.emplace_back(name, s); });
    return out;
}

/// Untrained parameters of a U-Net of configuration `cfg`, deterministic in `seed` (for examples, tests
/// and benchmarks): convolution weights He-normal (sd sqrt(2 / fan_in), fan_in = dim 1 x kernel area, as
/// PyTorch computes it, also for the transposed ones), biases uniform in [-0.1, 0.1].
[[nodiscard]] inline std::map<std::string, tensor> random_unet_parameters(const unet_config& cfg, std::uint64_t seed) {
    rng g(seed);
    std::map<std::string, tensor> out;
    ego_unet(cfg).visit_params([&](const std::string& name, tensor&, const shape& s, param_kind kind, std::size_t fan_in) {
        tensor t(s);
        if (kind == param_kind::bias) {
            for (float& v : t.values()) v = static_cast<float>(g.uniform(-0.1, 0.1));
        } else {
            const double sd = std::sqrt(2.0 / static_cast<double>(fan_in));
            for (float& v : t.values()) v = static_cast<float>(sd * g.normal());
        }
        out.emplace(name, std::move(t));
    });
    return out;
}

/// Writes U-Net parameters (names as unet_parameter_shapes(cfg), e.g. from random_unet_parameters or a
/// training run) to a safetensors file with `cfg` as its metadata, which unet_occupancy and
/// unet_config::from_metadata read back. Throws hype::invalid_argument if a parameter is missing or has
/// the wrong shape, or the file cannot be written.
inline void save_unet(const std::filesystem::path& path, const unet_config& cfg, const std::map<std::string, tensor>& params) {
    std::map<std::string, const tensor*> refs;
    for (const auto& [name, s] : unet_parameter_shapes(cfg)) {
        const auto it = params.find(name);
        if (it == params.end()) throw invalid_argument("save_unet: parameter '" + name + "' is missing");
        if (!(it->second.dims() == s)) throw invalid_argument("save_unet: parameter '" + name + "' has the wrong shape");
        refs.emplace(name, &it->second);
    }
    if (refs.size() != params.size()) throw invalid_argument("save_unet: parameters that are not part of the U-Net were given");
    write_safetensors(path, refs, cfg.metadata());
}

}  // namespace HYPE_NN_KERNELS_ABI

}  // namespace hype::nn
