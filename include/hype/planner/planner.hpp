#pragma once
/// \file
/// The HYPE planner: one planning cycle on a planning case.
///
///   1. ego frame (the case's) and input checks;
///   2. K proposals from the ProposalModel (ego frame, 3 s at 10 Hz);
///   3. raster inputs X = [P | S] once and E per proposal (when `rasterize` is on; the non-learned
///      occupancy model does not read them, the reference U-Net does);
///   4. occupancy per proposal from the OccupancyModel (one encode shared by the K proposals when the
///      model splits into encode / decode);
///   5. per proposal: its nominal controls (the bicycle's inverse of the proposal), a cost volume over its
///      occupancy and its deviation map, and an MCTS guided by it (200 iterations);
///   6. the plan: the refined trajectory of lowest cost; costs within `tie_margin` of the lowest are ties,
///      broken by the proposal's score (free trajectories all cost about the deviation floor).
/// The result keeps every proposal with its refined trajectory and cost, and the time of each stage.
///
/// Determinism: the search of proposal k draws from rng::derive(seed, k), so a parallel run (`threads`
/// > 1: the K searches on a thread pool that the planner keeps across cycles) gives exactly the
/// sequential result.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/rng.hpp"
#include "hype/core/thread_pool.hpp"
#include "hype/cost/grid_cost.hpp"
#include "hype/grid/occupancy.hpp"
#include "hype/dynamics/controls.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/models/concepts.hpp"
#include "hype/models/constant_velocity.hpp"
#include "hype/models/lane_following.hpp"
#include "hype/raster/inputs.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"
#include "hype/search/mcts.hpp"
#include "hype/search/path_steering_heuristic.hpp"
#include "hype/search/perturbation_heuristic.hpp"
#include "hype/search/structured_rollout.hpp"

namespace hype {

/// Largest distance (m, along x or y in the ego frame) of a proposal state the planner accepts: farther
/// states (3 s at any speed stay far below) are refused, so that the cost never meets inf - inf.
inline constexpr double max_proposal_distance = 1e6;

/// Configuration of the planner. The defaults are hype's preset: the paper's method and values plus the
/// named extensions that fix its failures on real traffic (docs/evaluation.md, "Why the refinement made
/// proposals worse" and "The oracle failures one by one"): a footprint margin, braking candidates, a
/// mean-over-time term, a cap on the deviation term, a contact term, a wider tie margin, an emergency
/// stop fallback, a hold fallback, steering along the proposal's path, a refinement margin and ties that
/// also compare the proposals' own costs. planner_config::paper() turns every extension off. The drivable-area term
/// (cost.off_road_weight) is off in both.
struct planner_config {
    [[nodiscard]] static mcts_config default_search() {
        mcts_config m;
        m.mean_weight = 0.3;
        return m;
    }
    [[nodiscard]] static grid_cost_config default_cost() {
        grid_cost_config p;
        p.deviation_cap = 5.0;
        p.contact_weight = 10.0;
        return p;
    }

