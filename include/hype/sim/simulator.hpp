#pragma once
/// \file
/// The closed-loop simulation of an episode (issue 12): every 0.1 s the planner gets the ego's history
/// and returns a trajectory, the two-stage controller (hype/sim/controller.hpp: LQR tracker + lagged
/// kinematic bicycle, nuPlan's constants) moves the ego one step along it, and the traffic moves on.
/// At the end the nuPlan-style metrics score the driven history (hype/eval/closed_loop.hpp).
///
/// Traffic: non-reactive (the log replays; the ego's logged vehicle is removed) or reactive (the vehicles
/// present at the start are IDM agents on lanes, hype/sim/traffic.hpp; the others replay).
///
/// The planner sees a planning case made from a copy of the scene whose ego track is its logged
/// history up to the start followed by the simulated states, so its history is what the ego really
/// did; the case has no logged future. The route of every step is the route through the expert's
/// (the logged ego's) poses over the episode, as nuPlan gives its planners the mission's route.
/// A planner that throws, returns a plan that is short, not finite or that starts away from the ego
/// (simulation_config::max_plan_start_offset), or takes longer than the step deadline
/// (simulation_config::step_deadline_s) ends the episode as failed at that step (the reason and the step
/// are kept) and the caller goes on with the next. The deadline is checked when plan() returns: a planner
/// that never returns cannot be stopped from inside the process (a sweep's shard runner can time it out).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/eval/closed_loop.hpp"
#include "hype/planner/method.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"
#include "hype/sim/controller.hpp"
#include "hype/sim/episode.hpp"
#include "hype/sim/traffic.hpp"

namespace hype::sim {

/// How the other road users move.
enum class traffic_mode { non_reactive, reactive };

/// "nr" or "r" (nuPlan's CL-NR and CL-R).
[[nodiscard]] inline const char* to_string(traffic_mode m) noexcept { return m == traffic_mode::reactive ? "r" : "nr"; }

/// The simulation's settings.
struct simulation_config {
    episode_rule rule{};                    ///< which episodes, how long
    int planner_history_steps = 10;         ///< history the planner's case holds (hype's planners read 1 s)
    double route_min_length = 120.0;        ///< m: the expert route is extended straight on to at least this
    two_stage_controller_config controller{};  ///< tracker and bicycle (nuPlan's constants)
    idm_traffic_config traffic{};           ///< the IDM agents of the reactive mode (nuPlan's constants)
    closed_loop_config metrics{};           ///< the nuPlan-style metrics' constants
    /// Wheelbase and rear axle from the ego's box (vehicle_geometry::scaled_for_box), not the Pacifica's.
    bool scale_vehicle_to_ego = true;
    /// Keep every step's plan (episode_result::plans), for pictures and animations.
    bool record_plans = false;
    /// s: a plan() that takes longer ends the episode as failed at that step (0: no deadline, the
    /// default, so that results never depend on the machine's speed).
    double step_deadline_s = 0.0;
    /// m: a plan whose first state lies farther than this from the ego's reference point ends the episode
    /// as failed (a plan of another vehicle, or in the wrong frame). The log replay's plans start where the
    /// log is, which the tracked ego follows within a few metres (at most 4.5 m on the bundled scenes).
    double max_plan_start_offset = 20.0;

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        rule.validate();
        require(planner_history_steps >= 0 && planner_history_steps <= 1000, "simulation_config.planner_history_steps must be in [0, 1000]");
        require(std::isfinite(step_deadline_s) && step_deadline_s >= 0.0 && step_deadline_s <= 3600.0,
                "simulation_config.step_deadline_s must be in [0, 3600] s");
        require(std::isfinite(max_plan_start_offset) && max_plan_start_offset > 0.0,
                "simulation_config.max_plan_start_offset must be finite and positive");
    }
};

/// One simulated episode.
struct episode_result {
    episode ep{};
    std::int64_t ego_id = -1;
    traffic_mode mode = traffic_mode::non_reactive;
    std::string method;
    bool failed = false;         ///< the planner threw or returned garbage; `error` says what and when
    std::string error;
    closed_loop_history history;  ///< what the ego did (steps start_step .. start_step + steps)
    closed_loop_report report;    ///< its nuPlan-style metrics and score (empty when failed)
    double planner_s = 0.0;       ///< wall-clock time in the planner, summed over the steps
    double simulator_s = 0.0;     ///< wall-clock time of everything else (controller, traffic, bookkeeping)
    /// With simulation_config::record_plans: the plan of each simulated step (plans[k] was planned at step
    /// ep.start_step + k), its states' box center poses in the world frame; else empty.
    std::vector<std::vector<pose2>> plans;
};

