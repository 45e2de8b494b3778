#pragma once
/// \file
/// The registry of named planning methods that the evaluation tools compare (hype_evaluate's and
/// hype_simulate's rows): the paper's comparison, HYPE's ablations and HYPE with the trained networks of
/// a weight folder, each built from one planner configuration (hype::method_set), and the factory of one
/// method by its name (hype::make_method), which hype_evaluate, hype_simulate and method_set share. The
/// methods themselves are in hype/planner/method.hpp, hype/planner/network_planner.hpp and hype/sim/.

#include <array>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hype/experiments/faults.hpp"
#include "hype/models/constant_velocity.hpp"
#include "hype/models/lane_following.hpp"
#include "hype/models/oracle_occupancy.hpp"
#include "hype/models/proposal_net_model.hpp"
#include "hype/models/unet_occupancy.hpp"
#include "hype/planner/method.hpp"
#include "hype/planner/network_planner.hpp"
#include "hype/planner/planner.hpp"
#include "hype/sim/pdm_closed.hpp"
#include "hype/sim/scored_hybrid.hpp"
#include "hype/sim/simulator.hpp"

namespace hype {

/// planner_config::paper() with the seed and threads of `cfg` (the "paper" rows of a run).
[[nodiscard]] inline planner_config paper_preset_like(const planner_config& cfg) {
    planner_config paper = planner_config::paper();
    paper.seed = cfg.seed;
    paper.threads = cfg.threads;
    return paper;
}

/// The names make_method builds from a configuration alone (the learned methods, "hype-learned" and the
/// rest of method_set::learned, need a weight folder as well).
inline constexpr std::array<std::string_view, 11> method_names{
    "log-replay", "constant-velocity", "idm-lane-following", "proposal-only", "tree-search", "hype",
    "hype-paper", "hype-oracle", "pdm-closed", "hype-scored", "hype-scored-oracle"};

/// The method named `name`, from configuration `cfg`: one of method_names, or with a weight folder
/// `models` one of method_set::learned's ("hype-learned", "proposal-only-learned", "hype-learned-M0", ...:
/// that method's networks alone are read). Null for an unknown name or a learned method whose files are
/// not in `models`. The methods:
///  - log-replay (the logged ego's future; closed loop only: the simulator names its expert),
///    constant-velocity, idm-lane-following (idm_lane_following_config), proposal-only
///    (cfg.proposals lane-following proposals, the best unrefined);
///  - tree-search (tree_search_config: the uninformed search), hype (hype_planner with cfg), hype-paper
///    (planner_config::paper() with cfg's seed and threads), hype-oracle (oracle_planner: the logged
///    future boxes as the occupancy);
///  - pdm-closed (sim::pdm_closed_method, tuplan_garage's constants), hype-scored and hype-scored-oracle
///    (sim::scored_hybrid_method over hype_planner and oracle_planner);
///  - fault-<kind>-at-<K> (kind throw, nan, short, far or slow; K a whole number below 10^6): constant
///    velocity that fails so at its K-th plan() of each episode (fault_injection_method, for testing a
///    pipeline; hype/experiments/faults.hpp).
/// Throws what the constructors throw (hype::invalid_argument for a bad cfg, hype::parse_error for an
/// unreadable weight file).
[[nodiscard]] inline std::unique_ptr<planning_method> make_method(std::string_view name, const planner_config& cfg,
                                                                  const std::filesystem::path& models = {});

/// The methods of the paper's comparison, configured from one planner configuration. `conditioned`
/// selects ego-conditioned occupancy for HYPE.
struct method_set {
    std::vector<std::unique_ptr<planning_method>> methods;

    static method_set paper(const planner_config& cfg, bool conditioned = true) {
        method_set s;
        if (conditioned) {
            s.methods.push_back(make_method("hype", cfg));
        } else {
            constant_velocity_config cv;
            cv.ego_conditioned = false;
            s.methods.push_back(std::make_unique<planner_method<hype_planner>>(
                "hype", hype_planner(cfg, lane_following_proposals{}, constant_velocity_occupancy(cv))));
        }
        for (const char* name : {"proposal-only", "tree-search", "constant-velocity", "idm-lane-following"})
            s.methods.push_back(make_method(name, cfg));
        return s;
    }

