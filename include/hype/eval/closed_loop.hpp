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
/// Data model: one sample per simulation step (dt apart): the ego's box centre pose, speed and
/// longitudinal acceleration, the other road users at that step (box centres), and the logged ("expert")
/// ego's centre poses over the same steps.
///
/// Episode score (spec section 1):
///   score = no_ego_at_fault_collisions x drivable_area_compliance x ego_is_making_progress x
///           driving_direction_compliance x (5 progress + 5 TTC + 4 speed limit + 2 comfort) / 16.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/eval/metrics.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/route.hpp"

namespace hype {

/// Another road user at one step of a closed-loop history.
struct closed_loop_agent {
    std::int64_t id = -1;                 ///< the track's id (stable over the steps)
    agent_class cls = agent_class::car;   ///< its class (see collision_category_of)
    pose2 pose;                           ///< box centre and heading
    double length = 4.5;                  ///< m
    double width = 1.8;                   ///< m
    double speed = 0.0;                   ///< m/s, along the heading
};

/// A simulated episode: one sample per step, every per-step vector of the same length.
struct closed_loop_history {
    double dt = 0.1;                  ///< s between samples (nuPlan-style: 0.1 s, spec section 3)
    double ego_length = 5.176;        ///< m (default: nuPlan's Pacifica, spec section 3)
    double ego_width = 2.297;         ///< m (default: nuPlan's Pacifica, spec section 3)
    std::vector<pose2> ego;           ///< ego box centre poses, one per step
    std::vector<double> ego_speed;    ///< m/s, one per step
    std::vector<double> ego_accel;    ///< longitudinal acceleration, m/s^2, one per step
    std::vector<std::vector<closed_loop_agent>> traffic;  ///< the other road users, per step
    std::vector<pose2> expert;        ///< the logged ego's centre poses over the same steps (may be empty)
};

/// The constants of the nuPlan-style closed-loop metrics; the defaults are nuPlan's (spec section 1-2).
struct closed_loop_config {
    // --- shared geometry
    /// Rear axle behind the box centre, as a share of the ego length. Default: the Pacifica's
    /// rear-axle-to-centre 1.461 m over its length 5.176 m (nuplan_vehicle_parameters.yaml, spec section 3).
    double rear_axle_offset = 1.461 / 5.176;
    /// rad: a track whose centre is farther than this off the ego's rear-axle heading is behind
    /// (is_agent_behind, 150 deg; collision_utils.py and time_to_collision_within_bound.py).
    double behind_angle = 150.0 * std::numbers::pi / 180.0;

    // --- no_ego_at_fault_collisions (no_ego_at_fault_collisions.py, utils/collision_utils.py)
    double stopped_speed = 5e-2;      ///< m/s: ego / track "stopped" at or below (_get_collision_type)
    int max_vehicle_collisions = 0;   ///< thr_vehicle (no_ego_at_fault_collisions_statistics.yaml)
    int max_vru_collisions = 0;       ///< thr_vru: pedestrian, bicycle
    int max_object_collisions = 1;    ///< thr_object: cones, barriers, signs, generic objects

    // --- time_to_collision_within_bound (time_to_collision_within_bound_statistics.yaml)
    double ttc_time_step = 0.1;       ///< s, time_step_size
    double ttc_horizon = 3.0;         ///< s, time_horizon: t in arange(time_step, horizon, time_step)
    double least_min_ttc = 0.95;      ///< s: score 1 iff TTC > this at every step
    double ttc_stopped_speed = 5e-3;  ///< m/s: steps with ego speed at or below are skipped
    /// rad: a track whose centre is within this of the ego's rear-axle heading is ahead (is_agent_ahead, 30 deg)
    double ahead_angle = 30.0 * std::numbers::pi / 180.0;

    // --- ego_progress_along_expert_route / ego_is_making_progress
    double score_progress_threshold = 2.0;  ///< m (ego_progress_along_expert_route_statistics.yaml)
    double min_progress_ratio = 0.2;        ///< min_progress_threshold (ego_is_making_progress_statistics.yaml)

    // --- drivable_area_compliance
    double max_violation_threshold = 0.3;   ///< m (drivable_area_compliance_statistics.yaml)

    // --- driving_direction_compliance (driving_direction_compliance_statistics.yaml)
    double direction_compliance_threshold = 2.0;  ///< m: worst backwards progress below -> 1
    double direction_violation_threshold = 6.0;   ///< m: below -> 0.5, else 0
    double direction_time_horizon = 1.0;          ///< s: window n = int(horizon / dt) samples back

    // --- speed_limit_compliance
    double max_overspeed_value_threshold = 2.23;  ///< m/s (speed_limit_compliance_statistics.yaml)

