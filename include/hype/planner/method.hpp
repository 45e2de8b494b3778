#pragma once
/// \file
/// One runtime interface for every planning method (hype::planning_method), and the adapters of the
/// paper's methods to it:
///  - planner_method:       any hype::planner (HYPE: K proposals, occupancy per proposal, MCTS refinement);
///  - proposal_only_method: a proposal model's best proposal, unrefined (the paper's HiVT* row);
///  - constant_velocity_method: straight on at the current speed and heading;
///  - the configurations of the IDM lane-following baseline (the current lane's centerline with an IDM
///    speed profile towards the speed limit behind the leader) and of the uninformed tree search (the
///    same MCTS without proposal guidance: one "keep lane, keep speed" reference, the route's
///    centerline at the current speed ignoring other agents, and a fixed, wider action grid around it,
///    +-0.5 / +-1 m/s^2 x +-0.1 / +-0.2 rad, against unconditioned occupancy).
/// Every method returns its plan in the ego frame (states 0..T) with the time it took. The registry of
/// named methods built from one configuration (hype_evaluate's and hype_simulate's rows) is
/// hype/experiments/methods.hpp.

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hype/models/constant_velocity.hpp"
#include "hype/models/lane_following.hpp"
#include "hype/models/oracle_occupancy.hpp"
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
    /// A new episode (hype::sim::simulator calls it before an episode's first plan(), hype_evaluate
    /// before every open-loop case): forget whatever the method carries from one plan() to the next.
    /// `sc` is the scene as logged and `ego` the index of the episode's ego agent in it; `sc` outlives
    /// the episode. The default does nothing (the planners carry nothing over).
    virtual void reset(const scene& /*sc*/, std::size_t /*ego*/) {}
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

}  // namespace hype
