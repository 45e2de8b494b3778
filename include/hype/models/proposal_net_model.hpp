#pragma once
/// \file
/// hype::proposal_net_model: the ego proposal network (hype/nn/proposal_net.hpp) as a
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

#include "hype/core/eigen.hpp"
#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/thread_pool.hpp"
#include "hype/core/types.hpp"
#include "hype/dynamics/kinematic_bicycle.hpp"
#include "hype/models/concepts.hpp"
#include "hype/nn/proposal_net.hpp"
#include "hype/nn/proposal_net_config.hpp"
#include "hype/models/proposal_net_input.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// The proposal network as a hype::ProposalModel. propose(c, r, k) builds the input of the case with
/// hype::proposal_net_input_builder (the ego, the nearest agents and lane segments, the route waypoints,
/// all in the ego frame of c), runs the network, and returns the
/// k most likely of the K trajectories (best first) as proposals in the ego frame with F + 1 states:
/// states[0] is the ego at the origin, the rest come from the predicted positions, smoothed (see
/// smooth() and proposal_net_model_config::smoothing_degree), through hype::states_from_positions with
/// the ego's current speed; scores are the softmax of the logits over
/// the k returned. Throws hype::invalid_argument for k = 0 or k > K, an empty case, or NaN states.
class proposal_net_model {
public:
    explicit proposal_net_model(nn::proposal_net net, proposal_net_model_config p = {})
        : net_(std::move(net)), p_(p), builder_(p) {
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
        builder_.build(c, r, cfg, in_);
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
            smooth(positions);
            props[i].traj.dt = p_.dt;
            props[i].traj.states = states_from_positions(positions, start, p_.dt);
            props[i].score = std::exp(out_.logits[m] - top) / zsum;
            props[i].label = "proposal net, mode " + std::to_string(m);
        }
        return props;
    }

    /// Smooths positions[1..F] (positions[0] is the origin) with the least-squares polynomial of degree
    /// smoothing_degree in time through the origin; unchanged for degree 0 or fewer than degree + 1 steps.
    void smooth(std::vector<pose2>& positions) {
        if (positions.empty()) return;
        const std::size_t F = positions.size() - 1, d = p_.smoothing_degree;
        if (d == 0 || F <= d) return;
        if (smoother_.size() != F * F) {  // S = A (A^T A)^-1 A^T, A[t][j] = (t / F)^(j + 1)
            Eigen::MatrixXd A(static_cast<Eigen::Index>(F), static_cast<Eigen::Index>(d));
            for (std::size_t t = 0; t < F; ++t)
                for (std::size_t j = 0; j < d; ++j)
                    A(static_cast<Eigen::Index>(t), static_cast<Eigen::Index>(j)) =
                        std::pow(static_cast<double>(t + 1) / static_cast<double>(F), static_cast<double>(j + 1));
            const Eigen::MatrixXd S = A * (A.transpose() * A).ldlt().solve(A.transpose());
            smoother_.resize(F * F);
            for (std::size_t r = 0; r < F; ++r)
                for (std::size_t c = 0; c < F; ++c) smoother_[r * F + c] = S(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
            raw_.resize(F);
        }
        for (std::size_t t = 0; t < F; ++t) raw_[t] = positions[t + 1];
        for (std::size_t r = 0; r < F; ++r) {
            double x = 0.0, y = 0.0;
            for (std::size_t c = 0; c < F; ++c) {
                x += smoother_[r * F + c] * raw_[c].x;
                y += smoother_[r * F + c] * raw_[c].y;
            }
            positions[r + 1].x = x;
            positions[r + 1].y = y;
        }
    }

private:
    std::vector<double> smoother_;
    std::vector<pose2> raw_;
    nn::proposal_net net_;
    proposal_net_model_config p_;
    std::unique_ptr<thread_pool> pool_;
    nn::proposal_net_input in_;
    nn::proposal_net_output out_;
    proposal_net_input_builder builder_;
    std::vector<std::size_t> order_;
};

static_assert(ProposalModel<proposal_net_model>);

}  // namespace hype