    std::size_t proposals = 3;             ///< K
    mcts_config search = default_search();  ///< 200 iterations, 30 steps of 0.1 s, 5 steps per level; mean weight 0.3
    grid_cost_config cost = default_cost();  ///< alpha, beta, footprint (overwritten by the ego's box), outside rule, caps, contact weight (its box: contact_clearance)
    kinematic_bicycle_config vehicle{};   ///< wheelbase and limits; the box center is the reference point
    double accel_step = 0.5;               ///< candidate perturbation of the acceleration, m/s^2
    double steer_step = 0.1;               ///< candidate perturbation of the steering, rad
    int perturbation_levels = 1;           ///< offsets -n..n of each step (1: the paper's nine candidates)
    gaussian_control_noise noise{};        ///< rollout noise: 0.2 m/s^2, 0.03 rad
    input_layout layout{};                 ///< grid and raster channels (history 10, future 30)
    bool rasterize = true;                 ///< build X and E (needed by raster-based occupancy models)
    bool use_ego_size = true;              ///< footprint = the ego agent's box (else cost.footprint)
    double max_map_distance = 10.0;        ///< m: an ego farther from every lane centerline is "off the map"
    /// Refined costs this close to the lowest count as ties, broken by the proposal's score (2: about 2% of
    /// the footprint occupied; the paper preset: 0.05, i.e. the lowest cost up to rounding).
    double tie_margin = 2.0;
    /// m added to each side of the ego box in the cost (a safety buffer: the grid sees an overlap only
    /// where it covers cell centers, so a box that grazes another by less than a cell costs nothing).
    double footprint_margin = 0.3;
    /// m around the ego's own box that the contact term (cost.contact_weight) samples: the term's box is
    /// the footprint shrunk by max(0, footprint_margin - contact_clearance) on each side, i.e. the ego's
    /// box plus this clearance, at most the margined footprint. A little clearance catches contacts of a
    /// few centimetres, which the cell-center rasterization of both boxes can leave out.
    double contact_clearance = 0.2;
    /// Extra acceleration offsets (m/s^2) of the search's candidates, tried right after the zero offset
    /// (e.g. {-2, -4}: braking beyond the paper's +-0.5 m/s^2, which cannot stop a proposal that drives
    /// into a standing queue). Empty: the paper's candidates.
    std::vector<double> brake_offsets{-2.0, -4.0};
    /// Stop fallbacks: for each proposal and each deceleration here (m/s^2, < 0), the trajectory that
    /// brakes at it (limited by stop_jerk) along the proposal's steering is scored with the proposal's
    /// cost; when one costs less than the refined trajectory by more than tie_margin it replaces it. So
    /// a plan is never clearly worse, by its own cost, than stopping. Empty: none (the paper).
    std::vector<double> stop_decels{-6.0};
    /// Jerk limit of the stop fallbacks, m/s^3 (0: the vehicle's max_jerk). An emergency stop may brake
    /// harder and more suddenly than the comfort limit of the search's rollouts (NGSIM drivers braked with
    /// 15-20 m/s^3): the fallbacks run on a copy of the vehicle with this jerk limit and with accel_min
    /// lowered to the strongest stop deceleration. Only fallbacks that cost less than the refined plan
    /// replace it, so the search's trajectories keep the vehicle's limits.
    double stop_jerk = 20.0;
    /// A hold fallback: for each proposal, the trajectory that holds the current speed and heading (zero
    /// acceleration and steering, reached within the vehicle's comfort limits) is scored with the
    /// proposal's cost and replaces the refined trajectory on the stop fallbacks' rule (it is not a stop
    /// in the tie rule). Lane-following proposals that brake for a car merging beside the ego, and that
    /// re-center the ego in its lane towards that car, leave the search no candidate that drives on as
    /// the driver did; this is one. false: none (the paper).
    bool hold_fallback = true;
    /// Steer along the proposal's path by position (hype::path_steering_heuristic) rather than by time:
    /// a candidate slower than its proposal then stays on the proposal's path instead of cutting its
    /// curves and lane changes short; the stop fallbacks steer the same way. false: the paper's
    /// time-indexed actions.
    bool path_steering = true;
    /// The search's trajectory replaces its proposal only when it lowers the proposal's cost by more
    /// than this; otherwise the candidate is the proposal as proposed (simulated through the bicycle). A
    /// refinement that buys a negligible cost with a deviation from a lane-centered proposal is not
    /// taken. 0: the paper (any improvement is taken).
    double refine_margin = 2.0;
    /// Ties (see tie_margin) must also be ties in their nominal cost, the proposal's cost before the
    /// search. false: the paper's rule (refined cost and score only).
    bool tie_nominal = true;
    /// A lane change (a proposal with proposal::lane_change) is the plan only when its refined cost is
    /// lower than the best lane-keeping candidate's by more than this (select_candidate); a lane change
    /// that only ties, or wins by a little, gives way to keeping the lane. 0: the paper (any).
    double lane_change_margin = 2.0;
    /// Wall-clock budget of a whole cycle, seconds (0: none). The searches stop when the cycle has used
    /// it (each still returns at least its simulated proposal, and the fallbacks still run), so a cycle
    /// takes about its stages before the search plus this budget at most. Results then depend on the
    /// machine's speed; 0 keeps a cycle deterministic for a seed.
    double cycle_budget_s = 0.0;
    std::uint64_t seed = 0;                ///< searches draw from rng::derive(seed, k)
    unsigned threads = 1;                  ///< > 1: run the K searches in parallel

