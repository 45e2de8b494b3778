#pragma once
/// \file
/// Training samples for the reference networks, built by the same code the planner runs, and their
/// storage as safetensors shards (what hype_export writes and tools/train/hype_data.py reads).
///
/// A sample is one planning case (an ego at a planning time) with its logged future:
///  - the proposal network's input exactly as hype::proposal_net_model builds it
///    (hype::proposal_net_input_builder), padded to the configured maximum agents and lane segments,
///    and the regression target, the ego's logged future in the network's (the ego) frame;
///  - the U-Net's input X = [P | S] as hype::build_input makes it, the conditioning E = the logged ego
///    future rasterized by hype::build_ego_proposal (as the planner rasterizes a proposal: the ego's box
///    at future steps 1..F), and the target Y = the other agents' logged boxes at steps 1..F
///    (hype::oracle_occupancy without margin), all max-pooled by `downsample`, the pooling the U-Net
///    applies to its input (nn::max_pool2d, the same function) and the resolution its coarse head
///    predicts at.
///
/// Shard format (one safetensors file, S samples stacked along the first axis; "format" metadata
/// "hype-training-1"):
///
/// | tensor           | dtype | shape            | content                                                  |
/// |------------------|-------|------------------|----------------------------------------------------------|
/// | x_bits           | U8    | [S, 24, B]       | the binary channels of X (all but the lane direction), in X's order, bit-packed |
/// | x_direction      | F32   | [S, 2, h, w]     | X's lane-direction channels (cos, sin), pooled            |
/// | e_bits           | U8    | [S, F, B]        | E, bit-packed                                             |
/// | y_bits           | U8    | [S, F, B]        | Y, bit-packed                                             |
/// | agent_positions  | F32   | [S, N, T+1, 2]   | proposal input positions; agent 0 is the ego              |
/// | agent_headings   | F32   | [S, N, T+1]      |                                                           |
/// | agent_valid      | U8    | [S, N, T+1]      | 1 where observed (padding agents: 0)                      |
/// | lanes            | F32   | [S, M, 4]        | centerline segments (x0, y0, x1, y1)                      |
/// | lane_valid       | U8    | [S, M]           | 1 for a real segment, 0 for padding                       |
/// | route            | F32   | [S, L, 3]        | route waypoints (x, y, heading); L = 0 without the route embedding |
/// | ego_future       | F32   | [S, F, 3]        | logged ego (x, y, heading) at steps 1..F, ego frame       |
/// | ego_speed        | F32   | [S]              | m/s at the planning time                                  |
/// | ego_size         | F32   | [S, 2]           | length, width (m)                                         |
/// | ego_id, step     | I64   | [S]              | the ego's CommonRoad id, the planning step                |
/// | file_index       | I32   | [S]              | index into the metadata's "files" list                    |
/// | prior            | U8    | [S, F, h, w]     | with `prior` only: the constant-velocity occupancy conditioned on the logged ego future (hype::unet_prior_config(true)), max-pooled, round(255 p) |
/// | prior_plain      | U8    | [S, F, h, w]     | with `prior` only: the same unconditioned (unet_prior_config(false)) |
///
/// With dense rasters ("rasters" metadata "dense"), x F32 [S, C, h, w], e and y F32 [S, F, h, w] replace
/// x_bits, x_direction, e_bits and y_bits.
///
/// h = rows / downsample, w = cols / downsample, B = h * w / 8 bytes per channel (h * w must be a
/// multiple of 8). Bits: row-major cells, the first cell in the most significant bit of the first byte
/// (numpy.packbits' default "big" order). N = max_agents, M = max_lane_segments, T = the proposal
/// network's history steps, L its route waypoints, F the layout's future steps. The metadata holds the
/// configuration (layout_*, downsample, proposal_* as nn::proposal_net_config::metadata, vector_*) and,
/// from the writer, files and sites (one per line).

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/types.hpp"
#include "hype/grid/occupancy.hpp"
#include "hype/models/concepts.hpp"
#include "hype/models/constant_velocity.hpp"
#include "hype/nn/conv.hpp"
#include "hype/nn/proposal_net_config.hpp"
#include "hype/nn/safetensors.hpp"
#include "hype/models/oracle_occupancy.hpp"
#include "hype/models/proposal_net_input.hpp"
#include "hype/raster/inputs.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// What a training sample holds and at which resolution.
struct training_sample_config {
    input_layout layout{};                ///< the planner's raster layout (X and E)
    std::size_t downsample = 4;           ///< X, E, Y max-pooled by this (1, 2 or 4); 4 = the `realtime` U-Net's
    nn::proposal_net_config proposal{};   ///< the proposal network's input sizes (history, radius, route waypoints)
    proposal_net_model_config vector{};   ///< how its input is built (max agents, lane segments, route spacing)
    bool prior = false;                   ///< also store the constant-velocity prior a prior U-Net corrects (nn::unet_config::prior)

