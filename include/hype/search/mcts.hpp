#pragma once
/// \file
/// A generic Monte Carlo Tree Search that refines a guiding proposal (the HYPE search).
///
/// The search is a class template over the dynamics (what it stores: states and actions); the proposal
/// heuristic, the cost volume and the rollout policy are arguments of `search` (constrained by the
/// concepts of hype/core/concepts.hpp). It knows nothing about driving.
///
/// Tree. The root holds the initial state. A node at tree level l (root: l = 0) has children that
/// each hold one heuristic candidate for `steps_per_level` simulation steps: child i of a level-l node
/// applies heuristic.candidate(i, t) at steps t = l*steps_per_level, ..., (l+1)*steps_per_level - 1
/// (the last level may be shorter). The tree has ceil(horizon / steps_per_level) levels. A heuristic
/// with the state-aware overloads candidate(i, t, state) and nominal(t, state) (for example
/// hype::path_steering_heuristic) is asked with the state being advanced.
///
/// One iteration.
///  1. Selection: from the root, while the node is not terminal and has as many children as progressive
///     widening allows, N_expand(v) = max(1, floor(k v^gamma)) for a node visited v times (capped by the
///     heuristic's candidate count), descend to the child maximizing the UCB score
///     Q/V + c sqrt(ln V_parent / V).
///  2. Expansion: otherwise add the node's next candidate (candidates are expanded in heuristic order)
///     and simulate it through its level with the dynamics, recording each step's cost.
///  3. Simulation: from the new node, the rollout policy chooses the actions up to the horizon.
///  4. Backup: the trajectory's reward is added to Q and V of every node on the selected path.
/// Every action passes through `dynamics.constrain` first when the dynamics provide it, so all
/// recorded controls respect the actuation limits.
///
/// Cost and reward. The cost of a complete trajectory is the maximum of the cost volume's step costs
/// over steps 1..horizon (the HYPE cost), plus `mean_weight` times their mean (0 by default: the
/// paper's cost). Nodes cache the running maximum and sum over their path, so a rollout only evaluates
/// the steps below its node. The reward of a trajectory of cost C >= 0 is
///     r = cost_scale / (cost_scale + C)  in (0, 1],
/// which is 1 for a free trajectory, 1/2 at C = cost_scale and tends to 0 as C grows. Rewards in [0, 1]
/// are what UCB1's exploration constant c = sqrt(2) presumes; `cost_scale` sets which cost differences
/// the search resolves (about the typical cost of an acceptable trajectory).
///
/// Result. The returned trajectory is the lowest-cost complete trajectory found (tree path plus its
/// rollout), with the controls that were applied. The search starts from the guiding proposal itself:
/// the nominal actions without noise are simulated first and their cost (`nominal_cost`) is the initial
/// best, so the result is never worse than following the proposal.
///
/// Termination: after `iterations` iterations, or earlier when `time_budget_s` > 0 and that much
/// wall-clock time has passed (checked every 8 iterations), or when a deadline set with set_deadline
/// has passed (checked before the first iteration and every 8 after), which makes the search anytime.
/// Either way the result is at least the simulated proposal.
///
/// Memory. Nodes live in an arena of `node_limit()` = `iterations + 1` nodes, reserved at construction
/// (and again by the first search of a copied or moved-from search) and reused by every call, as are the
/// scratch buffers; `search_into` with a result object that already has the horizon's size allocates
/// nothing. A search is deterministic given the generator's state.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/concepts.hpp"
#include "hype/core/error.hpp"
#include "hype/core/rng.hpp"

namespace hype {

/// Configuration of the search. Validated once by the search's constructor.
struct mcts_config {
    std::size_t iterations = 200;       ///< iteration budget (the paper: 200 per proposal)
    double time_budget_s = 0.0;         ///< optional wall-clock budget in seconds; 0 disables it
    std::size_t horizon = 30;           ///< simulation steps (the paper: 3 s at 10 Hz)
    double dt = 0.1;                    ///< s per simulation step
    std::size_t steps_per_level = 5;    ///< simulation steps spanned by one tree level
    double exploration = std::numbers::sqrt2;  ///< UCB constant c
    double widening_k = 2.0;            ///< progressive widening k
    double widening_gamma = 0.5;        ///< progressive widening gamma
    double cost_scale = 1.0;            ///< reward = cost_scale / (cost_scale + cost)
    /// Weight of the mean step cost added to the maximum: C = max_t c_t + mean_weight * mean_t c_t.
    /// 0 is the paper's cost (the maximum alone); > 0 keeps a signal once the worst step is fixed.
    double mean_weight = 0.0;

