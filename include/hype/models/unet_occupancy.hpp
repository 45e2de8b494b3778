#pragma once
/// \file
/// hype::unet_occupancy: the ego-conditioned U-Net (hype/nn/unet.hpp) as hype's occupancy model,
/// a SplitOccupancyModel that reads the planner's raster inputs and writes occupancy volumes.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/thread_pool.hpp"
#include "hype/grid/occupancy.hpp"
#include "hype/models/concepts.hpp"
#include "hype/models/constant_velocity.hpp"
#include "hype/nn/safetensors.hpp"
#include "hype/nn/simd_x86.hpp"
#include "hype/nn/tensor.hpp"
#include "hype/nn/unet.hpp"
#include "hype/raster/inputs.hpp"

namespace hype {

// It holds an nn::ego_unet: the kernel dispatch's ABI namespace (hype/nn/simd_x86.hpp).
inline namespace HYPE_NN_KERNELS_ABI {

/// How a prior network's correction may change its prior (unet_occupancy::set_prior_correction).
enum class prior_correction {
    full,        ///< sigmoid(head + logit(prior)): raise or lower (the default unless the network was trained raising only)
    raise_only,  ///< sigmoid(max(head, 0) + logit(prior)): never below the (clamped) prior
};

/// The ego-conditioned U-Net as hype's occupancy model (a SplitOccupancyModel): encode() reads the
/// raster inputs X of the context (ctx.inputs, built by the planner when planner_config::rasterize is
/// on) once per cycle; decode() reads the proposal's raster E and writes the network's probabilities
/// for future steps 1 .. ctx.steps (channel t - 1 for step t) into the occupancy volume at the grid's
/// resolution (nearest upsampling when the network runs downsampled). The volume is reset to ctx.grid
/// and ctx.steps if it does not have them; every cell of those steps is written (through row(), so
/// clear() stays exact).
///
/// A prior network (nn::unet_config::prior) also runs hype's constant-velocity occupancy
/// (hype::unet_prior_config(config().conditioned), the model hype_export --prior stored for training) and
/// writes sigmoid(head + logit(clamp(prior))) per grid cell: the network's coarse correction on the
/// prior's own resolution. It then needs ctx.scene_case (encode) as that model does. With
/// set_prior_correction(prior_correction::raise_only) the head's logit is floored at 0 first
/// (sigmoid(max(head, 0) + logit(clamp(prior)))): the network may add probability to the prior, never
/// take it away, so that a learned correction cannot hide a vehicle the prior sees. That is the default
/// for a network trained so (nn::unet_config::raise_only, from its metadata); for one trained with the
/// full correction it is a planning-time option (hype's, not the paper's).
///
/// Errors (hype::invalid_argument): X or E missing (rasterize off), with a channel count other than the
/// network's, or on another grid than ctx.grid; a grid whose size is not a multiple of
/// config().size_multiple(); ctx.steps above the network's out_channels; decode before encode.
class unet_occupancy {
public:
    /// A model of configuration `cfg` with the weights of `weights` (see nn::ego_unet::load), running
    /// on `threads` threads (an owned pool; 1: the calling thread).
    unet_occupancy(const nn::unet_config& cfg, const nn::safetensors_file& weights, unsigned threads = 1)
        : net_(cfg), pool_(threads > 1 ? std::make_unique<thread_pool>(threads) : nullptr) {
        net_.load(weights);
        net_.set_thread_pool(pool_.get());
        if (cfg.prior) prior_model_.emplace(unet_prior_config(cfg.conditioned));
        if (cfg.raise_only) correction_ = prior_correction::raise_only;
    }
    /// The same with the configuration read from the file's metadata (nn::unet_config::from_metadata).
    explicit unet_occupancy(const nn::safetensors_file& weights, unsigned threads = 1)
        : unet_occupancy(nn::unet_config::from_metadata(weights), weights, threads) {}
    /// The same from a weight file on disk.
    explicit unet_occupancy(const std::filesystem::path& weights, unsigned threads = 1)
        : unet_occupancy(nn::safetensors_file::read(weights), threads) {}

    [[nodiscard]] const nn::unet_config& config() const noexcept { return net_.config(); }
    [[nodiscard]] nn::ego_unet& network() noexcept { return net_; }
    [[nodiscard]] unsigned threads() const noexcept { return pool_ ? pool_->size() : 1; }

    /// How the correction combines with the prior (prior networks only: another network has no prior,
    /// and asking it for raise_only throws hype::invalid_argument). Starts as the network was trained
    /// (raise_only when nn::unet_config::raise_only); full on a raise-only network is not the function
    /// it learned.
    void set_prior_correction(prior_correction c) {
        if (c != prior_correction::full && !prior_model_)
            throw invalid_argument("unet_occupancy: raise_only needs a prior network (nn::unet_config::prior)");
        correction_ = c;
    }
    [[nodiscard]] prior_correction correction() const noexcept { return correction_; }

    /// Proposal-independent part: the encoder on X = ctx.inputs.
    void encode(const occupancy_context& ctx) {
        if (!ctx.inputs || ctx.inputs->empty())
            throw invalid_argument("unet_occupancy: the context has no raster inputs X (turn planner_config::rasterize on)");
        check_raster(*ctx.inputs, config().in_channels, ctx.grid, "X");
        if (prior_model_) prior_model_->encode(ctx);
        net_.encode(*ctx.inputs);
        grid_ = ctx.grid;
    }

    /// Per-proposal part: the decoder on the proposal's E, written into `out`.
    void decode(const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
        if (net_.rows() == 0) throw invalid_argument("unet_occupancy: decode before encode");
        if (!(ctx.grid == grid_)) throw invalid_argument("unet_occupancy: the context's grid differs from the encoded one");
        if (ctx.steps > config().out_channels)
            throw invalid_argument("unet_occupancy: " + std::to_string(ctx.steps) + " steps asked, the network predicts " +
                                   std::to_string(config().out_channels));
        const float* ep = nullptr;
        if (config().conditioned) {
            if (!e || e->empty())
                throw invalid_argument("unet_occupancy: the conditioned network needs the proposal raster E (turn planner_config::rasterize on)");
            check_raster(*e, config().ego_channels, ctx.grid, "E");
            ep = e->data().data();
        }
        const nn::tensor* pr = nullptr;
        if (prior_model_) {
            // The prior on the grid, the head's odds, and the output where the prior is empty (clamped).
            prior_model_->decode(ctx, p, e, prior_);
            const nn::tensor& logits = ep ? net_.head_logits(*e) : net_.head_logits(nullptr);
            odds_.resize(logits.dims());
            empty_.resize(logits.dims());
            const auto n = static_cast<Eigen::Index>(logits.size());
            constexpr float lim = nn::ego_unet::max_head_logit, eps = nn::ego_unet::prior_eps, o = eps / (1.0f - eps);
            Eigen::Map<Eigen::ArrayXf> odds(odds_.data(), n), empty(empty_.data(), n);
            const float floor = correction_ == prior_correction::raise_only ? 0.0f : -lim;
            odds = Eigen::Map<const Eigen::ArrayXf>(logits.data(), n).max(floor).min(lim).exp();
            empty = (odds * o) / (1.0f + odds * o);
            pr = &empty_;
        } else {
            pr = ep ? &net_.decode(*e) : &net_.decode(nullptr);
        }
        if (out.grid() != ctx.grid || out.steps() != ctx.steps) out.reset(ctx.grid, ctx.steps);
        const std::size_t f = config().downsample, h = pr->dim(1), w = pr->dim(2), rows = h * f, cols = w * f;
        write_job job{pr, &out, prior_model_ ? &prior_ : nullptr, &odds_, f, h, w, rows, cols};
        const write_job* jp = &job;
        auto write = [jp](std::size_t q0, std::size_t q1) {  // flattened (step index, grid row)
            const write_job& j = *jp;
            for (std::size_t q = q0; q < q1; ++q) {
                const std::size_t t = q / j.rows, r = q % j.rows;
                float* dst = j.out->row(t + 1, static_cast<int>(r), 0, static_cast<int>(j.cols));
                nn::ego_unet::upsample_row(j.p->data() + (t * j.h + r / j.f) * j.w, j.w, j.f, dst);
                if (!j.prior) continue;
                // Where the prior holds more than its clamp, the cell's own combination.
                const auto [lo, hi] = j.prior->written_columns(t + 1, static_cast<int>(r));
                const float* src = j.prior->data().data() + (t * j.rows + r) * j.cols;
                const float* odds = j.odds->data() + (t * j.h + r / j.f) * j.w;
                for (int c = lo; c < hi; ++c)
                    if (src[c] > nn::ego_unet::prior_eps)
                        dst[c] = nn::ego_unet::prior_probability(odds[static_cast<std::size_t>(c) / j.f], src[c]);
            }
        };
        const std::size_t n = ctx.steps * rows;
        if (pool_ && n > 1)
            pool_->parallel_for(n, write);
        else
            write(0, n);
    }

    /// OccupancyModel: encode then decode.
    void predict(const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
        encode(ctx);
        decode(ctx, p, e, out);
    }

private:
    struct write_job {
        const nn::tensor* p;             // coarse probabilities to upsample
        occupancy_volume* out;
        const occupancy_volume* prior;   // the prior on the grid (null without one)
        const nn::tensor* odds;          // exp(head) per coarse cell (with a prior)
        std::size_t f, h, w, rows, cols;
    };
    static void check_raster(const raster_tensor& t, std::size_t channels, const grid_spec& grid, const char* what) {
        if (t.channels() != static_cast<int>(channels))
            throw invalid_argument(std::string("unet_occupancy: ") + what + " has " + std::to_string(t.channels()) +
                                   " channels, the network expects " + std::to_string(channels));
        if (!(t.grid() == grid))
            throw invalid_argument(std::string("unet_occupancy: ") + what + " is on a " + std::to_string(t.rows()) + " x " +
                                   std::to_string(t.cols()) + " grid other than the context's " + std::to_string(grid.rows) +
                                   " x " + std::to_string(grid.cols));
    }

    nn::ego_unet net_;
    std::unique_ptr<thread_pool> pool_;
    std::optional<constant_velocity_occupancy> prior_model_;  // with a prior network only
    prior_correction correction_ = prior_correction::full;
    occupancy_volume prior_;
    nn::tensor odds_, empty_;
    grid_spec grid_{};
};

}  // namespace HYPE_NN_KERNELS_ABI

static_assert(OccupancyModel<unet_occupancy>);
static_assert(SplitOccupancyModel<unet_occupancy>);

}  // namespace hype