    /// The paper's method as published: every hype extension off (no footprint margin, the nine
    /// candidates of +-0.5 m/s^2 x +-0.1 rad, the maximum-over-time cost with an unbounded deviation term,
    /// no drivable-area term).
    [[nodiscard]] static planner_config paper() {
        planner_config c;
        c.footprint_margin = 0.0;
        c.brake_offsets.clear();
        c.stop_decels.clear();
        c.stop_jerk = 0.0;
        c.hold_fallback = false;
        c.search.mean_weight = 0.0;
        c.cost.deviation_cap = std::numeric_limits<double>::infinity();
        c.cost.off_road_weight = 0.0;
        c.cost.contact_weight = 0.0;
        c.contact_clearance = 0.0;
        c.tie_margin = 0.05;
        c.path_steering = false;
        c.refine_margin = 0.0;
        c.tie_nominal = false;
        c.lane_change_margin = 0.0;
        return c;
    }

    /// The preset named `name`: "hype" (the defaults) or "paper" (paper()). Throws
    /// hype::invalid_argument for another name.
    [[nodiscard]] static planner_config preset(std::string_view name) {
        if (name == "hype") return planner_config{};
        if (name == "paper") return paper();
        throw invalid_argument("planner_config::preset: unknown preset '" + std::string(name) + "' (hype, paper)");
    }

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        require_non_negative(footprint_margin, "planner_config.footprint_margin");
        require(footprint_margin <= 5.0, "planner_config.footprint_margin must be at most 5 m");
        require(contact_clearance >= 0.0 && contact_clearance <= 5.0,
                "planner_config.contact_clearance must be in [0, 5] m");
        require(brake_offsets.size() <= 16, "planner_config.brake_offsets has more than 16 entries");
        for (double b : brake_offsets)
            require(std::isfinite(b) && b < 0.0 && b >= -20.0, "planner_config.brake_offsets must be in [-20, 0) m/s^2");
        require(stop_decels.size() <= 16, "planner_config.stop_decels has more than 16 entries");
        for (double b : stop_decels)
            require(std::isfinite(b) && b < 0.0 && b >= -20.0, "planner_config.stop_decels must be in [-20, 0) m/s^2");
        require(std::isfinite(stop_jerk) && stop_jerk >= 0.0 && stop_jerk <= 100.0,
                "planner_config.stop_jerk must be in [0, 100] m/s^3");
        require(std::isfinite(refine_margin) && refine_margin >= 0.0,
                "planner_config.refine_margin must be finite and >= 0");
        require(lane_change_margin >= 0.0 && !std::isnan(lane_change_margin),
                "planner_config.lane_change_margin must be >= 0 (infinity: never change lanes by cost)");
        require(proposals >= 1 && proposals <= 64, "planner_config.proposals must be in [1, 64]");
        search.validate();
        cost.validate();
        vehicle.validate();
        require_positive(accel_step, "planner_config.accel_step");
        require_positive(steer_step, "planner_config.steer_step");
        require(perturbation_levels >= 0 && perturbation_levels <= 10,
                "planner_config.perturbation_levels must be in [0, 10]");
        layout.validate();
        require(static_cast<std::size_t>(layout.future_steps) >= search.horizon,
                "planner_config: layout.future_steps must cover the search horizon");
        require_positive(max_map_distance, "planner_config.max_map_distance");
        require_non_negative(tie_margin, "planner_config.tie_margin");
        require(threads >= 1 && threads <= 256, "planner_config.threads must be in [1, 256]");
        require(std::isfinite(cycle_budget_s) && cycle_budget_s >= 0.0,
                "planner_config.cycle_budget_s must be finite and >= 0");
    }
};

/// Wall-clock time of each stage of one cycle, seconds (the paper's runtime table).
struct stage_timings {
    double proposal = 0.0;
    double rasterization = 0.0;
    double occupancy = 0.0;
    double mcts = 0.0;
    double total = 0.0;
};