    /// Throws hype::invalid_argument naming the first bad field.
    void validate() const {
        if (iterations < 1 || iterations > 10'000'000)
            throw invalid_argument("mcts_config.iterations must be in [1, 1e7], got " + std::to_string(iterations));
        require_non_negative(time_budget_s, "mcts_config.time_budget_s");
        if (horizon < 1 || horizon > 100'000)
            throw invalid_argument("mcts_config.horizon must be in [1, 1e5], got " + std::to_string(horizon));
        require_positive(dt, "mcts_config.dt");
        if (steps_per_level < 1 || steps_per_level > horizon)
            throw invalid_argument("mcts_config.steps_per_level must be in [1, horizon], got " +
                                   std::to_string(steps_per_level));
        require_non_negative(exploration, "mcts_config.exploration");
        require_positive(widening_k, "mcts_config.widening_k");
        require(std::isfinite(widening_gamma) && widening_gamma >= 0.0 && widening_gamma <= 1.0,
                "mcts_config.widening_gamma must be in [0, 1]");
        require_positive(cost_scale, "mcts_config.cost_scale");
        require_non_negative(mean_weight, "mcts_config.mean_weight");
    }

    /// The cost of a complete trajectory from the maximum and the sum of its step costs over the horizon.
    [[nodiscard]] double trajectory_cost(double worst, double sum) const noexcept {
        return worst + (mean_weight / static_cast<double>(horizon)) * sum;
    }

    /// Number of tree levels below the root.
    [[nodiscard]] std::size_t levels() const noexcept { return (horizon + steps_per_level - 1) / steps_per_level; }
};

/// Counters of one search.
struct search_stats {
    std::size_t iterations = 0;    ///< iterations run
    std::size_t rollouts = 0;      ///< iterations that ended in a rollout (the others reached a terminal node)
    std::size_t nodes = 0;         ///< nodes in the tree, root included
    std::size_t max_depth = 0;     ///< deepest tree level reached
    std::size_t improvements = 0;  ///< times a new best trajectory was found
    std::size_t root_children = 0; ///< children of the root
    double elapsed_s = 0.0;        ///< wall-clock time of the search
    bool time_limited = false;     ///< true if the time budget ended the search
};

/// The refined trajectory: horizon + 1 states (states[0] is the root) and the horizon controls that
/// were applied (after the dynamics' constraints), with its cost and the guiding proposal's cost.
template <class State, class Action>
struct search_result {
    std::vector<State> states;
    std::vector<Action> controls;
    double cost = std::numeric_limits<double>::infinity();          ///< C of `states`
    double nominal_cost = std::numeric_limits<double>::infinity();  ///< C of the nominal actions
    search_stats stats;
};

/// Progressive widening: the number of children a node visited `visits` times may have.
[[nodiscard]] inline std::size_t widening_limit(double k, double gamma, std::size_t visits) noexcept {
    const double v = static_cast<double>(visits);
    const double n = (gamma == 0.5) ? k * std::sqrt(v) : k * std::pow(v, gamma);
    const double f = std::floor(n);
    return f < 1.0 ? std::size_t{1} : static_cast<std::size_t>(f);
}

template <Dynamics D>
class mcts {
public:
    using dynamics_type = D;
    using state_type = typename D::state_type;
    using action_type = typename D::action_type;
    using result_type = search_result<state_type, action_type>;

    /// One tree node. Public so that tests and tools can inspect the tree after a search.
    struct node {
        state_type state{};        ///< state at the end of this node's level (root: the initial state)
        double prefix_cost = 0.0;  ///< max step cost over steps 1 .. end of this node's level
        double prefix_sum = 0.0;   ///< sum of the step costs over the same steps
        double total_reward = 0.0; ///< Q: sum of backed-up rewards
        double mean_reward = 0.0;  ///< Q / V, kept up to date by the backup
        double inv_sqrt_visits = 0.0;  ///< 1 / sqrt(V), kept up to date by the backup
        std::uint32_t visits = 0;  ///< V
        std::uint32_t parent = npos;
        std::uint32_t first_child = npos;
        std::uint32_t next_sibling = npos;
        std::uint32_t candidate = 0;     ///< heuristic candidate applied on the edge from the parent
        std::uint32_t depth = 0;         ///< tree level
        std::uint32_t num_children = 0;
        std::uint32_t last_child = npos;
    };
    static constexpr std::uint32_t npos = std::numeric_limits<std::uint32_t>::max();

