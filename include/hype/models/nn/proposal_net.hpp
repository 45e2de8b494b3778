#pragma once
/// \file
/// The ego proposal network of HYPE: a HiVT-style vectorized scene encoder with the paper's route
/// embedding and a multimodal decoder, in inference, computing the function of the PyTorch reference
/// tools/nn/proposal_net.py from its state_dict() (safetensors); and `proposal_net_model`, the adapter
/// that makes it a hype::ProposalModel.
///
/// Frames. All inputs are in one scene frame (the adapter uses the ego frame). Agent i's own frame has
/// its origin at its current position and +x along its current heading; rot_i rotates a vector into it.
/// Agent 0 is the ego; the route waypoints are given in its frame, and the trajectories come out in it.
///
/// Architecture (E = embed, H = heads, T = history_steps displacement steps, F = future_steps, K =
/// modes, f = ffn_multiplier; MLPs are Linear, LayerNorm, ReLU, Linear as hype::nn::mlp). Displacement
/// step t (0..T-1) goes from history position t to t+1 and exists when both are observed.
///   1. agent-agent, per agent i and step t: query aa_center(rot_i(d_i,t)) (2 -> E -> E); keys: the
///      agents j != i with a displacement at t within `radius` of i at position t+1, embedded by
///      aa_neighbor([rot_i(d_j,t), rot_i(p_j,t+1 - p_i,t+1), cos, sin (heading_j,t+1 - heading_i,T)])
///      (6 -> E -> E); one cross-attention block `aa`;
///   2. temporal: the embeddings of the existing steps and a CLS token (temporal.cls_token) last, plus
///      temporal.pos_embed [T+1, E], through temporal_layers pre-norm nn.TransformerEncoderLayer (ReLU,
///      dim_feedforward f E) with missing steps as key padding; temporal.norm of the CLS output;
///   3. agent-lane: that embedding attends to the lane segments whose start point lies within `radius`
///      of the agent, embedded by al_lane([rot_i(end - start), rot_i(start - p_i,T)]) (4 -> E -> E);
///      block `al`; the result is the local embedding F_i;
///   4. route (route_embedding): R_e = route_embed(waypoints) (3 -> E -> E, [L, E]);
///      F'_ego = route_fuse([F_0, route_attn(F_0, R_e, R_e)]) (2E -> E -> E); otherwise F'_ego = F_0;
///   5. global: every present agent i attends to the present agents j != i through
///      global_layers.<l> blocks, with memory norm_m(h_j) + global_edge([rot_i(p_j - p_i), cos, sin
///      (heading_j - heading_i)]) (4 -> E -> E, at the current step); agent 0 starts from F'_ego;
///      g = global_norm(h_0);
///   6. decoder: G = mode_proj(g) as [K, E]; z_k = [F'_ego, G_k]; traj_head(z_k) (2E -> E -> 2F) gives F
///      displacements (x, y) whose cumulative sums are the positions; score_head(z_k) (2E -> E -> 1) the
///      mode logit.
/// A cross-attention block is pre-norm: x += MHA(norm_q(x), m, m), then x += ffn(norm_ff(x)) with
/// ffn = Linear(E, f E), ReLU, Linear(f E, E) ("ffn.0", "ffn.2"); a query without keys gets no message.
///
/// Tensor names (PyTorch's state_dict(); every one is checked for shape, and a file with any other
/// tensor is rejected): aa_center.{0,1,3}.*, aa_neighbor.{0,1,3}.*, aa.{norm_q,attn,norm_ff,ffn.0,ffn.2}.*,
/// temporal.{cls_token,pos_embed}, temporal.layers.<l>.{self_attn,linear1,linear2,norm1,norm2}.*,
/// temporal.norm.*, al_lane.*, al.*, route_embed.*, route_attn.*, route_fuse.* (only with the route
/// embedding), global_edge.*, global_layers.<l>.{norm_q,norm_m,attn,norm_ff,ffn.0,ffn.2}.*,
/// global_norm.*, mode_proj.*, traj_head.*, score_head.*.
///
/// Inference computes exactly the masked dense function of the reference, but only what reaches the
/// output: keys outside the radius and missing steps are skipped rather than masked, the last temporal
/// and global layers run for the tokens that are read (the CLS tokens, the ego), and each memory MLP's
/// last linear layer is folded into the attention's key/value projection (weights fused at load).
/// Agents are split over the threads of an optional hype::nn::thread_pool; results do not depend on the
/// number of threads beyond float rounding of the matrix products.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/rng.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/models/concepts.hpp"
#include "hype/models/nn/layers.hpp"
#include "hype/models/nn/safetensors.hpp"
#include "hype/models/nn/tensor.hpp"
#include "hype/models/nn/transformer.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype::nn {

/// The network's hyper-parameters. Defaults: the paper's configuration (HiVT's, E = 128, 50 m, K = 3).
struct proposal_net_config {
    std::size_t embed = 128;          ///< E
    std::size_t heads = 8;            ///< attention heads (E must be a multiple)
    std::size_t history_steps = 10;   ///< T displacement steps: T + 1 history positions (1 s at 10 Hz)
    std::size_t future_steps = 30;    ///< F positions per trajectory (3 s at 10 Hz)
    std::size_t modes = 3;            ///< K trajectories
    double radius = 50.0;             ///< m, local region of the agent-agent and agent-lane interactions
    std::size_t temporal_layers = 4;  ///< transformer layers over the history steps
    std::size_t global_layers = 3;    ///< global interaction layers
    std::size_t route_waypoints = 20; ///< L route waypoints
    bool route_embedding = true;      ///< false: the paper's M0 ablation (F'_ego = F_ego)
    std::size_t ffn_multiplier = 4;   ///< feed-forward width, in multiples of E

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        ::hype::detail::require(embed >= 1 && embed <= 4096, "proposal_net_config.embed must be in [1, 4096]");
        ::hype::detail::require(heads >= 1 && embed % heads == 0, "proposal_net_config.heads must divide embed");
        ::hype::detail::require(history_steps >= 1 && history_steps <= 1000, "proposal_net_config.history_steps must be in [1, 1000]");
        ::hype::detail::require(future_steps >= 1 && future_steps <= 10000, "proposal_net_config.future_steps must be in [1, 10000]");
        ::hype::detail::require(modes >= 1 && modes <= 1000, "proposal_net_config.modes must be in [1, 1000]");
        ::hype::detail::require_positive(radius, "proposal_net_config.radius");
        ::hype::detail::require(temporal_layers >= 1 && temporal_layers <= 64, "proposal_net_config.temporal_layers must be in [1, 64]");
        ::hype::detail::require(global_layers >= 1 && global_layers <= 64, "proposal_net_config.global_layers must be in [1, 64]");
        ::hype::detail::require(!route_embedding || (route_waypoints >= 1 && route_waypoints <= 10000),
                        "proposal_net_config.route_waypoints must be in [1, 10000] with the route embedding");
        ::hype::detail::require(ffn_multiplier >= 1 && ffn_multiplier <= 64, "proposal_net_config.ffn_multiplier must be in [1, 64]");
    }

    /// The configuration stored in a weight file's metadata by tools/nn/proposal_net.py (every field,
    /// as text). Throws hype::parse_error for a missing or unreadable field, then validates.
    [[nodiscard]] static proposal_net_config from_metadata(const std::map<std::string, std::string>& meta,
                                                           const std::string& file = "metadata") {
        auto text = [&](const char* key) -> const std::string& {
            const auto it = meta.find(key);
            if (it == meta.end()) throw parse_error(file + ": no '" + key + "' in the metadata (a proposal network configuration)");
            return it->second;
        };
        auto size = [&](const char* key) {
            const std::string& s = text(key);
            if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
                throw parse_error(file + ": metadata '" + key + "' is '" + s + "', not a count");
            return static_cast<std::size_t>(std::stoull(s));
        };
        proposal_net_config c;
        c.embed = size("embed");
        c.heads = size("heads");
        c.history_steps = size("history_steps");
        c.future_steps = size("future_steps");
        c.modes = size("modes");
        {
            const std::string& s = text("radius");
            char* end = nullptr;
            c.radius = std::strtod(s.c_str(), &end);
            if (s.empty() || end != s.c_str() + s.size()) throw parse_error(file + ": metadata 'radius' is '" + s + "', not a number");
        }
        c.temporal_layers = size("temporal_layers");
        c.global_layers = size("global_layers");
        c.route_waypoints = size("route_waypoints");
        {
            const std::string& s = text("route_embedding");
            if (s != "true" && s != "false") throw parse_error(file + ": metadata 'route_embedding' is '" + s + "', not true or false");
            c.route_embedding = s == "true";
        }
        c.ffn_multiplier = size("ffn_multiplier");
        c.validate();
        return c;
    }

    /// The configuration as safetensors metadata, the inverse of from_metadata (the keys and formats of
    /// tools/nn/proposal_net.py's ProposalNetConfig.metadata(); the radius in its shortest exact form).
    [[nodiscard]] std::map<std::string, std::string> metadata() const {
        char buf[64];
        const auto r = std::to_chars(buf, buf + sizeof buf, radius);
        return {{"embed", std::to_string(embed)},
                {"heads", std::to_string(heads)},
                {"history_steps", std::to_string(history_steps)},
                {"future_steps", std::to_string(future_steps)},
                {"modes", std::to_string(modes)},
                {"radius", std::string(buf, r.ptr)},
                {"temporal_layers", std::to_string(temporal_layers)},
                {"global_layers", std::to_string(global_layers)},
                {"route_waypoints", std::to_string(route_waypoints)},
                {"route_embedding", route_embedding ? "true" : "false"},
                {"ffn_multiplier", std::to_string(ffn_multiplier)}};
    }
};

