#pragma once
/// \file
/// The configuration, input and output of the ego proposal network (proposal_net.hpp): its
/// hyper-parameters with their safetensors metadata form, the vectorized scene it reads, and the K
/// trajectories with their logits it returns.

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "hype/core/error.hpp"

namespace hype::nn {

/// The network's hyper-parameters. Defaults: the paper's configuration (HiVT's, E = 128, 50 m, K = 3).
struct proposal_net_config {
    std::size_t embed = 128;          ///< E
    std::size_t heads = 8;            ///< attention heads (E must be a multiple)
    std::size_t history_steps = 10;   ///< T displacement steps: T + 1 history positions (1 s at 10 Hz)
    std::size_t future_steps = 30;    ///< F positions per trajectory (3 s at 10 Hz)
    std::size_t modes = 3;            ///< K trajectories
    double radius = 50.0;             ///< m, local region of the agent-agent and agent-lane interactions
    std::size_t temporal_layers = 4;  ///< transformer layers over the history steps
    std::size_t global_layers = 3;    ///< global interaction layers
    std::size_t route_waypoints = 20; ///< L route waypoints
    bool route_embedding = true;      ///< false: the paper's M0 ablation (F'_ego = F_ego)
    std::size_t ffn_multiplier = 4;   ///< feed-forward width, in multiples of E
    /// hype's extension, not the paper's: the decoder's displacements are residuals on the ego's
    /// constant velocity, proposal_net_input::ego_step along its heading (proposal_net.hpp, step 6).
    /// Weight files without the metadata key have it off.
    bool velocity_prior = false;

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        ::hype::require(embed >= 1 && embed <= 4096, "proposal_net_config.embed must be in [1, 4096]");
        ::hype::require(heads >= 1 && embed % heads == 0, "proposal_net_config.heads must divide embed");
        ::hype::require(history_steps >= 1 && history_steps <= 1000, "proposal_net_config.history_steps must be in [1, 1000]");
        ::hype::require(future_steps >= 1 && future_steps <= 10000, "proposal_net_config.future_steps must be in [1, 10000]");
        ::hype::require(modes >= 1 && modes <= 1000, "proposal_net_config.modes must be in [1, 1000]");
        ::hype::require_positive(radius, "proposal_net_config.radius");
        ::hype::require(temporal_layers >= 1 && temporal_layers <= 64, "proposal_net_config.temporal_layers must be in [1, 64]");
        ::hype::require(global_layers >= 1 && global_layers <= 64, "proposal_net_config.global_layers must be in [1, 64]");
        ::hype::require(!route_embedding || (route_waypoints >= 1 && route_waypoints <= 10000),
                        "proposal_net_config.route_waypoints must be in [1, 10000] with the route embedding");
        ::hype::require(ffn_multiplier >= 1 && ffn_multiplier <= 64, "proposal_net_config.ffn_multiplier must be in [1, 64]");
    }

    /// The configuration stored in a weight file's metadata by tools/nn/proposal_net.py (every field,
    /// as text). Throws hype::parse_error for a missing or unreadable field, then validates.
    [[nodiscard]] static proposal_net_config from_metadata(const std::map<std::string, std::string>& meta,
                                                           const std::string& file = "metadata") {
        auto text = [&](const char* key) -> const std::string& {
            const auto it = meta.find(key);
            if (it == meta.end()) throw parse_error(file + ": no '" + key + "' in the metadata (a proposal network configuration)");
            return it->second;
        };
        auto size = [&](const char* key) {
            const std::string& s = text(key);
            if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
                throw parse_error(file + ": metadata '" + key + "' is '" + s + "', not a count");
            return static_cast<std::size_t>(std::stoull(s));
        };
        proposal_net_config c;
        c.embed = size("embed");
        c.heads = size("heads");
        c.history_steps = size("history_steps");
        c.future_steps = size("future_steps");
        c.modes = size("modes");
        {
            const std::string& s = text("radius");
            char* end = nullptr;
            c.radius = std::strtod(s.c_str(), &end);
            if (s.empty() || end != s.c_str() + s.size()) throw parse_error(file + ": metadata 'radius' is '" + s + "', not a number");
        }
        c.temporal_layers = size("temporal_layers");
        c.global_layers = size("global_layers");
        c.route_waypoints = size("route_waypoints");
        {
            const std::string& s = text("route_embedding");
            if (s != "true" && s != "false") throw parse_error(file + ": metadata 'route_embedding' is '" + s + "', not true or false");
            c.route_embedding = s == "true";
        }
        c.ffn_multiplier = size("ffn_multiplier");
        if (const auto it = meta.find("velocity_prior"); it != meta.end()) {  // optional: older files lack it
            if (it->second != "true" && it->second != "false")
                throw parse_error(file + ": metadata 'velocity_prior' is '" + it->second + "', not true or false");
            c.velocity_prior = it->second == "true";
        }
        c.validate();
        return c;
    }

