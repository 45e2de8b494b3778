// Prediction metrics on hand-computed cases: displacement metrics of proposals (HiVT's convention: the
// best mode by final displacement) and occupancy metrics (PR-AUC with 100 thresholds, soft-IoU, ECE-15,
// Brier).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <vector>

#include <hype/eval/prediction.hpp>

namespace {

using hype::vec2;

struct xy {
    double x, y;
};
using path = std::vector<xy>;

// states[0] is now; states[t + 1] predicts truth[t]. Truth: x = 1, 2, 3 on y = 0.
path along(std::vector<double> dy, std::vector<double> dx = {0.0, 0.0, 0.0}) {
    path p{{0.0, 0.0}};
    for (std::size_t t = 0; t < dy.size(); ++t) p.push_back({static_cast<double>(t + 1) + dx[t], dy[t]});
    return p;
}

TEST(PredictionMetrics, ProposalsBestModeByFinalDisplacement) {
    const std::vector<vec2> truth{{1.0, 0.0}, {2.0, 0.0}, {3.0, 0.0}};
    // A: 1 m off all along (ADE 1, FDE 1); E: right until the end, 1.2 m off there (ADE 0.4, FDE 1.2);
    // C: 0.5 m off all along (ADE 0.5, FDE 0.5).
    const std::vector<path> props{along({1.0, 1.0, 1.0}), along({0.0, 0.0, 1.2}), along({0.5, -0.5, 0.5})};
    const std::vector<double> scores{0.5, 0.3, 0.2};
    auto score = [&](std::size_t k, double miss = 2.0) {
        return hype::score_proposals(std::span<const path>(props), scores, truth, k, miss);
    };
    const auto k1 = score(1);
    EXPECT_EQ(k1.modes, 1u);
    EXPECT_EQ(k1.best, 0u);
    EXPECT_NEAR(k1.min_ade, 1.0, 1e-12);
    EXPECT_NEAR(k1.min_fde, 1.0, 1e-12);
    EXPECT_FALSE(k1.miss);
    // K = 2: E has the smaller ADE (0.4) but the larger FDE: the best mode stays A, and minADE is A's.
    const auto k2 = score(2);
    EXPECT_EQ(k2.best, 0u);
    EXPECT_NEAR(k2.min_ade, 1.0, 1e-12);
    EXPECT_NEAR(k2.min_fde, 1.0, 1e-12);
    // K = 3: C.
    const auto k3 = score(3);
    EXPECT_EQ(k3.best, 2u);
    EXPECT_NEAR(k3.min_ade, 0.5, 1e-12);
    EXPECT_NEAR(k3.min_fde, 0.5, 1e-12);
    EXPECT_NEAR(k3.top1_ade, 1.0, 1e-12);  // the best-scored proposal is still A
    EXPECT_NEAR(k3.top1_fde, 1.0, 1e-12);
    EXPECT_EQ(score(6).modes, 3u);
    // A miss: the best FDE over the threshold.
    EXPECT_TRUE(score(2, 0.9).miss);
    EXPECT_FALSE(score(3, 0.9).miss);
    // The score order decides which K proposals count: with C best-scored, K = 1 is C.
    const std::vector<double> c_first{0.1, 0.2, 0.7};
    EXPECT_EQ(hype::score_proposals(std::span<const path>(props), c_first, truth, 1).best, 2u);
}

TEST(PredictionMetrics, ProposalsRejectBadInput) {
    const std::vector<vec2> truth{{1.0, 0.0}, {2.0, 0.0}, {3.0, 0.0}};
    const std::vector<path> props{along({0.0, 0.0, 0.0})};
    const std::vector<double> one{1.0};
    const std::vector<path> none;
    EXPECT_THROW((void)hype::score_proposals(std::span<const path>(none), std::vector<double>{}, truth, 1), hype::invalid_argument);
    EXPECT_THROW((void)hype::score_proposals(std::span<const path>(props), one, truth, 0), hype::invalid_argument);
    EXPECT_THROW((void)hype::score_proposals(std::span<const path>(props), std::vector<double>{1.0, 2.0}, truth, 1),
                 hype::invalid_argument);
    EXPECT_THROW((void)hype::score_proposals(std::span<const path>(props), one, std::vector<vec2>{}, 1), hype::invalid_argument);
    const std::vector<vec2> longer{{1.0, 0.0}, {2.0, 0.0}, {3.0, 0.0}, {4.0, 0.0}};
    EXPECT_THROW((void)hype::score_proposals(std::span<const path>(props), one, longer, 1), hype::invalid_argument);
    std::vector<path> nan_prop = props;
    nan_prop[0][2].y = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW((void)hype::score_proposals(std::span<const path>(nan_prop), one, truth, 1), hype::invalid_argument);
    EXPECT_THROW((void)hype::score_proposals(std::span<const path>(props), std::vector<double>{std::nan("")}, truth, 1),
                 hype::invalid_argument);
}

TEST(PredictionMetrics, OccupancyKnownAnswers) {
    hype::occupancy_metrics m(3);
    // Step 1: a perfect prediction: PR-AUC 1, soft-IoU 1, ECE 0, Brier 0.
    m.add(1, std::vector<float>{1.0f, 0.0f, 0.0f, 1.0f}, std::vector<float>{1.0f, 0.0f, 0.0f, 1.0f});
    const auto s1 = m.step(1);
    EXPECT_NEAR(s1.pr_auc, 1.0, 1e-12);
    EXPECT_NEAR(s1.soft_iou, 1.0, 1e-12);
    EXPECT_NEAR(s1.ece, 0.0, 1e-12);
    EXPECT_NEAR(s1.brier, 0.0, 1e-12);
    EXPECT_EQ(s1.cells, 4u);
    EXPECT_EQ(s1.occupied, 2u);
    // Step 2: a constant 0.5 over 1 occupied cell of 4: PR-AUC = the prevalence, 0.25.
    m.add(2, std::vector<float>{0.5f, 0.5f, 0.5f, 0.5f}, std::vector<float>{1.0f, 0.0f, 0.0f, 0.0f});
    const auto s2 = m.step(2);
    EXPECT_NEAR(s2.pr_auc, 0.25, 1e-12);
    EXPECT_NEAR(s2.soft_iou, 0.5 / (2.0 + 1.0 - 0.5), 1e-12);
    EXPECT_NEAR(s2.brier, (0.25 * 4) / 4.0, 1e-12);
    EXPECT_NEAR(s2.ece, 0.25, 1e-12);  // one bin: |0.25 - 0.5|
    // Step 3, in two samples (the accumulator sums over samples): A (occupied, 0.8), B (free, 0.8), C
    // (occupied, 0.3). Thresholds below 0.8: 80, below 0.3: 30. The PR curve has two buckets:
    //  - between thresholds 29 and 30 (C drops out): dtp = 1, predicted positives 3 -> 2, slope 1,
    //    intercept 1 - 2 = -1: increment (1 - ln 1.5) / 2;
    //  - between 79 and 80 (A, B drop out): dtp = 1, positives 2 -> 0, slope 0.5, intercept 0: 0.5 / 2.
    m.add(3, std::vector<float>{0.8f, 0.8f}, std::vector<float>{1.0f, 0.0f});
    m.add(3, std::vector<float>{0.3f}, std::vector<float>{1.0f});
    const auto s3 = m.step(3);
    EXPECT_NEAR(s3.pr_auc, (1.0 - std::log(1.5)) / 2.0 + 0.25, 1e-6);
    const double pa = 0.8f, pc = 0.3f;  // the float values, as stored
    EXPECT_NEAR(s3.soft_iou, (pa + pc) / (2 * pa + pc + 2.0 - (pa + pc)), 1e-9);
    EXPECT_NEAR(s3.brier, ((1 - pa) * (1 - pa) + pa * pa + (1 - pc) * (1 - pc)) / 3.0, 1e-9);
    // ECE: bin 12 holds A and B (mean p 0.8, mean y 0.5), bin 4 holds C (0.3 vs 1).
    EXPECT_NEAR(s3.ece, 2.0 / 3.0 * std::abs(0.5 - pa) + 1.0 / 3.0 * std::abs(1.0 - pc), 1e-9);
    // The mean over the steps.
    const auto mean = m.mean();
    EXPECT_NEAR(mean.pr_auc, (s1.pr_auc + s2.pr_auc + s3.pr_auc) / 3.0, 1e-12);
    EXPECT_NEAR(mean.brier, (s1.brier + s2.brier + s3.brier) / 3.0, 1e-12);
    EXPECT_EQ(mean.cells, 11u);
}

// PR-AUC straight from the definition: confusion counts by comparing every cell with every threshold.
double brute_pr_auc(const std::vector<float>& p, const std::vector<float>& y) {
    const std::size_t n = hype::occupancy_metrics::thresholds;
    std::vector<double> tp(n, 0.0), fp(n, 0.0);
    double positives = 0.0;
    for (std::size_t c = 0; c < p.size(); ++c) {
        positives += y[c] >= 0.5f ? 1.0 : 0.0;
        for (std::size_t i = 0; i < n; ++i)
            if (static_cast<double>(p[c]) > hype::occupancy_metrics::threshold(i)) (y[c] >= 0.5f ? tp : fp)[i] += 1.0;
    }
    double area = 0.0;
    for (std::size_t i = 0; i + 1 < n; ++i) {
        const double dtp = tp[i] - tp[i + 1], p0 = tp[i] + fp[i], p1 = tp[i + 1] + fp[i + 1], dp = p0 - p1;
        if (dp <= 0.0) continue;
        const double slope = dtp / dp, intercept = tp[i + 1] - slope * p1;
        area += slope * (dtp + intercept * std::log(p0 > 0.0 && p1 > 0.0 ? p0 / p1 : 1.0)) / positives;
    }
    return area;
}

TEST(PredictionMetrics, PrAucAgreesWithTheDefinitionAtEveryThreshold) {
    // Every threshold value itself (as a float: just above or below it) and its float neighbours, with
    // labels in a fixed pseudo-random pattern.
    std::vector<float> p, y;
    for (int k = 0; k <= 99; ++k) {
        const float v = static_cast<float>(k / 99.0);
        for (float q : {v, std::nextafter(v, 0.0f), std::nextafter(v, 1.0f)}) {
            p.push_back(std::clamp(q, 0.0f, 1.0f));
            y.push_back(((k * 7 + static_cast<int>(p.size())) % 3 == 0) ? 1.0f : 0.0f);
        }
    }
    hype::occupancy_metrics m(1);
    m.add(1, p, y);
    EXPECT_NEAR(m.step(1).pr_auc, brute_pr_auc(p, y), 1e-12);
}

TEST(PredictionMetrics, OccupancyEdgesAndErrors) {
    hype::occupancy_metrics m(2);
    // Nothing occupied in the truth: soft-IoU and PR-AUC are 0; an empty step scores 0 and the mean skips it.
    m.add(1, std::vector<float>{0.2f, 0.0f}, std::vector<float>{0.0f, 0.0f});
    EXPECT_EQ(m.step(1).soft_iou, 0.0);
    EXPECT_EQ(m.step(1).pr_auc, 0.0);
    EXPECT_EQ(m.step(2).cells, 0u);
    EXPECT_NEAR(m.mean().brier, 0.02, 1e-7);
    // Thresholds: -1e-7, 1/99 .. 98/99, 1 + 1e-7.
    EXPECT_LT(hype::occupancy_metrics::threshold(0), 0.0);
    EXPECT_NEAR(hype::occupancy_metrics::threshold(1), 1.0 / 99.0, 1e-15);
    EXPECT_GT(hype::occupancy_metrics::threshold(99), 1.0);
    // Ranking is what PR-AUC measures: the occupied cell scored above the free one gives 1. Below it, the
    // curve runs from recall 0 (only the free cell predicted: precision 0) to recall 1 at precision 1/2,
    // interpolated in the predicted positives (1 -> 2): area 1 - ln 2.
    hype::occupancy_metrics a(1), b(1);
    a.add(1, std::vector<float>{0.6f, 0.4f}, std::vector<float>{1.0f, 0.0f});
    b.add(1, std::vector<float>{0.4f, 0.6f}, std::vector<float>{1.0f, 0.0f});
    EXPECT_NEAR(a.step(1).pr_auc, 1.0, 1e-12);
    EXPECT_NEAR(b.step(1).pr_auc, 1.0 - std::log(2.0), 1e-12);
    EXPECT_THROW(m.add(0, std::vector<float>{0.1f}, std::vector<float>{0.0f}), hype::invalid_argument);
    EXPECT_THROW(m.add(3, std::vector<float>{0.1f}, std::vector<float>{0.0f}), hype::invalid_argument);
    EXPECT_THROW(m.add(1, std::vector<float>{0.1f, 0.2f}, std::vector<float>{0.0f}), hype::invalid_argument);
    EXPECT_THROW(m.add(1, std::vector<float>{1.5f}, std::vector<float>{0.0f}), hype::invalid_argument);
    EXPECT_THROW(m.add(1, std::vector<float>{std::nanf("")}, std::vector<float>{0.0f}), hype::invalid_argument);
    EXPECT_THROW(m.add(1, std::vector<float>{0.5f}, std::vector<float>{std::nanf("")}), hype::invalid_argument);
    EXPECT_THROW(hype::occupancy_metrics(0), hype::invalid_argument);
}

}  // namespace
