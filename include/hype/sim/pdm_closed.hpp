#pragma once
/// \file
/// PDM-Closed (Dauner et al., "Parting with Misconceptions about Learning-based Vehicle Motion
/// Planning", CoRL 2023) re-implemented as a closed-loop planning method for hype's simulator
/// (issue 12). Read from autonomousvision/tuplan_garage @ b51d5d0, tuplan_garage/planning/simulation/
/// planner/pdm_planner/: abstract_pdm_closed_planner.py, proposal/{pdm_generator,batch_idm_policy}.py,
/// observation/{pdm_observation,pdm_object_manager}.py, simulation/pdm_simulator.py,
/// scoring/{pdm_scorer,pdm_scorer_utils,pdm_comfort_metrics}.py, utils/{pdm_path,pdm_emergency_brake}.py;
/// constants from config/simulation/planner/pdm_closed_planner.yaml (project spec
/// docs: ../shared/specs/closed-loop.md, sections 3 and 4).
///
/// Each plan() (every 0.1 s in closed loop):
///  1. Paths. The route's centerline, as a discrete path (its vertices, each with the heading of the
///     segment that starts there, unwrapped), and one copy per lateral offset, every vertex moved by the
///     offset along its left normal (PDM's parallel_discrete_path). Poses on a path interpolate x, y and
///     heading linearly in arc length, clipped to [1e-5, length] (PDMPath.interpolate).
///  2. Target speeds. speed_limit_fraction x the speed limit of the starting lane (fallback 15 m/s
///     without one).
///  3. Observation. The other agents of the case's current step within map_radius of the ego's box
///     center, the nearest max_vehicles vehicles / max_pedestrians pedestrians / max_bicycles bicycles
///     / max_static_objects static objects; agents move at constant velocity along their box heading
///     (the box does not turn), static objects stand. Time index k reads the forecast at
///     (k / observation_sample_interval) x observation_sample_interval x dt (PDM's 2-step resolution).
///     Tracks the ego's box touches now join a per-episode "collided" list and are ignored from then on.
///  4. Proposals: every (path, fraction) pair, path-major (proposal index = path x fractions + fraction).
///     The rear axle follows the path with an IDM profile: progress x_0 = the rear axle's projection onto
///     the path, v_0 = the ego's speed; per step x' = x + dt v, v' = v + dt clip(a_max (1 - (v/v_t)^10 -
///     (s*/s)^2), -b, a_max) with s* = s0 + v T + v (v - v_l) / (2 sqrt(a_max b)) and s = max(x_l - x -
///     r_l, s0); v is not clipped at 0 (as PDM). The leader is recomputed every leader_update_interval
///     steps: among the objects whose box at that time meets the path's corridor (the path from x_0 over
///     max target speed x trajectory horizon, widened by the ego's half width with square ends), those
///     whose center projects ahead of the proposal's progress, the nearest to the ego's box by polygon
///     distance: x_l = x + distance, v_l = its speed projected on the ego heading (0 for static objects),
///     r_l = 0; with none, the path's end is a stopped leader with r_l = ego length / 2.
///  5. Simulation: each proposal's first proposal_poses steps are tracked from the ego's current state
///     (pose, speed, acceleration from the case; steering atan(L kappa) of the last second, as the
///     simulator's initial state) by hype's two_stage_controller (nuPlan's LQR + lagged bicycle, the
///     configured constants): at step k the reference is the proposal's rear-axle poses k..proposal_poses.
///  6. Scoring (PDMScorer) of the simulated states 0..proposal_poses:
///     - ego areas per state: in multiple lanes (corners in more than one drivable lane and no lane holds
///       all four), in non-drivable area (a corner in no drivable lane), in oncoming traffic (the center
///       in no on-route drivable lane);
///     - multipliers: no at-fault collision (1; 0 for an agent, static_object_collision_score for a
///       static object; at fault: active front, stopped track, or active lateral while in multiple lanes
///       or non-drivable area; classify_collision and collision_at_fault of eval/collision.hpp), drivable area (0 if any state has
///       a corner outside), driving direction (the largest distance driven in one contiguous stretch of
///       oncoming-traffic states: < 2 m -> 1, < 6 m -> 0.5, else 0);
///     - weighted: progress (the box center's projection onto the centerline, last minus first state,
///       clipped at 0, times the multipliers, over the best proposal's; all 1 (0 where the multipliers
///       are 0) when the best is <= 0.1 m), TTC (0 if the ego box moved on at its speed for 0, 0.3, 0.6,
///       0.9 s meets an object at that time that is ahead (< 30 deg) or, in multiple lanes or
///       non-drivable area, not behind (<= 150 deg); states below 5e-3 m/s are skipped; an object met
///       but not relevant is ignored for the rest of that proposal), comfort (PDM's six bounds on
///       Savitzky-Golay filtered signals of the simulated states, see pdm_comfort);
///     - score = multipliers x (5 progress + 5 TTC + 2 comfort) / 12. The best is the first maximum.
///  7. Emergency brake: if the best proposal's time to an at-fault collision is <= 2 s and the ego's
///     speed <= 5 m/s, a braking trajectory (pdm_emergency_brake_velocity) replaces it.
///  8. Output: the best proposal unrolled by the same IDM to trajectory_poses steps.
///
/// plan_with() scores extra candidates (trajectories of another planner, such as HYPE's refined ones:
/// sim/scored_hybrid.hpp) with the same controller and rules beside PDM's 15 proposals, and returns the
/// chosen one as given when it is one of them.
///
/// What plan() returns: method_output::plan with dt = 0.1 s and trajectory_poses + 1 = 81 states (0 to
/// 8 s) in the case's ego frame, each the box center of the proposal's rear-axle pose (states[0] is the
/// rear axle's projection onto the chosen path, moved to the box center: not the ego's own pose),
/// speed max(0, IDM speed), accel the IDM acceleration of the step that starts there (the last repeats
/// the one before), steer 0. The emergency trajectory has the same 81 states, at k dt the box center
/// moved by u k dt straight along the current heading, u = pdm_emergency_brake_velocity (negative u
/// goes backwards: the tracker then brakes), speed max(0, u), accel 0. method_output::cost is 1 - the
/// best score.
///
/// State across calls: the collided-track list, as PDM's observation. It is cleared by reset() (a new
/// episode) and when a case is not the continuation of the previous one (another ego, or a step that is
/// not the previous + 1).
///
/// Deviations from tuplan_garage (the scenes force the first ones):
///  - No traffic lights (no red-light obstacles), no INTERSECTION layer (the TTC's lateral branch fires
///    only in multiple lanes or non-drivable area), no carparks, no lane connectors or roadblocks. The
///    drivable lanes are those whose polygon comes within map_radius of the ego's center (PDM: every
///    lane of a roadblock or connector within the radius); on-route lanes are the route's lanes and
///    their same-direction neighbours, transitively (PDM: the lanes of the route's roadblocks).
///  - Object types: hype's `other` class is a static object; pedestrian and bicycle are agents with
///    their caps; every other class (unknown and motorcycle included) is a vehicle.
///  - The centerline is the route passed in (PDM: a Dijkstra search over the route's roadblocks from the
///    starting lane at the first iteration). Its discrete path is the route's vertices with the heading
///    of their outgoing segment (PDM: the map's baseline paths, densely sampled).
///  - The starting lane (speed limit): the on-route drivable lane containing the rear axle with the least
///    heading error (its centerline heading at the projection; PDM: at the nearest baseline vertex),
///    else the first on-route lane containing the box center, else the on-route lane whose polygon is
///    nearest to the box center (PDM: to the ego's footprint).
///  - The corridor is the exact substring [x_0, x_0 + reach] (PDM's fast path keeps only the vertices
///    inside it, which is the same for dense baselines) and is the union of one rectangle per segment,
///    each extended by half the width at both ends (shapely's buffer has square caps and round joins).
///  - The in-planner simulation is hype's two_stage_controller, refitting its profiles to the remaining
///    poses at every step (PDM's batch LQR fits them once over the 41 poses and reads them at k + 10),
///    with the configured tracker (hype's default measures errors at the nearest reference point), a
///    bicycle that does not reverse, and the ego's vehicle (vehicle_geometry::scaled_for_box by default,
///    as the simulator; PDM: the Pacifica).
///  - Comfort: no rounding to 8 decimals. The simulated lateral acceleration is 0 (kinematic bicycle),
///    as in PDM, so the lateral-acceleration bound always holds and is not filtered.
///  - The output states carry the IDM speed and acceleration (PDM's carry none; trackers read the poses).
/// Kept on purpose (tuplan_garage's behaviour): the IDM exponent 10; the first IDM step sees a leader at
/// progress 0 with speed 0 and so brakes at decel_max when moving (the leader array's step 0 is never
/// filled; first_step_leader_quirk = false fills it); ties go to the first proposal (the centerline at
/// 0.2 of the limit), which is what is chosen when every score is 0 (e.g. the ego's box is already
/// partly off the lanes).
///
/// The parts, each a header of hype/sim/pdm/ named for its upstream module: config.hpp (the constants),
/// observation.hpp (step 3), generator.hpp (paths and IDM proposals: steps 1, 2, 4), scorer.hpp (step 6),
/// emergency_brake.hpp (step 7); this header is the planner (steps 5 and 8, and plan_with()).
///
/// Cost: allocation-free after the first plan of an episode with a given map and route size; every
/// buffer is a member, reserved in the constructor or grown once (the returned trajectory is the one
/// allocation per call). Deterministic.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/planner/method.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"
#include "hype/sim/controller.hpp"
#include "hype/sim/pdm/config.hpp"
#include "hype/sim/pdm/emergency_brake.hpp"
#include "hype/sim/pdm/generator.hpp"
#include "hype/sim/pdm/observation.hpp"
#include "hype/sim/pdm/scorer.hpp"

