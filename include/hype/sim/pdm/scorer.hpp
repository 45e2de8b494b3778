#pragma once
/// \file
/// PDM-Closed's scorer (pdm_scorer.py, pdm_scorer_utils.py, pdm_comfort_metrics.py; hype/sim/pdm_closed.hpp,
/// step 6 of its file comment): each proposal's multipliers (no at-fault collision, drivable area,
/// driving direction) and weighted metrics (progress, time to collision, comfort), their aggregation
/// into one score per proposal, and the choice of the best.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/savgol.hpp"
#include "hype/eval/collision.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/sim/controller.hpp"
#include "hype/sim/pdm/config.hpp"
#include "hype/sim/pdm/generator.hpp"
#include "hype/sim/pdm/observation.hpp"

namespace hype::sim {

/// pdm_proposal_score::path of an extra candidate (pdm_closed_method::plan_with).
inline constexpr std::size_t extra_path = std::numeric_limits<std::size_t>::max();

/// The score of one proposal and its parts (PDMScorer's arrays for one proposal).
struct pdm_proposal_score {
    std::size_t path = 0;          ///< index into pdm_closed_config::lateral_offsets (extra_path: an extra candidate)
    std::size_t fraction = 0;      ///< index into pdm_closed_config::speed_limit_fractions
    double target_velocity = 0.0;  ///< m/s, the IDM's desired speed
    double no_collision = 1.0;     ///< multiplier: 1, 0 (agent) or static_object_collision_score
    double drivable_area = 1.0;    ///< multiplier: 0 if a corner leaves the drivable lanes
    double driving_direction = 1.0;  ///< multiplier: 1, 0.5 or 0
    /// multiplier of an extra candidate only (pdm_preference::max_end_offset): 0 when it ends off its
    /// lane's centerline by more than the limit; 1 for PDM's own proposals
    double in_lane = 1.0;
    double multiplier = 1.0;       ///< the product of the three (set by pdm_aggregate_scores)
    double progress_raw = 0.0;     ///< m along the centerline, clipped at 0, before the multipliers
    double progress = 0.0;         ///< normalized progress (set by pdm_aggregate_scores)
    double ttc = 1.0;              ///< 1 or 0
    double comfort = 1.0;          ///< 1 or 0
    double score = 0.0;            ///< the final score (set by pdm_aggregate_scores)
    /// s, time of the first at-fault collision (step x dt; infinity: none).
    double time_to_collision = std::numeric_limits<double>::infinity();
    /// s, time of the first TTC infraction (step x dt; infinity: none).
    double time_to_ttc_infraction = std::numeric_limits<double>::infinity();
    std::int64_t collision_track = -1;  ///< the track of the first at-fault collision (-1: none)
    std::int64_t ttc_track = -1;        ///< the track of the first TTC infraction (-1: none)
};

/// PDMScorer._aggregate_scores over all proposals: multiplier = no_collision x drivable_area x
/// driving_direction (x in_lane, 1 but for extra candidates); progress = progress_raw x multiplier / max
/// over proposals of that product when the max exceeds progress_distance_threshold, else 1 (0 where the
/// multiplier is 0); score = multiplier x
/// (weight_progress progress + weight_ttc ttc + weight_comfort comfort) / (sum of the weights). Sets
/// multiplier, progress and score of every entry.
inline void pdm_aggregate_scores(std::span<pdm_proposal_score> proposals, const pdm_closed_config& c) {
    double best = -std::numeric_limits<double>::infinity();
    for (pdm_proposal_score& p : proposals) {
        p.multiplier = p.no_collision * p.drivable_area * p.driving_direction * p.in_lane;
        best = std::max(best, p.progress_raw * p.multiplier);
    }
    const double wsum = c.weight_progress + c.weight_ttc + c.weight_comfort;
    for (pdm_proposal_score& p : proposals) {
        if (best > c.progress_distance_threshold)
            p.progress = p.progress_raw * p.multiplier / best;
        else
            p.progress = p.multiplier == 0.0 ? 0.0 : 1.0;
        p.score = p.multiplier * (c.weight_progress * p.progress + c.weight_ttc * p.ttc + c.weight_comfort * p.comfort) / wsum;
    }
}

/// The index of the best proposal: the first maximum of the scores (np.argmax). Throws
/// hype::invalid_argument when there is none.
[[nodiscard]] inline std::size_t pdm_best_proposal(std::span<const pdm_proposal_score> proposals) {
    if (proposals.empty()) throw invalid_argument("pdm_best_proposal: no proposals");
    std::size_t best = 0;
    for (std::size_t i = 1; i < proposals.size(); ++i)
        if (proposals[i].score > proposals[best].score) best = i;
    return best;
}

/// PDM's driving direction compliance of one proposal: `step_distance[t]` is the distance its box
/// center moved from state t - 1 to t (state 0: 0) and `oncoming[t]` is nonzero where the center is in
/// no on-route lane. The states split into contiguous stretches of equal `oncoming`; m is the largest
/// sum of step_distance over an oncoming stretch (0 if none). 1 if m < direction_compliance_threshold,
/// 0.5 if m < direction_violation_threshold, else 0. Throws hype::invalid_argument for spans of
/// different lengths.
[[nodiscard]] inline double pdm_driving_direction_score(std::span<const double> step_distance,
                                                        std::span<const unsigned char> oncoming, const pdm_closed_config& c) {
    if (step_distance.size() != oncoming.size())
        throw invalid_argument("pdm_driving_direction_score: step_distance and oncoming differ in length");
    double worst = 0.0, run = 0.0;
    for (std::size_t t = 0; t < oncoming.size(); ++t) {
        if (t > 0 && (oncoming[t] != 0) != (oncoming[t - 1] != 0)) run = 0.0;
        if (oncoming[t]) run += step_distance[t];
        worst = std::max(worst, run);
    }
    if (worst < c.direction_compliance_threshold) return 1.0;
    return worst < c.direction_violation_threshold ? 0.5 : 0.0;
}

/// PDM's at-fault collision factor of an object class: 0 for agents (vehicles, pedestrians, bicycles:
/// every class but `other`), static_object_collision_score for static objects (`other`).
[[nodiscard]] inline double pdm_collision_factor(agent_class cls, const pdm_closed_config& c) noexcept {
    return cls == agent_class::other ? c.static_object_collision_score : 0.0;
}

/// PDM's comfort check of simulated states (pdm_comfort_metrics.ego_is_comfortable) for a fixed number
/// of samples n = proposal_poses + 1, at dt. All bounds strict:
///  - lon acc = savgol(accel, window n, accel_poly) in (min_lon_accel, max_lon_accel);
///  - lat acc: 0 (the bicycle has no lateral acceleration), |0| < max_abs_lat_accel;
///  - jerk = savgol derivative (window n, jerk_poly, delta dt) of savgol(|accel|, accel_window,
///    accel_poly), |.| < max_abs_jerk;
///  - lon jerk = the same of savgol(accel, accel_window, accel_poly), |.| < max_abs_lon_jerk;
///  - yaw rate / yaw acc = first / second savgol derivative of the unwrapped heading (yaw_window,
///    yaw_rate_poly / yaw_accel_poly, delta dt), |.| < max_abs_yaw_rate / max_abs_yaw_accel.
/// Windows longer than n shrink to n. evaluate() allocates nothing.
class pdm_comfort {
public:
    /// The six checks of one evaluation.
    struct result {
        bool lon_accel = true;  ///< the longitudinal acceleration stays within its bounds
        bool lat_accel = true;  ///< the lateral acceleration (0) stays within its bound
        bool jerk = true;       ///< the jerk of the acceleration magnitude stays within its bound
        bool lon_jerk = true;   ///< the longitudinal jerk stays within its bound
        bool yaw_rate = true;   ///< the yaw rate stays within its bound
        bool yaw_accel = true;  ///< the yaw acceleration stays within its bound
        /// All six hold.
        [[nodiscard]] bool all() const noexcept { return lon_accel && lat_accel && jerk && lon_jerk && yaw_rate && yaw_accel; }
    };