/// The network's input: one scene of N agents (agent 0 the ego) and M lane segments, in a common scene
/// frame (m, rad); row-major arrays.
struct proposal_net_input {
    std::size_t agents = 0;            ///< N >= 1
    std::vector<float> positions;      ///< [N, T+1, 2]: (x, y) at history steps 0..T, T = the current step
    std::vector<float> headings;       ///< [N, T+1]
    std::vector<std::uint8_t> valid;   ///< [N, T+1]: nonzero where the agent is observed (agent 0 at T at least)
    std::size_t lane_segments = 0;     ///< M >= 0
    std::vector<float> lanes;          ///< [M, 4]: centerline segments (x0, y0, x1, y1), driving direction
    std::vector<float> route;          ///< [L, 3]: waypoints (x, y, heading) in agent 0's frame (ignored without the route embedding)

    /// Sizes every array for `n` agents and `m` segments (values unspecified, validity cleared).
    void resize(const proposal_net_config& c, std::size_t n, std::size_t m) {
        agents = n;
        lane_segments = m;
        positions.resize(n * (c.history_steps + 1) * 2);
        headings.resize(n * (c.history_steps + 1));
        valid.assign(n * (c.history_steps + 1), 0);
        lanes.resize(m * 4);
        route.resize(c.route_embedding ? c.route_waypoints * 3 : 0);
    }
};

/// What one forward pass worked on (after the radius and validity tests).
struct proposal_net_stats {
    std::size_t agents = 0;          ///< present agents (observed at the current step)
    std::size_t steps = 0;           ///< agent-agent queries: (present agent, existing displacement step)
    std::size_t agent_pairs = 0;     ///< agent-agent keys over all steps (neighbours within the radius)
    std::size_t lane_pairs = 0;      ///< agent-lane keys (segments within the radius)
    std::size_t global_pairs = 0;    ///< global interaction keys, first layer
};

/// The network's output: K trajectories in agent 0's frame and their logits.
struct proposal_net_output {
    std::vector<float> positions;  ///< [K, F, 2]: positions at future steps 1..F
    std::vector<float> logits;     ///< [K]
    std::vector<float> scores;     ///< [K]: softmax of the logits
};

namespace detail_pn {

// Parameter visitors: one list of names and shapes serves loading and random initialization.
enum class kind { weight, bias, norm_weight, norm_bias, token };

template <class Fn>
void visit(Fn& fn, const std::string& p, linear& l) {
    fn(p + "weight", l.weight, shape{l.out, l.in}, kind::weight, l.in);
    fn(p + "bias", l.bias, shape{l.out}, kind::bias, l.in);
}
template <class Fn>
void visit(Fn& fn, const std::string& p, layer_norm& n) {
    fn(p + "weight", n.weight, shape{n.dim}, kind::norm_weight, n.dim);
    fn(p + "bias", n.bias, shape{n.dim}, kind::norm_bias, n.dim);
}
template <class Fn>
void visit(Fn& fn, const std::string& p, mlp& m) {
    for (std::size_t i = 0; i < m.layers.size(); ++i) {
        visit(fn, p + std::to_string(3 * i) + ".", m.layers[i]);
        if (i < m.norms.size()) visit(fn, p + std::to_string(3 * i + 1) + ".", m.norms[i]);
    }
}
template <class Fn>
void visit(Fn& fn, const std::string& p, multihead_attention& a) {
    fn(p + "in_proj_weight", a.in_proj_weight, shape{3 * a.embed, a.embed}, kind::weight, a.embed);
    fn(p + "in_proj_bias", a.in_proj_bias, shape{3 * a.embed}, kind::bias, a.embed);
    fn(p + "out_proj.weight", a.out_weight, shape{a.embed, a.embed}, kind::weight, a.embed);
    fn(p + "out_proj.bias", a.out_bias, shape{a.embed}, kind::bias, a.embed);
}
template <class Fn>
void visit(Fn& fn, const std::string& p, transformer_encoder_layer& t) {
    visit(fn, p + "self_attn.", t.self_attn);
    visit(fn, p + "linear1.", t.linear1);
    visit(fn, p + "linear2.", t.linear2);
    visit(fn, p + "norm1.", t.norm1);
    visit(fn, p + "norm2.", t.norm2);
}

/// A pre-norm cross-attention block with its derived inference weights.
struct cross_block {
    std::size_t embed = 0, heads = 1, ffn_dim = 0;
    bool memory_norm = false;
    layer_norm norm_q, norm_m, norm_ff;
    multihead_attention attn;
    linear ffn0, ffn2;
    tensor wq, bq;  // the query rows of the input projection
    tensor wkv;     // its key and value rows [2E, E] (no bias): the global layers' per-agent part

    cross_block() = default;
    cross_block(std::size_t e, std::size_t h, std::size_t f, bool mem_norm)
        : embed(e), heads(h), ffn_dim(f * e), memory_norm(mem_norm), norm_q(e), norm_m(e), norm_ff(e), attn(e, h),
          ffn0(e, f * e), ffn2(f * e, e) {}