/// The expert of an episode as a planner: it returns the logged ego's future (continued at the log's last
/// speed and heading once the log ends, as nuPlan's logs continue past a scenario's end), so that the
/// controller tracks the log. nuPlan's log-replay planner.
class log_replay_method final : public planning_method {
public:
    /// `steps` is the plan's length, `dt` its step. The expert is the episode's ego agent, as reset()
    /// names it (the simulator calls it); the scene must outlive the episode.
    explicit log_replay_method(std::size_t steps = 30, double dt = 0.1) : steps_(steps), dt_(dt) {}
    /// Follows agent `ego` of `sc` from now on (none when `ego` is out of range: plan() then throws).
    void reset(const scene& sc, std::size_t ego) override { expert_ = ego < sc.agents.size() ? &sc.agents[ego] : nullptr; }
    [[nodiscard]] std::string name() const override { return "log-replay"; }
    [[nodiscard]] method_output plan(const planning_case& c, const route&) override {
        if (!expert_ || expert_->empty()) throw invalid_argument("log-replay: no expert track");
        const auto t0 = std::chrono::steady_clock::now();
        method_output out;
        out.plan.dt = dt_;
        const agent_state& last = expert_->track.back();
        for (std::size_t k = 0; k <= steps_; ++k) {
            const int step = c.step + static_cast<int>(k);
            const agent_state* s = expert_->state_at(step);
            pose2 w;
            double v = 0.0;
            if (s) {
                w = s->pose();
                v = s->speed;
            } else if (step < expert_->first_step()) {
                w = expert_->track.front().pose();
            } else {  // past the log's end: on at its last speed and heading
                const double d = std::max(0.0, last.speed) * dt_ * static_cast<double>(step - last.step);
                w = {last.x + d * std::cos(last.heading), last.y + d * std::sin(last.heading), last.heading};
                v = std::max(0.0, last.speed);
            }
            const pose2 q = c.ego_frame.to_local(w);
            out.plan.states.push_back({q.x, q.y, q.heading, v, 0.0, 0.0});
        }
        out.timings.total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return out;
    }

private:
    const agent* expert_ = nullptr;
    std::size_t steps_;
    double dt_;
};

/// Runs episodes.
class simulator {
public:
    explicit simulator(simulation_config cfg = {}) : cfg_(std::move(cfg)), traffic_(cfg_.traffic) { cfg_.validate(); }

    [[nodiscard]] const simulation_config& config() const noexcept { return cfg_; }

