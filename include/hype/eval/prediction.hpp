#pragma once
/// \file
/// Prediction metrics: how good proposals are as forecasts of the logged ego future, and how good an
/// occupancy prediction is against the logged boxes. The definitions follow the benchmarks the
/// networks' recipes come from (../shared/specs/training.md):
///
/// Proposals (HiVT / Argoverse): of the K best-scored proposals, the mode with the smallest final
/// displacement (FDE) is "the best mode"; minADE_K and minFDE_K are its average and final displacement,
/// and it is a miss (MR_K) when that FDE exceeds `miss_threshold` (2 m). Top-1 ADE / FDE are those of
/// the best-scored proposal. Displacements are Euclidean, over the future steps 1..T: proposal state
/// t + 1 against truth[t] (proposal states[0] is now).
///
/// Occupancy (Waymo occupancy-flow metrics, torchmetrics calibration), per future step, accumulated over
/// all cells of all samples added, then read per step and as the mean over steps:
///  - PR-AUC over 100 thresholds: a cell is predicted occupied when p > threshold, thresholds
///    {-1e-7, 1/99, 2/99, ..., 98/99, 1 + 1e-7}; the area under precision-recall is summed bucket by
///    bucket with the interpolation of Davis and Goadrich (precision interpolated linearly in the
///    number of predicted positives), as tf.keras.metrics.AUC(curve="PR") does;
///  - soft-IoU = sum(p y) / (sum(p) + sum(y) - sum(p y)), 0 when no cell is occupied in the truth;
///  - ECE over 15 equal bins of p in [0, 1]: sum over bins of (n_b / N) |mean(y)_b - mean(p)_b|;
///  - Brier score: mean (p - y)^2.
/// Ground truth y is 0 or 1 (a cell whose value is >= 0.5 counts as occupied).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"

namespace hype {

/// Displacement metrics of one sample (see the file comment).
struct displacement_metrics {
    std::size_t modes = 0;   ///< proposals considered (min(K, available))
    std::size_t best = 0;    ///< index (into the proposals given) of the best mode by FDE
    double min_ade = 0.0;    ///< m
    double min_fde = 0.0;    ///< m
    bool miss = false;       ///< min_fde > miss_threshold
    double top1_ade = 0.0;   ///< m, the best-scored proposal's
    double top1_fde = 0.0;   ///< m
};

/// Scores proposals (ego frame: each `states[0]` is now, states[t + 1] the prediction of truth[t]) with
/// their `scores` against the logged future `truth` (same frame), using the `k` best-scored proposals.
/// Throws hype::invalid_argument for no proposal, k = 0, an empty truth, a proposal with fewer than
/// truth.size() + 1 states, sizes that disagree, or a non-finite value.
template <class Trajectory>
[[nodiscard]] displacement_metrics score_proposals(std::span<const Trajectory> proposals, std::span<const double> scores,
                                                   std::span<const vec2> truth, std::size_t k,
                                                   double miss_threshold = 2.0) {
    require(!proposals.empty(), "score_proposals: no proposal");
    require(scores.size() == proposals.size(), "score_proposals: one score per proposal is needed");
    require(k >= 1, "score_proposals: k must be at least 1");
    require(!truth.empty(), "score_proposals: the logged future is empty");
    require(std::isfinite(miss_threshold) && miss_threshold >= 0.0, "score_proposals: bad miss threshold");
    for (const vec2& p : truth)
        require(std::isfinite(p.x()) && std::isfinite(p.y()), "score_proposals: the logged future is not finite");
    // The proposals by descending score (ties: the earlier first).
    std::vector<std::size_t> order(proposals.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
        if (!std::isfinite(scores[i]))
            throw invalid_argument("score_proposals: score " + std::to_string(i) + " is not finite");
        order[i] = i;
    }
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return scores[a] > scores[b]; });
    const std::size_t n = truth.size();
    auto errors = [&](std::size_t i, double& ade, double& fde) {
        const auto& st = proposals[i];
        if (st.size() < n + 1)
            throw invalid_argument("score_proposals: proposal " + std::to_string(i) + " has " + std::to_string(st.size()) +
                                   " states, the logged future needs " + std::to_string(n + 1));
        double sum = 0.0, last = 0.0;
        for (std::size_t t = 0; t < n; ++t) {
            const double dx = static_cast<double>(st[t + 1].x) - truth[t].x();
            const double dy = static_cast<double>(st[t + 1].y) - truth[t].y();
            last = std::hypot(dx, dy);
            if (!std::isfinite(last))
                throw invalid_argument("score_proposals: proposal " + std::to_string(i) + " is not finite");
            sum += last;
        }
        ade = sum / static_cast<double>(n);
        fde = last;
    };
    displacement_metrics m;
    m.modes = std::min(k, proposals.size());
    errors(order[0], m.top1_ade, m.top1_fde);
    m.best = order[0];
    m.min_ade = m.top1_ade;
    m.min_fde = m.top1_fde;
    for (std::size_t j = 1; j < m.modes; ++j) {
        double ade = 0.0, fde = 0.0;
        errors(order[j], ade, fde);
        if (fde < m.min_fde) {
            m.min_fde = fde;
            m.min_ade = ade;
            m.best = order[j];
        }
    }
    m.miss = m.min_fde > miss_threshold;
    return m;
}

