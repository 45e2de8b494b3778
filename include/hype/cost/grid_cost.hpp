#pragma once
/// \file
/// HYPE's grid-based convolutional cost and its cost-volume policies.
///
///     C(tau) = max_t  sum_{x,y} W_ego(x, y) * (alpha O^t(x, y) + beta D^t(x, y))
///
/// with the ego-shaped kernel W_ego placed at the ego's pose and heading at step t.
///
/// Definitions used here (all policies compute the same quantity):
///  - W_ego has weight w = res^2 / (length * width) on every cell whose centre lies inside the ego's
///    oriented box (hype::for_each_box_row) and 0 elsewhere; it sums to about 1, so the occupancy term
///    is the mean occupancy under the vehicle and does not depend on the grid resolution.
///  - O^t is the occupancy probability at future step t (t = 1..T) from an occupancy_view.
///  - D^t(x, y) = (x - p_t.x)^2 + (y - p_t.y)^2, in m^2, where p_t is the box centre of the guiding
///    proposal at step t (the "deviation map"). Its kernel sum is the squared distance between the
///    ego's and the proposal's box centres plus the box's own second moment (length^2 + width^2) / 12,
///    which is therefore the minimum of the deviation term, reached when following the proposal.
///  - Off-grid rule: a cell outside the grid has occupancy `outside_occupancy` (default 0: the grid
///    has no prediction there); D is analytic and defined everywhere. No policy reads outside the grid.
///
/// Policies (both satisfy CostVolume<P, ego_state>; any type with .x, .y, .heading works as a state):
///  - exact_grid_cost: sums alpha O + beta D cell by cell over the footprint, in double.
///  - fast_grid_cost: per footprint row, the occupancy sum from row prefix sums (built lazily, per step
///    and row, the first time a row is touched) and the deviation sum in closed form; cost O(rows of the
///    footprint) instead of O(cells). Agrees with exact_grid_cost to float rounding of the prefix sums
///    (tests pin |difference| <= 1e-5 * (1 + cost)). Not safe for concurrent calls on one object (the
///    lazy cache is mutable); use one cost volume per search thread.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "hype/core/concepts.hpp"
#include "hype/core/error.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/types.hpp"
#include "hype/cost/footprint.hpp"

namespace hype {

/// A non-owning view of an occupancy volume: `steps` grids of `grid.rows x grid.cols` floats in
/// [0, 1], stored step-major then row-major: element (t, r, c) for future step t+1 is at
/// data[(t * rows + r) * cols + c].
struct occupancy_view {
    const float* data = nullptr;
    std::size_t steps = 0;
    grid_spec grid{};

    [[nodiscard]] std::size_t size() const noexcept { return steps * grid.cells(); }
    /// Occupancy at future step t (1-based), row r, column c (all inside).
    [[nodiscard]] float at(std::size_t t, int r, int c) const noexcept {
        return data[(t - 1) * grid.cells() + grid.index(r, c)];
    }
};

/// Weights and geometry of the HYPE grid cost.
struct grid_cost_params {
    double alpha = 10.0;           ///< weight of the occupancy term (mean occupancy under the ego)
    double beta = 0.1;             ///< weight of the deviation term, 1/m^2
    vehicle_footprint footprint{};  ///< the ego's box
    float outside_occupancy = 0.0f; ///< occupancy of cells outside the grid, in [0, 1]

    void validate() const {
        detail::require_non_negative(alpha, "grid_cost_params.alpha");
        detail::require_non_negative(beta, "grid_cost_params.beta");
        footprint.validate();
        detail::require(outside_occupancy >= 0.0f && outside_occupancy <= 1.0f,
                        "grid_cost_params.outside_occupancy must be in [0, 1]");
    }
};

/// The two terms of a footprint cost, each already weighted (occupancy: alpha * ..., deviation: beta * ...).
struct cost_terms {
    double occupancy = 0.0;
    double deviation = 0.0;
    [[nodiscard]] double total() const noexcept { return occupancy + deviation; }
};

namespace detail {

/// State shared by the grid cost policies: the occupancy volume, the reference (proposal) centres and
/// the parameters.
class grid_cost_base {
public:
    explicit grid_cost_base(const grid_cost_params& p) : p_(p) {
        p_.validate();
        second_moment_ =
            (p_.footprint.length * p_.footprint.length + p_.footprint.width * p_.footprint.width) / 12.0;
    }