    template <class Fn>
    void visit_params(Fn& fn, const std::string& p) {
        visit(fn, p + "norm_q.", norm_q);
        if (memory_norm) visit(fn, p + "norm_m.", norm_m);
        visit(fn, p + "attn.", attn);
        visit(fn, p + "norm_ff.", norm_ff);
        visit(fn, p + "ffn.0.", ffn0);
        visit(fn, p + "ffn.2.", ffn2);
    }
    void derive() {
        const std::size_t E = embed;
        wq.resize({E, E});
        bq.resize({E});
        wkv.resize({2 * E, E});
        std::copy(attn.in_proj_weight.data(), attn.in_proj_weight.data() + E * E, wq.data());
        std::copy(attn.in_proj_bias.data(), attn.in_proj_bias.data() + E, bq.data());
        std::copy(attn.in_proj_weight.data() + E * E, attn.in_proj_weight.data() + 3 * E * E, wkv.data());
    }

    struct workspace {
        tensor qn, qp, ctx, a, hidden;
        std::vector<float> scores;
        std::vector<std::uint8_t> has_keys;
    };

    /// x [rows, E] in place; query r's keys and values are rows [key_offsets[r], key_offsets[r + 1]) of
    /// kv [*, 2E] (keys in columns [0, E), values in [E, 2E)).
    void apply(float* x, std::size_t rows, const float* kv, std::span<const std::size_t> key_offsets, workspace& ws) const {
        const std::size_t E = embed;
        if (rows == 0) return;
        ws.qn.resize({rows, E});
        ws.qp.resize({rows, E});
        ws.ctx.resize({rows, E});
        ws.a.resize({rows, E});
        ws.has_keys.resize(rows);
        layer_norm_rows(norm_q, x, ws.qn.data(), rows);
        linear_rows(ws.qn.data(), E, rows, wq.data(), bq.data(), E, E, ws.qp.data(), E);
        for (std::size_t r = 0; r < rows; ++r) {
            const std::size_t k0 = key_offsets[r], n = key_offsets[r + 1] - k0;
            const float* base = kv + k0 * 2 * E;
            ws.has_keys[r] = attend(ws.qp.data() + r * E, E, 1, base, 2 * E, base + E, 2 * E, n, nullptr, heads, E / heads,
                                    ws.ctx.data() + r * E, E, ws.scores)
                                 ? 1
                                 : 0;
        }
        linear_rows(ws.ctx.data(), E, rows, attn.out_weight.data(), attn.out_bias.data(), E, E, ws.a.data(), E);
        for (std::size_t r = 0; r < rows; ++r)
            if (ws.has_keys[r])
                for (std::size_t e = 0; e < E; ++e) x[r * E + e] += ws.a[r * E + e];
        layer_norm_rows(norm_ff, x, ws.qn.data(), rows);
        ws.hidden.resize({rows, ffn_dim});
        linear_rows(ws.qn.data(), E, rows, ffn0.weight.data(), ffn0.bias.data(), ffn_dim, E, ws.hidden.data(), ffn_dim);
        apply_activation(activation::relu, ws.hidden.data(), rows * ffn_dim);
        linear_rows(ws.hidden.data(), ffn_dim, rows, ffn2.weight.data(), ffn2.bias.data(), E, ffn_dim, ws.a.data(), E);
        for (std::size_t i = 0; i < rows * E; ++i) x[i] += ws.a[i];
    }
};

/// An embedding MLP (in -> E -> E) evaluated as hidden = ReLU(LN(W1 f + b1)) per row; its last layer is
/// folded into whatever linear map consumes it (fused weights).
struct embedding {
    mlp m;
    tensor w1t;  // [in, E]: the first layer, transposed for row-wise evaluation

    embedding() = default;
    embedding(std::size_t in, std::size_t e) : m({in, e, e}) {}
    [[nodiscard]] std::size_t in() const noexcept { return m.in(); }
    [[nodiscard]] std::size_t hidden_dim() const noexcept { return m.layers[0].out; }
    void derive() {
        const linear& l = m.layers[0];
        w1t.resize({l.in, l.out});
        for (std::size_t o = 0; o < l.out; ++o)
            for (std::size_t i = 0; i < l.in; ++i) w1t[i * l.out + o] = l.weight[o * l.in + i];
    }
    /// h [hidden_dim] from features f [in].
    void hidden(const float* f, float* h) const {
        const std::size_t E = hidden_dim(), n = in();
        const float* b = m.layers[0].bias.data();
        for (std::size_t e = 0; e < E; ++e) h[e] = b[e];
        for (std::size_t k = 0; k < n; ++k) {
            const float fk = f[k];
            const float* w = w1t.data() + k * E;
            for (std::size_t e = 0; e < E; ++e) h[e] += fk * w[e];
        }
        layer_norm_rows(m.norms[0], h, h, 1);
        for (std::size_t e = 0; e < E; ++e) h[e] = std::max(h[e], 0.0f);
    }
    /// fused = P W2 and fused_bias = P b2 + pb for a projection P [rows, E] (row-major) with bias pb
    /// (may be null), W2, b2 this MLP's last layer: P (W2 h + b2) + pb = fused h + fused_bias.
    void fuse(const float* P, const float* pb, std::size_t rows, tensor& fused, tensor& fused_bias) const {
        const linear& l2 = m.layers[1];
        const std::size_t E = l2.in, O = l2.out;
        fused.resize({rows, E});
        fused_bias.resize({rows});
        std::vector<double> acc(E);
        for (std::size_t r = 0; r < rows; ++r) {
            std::fill(acc.begin(), acc.end(), 0.0);
            double bsum = pb ? pb[r] : 0.0;
            for (std::size_t o = 0; o < O; ++o) {
                const double p = P[r * O + o];
                const float* w = l2.weight.data() + o * E;
                for (std::size_t e = 0; e < E; ++e) acc[e] += p * w[e];
                bsum += p * l2.bias[o];
            }
            for (std::size_t e = 0; e < E; ++e) fused[r * E + e] = static_cast<float>(acc[e]);
            fused_bias[r] = static_cast<float>(bsum);
        }
    }
};

inline void rotate(float c, float s, float x, float y, float* out) noexcept {
    out[0] = c * x + s * y;
    out[1] = -s * x + c * y;
}

}  // namespace detail_pn

/// The proposal network (see the file comment): construct with a configuration, load weights, forward.
/// Not thread-safe itself (it keeps its workspaces); parallelism goes through the pool given to forward.
class proposal_net {
public:
    explicit proposal_net(proposal_net_config cfg = {}) : cfg_(std::move(cfg)) {
        cfg_.validate();
        const std::size_t E = cfg_.embed, H = cfg_.heads, f = cfg_.ffn_multiplier, T = cfg_.history_steps;
        aa_center_ = mlp({2, E, E});
        aa_neighbor_ = detail_pn::embedding(6, E);
        aa_ = detail_pn::cross_block(E, H, f, false);
        cls_token_.resize({E});
        pos_embed_.resize({T + 1, E});
        for (std::size_t l = 0; l < cfg_.temporal_layers; ++l) temporal_.emplace_back(E, H, f * E, true, activation::relu);
        temporal_norm_ = layer_norm(E);
        al_lane_ = detail_pn::embedding(4, E);
        al_ = detail_pn::cross_block(E, H, f, false);
        if (cfg_.route_embedding) {
            route_embed_ = mlp({3, E, E});
            route_attn_ = multihead_attention(E, H);
            route_fuse_ = mlp({2 * E, E, E});
        }
        global_edge_ = detail_pn::embedding(4, E);
        for (std::size_t l = 0; l < cfg_.global_layers; ++l) global_.emplace_back(E, H, f, true);
        global_norm_ = layer_norm(E);
        mode_proj_ = linear(E, cfg_.modes * E);
        traj_head_ = mlp({2 * E, E, 2 * cfg_.future_steps});
        score_head_ = mlp({2 * E, E, 1});
    }