    [[nodiscard]] int pooled_rows() const noexcept { return layout.grid.rows / static_cast<int>(downsample); }
    [[nodiscard]] int pooled_cols() const noexcept { return layout.grid.cols / static_cast<int>(downsample); }
    /// Cells of one pooled channel.
    [[nodiscard]] std::size_t pooled_cells() const noexcept {
        return static_cast<std::size_t>(pooled_rows()) * static_cast<std::size_t>(pooled_cols());
    }
    /// Bytes of one bit-packed channel.
    [[nodiscard]] std::size_t packed_bytes() const noexcept { return pooled_cells() / 8; }
    /// The channels of X stored bit-packed (every one but the two lane-direction channels), in order.
    [[nodiscard]] std::vector<int> x_bit_channels() const {
        std::vector<int> ch;
        for (int k = 0; k < layout.input_channels(); ++k)
            if (k != layout.direction_cos_channel() && k != layout.direction_sin_channel()) ch.push_back(k);
        return ch;
    }

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        layout.validate();
        proposal.validate();
        vector.validate();
        require(downsample == 1 || downsample == 2 || downsample == 4, "training_sample_config.downsample must be 1, 2 or 4");
        require(layout.grid.rows % static_cast<int>(downsample) == 0 && layout.grid.cols % static_cast<int>(downsample) == 0,
                "training_sample_config: the grid's rows and cols must be multiples of downsample");
        require(pooled_cells() % 8 == 0, "training_sample_config: the pooled grid's cell count must be a multiple of 8");
        require(static_cast<std::size_t>(layout.future_steps) == proposal.future_steps,
                "training_sample_config: layout.future_steps and proposal.future_steps must agree");
        require(vector.max_agents <= 10000 && vector.max_lane_segments <= 100000,
                "training_sample_config: at most 10000 agents and 100000 lane segments");
    }

    /// The configuration as shard metadata.
    [[nodiscard]] std::map<std::string, std::string> metadata() const {
        auto num = [](double v) {
            char buf[64];
            const auto r = std::to_chars(buf, buf + sizeof buf, v);
            return std::string(buf, r.ptr);
        };
        std::map<std::string, std::string> m{
            {"format", "hype-training-1"},
            {"layout_rows", std::to_string(layout.grid.rows)},
            {"layout_cols", std::to_string(layout.grid.cols)},
            {"layout_resolution", num(layout.grid.resolution)},
            {"layout_x_min", num(layout.grid.x_min)},
            {"layout_y_min", num(layout.grid.y_min)},
            {"layout_history_steps", std::to_string(layout.history_steps)},
            {"layout_future_steps", std::to_string(layout.future_steps)},
            {"layout_marking_width", num(layout.marking_width)},
            {"downsample", std::to_string(downsample)},
            {"vector_max_agents", std::to_string(vector.max_agents)},
            {"vector_max_lane_segments", std::to_string(vector.max_lane_segments)},
            {"vector_lane_segment_length", num(vector.lane_segment_length)},
            {"vector_route_spacing", num(vector.route_spacing)},
            {"bit_order", "row-major cells, first cell in the most significant bit (numpy.packbits default)"}};
        if (prior) m["prior"] = "constant-velocity, unet_prior_config, max-pooled, round(255 p)";
        std::string ch;
        for (int k : x_bit_channels()) {
            if (!ch.empty()) ch += ',';
            ch += std::to_string(k);
        }
        m["x_bit_channels"] = ch;
        m["x_direction_channels"] = std::to_string(layout.direction_cos_channel()) + "," + std::to_string(layout.direction_sin_channel());
        for (const auto& [k, v] : proposal.metadata()) m["proposal_" + k] = v;
        return m;
    }
};