    [[nodiscard]] const grid_cost_params& params() const noexcept { return p_; }
    [[nodiscard]] const occupancy_view& occupancy() const noexcept { return occ_; }
    /// Steps covered: limited by the occupancy volume and by the reference (which needs T + 1 states).
    [[nodiscard]] std::size_t steps() const noexcept {
        return ref_.empty() ? 0 : std::min(occ_.steps, ref_.size() - 1);
    }
    /// The smallest possible deviation term, beta (length^2 + width^2) / 12 (following the proposal).
    [[nodiscard]] double minimum_deviation_term() const noexcept { return p_.beta * second_moment_; }

    /// The guiding proposal: `reference[t]` is its state at step t (reference[0] = now), so a horizon of
    /// T steps needs T + 1 states. Only positions and headings are used (box centres are derived with
    /// the footprint's centre offset). Reuses the buffer's capacity.
    template <PlanarState State>
    void set_reference(std::span<const State> reference) {
        ref_.resize(reference.size());
        for (std::size_t i = 0; i < reference.size(); ++i) {
            const State& s = reference[i];
            if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.heading))
                throw invalid_argument("grid cost: reference state " + std::to_string(i) + " is NaN or infinite");
            const pose2 c = p_.footprint.center({s.x, s.y, s.heading});
            ref_[i] = {c.x, c.y};
        }
    }

protected:
    void set_occupancy_base(const occupancy_view& occ) {
        occ.grid.validate();
        detail::require(occ.data != nullptr || occ.steps == 0, "grid cost: occupancy data is null");
        occ_ = occ;
        kernel_weight_ = occ.grid.cell_area() / p_.footprint.area();
    }

    void check_step(std::size_t t) const {
        if (t < 1 || t > steps())
            throw invalid_argument("grid cost: step " + std::to_string(t) + " outside [1, " + std::to_string(steps()) +
                                   "]");
    }

    struct point {
        double x, y;
    };
    grid_cost_params p_;
    occupancy_view occ_{};
    std::vector<point> ref_;
    double kernel_weight_ = 0.0;
    double second_moment_ = 0.0;
};

}  // namespace detail

/// Exact reference policy: sums alpha O + beta D over every cell under the footprint.
class exact_grid_cost : public detail::grid_cost_base {
public:
    explicit exact_grid_cost(const grid_cost_params& p = {}) : grid_cost_base(p) {}

    /// Binds an occupancy volume (not copied: it must outlive the uses of this object).
    void set_occupancy(const occupancy_view& occ) { set_occupancy_base(occ); }

    /// Both weighted terms of the cost of placing the ego at reference pose `pose` at step t (1-based).
    [[nodiscard]] cost_terms footprint_terms(const pose2& pose, std::size_t t) const {
        check_step(t);
        const grid_spec& g = occ_.grid;
        const pose2 c = p_.footprint.center(pose);
        const point ref = ref_[t];
        const float* slab = occ_.data + (t - 1) * g.cells();
        double occ_sum = 0.0, dev_sum = 0.0;
        const double outside = p_.outside_occupancy;
        for_each_box_row(g, c, p_.footprint.length, p_.footprint.width, [&](int r, int c0, int c1) {
            const double dy = g.row_center(r) - ref.y;
            const double dy2 = dy * dy;
            for (int col = c0; col < c1; ++col) {
                const double dx = g.col_center(col) - ref.x;
                dev_sum += dx * dx + dy2;
                occ_sum += g.contains_cell(r, col) ? static_cast<double>(slab[g.index(r, col)]) : outside;
            }
        });
        return {p_.alpha * kernel_weight_ * occ_sum, p_.beta * kernel_weight_ * dev_sum};
    }