/// One proposal and what the planner made of it.
struct plan_candidate {
    proposal prop;                   ///< as proposed (ego frame)
    std::vector<control> nominal;    ///< its controls recovered by the bicycle's inverse
    search_result<ego_state, control> refined;  ///< the MCTS result: states (ego frame), controls, cost, stats
    bool stopped = false;            ///< `refined` is a stop fallback (planner_config::stop_decels), not the search's
};

/// The result of a planning cycle.
struct plan_result {
    std::vector<plan_candidate> candidates;  ///< one per proposal, in proposal order
    std::size_t best = 0;                    ///< index of the plan among the candidates
    trajectory plan;                         ///< the plan in the ego frame (states[0] = the ego now)
    double cost = 0.0;                       ///< its cost
    stage_timings timings;

    /// The plan's states in the world frame of the case.
    [[nodiscard]] std::vector<pose2> world_poses(const planning_case& c) const { return hype::world_poses(plan, c.ego_frame); }
};

/// The ego's current bicycle state in its own frame, from the case: speed and acceleration from the
/// log (acceleration from the last two speeds when the file has none), steering from the curvature of
/// the last second of history (atan(L kappa), clipped to the steering limit).
[[nodiscard]] inline ego_state current_ego_state(const planning_case& c, const kinematic_bicycle& bicycle) {
    // The whole history is the curvature's window.
    const recent_motion m = recent_motion_of(c.history, c.source ? c.source->dt : 0.1, {c.history.size() - 1, false});
    ego_state s{0.0, 0.0, 0.0, m.speed, 0.0, 0.0};
    s.accel = std::clamp(m.accel, bicycle.config().accel_min, bicycle.config().accel_max);
    if (m.distance > 1.0) {
        const double kappa = m.heading_change / m.distance;
        s.steer = std::clamp(bicycle.steer_for_curvature(kappa), -bicycle.config().max_steer,
                             bicycle.config().max_steer);
    }
    return s;
}

namespace detail {
// select_candidate's rule over the candidates that `keep` accepts; candidates.size() when it accepts none.
template <class Keep>
[[nodiscard]] std::size_t select_among(std::span<const plan_candidate> candidates, double tie_margin, bool tie_nominal, Keep keep) {
    const std::size_t k = candidates.size();
    double lowest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < k; ++i)
        if (keep(candidates[i])) lowest = std::min(lowest, candidates[i].refined.cost);
    double lowest_nominal = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < k; ++i)
        if (keep(candidates[i]) && candidates[i].refined.cost <= lowest + tie_margin)
            lowest_nominal = std::min(lowest_nominal, candidates[i].refined.nominal_cost);
    std::size_t best = k;
    for (std::size_t i = 0; i < k; ++i) {
        const plan_candidate& a = candidates[i];
        if (!keep(a) || a.refined.cost > lowest + tie_margin) continue;
        if (tie_nominal && a.refined.nominal_cost > lowest_nominal + tie_margin) continue;
        if (best == k) {
            best = i;
            continue;
        }
        const plan_candidate& b = candidates[best];
        if (a.stopped != b.stopped ? !a.stopped : a.prop.score > b.prop.score) best = i;
    }
    return best;
}
}  // namespace detail

/// The plan among refined candidates (not empty): the lowest refined cost; among the candidates within
/// `tie_margin` of it (e.g. several collision-free ones, whose costs differ only by rounding), the
/// best-scored proposal. A stop fallback wins a tie only when no tied candidate moves on. With
/// `tie_nominal`, a tie must also have a nominal cost (its proposal's own, before the search) within
/// `tie_margin` of the lowest nominal cost among the ties: a proposal that had to be refined out of a
/// conflict does not win on its score over one that had none. With `lane_change_margin` > 0, a lane
/// change (proposal::lane_change) so chosen is the plan only when its refined cost is lower than that of
/// the candidate the same rule chooses among those that keep the lane by more than the margin; otherwise
/// that one is (when there is one).
[[nodiscard]] inline std::size_t select_candidate(std::span<const plan_candidate> candidates, double tie_margin,
                                                  bool tie_nominal, double lane_change_margin = 0.0) {
    const std::size_t k = candidates.size();
    if (k == 0) throw invalid_argument("select_candidate: no candidate");
    const std::size_t best = detail::select_among(candidates, tie_margin, tie_nominal, [](const plan_candidate&) { return true; });
    if (!(lane_change_margin > 0.0) || !candidates[best].prop.lane_change) return best;
    const std::size_t keep =
        detail::select_among(candidates, tie_margin, tie_nominal, [](const plan_candidate& c) { return !c.prop.lane_change; });
    if (keep == k || candidates[best].refined.cost < candidates[keep].refined.cost - lane_change_margin) return best;
    return keep;
}

