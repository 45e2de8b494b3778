#pragma once
/// \file
/// The ego proposal network of HYPE: a HiVT-style vectorized scene encoder with the paper's route
/// embedding and a multimodal decoder, in inference, computing the function of the PyTorch reference
/// tools/nn/proposal_net.py from its state_dict() (safetensors). Its configuration, input and output
/// are in proposal_net_config.hpp; hype::proposal_net_model (hype/models/proposal_net_model.hpp) makes
/// it a hype::ProposalModel.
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
///      With velocity_prior (hype's extension) each displacement's x gains in.ego_step, the ego's speed
///      times the step duration: a zero head predicts constant velocity along the ego's heading, and the
///      network learns the deviations from it.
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
/// Agents are split over the threads of an optional hype::thread_pool; results do not depend on the
/// number of threads beyond float rounding of the matrix products.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/rng.hpp"
#include "hype/core/thread_pool.hpp"
#include "hype/nn/dense.hpp"
#include "hype/nn/proposal_net_blocks.hpp"
#include "hype/nn/proposal_net_config.hpp"
#include "hype/nn/safetensors.hpp"
#include "hype/nn/tensor.hpp"
#include "hype/nn/transformer.hpp"

namespace hype::nn {

/// The pool the network splits its agents over (hype::thread_pool, also known by this name).
using ::hype::thread_pool;


/// The proposal network (see the file comment): construct with a configuration, load weights, forward.
/// Not thread-safe itself (it keeps its workspaces); parallelism goes through the pool given to forward.
class proposal_net {
public:
    explicit proposal_net(proposal_net_config cfg = {}) : cfg_(std::move(cfg)) {
        cfg_.validate();
        const std::size_t E = cfg_.embed, H = cfg_.heads, f = cfg_.ffn_multiplier, T = cfg_.history_steps;
        aa_center_ = mlp({2, E, E});
        aa_neighbor_ = proposal_net_detail::embedding(6, E);
        aa_ = proposal_net_detail::cross_block(E, H, f, false);
        cls_token_.resize({E});
        pos_embed_.resize({T + 1, E});
        for (std::size_t l = 0; l < cfg_.temporal_layers; ++l) temporal_.emplace_back(E, H, f * E, true, activation::relu);
        temporal_norm_ = layer_norm(E);
        al_lane_ = proposal_net_detail::embedding(4, E);
        al_ = proposal_net_detail::cross_block(E, H, f, false);
        if (cfg_.route_embedding) {
            route_embed_ = mlp({3, E, E});
            route_attn_ = multihead_attention(E, H);
            route_fuse_ = mlp({2 * E, E, E});
        }
        global_edge_ = proposal_net_detail::embedding(4, E);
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
        load_params(*this, f, "");
        f.require_all_used();
        derive();
    }

    /// Writes every parameter under its state_dict name, with the configuration as metadata, so that
    /// from_file() (and PyTorch's load_state_dict through tools/nn/safetensors_io.py) reads it back.
    /// Throws hype::invalid_argument without weights or if the file cannot be written.
    void save(const std::filesystem::path& path) const {
        if (!loaded_) throw invalid_argument("proposal_net: no weights to save (load() or init_random() first)");
        std::map<std::string, const tensor*> refs;
        // visit_params only hands out the parameters; this visitor reads them.
        const_cast<proposal_net&>(*this).visit_params(
            [&](const std::string& name, tensor& t, const shape&, param_kind, std::size_t) { refs.emplace(name, &t); });
        write_safetensors(path, refs, cfg_.metadata());
    }

    /// Untrained weights, deterministic in `seed` (for tests and benchmarks): linear layers uniform in
    /// +-1/sqrt(fan_in) (PyTorch's default bound), LayerNorms (1, 0), tokens normal with sd 0.02.
    void init_random(std::uint64_t seed) {
        rng g(seed);
        auto fn = [&](const std::string&, tensor& t, const shape& s, param_kind k, std::size_t fan_in) {
            t.resize(s);
            const double bound = 1.0 / std::sqrt(static_cast<double>(std::max<std::size_t>(1, fan_in)));
            for (float& v : t.values()) {
                switch (k) {
                    case param_kind::weight:
                    case param_kind::bias: v = static_cast<float>(g.uniform(-bound, bound)); break;
                    case param_kind::norm_weight: v = 1.0f; break;
                    case param_kind::norm_bias: v = 0.0f; break;
                    case param_kind::token: v = static_cast<float>(0.02 * g.normal()); break;
                }
            }
        };
        visit_params(fn);
        derive();
    }

