#pragma once
/// \file
/// PDM-Closed's proposals (pdm_generator.py, batch_idm_policy.py, pdm_path.py; hype/sim/pdm_closed.hpp,
/// steps 1, 2 and 4 of its file comment): the route's centerline and its laterally offset copies as
/// paths, and on each path one IDM speed profile per fraction of the speed limit behind the leader found
/// in the path's corridor.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>
#include <vector>

#include "hype/core/geometry.hpp"
#include "hype/models/idm.hpp"
#include "hype/scene/route.hpp"
#include "hype/sim/controller.hpp"
#include "hype/sim/pdm/config.hpp"
#include "hype/sim/pdm/observation.hpp"

namespace hype::sim {

/// A path of PDM-Closed (PDMPath): vertices, their arc lengths and unwrapped headings; one per lateral
/// offset of the route's centerline (parallel_discrete_path), and the centerline itself.
struct pdm_path {
    std::vector<vec2> pts;
    std::vector<double> s, h;

    /// The route's centerline moved by `offset` along its left normal, each vertex with the heading of the
    /// segment that starts there (the last: of the one that ends there), unwrapped.
    void build(const route& r, double offset) {
        const std::size_t n = r.centerline.size();
        pts.clear();
        s.clear();
        h.clear();
        for (std::size_t i = 0; i < n; ++i) {
            const vec2 d = r.centerline[i + 1 < n ? i + 1 : i] - r.centerline[i + 1 < n ? i : i - 1];
            const double hi = std::atan2(d.y(), d.x());
            h.push_back(h.empty() ? hi : h.back() + wrap_angle(hi - h.back()));
            const double th = h.back();
            pts.emplace_back(r.centerline[i].x() - offset * std::sin(th), r.centerline[i].y() + offset * std::cos(th));
            s.push_back(i == 0 ? 0.0 : s.back() + (pts[i] - pts[i - 1]).norm());
        }
    }
    /// The path's length.
    [[nodiscard]] double length() const noexcept { return s.back(); }
    /// The arc length of p's projection onto the path.
    [[nodiscard]] double project(const vec2& p) const noexcept { return project_onto(pts, s, p).s; }
    /// The pose at arc length `at` (PDMPath.interpolate): clipped to [1e-5, length], linear in x, y and
    /// the unwrapped heading.
    [[nodiscard]] pose2 at(double at) const noexcept {
        at = std::clamp(at, 1e-5, length());
        std::size_t i = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), at) - s.begin());
        i = std::clamp<std::size_t>(i, 1, pts.size() - 1) - 1;
        const double seg = s[i + 1] - s[i];
        const double u = seg > 0.0 ? (at - s[i]) / seg : 0.0;
        const vec2 p = pts[i] + u * (pts[i + 1] - pts[i]);
        return {p.x(), p.y(), wrap_angle(h[i] + u * (h[i + 1] - h[i]))};
    }
};

/// PDM-Closed's proposals of one plan: for each of the `capacity` proposal slots (the proposals first,
/// path-major: slot = path x fractions + fraction; then room for candidates another planner adds), its
/// rear-axle poses over the trajectory's states; for the proposals also the IDM's progress, speed and
/// acceleration. Allocation-free after construction (but for the paths, which grow to the longest route).
class pdm_generator {
public:
    /// For the constants `c` (validated by the caller) and `capacity` >= c.proposals() slots.
    pdm_generator(pdm_closed_config c, std::size_t capacity)
        : c_(std::move(c)), np_(c_.proposals()), nt_(static_cast<std::size_t>(c_.trajectory_poses) + 1) {
        paths_.resize(c_.lateral_offsets.size());
        corridors_.resize(c_.lateral_offsets.size());
        for (auto& cor : corridors_) cor.reserve(256);
        progress_.resize(np_ * nt_);
        velocity_.resize(np_ * nt_);
        accel_.resize(np_ * nt_);
        lead_x_.resize(np_ * nt_);
        lead_v_.resize(np_ * nt_);
        lead_r_.resize(np_ * nt_);
        target_.resize(np_);
        poses_.resize(std::max(capacity, np_) * nt_);
        candidates_.reserve(256);
    }

    /// The centerline and the offset paths of route `r`.
    void build_paths(const route& r) {
        centerline_.build(r, 0.0);
        for (std::size_t p = 0; p < paths_.size(); ++p) paths_[p].build(r, c_.lateral_offsets[p]);
    }