    /// Reads a weight file whose metadata holds the configuration (as written by tools/nn) and loads it.
    [[nodiscard]] static proposal_net from_file(const std::filesystem::path& path) {
        const safetensors_file f = safetensors_file::read(path);
        proposal_net net(proposal_net_config::from_metadata(f.metadata(), f.name()));
        net.load(f);
        return net;
    }

    [[nodiscard]] const proposal_net_config& config() const noexcept { return cfg_; }
    [[nodiscard]] bool loaded() const noexcept { return loaded_; }
    /// Sizes of the last forward pass.
    [[nodiscard]] const proposal_net_stats& last_stats() const noexcept { return stats_; }

    /// Loads every parameter (hype::parse_error naming a missing tensor or one of the wrong shape or
    /// dtype) and rejects files with tensors the architecture does not have.
    void load(const safetensors_file& f) {
        loaded_ = false;
        auto fn = [&](const std::string& name, tensor& t, const shape& s, detail_pn::kind, std::size_t) { f.load_into(name, t, s); };
        visit_all(fn);
        f.require_all_used();
        derive();
    }

    /// Writes every parameter under its state_dict name, with the configuration as metadata, so that
    /// from_file() (and PyTorch's load_state_dict through tools/nn/safetensors_io.py) reads it back.
    /// Throws hype::invalid_argument without weights or if the file cannot be written.
    void save(const std::filesystem::path& path) const {
        if (!loaded_) throw invalid_argument("proposal_net: no weights to save (load() or init_random() first)");
        std::map<std::string, const tensor*> refs;
        auto fn = [&](const std::string& name, tensor& t, const shape&, detail_pn::kind, std::size_t) { refs.emplace(name, &t); };
        // visit_all only hands out the parameters; this visitor reads them.
        const_cast<proposal_net&>(*this).visit_all(fn);
        write_safetensors(path, refs, cfg_.metadata());
    }

    /// Untrained weights, deterministic in `seed` (for tests and benchmarks): linear layers uniform in
    /// +-1/sqrt(fan_in) (PyTorch's default bound), LayerNorms (1, 0), tokens normal with sd 0.02.
    void init_random(std::uint64_t seed) {
        rng g(seed);
        auto fn = [&](const std::string&, tensor& t, const shape& s, detail_pn::kind k, std::size_t fan_in) {
            t.resize(s);
            const double bound = 1.0 / std::sqrt(static_cast<double>(std::max<std::size_t>(1, fan_in)));
            for (float& v : t.values()) {
                switch (k) {
                    case detail_pn::kind::weight:
                    case detail_pn::kind::bias: v = static_cast<float>(g.uniform(-bound, bound)); break;
                    case detail_pn::kind::norm_weight: v = 1.0f; break;
                    case detail_pn::kind::norm_bias: v = 0.0f; break;
                    case detail_pn::kind::token: v = static_cast<float>(0.02 * g.normal()); break;
                }
            }
        };
        visit_all(fn);
        derive();
    }

    /// Runs the network. Throws hype::invalid_argument without weights, for arrays whose sizes do not
    /// match `in.agents`, `in.lane_segments` and the configuration, an ego (agent 0) not observed at the
    /// current step, or a NaN or infinite value among the observed positions and headings, the lanes or
    /// the route. `pool` (optional) splits the agents over its threads.
    void forward(const proposal_net_input& in, proposal_net_output& out, thread_pool* pool = nullptr) {
        if (!loaded_) throw invalid_argument("proposal_net: no weights (load() or init_random() first)");
        prepare(in);
        const std::size_t E = cfg_.embed;
        // Local encoder, agents split over the threads by their work.
        const unsigned threads = pool ? pool->size() : 1u;
        if (ws_.size() < threads) ws_.resize(threads);
        local_.resize({n_, E});
        split(threads);
        if (threads > 1) {
            pool->parallel_for(threads, [this](std::size_t b, std::size_t e) {
                for (std::size_t s = b; s < e; ++s) encode_local(chunk_[s], chunk_[s + 1], ws_[s]);
            });
        } else {
            encode_local(0, present_.size(), ws_[0]);
        }
        // Route embedding of the ego.
        ego_.resize({1, E});
        std::copy(local_.data(), local_.data() + E, ego_.data());
        if (cfg_.route_embedding) {
            route_in_.resize({cfg_.route_waypoints, 3});
            std::copy(in.route.begin(), in.route.end(), route_in_.data());
            route_embed_.forward(route_in_, route_e_, tmp_);
            route_attn_.forward(ego_, route_e_, route_e_, {}, tmp2_);
            fuse_in_.resize({1, 2 * E});
            std::copy(ego_.data(), ego_.data() + E, fuse_in_.data());
            std::copy(tmp2_.data(), tmp2_.data() + E, fuse_in_.data() + E);
            route_fuse_.forward(fuse_in_, ego_, tmp_);
        }
        global_interaction(pool);
        decode(out);
    }

private:
    struct local_workspace {
        std::vector<std::size_t> queries;      // (agent, step) slots of this chunk's AA queries
        std::vector<std::size_t> key_offsets;  // per query: its rows of pair hidden / kv
        tensor feat, hidden, kv, x, tokens, cls;
        std::vector<std::size_t> seq_offsets;
        std::vector<std::size_t> lane_offsets;
        detail_pn::cross_block::workspace block;
        transformer_encoder_layer::workspace layer;
    };

    template <class Fn>
    void visit_all(Fn& fn) {
        using detail_pn::visit;
        visit(fn, "aa_center.", aa_center_);
        visit(fn, "aa_neighbor.", aa_neighbor_.m);
        aa_.visit_params(fn, "aa.");
        fn("temporal.cls_token", cls_token_, shape{cfg_.embed}, detail_pn::kind::token, cfg_.embed);
        fn("temporal.pos_embed", pos_embed_, shape{cfg_.history_steps + 1, cfg_.embed}, detail_pn::kind::token, cfg_.embed);
        for (std::size_t l = 0; l < temporal_.size(); ++l) visit(fn, "temporal.layers." + std::to_string(l) + ".", temporal_[l]);
        visit(fn, "temporal.norm.", temporal_norm_);
        visit(fn, "al_lane.", al_lane_.m);
        al_.visit_params(fn, "al.");
        if (cfg_.route_embedding) {
            visit(fn, "route_embed.", route_embed_);
            visit(fn, "route_attn.", route_attn_);
            visit(fn, "route_fuse.", route_fuse_);
        }
        visit(fn, "global_edge.", global_edge_.m);
        for (std::size_t l = 0; l < global_.size(); ++l) global_[l].visit_params(fn, "global_layers." + std::to_string(l) + ".");
        visit(fn, "global_norm.", global_norm_);
        visit(fn, "mode_proj.", mode_proj_);
        visit(fn, "traj_head.", traj_head_);
        visit(fn, "score_head.", score_head_);
    }

    void derive() {
        const std::size_t E = cfg_.embed;
        aa_.derive();
        al_.derive();
        aa_neighbor_.derive();
        al_lane_.derive();
        global_edge_.derive();
        for (auto& g : global_) g.derive();
        // Memory MLP last layers folded into the key/value projections.
        aa_neighbor_.fuse(aa_.wkv.data(), aa_.attn.in_proj_bias.data() + E, 2 * E, aa_kv_, aa_kv_bias_);
        al_lane_.fuse(al_.wkv.data(), al_.attn.in_proj_bias.data() + E, 2 * E, al_kv_, al_kv_bias_);
        global_kv_.resize(global_.size());
        global_kv_bias_.resize(global_.size());
        for (std::size_t l = 0; l < global_.size(); ++l)
            global_edge_.fuse(global_[l].wkv.data(), global_[l].attn.in_proj_bias.data() + E, 2 * E, global_kv_[l],
                              global_kv_bias_[l]);
        loaded_ = true;
    }

