#pragma once
/// \file
/// hype::proposal_net_model: the ego proposal network (hype/models/nn/proposal_net.hpp) as a
/// hype::ProposalModel. It builds the network's vectorized input from a planning case and a route in
/// the ego frame, and returns the most likely modes as proposals.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/thread_pool.hpp"
#include "hype/core/types.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/models/concepts.hpp"
#include "hype/models/nn/proposal_net.hpp"
#include "hype/models/nn/proposal_net_config.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// How proposal_net_model builds the network's input from a planning case.
struct proposal_net_model_config {
    std::size_t max_agents = 50;         ///< agents given to the network, the ego included (nearest first)
    std::size_t max_lane_segments = 100; ///< lane segments (nearest start point first) within the radius of the ego
    double lane_segment_length = 5.0;    ///< m: longer pieces of a centerline are split evenly
    double route_spacing = 2.5;          ///< m between consecutive route waypoints
    double dt = 0.1;                     ///< s between the network's future steps
    unsigned threads = 1;                ///< threads of the network's forward pass

    void validate() const {
        detail::require(max_agents >= 1, "proposal_net_model_config.max_agents must be at least 1 (the ego)");
        detail::require_positive(lane_segment_length, "proposal_net_model_config.lane_segment_length");
        detail::require_positive(route_spacing, "proposal_net_model_config.route_spacing");
        detail::require_positive(dt, "proposal_net_model_config.dt");
        detail::require(threads >= 1 && threads <= 256, "proposal_net_model_config.threads must be in [1, 256]");
    }
};

/// The proposal network as a hype::ProposalModel. propose(c, r, k) builds the input in the ego frame of
/// c: agent 0 is the ego with its logged history (the last T + 1 states of c.history; missing older
/// steps unobserved); then the other agents present at the current step, nearest first (ties: lower
/// id), at most max_agents - 1, with their states over the same steps; the lane centerline segments of
/// the map whose start point lies within the network's radius of the ego, nearest first, at most
/// max_lane_segments; and L route waypoints every route_spacing meters along r from the ego's projection
/// onto it (clamped at its end; a straight line along the ego's heading if r is empty). It returns the
/// k most likely of the K trajectories (best first) as proposals in the ego frame with F + 1 states:
/// states[0] is the ego at the origin, the rest come from the predicted positions through
/// hype::states_from_positions with the ego's current speed; scores are the softmax of the logits over
/// the k returned. Throws hype::invalid_argument for k = 0 or k > K, an empty case, or NaN states.
class proposal_net_model {
public:
    explicit proposal_net_model(nn::proposal_net net, proposal_net_model_config p = {})
        : net_(std::move(net)), p_(p) {
        p_.validate();
        if (!net_.loaded()) throw invalid_argument("proposal_net_model: the network has no weights");
        if (p_.threads > 1) pool_ = std::make_unique<thread_pool>(p_.threads);
    }

    [[nodiscard]] const nn::proposal_net& network() const noexcept { return net_; }
    [[nodiscard]] const proposal_net_model_config& config() const noexcept { return p_; }
    /// The input of the last call (for inspection).
    [[nodiscard]] const nn::proposal_net_input& last_input() const noexcept { return in_; }

    [[nodiscard]] std::vector<proposal> propose(const planning_case& c, const route& r, std::size_t k) {
        const auto& cfg = net_.config();
        if (k == 0 || k > cfg.modes)
            throw invalid_argument("proposal_net_model: k must be in [1, " + std::to_string(cfg.modes) + "], got " + std::to_string(k));
        if (!c.source || c.history.empty()) throw invalid_argument("proposal_net_model: empty planning case");
        for (const agent_state& s : c.history)
            if (!(std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.heading) && std::isfinite(s.speed)))
                throw invalid_argument("proposal_net_model: the ego history has a NaN or infinite state");
        build_input(c, r);
        net_.forward(in_, out_, pool_.get());

        order_.resize(cfg.modes);
        std::iota(order_.begin(), order_.end(), std::size_t{0});
        std::stable_sort(order_.begin(), order_.end(), [&](std::size_t a, std::size_t b) { return out_.logits[a] > out_.logits[b]; });
        const agent_state& e = c.current();
        const ego_state start{0.0, 0.0, 0.0, std::max(0.0, e.speed), e.has_accel ? e.accel : 0.0, 0.0};
        const std::size_t F = cfg.future_steps;
        double zsum = 0.0;
        const double top = out_.logits[order_[0]];
        for (std::size_t i = 0; i < k; ++i) zsum += std::exp(out_.logits[order_[i]] - top);
        std::vector<proposal> props(k);
        std::vector<pose2> positions(F + 1);
        for (std::size_t i = 0; i < k; ++i) {
            const std::size_t m = order_[i];
            positions[0] = {0.0, 0.0, 0.0};
            for (std::size_t t = 0; t < F; ++t)
                positions[t + 1] = {out_.positions[(m * F + t) * 2], out_.positions[(m * F + t) * 2 + 1], 0.0};
            props[i].traj.dt = p_.dt;
            props[i].traj.states = states_from_positions(positions, start, p_.dt);
            props[i].score = std::exp(out_.logits[m] - top) / zsum;
            props[i].label = "proposal net, mode " + std::to_string(m);
        }
        return props;
    }