    explicit mcts(D dynamics, mcts_config config = {}) : dynamics_(std::move(dynamics)), cfg_(config) {
        cfg_.validate();
        reserve();
    }

    [[nodiscard]] const mcts_config& config() const noexcept { return cfg_; }
    /// A wall-clock deadline for the following searches (e.g. the end of a planning cycle's budget);
    /// a search that reaches it stops and reports time_limited. clear_deadline() removes it.
    void set_deadline(std::chrono::steady_clock::time_point t) noexcept {
        deadline_ = t;
        has_deadline_ = true;
    }
    void clear_deadline() noexcept { has_deadline_ = false; }
    /// The most nodes a tree holds, root included: one per iteration plus the root.
    [[nodiscard]] std::size_t node_limit() const noexcept { return cfg_.iterations + 1; }
    [[nodiscard]] const D& dynamics() const noexcept { return dynamics_; }
    /// The tree of the last search (nodes_[0] is the root).
    [[nodiscard]] const std::vector<node>& tree() const noexcept { return nodes_; }

    /// Runs one search from `root`, guided by `heuristic`, priced by `cost` and simulated by `rollout`,
    /// and returns the refined trajectory.
    template <class Heuristic, class Cost, class Rollout>
        requires ProposalHeuristic<Heuristic, D> && CostVolume<Cost, state_type> && RolloutPolicy<Rollout, D>
    [[nodiscard]] result_type search(const state_type& root, const Heuristic& heuristic, const Cost& cost,
                                     const Rollout& rollout, rng& g) {
        result_type r;
        search_into(root, heuristic, cost, rollout, g, r);
        return r;
    }

    /// Like `search`, writing into `out` (reusing its buffers: no allocation once they are sized).
    template <class Heuristic, class Cost, class Rollout>
        requires ProposalHeuristic<Heuristic, D> && CostVolume<Cost, state_type> && RolloutPolicy<Rollout, D>
    void search_into(const state_type& root, const Heuristic& heuristic, const Cost& cost, const Rollout& rollout,
                     rng& g, result_type& out) {
        using clock = std::chrono::steady_clock;
        const auto t_start = clock::now();
        reserve();  // a copied or moved-from search may have lost its arena's capacity
        if constexpr (requires { root.is_finite(); }) {
            if (!root.is_finite()) throw invalid_argument("mcts::search: the root state has a NaN or infinite field");
        }
        if (static_cast<std::size_t>(cost.steps()) < cfg_.horizon)
            throw invalid_argument("mcts::search: the cost volume covers " + std::to_string(cost.steps()) +
                                   " steps but the horizon is " + std::to_string(cfg_.horizon));

        const std::size_t horizon = cfg_.horizon;
        const std::size_t levels = cfg_.levels();
        out.stats = {};

        // The guiding proposal itself: nominal actions, no noise. It is the initial best.
        const double nominal = simulate(
            root, [&](std::size_t t, const state_type& s) { return nominal_of(heuristic, t, s); }, cost, out.states,
            out.controls);
        out.nominal_cost = nominal;
        out.cost = nominal;

        nodes_.clear();
        node r0;
        r0.state = root;
        nodes_.push_back(r0);
        scratch_states_[0] = root;

        const double c = cfg_.exploration;
        std::size_t it = 0;
        for (; it < cfg_.iterations; ++it) {
            if (cfg_.time_budget_s > 0.0 && (it & 7u) == 7u &&
                std::chrono::duration<double>(clock::now() - t_start).count() >= cfg_.time_budget_s) {
                out.stats.time_limited = true;
                break;
            }
            if (has_deadline_ && (it & 7u) == 0u && clock::now() >= deadline_) {
                out.stats.time_limited = true;
                break;
            }
            // 1. Selection (and 2. expansion).
            std::uint32_t cur = 0;
            while (true) {
                node& n = nodes_[cur];
                if (n.depth >= levels) break;  // terminal
                const std::size_t available = heuristic.candidate_count(n.depth);
                if (available == 0) break;  // nothing to expand: treat as a leaf
                const std::size_t allowed =
                    std::min(available, widening_limit(cfg_.widening_k, cfg_.widening_gamma, n.visits));
                if (n.num_children < allowed && nodes_.size() < node_limit()) {
                    cur = expand(cur, heuristic, cost);
                    break;
                }
                if (n.num_children == 0) break;
                cur = select(n, c);
            }
            // 3. Simulation.
            const node& leaf = nodes_[cur];
            double worst = leaf.prefix_cost, sum = leaf.prefix_sum;
            const std::size_t start = std::min(horizon, static_cast<std::size_t>(leaf.depth) * cfg_.steps_per_level);
            if (start < horizon) {
                ++out.stats.rollouts;
                scratch_states_[start] = leaf.state;
                for (std::size_t t = start; t < horizon; ++t) {
                    const action_type want = rollout.action(scratch_states_[t], t, g);
                    scratch_actions_[t] = apply(scratch_states_[t], want, scratch_states_[t + 1]);
                    const double ct = static_cast<double>(cost.step_cost(scratch_states_[t + 1], t + 1));
                    worst = std::max(worst, ct);
                    sum += ct;
                }
            }
            const double total = cfg_.trajectory_cost(worst, sum);
            // 4. Backup.
            const double reward = cfg_.cost_scale / (cfg_.cost_scale + total);
            for (std::uint32_t k = cur; k != npos; k = nodes_[k].parent) {
                node& n = nodes_[k];
                n.visits += 1;
                n.total_reward += reward;
                const double v = static_cast<double>(n.visits);
                n.mean_reward = n.total_reward / v;
                n.inv_sqrt_visits = 1.0 / std::sqrt(v);
            }
            if (total < out.cost) {
                record_best(cur, start, heuristic, out);
                out.cost = total;
                ++out.stats.improvements;
            }
        }

        out.stats.iterations = it;
        out.stats.nodes = nodes_.size();
        std::size_t depth = 0;
        for (const node& n : nodes_) depth = std::max<std::size_t>(depth, n.depth);
        out.stats.max_depth = depth;
        out.stats.root_children = nodes_[0].num_children;
        out.stats.elapsed_s = std::chrono::duration<double>(clock::now() - t_start).count();
    }