    // Validates the input and derives per-agent frames, displacements and neighbour lists.
    void prepare(const proposal_net_input& in) {
        const std::size_t T = cfg_.history_steps, T1 = T + 1, N = in.agents, M = in.lane_segments;
        if (N == 0) throw invalid_argument("proposal_net: no agents (agent 0 must be the ego)");
        if (in.positions.size() != N * T1 * 2 || in.headings.size() != N * T1 || in.valid.size() != N * T1)
            throw invalid_argument("proposal_net: positions, headings and valid must be [N, " + std::to_string(T1) +
                                   ", 2], [N, " + std::to_string(T1) + "], [N, " + std::to_string(T1) + "] for N = " +
                                   std::to_string(N));
        if (in.lanes.size() != M * 4) throw invalid_argument("proposal_net: lanes must be [M, 4] for M = " + std::to_string(M));
        if (cfg_.route_embedding && in.route.size() != cfg_.route_waypoints * 3)
            throw invalid_argument("proposal_net: route must be [" + std::to_string(cfg_.route_waypoints) + ", 3]");
        if (!in.valid[T]) throw invalid_argument("proposal_net: the ego (agent 0) must be observed at the current step");
        for (std::size_t i = 0; i < N * T1; ++i)
            if (in.valid[i] && !(std::isfinite(in.positions[2 * i]) && std::isfinite(in.positions[2 * i + 1]) &&
                                 std::isfinite(in.headings[i])))
                throw invalid_argument("proposal_net: agent " + std::to_string(i / T1) + " has a NaN or infinite position or heading at step " +
                                       std::to_string(i % T1));
        for (float v : in.lanes)
            if (!std::isfinite(v)) throw invalid_argument("proposal_net: a lane segment is NaN or infinite");
        if (cfg_.route_embedding)
            for (float v : in.route)
                if (!std::isfinite(v)) throw invalid_argument("proposal_net: a route waypoint is NaN or infinite");

        in_ = &in;
        n_ = N;
        m_ = M;
        const float r2 = static_cast<float>(cfg_.radius * cfg_.radius);
        cs_.resize(2 * N);
        disp_.resize(N * T * 2);
        dvalid_.resize(N * T);
        present_.clear();
        for (std::size_t i = 0; i < N; ++i) {
            const float h = in.headings[i * T1 + T];
            cs_[2 * i] = in.valid[i * T1 + T] ? std::cos(h) : 1.0f;
            cs_[2 * i + 1] = in.valid[i * T1 + T] ? std::sin(h) : 0.0f;
            if (in.valid[i * T1 + T]) present_.push_back(i);
            for (std::size_t t = 0; t < T; ++t) {
                const bool ok = in.valid[i * T1 + t] && in.valid[i * T1 + t + 1];
                dvalid_[i * T + t] = ok ? 1 : 0;
                const float* p = in.positions.data() + (i * T1 + t) * 2;
                disp_[(i * T + t) * 2] = ok ? p[2] - p[0] : 0.0f;
                disp_[(i * T + t) * 2 + 1] = ok ? p[3] - p[1] : 0.0f;
            }
        }
        // Agent-agent neighbours of every (present agent, existing step), and lanes in reach.
        nbr_.clear();
        nbr_offsets_.assign(N * T + 1, 0);
        lane_idx_.clear();
        lane_offsets_.assign(N + 1, 0);
        cost_.assign(N, 0);
        // Work estimates in units of E^2 multiply-adds: a key costs its 2E-wide projection, a step token
        // its query-side products and its temporal layers, an agent its CLS token and lane query.
        const std::size_t f = cfg_.ffn_multiplier, layer = cfg_.temporal_layers * (4 + 2 * f);
        const std::size_t per_key = 2, per_step = 3 + 2 * f + layer, per_agent = layer + 3 + 2 * f;
        for (std::size_t i = 0; i < N; ++i) {
            const bool here = in.valid[i * T1 + T] != 0;
            for (std::size_t t = 0; t < T; ++t) {
                nbr_offsets_[i * T + t] = nbr_.size();
                if (!here || !dvalid_[i * T + t]) continue;
                const float* pi = in.positions.data() + (i * T1 + t + 1) * 2;
                for (std::size_t j = 0; j < N; ++j) {
                    if (j == i || !dvalid_[j * T + t]) continue;
                    const float* pj = in.positions.data() + (j * T1 + t + 1) * 2;
                    const float dx = pj[0] - pi[0], dy = pj[1] - pi[1];
                    if (dx * dx + dy * dy <= r2) nbr_.push_back(static_cast<std::uint32_t>(j));
                }
                cost_[i] += per_step + per_key * (nbr_.size() - nbr_offsets_[i * T + t]);
            }
            lane_offsets_[i] = lane_idx_.size();
            if (!here) continue;
            const float* pc = in.positions.data() + (i * T1 + T) * 2;
            for (std::size_t m = 0; m < M; ++m) {
                const float dx = in.lanes[4 * m] - pc[0], dy = in.lanes[4 * m + 1] - pc[1];
                if (dx * dx + dy * dy <= r2) lane_idx_.push_back(static_cast<std::uint32_t>(m));
            }
            cost_[i] += per_agent + per_key * (lane_idx_.size() - lane_offsets_[i]);
        }
        nbr_offsets_[N * T] = nbr_.size();
        lane_offsets_[N] = lane_idx_.size();
        stats_.agents = present_.size();
        stats_.steps = 0;
        for (std::size_t i : present_)
            for (std::size_t t = 0; t < T; ++t) stats_.steps += dvalid_[i * T + t];
        stats_.agent_pairs = nbr_.size();
        stats_.lane_pairs = lane_idx_.size();
        stats_.global_pairs = present_.size() * (present_.size() - 1);
    }

    // chunk_[s], chunk_[s + 1]: the range of present_ for thread s, balanced by cost.
    void split(unsigned threads) {
        chunk_.assign(threads + 1, present_.size());
        chunk_[0] = 0;
        std::size_t total = 0;
        for (std::size_t i : present_) total += cost_[i];
        std::size_t acc = 0, s = 1;
        for (std::size_t k = 0; k < present_.size() && s < threads; ++k) {
            acc += cost_[present_[k]];
            while (s < threads && acc * threads >= total * s) chunk_[s++] = k + 1;
        }
    }

