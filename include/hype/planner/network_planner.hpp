#pragma once
/// \file
/// The HYPE planner with hype's two reference networks as its plug-ins: the route-conditioned proposal
/// network (hype::proposal_net_model) proposes the K trajectories and the ego-conditioned U-Net
/// (hype::unet_occupancy) predicts the occupancy for each, one encoder pass shared by the K decoders.
///
///     auto p = hype::make_network_planner("proposal.safetensors", "unet.safetensors");
///     hype::plan_result r = p.plan(planning_case, route);
///
/// Both files carry their network's configuration in the safetensors metadata (as written by tools/nn,
/// hype::nn::proposal_net::save and hype::nn::save_unet), so the architecture needs no other input.
/// The planner's configuration must agree with the networks: K proposals at most the proposal network's
/// modes, the raster layout's channels those of the U-Net, the search horizon at most the U-Net's
/// output steps; make_network_planner checks this and throws hype::invalid_argument naming the mismatch.

#include <filesystem>
#include <string>
#include <utility>

#include "hype/core/error.hpp"
#include "hype/cost/grid_cost.hpp"
#include "hype/models/lane_following.hpp"
#include "hype/models/mixed_proposals.hpp"
#include "hype/nn/proposal_net.hpp"
#include "hype/nn/proposal_net_config.hpp"
#include "hype/nn/safetensors.hpp"
#include "hype/nn/simd_x86.hpp"
#include "hype/nn/unet.hpp"
#include "hype/models/proposal_net_model.hpp"
#include "hype/models/unet_occupancy.hpp"
#include "hype/planner/planner.hpp"