private:
    void build_input(const planning_case& c, const route& r) {
        const auto& cfg = net_.config();
        const std::size_t T = cfg.history_steps, T1 = T + 1;
        const scene& sc = *c.source;
        const frame2& fr = c.ego_frame;
        const agent_state& e = c.current();
        const double r2 = cfg.radius * cfg.radius;
        // Agents: the ego, then the others present now, nearest first.
        others_.clear();
        for (std::size_t idx : c.others) {
            const agent& a = sc.agents[idx];
            const agent_state* st = a.state_at(c.step);
            if (!st) continue;
            others_.push_back({std::hypot(st->x - e.x, st->y - e.y), a.id, idx});
        }
        std::sort(others_.begin(), others_.end(), [](const near_agent& a, const near_agent& b) {
            return a.distance < b.distance || (a.distance == b.distance && a.id < b.id);
        });
        if (others_.size() > p_.max_agents - 1) others_.resize(p_.max_agents - 1);
        // Lane segments near the ego.
        segments_.clear();
        for (std::size_t li = 0; li < sc.map.size(); ++li) {
            const lane& l = sc.map[li];
            if (l.box.empty() || box_distance(l.box, e.position()) > cfg.radius) continue;
            for (std::size_t k = 0; k + 1 < l.center.size(); ++k) {
                const vec2 a = l.center[k], b = l.center[k + 1];
                const double len = (b - a).norm();
                if (len < 1e-6) continue;
                const std::size_t pieces = static_cast<std::size_t>(std::ceil(len / p_.lane_segment_length));
                for (std::size_t q = 0; q < pieces; ++q) {
                    const vec2 s0 = a + (b - a) * (static_cast<double>(q) / static_cast<double>(pieces));
                    const vec2 s1 = a + (b - a) * (static_cast<double>(q + 1) / static_cast<double>(pieces));
                    const vec2 ls = fr.to_local(s0);
                    const double d2 = ls.squaredNorm();
                    if (d2 > r2) continue;
                    segments_.push_back({d2, ls, fr.to_local(s1)});
                }
            }
        }
        std::stable_sort(segments_.begin(), segments_.end(), [](const segment& a, const segment& b) { return a.d2 < b.d2; });
        if (segments_.size() > p_.max_lane_segments) segments_.resize(p_.max_lane_segments);

        in_.resize(cfg, 1 + others_.size(), segments_.size());
        // The ego: its logged history, newest last.
        const std::size_t nh = std::min(c.history.size(), T1);
        for (std::size_t k = 0; k < nh; ++k) put_state(0, T1 - nh + k, fr, c.history[c.history.size() - nh + k]);
        for (std::size_t n = 0; n < others_.size(); ++n) {
            const agent& a = sc.agents[others_[n].index];
            for (std::size_t t = 0; t < T1; ++t) {
                const agent_state* st = a.state_at(c.step - static_cast<int>(T - t));
                if (st) put_state(1 + n, t, fr, *st);
            }
        }
        for (std::size_t m = 0; m < segments_.size(); ++m) {
            in_.lanes[4 * m] = static_cast<float>(segments_[m].a.x());
            in_.lanes[4 * m + 1] = static_cast<float>(segments_[m].a.y());
            in_.lanes[4 * m + 2] = static_cast<float>(segments_[m].b.x());
            in_.lanes[4 * m + 3] = static_cast<float>(segments_[m].b.y());
        }
        if (cfg.route_embedding) {
            const double s0 = r.empty() ? 0.0 : r.project(e.position()).s;
            for (std::size_t k = 0; k < cfg.route_waypoints; ++k) {
                const double s = static_cast<double>(k) * p_.route_spacing;
                const pose2 w = r.empty() ? pose2{s, 0.0, 0.0} : fr.to_local(r.at(s0 + s));
                in_.route[3 * k] = static_cast<float>(w.x);
                in_.route[3 * k + 1] = static_cast<float>(w.y);
                in_.route[3 * k + 2] = static_cast<float>(wrap_angle(w.heading));
            }
        }
    }
    void put_state(std::size_t n, std::size_t t, const frame2& fr, const agent_state& s) {
        const std::size_t T1 = net_.config().history_steps + 1;
        const pose2 p = fr.to_local(s.pose());
        in_.positions[(n * T1 + t) * 2] = static_cast<float>(p.x);
        in_.positions[(n * T1 + t) * 2 + 1] = static_cast<float>(p.y);
        in_.headings[n * T1 + t] = static_cast<float>(p.heading);
        in_.valid[n * T1 + t] = 1;
    }
    static double box_distance(const aabb& b, const vec2& p) noexcept {
        const double dx = std::max({b.min.x() - p.x(), 0.0, p.x() - b.max.x()});
        const double dy = std::max({b.min.y() - p.y(), 0.0, p.y() - b.max.y()});
        return std::hypot(dx, dy);
    }

    struct near_agent {
        double distance;
        std::int64_t id;
        std::size_t index;
    };
    struct segment {
        double d2;
        vec2 a, b;
    };

    nn::proposal_net net_;
    proposal_net_model_config p_;
    std::unique_ptr<thread_pool> pool_;
    nn::proposal_net_input in_;
    nn::proposal_net_output out_;
    std::vector<near_agent> others_;
    std::vector<segment> segments_;
    std::vector<std::size_t> order_;
};

static_assert(ProposalModel<proposal_net_model>);

}  // namespace hype
