#pragma once
/// \file
/// Constant-velocity occupancy: the non-learned occupancy plug-in, and its ego-conditioned variant.
///
/// Prediction. Every other agent present at the current step keeps its current speed v and yaw rate
/// omega (estimated from its last `yaw_rate_window` logged headings, clamped to `max_yaw_rate`, and 0
/// below `min_speed_for_yaw`): it moves along the circular arc of curvature omega / v through its
/// current pose. Its box is spread by a position uncertainty that grows linearly with time: uniform
/// along its heading with half-width r_long(t) = sigma_long(t) sqrt(3) and across it with
/// r_lat(t) = sigma_lat(t) sqrt(3) (a uniform law with standard deviation sigma), sigma(t) = sigma0 +
/// rate t. The occupancy of a cell is then exactly the probability that its center lies in the box,
/// i.e. the box indicator convolved with that uniform density: the product, along and across the
/// heading, of |[u - r, u + r] intersected with [-h, h]| / (2 r). Agents combine as independent events,
/// p = 1 - prod(1 - p_i). All values lie in [0, 1].
///
/// Ego conditioning (`ego_conditioned = true`). An agent treats the ego proposal as a leader when the
/// ego, at that time, is on the agent's path ahead of it (laterally within half their widths plus
/// `yield_margin` of the agent's arc; the ego's box is the case's ego agent's, or ego_length x ego_width
/// where the agent has none): after `reaction_time` it then follows the IDM towards its current
/// speed behind the ego, with the ego's speed along its path as the leader's speed and its deceleration
/// limited to `max_yield_decel`, so it slows down for an ego that cuts in front of it (a driver's
/// reaction, not an emergency stop), and keeps its speed for an ego that does not. This is the simplest
/// honest form of the paper's ego-conditioned prediction: the prediction changes with the proposal.
///
/// Split. encode() does the proposal-independent work once per cycle (agents in the ego frame, their
/// paths, the unconditioned volume); decode() per proposal copies that volume and, when the proposal
/// conditions some agents, re-renders the cells they cover (exactly what rendering every agent again
/// gives: render_reference).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/grid/box_scan.hpp"
#include "hype/grid/occupancy.hpp"
#include "hype/models/concepts.hpp"
#include "hype/models/idm.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

struct constant_velocity_config {
    double sigma0_long = 0.3;      ///< m, longitudinal position uncertainty at t = 0
    double sigma_rate_long = 0.5;  ///< m/s, its growth
    double sigma0_lat = 0.2;       ///< m, lateral position uncertainty at t = 0
    double sigma_rate_lat = 0.15;  ///< m/s, its growth
    int yaw_rate_window = 3;       ///< logged steps used to estimate the yaw rate
    double max_yaw_rate = 0.6;     ///< rad/s
    double min_speed_for_yaw = 1.0;  ///< m/s: slower agents go straight
    bool ego_conditioned = true;   ///< agents yield to an ego proposal that occupies their path ahead (false: plain constant velocity)
    double yield_margin = 0.5;     ///< m added to the half widths for "on the path"
    double ego_length = default_ego_length;  ///< m, the ego box of the conditioning where the case's ego agent has none
    double ego_width = default_ego_width;    ///< m (likewise; the case's ego box is used when known)
    double reaction_time = 0.5;    ///< s before a conditioned agent starts to react
    double max_yield_decel = 4.0;  ///< m/s^2: a conditioned agent brakes no harder than this
    idm_config idm{};

    void validate() const {
        require_non_negative(reaction_time, "constant_velocity_config.reaction_time");
        require_positive(max_yield_decel, "constant_velocity_config.max_yield_decel");
        require_positive(sigma0_long, "constant_velocity_config.sigma0_long");
        require_non_negative(sigma_rate_long, "constant_velocity_config.sigma_rate_long");
        require_positive(sigma0_lat, "constant_velocity_config.sigma0_lat");
        require_non_negative(sigma_rate_lat, "constant_velocity_config.sigma_rate_lat");
        require(yaw_rate_window >= 1 && yaw_rate_window <= 100,
                "constant_velocity_config.yaw_rate_window must be in [1, 100]");
        require_non_negative(max_yaw_rate, "constant_velocity_config.max_yaw_rate");
        require_non_negative(min_speed_for_yaw, "constant_velocity_config.min_speed_for_yaw");
        require_non_negative(yield_margin, "constant_velocity_config.yield_margin");
        require_positive(ego_length, "constant_velocity_config.ego_length");
        require_positive(ego_width, "constant_velocity_config.ego_width");
        idm.validate();
    }
};

