// Brute-force geometry used by tests as references, independent of the library's own code.
#pragma once

#include <algorithm>
#include <limits>
#include <vector>

#include <hype/core/geometry.hpp>

namespace hype_test {

/// Distance from p to the segment [a, b].
inline double segment_distance(const hype::vec2& p, const hype::vec2& a, const hype::vec2& b) {
    const hype::vec2 d = b - a;
    const double l2 = d.squaredNorm();
    const double t = l2 > 0.0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
    return (p - (a + t * d)).norm();
}

/// Distance from p to an open polyline.
inline double polyline_distance(const std::vector<hype::vec2>& pts, const hype::vec2& p) {
    double d = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i + 1 < pts.size(); ++i) d = std::min(d, segment_distance(p, pts[i], pts[i + 1]));
    return d;
}

/// Distance from p to the boundary of a closed polygon.
inline double ring_distance(const std::vector<hype::vec2>& poly, const hype::vec2& p) {
    double d = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0, n = poly.size(); i < n; ++i) d = std::min(d, segment_distance(p, poly[i], poly[(i + 1) % n]));
    return d;
}

}  // namespace hype_test