    /// The kernels for `c` (validated: hype::invalid_argument).
    explicit pdm_comfort(const pdm_closed_config& c)
        : c_((c.validate(), c)),
          n_(static_cast<std::size_t>(c.proposal_poses) + 1),
          lon_(n_, static_cast<int>(n_), c.accel_poly, 0, c.dt),
          acc_(n_, c.accel_window, c.accel_poly, 0, c.dt),
          jerk_(n_, static_cast<int>(n_), c.jerk_poly, 1, c.dt),
          yaw_rate_(n_, c.yaw_window, c.yaw_rate_poly, 1, c.dt),
          yaw_accel_(n_, c.yaw_window, c.yaw_accel_poly, 2, c.dt),
          a_(n_), b_(n_), h_(n_) {}

    /// The number of samples it checks.
    [[nodiscard]] std::size_t samples() const noexcept { return n_; }

    /// The checks of the longitudinal accelerations `accel` (m/s^2) and headings `heading` (rad), both
    /// of samples() entries. Throws hype::invalid_argument for another length.
    [[nodiscard]] result evaluate(std::span<const double> accel, std::span<const double> heading) {
        if (accel.size() != n_ || heading.size() != n_)
            throw invalid_argument("pdm_comfort::evaluate: expected " + std::to_string(n_) + " samples");
        result r;
        const std::span<double> a(a_), b(b_), h(h_);
        lon_.apply(accel, a);
        r.lon_accel = std::all_of(a.begin(), a.end(), [&](double v) { return c_.comfort.min_lon_accel < v && v < c_.comfort.max_lon_accel; });
        r.lat_accel = 0.0 < c_.comfort.max_abs_lat_accel;
        // |(a_x, 0)| = |a_x|: the magnitude's jerk.
        for (std::size_t i = 0; i < n_; ++i) h[i] = std::abs(accel[i]);
        acc_.apply(h, a);
        jerk_.apply(a, b);
        r.jerk = pdm_detail::max_abs(b) < c_.comfort.max_abs_jerk;
        acc_.apply(accel, a);
        jerk_.apply(a, b);
        r.lon_jerk = pdm_detail::max_abs(b) < c_.comfort.max_abs_lon_jerk;
        h[0] = heading[0];
        for (std::size_t i = 1; i < n_; ++i) h[i] = h[i - 1] + wrap_angle(heading[i] - heading[i - 1]);
        yaw_rate_.apply(h, a);
        r.yaw_rate = pdm_detail::max_abs(a) < c_.comfort.max_abs_yaw_rate;
        yaw_accel_.apply(h, a);
        r.yaw_accel = pdm_detail::max_abs(a) < c_.comfort.max_abs_yaw_accel;
        return r;
    }

private:
    pdm_closed_config c_;
    std::size_t n_;
    savgol_kernel lon_, acc_, jerk_, yaw_rate_, yaw_accel_;
    std::vector<double> a_, b_, h_;
};

/// PDMScorer's per-proposal metrics, with its scratch buffers (allocation-free after the first plans of
/// an episode: the per-state lane lists grow once).
class pdm_scorer {
public:
    /// For the constants `c` (validated: hype::invalid_argument).
    explicit pdm_scorer(const pdm_closed_config& c)
        : c_((c.validate(), c)), ns_(static_cast<std::size_t>(c_.proposal_poses) + 1), comfort_(c_) {
        multi_.resize(ns_);
        offroad_.resize(ns_);
        oncoming_.resize(ns_);
        series_a_.resize(ns_);
        series_h_.resize(ns_);
        step_dist_.resize(ns_);
        onc_row_.resize(ns_);
        skip_.reserve(256);
        for (auto& v : corner_lanes_) v.reserve(16);
        distinct_.reserve(16);
    }