namespace hype::sim {

/// What the last pdm_closed_method::plan saw and chose.
struct pdm_closed_diagnostics {
    std::vector<pdm_proposal_score> proposals;  ///< every proposal's score, in proposal order
    std::size_t best = 0;                       ///< the chosen proposal
    bool emergency_brake = false;               ///< the braking trajectory replaced it
    double speed_limit = 0.0;                   ///< m/s, the starting lane's (or the fallback)
    bool speed_limit_from_map = false;          ///< false: the fallback
    std::size_t objects = 0;                    ///< objects in the observation
    std::size_t collided_tracks = 0;            ///< tracks on the episode's collided list
};

/// An extra candidate that pdm_closed_method::plan_with() keeps unless the best score beats its score by
/// more than `margin` (candidate: an index into the extra candidates; npos: none, the best score wins).
/// With a finite `max_end_offset` (m), an extra candidate whose simulated box center ends farther than
/// this from the centerline of the lane it is on (lane_map::lane_of), or on no lane, gets in_lane = 0:
/// one that ends straddling two lanes is not chosen. PDM's own proposals are never so checked.
struct pdm_preference {
    static constexpr std::size_t npos = std::numeric_limits<std::size_t>::max();
    std::size_t candidate = npos;
    double margin = 0.0;
    double max_end_offset = std::numeric_limits<double>::infinity();
};

/// PDM-Closed as a planning method (see the file comment), named "pdm-closed".
class pdm_closed_method final : public planning_method {
public:
    /// Validates `cfg` (hype::invalid_argument naming the field) and reserves every buffer.
    explicit pdm_closed_method(pdm_closed_config cfg = {})
        : c_((cfg.validate(), std::move(cfg))),
          np_(c_.proposals()),
          cap_(np_ + max_extra_candidates),
          nt_(static_cast<std::size_t>(c_.trajectory_poses) + 1),
          ns_(static_cast<std::size_t>(c_.proposal_poses) + 1),
          controller_(c_.controller),
          observation_(c_),
          generator_(c_, cap_),
          scorer_(c_) {
        sim_.resize(cap_ * ns_);
        reference_.reserve(nt_);
        diag_.proposals.reserve(cap_);
        diag_.proposals.resize(np_);
    }

