#pragma once
/// \file
/// The proposal heuristic of HYPE in generic form: candidates are a fixed, ordered list of offsets
/// added to the guiding proposal's action at each simulation step.
///
/// Candidate i at step t applies nominal(t) + offsets[i]. The offsets are expanded in the order
/// given, so put the most promising first (for HYPE: the zero offset, then the nearest perturbations;
/// see hype::control_perturbations for the bicycle's acceleration x steering grid). The heuristic owns
/// its buffers; `set_nominal` reuses their capacity, so re-guiding it every planning cycle does not
/// allocate once it has seen the longest proposal.

#include <algorithm>
#include <concepts>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"

namespace hype {

/// An action that can be perturbed: a regular value (default "no action") with `a + b` for offsets.
template <class A>
concept OffsetAction = std::regular<A> && requires(const A& a, const A& b) {
    { a + b } -> std::convertible_to<A>;
};

template <OffsetAction Action>
class perturbation_heuristic {
public:
    using action_type = Action;

    perturbation_heuristic() = default;
    /// `offsets` must not be empty; by convention offsets[0] is the zero offset.
    explicit perturbation_heuristic(std::span<const Action> offsets, std::span<const Action> nominal = {}) {
        set_offsets(offsets);
        set_nominal(nominal);
    }

    void set_offsets(std::span<const Action> offsets) {
        require(!offsets.empty(), "perturbation_heuristic: the offset list is empty");
        offsets_.assign(offsets.begin(), offsets.end());
    }

    /// The guiding proposal's actions, one per simulation step. Steps past the end hold the last action.
    void set_nominal(std::span<const Action> nominal) { nominal_.assign(nominal.begin(), nominal.end()); }

    [[nodiscard]] std::size_t candidate_count(std::size_t /*level*/) const noexcept { return offsets_.size(); }

    [[nodiscard]] Action candidate(std::size_t index, std::size_t step) const noexcept {
        return nominal(step) + offsets_[index];
    }

    [[nodiscard]] Action nominal(std::size_t step) const noexcept {
        if (nominal_.empty()) return Action{};
        return nominal_[std::min(step, nominal_.size() - 1)];
    }

    [[nodiscard]] std::span<const Action> offsets() const noexcept { return offsets_; }
    [[nodiscard]] std::span<const Action> nominal_actions() const noexcept { return nominal_; }

private:
    std::vector<Action> offsets_;
    std::vector<Action> nominal_;
};

}  // namespace hype