template <ProposalModel PM = lane_following_proposals, OccupancyModel OM = constant_velocity_occupancy,
          GridCostPolicy Cost = fast_grid_cost>
class planner {
public:
    using proposal_model_type = PM;
    using occupancy_model_type = OM;
    using cost_type = Cost;

    explicit planner(planner_config cfg = {}, PM proposal_model = PM{}, OM occupancy_model = OM{})
        : cfg_(std::move(cfg)), proposals_(std::move(proposal_model)), occupancy_(std::move(occupancy_model)),
          bicycle_(cfg_.vehicle), stop_search_(stop_bicycle(cfg_), stop_search_config(cfg_.search)) {
        cfg_.validate();
        offsets_ = control_perturbations(cfg_.accel_step, cfg_.steer_step, cfg_.perturbation_levels);
        std::vector<control> brakes;
        for (double b : cfg_.brake_offsets) brakes.push_back({b, 0.0});
        offsets_.insert(offsets_.begin() + 1, brakes.begin(), brakes.end());
    }

    [[nodiscard]] const planner_config& config() const noexcept { return cfg_; }
    [[nodiscard]] PM& proposal_model() noexcept { return proposals_; }
    [[nodiscard]] OM& occupancy_model() noexcept { return occupancy_; }
    [[nodiscard]] const kinematic_bicycle& bicycle() const noexcept { return bicycle_; }
    /// The occupancy predicted for candidate k in the last cycle.
    [[nodiscard]] const occupancy_volume& occupancy(std::size_t k) const {
        if (k >= slots_.size())
            throw invalid_argument("planner::occupancy: candidate " + std::to_string(k) + " of " +
                                   std::to_string(slots_.size()));
        return slots_[k]->occ;
    }
    /// The raster inputs X = [P | S] of the last cycle (empty unless `rasterize`; only S when just the
    /// off-road term needs it).
    [[nodiscard]] const raster_tensor& inputs() const noexcept { return x_; }
    /// The raster E of candidate k's proposal in the last cycle (empty unless `rasterize`).
    [[nodiscard]] const raster_tensor& proposal_raster(std::size_t k) const {
        if (k >= slots_.size())
            throw invalid_argument("planner::proposal_raster: candidate " + std::to_string(k) + " of " +
                                   std::to_string(slots_.size()));
        return slots_[k]->e;
    }