    /// Every parameter, in the order of the state_dict: fn(name, tensor, shape, param_kind, fan_in) with
    /// the names of the file comment under `prefix` (used by load, save and init_random).
    template <class Fn>
    void visit_params(Fn&& fn, const std::string& p = "") {
        aa_center_.visit_params(fn, p + "aa_center.");
        aa_neighbor_.m.visit_params(fn, p + "aa_neighbor.");
        aa_.visit_params(fn, p + "aa.");
        fn(p + "temporal.cls_token", cls_token_, shape{cfg_.embed}, param_kind::token, cfg_.embed);
        fn(p + "temporal.pos_embed", pos_embed_, shape{cfg_.history_steps + 1, cfg_.embed}, param_kind::token, cfg_.embed);
        for (std::size_t l = 0; l < temporal_.size(); ++l) temporal_[l].visit_params(fn, p + "temporal.layers." + std::to_string(l) + ".");
        temporal_norm_.visit_params(fn, p + "temporal.norm.");
        al_lane_.m.visit_params(fn, p + "al_lane.");
        al_.visit_params(fn, p + "al.");
        if (cfg_.route_embedding) {
            route_embed_.visit_params(fn, p + "route_embed.");
            route_attn_.visit_params(fn, p + "route_attn.");
            route_fuse_.visit_params(fn, p + "route_fuse.");
        }
        global_edge_.m.visit_params(fn, p + "global_edge.");
        for (std::size_t l = 0; l < global_.size(); ++l) global_[l].visit_params(fn, p + "global_layers." + std::to_string(l) + ".");
        global_norm_.visit_params(fn, p + "global_norm.");
        mode_proj_.visit_params(fn, p + "mode_proj.");
        traj_head_.visit_params(fn, p + "traj_head.");
        score_head_.visit_params(fn, p + "score_head.");
    }

    /// Runs the network. Throws hype::invalid_argument without weights, for arrays whose sizes do not
    /// match `in.agents`, `in.lane_segments` and the configuration, an ego (agent 0) not observed at the
    /// current step, or a NaN or infinite value among the observed positions and headings, the lanes or
    /// the route. `pool` (optional) splits the agents over its threads. Keeps no pointer or reference to
    /// `in`, `out` or `pool` past the call (only copies of sizes, in last_stats()).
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
            const auto chunks = [this, &in](std::size_t b, std::size_t e) {
                for (std::size_t s = b; s < e; ++s) encode_local(in, chunk_[s], chunk_[s + 1], ws_[s]);
            };
            // A callable of one reference: std::function keeps it without allocating (thread_pool.hpp).
            pool->parallel_for(threads, [&chunks](std::size_t b, std::size_t e) { chunks(b, e); });
        } else {
            encode_local(in, 0, present_.size(), ws_[0]);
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
        global_interaction(in, pool);
        decode(in, out);
    }

private:
    struct local_workspace {
        std::vector<std::size_t> queries;      // (agent, step) slots of this chunk's AA queries
        std::vector<std::size_t> key_offsets;  // per query: its rows of pair hidden / kv
        tensor feat, hidden, kv, x, tokens, cls;
        std::vector<std::size_t> seq_offsets;
        std::vector<std::size_t> lane_offsets;
        proposal_net_detail::cross_block::workspace block;
        transformer_encoder_layer::workspace layer;
    };

    void derive() {
        const std::size_t E = cfg_.embed;
        aa_neighbor_.derive();
        al_lane_.derive();
        global_edge_.derive();
        // Memory MLP last layers folded into the key/value projections.
        aa_neighbor_.fuse(aa_.kv_weight(), aa_.kv_bias(), 2 * E, aa_kv_, aa_kv_bias_);
        al_lane_.fuse(al_.kv_weight(), al_.kv_bias(), 2 * E, al_kv_, al_kv_bias_);
        global_kv_.resize(global_.size());
        global_kv_bias_.resize(global_.size());
        for (std::size_t l = 0; l < global_.size(); ++l)
            global_edge_.fuse(global_[l].kv_weight(), global_[l].kv_bias(), 2 * E, global_kv_[l], global_kv_bias_[l]);
        loaded_ = true;
    }