    /// HYPE's ablations, each from configuration `cfg` (hype's preset by default): the paper's method
    /// (planner_config::paper()), each of hype's extensions turned off alone, the option that is off by
    /// default turned on (the drivable-area term), other proposal counts, and the
    /// occupancy not conditioned on the proposal. With `oracle`, the same variants plan with the oracle
    /// occupancy (names "hype-oracle-..."; no conditioning variant).
    static method_set ablations(const planner_config& cfg, bool oracle = false) {
        method_set s;
        const std::string prefix = oracle ? "hype-oracle-" : "hype-";
        auto add = [&](const std::string& name, const planner_config& c, bool conditioned = true,
                       const lane_following_config& lanes = {}) {
            if (oracle) {
                s.methods.push_back(
                    std::make_unique<planner_method<oracle_planner>>(prefix + name, oracle_planner(c, lane_following_proposals(lanes))));
                return;
            }
            constant_velocity_config p;
            p.ego_conditioned = conditioned;
            s.methods.push_back(std::make_unique<planner_method<hype_planner>>(
                prefix + name, hype_planner(c, lane_following_proposals(lanes), constant_velocity_occupancy(p))));
        };
        if (!oracle)
            s.methods.push_back(make_method("hype-paper", cfg));
        else
            add("paper", paper_preset_like(cfg));
        planner_config c = cfg;
        c.footprint_margin = 0.0;
        add("no-margin", c);
        c = cfg;
        c.brake_offsets.clear();
        add("no-brake-candidates", c);
        c = cfg;
        c.search.mean_weight = 0.0;
        add("max-only", c);
        c = cfg;
        c.cost.deviation_cap = std::numeric_limits<double>::infinity();
        add("no-deviation-cap", c);
        c = cfg;
        c.tie_margin = planner_config::paper().tie_margin;
        add("tight-ties", c);
        c = cfg;
        c.cost.off_road_weight = 10.0;
        add("off-road-term", c);
        c = cfg;
        c.stop_decels.clear();
        add("no-stop-fallback", c);
        c = cfg;
        c.hold_fallback = false;
        add("no-hold-fallback", c);
        c = cfg;
        c.cost.contact_weight = 0.0;
        add("no-contact-term", c);
        c = cfg;
        c.path_steering = false;
        add("no-path-steering", c);
        c = cfg;
        c.refine_margin = 0.0;
        add("no-refine-margin", c);
        c = cfg;
        c.tie_nominal = false;
        add("no-tie-nominal", c);
        c = cfg;
        c.lane_change_margin = 0.0;
        add("no-lane-change-margin", c);
        for (std::size_t k : {std::size_t{1}, std::size_t{2}, std::size_t{6}}) {
            c = cfg;
            c.proposals = k;
            add("K" + std::to_string(k), c);
        }
        if (!oracle) add("unconditioned", cfg, false);
        // The lane-following proposals at 13.4 m/s where the map has no speed limit (the proposal model's
        // option, lane_following_config::traffic_speed).
        lane_following_config fixed;
        fixed.traffic_speed = false;
        add("no-traffic-speed", cfg, true, fixed);
        return s;
    }

