#pragma once
/// \file
/// HYPE's structured rollout policy in generic form: follow the guide's nominal action plus noise.
///
/// `Guide` is anything with `nominal(step)` (e.g. perturbation_heuristic); `Noise` is a callable
/// `Action(rng&)` (e.g. hype::gaussian_control_noise). Clipping to actuation and jerk limits is done
/// by the dynamics (ConstrainedDynamics::constrain), which the search applies to every action.

#include <cstddef>

#include "hype/core/rng.hpp"

namespace hype {

template <class Guide, class Noise>
class structured_rollout {
public:
    structured_rollout(const Guide& guide, Noise noise) : guide_(&guide), noise_(noise) {}

    template <class State>
    [[nodiscard]] auto action(const State& /*state*/, std::size_t step, rng& g) const {
        return guide_->nominal(step) + noise_(g);
    }

    [[nodiscard]] const Noise& noise() const noexcept { return noise_; }

private:
    const Guide* guide_;
    Noise noise_;
};

}  // namespace hype