/// One sample in its stored form (see the file comment; arrays without the leading sample axis).
struct training_sample {
    std::vector<std::uint8_t> x_bits, e_bits, y_bits;
    std::vector<float> x_direction;
    std::vector<float> agent_positions, agent_headings;
    std::vector<std::uint8_t> agent_valid;
    std::vector<float> lanes;
    std::vector<std::uint8_t> lane_valid;
    std::vector<float> route;
    std::vector<float> ego_future;
    std::vector<std::uint8_t> prior, prior_plain;  ///< [F, h, w] each, with training_sample_config::prior only
    float ego_speed = 0.0f;
    float ego_length = 0.0f, ego_width = 0.0f;
    std::int64_t ego_id = 0;
    std::int64_t step = 0;
};

/// Packs binary floats (each exactly 0 or 1) into bytes, the first value in the most significant bit.
/// `bits.size()` must be a multiple of 8. Throws hype::invalid_argument naming `what` for another value.
inline void pack_bits(std::span<const float> bits, std::uint8_t* out, const char* what) {
    if (bits.size() % 8 != 0) throw invalid_argument(std::string("pack_bits: ") + what + ": not a multiple of 8 values");
    for (std::size_t i = 0; i < bits.size(); i += 8) {
        unsigned byte = 0;
        for (std::size_t b = 0; b < 8; ++b) {
            const float v = bits[i + b];
            if (v != 0.0f && v != 1.0f)
                throw invalid_argument(std::string("pack_bits: ") + what + ": value " + std::to_string(v) + " at " +
                                       std::to_string(i + b) + " is not 0 or 1");
            byte = (byte << 1) | (v == 1.0f ? 1u : 0u);
        }
        out[i / 8] = static_cast<std::uint8_t>(byte);
    }
}

/// The inverse of pack_bits: `count` values (0 or 1) from `bytes`.
inline void unpack_bits(std::span<const std::uint8_t> bytes, std::size_t count, float* out) {
    if (count > bytes.size() * 8) throw invalid_argument("unpack_bits: more values asked than the bytes hold");
    for (std::size_t i = 0; i < count; ++i) out[i] = (bytes[i / 8] >> (7 - i % 8)) & 1u ? 1.0f : 0.0f;
}

/// Builds training samples. The full-resolution rasters of the last sample stay readable (inputs(),
/// proposal_raster(), target()) so that a test can compare them with the planner's. The builder reuses
/// its buffers; build() allocates nothing once the first sample has sized them, except as the number
/// of agents or lane segments of a scene grows.
class training_sample_builder {
public:
    training_sample_builder() : training_sample_builder(training_sample_config{}) {}
    explicit training_sample_builder(const training_sample_config& cfg) : cfg_(cfg), vec_(cfg.vector) {
        cfg_.validate();
        bit_channels_ = cfg_.x_bit_channels();
        x_ = make_input_tensor(cfg_.layout);
        e_ = make_proposal_tensor(cfg_.layout);
        y_.reset(cfg_.layout.grid, steps());
        poses_.resize(steps());
        const std::size_t cells = cfg_.pooled_cells();
        pooled_.resize(static_cast<std::size_t>(std::max(cfg_.layout.input_channels(), cfg_.layout.future_steps)) * cells);
        const std::size_t T1 = cfg_.proposal.history_steps + 1, N = cfg_.vector.max_agents, M = cfg_.vector.max_lane_segments;
        s_.x_bits.resize(bit_channels_.size() * cfg_.packed_bytes());
        s_.x_direction.resize(2 * cells);
        s_.e_bits.resize(steps() * cfg_.packed_bytes());
        s_.y_bits.resize(steps() * cfg_.packed_bytes());
        s_.agent_positions.resize(N * T1 * 2);
        s_.agent_headings.resize(N * T1);
        s_.agent_valid.resize(N * T1);
        s_.lanes.resize(M * 4);
        s_.lane_valid.resize(M);
        s_.route.resize(cfg_.proposal.route_embedding ? cfg_.proposal.route_waypoints * 3 : 0);
        s_.ego_future.resize(steps() * 3);
        if (cfg_.prior) {
            s_.prior.resize(steps() * cells);
            s_.prior_plain.resize(steps() * cells);
            prior_volume_.reset(cfg_.layout.grid, steps());
        }
    }