    // --- ego_is_comfortable (ego_is_comfortable.py and six low-level yamls; state_extractors.py)
    double min_lon_accel = -4.05;      ///< m/s^2, strict lower bound (ego_lon_acceleration_statistics.yaml)
    double max_lon_accel = 2.40;       ///< m/s^2, strict upper bound
    double max_abs_lat_accel = 4.89;   ///< m/s^2 (ego_lat_acceleration_statistics.yaml)
    double max_abs_jerk = 8.37;        ///< m/s^3 (ego_jerk_statistics.yaml)
    double max_abs_lon_jerk = 4.13;    ///< m/s^3 (ego_lon_jerk_statistics.yaml)
    double max_abs_yaw_rate = 0.95;    ///< rad/s (ego_yaw_rate_statistics.yaml)
    double max_abs_yaw_accel = 1.93;   ///< rad/s^2 (ego_yaw_acceleration_statistics.yaml)
    int accel_window = 8;              ///< extract_ego_acceleration window_length
    int accel_poly = 2;                ///< extract_ego_acceleration poly_order
    int jerk_window = 15;              ///< extract_ego_jerk window_length
    int jerk_poly = 2;                 ///< extract_ego_jerk poly_order
    int yaw_window = 5;                ///< approximate_derivatives' default (extract_ego_yaw_rate does not pass its 15)
    int yaw_rate_poly = 2;             ///< ego_yaw_rate poly_order
    int yaw_accel_poly = 3;            ///< ego_yaw_acceleration poly_order
    /// false (nuPlan's quirk, spec section 2): the simulated lateral acceleration is identically 0;
    /// true: the physical lateral acceleration v x yaw rate.
    bool lateral_from_yaw_rate = false;

