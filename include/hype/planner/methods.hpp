#pragma once
/// \file
/// HYPE and the baselines of the paper behind one interface, for evaluation and comparison:
///  - hype:               the planner (K proposals, occupancy per proposal, MCTS refinement);
///  - proposal-only:      the proposal model's best proposal, unrefined (the paper's HiVT* row);
///  - tree search:        the same MCTS without proposal guidance: one "keep lane, keep speed" reference
///                        (the route's centerline at the current speed, ignoring other agents) and a
///                        fixed, wider action grid around it (+-0.5 / +-1 m/s^2 x +-0.1 / +-0.2 rad),
///                        against unconditioned occupancy;
///  - constant velocity:  straight on at the current speed and heading;
///  - IDM lane following: the current lane's centerline with an IDM speed profile towards the speed limit
///                        behind the leader;
///  - and, from a folder of trained weights, HYPE with the reference networks and its ablations
///    (method_set::learned).
/// Every method returns its plan in the ego frame (states 0..T) with the time it took.

#include <chrono>
#include <filesystem>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hype/models/constant_velocity.hpp"
#include "hype/models/lane_following.hpp"
#include "hype/models/oracle_occupancy.hpp"
#include "hype/models/proposal_net_model.hpp"
#include "hype/models/unet_occupancy.hpp"
#include "hype/planner/network_planner.hpp"
#include "hype/planner/planner.hpp"

namespace hype {

/// What any planning method returns.
struct method_output {
    trajectory plan;                                       ///< ego frame, states 0..T
    stage_timings timings;                                 ///< the stages the method has; total always
    double cost = std::numeric_limits<double>::quiet_NaN(); ///< the planner's own cost, where it has one
};

/// A planning method (runtime interface for evaluation tools; the planners themselves are templates).
class planning_method {
public:
    virtual ~planning_method() = default;
    [[nodiscard]] virtual std::string name() const = 0;
    [[nodiscard]] virtual method_output plan(const planning_case& c, const route& r) = 0;
    /// What the last plan() saw and chose, for methods built on hype::planner (proposals, refined
    /// candidates, costs); null for the others. Valid until the next plan().
    [[nodiscard]] virtual const plan_result* last_result() const noexcept { return nullptr; }
    /// The occupancy predicted for candidate k in the last plan(); null for methods without one.
    [[nodiscard]] virtual const occupancy_volume* last_occupancy(std::size_t /*k*/) const { return nullptr; }
};

/// Any planner<...> as a method.
template <class Planner>
class planner_method final : public planning_method {
public:
    planner_method(std::string name, Planner p) : name_(std::move(name)), planner_(std::move(p)) {}
    [[nodiscard]] std::string name() const override { return name_; }
    [[nodiscard]] method_output plan(const planning_case& c, const route& r) override {
        last_ = planner_.plan(c, r);
        return {last_.plan, last_.timings, last_.cost};
    }
    [[nodiscard]] const plan_result* last_result() const noexcept override { return &last_; }
    [[nodiscard]] const occupancy_volume* last_occupancy(std::size_t k) const override {
        return k < last_.candidates.size() ? &planner_.occupancy(k) : nullptr;
    }
    [[nodiscard]] Planner& inner() noexcept { return planner_; }

private:
    std::string name_;
    Planner planner_;
    plan_result last_;
};

/// The best proposal of a proposal model, unrefined.
template <ProposalModel PM = lane_following_proposals>
class proposal_only_method final : public planning_method {
public:
    explicit proposal_only_method(PM model = PM{}, std::size_t k = 3, std::string name = "proposal-only")
        : model_(std::move(model)), k_(k), name_(std::move(name)) {}
    [[nodiscard]] std::string name() const override { return name_; }
    [[nodiscard]] method_output plan(const planning_case& c, const route& r) override {
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<proposal> props = model_.propose(c, r, k_);
        if (props.empty()) throw invalid_argument(name_ + ": the proposal model returned no proposal");
        std::size_t best = 0;
        for (std::size_t i = 1; i < props.size(); ++i)
            if (props[i].score > props[best].score) best = i;
        method_output out;
        out.plan = std::move(props[best].traj);
        out.timings.proposal = out.timings.total =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return out;
    }

private:
    PM model_;
    std::size_t k_;
    std::string name_;
};

/// Straight on at the current speed and heading.
class constant_velocity_method final : public planning_method {
public:
    explicit constant_velocity_method(std::size_t steps = 30, double dt = 0.1) : steps_(steps), dt_(dt) {}
    [[nodiscard]] std::string name() const override { return "constant-velocity"; }
    [[nodiscard]] method_output plan(const planning_case& c, const route&) override {
        const auto t0 = std::chrono::steady_clock::now();
        const double v = std::max(0.0, c.current().speed);
        if (!std::isfinite(v)) throw invalid_argument("constant-velocity: the ego speed is NaN");
        method_output out;
        out.plan.dt = dt_;
        for (std::size_t t = 0; t <= steps_; ++t) out.plan.states.push_back({v * dt_ * static_cast<double>(t), 0.0, 0.0, v, 0.0, 0.0});
        out.timings.total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return out;
    }

private:
    std::size_t steps_;
    double dt_;
};

/// The lane-following parameters of the IDM baseline: the current lane towards the speed limit.
[[nodiscard]] inline lane_following_config idm_lane_following_config() {
    lane_following_config p;
    p.speed_fractions = {1.0};
    p.lane_changes = false;
    p.traffic_speed = false;  // the baseline as it was measured: 13.4 m/s where the map has no limit
    return p;
}

/// The reference of the uninformed tree search: keep the lane, keep the speed, ignore the others.
[[nodiscard]] inline lane_following_config keep_lane_keep_speed_config() {
    lane_following_config p;
    p.speed_fractions = {1.0};
    p.lane_changes = false;
    p.ignore_leads = true;
    p.keep_current_speed = true;
    return p;
}

/// The uninformed tree search's planner configuration (from a HYPE configuration).
[[nodiscard]] inline planner_config tree_search_config(planner_config cfg) {
    cfg.proposals = 1;
    cfg.perturbation_levels = 2;  // 25 candidates: +-0.5, +-1 m/s^2 x +-0.1, +-0.2 rad
    return cfg;
}

/// HYPE planning with the oracle occupancy (the other agents' logged future boxes): the diagnostic that
/// leaves the search, the cost and the selection as the only sources of failure.
using oracle_planner = planner<lane_following_proposals, oracle_occupancy, fast_grid_cost>;

/// The methods of the paper's comparison, configured from one planner configuration. `conditioned`
/// selects ego-conditioned occupancy for HYPE.
struct method_set {
    std::vector<std::unique_ptr<planning_method>> methods;