    /// Plans one cycle for case `c` along route `r` (world frame; may be empty). Throws
    /// hype::invalid_argument for a NaN or infinite ego state, an ego off the map, or a proposal model
    /// that returns no proposal. A scene without other agents is valid.
    [[nodiscard]] plan_result plan(const planning_case& c, const route& r) {
        using clock = std::chrono::steady_clock;
        const auto t0 = clock::now();
        check_case(c);
        plan_result out;

        // 2. Proposals.
        auto t = clock::now();
        std::vector<proposal> props = proposals_.propose(c, r, cfg_.proposals);
        if (props.empty()) throw invalid_argument("planner: the proposal model returned no proposal");
        if (props.size() > cfg_.proposals) props.resize(cfg_.proposals);
        for (const proposal& p : props) {
            if (p.traj.states.size() < cfg_.search.horizon + 1)
                throw invalid_argument("planner: a proposal has " + std::to_string(p.traj.states.size()) +
                                       " states, the horizon needs " + std::to_string(cfg_.search.horizon + 1));
            for (const ego_state& s : p.traj.states) {
                if (!s.is_finite()) throw invalid_argument("planner: a proposal has a NaN or infinite state");
                if (!(std::abs(s.x) < max_proposal_distance && std::abs(s.y) < max_proposal_distance))
                    throw invalid_argument("planner: a proposal has a state at (" + std::to_string(s.x) + ", " + std::to_string(s.y) +
                                           ") m in the ego frame, farther than 1e6 m from the ego");
            }
        }
        out.timings.proposal = seconds_since(t);
        const std::size_t k = props.size();
        ensure_slots(k);

        // 3. Raster inputs: X once, E per proposal.
        t = clock::now();
        const agent& ego_agent = c.ego_agent();
        if (cfg_.use_ego_size) require_vehicle_box(ego_agent);  // the footprint is its box
        // The off-road term reads the drivable channel of S, so it needs the static world even when the
        // occupancy model reads no rasters.
        const bool off_road = cfg_.cost.off_road_weight > 0.0;
        if ((cfg_.rasterize || off_road) && x_.empty()) x_ = make_input_tensor(cfg_.layout);
        if (!cfg_.rasterize && off_road) build_static_world(c.source->map, c.ego_frame, cfg_.layout, x_, ws_);
        if (cfg_.rasterize) {
            build_input(c, cfg_.layout, x_, ws_);
            for (std::size_t i = 0; i < k; ++i) {
                slot& sl = *slots_[i];
                if (sl.e.empty()) sl.e = make_proposal_tensor(cfg_.layout);
                sl.poses.resize(static_cast<std::size_t>(cfg_.layout.future_steps));
                for (std::size_t j = 0; j < sl.poses.size(); ++j)
                    sl.poses[j] = props[i].traj.states[std::min(j + 1, props[i].traj.states.size() - 1)].pose();
                build_ego_proposal(sl.poses, ego_agent.length, ego_agent.width, cfg_.layout, sl.e);
            }
        }
        out.timings.rasterization = seconds_since(t);

        // 4. Occupancy per proposal.
        t = clock::now();
        occupancy_context ctx;
        ctx.scene_case = &c;
        ctx.inputs = cfg_.rasterize ? &x_ : nullptr;
        ctx.grid = cfg_.layout.grid;
        ctx.steps = cfg_.search.horizon;
        ctx.dt = cfg_.search.dt;
        if constexpr (SplitOccupancyModel<OM>) occupancy_.encode(ctx);
        for (std::size_t i = 0; i < k; ++i) {
            slot& sl = *slots_[i];
            if (sl.occ.grid() != ctx.grid || sl.occ.steps() != ctx.steps)
                sl.occ.reset(ctx.grid, ctx.steps);
            else
                sl.occ.clear();
            const raster_tensor* e = cfg_.rasterize ? &sl.e : nullptr;
            if constexpr (SplitOccupancyModel<OM>)
                occupancy_.decode(ctx, props[i], e, sl.occ);
            else
                occupancy_.predict(ctx, props[i], e, sl.occ);
        }
        out.timings.occupancy = seconds_since(t);

        // 5. One search per proposal.
        t = clock::now();
        const ego_state root = current_ego_state(c, bicycle_);
        out.candidates.resize(k);
        for (std::size_t i = 0; i < k; ++i) {
            out.candidates[i].prop = std::move(props[i]);
            slot& sl = *slots_[i];
            sl.nominal = controls_from_states(bicycle_, out.candidates[i].prop.traj.states, cfg_.search.dt);
            sl.heuristic.set_offsets(offsets_);
            sl.heuristic.set_nominal(sl.nominal);
            if (cfg_.path_steering)
                sl.heuristic.set_path(out.candidates[i].prop.traj.states);
            else
                sl.heuristic.clear_path();
            sl.footprint = cfg_.use_ego_size ? vehicle_footprint{ego_agent.length, ego_agent.width, 0.0} : cfg_.cost.footprint;
            sl.footprint.length += 2.0 * cfg_.footprint_margin;
            sl.footprint.width += 2.0 * cfg_.footprint_margin;
            prepare_cost(sl, out.candidates[i].prop);
        }
        // The cycle's budget: parallel searches share its end; sequential ones each get an equal share of
        // what is left when they start.
        const bool parallel = cfg_.threads > 1 && k > 1;
        const auto cycle_end = t0 + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(cfg_.cycle_budget_s));
        auto search_one = [&](std::size_t i) {
            slot& sl = *slots_[i];
            if (cfg_.cycle_budget_s > 0.0) {
                auto d = cycle_end;
                const auto now = clock::now();
                if (!parallel && now < cycle_end) d = now + (cycle_end - now) / static_cast<int>(k - i);
                sl.search->set_deadline(d);
            } else {
                sl.search->clear_deadline();
            }
            const structured_rollout rollout(sl.heuristic, cfg_.noise);
            rng g = rng::derive(cfg_.seed, i);
            search_result<ego_state, control>& r = out.candidates[i].refined;
            sl.search->search_into(root, sl.heuristic, *sl.cost, rollout, g, r);
            if (cfg_.refine_margin > 0.0 && r.cost >= r.nominal_cost - cfg_.refine_margin && r.cost < r.nominal_cost)
                r.cost = sl.search->simulate(
                    root, [&](std::size_t t, const ego_state& s) { return sl.heuristic.nominal(t, s); }, *sl.cost,
                    r.states, r.controls);
            out.candidates[i].nominal = sl.nominal;
            out.candidates[i].stopped = try_stops(sl, root, out.candidates[i].refined);
        };
        if (parallel) {
            // The pool lives across cycles (threads start once, not every cycle).
            if (!pool_) pool_ = std::make_unique<thread_pool>(cfg_.threads);
            pool_->parallel_for(k, [&](std::size_t b, std::size_t e) {
                for (std::size_t i = b; i < e; ++i) search_one(i);
            });
        } else {
            for (std::size_t i = 0; i < k; ++i) search_one(i);
        }
        out.timings.mcts = seconds_since(t);