/// The constant-velocity model a prior U-Net corrects (nn::unet_config::prior): the default
/// configuration, conditioned on the ego proposal or not. hype_export writes this model's occupancy as
/// the `prior` tensors, and hype::unet_occupancy runs the same model at inference, so the two agree.
[[nodiscard]] inline constant_velocity_config unet_prior_config(bool conditioned) {
    constant_velocity_config c;
    c.ego_conditioned = conditioned;
    return c;
}

class constant_velocity_occupancy {
public:
    constant_velocity_occupancy() : constant_velocity_occupancy(constant_velocity_config{}) {}
    explicit constant_velocity_occupancy(const constant_velocity_config& p) : p_(p) { p_.validate(); }

    [[nodiscard]] const constant_velocity_config& config() const noexcept { return p_; }

    /// Proposal-independent part: the agents in the ego frame and the unconditioned prediction.
    void encode(const occupancy_context& ctx) {
        if (!ctx.scene_case || !ctx.scene_case->source) throw invalid_argument("constant_velocity_occupancy: no planning case");
        ctx.grid.validate();
        const planning_case& c = *ctx.scene_case;
        const scene& sc = *c.source;
        // The ego's box for the conditioning: the case's ego agent's, or the configured default.
        const agent& ego = c.ego_agent();
        ego_length_ = ego.length > 0.0 ? ego.length : p_.ego_length;
        ego_width_ = ego.width > 0.0 ? ego.width : p_.ego_width;
        agents_.clear();
        for (std::size_t i : c.others) {
            const agent& a = sc.agents[i];
            const agent_state* st = a.state_at(c.step);
            if (!st) continue;
            if (!(st->pose().is_finite() && std::isfinite(st->speed)))
                throw invalid_argument("constant_velocity_occupancy: agent " + std::to_string(a.id) + " has a NaN state");
            tracked t;
            t.start = c.ego_frame.to_local(st->pose());
            t.speed = std::max(0.0, st->speed);
            t.length = a.length;
            t.width = a.width;
            // Yaw rate from the last logged headings.
            double omega = 0.0;
            const int k0 = std::max(a.first_step(), c.step - p_.yaw_rate_window);
            if (k0 < c.step && t.speed >= p_.min_speed_for_yaw) {
                const agent_state* old = a.state_at(k0);
                omega = wrap_angle(st->heading - old->heading) / ((c.step - k0) * sc.dt);
                omega = std::clamp(omega, -p_.max_yaw_rate, p_.max_yaw_rate);
            }
            t.curvature = t.speed > 1e-6 ? omega / t.speed : 0.0;
            agents_.push_back(t);
        }
        grid_ = ctx.grid;
        steps_ = ctx.steps;
        dt_ = ctx.dt;
        if (base_.grid() != grid_ || base_.steps() != steps_)
            base_.reset(grid_, steps_);
        else
            base_.clear();  // only what the last cycle wrote
        for (const tracked& t : agents_) {
            base_profile(t);
            render(t, profile_, base_);
        }
        encoded_ = true;
    }