    [[nodiscard]] double footprint_cost(const pose2& pose, std::size_t t) const { return footprint_terms(pose, t).total(); }

    /// CostVolume: cost of state `s` at step t.
    template <PlanarState State>
    [[nodiscard]] double step_cost(const State& s, std::size_t t) const {
        return footprint_cost({s.x, s.y, s.heading}, t);
    }
};

/// Fast policy: row prefix sums for the occupancy, closed form for the deviation.
class fast_grid_cost : public detail::grid_cost_base {
public:
    explicit fast_grid_cost(const grid_cost_params& p = {}) : grid_cost_base(p) {}

    /// Binds an occupancy volume (not copied) and invalidates the prefix cache. The cache buffers are
    /// (re)allocated only when the volume is larger than any seen before.
    void set_occupancy(const occupancy_view& occ) {
        set_occupancy_base(occ);
        const std::size_t rows_total = occ.steps * static_cast<std::size_t>(occ.grid.rows);
        prefix_.resize(rows_total * (static_cast<std::size_t>(occ.grid.cols) + 1));
        ready_.assign(rows_total, 0);
    }

    [[nodiscard]] cost_terms footprint_terms(const pose2& pose, std::size_t t) const {
        check_step(t);
        const grid_spec& g = occ_.grid;
        const pose2 c = p_.footprint.center(pose);
        const point ref = ref_[t];
        const double res = g.resolution;
        const double outside = p_.outside_occupancy;
        double occ_sum = 0.0, dev_sum = 0.0;
        for_each_box_row(g, c, p_.footprint.length, p_.footprint.width, [&](int r, int c0, int c1) {
            const double n = c1 - c0;
            // Deviation: sum over k = 0..n-1 of (a + k res)^2 + dy^2, a = x_{c0} - ref.x.
            const double a = g.col_center(c0) - ref.x;
            const double dy = g.row_center(r) - ref.y;
            dev_sum += n * (a * a + dy * dy) + a * res * n * (n - 1.0) +
                       res * res * (n - 1.0) * n * (2.0 * n - 1.0) / 6.0;
            // Occupancy: in-grid part from the prefix sums, the rest at the outside value.
            if (r < 0 || r >= g.rows) {
                occ_sum += n * outside;
                return;
            }
            const int lo = std::max(c0, 0), hi = std::min(c1, g.cols);
            if (hi > lo) {
                const float* row = row_prefix(t, r);
                occ_sum += static_cast<double>(row[hi] - row[lo]);
                occ_sum += (n - (hi - lo)) * outside;
            } else {
                occ_sum += n * outside;
            }
        });
        return {p_.alpha * kernel_weight_ * occ_sum, p_.beta * kernel_weight_ * dev_sum};
    }

    [[nodiscard]] double footprint_cost(const pose2& pose, std::size_t t) const { return footprint_terms(pose, t).total(); }

    template <PlanarState State>
    [[nodiscard]] double step_cost(const State& s, std::size_t t) const {
        return footprint_cost({s.x, s.y, s.heading}, t);
    }

    /// Number of (step, row) prefix rows built since the last set_occupancy (for diagnostics).
    [[nodiscard]] std::size_t rows_built() const noexcept {
        return static_cast<std::size_t>(std::count(ready_.begin(), ready_.end(), std::uint8_t{1}));
    }

private:
    const float* row_prefix(std::size_t t, int r) const {
        const grid_spec& g = occ_.grid;
        const std::size_t key = (t - 1) * static_cast<std::size_t>(g.rows) + static_cast<std::size_t>(r);
        float* p = prefix_.data() + key * (static_cast<std::size_t>(g.cols) + 1);
        if (!ready_[key]) {
            const float* src = occ_.data + (t - 1) * g.cells() + g.index(r, 0);
            float acc = 0.0f;
            p[0] = 0.0f;
            for (int k = 0; k < g.cols; ++k) {
                acc += src[k];
                p[k + 1] = acc;
            }
            ready_[key] = 1;
        }
        return p;
    }

    mutable std::vector<float> prefix_;
    mutable std::vector<std::uint8_t> ready_;
};

}  // namespace hype