    // Steps 1-3 for present_[a0, a1): writes their local embeddings into local_.
    void encode_local(std::size_t a0, std::size_t a1, local_workspace& w) {
        if (a1 <= a0) return;
        const proposal_net_input& in = *in_;
        const std::size_t T = cfg_.history_steps, T1 = T + 1, E = cfg_.embed;
        // 1. agent-agent: queries and their neighbour pairs.
        w.queries.clear();
        w.key_offsets.clear();
        for (std::size_t a = a0; a < a1; ++a) {
            const std::size_t i = present_[a];
            for (std::size_t t = 0; t < T; ++t)
                if (dvalid_[i * T + t]) w.queries.push_back(i * T + t);
        }
        const std::size_t Q = w.queries.size();
        std::size_t P = 0;
        w.key_offsets.push_back(0);
        for (std::size_t q : w.queries) w.key_offsets.push_back(P += nbr_offsets_[q + 1] - nbr_offsets_[q]);
        w.hidden.resize({std::max<std::size_t>(P, 1), E});
        w.feat.resize({std::max<std::size_t>(Q, 1), E});
        for (std::size_t qi = 0; qi < Q; ++qi) {
            const std::size_t slot = w.queries[qi], i = slot / T, t = slot % T;
            const float c = cs_[2 * i], s = cs_[2 * i + 1], hi = in.headings[i * T1 + T];
            const float* pi = in.positions.data() + (i * T1 + t + 1) * 2;
            float f[6];
            std::size_t row = w.key_offsets[qi];
            for (std::size_t k = nbr_offsets_[slot]; k < nbr_offsets_[slot + 1]; ++k, ++row) {
                const std::size_t j = nbr_[k];
                const float* pj = in.positions.data() + (j * T1 + t + 1) * 2;
                detail_pn::rotate(c, s, disp_[(j * T + t) * 2], disp_[(j * T + t) * 2 + 1], f);
                detail_pn::rotate(c, s, pj[0] - pi[0], pj[1] - pi[1], f + 2);
                const float dth = in.headings[j * T1 + t + 1] - hi;
                f[4] = std::cos(dth);
                f[5] = std::sin(dth);
                aa_neighbor_.hidden(f, w.hidden.data() + row * E);
            }
            // The query's own centre embedding, first layer (into feat; second layer below).
            detail_pn::rotate(c, s, disp_[slot * 2], disp_[slot * 2 + 1], f);
            center_hidden(f, w.feat.data() + qi * E);
        }
        w.kv.resize({std::max<std::size_t>(P, 1), 2 * E});
        linear_rows(w.hidden.data(), E, P, aa_kv_.data(), aa_kv_bias_.data(), 2 * E, E, w.kv.data(), 2 * E);
        w.x.resize({std::max<std::size_t>(Q, 1), E});
        const linear& c2 = aa_center_.layers[1];
        linear_rows(w.feat.data(), E, Q, c2.weight.data(), c2.bias.data(), E, E, w.x.data(), E);
        aa_.apply(w.x.data(), Q, w.kv.data(), w.key_offsets, w.block);

        // 2. temporal: the existing steps of each agent, then its CLS token.
        const std::size_t A = a1 - a0;
        w.tokens.resize({Q + A, E});
        w.seq_offsets.assign(1, 0);
        std::size_t row = 0, qi = 0;
        for (std::size_t a = a0; a < a1; ++a) {
            const std::size_t i = present_[a];
            for (; qi < Q && w.queries[qi] / T == i; ++qi, ++row) {
                const std::size_t t = w.queries[qi] % T;
                for (std::size_t e = 0; e < E; ++e) w.tokens[row * E + e] = w.x[qi * E + e] + pos_embed_[t * E + e];
            }
            for (std::size_t e = 0; e < E; ++e) w.tokens[row * E + e] = cls_token_[e] + pos_embed_[T * E + e];
            ++row;
            w.seq_offsets.push_back(row);
        }
        for (std::size_t l = 0; l + 1 < temporal_.size(); ++l) temporal_[l].forward_ragged(w.tokens, w.seq_offsets, {}, w.layer);
        temporal_.back().forward_last_ragged(w.tokens, w.seq_offsets, {}, w.cls, w.layer);
        layer_norm_rows(temporal_norm_, w.cls.data(), w.cls.data(), A);

        // 3. agent-lane.
        std::size_t PL = 0;
        w.lane_offsets.assign(1, 0);
        for (std::size_t a = a0; a < a1; ++a) {
            const std::size_t i = present_[a];
            w.lane_offsets.push_back(PL += lane_offsets_[i + 1] - lane_offsets_[i]);
        }
        w.hidden.resize({std::max<std::size_t>(PL, 1), E});
        for (std::size_t a = a0; a < a1; ++a) {
            const std::size_t i = present_[a];
            const float c = cs_[2 * i], s = cs_[2 * i + 1];
            const float* pc = in.positions.data() + (i * T1 + T) * 2;
            std::size_t r = w.lane_offsets[a - a0];
            for (std::size_t k = lane_offsets_[i]; k < lane_offsets_[i + 1]; ++k, ++r) {
                const float* l = in.lanes.data() + 4 * lane_idx_[k];
                float f[4];
                detail_pn::rotate(c, s, l[2] - l[0], l[3] - l[1], f);
                detail_pn::rotate(c, s, l[0] - pc[0], l[1] - pc[1], f + 2);
                al_lane_.hidden(f, w.hidden.data() + r * E);
            }
        }
        w.kv.resize({std::max<std::size_t>(PL, 1), 2 * E});
        linear_rows(w.hidden.data(), E, PL, al_kv_.data(), al_kv_bias_.data(), 2 * E, E, w.kv.data(), 2 * E);
        al_.apply(w.cls.data(), A, w.kv.data(), w.lane_offsets, w.block);
        for (std::size_t a = a0; a < a1; ++a)
            std::copy(w.cls.data() + (a - a0) * E, w.cls.data() + (a - a0 + 1) * E, local_.data() + present_[a] * E);
    }

    // The first layer (+ LayerNorm, ReLU) of aa_center for one displacement.
    void center_hidden(const float* f, float* h) const {
        const linear& l = aa_center_.layers[0];
        const std::size_t E = l.out;
        for (std::size_t e = 0; e < E; ++e) h[e] = l.bias[e] + l.weight[2 * e] * f[0] + l.weight[2 * e + 1] * f[1];
        layer_norm_rows(aa_center_.norms[0], h, h, 1);
        for (std::size_t e = 0; e < E; ++e) h[e] = std::max(h[e], 0.0f);
    }

    // Step 5 among the present agents (row 0 = the ego, starting from F'_ego); g into g_.
    void global_interaction(thread_pool* pool) {
        const proposal_net_input& in = *in_;
        const std::size_t T = cfg_.history_steps, T1 = T + 1, E = cfg_.embed, Np = present_.size(), nb = Np - 1;
        h_.resize({Np, E});
        std::copy(ego_.data(), ego_.data() + E, h_.data());
        for (std::size_t k = 1; k < Np; ++k)
            std::copy(local_.data() + present_[k] * E, local_.data() + (present_[k] + 1) * E, h_.data() + k * E);
        // Edge hidden features, query-major: row k * nb + (index of j among the others).
        const std::size_t P = Np * nb;
        ghidden_.resize({std::max<std::size_t>(P, 1), E});
        gj_.resize(P);
        for (std::size_t a = 0; a < Np; ++a) {
            const std::size_t i = present_[a];
            const float c = cs_[2 * i], s = cs_[2 * i + 1], hi = in.headings[i * T1 + T];
            const float* pi = in.positions.data() + (i * T1 + T) * 2;
            std::size_t r = a * nb;
            for (std::size_t b = 0; b < Np; ++b) {
                if (b == a) continue;
                const std::size_t j = present_[b];
                const float* pj = in.positions.data() + (j * T1 + T) * 2;
                float f[4];
                detail_pn::rotate(c, s, pj[0] - pi[0], pj[1] - pi[1], f);
                const float dth = in.headings[j * T1 + T] - hi;
                f[2] = std::cos(dth);
                f[3] = std::sin(dth);
                global_edge_.hidden(f, ghidden_.data() + r * E);
                gj_[r++] = b;
            }
        }
        goffsets_.resize(Np + 1);
        for (std::size_t a = 0; a <= Np; ++a) goffsets_[a] = a * nb;
        for (std::size_t l = 0; l < global_.size(); ++l) {
            const auto& blk = global_[l];
            const bool last = l + 1 == global_.size();
            const std::size_t rows = last ? 1 : Np, pairs = rows * nb;
            gnorm_.resize({Np, E});
            layer_norm_rows(blk.norm_m, h_.data(), gnorm_.data(), Np);
            gnode_.resize({Np, 2 * E});
            linear_rows(gnorm_.data(), E, Np, blk.wkv.data(), nullptr, 2 * E, E, gnode_.data(), 2 * E);
            gkv_.resize({std::max<std::size_t>(pairs, 1), 2 * E});
            const tensor& W = global_kv_[l];
            const tensor& bias = global_kv_bias_[l];
            auto run = [&](std::size_t r0, std::size_t r1) {
                linear_rows(ghidden_.data() + r0 * E, E, r1 - r0, W.data(), bias.data(), 2 * E, E, gkv_.data() + r0 * 2 * E, 2 * E);
                for (std::size_t r = r0; r < r1; ++r) {
                    float* dst = gkv_.data() + r * 2 * E;
                    const float* node = gnode_.data() + gj_[r] * 2 * E;
                    for (std::size_t e = 0; e < 2 * E; ++e) dst[e] += node[e];
                }
            };
            if (pool && pool->size() > 1 && pairs >= 64)
                pool->parallel_for(pairs, run);
            else
                run(0, pairs);
            blk.apply(h_.data(), rows, gkv_.data(), std::span<const std::size_t>(goffsets_.data(), rows + 1), gblock_);
        }
        g_.resize({1, E});
        layer_norm_rows(global_norm_, h_.data(), g_.data(), 1);
    }

