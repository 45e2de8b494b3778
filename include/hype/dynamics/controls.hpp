#pragma once
/// \file
/// Bicycle-specific pieces of the HYPE search: the discrete control perturbations around the
/// proposal (the expansion candidates) and the Gaussian control noise of the rollouts.

#include <algorithm>
#include <cmath>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/rng.hpp"
#include "hype/core/types.hpp"

namespace hype {

/// The grid of offsets {-n..n} x accel_step by {-n..n} x steer_step, nearest first.
///
/// Order: by normalized distance (i^2 + j^2 for offset (i accel_step, j steer_step)); among equal
/// distances steering before acceleration, left (+) before right (-), braking (-) before speeding up (+).
/// With the paper's values (0.5 m/s^2, 0.1 rad, n = 1) this gives 9 candidates:
/// (0,0), (0,+0.1), (0,-0.1), (-0.5,0), (+0.5,0), then the four diagonals.
[[nodiscard]] inline std::vector<control> control_perturbations(double accel_step = 0.5, double steer_step = 0.1,
                                                                int levels = 1) {
    require_positive(accel_step, "control_perturbations: accel_step");
    require_positive(steer_step, "control_perturbations: steer_step");
    require(levels >= 0 && levels <= 10, "control_perturbations: levels must be in [0, 10]");
    struct item {
        int i, j;
    };
    std::vector<item> items;
    for (int i = -levels; i <= levels; ++i)
        for (int j = -levels; j <= levels; ++j) items.push_back({i, j});
    auto rank = [](const item& a) {
        // Steering-only first within a distance shell, then acceleration-only, then mixed.
        const int kind = (a.i == 0) ? 0 : (a.j == 0 ? 1 : 2);
        return kind;
    };
    std::stable_sort(items.begin(), items.end(), [&](const item& a, const item& b) {
        const int da = a.i * a.i + a.j * a.j, db = b.i * b.i + b.j * b.j;
        if (da != db) return da < db;
        if (rank(a) != rank(b)) return rank(a) < rank(b);
        if (a.j != b.j) return a.j > b.j;  // left first
        return a.i < b.i;                  // braking first
    });
    std::vector<control> out;
    out.reserve(items.size());
    for (const auto& it : items) out.push_back({it.i * accel_step, it.j * steer_step});
    return out;
}

/// Zero-mean Gaussian noise on the controls (the paper's rollout noise: 0.2 m/s^2 and 0.03 rad).
struct gaussian_control_noise {
    double accel_sd = 0.2;
    double steer_sd = 0.03;
    [[nodiscard]] control operator()(rng& g) const noexcept {
        const double a = g.normal();
        const double s = g.normal();
        return {accel_sd * a, steer_sd * s};
    }
};

}  // namespace hype