    /// Simulates episode `ep` of scene `sc` with `method` (reset for the episode first: a
    /// log_replay_method then follows the episode's expert) in traffic `mode`. Throws hype::invalid_argument for an episode that does not fit the scene;
    /// a failing planner is reported in the result, not thrown.
    [[nodiscard]] episode_result run(const scene& sc, const episode& ep, planning_method& method,
                                     traffic_mode mode = traffic_mode::non_reactive) {
        using clock = std::chrono::steady_clock;
        const auto t_start = clock::now();
        if (ep.ego >= sc.agents.size()) throw invalid_argument("simulator: episode ego index out of range");
        const agent& expert = sc.agents[ep.ego];
        const int first = ep.start_step - cfg_.planner_history_steps;
        if (ep.steps < 1 || !expert.present_at(first) || !expert.present_at(ep.start_step + ep.steps))
            throw invalid_argument("simulator: agent " + std::to_string(expert.id) + " is not present over the episode's steps [" +
                                   std::to_string(first) + ", " + std::to_string(ep.start_step + ep.steps) + "]");
        if (std::abs(sc.dt - cfg_.controller.bicycle.dt) > 1e-9)
            throw invalid_argument("simulator: the scene's time step " + std::to_string(sc.dt) + " s is not the controller's " +
                                   std::to_string(cfg_.controller.bicycle.dt) + " s");
        method.reset(sc, ep.ego);

        episode_result res;
        res.ep = ep;
        res.ego_id = expert.id;
        res.mode = mode;
        res.method = method.name();

        // The simulated scene: the ego's track is its logged history up to the start, then what it does.
        scene sim = sc;
        agent& ego = sim.agents[ep.ego];
        ego.track.erase(ego.track.begin() + (ep.start_step - ego.first_step() + 1), ego.track.end());

        // The expert route over the episode.
        std::vector<pose2> expert_poses;
        for (int k = 0; k <= ep.steps; ++k) expert_poses.push_back(expert.state_at(ep.start_step + k)->pose());
        const route rt = route_through(sc.map, expert_poses, cfg_.route_min_length);

        const vehicle_geometry geo =
            cfg_.scale_vehicle_to_ego ? vehicle_geometry::scaled_for_box(expert.length, expert.width) : vehicle_geometry::pacifica();
        two_stage_controller_config cc = cfg_.controller;
        cc.tracker.wheelbase = geo.wheelbase;
        cc.bicycle.wheelbase = geo.wheelbase;
        two_stage_controller controller(cc);
        sim_ego_state state = initial_state(sim, ep, geo);

        closed_loop_history& h = res.history;
        h.dt = sc.dt;
        h.ego_length = expert.length;
        h.ego_width = expert.width;
        auto record = [&](int step, const sim_ego_state& s) {
            h.ego.push_back(s.center(geo.rear_to_center));
            h.ego_speed.push_back(s.speed);
            h.ego_accel.push_back(s.accel);
            h.expert.push_back(expert.state_at(step)->pose());
            std::vector<closed_loop_agent>& frame = h.traffic.emplace_back();
            for (std::size_t i = 0; i < sim.agents.size(); ++i) {
                if (i == ep.ego) continue;
                const agent& o = sim.agents[i];
                const agent_state* a = o.state_at(step);
                if (a) frame.push_back({o.id, o.cls, a->pose(), o.length, o.width, a->speed});
            }
        };
        const bool reactive = mode == traffic_mode::reactive;
        auto ego_for_traffic = [&](const sim_ego_state& s) {
            return traffic_ego{s.center(geo.rear_to_center), expert.length, expert.width, s.speed};
        };
        if (reactive) traffic_.reset(sim, ep.ego, ep.start_step, ego_for_traffic(state));
        record(ep.start_step, state);

        std::vector<pose2> reference;
        double planner_s = 0.0;
        for (int k = 0; k < ep.steps; ++k) {
            const int step = ep.start_step + k;
            const planning_case pc = make_case(sim, ep.ego, step, cfg_.planner_history_steps, 0);
            method_output plan;
            const auto t0 = clock::now();
            try {
                plan = method.plan(pc, rt);
            } catch (const std::exception& e) {
                planner_s += std::chrono::duration<double>(clock::now() - t0).count();
                res.failed = true;
                res.error = "step " + std::to_string(step) + ": " + e.what();
                break;
            }
            const double took = std::chrono::duration<double>(clock::now() - t0).count();
            planner_s += took;
            if (const std::string bad = unusable(plan.plan, took); !bad.empty()) {
                res.failed = true;
                res.error = "step " + std::to_string(step) + ": " + bad;
                break;
            }
            // The plan's reference for the tracker: rear-axle poses in the world, one per plan step.
            reference.clear();
            if (cfg_.record_plans) res.plans.emplace_back();
            for (const pose2& w : world_poses(plan.plan, pc.ego_frame)) {
                if (cfg_.record_plans) res.plans.back().push_back(w);
                reference.push_back({w.x - geo.rear_to_center * std::cos(w.heading), w.y - geo.rear_to_center * std::sin(w.heading), w.heading});
            }
            if (reactive) traffic_.step(sim, step, ego_for_traffic(state));  // sees the ego at `step`, as nuPlan's
            state = controller.step(state, reference_poses{reference, plan.plan.dt});
            const pose2 c = state.center(geo.rear_to_center);
            ego.track.push_back({step + 1, c.x, c.y, c.heading, state.speed, state.accel, true});
            record(step + 1, state);
        }
        res.planner_s = planner_s;
        if (!res.failed) res.report = closed_loop_score(h, sc.map, cfg_.metrics);
        res.simulator_s = std::chrono::duration<double>(clock::now() - t_start).count() - planner_s;
        return res;
    }

private:
    // Why a plan that took `took` s cannot be driven, or "" when it can.
    [[nodiscard]] std::string unusable(const trajectory& t, double took) const {
        if (cfg_.step_deadline_s > 0.0 && took > cfg_.step_deadline_s)
            return "the planner took " + std::to_string(took) + " s, past the step deadline of " + std::to_string(cfg_.step_deadline_s) + " s";
        if (t.states.size() < 2 || !(t.dt > 0.0) || !std::isfinite(t.dt)) return "the plan has fewer than 2 states or a NaN or infinite state";
        for (const ego_state& s : t.states)
            if (!s.is_finite()) return "the plan has fewer than 2 states or a NaN or infinite state";
        const double offset = std::hypot(t.states.front().x, t.states.front().y);
        if (offset > cfg_.max_plan_start_offset)
            return "the plan starts " + std::to_string(offset) + " m from the ego (more than " + std::to_string(cfg_.max_plan_start_offset) +
                   " m: another vehicle's plan, or another frame)";
        return {};
    }

    // The controller's state at the start: the logged ego's pose moved to its rear axle, its speed and
    // acceleration (from the last two speeds when the file has none), and the steering of the curvature of
    // its last second (atan(L kappa)).
    sim_ego_state initial_state(const scene& sc, const episode& ep, const vehicle_geometry& geo) const {
        const agent& a = sc.agents[ep.ego];
        const agent_state& now = *a.state_at(ep.start_step);
        // The track up to the start; the curvature's window is min(10, planner_history_steps) steps, none
        // when the track is shorter.
        const std::span<const agent_state> track(a.track.data(), static_cast<std::size_t>(ep.start_step - a.first_step()) + 1);
        const recent_motion m = recent_motion_of(
            track, sc.dt, {static_cast<std::size_t>(std::min(10, cfg_.planner_history_steps)), true});
        sim_ego_state s;
        s.x = now.x - geo.rear_to_center * std::cos(now.heading);
        s.y = now.y - geo.rear_to_center * std::sin(now.heading);
        s.heading = now.heading;
        s.speed = m.speed;
        s.accel = m.accel;
        if (m.distance > 1.0) s.steer = std::atan(geo.wheelbase * m.heading_change / m.distance);
        return s;
    }

    simulation_config cfg_;
    idm_traffic traffic_;
};

}  // namespace hype::sim