namespace hype {

/// The planner over the reference networks (the fast grid cost).
using network_planner = planner<proposal_net_model, unet_occupancy, fast_grid_cost>;

/// The same, with lane following's proposals searched beside the network's (hype::mixed_proposals):
/// make_mixed_network_planner.
using mixed_network_planner =
    planner<mixed_proposals<proposal_net_model, lane_following_proposals>, unet_occupancy, fast_grid_cost>;

/// The file names of the trained networks in a weight folder, as tools/train writes them and
/// models/ngsim-realtime ships them.
struct network_files {
    /// The shipped weights' folder, under the source tree's models/ (the tools' HYPE_MODELS_DIR).
    static constexpr const char* shipped_folder = "ngsim-realtime";
    static constexpr const char* proposal_file = "proposal-realtime.safetensors";
    static constexpr const char* proposal_noroute_file = "proposal-realtime-noroute.safetensors";
    static constexpr const char* unet_file = "unet-realtime.safetensors";
    static constexpr const char* unet_unconditioned_file = "unet-realtime-unconditioned.safetensors";
    static constexpr const char* unet_prior_file = "unet-realtime-prior.safetensors";
    static constexpr const char* unet_prior_unconditioned_file = "unet-realtime-prior-unconditioned.safetensors";

};

/// Threads of each network's forward pass (the planner's own searches use planner_config::threads).
struct network_threads {
    unsigned proposal = 1;
    unsigned occupancy = 1;
};

/// Checks that `cfg` can drive a proposal network of configuration `pn`; throws hype::invalid_argument
/// naming the first mismatch.
inline void check_proposal_net_config(const planner_config& cfg, const nn::proposal_net_config& pn) {
    if (cfg.proposals > pn.modes)
        throw invalid_argument("network planner: " + std::to_string(cfg.proposals) + " proposals asked, the proposal network has " +
                               std::to_string(pn.modes) + " modes");
    if (pn.future_steps < cfg.search.horizon)
        throw invalid_argument("network planner: the proposal network predicts " + std::to_string(pn.future_steps) +
                               " steps, the search horizon is " + std::to_string(cfg.search.horizon));
}

/// Checks that `cfg` can drive a U-Net of configuration `un`; throws hype::invalid_argument naming the
/// first mismatch.
inline void check_unet_config(const planner_config& cfg, const nn::unet_config& un) {
    if (!cfg.rasterize) throw invalid_argument("network planner: the U-Net needs the raster inputs (planner_config::rasterize)");
    if (static_cast<std::size_t>(cfg.layout.input_channels()) != un.in_channels)
        throw invalid_argument("network planner: the raster layout has " + std::to_string(cfg.layout.input_channels()) +
                               " input channels, the U-Net expects " + std::to_string(un.in_channels));
    if (un.conditioned && static_cast<std::size_t>(cfg.layout.proposal_channels()) != un.ego_channels)
        throw invalid_argument("network planner: the raster layout has " + std::to_string(cfg.layout.proposal_channels()) +
                               " proposal channels, the U-Net expects " + std::to_string(un.ego_channels));
    if (un.out_channels < cfg.search.horizon)
        throw invalid_argument("network planner: the U-Net predicts " + std::to_string(un.out_channels) +
                               " steps, the search horizon is " + std::to_string(cfg.search.horizon));
    const std::size_t m = un.size_multiple();
    if (static_cast<std::size_t>(cfg.layout.grid.rows) % m != 0 || static_cast<std::size_t>(cfg.layout.grid.cols) % m != 0)
        throw invalid_argument("network planner: the grid is " + std::to_string(cfg.layout.grid.rows) + " x " +
                               std::to_string(cfg.layout.grid.cols) + "; the U-Net needs multiples of " + std::to_string(m));
}

/// Checks that `cfg` can drive networks of these configurations (check_proposal_net_config, then
/// check_unet_config); throws hype::invalid_argument naming the first mismatch.
inline void check_network_config(const planner_config& cfg, const nn::proposal_net_config& pn, const nn::unet_config& un) {
    check_proposal_net_config(cfg, pn);
    check_unet_config(cfg, un);
}

// It builds a unet_occupancy: the kernel dispatch's ABI namespace (hype/nn/simd_x86.hpp).
inline namespace HYPE_NN_KERNELS_ABI {

/// The proposal network of a weight file as a ProposalModel, with the input limits it was trained with
/// (hype::with_trained_limits over `base`). Throws hype::parse_error for an unreadable or mismatched file.
[[nodiscard]] inline proposal_net_model make_proposal_net_model(const std::filesystem::path& weights,
                                                                proposal_net_model_config base = {}) {
    const nn::safetensors_file f = nn::safetensors_file::read(weights);
    nn::proposal_net net(nn::proposal_net_config::from_metadata(f.metadata(), f.name()));
    net.load(f);
    return proposal_net_model(std::move(net), with_trained_limits(base, f.metadata(), f.name()));
}

/// A U-Net weight file as read_unet_weights reads it: the validated file and the network's configuration
/// from its metadata, the weights not yet loaded into a network (so that a caller checks the
/// configuration first: check_unet_config).
struct unet_weights {
    nn::safetensors_file file;
    nn::unet_config config;
    /// The U-Net over these weights as an occupancy model (unet_occupancy; hype::parse_error for weights
    /// that do not match the configuration).
    [[nodiscard]] unet_occupancy occupancy(unsigned threads = 1) const { return unet_occupancy(config, file, threads); }
};

/// Reads a U-Net weight file and its configuration (nn::unet_config::from_metadata): the loader of the
/// network planners, the Python module and hype_predict. Throws hype::parse_error for an unreadable file or
/// metadata.
[[nodiscard]] inline unet_weights read_unet_weights(const std::filesystem::path& weights) {
    nn::safetensors_file f = nn::safetensors_file::read(weights);
    nn::unet_config cfg = nn::unet_config::from_metadata(f);
    return {std::move(f), std::move(cfg)};
}

/// The proposal network of a weight file for a planner of configuration `cfg`: make_proposal_net_model
/// with `base` at the planner's time step (base.dt = cfg.search.dt). Not checked against `cfg` (see
/// check_proposal_net_config). Throws hype::parse_error for an unreadable or mismatched file.
[[nodiscard]] inline proposal_net_model make_proposal_net_model(const std::filesystem::path& weights, const planner_config& cfg,
                                                                proposal_net_model_config base = {}) {
    base.dt = cfg.search.dt;
    return make_proposal_net_model(weights, std::move(base));
}

namespace network_planner_detail {
// (Not hype::detail: this is inside the kernels ABI namespace.) The two networks of
// make_network_planner and make_mixed_network_planner, read from their files.
struct network_pair {
    proposal_net_model proposals;
    unet_weights unet;
};
inline network_pair read_network_pair(const std::filesystem::path& proposal_weights, const std::filesystem::path& unet_weights,
                                      const planner_config& cfg, proposal_net_model_config proposal_cfg, const network_threads& threads) {
    proposal_cfg.threads = threads.proposal;
    proposal_net_model pm = make_proposal_net_model(proposal_weights, cfg, std::move(proposal_cfg));
    return {std::move(pm), read_unet_weights(unet_weights)};
}
}  // namespace network_planner_detail

/// A planner whose proposal network and U-Net are read from safetensors files (configurations from
/// their metadata; the proposal input's agent and lane limits too, where the file records what it was
/// trained with: hype::with_trained_limits). Throws hype::parse_error for unreadable or mismatched weight files and
/// hype::invalid_argument when `cfg` does not fit the networks (see check_network_config).
[[nodiscard]] inline network_planner make_network_planner(const std::filesystem::path& proposal_weights,
                                                          const std::filesystem::path& unet_weights, planner_config cfg = {},
                                                          proposal_net_model_config proposal_cfg = {},
                                                          network_threads threads = {}) {
    network_planner_detail::network_pair n =
        network_planner_detail::read_network_pair(proposal_weights, unet_weights, cfg, std::move(proposal_cfg), threads);
    check_network_config(cfg, n.proposals.network().config(), n.unet.config);
    return network_planner(std::move(cfg), std::move(n.proposals), n.unet.occupancy(threads.occupancy));
}

/// make_network_planner's planner with `lane_following` lane-following proposals (cfg.proposals
/// unless given; lane_following_proposals with `lane_cfg`) searched beside all of the network's modes in
/// every cycle: the planner's K is the network's modes plus those, and the lowest-cost refinement of
/// either kind is the plan (hype's extension). Errors as make_network_planner's, and
/// hype::invalid_argument for more than 64 proposals in all.
[[nodiscard]] inline mixed_network_planner make_mixed_network_planner(const std::filesystem::path& proposal_weights,
                                                                      const std::filesystem::path& unet_weights,
                                                                      planner_config cfg = {}, std::size_t lane_following = 0,
                                                                      proposal_net_model_config proposal_cfg = {},
                                                                      lane_following_config lane_cfg = {},
                                                                      network_threads threads = {}) {
    network_planner_detail::network_pair n =
        network_planner_detail::read_network_pair(proposal_weights, unet_weights, cfg, std::move(proposal_cfg), threads);
    const std::size_t modes = n.proposals.network().config().modes;
    planner_config net_cfg = cfg;
    net_cfg.proposals = modes;
    check_network_config(net_cfg, n.proposals.network().config(), n.unet.config);
    const std::size_t lanes = lane_following == 0 ? cfg.proposals : lane_following;
    if (modes + lanes > 64)
        throw invalid_argument("mixed network planner: " + std::to_string(modes) + " + " + std::to_string(lanes) +
                               " proposals, at most 64");
    cfg.proposals = modes + lanes;
    return mixed_network_planner(std::move(cfg),
                                 mixed_proposals<proposal_net_model, lane_following_proposals>(
                                     std::move(n.proposals), lane_following_proposals(std::move(lane_cfg)), modes),
                                 n.unet.occupancy(threads.occupancy));
}

}  // namespace HYPE_NN_KERNELS_ABI

}  // namespace hype