/// Occupancy metrics of one step (see the file comment).
struct occupancy_step_metrics {
    double pr_auc = 0.0;
    double soft_iou = 0.0;
    double ece = 0.0;
    double brier = 0.0;
    std::size_t cells = 0;     ///< cells scored
    std::size_t occupied = 0;  ///< of which occupied in the truth
};

/// Accumulates occupancy predictions against ground truth, per future step, over any number of samples.
/// add() allocates nothing once the accumulator is sized (steps given at construction).
class occupancy_metrics {
public:
    static constexpr std::size_t thresholds = 100;
    static constexpr std::size_t ece_bins = 15;

    explicit occupancy_metrics(std::size_t steps) : acc_(steps) {
        require(steps >= 1 && steps <= 10000, "occupancy_metrics: steps must be in [1, 10000]");
    }

    [[nodiscard]] std::size_t steps() const noexcept { return acc_.size(); }

    /// The threshold of index i (0 .. 99): -1e-7, 1/99, ..., 98/99, 1 + 1e-7.
    [[nodiscard]] static double threshold(std::size_t i) noexcept {
        constexpr double eps = 1e-7;
        if (i == 0) return -eps;
        if (i + 1 == thresholds) return 1.0 + eps;
        return static_cast<double>(i) / static_cast<double>(thresholds - 1);
    }

    /// Adds one step (1-based) of one sample: predicted probabilities and ground truth, cell by cell (the
    /// same layout). Throws hype::invalid_argument for a step out of range, sizes that differ, or a
    /// probability that is not finite or outside [0, 1].
    void add(std::size_t step, std::span<const float> predicted, std::span<const float> truth) {
        require(step >= 1 && step <= acc_.size(), "occupancy_metrics::add: step out of range");
        require(predicted.size() == truth.size(), "occupancy_metrics::add: prediction and truth differ in size");
        step_acc& a = acc_[step - 1];
        for (std::size_t c = 0; c < predicted.size(); ++c) {
            const double p = predicted[c];
            if (!(p >= 0.0 && p <= 1.0))  // also NaN
                throw invalid_argument("occupancy_metrics::add: probability " + std::to_string(p) + " at cell " +
                                       std::to_string(c) + " is not in [0, 1]");
            if (!std::isfinite(truth[c])) throw invalid_argument("occupancy_metrics::add: truth is not finite");
            const bool y = truth[c] >= 0.5f;
            // How many thresholds lie below p (p > threshold): index 0 always (p >= 0 > -1e-7), i / 99 for
            // i = 1..98 while i < 99 p, the last (1 + 1e-7) never; so 1..99. A float times 99 is exact in
            // a double, so the count is exact (a test checks it against the comparison itself).
            std::size_t below = 1;
            if (p > 0.0) below += std::min<std::size_t>(thresholds - 2, static_cast<std::size_t>(std::ceil(p * (thresholds - 1))) - 1);
            (y ? a.pos_at : a.neg_at)[below] += 1;
            a.cells += 1;
            a.occupied += y ? 1 : 0;
            a.sum_py += y ? p : 0.0;
            a.sum_p += p;
            a.sq_err += (p - (y ? 1.0 : 0.0)) * (p - (y ? 1.0 : 0.0));
            const std::size_t bin = std::min<std::size_t>(ece_bins - 1, static_cast<std::size_t>(p * ece_bins));
            a.bin_n[bin] += 1;
            a.bin_p[bin] += p;
            a.bin_y[bin] += y ? 1.0 : 0.0;
        }
    }