    /// "pdm-closed".
    [[nodiscard]] std::string name() const override { return "pdm-closed"; }

    /// The constants.
    [[nodiscard]] const pdm_closed_config& config() const noexcept { return c_; }

    /// What the last plan() saw and chose.
    [[nodiscard]] const pdm_closed_diagnostics& last() const noexcept { return diag_; }

    /// A new episode: forgets the collided tracks (plan() does so itself when a case does not continue
    /// the previous one: another ego, or a step that is not the previous + 1).
    void reset(const scene& /*sc*/, std::size_t /*ego*/) override {
        observation_.reset();
        continues_ = false;
    }

    /// One PDM-Closed cycle (see the file comment for the algorithm and the returned states). Throws
    /// hype::invalid_argument for an empty case, an empty route, or a NaN or infinite state, pose, box
    /// or route point.
    [[nodiscard]] method_output plan(const planning_case& c, const route& r) override { return plan_with(c, r, {}); }

    /// At most this many extra candidates per plan_with().
    static constexpr std::size_t max_extra_candidates = 32;

    /// One PDM-Closed cycle whose scorer also weighs `extra` candidates beside PDM's own proposals: each
    /// is a trajectory in the case's ego frame (box center states from the ego's pose at state 0, at the
    /// proposals' dt), tracked by the same controller and scored by the same rules. A candidate shorter
    /// than proposal_poses + 1 states is continued straight on at its last speed and heading for the
    /// scorer. They come after PDM's proposals, so a tie goes to PDM's proposal (with no extra candidate
    /// this is plan()). With a `prefer`red candidate, that one is chosen instead of the best whenever its
    /// score is at least the best score less prefer.margin. last().proposals then holds PDM's proposals
    /// followed by the extra candidates (path = extra_path, fraction = the candidate's index); when an
    /// extra one is chosen and the emergency brake does not engage, the plan is that candidate's states as
    /// given. Throws hype::invalid_argument for more than max_extra_candidates, a candidate with fewer than
    /// 2 states, another dt, or a NaN or infinite state, a preferred index out of range, a negative or
    /// NaN margin, or a max_end_offset that is not > 0 (and plan()'s errors).
    [[nodiscard]] method_output plan_with(const planning_case& c, const route& r, std::span<const trajectory> extra,
                                          pdm_preference prefer = {}) {
        const auto t0 = std::chrono::steady_clock::now();
        check_input(c, r);
        check_extra(extra);
        if (prefer.candidate != pdm_preference::npos && prefer.candidate >= extra.size())
            throw invalid_argument("pdm-closed: the preferred candidate " + std::to_string(prefer.candidate) + " is not among the " +
                                   std::to_string(extra.size()) + " extra candidates");
        if (!(prefer.margin >= 0.0)) throw invalid_argument("pdm-closed: the preference margin must be >= 0");
        if (!(prefer.max_end_offset > 0.0)) throw invalid_argument("pdm-closed: max_end_offset must be > 0");
        const scene& sc = *c.source;
        const lane_map& map = sc.map;
        if (!continues_ || c.ego != last_ego_ || c.step != last_step_ + 1) observation_.reset();
        continues_ = true;
        last_ego_ = c.ego;
        last_step_ = c.step;

        // The vehicle, the controller and the ego's state.
        const agent& me = c.ego_agent();
        geo_ = c_.scale_vehicle_to_ego ? vehicle_geometry::scaled_for_box(me.length, me.width) : vehicle_geometry::pacifica();
        if (!(controller_.config().tracker.wheelbase == geo_.wheelbase && controller_.config().bicycle.wheelbase == geo_.wheelbase)) {
            two_stage_controller_config cc = c_.controller;
            cc.tracker.wheelbase = geo_.wheelbase;
            cc.bicycle.wheelbase = geo_.wheelbase;
            controller_ = two_stage_controller(cc);
        }
        const sim_ego_state ego = current_state(c);
        const pose2 ego_center = ego.center(geo_.rear_to_center);

        // Paths, lanes, speed limit, observation.
        generator_.build_paths(r);
        observation_.select_lanes(map, r, ego_center);
        const pdm_speed_limit limit = observation_.speed_limit(map, ego, ego_center);
        observation_.observe(c, ego_center, geo_);

        // Proposals.
        generator_.propose({ego.x, ego.y}, ego.speed, limit.value, observation_, geo_);
        const std::size_t nf = c_.speed_limit_fractions.size();
        for (std::size_t k = 0; k < np_; ++k) {
            pdm_proposal_score& s = diag_.proposals[k];
            s = {};
            s.path = k / nf;
            s.fraction = k % nf;
            s.target_velocity = generator_.target(k);
        }

        // The extra candidates, as rear-axle reference poses.
        diag_.proposals.resize(np_ + extra.size());
        for (std::size_t e = 0; e < extra.size(); ++e) add_extra(np_ + e, e, extra[e], c);

        // Simulate and score.
        for (std::size_t k = 0; k < diag_.proposals.size(); ++k) simulate(k, ego);
        for (std::size_t k = 0; k < diag_.proposals.size(); ++k)
            scorer_.score(diag_.proposals[k], std::span<const sim_ego_state>(&sim_[k * ns_], ns_), map, observation_,
                          generator_.centerline(), geo_);
        if (std::isfinite(prefer.max_end_offset))
            for (std::size_t k = np_; k < diag_.proposals.size(); ++k) {
                const auto m = map.lane_of(sim_[k * ns_ + ns_ - 1].center(geo_.rear_to_center));
                if (!m || std::abs(m->projection.lateral) > prefer.max_end_offset) diag_.proposals[k].in_lane = 0.0;
            }
        pdm_aggregate_scores(diag_.proposals, c_);
        std::size_t best = pdm_best_proposal(diag_.proposals);
        if (prefer.candidate != pdm_preference::npos &&
            diag_.proposals[np_ + prefer.candidate].score >= diag_.proposals[best].score - prefer.margin)
            best = np_ + prefer.candidate;
        diag_.best = best;
        diag_.speed_limit = limit.value;
        diag_.speed_limit_from_map = limit.from_map;
        diag_.objects = observation_.objects().size();
        diag_.collided_tracks = observation_.collided_tracks();

        method_output out;
        out.plan.dt = c_.dt;
        out.plan.states.reserve(nt_);
        out.cost = 1.0 - diag_.proposals[best].score;
        diag_.emergency_brake = pdm_emergency_brake_engages(diag_.proposals[best].time_to_collision, ego.speed, c_);
        if (diag_.emergency_brake) {
            const double u = pdm_emergency_brake_velocity(ego.speed, ego.accel, c_);
            for (std::size_t t = 0; t < nt_; ++t)
                out.plan.states.push_back({u * c_.dt * static_cast<double>(t), 0.0, 0.0, std::max(0.0, u), 0.0, 0.0});
        } else if (best >= np_) {
            out.plan.states.assign(extra[best - np_].states.begin(), extra[best - np_].states.end());
        } else {
            const std::size_t p = diag_.proposals[best].path, f = diag_.proposals[best].fraction;
            if (nt_ > ns_) generator_.unroll(p, f, f + 1, ns_, nt_ - 1, observation_, geo_);
            for (std::size_t t = 0; t < nt_; ++t) {
                const pose2& q = generator_.pose(best, t);
                const pose2 w{q.x + geo_.rear_to_center * std::cos(q.heading), q.y + geo_.rear_to_center * std::sin(q.heading), q.heading};
                const pose2 l = c.ego_frame.to_local(w);
                const double a = generator_.accel(best, std::min(t, nt_ - 2));
                out.plan.states.push_back({l.x, l.y, l.heading, std::max(0.0, generator_.velocity(best, t)), a, 0.0});
            }
        }
        out.timings.total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return out;
    }

private:
    void check_input(const planning_case& c, const route& r) const {
        if (!c.source) throw invalid_argument("pdm-closed: empty planning case (no scene)");
        if (c.history.empty()) throw invalid_argument("pdm-closed: the planning case has no ego history");
        if (c.ego >= c.source->agents.size()) throw invalid_argument("pdm-closed: the case's ego index is out of range");
        for (const agent_state& s : c.history)
            if (!s.is_finite()) throw invalid_argument("pdm-closed: an ego history state is NaN or infinite");
        const agent& me = c.ego_agent();
        if (!(std::isfinite(me.length) && me.length > 0.0 && std::isfinite(me.width) && me.width > 0.0))
            throw invalid_argument("pdm-closed: the ego's box must have a positive, finite length and width");
        if (r.empty() || r.s.size() != r.centerline.size())
            throw invalid_argument("pdm-closed: the route is empty (fewer than 2 centerline points)");
        for (const vec2& p : r.centerline)
            if (!p.allFinite()) throw invalid_argument("pdm-closed: a route centerline point is NaN or infinite");
        if (!(r.length() > 0.0) || !std::isfinite(r.length())) throw invalid_argument("pdm-closed: the route has no length");
        for (std::size_t i : c.others) {
            if (i >= c.source->agents.size()) throw invalid_argument("pdm-closed: an agent index of the case is out of range");
            const agent& a = c.source->agents[i];
            const agent_state* s = a.state_at(c.step);
            if (!s) continue;
            if (!s->is_finite())
                throw invalid_argument("pdm-closed: agent " + std::to_string(a.id) + " has a NaN or infinite state");
            if (!(std::isfinite(a.length) && a.length > 0.0 && std::isfinite(a.width) && a.width > 0.0))
                throw invalid_argument("pdm-closed: agent " + std::to_string(a.id) + " has a non-positive or NaN box");
        }
    }