    /// The configuration as safetensors metadata, the inverse of from_metadata (the keys and formats of
    /// tools/nn/proposal_net.py's ProposalNetConfig.metadata(); the radius in its shortest exact form;
    /// velocity_prior only when on, as files from before it have no such key).
    [[nodiscard]] std::map<std::string, std::string> metadata() const {
        char buf[64];
        const auto r = std::to_chars(buf, buf + sizeof buf, radius);
        std::map<std::string, std::string> m{{"embed", std::to_string(embed)},
                {"heads", std::to_string(heads)},
                {"history_steps", std::to_string(history_steps)},
                {"future_steps", std::to_string(future_steps)},
                {"modes", std::to_string(modes)},
                {"radius", std::string(buf, r.ptr)},
                {"temporal_layers", std::to_string(temporal_layers)},
                {"global_layers", std::to_string(global_layers)},
                {"route_waypoints", std::to_string(route_waypoints)},
                {"route_embedding", route_embedding ? "true" : "false"},
                {"ffn_multiplier", std::to_string(ffn_multiplier)}};
        if (velocity_prior) m.emplace("velocity_prior", "true");
        return m;
    }
};

/// The network's input: one scene of N agents (agent 0 the ego) and M lane segments, in a common scene
/// frame (m, rad); row-major arrays.
struct proposal_net_input {
    std::size_t agents = 0;            ///< N >= 1
    std::vector<float> positions;      ///< [N, T+1, 2]: (x, y) at history steps 0..T, T = the current step
    std::vector<float> headings;       ///< [N, T+1]
    std::vector<std::uint8_t> valid;   ///< [N, T+1]: nonzero where the agent is observed (agent 0 at T at least)
    std::size_t lane_segments = 0;     ///< M >= 0
    std::vector<float> lanes;          ///< [M, 4]: centerline segments (x0, y0, x1, y1), driving direction
    std::vector<float> route;          ///< [L, 3]: waypoints (x, y, heading) in agent 0's frame (ignored without the route embedding)
    float ego_step = 0.0f;             ///< m: the ego's current speed times the step duration (read by the velocity prior only)

    /// Sizes every array for `n` agents and `m` segments (values unspecified, validity cleared).
    void resize(const proposal_net_config& c, std::size_t n, std::size_t m) {
        agents = n;
        lane_segments = m;
        positions.resize(n * (c.history_steps + 1) * 2);
        headings.resize(n * (c.history_steps + 1));
        valid.assign(n * (c.history_steps + 1), 0);
        lanes.resize(m * 4);
        route.resize(c.route_embedding ? c.route_waypoints * 3 : 0);
    }
};

/// What one forward pass worked on (after the radius and validity tests).
struct proposal_net_stats {
    std::size_t agents = 0;          ///< present agents (observed at the current step)
    std::size_t steps = 0;           ///< agent-agent queries: (present agent, existing displacement step)
    std::size_t agent_pairs = 0;     ///< agent-agent keys over all steps (neighbours within the radius)
    std::size_t lane_pairs = 0;      ///< agent-lane keys (segments within the radius)
    std::size_t global_pairs = 0;    ///< global interaction keys, first layer
};

/// The network's output: K trajectories in agent 0's frame and their logits.
struct proposal_net_output {
    std::vector<float> positions;  ///< [K, F, 2]: positions at future steps 1..F
    std::vector<float> logits;     ///< [K]
    std::vector<float> scores;     ///< [K]: softmax of the logits
};

}  // namespace hype::nn