    /// The metrics of one step (1-based). Zero for a step without cells.
    [[nodiscard]] occupancy_step_metrics step(std::size_t step) const {
        require(step >= 1 && step <= acc_.size(), "occupancy_metrics::step: step out of range");
        const step_acc& a = acc_[step - 1];
        occupancy_step_metrics m;
        m.cells = a.cells;
        m.occupied = a.occupied;
        if (a.cells == 0) return m;
        const double n = static_cast<double>(a.cells);
        const double sum_y = static_cast<double>(a.occupied);
        const double denom = a.sum_p + sum_y - a.sum_py;
        m.soft_iou = a.occupied > 0 && denom > 0.0 ? a.sum_py / denom : 0.0;
        m.brier = a.sq_err / n;
        for (std::size_t b = 0; b < ece_bins; ++b)
            if (a.bin_n[b] > 0) {
                const double nb = static_cast<double>(a.bin_n[b]);
                m.ece += nb / n * std::abs(a.bin_y[b] / nb - a.bin_p[b] / nb);
            }
        m.pr_auc = pr_auc(a);
        return m;
    }

    /// The mean of each metric over the steps that have cells.
    [[nodiscard]] occupancy_step_metrics mean() const {
        occupancy_step_metrics m;
        std::size_t used = 0;
        for (std::size_t t = 1; t <= acc_.size(); ++t) {
            const occupancy_step_metrics s = step(t);
            if (s.cells == 0) continue;
            ++used;
            m.pr_auc += s.pr_auc;
            m.soft_iou += s.soft_iou;
            m.ece += s.ece;
            m.brier += s.brier;
            m.cells += s.cells;
            m.occupied += s.occupied;
        }
        if (used > 0) {
            const double u = static_cast<double>(used);
            m.pr_auc /= u;
            m.soft_iou /= u;
            m.ece /= u;
            m.brier /= u;
        }
        return m;
    }

private:
    struct step_acc {
        // pos_at[b]: occupied cells with exactly b thresholds below their p (predicted occupied at
        // thresholds 0..b-1); neg_at likewise for free cells.
        std::array<std::size_t, thresholds> pos_at{}, neg_at{};
        std::size_t cells = 0, occupied = 0;
        double sum_py = 0.0, sum_p = 0.0, sq_err = 0.0;
        std::array<std::size_t, ece_bins> bin_n{};
        std::array<double, ece_bins> bin_p{}, bin_y{};
    };

    // PR-AUC from the confusion counts at every threshold, interpolated bucket by bucket.
    static double pr_auc(const step_acc& a) {
        // tp[i], fp[i]: cells predicted occupied at threshold i (p > threshold(i)), i.e. with more than i
        // thresholds below their p.
        std::array<double, thresholds> tp{}, fp{};
        double pos = 0.0, neg = 0.0;
        for (std::size_t i = thresholds; i-- > 0;) {
            tp[i] = pos;
            fp[i] = neg;
            pos += static_cast<double>(a.pos_at[i]);
            neg += static_cast<double>(a.neg_at[i]);
        }
        const double total_pos = static_cast<double>(a.occupied);
        double area = 0.0;
        for (std::size_t i = 0; i + 1 < thresholds; ++i) {
            const double dtp = tp[i] - tp[i + 1];
            const double p0 = tp[i] + fp[i], p1 = tp[i + 1] + fp[i + 1];
            const double dp = p0 - p1;
            if (dp <= 0.0 || total_pos <= 0.0) continue;  // no change in this bucket (then dtp = 0 too), or no positive
            const double slope = dtp / dp;                  // precision's slope in the predicted positives
            const double intercept = tp[i + 1] - slope * p1;
            const double ratio = (p0 > 0.0 && p1 > 0.0) ? p0 / p1 : 1.0;
            area += slope * (dtp + intercept * std::log(ratio)) / total_pos;  // tp + fn = all positives
        }
        return area;
    }

    std::vector<step_acc> acc_;
};

}  // namespace hype