    void check_extra(std::span<const trajectory> extra) const {
        if (extra.size() > max_extra_candidates)
            throw invalid_argument("pdm-closed: " + std::to_string(extra.size()) + " extra candidates, at most " +
                                   std::to_string(max_extra_candidates));
        for (std::size_t e = 0; e < extra.size(); ++e) {
            const trajectory& t = extra[e];
            if (t.states.size() < 2)
                throw invalid_argument("pdm-closed: extra candidate " + std::to_string(e) + " has fewer than 2 states");
            if (!(std::abs(t.dt - c_.dt) <= 1e-9))
                throw invalid_argument("pdm-closed: extra candidate " + std::to_string(e) + " has dt " + std::to_string(t.dt) +
                                       " s, the proposals' is " + std::to_string(c_.dt) + " s");
            for (std::size_t i = 0; i < t.states.size(); ++i)
                if (!t.states[i].is_finite())
                    throw invalid_argument("pdm-closed: extra candidate " + std::to_string(e) + " has a NaN or infinite state " +
                                           std::to_string(i));
        }
    }

    // Extra candidate e as proposal slot k: its first proposal_poses + 1 states as rear-axle world poses,
    // continued straight on at the last state's speed and heading.
    void add_extra(std::size_t k, std::size_t e, const trajectory& t, const planning_case& c) {
        pdm_proposal_score& s = diag_.proposals[k];
        s = {};
        s.path = extra_path;
        s.fraction = e;
        s.target_velocity = std::numeric_limits<double>::quiet_NaN();
        const ego_state& last = t.states.back();
        const double v = std::max(0.0, last.speed);
        for (std::size_t j = 0; j < ns_; ++j) {
            pose2 l;
            if (j < t.states.size()) {
                l = t.states[j].pose();
            } else {
                const double d = v * c_.dt * static_cast<double>(j + 1 - t.states.size());
                l = {last.x + d * std::cos(last.heading), last.y + d * std::sin(last.heading), last.heading};
            }
            generator_.pose(k, j) = sim_ego_state::from_center(c.ego_frame.to_world(l), 0.0, 0.0, 0.0, geo_.rear_to_center).rear_axle();
        }
    }