    /// Simulates the actions `action_at(t, state)` from `root` over the horizon without noise, each
    /// through the dynamics' constraints, into `states` (horizon + 1, states[0] = root) and the applied
    /// `controls` (horizon), and returns the trajectory's cost under `cost` (the search's aggregation).
    /// The search prices its guiding proposal this way; callers price fixed alternatives (e.g. braking
    /// along the proposal) on the same terms. No allocation once the vectors have the horizon's size.
    template <class ActionAt, class Cost>
        requires CostVolume<Cost, state_type> && requires(ActionAt& f, std::size_t t, const state_type& s) {
            { f(t, s) } -> std::convertible_to<action_type>;
        }
    double simulate(const state_type& root, ActionAt&& action_at, const Cost& cost, std::vector<state_type>& states,
                    std::vector<action_type>& controls) const {
        const std::size_t horizon = cfg_.horizon;
        states.resize(horizon + 1);
        controls.resize(horizon);
        states[0] = root;
        double worst = 0.0, sum = 0.0;
        for (std::size_t t = 0; t < horizon; ++t) {
            controls[t] = apply(states[t], action_at(t, states[t]), states[t + 1]);
            const double ct = static_cast<double>(cost.step_cost(states[t + 1], t + 1));
            worst = std::max(worst, ct);
            sum += ct;
        }
        return cfg_.trajectory_cost(worst, sum);
    }

private:
    // Sizes the arena and the scratch buffers (a no-op once they are: copies and moves do not keep a
    // vector's capacity, and expand() relies on it to keep references valid).
    void reserve() {
        if (nodes_.capacity() < node_limit()) nodes_.reserve(node_limit());
        if (path_.capacity() < cfg_.levels() + 1) path_.reserve(cfg_.levels() + 1);
        scratch_states_.resize(cfg_.horizon + 1);
        scratch_actions_.resize(cfg_.horizon);
    }

    // The heuristic's actions in state `s` at step t: its state-aware overloads when it has them
    // (e.g. path_steering_heuristic), else the time-indexed ones.
    template <class Heuristic>
    static action_type candidate_of(const Heuristic& h, std::size_t index, std::size_t t, const state_type& s) {
        if constexpr (requires { h.candidate(index, t, s); })
            return h.candidate(index, t, s);
        else
            return h.candidate(index, t);
    }
    template <class Heuristic>
    static action_type nominal_of(const Heuristic& h, std::size_t t, const state_type& s) {
        if constexpr (requires { h.nominal(t, s); })
            return h.nominal(t, s);
        else
            return h.nominal(t);
    }