    // Validates the input and derives per-agent frames, displacements and neighbour lists. Keeps no
    // reference to `in`: the later steps of forward() take it as an argument.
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
        if (cfg_.velocity_prior && !std::isfinite(in.ego_step))
            throw invalid_argument("proposal_net: the ego's step (the velocity prior's input) is NaN or infinite");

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
    void encode_local(const proposal_net_input& in, std::size_t a0, std::size_t a1, local_workspace& w) {
        if (a1 <= a0) return;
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
                proposal_net_detail::rotate(c, s, disp_[(j * T + t) * 2], disp_[(j * T + t) * 2 + 1], f);
                proposal_net_detail::rotate(c, s, pj[0] - pi[0], pj[1] - pi[1], f + 2);
                const float dth = in.headings[j * T1 + t + 1] - hi;
                f[4] = std::cos(dth);
                f[5] = std::sin(dth);
                aa_neighbor_.hidden(f, w.hidden.data() + row * E);
            }
            // The query's own center embedding, first layer (into feat; second layer below).
            proposal_net_detail::rotate(c, s, disp_[slot * 2], disp_[slot * 2 + 1], f);
            center_hidden(f, w.feat.data() + qi * E);
        }
        w.kv.resize({std::max<std::size_t>(P, 1), 2 * E});
        linear_rows(w.hidden.data(), E, P, aa_kv_.data(), aa_kv_bias_.data(), 2 * E, E, w.kv.data(), 2 * E);
        w.x.resize({std::max<std::size_t>(Q, 1), E});
        const linear& c2 = aa_center_.layers[1];
        c2.forward_rows(w.feat.data(), E, Q, w.x.data(), E);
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
        temporal_norm_.apply_rows(w.cls.data(), w.cls.data(), A);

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
                proposal_net_detail::rotate(c, s, l[2] - l[0], l[3] - l[1], f);
                proposal_net_detail::rotate(c, s, l[0] - pc[0], l[1] - pc[1], f + 2);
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
        aa_center_.norms[0].apply_rows(h, h, 1);
        relu(h, E);
    }

    // Step 5 among the present agents (row 0 = the ego, starting from F'_ego); g into g_.
    void global_interaction(const proposal_net_input& in, thread_pool* pool) {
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
                proposal_net_detail::rotate(c, s, pj[0] - pi[0], pj[1] - pi[1], f);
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
            blk.norm_m.apply_rows(h_.data(), gnorm_.data(), Np);
            gnode_.resize({Np, 2 * E});
            linear_rows(gnorm_.data(), E, Np, blk.kv_weight(), nullptr, 2 * E, E, gnode_.data(), 2 * E);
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
        global_norm_.apply_rows(h_.data(), g_.data(), 1);
    }

    // Step 6.
    void decode(const proposal_net_input& in, proposal_net_output& out) {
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
        const float v = cfg_.velocity_prior ? in.ego_step : 0.0f;
        for (std::size_t k = 0; k < K; ++k) {
            float x = 0.0f, y = 0.0f;
            for (std::size_t t = 0; t < F; ++t) {
                x += traj_[k * 2 * F + 2 * t] + v;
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
    proposal_net_detail::embedding aa_neighbor_, al_lane_, global_edge_;
    proposal_net_detail::cross_block aa_, al_;
    tensor cls_token_, pos_embed_;
    std::vector<transformer_encoder_layer> temporal_;
    layer_norm temporal_norm_, global_norm_;
    mlp route_embed_, route_fuse_;
    multihead_attention route_attn_;
    std::vector<proposal_net_detail::cross_block> global_;
    linear mode_proj_;
    mlp traj_head_, score_head_;
    // Derived (fused) weights.
    tensor aa_kv_, aa_kv_bias_, al_kv_, al_kv_bias_;
    std::vector<tensor> global_kv_, global_kv_bias_;
    // Per-call state and workspaces (kept between calls).
    proposal_net_stats stats_;
    std::size_t n_ = 0, m_ = 0;
    std::vector<float> cs_, disp_;
    std::vector<std::uint8_t> dvalid_;
    std::vector<std::size_t> present_, cost_, chunk_, nbr_offsets_, lane_offsets_, gj_, goffsets_;
    std::vector<std::uint32_t> nbr_, lane_idx_;
    std::vector<local_workspace> ws_;
    tensor local_, ego_, route_in_, route_e_, fuse_in_, tmp_, tmp2_, h_, ghidden_, gnorm_, gnode_, gkv_, g_, modes_, z_,
        traj_, logit_;
    proposal_net_detail::cross_block::workspace gblock_;
};

}  // namespace hype::nn
