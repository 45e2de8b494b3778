#pragma once
/// \file
/// HYPE's candidates chosen as the controller will drive them (issue 28): a planning method that runs a
/// HYPE planner and PDM-Closed in one cycle and lets PDM-Closed's scorer choose among PDM's own IDM
/// proposals and HYPE's candidates together.
///
/// Each plan():
///  1. the HYPE planner plans the case (K proposals, occupancy, one search per proposal, its fallbacks);
///  2. its K refined candidates (and, with `scored_hybrid_config::proposals`, its K proposals as
///     proposed) join PDM-Closed's proposals as extra candidates (pdm_closed_method::plan_with): each is
///     tracked by the two-stage controller from the ego's state and scored by PDMScorer's rules (at-fault
///     collision, drivable area, driving direction, progress, TTC, comfort) against PDM's
///     constant-velocity forecast;
///  3. the best-scored candidate is the plan (PDM's proposals first, so a tie keeps PDM's choice), unless
///     HYPE's own plan scores within `keep_margin` of it, and PDM's emergency brake applies to the plan as
///     to PDM-Closed.
/// So with keep_margin 0 the hybrid's choice is never worse, by PDM's own score, than PDM-Closed's in the
/// same state (max_end_offset only removes HYPE's candidates), and
/// HYPE's refinements win where they score higher: where its ego-conditioned prediction found a plan
/// that PDM's 15 centerline profiles do not hold (a lane change, a swerve, a stop behind a merging car).
///
/// State across calls: PDM-Closed's collided-track list (cleared when a case does not continue the
/// previous one). Deterministic for the planner's seed. last_result() is the HYPE planner's last
/// result (its candidates and its own choice); chose_hype() tells whether the plan was one of its
/// candidates.

#include <chrono>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/types.hpp"
#include "hype/planner/method.hpp"
#include "hype/planner/planner.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"
#include "hype/sim/pdm_closed.hpp"

namespace hype::sim {

/// Which of HYPE's trajectories the scorer weighs beside PDM-Closed's proposals.
struct scored_hybrid_config {
    bool refined = true;     ///< the K refined candidates (after the planner's fallbacks)
    bool proposals = false;  ///< the K proposals as proposed
    /// HYPE's own choice (its plan) stays the plan unless the best-scored candidate beats its PDM score
    /// by more than this (scores are in [0, 1]; 0: the best score wins, 1: HYPE's plan always, so the
    /// scorer only adds its emergency brake). Needs `refined`.
    double keep_margin = 0.0;
    /// m: a candidate of HYPE's whose simulated box center ends farther than this from its lane's
    /// centerline (straddling two lanes) scores 0 (pdm_preference::max_end_offset); infinity: no check.
    double max_end_offset = std::numeric_limits<double>::infinity();

    void validate() const {
        require(refined || proposals, "scored_hybrid_config: neither the refined candidates nor the proposals are scored");
        require(keep_margin >= 0.0 && keep_margin <= 1.0, "scored_hybrid_config.keep_margin must be in [0, 1]");
        require(refined || keep_margin == 0.0, "scored_hybrid_config.keep_margin needs the refined candidates");
        require(max_end_offset > 0.0, "scored_hybrid_config.max_end_offset must be > 0");
    }
};

/// A HYPE planner (any planner<...>) whose candidates PDM-Closed's scorer chooses among with PDM's own
/// proposals (see the file comment).
template <class Planner>
class scored_hybrid_method final : public planning_method {
public:
    /// Throws hype::invalid_argument for an invalid configuration, or one that gives more candidates than
    /// pdm_closed_method::max_extra_candidates.
    scored_hybrid_method(std::string name, Planner planner, pdm_closed_config pdm = {}, scored_hybrid_config cfg = {})
        : name_(std::move(name)), planner_(std::move(planner)), pdm_(std::move(pdm)), cfg_((cfg.validate(), cfg)) {
        const std::size_t per = (cfg_.refined ? 1u : 0u) + (cfg_.proposals ? 1u : 0u);
        if (per * planner_.config().proposals > pdm_closed_method::max_extra_candidates)
            throw invalid_argument("scored_hybrid_method: " + std::to_string(per * planner_.config().proposals) +
                                   " candidates, PDM-Closed's scorer takes at most " +
                                   std::to_string(pdm_closed_method::max_extra_candidates) + " extra");
        extra_.reserve(pdm_closed_method::max_extra_candidates);
    }

    [[nodiscard]] std::string name() const override { return name_; }
    /// A new episode: PDM-Closed's collided tracks are forgotten.
    void reset(const scene& sc, std::size_t ego) override { pdm_.reset(sc, ego); }

    [[nodiscard]] method_output plan(const planning_case& c, const route& r) override {
        const auto t0 = std::chrono::steady_clock::now();
        last_ = planner_.plan(c, r);
        std::size_t n = 0;
        auto add = [&](const std::vector<ego_state>& states, double dt) {
            if (extra_.size() <= n) extra_.emplace_back();
            trajectory& t = extra_[n++];
            t.dt = dt;
            t.states.assign(states.begin(), states.end());
            t.controls.clear();
        };
        pdm_preference prefer;
        prefer.max_end_offset = cfg_.max_end_offset;
        for (std::size_t i = 0; i < last_.candidates.size(); ++i) {
            const plan_candidate& k = last_.candidates[i];
            if (cfg_.refined) {
                if (i == last_.best && cfg_.keep_margin > 0.0) {
                    prefer.candidate = n;
                    prefer.margin = cfg_.keep_margin;
                }
                add(k.refined.states, planner_.config().search.dt);
            }
            if (cfg_.proposals) add(k.prop.traj.states, k.prop.traj.dt);
        }
        method_output out = pdm_.plan_with(c, r, std::span<const trajectory>(extra_.data(), n), prefer);
        chose_hype_ = !pdm_.last().emergency_brake && pdm_.last().best >= pdm_.config().proposals();
        out.timings = last_.timings;
        out.timings.total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return out;
    }

    [[nodiscard]] const plan_result* last_result() const noexcept override { return &last_; }
    [[nodiscard]] const occupancy_volume* last_occupancy(std::size_t k) const override {
        return k < last_.candidates.size() ? &planner_.occupancy(k) : nullptr;
    }

    /// Whether the last plan was one of HYPE's candidates (false: one of PDM's proposals or its brake).
    [[nodiscard]] bool chose_hype() const noexcept { return chose_hype_; }
    /// PDM-Closed's view of the last cycle: every candidate's score, PDM's proposals first.
    [[nodiscard]] const pdm_closed_diagnostics& scores() const noexcept { return pdm_.last(); }
    [[nodiscard]] Planner& inner() noexcept { return planner_; }

private:
    std::string name_;
    Planner planner_;
    pdm_closed_method pdm_;
    scored_hybrid_config cfg_;
    plan_result last_;
    std::vector<trajectory> extra_;
    bool chose_hype_ = false;
};

}  // namespace hype::sim