    /// Per-proposal part: writes the prediction conditioned on proposal `p` (when ego_conditioned) into `out`.
    void decode(const occupancy_context& ctx, const proposal& p, const raster_tensor* /*e*/, occupancy_volume& out) {
        if (!encoded_) throw invalid_argument("constant_velocity_occupancy: decode before encode");
        if (out.grid() != grid_ || out.steps() != steps_) out.reset(grid_, steps_);
        if (!p_.ego_conditioned) {
            conditioned_.clear();
            out.assign(base_);
            return;
        }
        // Which agents does the proposal condition?
        const std::vector<ego_state>& ego = p.traj.states;
        bool any = false;
        conditioned_.assign(agents_.size(), std::vector<double>{});
        for (std::size_t i = 0; i < agents_.size(); ++i) {
            std::vector<double> prof = conditioned_profile(agents_[i], ego);
            bool differs = false;
            for (std::size_t k = 0; k <= steps_; ++k)
                differs |= std::abs(prof[k] - agents_[i].speed * dt_ * static_cast<double>(k)) > 1e-6;
            if (differs) {
                conditioned_[i] = std::move(prof);
                any = true;
            }
        }
        if (!any) {
            out.assign(base_);
            return;
        }
        // Only the cells that a conditioned agent covers, with its unconditioned profile or its new one,
        // change: per step, the bounding rectangle of those cells is zeroed in a copy of the unconditioned
        // volume and re-rendered from every agent, in the same order and by the same operations, so the
        // result is exactly what rendering everything again gives (render_reference).
        clip_.assign(steps_, cell_rect{});
        for (std::size_t i = 0; i < agents_.size(); ++i) {
            if (conditioned_[i].empty()) continue;
            base_profile(agents_[i]);
            extend_footprint(agents_[i], profile_, clip_);
            extend_footprint(agents_[i], conditioned_[i], clip_);
        }
        out.assign(base_);
        for (std::size_t k = 1; k <= steps_; ++k) {
            const cell_rect& r = clip_[k - 1];
            for (int row = r.r0; row < r.r1; ++row) {
                float* p = out.row(k, row, r.c0, r.c1);
                std::fill(p + r.c0, p + r.c1, 0.0f);
            }
        }
        render_all(out, clip_.data());
        (void)ctx;
    }

    /// decode()'s reference: the prediction conditioned on proposal `p`, every agent rendered again from
    /// an empty volume (decode() re-renders only the cells the conditioning changes, and must equal this
    /// exactly). For tests and benchmarks.
    void render_reference(const occupancy_context& ctx, const proposal& p, occupancy_volume& out) {
        occupancy_volume scratch;
        decode(ctx, p, nullptr, scratch);  // sets conditioned_ for p
        if (out.grid() != grid_ || out.steps() != steps_) out.reset(grid_, steps_);
        out.clear();
        render_all(out, nullptr);
    }

    /// OccupancyModel: encode then decode.
    void predict(const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
        encode(ctx);
        decode(ctx, p, e, out);
    }

    /// Number of agents of the last encode().
    [[nodiscard]] std::size_t agent_count() const noexcept { return agents_.size(); }
    /// Indices (into the encoded agents, in planning_case::others order) conditioned by the last decode().
    [[nodiscard]] std::vector<std::size_t> conditioned_agents() const {
        std::vector<std::size_t> out;
        for (std::size_t i = 0; i < conditioned_.size(); ++i)
            if (!conditioned_[i].empty()) out.push_back(i);
        return out;
    }

private:
    struct tracked {
        pose2 start;            // ego frame
        double speed = 0.0;     // m/s
        double curvature = 0.0; // 1/m
        double length = 0.0, width = 0.0;
    };

    // Pose after travelling `s` meters along the agent's arc.
    static pose2 along(const tracked& t, double s) noexcept {
        const double dtheta = t.curvature * s;
        const double chord = s * kinematic_sinc(0.5 * dtheta);
        const double phi = t.start.heading + 0.5 * dtheta;
        return {t.start.x + chord * std::cos(phi), t.start.y + chord * std::sin(phi), wrap_angle(t.start.heading + dtheta)};
    }
    static double kinematic_sinc(double h) noexcept { return std::abs(h) < 1e-4 ? 1.0 - h * h / 6.0 : std::sin(h) / h; }

