#pragma once
/// \file
/// The proposal network's vectorized input, built from a planning case and a route: what
/// hype::proposal_net_model feeds the network, and what hype_export writes for training (one builder,
/// so that training and inference cannot drift apart).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/nn/proposal_net_config.hpp"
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
    /// Degree of the least-squares polynomial in time, through the ego's current position, that each
    /// predicted trajectory is smoothed with before its headings and speeds are derived (0: none). A
    /// trained network's positions jitter by centimeters from step to step, which at low speed turns
    /// into heading swings that the bicycle's recovered controls then follow.
    std::size_t smoothing_degree = 4;

    void validate() const {
        require(smoothing_degree <= 8, "proposal_net_model_config.smoothing_degree must be in [0, 8]");
        require(max_agents >= 1, "proposal_net_model_config.max_agents must be at least 1 (the ego)");
        require_positive(lane_segment_length, "proposal_net_model_config.lane_segment_length");
        require_positive(route_spacing, "proposal_net_model_config.route_spacing");
        require_positive(dt, "proposal_net_model_config.dt");
        require(threads >= 1 && threads <= 256, "proposal_net_model_config.threads must be in [1, 256]");
    }
};

/// `base` with the input limits a weight file was trained with: its metadata's "max_agents" and
/// "max_lane_segments" (written by tools/train/train_proposal.py), where present. Throws
/// hype::parse_error naming `file` for a value that is not a count in [1, 10000].
[[nodiscard]] inline proposal_net_model_config with_trained_limits(proposal_net_model_config base,
                                                                   const std::map<std::string, std::string>& meta,
                                                                   const std::string& file = "metadata") {
    auto count = [&](const char* key, std::size_t& out) {
        const auto it = meta.find(key);
        if (it == meta.end()) return;
        const std::string& v = it->second;
        if (v.empty() || v.size() > 5 || v.find_first_not_of("0123456789") != std::string::npos || std::stoul(v) < 1 ||
            std::stoul(v) > 10000)
            throw parse_error(file + ": metadata '" + key + "' is '" + v + "', not a count in [1, 10000]");
        out = std::stoul(v);
    };
    count("max_agents", base.max_agents);
    count("max_lane_segments", base.max_lane_segments);
    return base;
}

/// Builds the network's input in the ego frame of a case: agent 0 is the ego with its logged history
/// (the last T + 1 states of c.history; missing older steps unobserved); then the other agents present
/// at the current step, nearest first (ties: lower id), at most max_agents - 1, with their states over
/// the same steps; the lane centerline segments of the map whose start point lies within the network's
/// radius of the ego (pieces of at most lane_segment_length), nearest first, at most max_lane_segments;
/// and L route waypoints every route_spacing meters along r from the ego's projection onto it (clamped
/// at its end; a straight line along the ego's heading if r is empty); ego_step is the ego's current
/// speed times dt (the velocity prior's input). Unobserved positions and headings are 0. Reuses its
/// buffers: no allocation once it has seen its largest scene.
class proposal_net_input_builder {
public:
    proposal_net_input_builder() = default;
    explicit proposal_net_input_builder(const proposal_net_model_config& p) : p_(p) { p_.validate(); }

    [[nodiscard]] const proposal_net_model_config& config() const noexcept { return p_; }

    /// Builds the input of case `c` (its ego frame) along route `r` into `in`, as the class comment says.
    /// Throws hype::invalid_argument for an empty case.
    void build(const planning_case& c, const route& r, const nn::proposal_net_config& cfg, nn::proposal_net_input& in) {
        if (!c.source || c.history.empty()) throw invalid_argument("proposal_net_input_builder: empty planning case");
        cfg.validate();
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
            if (l.box.empty() || aabb_distance(l.box, e.position()) > cfg.radius) continue;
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

        in.resize(cfg, 1 + others_.size(), segments_.size());
        // Unobserved entries are zero, so that the same case always gives the same arrays.
        std::fill(in.positions.begin(), in.positions.end(), 0.0f);
        std::fill(in.headings.begin(), in.headings.end(), 0.0f);
        // The ego: its logged history, newest last.
        const std::size_t nh = std::min(c.history.size(), T1);
        for (std::size_t k = 0; k < nh; ++k) put_state(in, T1, 0, T1 - nh + k, fr, c.history[c.history.size() - nh + k]);
        in.ego_step = static_cast<float>(c.current().speed * p_.dt);
        for (std::size_t n = 0; n < others_.size(); ++n) {
            const agent& a = sc.agents[others_[n].index];
            for (std::size_t t = 0; t < T1; ++t) {
                const agent_state* st = a.state_at(c.step - static_cast<int>(T - t));
                if (st) put_state(in, T1, 1 + n, t, fr, *st);
            }
        }
        for (std::size_t m = 0; m < segments_.size(); ++m) {
            in.lanes[4 * m] = static_cast<float>(segments_[m].a.x());
            in.lanes[4 * m + 1] = static_cast<float>(segments_[m].a.y());
            in.lanes[4 * m + 2] = static_cast<float>(segments_[m].b.x());
            in.lanes[4 * m + 3] = static_cast<float>(segments_[m].b.y());
        }
        if (cfg.route_embedding) {
            const double s0 = r.empty() ? 0.0 : r.project(e.position()).s;
            for (std::size_t k = 0; k < cfg.route_waypoints; ++k) {
                const double s = static_cast<double>(k) * p_.route_spacing;
                const pose2 w = r.empty() ? pose2{s, 0.0, 0.0} : fr.to_local(r.at(s0 + s));
                in.route[3 * k] = static_cast<float>(w.x);
                in.route[3 * k + 1] = static_cast<float>(w.y);
                in.route[3 * k + 2] = static_cast<float>(wrap_angle(w.heading));
            }
        }
    }

private:
    static void put_state(nn::proposal_net_input& in, std::size_t T1, std::size_t n, std::size_t t, const frame2& fr,
                          const agent_state& s) {
        const pose2 p = fr.to_local(s.pose());
        in.positions[(n * T1 + t) * 2] = static_cast<float>(p.x);
        in.positions[(n * T1 + t) * 2 + 1] = static_cast<float>(p.y);
        in.headings[n * T1 + t] = static_cast<float>(p.heading);
        in.valid[n * T1 + t] = 1;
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

    proposal_net_model_config p_;
    std::vector<near_agent> others_;
    std::vector<segment> segments_;
};

}  // namespace hype