        // 6. The plan.
        out.best = select_candidate(out.candidates, cfg_.tie_margin, cfg_.tie_nominal, cfg_.lane_change_margin);
        const search_result<ego_state, control>& best = out.candidates[out.best].refined;
        out.plan.dt = cfg_.search.dt;
        out.plan.states = best.states;
        out.plan.controls = best.controls;
        out.cost = best.cost;
        out.timings.total = seconds_since(t0);
        return out;
    }

private:
    // Per-proposal workspace, reused across cycles.
    struct slot {
        path_steering_heuristic<control> heuristic;
        std::vector<control> nominal;
        std::unique_ptr<Cost> cost;
        std::unique_ptr<mcts<kinematic_bicycle>> search;
        occupancy_volume occ;
        raster_tensor e;
        std::vector<pose2> poses;
        vehicle_footprint footprint{};
        std::vector<ego_state> stop_states;
        std::vector<control> stop_controls;
    };

    static double seconds_since(std::chrono::steady_clock::time_point t) {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    }

    void check_case(const planning_case& c) const {
        if (!c.source || c.history.empty()) throw invalid_argument("planner: empty planning case");
        const agent_state& e = c.current();
        if (!e.is_finite())
            throw invalid_argument("planner: the ego state is NaN or infinite");
        for (const agent_state& h : c.history)
            if (!h.is_finite())
                throw invalid_argument("planner: the ego history has a NaN or infinite state");
        const lane_map& map = c.source->map;
        if (!map.empty() && !map.nearest_centerline(e.position(), cfg_.max_map_distance))
            throw invalid_argument("planner: the ego at (" + std::to_string(e.x) + ", " + std::to_string(e.y) +
                                   ") is off the map (no lane centerline within " +
                                   std::to_string(cfg_.max_map_distance) + " m)");
    }

    // Scores the stop fallbacks (and the hold fallback) of a slot; replaces `best` when one costs less, and
    // returns whether `best` is now a stop.
    bool try_stops(slot& sl, const ego_state& root, search_result<ego_state, control>& best) {
        bool stopped = false;
        // The fallback just simulated into the slot's buffers replaces `best` when it costs less by more
        // than the tie margin.
        auto take_if_cheaper = [&](double total) {
            if (!(total + cfg_.tie_margin < best.cost)) return false;
            best.states.assign(sl.stop_states.begin(), sl.stop_states.end());
            best.controls.assign(sl.stop_controls.begin(), sl.stop_controls.end());
            best.cost = total;
            return true;
        };
        for (double decel : cfg_.stop_decels)
            if (take_if_cheaper(stop_search_.simulate(
                    root, [&](std::size_t t, const ego_state& s) { return control{decel, sl.heuristic.nominal(t, s).steer}; },
                    *sl.cost, sl.stop_states, sl.stop_controls)))
                stopped = true;
        if (cfg_.hold_fallback &&
            take_if_cheaper(sl.search->simulate(root, [&](std::size_t, const ego_state&) { return control{0.0, 0.0}; },
                                                *sl.cost, sl.stop_states, sl.stop_controls)))
            stopped = false;  // the held speed moves on: not a stop
        return stopped;
    }

    // The vehicle the stop fallbacks drive: the planner's, with the stop jerk limit and accel_min down to
    // the strongest stop deceleration. (The constructor's body validates the configuration: a bad stop
    // value leaves this vehicle valid and is reported there, by name.)
    static kinematic_bicycle stop_bicycle(const planner_config& c) {
        kinematic_bicycle_config v = c.vehicle;
        if (c.stop_jerk > 0.0) v.max_jerk = c.stop_jerk;
        for (double d : c.stop_decels) v.accel_min = std::min(v.accel_min, d);
        return kinematic_bicycle(v);
    }
    static mcts_config stop_search_config(mcts_config m) {
        m.iterations = 1;  // only simulate() is used: no tree
        return m;
    }

    void ensure_slots(std::size_t k) {
        while (slots_.size() < k) {
            auto sl = std::make_unique<slot>();
            sl->search = std::make_unique<mcts<kinematic_bicycle>>(bicycle_, cfg_.search);
            sl->footprint = cfg_.cost.footprint;
            slots_.push_back(std::move(sl));
        }
    }

    void prepare_cost(slot& sl, const proposal& p) {
        grid_cost_config cp = cfg_.cost;
        cp.footprint = sl.footprint;
        cp.contact_inset = std::max(0.0, cfg_.footprint_margin - cfg_.contact_clearance);  // ego box + clearance
        if (!sl.cost) {
            sl.cost = std::make_unique<Cost>(cp);
        } else if (sl.cost->config().footprint.length != cp.footprint.length ||
                   sl.cost->config().footprint.width != cp.footprint.width ||
                   sl.cost->config().contact_inset != cp.contact_inset) {
            sl.cost->set_config(cp);  // keeps the volume's buffers
        }
        if constexpr (requires(Cost& a) { a.use_table(std::shared_ptr<const footprint_table>{}); a.table(); }) {
            // Footprint tables depend only on the box: keep the last few, shared by all slots.
            if (!sl.cost->table() || sl.cost->table()->length() != cp.footprint.length ||
                sl.cost->table()->width() != cp.footprint.width)
                for (const auto& tb : tables_)
                    if (sl.cost->use_table(tb)) break;
            sl.cost->set_occupancy(sl.occ.view());
            const auto& tb = sl.cost->table();
            if (tb && std::find(tables_.begin(), tables_.end(), tb) == tables_.end()) {
                if (tables_.size() >= 16) tables_.erase(tables_.begin());
                tables_.push_back(tb);
            }
        } else {
            sl.cost->set_occupancy(sl.occ.view());
        }
        if constexpr (requires(Cost& a) { a.set_drivable_area(std::span<const float>{}, grid_spec{}); }) {
            if (cfg_.cost.off_road_weight > 0.0)
                sl.cost->set_drivable_area(x_.channel(cfg_.layout.drivable_channel()), cfg_.layout.grid);
        }
        sl.cost->set_reference(p.traj.states);
    }

    planner_config cfg_;
    PM proposals_;
    OM occupancy_;
    kinematic_bicycle bicycle_;
    mcts<kinematic_bicycle> stop_search_;  // prices the stop fallbacks (simulate() is const: shared by the K searches)
    std::vector<control> offsets_;
    std::vector<std::unique_ptr<slot>> slots_;
    raster_tensor x_;
    raster_workspace ws_;
    std::vector<std::shared_ptr<const footprint_table>> tables_;
    std::unique_ptr<thread_pool> pool_;  // the K searches' threads when cfg_.threads > 1
};

/// The default HYPE planner: lane-following proposals, ego-conditioned constant-velocity occupancy,
/// the fast cost policy. (The conditioning is the occupancy model's default: constant_velocity_config::ego_conditioned.)
using hype_planner = planner<lane_following_proposals, constant_velocity_occupancy, fast_grid_cost>;

}  // namespace hype