    /// Every proposal's first proposal_poses steps, from the rear axle `rear` at `speed`, with target
    /// speeds the fractions of `limit`.
    void propose(const vec2& rear, double speed, double limit, const pdm_observation& obs, const vehicle_geometry& geo) {
        const std::size_t nf = c_.speed_limit_fractions.size();
        double max_target = 0.0;
        for (std::size_t p = 0; p < paths_.size(); ++p)
            for (std::size_t f = 0; f < nf; ++f) {
                target_[p * nf + f] = c_.speed_limit_fractions[f] * limit;
                max_target = std::max(max_target, target_[p * nf + f]);
            }
        for (std::size_t p = 0; p < paths_.size(); ++p) {
            const double x0 = paths_[p].project(rear);
            build_corridor(p, x0, x0 + std::abs(max_target) * static_cast<double>(c_.trajectory_poses) * c_.dt, geo);
            for (std::size_t f = 0; f < nf; ++f) {
                const std::size_t k = p * nf + f;
                progress_[k * nt_] = x0;
                velocity_[k * nt_] = speed;
                lead_x_[k * nt_] = lead_v_[k * nt_] = lead_r_[k * nt_] = 0.0;
                poses_[k * nt_] = paths_[p].at(x0);
            }
            unroll(p, 0, nf, 1, static_cast<std::size_t>(c_.proposal_poses), obs, geo);
        }
    }

    /// The IDM unrolling (PDMGenerator, BatchIDMPolicy.propagate) of the proposals [f0, f1) of path p
    /// over the steps t0..t1 (t0 >= 1; the states before t0 are set), against the leaders among
    /// `obs`'s objects (see hype/sim/pdm_closed.hpp, step 4).
    void unroll(std::size_t p, std::size_t f0, std::size_t f1, std::size_t t0, std::size_t t1, const pdm_observation& obs,
                const vehicle_geometry& geo) {
        const pdm_path& path = paths_[p];
        const std::size_t nf = c_.speed_limit_fractions.size();
        const auto every = static_cast<std::size_t>(c_.leader_update_interval);
        const nuplan_idm_params idm = c_.idm();
        for (std::size_t t = t0; t <= t1; ++t) {
            const bool update = t % every == 0 || (t == 1 && !c_.first_step_leader_quirk);
            if (update) {
                // Objects in the corridor at t, with their progress along the path.
                candidates_.clear();
                for (std::size_t i = 0; i < obs.objects().size(); ++i) {
                    const pdm_object& o = obs.objects()[i];
                    const pose2 b = obs.at_index(o, t);
                    if (!meets_corridor(p, b, o.length, o.width, o.reach)) continue;
                    candidates_.push_back({i, path.project({b.x, b.y})});
                }
            }
            for (std::size_t f = f0; f < f1; ++f) {
                const std::size_t k = p * nf + f, at = k * nt_ + t;
                if (!update) {
                    lead_x_[at] = lead_x_[at - 1];
                    lead_v_[at] = lead_v_[at - 1];
                    lead_r_[at] = lead_r_[at - 1];
                } else {
                    const double x = progress_[at - 1];
                    const pose2& rear = poses_[at - 1];
                    const pose2 ego{rear.x + geo.rear_to_center * std::cos(rear.heading),
                                    rear.y + geo.rear_to_center * std::sin(rear.heading), rear.heading};
                    const oriented_box ego_box = oriented_box::of(ego, geo.length, geo.width);
                    double best = std::numeric_limits<double>::infinity();
                    std::ptrdiff_t lead = -1;
                    for (const auto& [i, s] : candidates_) {
                        if (!(s > x)) continue;
                        const pdm_object& o = obs.objects()[i];
                        const double d = box_distance(ego_box, oriented_box::of(obs.at_index(o, t), o.length, o.width));
                        if (d < best) {
                            best = d;
                            lead = static_cast<std::ptrdiff_t>(i);
                        }
                    }
                    if (lead >= 0) {
                        const pdm_object& o = obs.objects()[static_cast<std::size_t>(lead)];
                        lead_x_[at] = x + best;
                        lead_v_[at] = o.agent ? o.speed * std::cos(wrap_angle(o.pose.heading - rear.heading)) : 0.0;
                        lead_r_[at] = 0.0;
                    } else {
                        lead_x_[at] = path.length();
                        lead_v_[at] = 0.0;
                        lead_r_[at] = 0.5 * geo.length;
                    }
                }
                // BatchIDMPolicy.propagate.
                const double x = progress_[at - 1], v = velocity_[at - 1];
                const double vt = target_[k];
                const double a = nuplan_idm_accel(idm, v, vt, lead_x_[at] - x - lead_r_[at], lead_v_[at]);
                accel_[at - 1] = a;
                progress_[at] = x + c_.dt * v;
                velocity_[at] = v + c_.dt * a;
                poses_[at] = path.at(progress_[at]);
            }
        }
    }