    // Step 6.
    void decode(proposal_net_output& out) {
        const std::size_t E = cfg_.embed, K = cfg_.modes, F = cfg_.future_steps;
        mode_proj_.forward(g_, modes_);
        z_.resize({K, 2 * E});
        for (std::size_t k = 0; k < K; ++k) {
            std::copy(ego_.data(), ego_.data() + E, z_.data() + k * 2 * E);
            std::copy(modes_.data() + k * E, modes_.data() + (k + 1) * E, z_.data() + k * 2 * E + E);
        }
        traj_head_.forward(z_, traj_, tmp_);
        score_head_.forward(z_, logit_, tmp_);
        out.positions.resize(K * F * 2);
        out.logits.resize(K);
        out.scores.resize(K);
        for (std::size_t k = 0; k < K; ++k) {
            float x = 0.0f, y = 0.0f;
            for (std::size_t t = 0; t < F; ++t) {
                x += traj_[k * 2 * F + 2 * t];
                y += traj_[k * 2 * F + 2 * t + 1];
                out.positions[(k * F + t) * 2] = x;
                out.positions[(k * F + t) * 2 + 1] = y;
            }
            out.logits[k] = logit_[k];
        }
        const float mx = *std::max_element(out.logits.begin(), out.logits.end());
        double sum = 0.0;
        for (std::size_t k = 0; k < K; ++k) sum += std::exp(static_cast<double>(out.logits[k] - mx));
        for (std::size_t k = 0; k < K; ++k) out.scores[k] = static_cast<float>(std::exp(static_cast<double>(out.logits[k] - mx)) / sum);
    }

    proposal_net_config cfg_;
    bool loaded_ = false;
    // Parameters.
    mlp aa_center_;
    detail_pn::embedding aa_neighbor_, al_lane_, global_edge_;
    detail_pn::cross_block aa_, al_;
    tensor cls_token_, pos_embed_;
    std::vector<transformer_encoder_layer> temporal_;
    layer_norm temporal_norm_, global_norm_;
    mlp route_embed_, route_fuse_;
    multihead_attention route_attn_;
    std::vector<detail_pn::cross_block> global_;
    linear mode_proj_;
    mlp traj_head_, score_head_;
    // Derived (fused) weights.
    tensor aa_kv_, aa_kv_bias_, al_kv_, al_kv_bias_;
    std::vector<tensor> global_kv_, global_kv_bias_;
    // Per-call state and workspaces (kept between calls).
    const proposal_net_input* in_ = nullptr;
    proposal_net_stats stats_;
    std::size_t n_ = 0, m_ = 0;
    std::vector<float> cs_, disp_;
    std::vector<std::uint8_t> dvalid_;
    std::vector<std::size_t> present_, cost_, chunk_, nbr_offsets_, lane_offsets_, gj_, goffsets_;
    std::vector<std::uint32_t> nbr_, lane_idx_;
    std::vector<local_workspace> ws_;
    tensor local_, ego_, route_in_, route_e_, fuse_in_, tmp_, tmp2_, h_, ghidden_, gnorm_, gnode_, gkv_, g_, modes_, z_,
        traj_, logit_;
    detail_pn::cross_block::workspace gblock_;
};

}  // namespace hype::nn

namespace hype {

/// How proposal_net_model builds the network's input from a planning case.
struct proposal_net_model_params {
    std::size_t max_agents = 50;         ///< agents given to the network, the ego included (nearest first)
    std::size_t max_lane_segments = 100; ///< lane segments (nearest start point first) within the radius of the ego
    double lane_segment_length = 5.0;    ///< m: longer pieces of a centerline are split evenly
    double route_spacing = 2.5;          ///< m between consecutive route waypoints
    double dt = 0.1;                     ///< s between the network's future steps
    unsigned threads = 1;                ///< threads of the network's forward pass

    void validate() const {
        detail::require(max_agents >= 1, "proposal_net_model_params.max_agents must be at least 1 (the ego)");
        detail::require_positive(lane_segment_length, "proposal_net_model_params.lane_segment_length");
        detail::require_positive(route_spacing, "proposal_net_model_params.route_spacing");
        detail::require_positive(dt, "proposal_net_model_params.dt");
        detail::require(threads >= 1 && threads <= 256, "proposal_net_model_params.threads must be in [1, 256]");
    }
};

/// The proposal network as a hype::ProposalModel. propose(c, r, k) builds the input in the ego frame of
/// c: agent 0 is the ego with its logged history (the last T + 1 states of c.history; missing older
/// steps unobserved); then the other agents present at the current step, nearest first (ties: lower
/// id), at most max_agents - 1, with their states over the same steps; the lane centerline segments of
/// the map whose start point lies within the network's radius of the ego, nearest first, at most
/// max_lane_segments; and L route waypoints every route_spacing metres along r from the ego's projection
/// onto it (clamped at its end; a straight line along the ego's heading if r is empty). It returns the
/// k most likely of the K trajectories (best first) as proposals in the ego frame with F + 1 states:
/// states[0] is the ego at the origin, the rest come from the predicted positions through
/// hype::states_from_positions with the ego's current speed; scores are the softmax of the logits over
/// the k returned. Throws hype::invalid_argument for k = 0 or k > K, an empty case, or NaN states.
class proposal_net_model {
public:
    explicit proposal_net_model(nn::proposal_net net, proposal_net_model_params p = {})
        : net_(std::move(net)), p_(p) {
        p_.validate();
        if (!net_.loaded()) throw invalid_argument("proposal_net_model: the network has no weights");
        if (p_.threads > 1) pool_ = std::make_unique<nn::thread_pool>(p_.threads);
    }

    [[nodiscard]] const nn::proposal_net& network() const noexcept { return net_; }
    [[nodiscard]] const proposal_net_model_params& params() const noexcept { return p_; }
    /// The input of the last call (for inspection).
    [[nodiscard]] const nn::proposal_net_input& last_input() const noexcept { return in_; }