    /// HYPE with the trained networks of folder `dir`, as the paper's ablation table has it, each method
    /// present when its files are: "hype-learned" (M2: the route-conditioned proposal network and the
    /// ego-conditioned U-Net), "proposal-only-learned" (its best proposal, unrefined), "hype-learned-M0"
    /// (proposals without the route embedding), "hype-learned-M1" (the U-Net without ego conditioning),
    /// and the two halves alone: "hype-learned-proposals" (with constant-velocity occupancy) and
    /// "hype-learned-occupancy" (with lane-following proposals); with the U-Nets that correct the
    /// constant-velocity prior (nn::unet_config::prior), the same as "hype-learned-prior",
    /// "hype-learned-prior-M1" and "hype-learned-prior-occupancy", and with that correction raising the
    /// prior only (prior_correction::raise_only) "hype-learned-raise" and "hype-learned-raise-occupancy".
    /// "hype-learned-mixed" and "hype-learned-mixed-raise" search the network's modes and cfg.proposals
    /// lane-following proposals together (make_mixed_network_planner), with the U-Net of "hype-learned"
    /// and with the prior U-Net raising only, as "hype-learned-raise".
    /// Every other method combines a prior U-Net's correction as the network was trained (raising only
    /// for one trained so, nn::unet_config::raise_only; then the -prior and -raise methods agree).
    /// A non-empty `only` builds the method of that name alone (none when its files are missing), so a
    /// caller that wants one does not load every network. Throws hype::parse_error for a file that is
    /// there but unreadable, and hype::invalid_argument when `cfg` does not fit the networks.
    static method_set learned(const planner_config& cfg, const std::filesystem::path& dir, std::string_view only = {}) {
        method_set s;
        auto want = [&](std::string_view name) { return only.empty() || name == only; };
        auto has = [&](const char* f) { return std::filesystem::exists(dir / f); };
        proposal_net_model_config pc;
        pc.dt = cfg.search.dt;
        // Adds planner p (with a U-Net) as method `name`. raise: floor the prior U-Net's correction at
        // planning time; otherwise the U-Net combines as it was trained.
        auto add = [&](const std::string& name, auto p, bool raise) {
            if (raise) p.occupancy_model().set_prior_correction(prior_correction::raise_only);
            s.methods.push_back(std::make_unique<planner_method<decltype(p)>>(name, std::move(p)));
        };
        auto hype_with = [&](const std::string& name, const char* proposals, const char* unet, bool raise = false) {
            if (want(name)) add(name, make_network_planner(dir / proposals, dir / unet, cfg, pc), raise);
        };
        if (has(network_files::proposal_file) && has(network_files::unet_file)) hype_with("hype-learned", network_files::proposal_file, network_files::unet_file);
        if (has(network_files::proposal_file) && want("proposal-only-learned"))
            s.methods.push_back(std::make_unique<proposal_only_method<proposal_net_model>>(
                make_proposal_net_model(dir / network_files::proposal_file, cfg), cfg.proposals, "proposal-only-learned"));
        if (has(network_files::proposal_noroute_file) && has(network_files::unet_file)) hype_with("hype-learned-M0", network_files::proposal_noroute_file, network_files::unet_file);
        if (has(network_files::proposal_file) && has(network_files::unet_unconditioned_file)) hype_with("hype-learned-M1", network_files::proposal_file, network_files::unet_unconditioned_file);
        if (has(network_files::proposal_file) && want("hype-learned-proposals")) {
            using P = planner<proposal_net_model, constant_velocity_occupancy, fast_grid_cost>;
            s.methods.push_back(std::make_unique<planner_method<P>>(
                "hype-learned-proposals", P(cfg, make_proposal_net_model(dir / network_files::proposal_file, cfg), constant_velocity_occupancy{})));
        }
        auto occupancy_with = [&](const std::string& name, const char* unet, bool raise = false) {
            using P = planner<lane_following_proposals, unet_occupancy, fast_grid_cost>;
            if (want(name)) add(name, P(cfg, lane_following_proposals{}, unet_occupancy(dir / unet)), raise);
        };
        if (has(network_files::unet_file)) occupancy_with("hype-learned-occupancy", network_files::unet_file);
        if (has(network_files::proposal_file) && has(network_files::unet_prior_file)) hype_with("hype-learned-prior", network_files::proposal_file, network_files::unet_prior_file);
        if (has(network_files::proposal_file) && has(network_files::unet_prior_unconditioned_file))
            hype_with("hype-learned-prior-M1", network_files::proposal_file, network_files::unet_prior_unconditioned_file);
        if (has(network_files::unet_prior_file)) occupancy_with("hype-learned-prior-occupancy", network_files::unet_prior_file);
        if (has(network_files::proposal_file) && has(network_files::unet_prior_file))
            hype_with("hype-learned-raise", network_files::proposal_file, network_files::unet_prior_file, true);
        if (has(network_files::unet_prior_file)) occupancy_with("hype-learned-raise-occupancy", network_files::unet_prior_file, true);
        auto mixed_with = [&](const std::string& name, const char* unet, bool raise) {
            if (want(name)) add(name, make_mixed_network_planner(dir / network_files::proposal_file, dir / unet, cfg, cfg.proposals, pc), raise);
        };
        if (has(network_files::proposal_file) && has(network_files::unet_file)) mixed_with("hype-learned-mixed", network_files::unet_file, false);
        if (has(network_files::proposal_file) && has(network_files::unet_prior_file)) mixed_with("hype-learned-mixed-raise", network_files::unet_prior_file, true);
        return s;
    }
};

inline std::unique_ptr<planning_method> make_method(std::string_view name, const planner_config& cfg,
                                                    const std::filesystem::path& models) {
    if (name == "log-replay") return std::make_unique<sim::log_replay_method>(cfg.search.horizon, cfg.search.dt);
    if (name == "constant-velocity") return std::make_unique<constant_velocity_method>(cfg.search.horizon, cfg.search.dt);
    if (name == "idm-lane-following")
        return std::make_unique<proposal_only_method<>>(lane_following_proposals(idm_lane_following_config()), 1, "idm-lane-following");
    if (name == "proposal-only") return std::make_unique<proposal_only_method<>>(lane_following_proposals{}, cfg.proposals);
    if (name == "tree-search") {
        constant_velocity_config unconditioned;  // the uninformed tree search ignores the ego's plan
        unconditioned.ego_conditioned = false;
        return std::make_unique<planner_method<hype_planner>>(
            "tree-search", hype_planner(tree_search_config(cfg), lane_following_proposals(keep_lane_keep_speed_config()),
                                        constant_velocity_occupancy(unconditioned)));
    }
    if (name == "hype") return std::make_unique<planner_method<hype_planner>>("hype", hype_planner(cfg));
    if (name == "hype-paper") return std::make_unique<planner_method<hype_planner>>("hype-paper", hype_planner(paper_preset_like(cfg)));
    if (name == "hype-oracle") return std::make_unique<planner_method<oracle_planner>>("hype-oracle", oracle_planner(cfg));
    if (name == "pdm-closed") return std::make_unique<sim::pdm_closed_method>();
    if (name == "hype-scored") return std::make_unique<sim::scored_hybrid_method<hype_planner>>("hype-scored", hype_planner(cfg));
    if (name == "hype-scored-oracle")
        return std::make_unique<sim::scored_hybrid_method<oracle_planner>>("hype-scored-oracle", oracle_planner(cfg));
    if (!models.empty() && (name.starts_with("hype-learned") || name == "proposal-only-learned")) {
        method_set ls = method_set::learned(cfg, models, name);  // that method's networks alone
        if (!ls.methods.empty()) return std::move(ls.methods.front());
    }
    if (name.starts_with("fault-")) {  // fault-<kind>-at-<K>: constant velocity failing at call K
        const std::string_view rest = name.substr(6);
        const auto at = rest.find("-at-");
        const std::optional<fault_kind> kind = at == std::string_view::npos ? std::nullopt : fault_kind_of(rest.substr(0, at));
        const std::string_view k = at == std::string_view::npos ? std::string_view{} : rest.substr(at + 4);
        if (kind && !k.empty() && k.size() <= 6 && k.find_first_not_of("0123456789") == std::string_view::npos)
            return std::make_unique<fault_injection_method>(make_method("constant-velocity", cfg), *kind,
                                                            static_cast<std::size_t>(std::stoul(std::string(k))));
    }
    return nullptr;
}

}  // namespace hype
