#pragma once
/// \file
/// nuPlan-style closed-loop metrics and episode score, as pure functions over a simulated history.
///
/// The definitions follow the project's closed-loop specification (issue 12; sections 1, 2 and 5 of
/// its notes, read from motional/nuplan-devkit @ e924167: nuplan/planning/metrics/evaluation_metrics/common/*.py, the
/// thresholds from nuplan/planning/script/config/common/simulation_metric/{low_level,high_level}/*.yaml,
/// the score from .../metric_aggregator/closed_loop_{nonreactive,reactive}_agents_weighted_average.yaml).
/// Every constant is a field of closed_loop_config with nuPlan's value as its default. This is a
/// nuPlan-style re-implementation on hype's map model (lanes only: no lane connectors, roadblocks,
/// intersection layer or separate drivable-area layer); the deviations are listed at each function.
///
/// Data model: one sample per simulation step (dt apart): the ego's box center pose, speed and
/// longitudinal acceleration, the other road users at that step (box centers), and the logged ("expert")
/// ego's center poses over the same steps.
///
/// Episode score (spec section 1):
///   score = no_ego_at_fault_collisions x drivable_area_compliance x ego_is_making_progress x
///           driving_direction_compliance x (5 progress + 5 TTC + 4 speed limit + 2 comfort) / 16.
///
/// The data (closed_loop_history, closed_loop_config) are in hype/eval/closed_loop_history.hpp, the
/// metrics in hype/eval/closed_loop_metrics.hpp; this header scores an episode and sums a set.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/eval/closed_loop_history.hpp"
#include "hype/eval/closed_loop_metrics.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"

namespace hype {

// ---------------------------------------------------------------------------------------------------
// 9. Episode score and set summary

/// Every metric of one episode and its score.
struct closed_loop_report {
    collision_result collisions;            ///< multiplier
    drivable_area_result drivable_area;     ///< multiplier
    double making_progress = 1.0;           ///< multiplier: ego_is_making_progress
    driving_direction_result driving_direction;  ///< multiplier
    progress_result progress;               ///< weighted (ratio)
    ttc_result ttc;                         ///< weighted
    speed_limit_result speed_limit;         ///< weighted
    comfort_result comfort;                 ///< weighted
    double score = 0.0;                     ///< closed_loop_episode_score
};

/// The nuPlan-style episode score (spec section 1): the product of the multipliers (collisions,
/// drivable area, making progress, driving direction) times the weighted mean of progress ratio, TTC,
/// speed limit and comfort scores.
[[nodiscard]] inline double closed_loop_episode_score(const closed_loop_report& r, const closed_loop_config& config = {}) {
    const closed_loop_config cfg = detail::checked(config);
    const double mult = r.collisions.score * r.drivable_area.score * r.making_progress * r.driving_direction.score;
    const double wsum = cfg.weight_progress + cfg.weight_ttc + cfg.weight_speed_limit + cfg.weight_comfort;
    const double weighted = (cfg.weight_progress * r.progress.ratio + cfg.weight_ttc * r.ttc.score +
                             cfg.weight_speed_limit * r.speed_limit.score + cfg.weight_comfort * r.comfort.score) /
                            wsum;
    return mult * weighted;
}

/// Every metric of the history and the episode score. Throws hype::invalid_argument on a malformed
/// history (see validate) or config.
[[nodiscard]] inline closed_loop_report closed_loop_score(const closed_loop_history& h, const lane_map& map,
                                                          const closed_loop_config& config = {}) {
    const closed_loop_config cfg = detail::checked(config);
    closed_loop_report r;
    r.collisions = no_ego_at_fault_collisions(h, map, cfg);
    r.ttc = time_to_collision_within_bound(h, map, r.collisions, cfg);
    r.progress = ego_progress_along_expert_route(h, map, cfg);
    r.making_progress = ego_is_making_progress(r.progress, cfg);
    r.drivable_area = drivable_area_compliance(h, map, cfg);
    r.driving_direction = driving_direction_compliance(h, map, cfg);
    r.speed_limit = speed_limit_compliance(h, map, cfg);
    r.comfort = ego_is_comfortable(h, cfg);
    r.score = closed_loop_episode_score(r, cfg);
    return r;
}

/// Means over a set of episodes, and the share of episodes each multiplier zeroes or halves (spec
/// section 5: publish per-metric means and the fraction of scenes zeroed by each multiplier).
struct closed_loop_summary {
    std::size_t episodes = 0;
    double score = 0.0;  ///< mean episode score (nuPlan's final score is this plain mean, spec section 1)
    double collisions = 0.0, drivable_area = 0.0, making_progress = 0.0, driving_direction = 0.0;  ///< means
    double progress = 0.0, ttc = 0.0, speed_limit = 0.0, comfort = 0.0;                            ///< means
    double zeroed_by_collisions = 0.0;   ///< share with collision score 0
    double reduced_by_collisions = 0.0;  ///< share with collision score in (0, 1) (one object: 0.5)
    double zeroed_by_drivable_area = 0.0;
    double zeroed_by_making_progress = 0.0;
    double zeroed_by_driving_direction = 0.0;
    double halved_by_driving_direction = 0.0;  ///< share with direction score 0.5
};

/// The summary of a set of reports. Throws hype::invalid_argument if `reports` is empty.
[[nodiscard]] inline closed_loop_summary summarize_closed_loop(std::span<const closed_loop_report> reports) {
    if (reports.empty()) throw invalid_argument("summarize_closed_loop: no reports");
    closed_loop_summary s;
    s.episodes = reports.size();
    for (const closed_loop_report& r : reports) {
        s.score += r.score;
        s.collisions += r.collisions.score;
        s.drivable_area += r.drivable_area.score;
        s.making_progress += r.making_progress;
        s.driving_direction += r.driving_direction.score;
        s.progress += r.progress.ratio;
        s.ttc += r.ttc.score;
        s.speed_limit += r.speed_limit.score;
        s.comfort += r.comfort.score;
        s.zeroed_by_collisions += r.collisions.score == 0.0 ? 1.0 : 0.0;
        s.reduced_by_collisions += (r.collisions.score > 0.0 && r.collisions.score < 1.0) ? 1.0 : 0.0;
        s.zeroed_by_drivable_area += r.drivable_area.score == 0.0 ? 1.0 : 0.0;
        s.zeroed_by_making_progress += r.making_progress == 0.0 ? 1.0 : 0.0;
        s.zeroed_by_driving_direction += r.driving_direction.score == 0.0 ? 1.0 : 0.0;
        s.halved_by_driving_direction += r.driving_direction.score == 0.5 ? 1.0 : 0.0;
    }
    const double k = static_cast<double>(s.episodes);
    for (double* v : {&s.score, &s.collisions, &s.drivable_area, &s.making_progress, &s.driving_direction, &s.progress,
                      &s.ttc, &s.speed_limit, &s.comfort, &s.zeroed_by_collisions, &s.reduced_by_collisions,
                      &s.zeroed_by_drivable_area, &s.zeroed_by_making_progress, &s.zeroed_by_driving_direction,
                      &s.halved_by_driving_direction})
        *v /= k;
    return s;
}

}  // namespace hype