    /// The centerline's path.
    [[nodiscard]] const pdm_path& centerline() const noexcept { return centerline_; }
    /// Proposal k's IDM target speed (m/s).
    [[nodiscard]] double target(std::size_t k) const noexcept { return target_[k]; }
    /// Slot k's rear-axle pose at state t.
    [[nodiscard]] pose2& pose(std::size_t k, std::size_t t) noexcept { return poses_[k * nt_ + t]; }
    [[nodiscard]] const pose2& pose(std::size_t k, std::size_t t) const noexcept { return poses_[k * nt_ + t]; }
    /// Proposal k's IDM speed at state t (not clipped at 0).
    [[nodiscard]] double velocity(std::size_t k, std::size_t t) const noexcept { return velocity_[k * nt_ + t]; }
    /// Proposal k's IDM acceleration of the step that starts at state t.
    [[nodiscard]] double accel(std::size_t k, std::size_t t) const noexcept { return accel_[k * nt_ + t]; }

private:
    // One rectangle of a corridor.
    struct rect {
        pose2 pose;
        double length = 0.0, width = 0.0, reach = 0.0;
    };

    // The corridor of path p over [from, to] of its arc length.
    void build_corridor(std::size_t p, double from, double to, const vehicle_geometry& geo) {
        const pdm_path& path = paths_[p];
        std::vector<rect>& cor = corridors_[p];
        cor.clear();
        from = std::clamp(from, 0.0, path.length());
        to = std::clamp(to, from, path.length());
        const double w = geo.width;
        auto add = [&](const vec2& a, const vec2& b, double heading) {
            const vec2 m = 0.5 * (a + b);
            const double len = (b - a).norm() + w;
            cor.push_back({{m.x(), m.y(), heading}, len, w, 0.5 * std::hypot(len, w)});
        };
        const pose2 s0 = path.at(from);
        vec2 prev{s0.x, s0.y};
        if (!(to > from)) {
            add(prev, prev, s0.heading);
            return;
        }
        const auto first = static_cast<std::size_t>(std::upper_bound(path.s.begin(), path.s.end(), from) - path.s.begin());
        for (std::size_t i = first; i < path.pts.size() && path.s[i] < to; ++i) {
            const vec2 d = path.pts[i] - prev;
            if (d.norm() > 1e-9) add(prev, path.pts[i], std::atan2(d.y(), d.x()));
            prev = path.pts[i];
        }
        const pose2 e = path.at(to);
        const vec2 end{e.x, e.y};
        const vec2 d = end - prev;
        if (d.norm() > 1e-9) add(prev, end, std::atan2(d.y(), d.x()));
        if (cor.empty()) add(prev, prev, s0.heading);
    }

    [[nodiscard]] bool meets_corridor(std::size_t p, const pose2& box, double length, double width, double reach) const noexcept {
        for (const rect& q : corridors_[p]) {
            if (pdm_detail::farther_than(q.pose.x - box.x, q.pose.y - box.y, q.reach + reach)) continue;
            if (boxes_intersect(q.pose, q.length, q.width, box, length, width)) return true;
        }
        return false;
    }

    pdm_closed_config c_;
    std::size_t np_, nt_;  // proposals, trajectory states
    pdm_path centerline_;
    std::vector<pdm_path> paths_;
    std::vector<std::vector<rect>> corridors_;
    std::vector<double> progress_, velocity_, accel_, lead_x_, lead_v_, lead_r_;  // [proposal][trajectory state]
    std::vector<double> target_;                                                 // [proposal]
    std::vector<pose2> poses_;                                                   // rear axle, [slot][trajectory state]
    std::vector<std::pair<std::size_t, double>> candidates_;
};

}  // namespace hype::sim