    /// PDMScorer's metrics of one proposal (pdm_aggregate_scores combines them): `sc` gets
    /// no_collision, drivable_area, driving_direction, progress_raw, ttc, comfort and the times and
    /// tracks of the first infractions, from the proposal's simulated states `st` (proposal_poses + 1)
    /// against `obs`'s objects, on `map`, progress along `centerline`. Throws hype::invalid_argument for
    /// another number of states.
    void score(pdm_proposal_score& sc, std::span<const sim_ego_state> st, const lane_map& map, const pdm_observation& obs,
               const pdm_path& centerline, const vehicle_geometry& geo) {
        if (st.size() != ns_)
            throw invalid_argument("pdm_scorer::score: expected " + std::to_string(ns_) + " simulated states");
        unsigned char* multi = multi_.data();
        unsigned char* off = offroad_.data();
        unsigned char* onc = oncoming_.data();
        for (std::size_t t = 0; t < ns_; ++t) ego_area(map, st[t].center(geo.rear_to_center), obs, geo, multi[t], off[t], onc[t]);
        const double L = geo.length, W = geo.width, ego_reach = 0.5 * std::hypot(L, W);
        const collision_config rule{c_.stopped_speed, c_.behind_angle, geo.rear_to_center / geo.length};

        // No at-fault collision.
        skip_.assign(obs.objects().size(), 0);
        for (std::size_t t = 0; t < ns_ && sc.no_collision > 0.0; ++t) {
            const pose2 e = st[t].center(geo.rear_to_center);
            for (std::size_t i = 0; i < obs.objects().size(); ++i) {
                if (skip_[i]) continue;
                const pdm_object& o = obs.objects()[i];
                const pose2 b = obs.at_index(o, t);
                if (pdm_detail::farther_than(b.x - e.x, b.y - e.y, ego_reach + o.reach)) continue;
                if (!boxes_intersect(e, L, W, b, o.length, o.width)) continue;
                const collision_type type = classify_collision(e, L, W, st[t].speed, b, o.length, o.width, o.agent ? o.speed : 0.0, rule);
                const bool at_fault = collision_at_fault(type, [&] { return multi[t] || off[t]; });
                if (at_fault) {
                    sc.no_collision = std::min(sc.no_collision, o.agent ? 0.0 : c_.static_object_collision_score);
                    if (sc.collision_track < 0) sc.collision_track = o.id;
                    sc.time_to_collision = std::min(sc.time_to_collision, static_cast<double>(t) * c_.dt);
                } else {
                    skip_[i] = 1;
                }
            }
        }

        // Drivable area, driving direction.
        sc.drivable_area = std::any_of(off, off + ns_, [](unsigned char v) { return v != 0; }) ? 0.0 : 1.0;
        for (std::size_t t = 0; t < ns_; ++t) {
            const pose2 a = st[t].center(geo.rear_to_center);
            const pose2 b = st[t > 0 ? t - 1 : 0].center(geo.rear_to_center);
            step_dist_[t] = t > 0 ? std::hypot(a.x - b.x, a.y - b.y) : 0.0;
            onc_row_[t] = onc[t];
        }
        sc.driving_direction = pdm_driving_direction_score(step_dist_, onc_row_, c_);

        // Progress along the centerline.
        const pose2 first = st[0].center(geo.rear_to_center), last = st[ns_ - 1].center(geo.rear_to_center);
        sc.progress_raw = std::max(0.0, progress_along(centerline.pts, centerline.s, {first.x, first.y}, {last.x, last.y}));

        // TTC.
        skip_.assign(obs.objects().size(), 0);
        bool hit = false;
        for (std::size_t t = 0; t < ns_ && !hit; ++t) {
            const double v = st[t].speed;
            if (v < c_.ttc_stopped_speed) continue;
            const pose2 e = st[t].center(geo.rear_to_center);
            const double ch = std::cos(e.heading), sh = std::sin(e.heading);
            for (int j = 0; j < c_.ttc_future_count && !hit; ++j) {
                const auto f = static_cast<std::size_t>(j * c_.ttc_future_stride);
                const double dt = static_cast<double>(f) * c_.dt;
                const pose2 pe{e.x + v * dt * ch, e.y + v * dt * sh, e.heading};
                for (std::size_t i = 0; i < obs.objects().size() && !hit; ++i) {
                    if (skip_[i]) continue;
                    const pdm_object& o = obs.objects()[i];
                    const pose2 b = obs.at_index(o, t + f);
                    if (pdm_detail::farther_than(b.x - pe.x, b.y - pe.y, ego_reach + o.reach)) continue;
                    if (!boxes_intersect(pe, L, W, b, o.length, o.width)) continue;
                    const double rel = std::abs(wrap_angle(std::atan2(b.y - st[t].y, b.x - st[t].x) - st[t].heading));
                    if (ttc_relevant(rel, c_.ahead_angle, c_.behind_angle, [&] { return multi[t] || off[t]; })) {
                        hit = true;
                        sc.ttc = 0.0;
                        sc.time_to_ttc_infraction = static_cast<double>(t) * c_.dt;
                        sc.ttc_track = o.id;
                    } else {
                        skip_[i] = 1;
                    }
                }
            }
        }

        // Comfort.
        for (std::size_t t = 0; t < ns_; ++t) {
            series_a_[t] = st[t].accel;
            series_h_[t] = st[t].heading;
        }
        sc.comfort = comfort_.evaluate(series_a_, series_h_).all() ? 1.0 : 0.0;
    }

private:
    // The ego areas of one box (PDMScorer._calculate_ego_area).
    void ego_area(const lane_map& map, const pose2& center, const pdm_observation& obs, const vehicle_geometry& geo, unsigned char& multi,
                  unsigned char& offroad, unsigned char& oncoming) {
        const auto corners = box_corners(center, geo.length, geo.width);
        offroad = 0;
        distinct_.clear();
        for (std::size_t q = 0; q < 4; ++q) {
            std::vector<std::size_t>& in = corner_lanes_[q];
            in.clear();
            map.for_each_lane_containing(corners[q], [&](std::size_t i) {
                if (obs.drivable(i)) in.push_back(i);
            });
            if (in.empty()) offroad = 1;
            for (std::size_t i : in)
                if (std::find(distinct_.begin(), distinct_.end(), i) == distinct_.end()) distinct_.push_back(i);
        }
        bool all_four = false;
        for (std::size_t i : distinct_) {
            bool every = true;
            for (const auto& in : corner_lanes_) every = every && std::find(in.begin(), in.end(), i) != in.end();
            all_four = all_four || every;
        }
        multi = distinct_.size() > 1 && !all_four ? 1 : 0;
        bool route = false;
        map.for_each_lane_containing({center.x, center.y}, [&](std::size_t i) { route = route || (obs.drivable(i) && obs.on_route(i)); });
        oncoming = route ? 0 : 1;
    }

    pdm_closed_config c_;
    std::size_t ns_;  // simulated states
    pdm_comfort comfort_;
    std::vector<unsigned char> multi_, offroad_, oncoming_;  // per simulated state
    std::vector<double> series_a_, series_h_, step_dist_;
    std::vector<unsigned char> onc_row_, skip_;
    std::array<std::vector<std::size_t>, 4> corner_lanes_;
    std::vector<std::size_t> distinct_;
};

}  // namespace hype::sim