    [[nodiscard]] const training_sample_config& config() const noexcept { return cfg_; }
    /// F: the future steps of E, Y and the ego's target.
    [[nodiscard]] std::size_t steps() const noexcept { return static_cast<std::size_t>(cfg_.layout.future_steps); }

    /// Builds the sample of case `c` along route `r` (world frame; empty: straight ahead). Throws
    /// hype::invalid_argument for a case without a scene, with fewer than F logged future states, or
    /// with NaN states (from the builders it calls).
    const training_sample& build(const planning_case& c, const route& r) {
        if (!c.source || c.history.empty()) throw invalid_argument("training_sample_builder: empty planning case");
        if (c.future.size() < steps())
            throw invalid_argument("training_sample_builder: the case has " + std::to_string(c.future.size()) +
                                   " logged future states, the sample needs " + std::to_string(steps()));
        const agent& ego = c.ego_agent();
        // The raster inputs and target at full resolution.
        build_input(c, cfg_.layout, x_, ws_);
        for (std::size_t t = 0; t < steps(); ++t) {
            poses_[t] = c.ego_frame.to_local(c.future[t].pose());
            if (!poses_[t].is_finite())
                throw invalid_argument("training_sample_builder: the ego's logged future is NaN or infinite at step " +
                                       std::to_string(c.future[t].step));
        }
        build_ego_proposal(poses_, ego.length, ego.width, cfg_.layout, e_);
        occupancy_context ctx;
        ctx.scene_case = &c;
        ctx.grid = cfg_.layout.grid;
        ctx.steps = steps();
        y_.clear();
        oracle_.predict(ctx, proposal{}, nullptr, y_);
        // Pooled and packed.
        const std::size_t cells = cfg_.pooled_cells(), bytes = cfg_.packed_bytes();
        const std::size_t H = static_cast<std::size_t>(cfg_.layout.grid.rows), W = static_cast<std::size_t>(cfg_.layout.grid.cols);
        pool(x_.data().data(), static_cast<std::size_t>(x_.channels()), H, W);
        std::size_t j = 0;
        for (int k : bit_channels_)
            pack_bits(std::span<const float>(pooled_.data() + static_cast<std::size_t>(k) * cells, cells),
                      s_.x_bits.data() + (j++) * bytes, "X");
        std::copy_n(pooled_.data() + static_cast<std::size_t>(cfg_.layout.direction_cos_channel()) * cells, cells, s_.x_direction.data());
        std::copy_n(pooled_.data() + static_cast<std::size_t>(cfg_.layout.direction_sin_channel()) * cells, cells,
                    s_.x_direction.data() + cells);
        pool(e_.data().data(), steps(), H, W);
        for (std::size_t t = 0; t < steps(); ++t)
            pack_bits(std::span<const float>(pooled_.data() + t * cells, cells), s_.e_bits.data() + t * bytes, "E");
        pool(y_.data().data(), steps(), H, W);
        for (std::size_t t = 0; t < steps(); ++t)
            pack_bits(std::span<const float>(pooled_.data() + t * cells, cells), s_.y_bits.data() + t * bytes, "Y");
        if (cfg_.prior) {
            // The constant-velocity prior, conditioned on the logged future as the planner passes a
            // proposal (ego frame, states[0] = now), and unconditioned.
            logged_future_trajectory(c, {steps(), ctx.dt, false}, logged_.traj);
            auto quantized = [&](constant_velocity_occupancy& m, std::vector<std::uint8_t>& dst) {
                m.predict(ctx, logged_, nullptr, prior_volume_);
                pool(prior_volume_.data().data(), steps(), H, W);
                for (std::size_t i = 0; i < steps() * cells; ++i)
                    dst[i] = static_cast<std::uint8_t>(std::lround(255.0f * std::clamp(pooled_[i], 0.0f, 1.0f)));
            };
            quantized(cv_, s_.prior);
            quantized(cv_plain_, s_.prior_plain);
        }
        // The proposal network's input, padded.
        vec_.build(c, r, cfg_.proposal, in_);
        std::fill(s_.agent_positions.begin(), s_.agent_positions.end(), 0.0f);
        std::fill(s_.agent_headings.begin(), s_.agent_headings.end(), 0.0f);
        std::fill(s_.agent_valid.begin(), s_.agent_valid.end(), std::uint8_t{0});
        std::copy(in_.positions.begin(), in_.positions.end(), s_.agent_positions.begin());
        std::copy(in_.headings.begin(), in_.headings.end(), s_.agent_headings.begin());
        std::copy(in_.valid.begin(), in_.valid.end(), s_.agent_valid.begin());
        std::fill(s_.lanes.begin(), s_.lanes.end(), 0.0f);
        std::copy(in_.lanes.begin(), in_.lanes.end(), s_.lanes.begin());
        std::fill(s_.lane_valid.begin(), s_.lane_valid.end(), std::uint8_t{0});
        std::fill_n(s_.lane_valid.begin(), in_.lane_segments, std::uint8_t{1});
        std::copy(in_.route.begin(), in_.route.end(), s_.route.begin());
        // The regression target and the sample's identity.
        for (std::size_t t = 0; t < steps(); ++t) {
            s_.ego_future[3 * t] = static_cast<float>(poses_[t].x);
            s_.ego_future[3 * t + 1] = static_cast<float>(poses_[t].y);
            s_.ego_future[3 * t + 2] = static_cast<float>(poses_[t].heading);
        }
        s_.ego_speed = static_cast<float>(c.current().speed);
        s_.ego_length = static_cast<float>(ego.length);
        s_.ego_width = static_cast<float>(ego.width);
        s_.ego_id = ego.id;
        s_.step = c.step;
        return s_;
    }

