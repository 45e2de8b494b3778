#pragma once
/// \file
/// HYPE's structured rollout policy in generic form: follow the guide's nominal action plus noise.
///
/// `Guide` is anything with `nominal(step)` (e.g. perturbation_heuristic); `Noise` is a callable
/// `Action(rng&)` (e.g. hype::gaussian_control_noise) whose result adds to the guide's action. Clipping
/// to actuation and jerk limits is done by the dynamics (ConstrainedDynamics::constrain), which the
/// search applies to every action.
///
/// The rollout keeps a reference to its guide: the guide must outlive it (a temporary guide is
/// rejected at compile time).

#include <concepts>
#include <cstddef>

#include "hype/core/rng.hpp"

namespace hype {

/// A guide of a structured rollout: `g.nominal(step)` is the guiding action at a simulation step.
template <class G>
concept RolloutGuide = requires(const G& g, std::size_t step) { g.nominal(step); };

/// Rollout noise for guide G: `n(g)` draws a perturbation from `g` that adds to G's nominal action,
/// giving an action of the same type.
template <class N, class G>
concept RolloutNoise = RolloutGuide<G> && std::copy_constructible<N> && requires(const N& n, const G& guide, rng& g) {
    { guide.nominal(std::size_t{}) + n(g) } -> std::convertible_to<decltype(guide.nominal(std::size_t{}))>;
};

template <RolloutGuide Guide, class Noise>
    requires RolloutNoise<Noise, Guide>
class structured_rollout {
public:
    /// A rollout guided by `guide`, kept by pointer (not copied): it must outlive the rollout and its
    /// copies. `noise` is copied.
    structured_rollout(const Guide& guide, Noise noise) : guide_(&guide), noise_(noise) {}
    /// The rollout points at its guide, so the guide cannot be a temporary.
    structured_rollout(const Guide&& guide, Noise noise) = delete;

    /// The guide's action at `step` plus noise; a guide with a state-aware `nominal(step, state)` (e.g.
    /// path_steering_heuristic) is asked with the state.
    template <class State>
    [[nodiscard]] auto action(const State& state, std::size_t step, rng& g) const {
        if constexpr (requires { guide_->nominal(step, state); })
            return guide_->nominal(step, state) + noise_(g);
        else
            return guide_->nominal(step) + noise_(g);
    }

    [[nodiscard]] const Guide& guide() const noexcept { return *guide_; }
    [[nodiscard]] const Noise& noise() const noexcept { return noise_; }

private:
    const Guide* guide_;
    Noise noise_;
};

}  // namespace hype