    // Distance travelled at each step 0..steps when the agent follows the IDM behind the ego where the
    // ego is on its path ahead, and keeps its speed otherwise.
    std::vector<double> conditioned_profile(const tracked& t, const std::vector<ego_state>& ego) const {
        std::vector<double> prof(steps_ + 1, 0.0);
        double s = 0.0, v = t.speed;
        const double half = 0.5 * (t.width + ego_width_) + p_.yield_margin;
        for (std::size_t k = 0; k < steps_; ++k) {
            double gap = std::numeric_limits<double>::infinity(), lead_v = 0.0;
            if (k < ego.size()) {
                // The ego in the agent's path coordinates (arc length along, offset across).
                const ego_state& q = ego[k];
                double sq, dq, hq;
                to_path(t, {q.x, q.y}, sq, dq, hq);
                if (sq > s && std::abs(dq) <= half) {
                    gap = sq - s - 0.5 * (t.length + ego_length_);
                    lead_v = std::max(0.0, q.speed * std::cos(wrap_angle(q.heading - hq)));
                }
            }
            // The agent reacts after reaction_time, with a comfortable deceleration at most, and does not
            // speed up for the ego (free road: constant speed, as unconditioned).
            const bool reacting = static_cast<double>(k) * dt_ >= p_.reaction_time - 1e-9;
            const double a = (reacting && std::isfinite(gap))
                                 ? std::clamp(idm_accel(p_.idm, v, t.speed, gap, lead_v), -p_.max_yield_decel, 0.0)
                                 : 0.0;
            const double v_next = std::max(0.0, v + a * dt_);
            s += 0.5 * (v + v_next) * dt_;
            v = v_next;
            prof[k + 1] = s;
        }
        return prof;
    }

    // Projects point q onto the agent's (infinite) arc: arc length sq, signed lateral offset dq, and the
    // path heading there.
    static void to_path(const tracked& t, const vec2& q, double& sq, double& dq, double& hq) noexcept {
        const double c = std::cos(t.start.heading), sn = std::sin(t.start.heading);
        const double dx = q.x() - t.start.x, dy = q.y() - t.start.y;
        const double u = c * dx + sn * dy, w = -sn * dx + c * dy;  // in the agent's start frame
        if (std::abs(t.curvature) < 1e-6) {
            sq = u;
            dq = w;
            hq = t.start.heading;
            return;
        }
        // Circle center at (0, R) in the start frame, R = 1 / curvature (signed; left for R > 0). The angle
        // travelled from the start to q's projection, in the direction of motion, in (-pi, pi]: negative
        // means behind the agent.
        const double R = 1.0 / t.curvature;
        const double phi = R > 0.0 ? std::atan2(u, R - w) : std::atan2(u, w - R);
        const double rad = std::hypot(u, w - R);
        sq = phi * std::abs(R);
        dq = R > 0.0 ? R - rad : rad + R;  // positive to the left of the direction of travel
        hq = wrap_angle(t.start.heading + t.curvature * sq);
    }

    // A rectangle of cells [r0, r1) x [c0, c1) inside the grid; empty when r0 >= r1.
    struct cell_rect {
        int r0 = 0, r1 = 0, c0 = 0, c1 = 0;
    };

    // The spread box of agent t at step k along distance profile `prof`: its center pose, its half sizes
    // and uncertainty half-widths (rl, rw).
    struct spread_box {
        pose2 center;
        double hl, hw, rl, rw;
    };
    [[nodiscard]] spread_box box_at(const tracked& t, const std::vector<double>& prof, std::size_t k) const {
        constexpr double sqrt3 = 1.7320508075688772;
        const double time = static_cast<double>(k) * dt_;
        return {along(t, prof[k]), 0.5 * t.length, 0.5 * t.width,
                sqrt3 * (p_.sigma0_long + p_.sigma_rate_long * time), sqrt3 * (p_.sigma0_lat + p_.sigma_rate_lat * time)};
    }

    // The unconditioned distance profile of agent t, in profile_.
    void base_profile(const tracked& t) {
        profile_.assign(steps_ + 1, 0.0);
        for (std::size_t k = 0; k <= steps_; ++k) profile_[k] = t.speed * dt_ * static_cast<double>(k);
    }

    // Grows rects[k - 1] to hold every grid cell that render() writes for agent t along `prof` at step k.
    void extend_footprint(const tracked& t, const std::vector<double>& prof, std::vector<cell_rect>& rects) const {
        const grid_spec& g = grid_;
        for (std::size_t k = 1; k <= steps_; ++k) {
            const spread_box b = box_at(t, prof, k);
            cell_rect& out = rects[k - 1];
            for_each_box_row(g, b.center, t.length + 2.0 * b.rl, t.width + 2.0 * b.rw, 0, g.rows, [&](int r, int c0, int c1) {
                const int lo = std::max(c0, 0), hi = std::min(c1, g.cols);
                if (hi <= lo) return;
                if (out.r0 >= out.r1) {
                    out = {r, r + 1, lo, hi};
                    return;
                }
                out.r0 = std::min(out.r0, r);
                out.r1 = std::max(out.r1, r + 1);
                out.c0 = std::min(out.c0, lo);
                out.c1 = std::max(out.c1, hi);
            });
        }
    }