    // Applies `want` in state `s` (constrained when the dynamics support it), writes the next state
    // and returns the applied action.
    action_type apply(const state_type& s, const action_type& want, state_type& next) const {
        if constexpr (ConstrainedDynamics<D>) {
            const action_type a = dynamics_.constrain(s, want, cfg_.dt);
            next = dynamics_.step(s, a, cfg_.dt);
            return a;
        } else {
            next = dynamics_.step(s, want, cfg_.dt);
            return want;
        }
    }

    // UCB: argmax Q/V + c sqrt(ln V_parent / V) = mean + (c sqrt(ln V_parent)) / sqrt(V).
    std::uint32_t select(const node& n, double c) const {
        const double explore = c * std::sqrt(std::log(static_cast<double>(n.visits)));
        std::uint32_t best = n.first_child;
        double best_score = -std::numeric_limits<double>::infinity();
        for (std::uint32_t k = n.first_child; k != npos; k = nodes_[k].next_sibling) {
            const node& ch = nodes_[k];
            const double score = ch.mean_reward + explore * ch.inv_sqrt_visits;
            if (score > best_score) {
                best_score = score;
                best = k;
            }
        }
        return best;
    }

    template <class Heuristic, class Cost>
    std::uint32_t expand(std::uint32_t parent_index, const Heuristic& heuristic, const Cost& cost) {
        const auto idx = static_cast<std::uint32_t>(nodes_.size());
        nodes_.emplace_back();
        node& parent = nodes_[parent_index];  // after emplace_back: capacity was reserved, no reallocation
        node& ch = nodes_.back();
        ch.parent = parent_index;
        ch.candidate = parent.num_children;
        ch.depth = parent.depth + 1;
        if (parent.last_child == npos)
            parent.first_child = idx;
        else
            nodes_[parent.last_child].next_sibling = idx;
        parent.last_child = idx;
        parent.num_children += 1;

        const std::size_t t0 = static_cast<std::size_t>(parent.depth) * cfg_.steps_per_level;
        const std::size_t t1 = std::min(cfg_.horizon, t0 + cfg_.steps_per_level);
        state_type s = parent.state;
        double prefix = parent.prefix_cost, prefix_sum = parent.prefix_sum;
        for (std::size_t t = t0; t < t1; ++t) {
            state_type next;
            apply(s, candidate_of(heuristic, ch.candidate, t, s), next);
            s = next;
            const double ct = static_cast<double>(cost.step_cost(s, t + 1));
            prefix = std::max(prefix, ct);
            prefix_sum += ct;
        }
        ch.state = s;
        ch.prefix_cost = prefix;
        ch.prefix_sum = prefix_sum;
        return idx;
    }

    // Writes the trajectory of the tree path to `leaf` followed by the rollout in the scratch buffers
    // (which starts at step `start`) into `out`.
    template <class Heuristic>
    void record_best(std::uint32_t leaf, std::size_t start, const Heuristic& heuristic, result_type& out) {
        path_.clear();
        for (std::uint32_t k = leaf; nodes_[k].parent != npos; k = nodes_[k].parent) path_.push_back(k);
        out.states[0] = nodes_[0].state;
        std::size_t t = 0;
        for (auto p = path_.rbegin(); p != path_.rend(); ++p) {
            const node& n = nodes_[*p];
            const std::size_t t1 = std::min(cfg_.horizon, static_cast<std::size_t>(n.depth) * cfg_.steps_per_level);
            for (; t < t1; ++t)
                out.controls[t] = apply(out.states[t], candidate_of(heuristic, n.candidate, t, out.states[t]), out.states[t + 1]);
        }
        for (; t < cfg_.horizon && t >= start; ++t) {
            out.controls[t] = scratch_actions_[t];
            out.states[t + 1] = scratch_states_[t + 1];
        }
    }

    D dynamics_;
    mcts_config cfg_;
    std::chrono::steady_clock::time_point deadline_{};
    bool has_deadline_ = false;
    std::vector<node> nodes_;
    std::vector<std::uint32_t> path_;
    std::vector<state_type> scratch_states_;
    std::vector<action_type> scratch_actions_;
};

}  // namespace hype