    static method_set paper(const planner_config& cfg, bool conditioned = true) {
        method_set s;
        constant_velocity_config cv;
        cv.ego_conditioned = conditioned;
        constant_velocity_config unconditioned;  // the uninformed tree search ignores the ego's plan
        unconditioned.ego_conditioned = false;
        s.methods.push_back(std::make_unique<planner_method<hype_planner>>(
            "hype", hype_planner(cfg, lane_following_proposals{}, constant_velocity_occupancy(cv))));
        s.methods.push_back(std::make_unique<proposal_only_method<>>(lane_following_proposals{}, cfg.proposals));
        s.methods.push_back(std::make_unique<planner_method<hype_planner>>(
            "tree-search", hype_planner(tree_search_config(cfg), lane_following_proposals(keep_lane_keep_speed_config()),
                                        constant_velocity_occupancy(unconditioned))));
        s.methods.push_back(std::make_unique<constant_velocity_method>(cfg.search.horizon, cfg.search.dt));
        s.methods.push_back(std::make_unique<proposal_only_method<>>(lane_following_proposals(idm_lane_following_config()), 1,
                                                                     "idm-lane-following"));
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
        planner_config paper = planner_config::paper();
        paper.seed = cfg.seed;
        paper.threads = cfg.threads;
        add("paper", paper);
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

    /// File names of the trained networks in a weight folder (models/ngsim-realtime).
    static constexpr const char* proposal_file = "proposal-realtime.safetensors";
    static constexpr const char* proposal_noroute_file = "proposal-realtime-noroute.safetensors";
    static constexpr const char* unet_file = "unet-realtime.safetensors";
    static constexpr const char* unet_unconditioned_file = "unet-realtime-unconditioned.safetensors";
    static constexpr const char* unet_prior_file = "unet-realtime-prior.safetensors";
    static constexpr const char* unet_prior_unconditioned_file = "unet-realtime-prior-unconditioned.safetensors";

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
        if (has(proposal_file) && has(unet_file)) hype_with("hype-learned", proposal_file, unet_file);
        if (has(proposal_file) && want("proposal-only-learned"))
            s.methods.push_back(std::make_unique<proposal_only_method<proposal_net_model>>(
                make_proposal_net_model(dir / proposal_file, pc), cfg.proposals, "proposal-only-learned"));
        if (has(proposal_noroute_file) && has(unet_file)) hype_with("hype-learned-M0", proposal_noroute_file, unet_file);
        if (has(proposal_file) && has(unet_unconditioned_file)) hype_with("hype-learned-M1", proposal_file, unet_unconditioned_file);
        if (has(proposal_file) && want("hype-learned-proposals")) {
            using P = planner<proposal_net_model, constant_velocity_occupancy, fast_grid_cost>;
            s.methods.push_back(std::make_unique<planner_method<P>>(
                "hype-learned-proposals", P(cfg, make_proposal_net_model(dir / proposal_file, pc), constant_velocity_occupancy{})));
        }
        auto occupancy_with = [&](const std::string& name, const char* unet, bool raise = false) {
            using P = planner<lane_following_proposals, unet_occupancy, fast_grid_cost>;
            if (want(name)) add(name, P(cfg, lane_following_proposals{}, unet_occupancy(dir / unet)), raise);
        };
        if (has(unet_file)) occupancy_with("hype-learned-occupancy", unet_file);
        if (has(proposal_file) && has(unet_prior_file)) hype_with("hype-learned-prior", proposal_file, unet_prior_file);
        if (has(proposal_file) && has(unet_prior_unconditioned_file))
            hype_with("hype-learned-prior-M1", proposal_file, unet_prior_unconditioned_file);
        if (has(unet_prior_file)) occupancy_with("hype-learned-prior-occupancy", unet_prior_file);
        if (has(proposal_file) && has(unet_prior_file))
            hype_with("hype-learned-raise", proposal_file, unet_prior_file, true);
        if (has(unet_prior_file)) occupancy_with("hype-learned-raise-occupancy", unet_prior_file, true);
        auto mixed_with = [&](const std::string& name, const char* unet, bool raise) {
            if (want(name)) add(name, make_mixed_network_planner(dir / proposal_file, dir / unet, cfg, cfg.proposals, pc), raise);
        };
        if (has(proposal_file) && has(unet_file)) mixed_with("hype-learned-mixed", unet_file, false);
        if (has(proposal_file) && has(unet_prior_file)) mixed_with("hype-learned-mixed-raise", unet_prior_file, true);
        return s;
    }
};

}  // namespace hype