    /// The last sample.
    [[nodiscard]] const training_sample& sample() const noexcept { return s_; }
    /// The last sample's X at full resolution.
    [[nodiscard]] const raster_tensor& inputs() const noexcept { return x_; }
    /// The last sample's E (the logged ego future) at full resolution.
    [[nodiscard]] const raster_tensor& proposal_raster() const noexcept { return e_; }
    /// The last sample's Y at full resolution.
    [[nodiscard]] const occupancy_volume& target() const noexcept { return y_; }
    /// With training_sample_config::prior, the last sample's unconditioned prior at full resolution (the
    /// last one computed), before pooling and quantization.
    [[nodiscard]] const occupancy_volume& prior_volume() const noexcept { return prior_volume_; }
    /// The last sample's proposal network input, unpadded.
    [[nodiscard]] const nn::proposal_net_input& proposal_input() const noexcept { return in_; }

private:
    // Max-pools C planes of H x W into pooled_ (or copies them when downsample is 1).
    void pool(const float* src, std::size_t C, std::size_t H, std::size_t W) {
        if (cfg_.downsample == 1)
            std::copy_n(src, C * H * W, pooled_.data());
        else
            nn::max_pool2d(src, C, H, W, cfg_.downsample, pooled_.data());
    }

    training_sample_config cfg_;
    std::vector<int> bit_channels_;
    proposal_net_input_builder vec_;
    raster_workspace ws_;
    raster_tensor x_, e_;
    occupancy_volume y_;
    oracle_occupancy oracle_;
    constant_velocity_occupancy cv_{unet_prior_config(true)}, cv_plain_{unet_prior_config(false)};
    occupancy_volume prior_volume_;
    proposal logged_;
    std::vector<pose2> poses_;
    std::vector<float> pooled_;
    nn::proposal_net_input in_;
    training_sample s_;
};

/// Training samples collected in memory and written as one shard file (see the file comment).
class training_shard {
public:
    explicit training_shard(const training_sample_config& cfg) : cfg_(cfg) { cfg_.validate(); }

