#pragma once
/// \file
/// A synthetic scene for tests, benchmarks and experiments without recorded data: a square town of
/// two-way streets with traffic driving along the east-west ones.

#include <cstdint>
#include <string>

#include "hype/core/error.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// A town of (2 half_streets + 1) east-west and as many north-south two-way streets, `spacing` meters
/// apart, each direction one 3.5 m lane of 13 points from -90 to +90 m; and `agents` cars (4.5 x 1.8 m)
/// driving east at 8 m/s along the east-west streets for `steps` steps of 0.1 s, `agent_gap` meters apart.
/// Lanes have no topology; agent i starts at x = -80 + agent_gap i.
[[nodiscard]] inline scene synthetic_town(int half_streets = 3, int agents = 30, double spacing = 30.0,
                                          double agent_gap = 2.5, int steps = 61) {
    if (half_streets < 0 || agents < 0 || steps < 1) throw invalid_argument("synthetic_town: negative size");
    require_positive(spacing, "synthetic_town: spacing");
    scene sc;
    sc.id = "synthetic-town";
    std::int64_t id = 1;
    for (int i = -half_streets; i <= half_streets; ++i)
        for (int dir = 0; dir < 2; ++dir) {
            lane ew, ns;  // east-west and north-south lanes
            ew.id = id++;
            ns.id = id++;
            for (int k = 0; k <= 12; ++k) {
                const double s = -90.0 + 15.0 * k, off = spacing * i + (dir ? 3.5 : 0.0);
                ew.left.push_back({s, off + 3.5});
                ew.right.push_back({s, off});
                ns.left.push_back({off, s});
                ns.right.push_back({off + 3.5, s});
            }
            sc.map.add(std::move(ew));
            sc.map.add(std::move(ns));
        }
    const int streets = 2 * half_streets + 1;
    for (int a = 0; a < agents; ++a) {
        agent ag;
        ag.id = 100 + a;
        ag.cls = agent_class::car;
        ag.length = 4.5;
        ag.width = 1.8;
        const double y = spacing * (a % streets - half_streets) + 1.75;
        for (int k = 0; k < steps; ++k) ag.track.push_back({k, -80.0 + agent_gap * a + 0.8 * k, y, 0.0, 8.0, 0.0, true});
        sc.agents.push_back(std::move(ag));
    }
    sc.map.build_index();
    return sc;
}

}  // namespace hype