    // Renders every agent, in order, with its conditioned profile where decode() set one (clip: see render).
    void render_all(occupancy_volume& out, const cell_rect* clip) {
        for (std::size_t i = 0; i < agents_.size(); ++i) {
            if (i < conditioned_.size() && !conditioned_[i].empty()) {
                render(agents_[i], conditioned_[i], out, clip);
            } else {
                base_profile(agents_[i]);
                render(agents_[i], profile_, out, clip);
            }
        }
    }

    // Adds the spread box of agent t along distance profile `prof` (meters at steps 0..steps) to `out`;
    // with `clip`, only the cells of clip[k - 1] at step k. A cell's value does not depend on the clip.
    void render(const tracked& t, const std::vector<double>& prof, occupancy_volume& out,
                const cell_rect* clip = nullptr) const {
        const grid_spec& g = grid_;
        for (std::size_t k = 1; k <= steps_; ++k) {
            cell_rect rect{0, g.rows, 0, g.cols};
            if (clip) {
                rect = clip[k - 1];
                if (rect.r0 >= rect.r1) continue;
            }
            const spread_box b = box_at(t, prof, k);
            const pose2& c = b.center;
            const double rl = b.rl, rw = b.rw, hl = b.hl, hw = b.hw;
            const double cs = std::cos(c.heading), sn = std::sin(c.heading);
            const double inv_l = 1.0 / (2.0 * rl), inv_w = 1.0 / (2.0 * rw);
            // Along a grid row, the cell center's coordinates (u, v) in the agent's frame change linearly,
            // so the inner loop is branch-free float arithmetic that the compiler vectorizes.
            const float fl = static_cast<float>(rl), fw = static_cast<float>(rw);
            const float fhl = static_cast<float>(hl), fhw = static_cast<float>(hw);
            const float finv_l = static_cast<float>(inv_l), finv_w = static_cast<float>(inv_w);
            const float du = static_cast<float>(cs * g.resolution), dv = static_cast<float>(-sn * g.resolution);
            for_each_box_row(g, c, t.length + 2.0 * rl, t.width + 2.0 * rw, rect.r0, rect.r1, [&](int r, int c0, int c1) {
                // (u0, v0) at the first grid column of the box's span, whatever the clip, so that each
                // cell's value is the same with and without one.
                const int lo = std::max(c0, 0), hi = std::min(c1, g.cols);
                const int jlo = std::max(lo, rect.c0) - lo, jhi = std::min(hi, rect.c1) - lo;
                if (jhi <= jlo) return;
                float* row = out.row(k, r, lo + jlo, lo + jhi) + lo;
                const double dy = g.row_center(r) - c.y, dx0 = g.col_center(lo) - c.x;
                const float u0 = static_cast<float>(cs * dx0 + sn * dy), v0 = static_cast<float>(-sn * dx0 + cs * dy);
                for (int j = jlo; j < jhi; ++j) {
                    const float u = u0 + static_cast<float>(j) * du, v = v0 + static_cast<float>(j) * dv;
                    const float pu = std::max(0.0f, std::min(u + fl, fhl) - std::max(u - fl, -fhl)) * finv_l;
                    const float pv = std::max(0.0f, std::min(v + fw, fhw) - std::max(v - fw, -fhw)) * finv_w;
                    const float p = std::min(1.0f, pu * pv);
                    row[j] = row[j] + p - row[j] * p;
                }
            });
        }
    }

    constant_velocity_config p_;
    std::vector<tracked> agents_;
    grid_spec grid_{};
    std::size_t steps_ = 0;
    double dt_ = 0.1;
    double ego_length_ = default_ego_length, ego_width_ = default_ego_width;  // the box of the last encode()
    occupancy_volume base_;
    std::vector<double> profile_;
    std::vector<std::vector<double>> conditioned_;
    std::vector<cell_rect> clip_;  // per step, the cells decode() re-renders
    bool encoded_ = false;
};

static_assert(OccupancyModel<constant_velocity_occupancy>);
static_assert(SplitOccupancyModel<constant_velocity_occupancy>);

}  // namespace hype