    [[nodiscard]] std::size_t size() const noexcept { return ids_.size(); }
    [[nodiscard]] bool empty() const noexcept { return ids_.empty(); }
    /// Bytes the samples take in memory (about their size on disk).
    [[nodiscard]] std::size_t bytes() const noexcept {
        std::size_t n = 0;
        for (const auto& [k, v] : u8_) n += v.size();
        for (const auto& [k, v] : f32_) n += 4 * v.size();
        return n + 20 * ids_.size();
    }

    /// Appends a sample built with the same configuration; `file_index` indexes the writer's file list.
    void add(const training_sample& s, std::int32_t file_index) {
        auto put = [](auto& dst, const auto& src) { dst.insert(dst.end(), src.begin(), src.end()); };
        put(u8_["x_bits"], s.x_bits);
        put(u8_["e_bits"], s.e_bits);
        put(u8_["y_bits"], s.y_bits);
        put(u8_["agent_valid"], s.agent_valid);
        put(u8_["lane_valid"], s.lane_valid);
        put(f32_["x_direction"], s.x_direction);
        put(f32_["agent_positions"], s.agent_positions);
        put(f32_["agent_headings"], s.agent_headings);
        put(f32_["lanes"], s.lanes);
        put(f32_["route"], s.route);
        put(f32_["ego_future"], s.ego_future);
        if (cfg_.prior) {
            if (s.prior.size() != s.prior_plain.size() || s.prior.empty())
                throw invalid_argument("training_shard::add: the shard stores the prior and the sample has none");
            put(u8_["prior"], s.prior);
            put(u8_["prior_plain"], s.prior_plain);
        }
        f32_["ego_speed"].push_back(s.ego_speed);
        f32_["ego_size"].push_back(s.ego_length);
        f32_["ego_size"].push_back(s.ego_width);
        ids_.push_back(s.ego_id);
        steps_.push_back(s.step);
        files_.push_back(file_index);
    }