    // The simulator's initial state of the case's current state: rear axle, speed, acceleration (from the
    // last two speeds when the state has none), steering atan(L kappa) over the last second.
    [[nodiscard]] sim_ego_state current_state(const planning_case& c) const {
        const recent_motion m = recent_motion_of(c.history, c.source->dt, {10, false});
        sim_ego_state s = sim_ego_state::from_center(c.current().pose(), m.speed, 0.0, 0.0, geo_.rear_to_center);
        s.accel = std::isfinite(m.accel) ? m.accel : 0.0;
        if (m.distance > 1.0) s.steer = std::atan(geo_.wheelbase * m.heading_change / m.distance);
        return s;
    }

    // Proposal k's first proposal_poses steps tracked by the two-stage controller from the ego's state.
    void simulate(std::size_t k, const sim_ego_state& ego) {
        sim_[k * ns_] = ego;
        for (std::size_t t = 0; t + 1 < ns_; ++t) {
            reference_.clear();
            for (std::size_t j = t; j < ns_; ++j) reference_.push_back(generator_.pose(k, j));
            sim_[k * ns_ + t + 1] = controller_.step(sim_[k * ns_ + t], reference_poses{reference_, c_.dt});
        }
    }

    pdm_closed_config c_;
    std::size_t np_, cap_, nt_, ns_;  // PDM's proposals, with the extra candidates' room, trajectory states, simulated states
    two_stage_controller controller_;
    vehicle_geometry geo_{};
    pdm_observation observation_;
    pdm_generator generator_;
    pdm_scorer scorer_;
    std::vector<sim_ego_state> sim_;  // [slot][simulated state]
    std::vector<pose2> reference_;
    bool continues_ = false;  // a plan() since the last reset()
    std::size_t last_ego_ = 0;
    int last_step_ = 0;
    pdm_closed_diagnostics diag_;
};

}  // namespace hype::sim