    // --- score weights (closed_loop_*_weighted_average.yaml)
    double weight_progress = 5.0;      ///< ego_progress_along_expert_route
    double weight_ttc = 5.0;           ///< time_to_collision_within_bound
    double weight_speed_limit = 4.0;   ///< speed_limit_compliance
    double weight_comfort = 2.0;       ///< ego_is_comfortable
};

// ---------------------------------------------------------------------------------------------------
// Savitzky-Golay filter

/// Coefficients (in dot order: y = sum_k c[k] x[k]) of the least-squares polynomial of degree `poly`
/// over `window` equally spaced samples at positions 0..window-1, evaluated (its `deriv`-th derivative,
/// sample spacing `delta`) at position `pos` (may be fractional). Throws hype::invalid_argument if
/// window < 1, poly < 0, poly >= window, deriv < 0 or delta <= 0.
[[nodiscard]] inline std::vector<double> savgol_coefficients(int window, int poly, int deriv, double delta, double pos) {
    if (window < 1) throw invalid_argument("savgol: window must be >= 1, got " + std::to_string(window));
    if (poly < 0 || poly >= window)
        throw invalid_argument("savgol: poly must be in [0, window), got " + std::to_string(poly) + " for window " +
                               std::to_string(window));
    if (deriv < 0) throw invalid_argument("savgol: deriv must be >= 0, got " + std::to_string(deriv));
    detail::require_positive(delta, "savgol: delta");
    std::vector<double> c(static_cast<std::size_t>(window), 0.0);
    if (deriv > poly) return c;
    // Normal equations M z = e_deriv with M = A^T A, A[k][j] = (k - pos)^j; c = A z * deriv! / delta^deriv.
    const std::size_t m = static_cast<std::size_t>(poly) + 1;
    std::vector<double> M(m * m, 0.0), z(m, 0.0);
    for (int k = 0; k < window; ++k) {
        const double t = k - pos;
        double pi = 1.0;
        for (std::size_t i = 0; i < m; ++i, pi *= t) {
            double pj = 1.0;
            for (std::size_t j = 0; j < m; ++j, pj *= t) M[i * m + j] += pi * pj;
        }
    }
    z[static_cast<std::size_t>(deriv)] = 1.0;
    // Gaussian elimination with partial pivoting (M is small and symmetric positive definite).
    for (std::size_t col = 0; col < m; ++col) {
        std::size_t piv = col;
        for (std::size_t r = col + 1; r < m; ++r)
            if (std::abs(M[r * m + col]) > std::abs(M[piv * m + col])) piv = r;
        if (piv != col) {
            for (std::size_t j = 0; j < m; ++j) std::swap(M[col * m + j], M[piv * m + j]);
            std::swap(z[col], z[piv]);
        }
        for (std::size_t r = col + 1; r < m; ++r) {
            const double f = M[r * m + col] / M[col * m + col];
            for (std::size_t j = col; j < m; ++j) M[r * m + j] -= f * M[col * m + j];
            z[r] -= f * z[col];
        }
    }
    for (std::size_t i = m; i-- > 0;) {
        double v = z[i];
        for (std::size_t j = i + 1; j < m; ++j) v -= M[i * m + j] * z[j];
        z[i] = v / M[i * m + i];
    }
    double scale = 1.0;
    for (int d = 2; d <= deriv; ++d) scale *= d;
    scale /= std::pow(delta, deriv);
    for (int k = 0; k < window; ++k) {
        const double t = k - pos;
        double p = 1.0, v = 0.0;
        for (std::size_t j = 0; j < m; ++j, p *= t) v += z[j] * p;
        c[static_cast<std::size_t>(k)] = v * scale;
    }
    return c;
}

/// scipy.signal.savgol_filter(x, window, poly, deriv, delta, mode='interp'), as scipy 1.10.1 computes it
/// (checked against it). Old scipy (0.14 to 1.x before even windows were allowed) raised for an even
/// window; nuPlan passes window 8 to it, so nuPlan's scipy accepts even windows, with these semantics:
///  - Inside: output i is the degree-`poly` least-squares fit over samples [i - a, i - a + window - 1],
///    a = (window - 1) / 2 (integer division), evaluated at position i for an odd window and at i + 0.5
///    for an even one (scipy's savgol_coeffs puts pos at window/2 - 0.5 and ndimage.convolve1d shifts an
///    even kernel by one): an even window shifts the inside outputs half a sample forward.
///  - Edges (mode='interp'): the first and last window/2 outputs are the fit over the first / last
///    `window` samples, evaluated at the outputs' own (integer) positions.
/// Throws hype::invalid_argument if window > x.size(), a sample is NaN or the savgol_coefficients
/// conditions fail.
[[nodiscard]] inline std::vector<double> savgol_filter(std::span<const double> x, int window, int poly, int deriv = 0,
                                                       double delta = 1.0) {
    const std::size_t n = x.size();
    if (window < 1 || static_cast<std::size_t>(window) > n)
        throw invalid_argument("savgol: window " + std::to_string(window) + " must be in [1, " + std::to_string(n) +
                               "] (the number of samples)");
    for (double v : x)
        if (!std::isfinite(v)) throw invalid_argument("savgol: a sample is NaN or infinite");
    const std::size_t w = static_cast<std::size_t>(window), half = w / 2, a = (w - 1) / 2;
    const double pos = static_cast<double>(a) + (w % 2 == 0 ? 0.5 : 0.0);
    const std::vector<double> c = savgol_coefficients(window, poly, deriv, delta, pos);
    std::vector<double> y(n, 0.0);
    for (std::size_t i = half; i + half < n; ++i) {  // the window [i - a, i - a + w - 1] fits
        double v = 0.0;
        for (std::size_t k = 0; k < w; ++k) v += c[k] * x[i - a + k];
        y[i] = v;
    }
    // Edges: the fits of the first and the last full window.
    for (std::size_t j = 0; j < half; ++j) {
        const std::vector<double> e = savgol_coefficients(window, poly, deriv, delta, static_cast<double>(j));
        double lo = 0.0, hi = 0.0;
        for (std::size_t k = 0; k < w; ++k) lo += e[k] * x[k];
        const std::vector<double> f = savgol_coefficients(window, poly, deriv, delta, static_cast<double>(w - half + j));
        for (std::size_t k = 0; k < w; ++k) hi += f[k] * x[n - w + k];
        y[j] = lo;
        y[n - half + j] = hi;
    }
    return y;
}

// ---------------------------------------------------------------------------------------------------
// Validation and helpers

/// Throws hype::invalid_argument unless the history is well formed: dt > 0 and finite, ego box sizes
/// > 0, at least one step, ego_speed / ego_accel / traffic of ego.size() entries, expert empty or of
/// ego.size() entries, and every sample (poses, speeds, accelerations, agent boxes) finite.
inline void validate(const closed_loop_history& h) {
    detail::require_positive(h.dt, "closed_loop_history.dt");
    detail::require_positive(h.ego_length, "closed_loop_history.ego_length");
    detail::require_positive(h.ego_width, "closed_loop_history.ego_width");
    const std::size_t n = h.ego.size();
    if (n == 0) throw invalid_argument("closed_loop_history: empty history (no ego pose)");
    const auto same = [n](std::size_t m, const char* name) {
        if (m != n)
            throw invalid_argument(std::string("closed_loop_history.") + name + " has " + std::to_string(m) +
                                   " entries, ego has " + std::to_string(n));
    };
    same(h.ego_speed.size(), "ego_speed");
    same(h.ego_accel.size(), "ego_accel");
    same(h.traffic.size(), "traffic");
    if (!h.expert.empty()) same(h.expert.size(), "expert");
    for (std::size_t i = 0; i < n; ++i) {
        const auto bad = [i](const char* what) {
            throw invalid_argument(std::string("closed_loop_history: ") + what + " at step " + std::to_string(i) +
                                   " is NaN or infinite");
        };
        if (!h.ego[i].is_finite()) bad("ego pose");
        if (!std::isfinite(h.ego_speed[i])) bad("ego_speed");
        if (!std::isfinite(h.ego_accel[i])) bad("ego_accel");
        if (!h.expert.empty() && !h.expert[i].is_finite()) bad("expert pose");
        for (const closed_loop_agent& a : h.traffic[i])
            if (!a.pose.is_finite() || !std::isfinite(a.speed) || !(std::isfinite(a.length) && a.length > 0.0) ||
                !(std::isfinite(a.width) && a.width > 0.0))
                throw invalid_argument("closed_loop_history: agent " + std::to_string(a.id) + " at step " +
                                       std::to_string(i) + " has a NaN pose or speed or a non-positive box");
    }
}

namespace detail {

/// The lane a pose's centre is in: among the lanes containing it, the one whose centerline heading is
/// closest to the pose's (any heading: a wrong-way pose still has its lane). Empty in no lane.
[[nodiscard]] inline std::optional<lane_match> containing_lane(const lane_map& map, const pose2& p) {
    return map.lane_of(p, std::numbers::pi, 0.0);
}

/// Distance from p to the closed polygon's boundary (0 inside).
[[nodiscard]] inline double polygon_distance(std::span<const vec2> poly, const vec2& p) noexcept {
    if (contains(poly, p)) return 0.0;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < poly.size(); ++i) {
        const vec2& a = poly[i];
        const vec2& b = poly[(i + 1) % poly.size()];
        const vec2 d = b - a;
        const double len2 = d.squaredNorm();
        const double t = len2 > 0.0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
        best = std::min(best, (a + t * d - p).norm());
    }
    return best;
}

/// Distance from p to an axis-aligned box (0 inside).
[[nodiscard]] inline double box_distance(const aabb& b, const vec2& p) noexcept {
    const double dx = std::max({b.min.x() - p.x(), 0.0, p.x() - b.max.x()});
    const double dy = std::max({b.min.y() - p.y(), 0.0, p.y() - b.max.y()});
    return std::hypot(dx, dy);
}

inline closed_loop_config checked(const closed_loop_config& c) {
    detail::require_positive(c.ttc_time_step, "closed_loop_config.ttc_time_step");
    detail::require_positive(c.ttc_horizon, "closed_loop_config.ttc_horizon");
    detail::require_non_negative(c.max_overspeed_value_threshold, "closed_loop_config.max_overspeed_value_threshold");
    const double wsum = c.weight_progress + c.weight_ttc + c.weight_speed_limit + c.weight_comfort;
    detail::require_positive(wsum, "closed_loop_config: the sum of the weights");
    return c;
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------------
// 1. no_ego_at_fault_collisions

/// nuPlan's three collision thresholds' groups.
enum class collision_category { vehicle, vru, object };

/// The group of a hype agent class: pedestrian and bicycle are VRUs; `other` (CommonRoad's static
/// obstacles: construction zones, road boundaries, buildings, pillars, median strips, and also
/// priorityVehicle and train, which hype's reader maps there) counts as an object (nuPlan's
/// GENERIC_OBJECT, threshold 1); every other class, `unknown` and motorcycle included, is a vehicle
/// (the conservative choice of spec section 5: threshold 0).
[[nodiscard]] inline collision_category collision_category_of(agent_class c) noexcept {
    switch (c) {
        case agent_class::pedestrian:
        case agent_class::bicycle: return collision_category::vru;
        case agent_class::other: return collision_category::object;
        default: return collision_category::vehicle;
    }
}

/// One track touched by the ego, at its first step of contact.
struct closed_loop_collision {
    std::size_t step = 0;                            ///< 0-based step of first contact
    std::int64_t agent = -1;                         ///< the track's id
    collision_category category = collision_category::vehicle;
    collision_type type = collision_type::active_front;
    bool at_fault = false;
};

/// no_ego_at_fault_collisions: the score and every collision.
struct collision_result {
    double score = 1.0;                          ///< prod over categories max(0, 1 - n / (thr + 1))
    std::vector<closed_loop_collision> collisions;  ///< every track touched, in step order
    std::array<int, 3> at_fault{};               ///< at-fault collisions per collision_category
};

/// no_ego_at_fault_collisions (spec section 2): a track counts once, at its first step of contact
/// (boxes_intersect of the ego box and the track box), classified by classify_collision (nuPlan's
/// _get_collision_type with the ego's rear axle `rear_axle_offset` x length behind the centre); at fault
/// are active front, stopped track, and active lateral when the ego is not within connected lanes
/// (ego_within_connected_lanes: lane change or off the map). Score = prod over categories
/// max(0, 1 - n_at_fault / (thr + 1)).
[[nodiscard]] inline collision_result no_ego_at_fault_collisions(const closed_loop_history& h, const lane_map& map,
                                                                 const closed_loop_config& cfg = {}) {
    validate(h);
    open_loop_config ol;
    ol.stopped_speed = cfg.stopped_speed;
    ol.rear_angle = cfg.behind_angle;
    ol.rear_axle_offset = cfg.rear_axle_offset;
    collision_result r;
    std::vector<std::int64_t> hit;  // ids touched so far, sorted
    const double ego_reach = 0.5 * std::hypot(h.ego_length, h.ego_width);
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        const pose2& e = h.ego[i];
        int lanes_ok = -1;
        for (const closed_loop_agent& a : h.traffic[i]) {
            const auto it = std::lower_bound(hit.begin(), hit.end(), a.id);
            if (it != hit.end() && *it == a.id) continue;
            const double reach = ego_reach + 0.5 * std::hypot(a.length, a.width);
            if (std::abs(a.pose.x - e.x) > reach || std::abs(a.pose.y - e.y) > reach) continue;
            if (!boxes_intersect(e, h.ego_length, h.ego_width, a.pose, a.length, a.width)) continue;
            hit.insert(it, a.id);
            closed_loop_collision c;
            c.step = i;
            c.agent = a.id;
            c.category = collision_category_of(a.cls);
            c.type = classify_collision(e, h.ego_length, h.ego_width, h.ego_speed[i], a.pose, a.length, a.width,
                                        a.speed, ol);
            if (c.type == collision_type::active_lateral) {
                if (lanes_ok < 0) lanes_ok = ego_within_connected_lanes(map, e, h.ego_length, h.ego_width) ? 1 : 0;
                c.at_fault = lanes_ok == 0;
            } else {
                c.at_fault = c.type == collision_type::active_front || c.type == collision_type::stopped_track;
            }
            if (c.at_fault) ++r.at_fault[static_cast<std::size_t>(c.category)];
            r.collisions.push_back(c);
        }
    }
    const std::array<int, 3> thr{cfg.max_vehicle_collisions, cfg.max_vru_collisions, cfg.max_object_collisions};
    for (std::size_t k = 0; k < 3; ++k)
        r.score *= std::max(0.0, 1.0 - static_cast<double>(r.at_fault[k]) / static_cast<double>(thr[k] + 1));
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 2. time_to_collision_within_bound

/// time_to_collision_within_bound: the score and the worst step.
struct ttc_result {
    double score = 1.0;                                       ///< 1 iff TTC > least_min_ttc at every step
    double min_ttc = std::numeric_limits<double>::infinity(); ///< s, over the steps (inf: never)
    std::size_t min_step = 0;                                 ///< step of min_ttc (0 if none)
    std::int64_t min_agent = -1;                              ///< the track of min_ttc (-1: none, or a collision)
};

/// time_to_collision_within_bound (spec section 2), given the collisions of the same history. At each
/// step: TTC = 0 if an at-fault collision has its first contact there; the step is skipped (TTC = inf)
/// if the ego speed is <= ttc_stopped_speed; else the candidates are the tracks that have not collided
/// at this or an earlier step and are ahead (centre within ahead_angle of the heading, seen from the
/// rear axle) or, when the ego is not within connected lanes (several lanes or off the map), not behind
/// (within behind_angle). The ego and the candidates move at constant speed along their headings, and
/// TTC is the first t in arange(ttc_time_step, ttc_horizon, ttc_time_step) where the boxes intersect.
/// Deviations: no INTERSECTION layer (hype's maps have none); nuPlan's elongated-box prefilter is
/// replaced by an exact reach bound (same result); tracks move along their heading (as the spec says).
[[nodiscard]] inline ttc_result time_to_collision_within_bound(const closed_loop_history& h, const lane_map& map,
                                                               const collision_result& collisions,
                                                               const closed_loop_config& config = {}) {
    validate(h);
    const closed_loop_config cfg = detail::checked(config);
    ttc_result r;
    // numpy.arange(step, horizon, step): ceil((stop - start) / step) values start + k step.
    const double span = (cfg.ttc_horizon - cfg.ttc_time_step) / cfg.ttc_time_step;
    const std::size_t K = span > 0.0 ? static_cast<std::size_t>(std::ceil(span)) : 0;
    const double t_max = cfg.ttc_time_step + (K == 0 ? 0.0 : static_cast<double>(K - 1) * cfg.ttc_time_step);
    std::vector<std::int64_t> collided;  // ids collided at or before the current step, sorted
    std::size_t next = 0;                // next entry of collisions.collisions to absorb
    const double ego_reach = 0.5 * std::hypot(h.ego_length, h.ego_width);
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        bool at_fault_here = false;
        for (; next < collisions.collisions.size() && collisions.collisions[next].step <= i; ++next) {
            const closed_loop_collision& c = collisions.collisions[next];
            collided.insert(std::lower_bound(collided.begin(), collided.end(), c.agent), c.agent);
            at_fault_here = at_fault_here || (c.at_fault && c.step == i);
        }
        double ttc = std::numeric_limits<double>::infinity();
        std::int64_t who = -1;
        const double v = h.ego_speed[i];
        if (at_fault_here) {
            ttc = 0.0;
        } else if (v > cfg.ttc_stopped_speed) {
            const pose2& e = h.ego[i];
            const double ch = std::cos(e.heading), sh = std::sin(e.heading);
            const double back = cfg.rear_axle_offset * h.ego_length;
            const double ax = e.x - back * ch, ay = e.y - back * sh;
            int multi = -1;  // ego not within connected lanes, on demand
            for (const closed_loop_agent& a : h.traffic[i]) {
                if (std::binary_search(collided.begin(), collided.end(), a.id)) continue;
                const double rel = std::abs(wrap_angle(std::atan2(a.pose.y - ay, a.pose.x - ax) - e.heading));
                bool relevant = rel < cfg.ahead_angle;
                if (!relevant && rel <= cfg.behind_angle) {
                    if (multi < 0) multi = ego_within_connected_lanes(map, e, h.ego_length, h.ego_width) ? 0 : 1;
                    relevant = multi == 1;
                }
                if (!relevant) continue;
                const double reach = ego_reach + 0.5 * std::hypot(a.length, a.width) +
                                     (std::abs(v) + std::abs(a.speed)) * t_max;
                if (std::hypot(a.pose.x - e.x, a.pose.y - e.y) > reach) continue;
                const double ca = std::cos(a.pose.heading), sa = std::sin(a.pose.heading);
                for (std::size_t k = 0; k < K; ++k) {
                    const double t = cfg.ttc_time_step + static_cast<double>(k) * cfg.ttc_time_step;
                    if (t >= ttc) break;
                    const pose2 pe{e.x + v * t * ch, e.y + v * t * sh, e.heading};
                    const pose2 pa{a.pose.x + a.speed * t * ca, a.pose.y + a.speed * t * sa, a.pose.heading};
                    if (boxes_intersect(pe, h.ego_length, h.ego_width, pa, a.length, a.width)) {
                        ttc = t;
                        who = a.id;
                        break;
                    }
                }
            }
        }
        if (ttc < r.min_ttc) {
            r.min_ttc = ttc;
            r.min_step = i;
            r.min_agent = who;
        }
    }
    r.score = r.min_ttc > cfg.least_min_ttc ? 1.0 : 0.0;
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 3./4. ego_progress_along_expert_route, ego_is_making_progress

/// ego_progress_along_expert_route: the ratio and the distances.
struct progress_result {
    double ratio = 1.0;             ///< the score
    double ego_progress = 0.0;      ///< m along the expert route
    double expert_progress = 0.0;   ///< m along the expert route
    bool route_found = false;       ///< false: no expert pose on a lane (ratio 1)
};

/// ego_progress_along_expert_route, simplified (spec section 2): the expert route is
/// route_through(map, expert, 0) (the lanes the expert's poses lie on, heading-aware lane_of, joined by
/// route::along, lane changes as diagonals) instead of nuPlan's roadblock linked list; a progress is the
/// arc length of the last pose's projection onto that route's centerline minus the first's (the sum of
/// per-step changes telescopes to it). ratio = 0 if ego < -score_progress_threshold, else
/// min(1, max(ego, thr) / max(expert, thr)); 1 if no route is found (or the expert is empty).
[[nodiscard]] inline progress_result ego_progress_along_expert_route(const closed_loop_history& h, const lane_map& map,
                                                                     const closed_loop_config& cfg = {}) {
    validate(h);
    progress_result r;
    if (h.expert.empty()) return r;
    const route rt = route_through(map, h.expert, 0.0);
    if (rt.empty()) return r;
    r.route_found = true;
    const auto s = [&rt](const pose2& p) { return rt.project({p.x, p.y}).s; };
    r.ego_progress = s(h.ego.back()) - s(h.ego.front());
    r.expert_progress = s(h.expert.back()) - s(h.expert.front());
    const double thr = cfg.score_progress_threshold;
    r.ratio = r.ego_progress < -thr ? 0.0 : std::min(1.0, std::max(r.ego_progress, thr) / std::max(r.expert_progress, thr));
    return r;
}

/// ego_is_making_progress: 1 if the progress ratio >= min_progress_ratio, else 0.
[[nodiscard]] inline double ego_is_making_progress(const progress_result& p, const closed_loop_config& cfg = {}) noexcept {
    return p.ratio >= cfg.min_progress_ratio ? 1.0 : 0.0;
}

// ---------------------------------------------------------------------------------------------------
// 5. drivable_area_compliance

/// drivable_area_compliance: the score and the worst corner.
struct drivable_area_result {
    double score = 1.0;              ///< 0 if a corner is ever far outside
    double max_distance = 0.0;       ///< m: the largest distance of a corner to the drivable area
    std::size_t outside_steps = 0;   ///< steps with a corner in no lane
    std::size_t far_steps = 0;       ///< steps with a far corner
    std::ptrdiff_t first_far_step = -1;  ///< -1: none
};

/// drivable_area_compliance (spec section 2): a corner of the ego box is outside when it lies in no lane
/// (hype's drivable area is the union of the lane polygons: no separate DRIVABLE_AREA layer, no
/// connectors); it is far when its distance to the lane(s) containing the ego centre (infinite if none)
/// and its distance to every lane polygon are both >= max_violation_threshold. Score 0 if any corner
/// is ever far, else 1.
[[nodiscard]] inline drivable_area_result drivable_area_compliance(const closed_loop_history& h, const lane_map& map,
                                                                   const closed_loop_config& cfg = {}) {
    validate(h);
    drivable_area_result r;
    const double thr = cfg.max_violation_threshold;
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        const pose2& e = h.ego[i];
        const auto corners = box_corners(e, h.ego_length, h.ego_width);
        bool outside = false, far = false;
        for (const vec2& c : corners) {
            if (map.is_drivable(c)) continue;
            outside = true;
            double d_centre = std::numeric_limits<double>::infinity();
            map.for_each_lane_containing({e.x, e.y}, [&](std::size_t li) {
                d_centre = std::min(d_centre, detail::polygon_distance(map[li].polygon, c));
            });
            double d_all = std::numeric_limits<double>::infinity();
            for (const lane& l : map.lanes())
                if (detail::box_distance(l.box, c) < d_all) d_all = std::min(d_all, detail::polygon_distance(l.polygon, c));
            if (std::isfinite(d_all)) r.max_distance = std::max(r.max_distance, d_all);
            else r.max_distance = std::numeric_limits<double>::infinity();
            if (d_centre >= thr && d_all >= thr) far = true;
        }
        if (outside) ++r.outside_steps;
        if (far) {
            if (r.first_far_step < 0) r.first_far_step = static_cast<std::ptrdiff_t>(i);
            ++r.far_steps;
        }
    }
    r.score = r.far_steps > 0 ? 0.0 : 1.0;
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 6. driving_direction_compliance

/// driving_direction_compliance: the score and the worst window.
struct driving_direction_result {
    double score = 1.0;                 ///< 1 if worst < 2 m, 0.5 if < 6 m, else 0
    double worst_backwards = 0.0;       ///< m: |min over i of the window sums| (>= 0)
    std::size_t worst_step = 0;         ///< the step i whose window [i - n, i] is the worst
    std::size_t window = 0;             ///< n = int(direction_time_horizon / dt)
};

/// driving_direction_compliance (spec section 2; nuPlan's _extract_metric state machine): each sample
/// is in the lane containing the ego centre (heading closest to the ego's, any heading, so a wrong-way
/// pose keeps its lane). Its progress is the change of the centre's projection onto that lane's
/// centerline since the previous sample in the same lane; the first sample, the first two samples after
/// entering a new lane and samples in no lane contribute 0 (a no-lane sample does not reset the lane, as
/// in nuPlan). Window sums over samples [max(0, i - n), i], n = int(horizon / dt); m = |min| (the first
/// window sum is 0, so min <= 0). Deviation: nuPlan's quirk that a sample whose distance to the
/// baseline's start is exactly 0 contributes 0 is not reproduced.
[[nodiscard]] inline driving_direction_result driving_direction_compliance(const closed_loop_history& h, const lane_map& map,
                                                                           const closed_loop_config& cfg = {}) {
    validate(h);
    driving_direction_result r;
    const std::size_t n = h.ego.size();
    r.window = static_cast<std::size_t>(cfg.direction_time_horizon / h.dt);
    std::vector<double> progress(n, 0.0);
    std::optional<std::size_t> prev_lane;
    std::optional<double> prev_s;
    if (const auto m0 = detail::containing_lane(map, h.ego[0])) prev_lane = m0->lane;
    for (std::size_t i = 0; i < n; ++i) {
        const auto m = detail::containing_lane(map, h.ego[i]);
        if (!m) continue;
        if (prev_lane && m->lane == *prev_lane) {
            const double s = m->projection.s;
            if (prev_s) progress[i] = s - *prev_s;
            prev_s = s;
        } else {
            prev_s.reset();
            prev_lane = m->lane;
        }
    }
    double sum = 0.0, worst = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        sum += progress[i];
        if (i > r.window) sum -= progress[i - r.window - 1];
        if (sum < worst) {
            worst = sum;
            r.worst_step = i;
        }
    }
    r.worst_backwards = -worst;
    r.score = r.worst_backwards < cfg.direction_compliance_threshold
                  ? 1.0
                  : (r.worst_backwards < cfg.direction_violation_threshold ? 0.5 : 0.0);
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 7. speed_limit_compliance

/// speed_limit_compliance: the score and the violation.
struct speed_limit_result {
    double score = 1.0;
    double violation = 0.0;        ///< m: sum of overspeed_i x dt
    double max_overspeed = 0.0;    ///< m/s
    std::size_t violation_steps = 0;
};

/// speed_limit_compliance (spec section 2): overspeed_i = max(0, v_i - the speed limit of the lane
/// containing the ego centre) (no lane or no limit: 0; no connectors in hype's maps). Score 1 without
/// violation, else max(0, 1 - sum(overspeed_i dt) / (max_overspeed_value_threshold x T)), T = (n - 1) dt;
/// with a violation and T = 0 (a single step) the score is 0.
[[nodiscard]] inline speed_limit_result speed_limit_compliance(const closed_loop_history& h, const lane_map& map,
                                                               const closed_loop_config& cfg = {}) {
    validate(h);
    speed_limit_result r;
    for (std::size_t i = 0; i < h.ego.size(); ++i) {
        const auto m = detail::containing_lane(map, h.ego[i]);
        if (!m || !map[m->lane].speed_limit) continue;
        const double over = std::max(0.0, h.ego_speed[i] - *map[m->lane].speed_limit);
        if (over <= 0.0) continue;
        ++r.violation_steps;
        r.violation += over * h.dt;
        r.max_overspeed = std::max(r.max_overspeed, over);
    }
    if (r.violation_steps == 0) return r;
    const double T = static_cast<double>(h.ego.size() - 1) * h.dt;
    const double denom = cfg.max_overspeed_value_threshold * T;
    r.score = denom > 0.0 ? std::max(0.0, 1.0 - r.violation / denom) : 0.0;
    return r;
}

// ---------------------------------------------------------------------------------------------------
// 8. ego_is_comfortable

/// ego_is_comfortable: the filtered signals, their extremes and the six checks.
struct comfort_result {
    double score = 1.0;  ///< 1 iff all six checks pass
    std::vector<double> lon_accel, lat_accel, jerk, lon_jerk, yaw_rate, yaw_accel;  ///< filtered, per step
    double min_lon_accel = 0.0, max_lon_accel = 0.0;  ///< extremes of lon_accel
    double max_abs_lat_accel = 0.0, max_abs_jerk = 0.0, max_abs_lon_jerk = 0.0, max_abs_yaw_rate = 0.0,
           max_abs_yaw_accel = 0.0;
    bool lon_accel_ok = true, lat_accel_ok = true, jerk_ok = true, lon_jerk_ok = true, yaw_rate_ok = true,
         yaw_accel_ok = true;
};

/// savgol_filter with the window shrunk to the number of samples and the degree to window - 1 where the
/// history is shorter (nuPlan shrinks the window with min(window, n) and raises when the degree is not
/// below it; here the degree shrinks instead, so one- and two-step histories are scored).
[[nodiscard]] inline std::vector<double> savgol_shrunk(std::span<const double> x, int window, int poly, int deriv,
                                                       double delta) {
    const int w = std::max(1, std::min(window, static_cast<int>(x.size())));
    return savgol_filter(x, w, std::min(poly, w - 1), deriv, delta);
}

/// ego_is_comfortable (spec section 2): the AND of six strict bounds over the whole history, on signals
/// filtered as nuPlan's state_extractors do:
///  - lon acc = savgol(ego_accel, accel_window, accel_poly) in (min_lon_accel, max_lon_accel);
///  - lat acc = savgol(raw lateral, accel_window, accel_poly), |.| < max_abs_lat_accel, where the raw
///    lateral acceleration is 0 (nuPlan's quirk for simulated states) or, with lateral_from_yaw_rate,
///    v_i x yaw_rate_i;
///  - jerk = savgol derivative (jerk_window, jerk_poly, delta dt) of savgol(|(raw lon, raw lat)|,
///    accel_window, accel_poly), |.| < max_abs_jerk;
///  - lon jerk = savgol derivative (jerk_window, jerk_poly) of lon acc, |.| < max_abs_lon_jerk;
///  - yaw rate / yaw acc = first / second savgol derivative of the unwrapped heading (yaw_window,
///    yaw_rate_poly / yaw_accel_poly), |.| < max_abs_yaw_rate / max_abs_yaw_accel.
/// Windows longer than the history shrink (savgol_shrunk). The acceleration is taken as the box
/// centre's (nuPlan filters center_acceleration_2d).
[[nodiscard]] inline comfort_result ego_is_comfortable(const closed_loop_history& h, const closed_loop_config& cfg = {}) {
    validate(h);
    const std::size_t n = h.ego.size();
    comfort_result r;
    std::vector<double> heading(n);
    heading[0] = h.ego[0].heading;
    for (std::size_t i = 1; i < n; ++i) heading[i] = heading[i - 1] + wrap_angle(h.ego[i].heading - h.ego[i - 1].heading);
    r.yaw_rate = savgol_shrunk(heading, cfg.yaw_window, cfg.yaw_rate_poly, 1, h.dt);
    r.yaw_accel = savgol_shrunk(heading, cfg.yaw_window, cfg.yaw_accel_poly, 2, h.dt);
    std::vector<double> lat_raw(n, 0.0), mag_raw(n);
    if (cfg.lateral_from_yaw_rate)
        for (std::size_t i = 0; i < n; ++i) lat_raw[i] = h.ego_speed[i] * r.yaw_rate[i];
    for (std::size_t i = 0; i < n; ++i) mag_raw[i] = std::hypot(h.ego_accel[i], lat_raw[i]);
    r.lon_accel = savgol_shrunk(h.ego_accel, cfg.accel_window, cfg.accel_poly, 0, h.dt);
    r.lat_accel = savgol_shrunk(lat_raw, cfg.accel_window, cfg.accel_poly, 0, h.dt);
    const std::vector<double> mag = savgol_shrunk(mag_raw, cfg.accel_window, cfg.accel_poly, 0, h.dt);
    r.jerk = savgol_shrunk(mag, cfg.jerk_window, cfg.jerk_poly, 1, h.dt);
    r.lon_jerk = savgol_shrunk(r.lon_accel, cfg.jerk_window, cfg.jerk_poly, 1, h.dt);
    const auto max_abs = [](const std::vector<double>& v) {
        double m = 0.0;
        for (double x : v) m = std::max(m, std::abs(x));
        return m;
    };
    r.min_lon_accel = *std::min_element(r.lon_accel.begin(), r.lon_accel.end());
    r.max_lon_accel = *std::max_element(r.lon_accel.begin(), r.lon_accel.end());
    r.max_abs_lat_accel = max_abs(r.lat_accel);
    r.max_abs_jerk = max_abs(r.jerk);
    r.max_abs_lon_jerk = max_abs(r.lon_jerk);
    r.max_abs_yaw_rate = max_abs(r.yaw_rate);
    r.max_abs_yaw_accel = max_abs(r.yaw_accel);
    r.lon_accel_ok = cfg.min_lon_accel < r.min_lon_accel && r.max_lon_accel < cfg.max_lon_accel;
    r.lat_accel_ok = r.max_abs_lat_accel < cfg.max_abs_lat_accel;
    r.jerk_ok = r.max_abs_jerk < cfg.max_abs_jerk;
    r.lon_jerk_ok = r.max_abs_lon_jerk < cfg.max_abs_lon_jerk;
    r.yaw_rate_ok = r.max_abs_yaw_rate < cfg.max_abs_yaw_rate;
    r.yaw_accel_ok = r.max_abs_yaw_accel < cfg.max_abs_yaw_accel;
    const bool ok = r.lon_accel_ok && r.lat_accel_ok && r.jerk_ok && r.lon_jerk_ok && r.yaw_rate_ok && r.yaw_accel_ok;
    r.score = ok ? 1.0 : 0.0;
    return r;
}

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