    [[nodiscard]] std::vector<proposal> propose(const planning_case& c, const route& r, std::size_t k) {
        const auto& cfg = net_.config();
        if (k == 0 || k > cfg.modes)
            throw invalid_argument("proposal_net_model: k must be in [1, " + std::to_string(cfg.modes) + "], got " + std::to_string(k));
        if (!c.source || c.history.empty()) throw invalid_argument("proposal_net_model: empty planning case");
        for (const agent_state& s : c.history)
            if (!(std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.heading) && std::isfinite(s.speed)))
                throw invalid_argument("proposal_net_model: the ego history has a NaN or infinite state");
        build_input(c, r);
        net_.forward(in_, out_, pool_.get());

        order_.resize(cfg.modes);
        std::iota(order_.begin(), order_.end(), std::size_t{0});
        std::stable_sort(order_.begin(), order_.end(), [&](std::size_t a, std::size_t b) { return out_.logits[a] > out_.logits[b]; });
        const agent_state& e = c.current();
        const ego_state start{0.0, 0.0, 0.0, std::max(0.0, e.speed), e.has_accel ? e.accel : 0.0, 0.0};
        const std::size_t F = cfg.future_steps;
        double zsum = 0.0;
        const double top = out_.logits[order_[0]];
        for (std::size_t i = 0; i < k; ++i) zsum += std::exp(out_.logits[order_[i]] - top);
        std::vector<proposal> props(k);
        std::vector<pose2> positions(F + 1);
        for (std::size_t i = 0; i < k; ++i) {
            const std::size_t m = order_[i];
            positions[0] = {0.0, 0.0, 0.0};
            for (std::size_t t = 0; t < F; ++t)
                positions[t + 1] = {out_.positions[(m * F + t) * 2], out_.positions[(m * F + t) * 2 + 1], 0.0};
            props[i].traj.dt = p_.dt;
            props[i].traj.states = states_from_positions(positions, start, p_.dt);
            props[i].score = std::exp(out_.logits[m] - top) / zsum;
            props[i].label = "proposal net, mode " + std::to_string(m);
        }
        return props;
    }

private:
    void build_input(const planning_case& c, const route& r) {
        const auto& cfg = net_.config();
        const std::size_t T = cfg.history_steps, T1 = T + 1;
        const scene& sc = *c.source;
        const frame2& fr = c.ego_frame;
        const agent_state& e = c.current();
        const double r2 = cfg.radius * cfg.radius;
        // Agents: the ego, then the others present now, nearest first.
        others_.clear();
        for (std::size_t idx : c.others) {
            const agent& a = sc.agents[idx];
            const agent_state* st = a.state_at(c.step);
            if (!st) continue;
            others_.push_back({std::hypot(st->x - e.x, st->y - e.y), a.id, idx});
        }
        std::sort(others_.begin(), others_.end(), [](const near_agent& a, const near_agent& b) {
            return a.distance < b.distance || (a.distance == b.distance && a.id < b.id);
        });
        if (others_.size() > p_.max_agents - 1) others_.resize(p_.max_agents - 1);
        // Lane segments near the ego.
        segments_.clear();
        for (std::size_t li = 0; li < sc.map.size(); ++li) {
            const lane& l = sc.map[li];
            if (l.box.empty() || box_distance(l.box, e.position()) > cfg.radius) continue;
            for (std::size_t k = 0; k + 1 < l.center.size(); ++k) {
                const vec2 a = l.center[k], b = l.center[k + 1];
                const double len = (b - a).norm();
                if (len < 1e-6) continue;
                const std::size_t pieces = static_cast<std::size_t>(std::ceil(len / p_.lane_segment_length));
                for (std::size_t q = 0; q < pieces; ++q) {
                    const vec2 s0 = a + (b - a) * (static_cast<double>(q) / static_cast<double>(pieces));
                    const vec2 s1 = a + (b - a) * (static_cast<double>(q + 1) / static_cast<double>(pieces));
                    const vec2 ls = fr.to_local(s0);
                    const double d2 = ls.squaredNorm();
                    if (d2 > r2) continue;
                    segments_.push_back({d2, ls, fr.to_local(s1)});
                }
            }
        }
        std::stable_sort(segments_.begin(), segments_.end(), [](const segment& a, const segment& b) { return a.d2 < b.d2; });
        if (segments_.size() > p_.max_lane_segments) segments_.resize(p_.max_lane_segments);

        in_.resize(cfg, 1 + others_.size(), segments_.size());
        // The ego: its logged history, newest last.
        const std::size_t nh = std::min(c.history.size(), T1);
        for (std::size_t k = 0; k < nh; ++k) put_state(0, T1 - nh + k, fr, c.history[c.history.size() - nh + k]);
        for (std::size_t n = 0; n < others_.size(); ++n) {
            const agent& a = sc.agents[others_[n].index];
            for (std::size_t t = 0; t < T1; ++t) {
                const agent_state* st = a.state_at(c.step - static_cast<int>(T - t));
                if (st) put_state(1 + n, t, fr, *st);
            }
        }
        for (std::size_t m = 0; m < segments_.size(); ++m) {
            in_.lanes[4 * m] = static_cast<float>(segments_[m].a.x());
            in_.lanes[4 * m + 1] = static_cast<float>(segments_[m].a.y());
            in_.lanes[4 * m + 2] = static_cast<float>(segments_[m].b.x());
            in_.lanes[4 * m + 3] = static_cast<float>(segments_[m].b.y());
        }
        if (cfg.route_embedding) {
            const double s0 = r.empty() ? 0.0 : r.project(e.position()).s;
            for (std::size_t k = 0; k < cfg.route_waypoints; ++k) {
                const double s = static_cast<double>(k) * p_.route_spacing;
                const pose2 w = r.empty() ? pose2{s, 0.0, 0.0} : fr.to_local(r.at(s0 + s));
                in_.route[3 * k] = static_cast<float>(w.x);
                in_.route[3 * k + 1] = static_cast<float>(w.y);
                in_.route[3 * k + 2] = static_cast<float>(wrap_angle(w.heading));
            }
        }
    }
    void put_state(std::size_t n, std::size_t t, const frame2& fr, const agent_state& s) {
        const std::size_t T1 = net_.config().history_steps + 1;
        const pose2 p = fr.to_local(s.pose());
        in_.positions[(n * T1 + t) * 2] = static_cast<float>(p.x);
        in_.positions[(n * T1 + t) * 2 + 1] = static_cast<float>(p.y);
        in_.headings[n * T1 + t] = static_cast<float>(p.heading);
        in_.valid[n * T1 + t] = 1;
    }
    static double box_distance(const aabb& b, const vec2& p) noexcept {
        const double dx = std::max({b.min.x() - p.x(), 0.0, p.x() - b.max.x()});
        const double dy = std::max({b.min.y() - p.y(), 0.0, p.y() - b.max.y()});
        return std::hypot(dx, dy);
    }

    struct near_agent {
        double distance;
        std::int64_t id;
        std::size_t index;
    };
    struct segment {
        double d2;
        vec2 a, b;
    };

    nn::proposal_net net_;
    proposal_net_model_params p_;
    std::unique_ptr<nn::thread_pool> pool_;
    nn::proposal_net_input in_;
    nn::proposal_net_output out_;
    std::vector<near_agent> others_;
    std::vector<segment> segments_;
    std::vector<std::size_t> order_;
};

static_assert(ProposalModel<proposal_net_model>);

}  // namespace hype