    /// Writes the shard: the configuration's metadata, then `files` and `sites` (one per line) and any
    /// `extra` entries. `dense`: X, E and Y as float32 tensors "x" [S, C, h, w], "e" and "y" [S, F, h, w]
    /// instead of the packed ones (8 to 32 times the size; for checks and simple readers). Throws
    /// hype::invalid_argument if it is empty or cannot be written, or a file index is outside `files`.
    void write(const std::filesystem::path& path, const std::vector<std::string>& files, const std::vector<std::string>& sites,
               const std::map<std::string, std::string>& extra = {}, bool dense = false) const {
        if (empty()) throw invalid_argument("training_shard::write: no sample");
        for (std::int32_t f : files_)
            if (f < 0 || static_cast<std::size_t>(f) >= files.size())
                throw invalid_argument("training_shard::write: file index " + std::to_string(f) + " outside the file list");
        const std::size_t S = size(), F = static_cast<std::size_t>(cfg_.layout.future_steps), B = cfg_.packed_bytes();
        const std::size_t N = cfg_.vector.max_agents, M = cfg_.vector.max_lane_segments, T1 = cfg_.proposal.history_steps + 1;
        const std::size_t L = cfg_.proposal.route_embedding ? cfg_.proposal.route_waypoints : 0;
        const std::size_t h = static_cast<std::size_t>(cfg_.pooled_rows()), w = static_cast<std::size_t>(cfg_.pooled_cols());
        std::vector<std::vector<std::uint8_t>> keep;
        keep.reserve(f32_.size() + 6);
        std::map<std::string, nn::raw_tensor> t;
        auto u8 = [&](const char* name, std::vector<std::size_t> shape) {
            t.emplace(name, nn::raw_tensor{"U8", std::move(shape), u8_.at(name)});
        };
        auto f32 = [&](const char* name, std::vector<std::size_t> shape) {
            keep.push_back(nn::float_bytes(f32_.at(name)));
            t.emplace(name, nn::raw_tensor{"F32", std::move(shape), keep.back()});
        };
        auto ints = [&](const char* name, const auto& v, const char* dtype, std::size_t width) {
            std::vector<std::uint8_t> b(v.size() * width);
            for (std::size_t i = 0; i < v.size(); ++i) {
                const auto u = static_cast<std::uint64_t>(static_cast<std::int64_t>(v[i]));
                for (std::size_t k = 0; k < width; ++k) b[i * width + k] = static_cast<std::uint8_t>((u >> (8 * k)) & 0xffu);
            }
            keep.push_back(std::move(b));
            t.emplace(name, nn::raw_tensor{dtype, {v.size()}, keep.back()});
        };
        if (dense) {
            // X, E, Y as float32 [S, C, h, w], unpacked (and X's channels back in order).
            const std::size_t cells = h * w, C = static_cast<std::size_t>(cfg_.layout.input_channels());
            const std::vector<int> bit_ch = cfg_.x_bit_channels();
            const auto& xb = u8_.at("x_bits");
            const auto& xd = f32_.at("x_direction");
            std::vector<float> x(S * C * cells), e(S * F * cells), y(S * F * cells);
            for (std::size_t i = 0; i < S; ++i) {
                for (std::size_t j = 0; j < bit_ch.size(); ++j)
                    unpack_bits(std::span<const std::uint8_t>(xb.data() + (i * bit_ch.size() + j) * B, B), cells,
                                x.data() + (i * C + static_cast<std::size_t>(bit_ch[j])) * cells);
                std::copy_n(xd.data() + i * 2 * cells, cells, x.data() + (i * C + static_cast<std::size_t>(cfg_.layout.direction_cos_channel())) * cells);
                std::copy_n(xd.data() + (i * 2 + 1) * cells, cells,
                            x.data() + (i * C + static_cast<std::size_t>(cfg_.layout.direction_sin_channel())) * cells);
            }
            unpack_bits(u8_.at("e_bits"), S * F * cells, e.data());
            unpack_bits(u8_.at("y_bits"), S * F * cells, y.data());
            keep.push_back(nn::float_bytes(x));
            t.emplace("x", nn::raw_tensor{"F32", {S, C, h, w}, keep.back()});
            keep.push_back(nn::float_bytes(e));
            t.emplace("e", nn::raw_tensor{"F32", {S, F, h, w}, keep.back()});
            keep.push_back(nn::float_bytes(y));
            t.emplace("y", nn::raw_tensor{"F32", {S, F, h, w}, keep.back()});
        } else {
            u8("x_bits", {S, cfg_.x_bit_channels().size(), B});
            u8("e_bits", {S, F, B});
            u8("y_bits", {S, F, B});
            f32("x_direction", {S, 2, h, w});
        }
        u8("agent_valid", {S, N, T1});
        u8("lane_valid", {S, M});
        f32("agent_positions", {S, N, T1, 2});
        f32("agent_headings", {S, N, T1});
        f32("lanes", {S, M, 4});
        f32("route", {S, L, 3});
        f32("ego_future", {S, F, 3});
        if (cfg_.prior) {
            u8("prior", {S, F, h, w});
            u8("prior_plain", {S, F, h, w});
        }
        f32("ego_speed", {S});
        f32("ego_size", {S, 2});
        ints("ego_id", ids_, "I64", 8);
        ints("step", steps_, "I64", 8);
        ints("file_index", files_, "I32", 4);
        auto lines = [](const std::vector<std::string>& v) {
            std::string s;
            for (const auto& x : v) {
                if (x.find('\n') != std::string::npos) throw invalid_argument("training_shard::write: a name with a line break");
                if (!s.empty()) s += '\n';
                s += x;
            }
            return s;
        };
        std::map<std::string, std::string> meta = cfg_.metadata();
        meta["files"] = lines(files);
        meta["sites"] = lines(sites);
        meta["samples"] = std::to_string(S);
        meta["rasters"] = dense ? "dense" : "packed";
        for (const auto& [k, v] : extra) meta[k] = v;
        nn::write_safetensors(path, t, meta);
    }

    /// Forgets the samples (keeps the capacity).
    void clear() noexcept {
        for (auto& [k, v] : u8_) v.clear();
        for (auto& [k, v] : f32_) v.clear();
        ids_.clear();
        steps_.clear();
        files_.clear();
    }

private:
    training_sample_config cfg_;
    std::map<std::string, std::vector<std::uint8_t>> u8_;
    std::map<std::string, std::vector<float>> f32_;
    std::vector<std::int64_t> ids_, steps_;
    std::vector<std::int32_t> files_;
};

}  // namespace hype
