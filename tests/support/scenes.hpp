// Small hand-made scenes for tests: straight multi-lane roads and agents at constant speed.
#pragma once

#include <cstdint>

#include <hype/scene/route.hpp>
#include <hype/scene/scene.hpp>

namespace hype_test {

/// `lanes` parallel lanes along +x from x = -100 to 300 m (points every 25 m), 3.5 m wide, lane k
/// centered on y = 3.5 k, all driven in the same direction, neighbours of each other; speed limit `limit`.
inline hype::scene straight_road(int lanes = 2, double limit = 15.0) {
    hype::scene sc;
    sc.id = "straight-road";
    for (int k = 0; k < lanes; ++k) {
        hype::lane l;
        l.id = k + 1;
        for (double x = -100.0; x <= 300.0; x += 25.0) {
            l.left.push_back({x, 3.5 * k + 1.75});
            l.right.push_back({x, 3.5 * k - 1.75});
        }
        l.speed_limit = limit;
        if (k + 1 < lanes) l.left_neighbor = {k + 2, true};
        if (k > 0) l.right_neighbor = {k, true};
        sc.map.add(l);
    }
    sc.map.build_index();
    return sc;
}

/// A car (length x width) driving along +x at speed v from (x0, y0) at step 0, for `steps` steps of 0.1 s.
inline hype::agent constant_speed_agent(std::int64_t id, double x0, double y0, double v, int steps = 60,
                                        double length = 4.5, double width = 1.8) {
    hype::agent a;
    a.id = id;
    a.cls = hype::agent_class::car;
    a.length = length;
    a.width = width;
    for (int k = 0; k < steps; ++k) a.track.push_back({k, x0 + v * 0.1 * k, y0, 0.0, v, 0.0, true});
    return a;
}

/// A straight road (straight_road) with the ego (agent 0, 4.5 m x 1.8 m) driving along +x on lane 1
/// (y = 0) at `v` from x = x0 at step 0, for `steps` steps.
inline hype::scene road_with_ego(int lanes, double v, double x0 = -50.0, int steps = 200, double limit = 15.0) {
    hype::scene sc = straight_road(lanes, limit);
    sc.agents.push_back(constant_speed_agent(1, x0, 0.0, v, steps));
    return sc;
}

/// The case of the ego (agent 0) at `step` with 1 s of history.
inline hype::planning_case ego_case_at(const hype::scene& sc, int step = 10) { return hype::make_case(sc, 0, step, 10, 0); }

/// The route along lane 1 (index 0) of a straight road, 400 m.
inline hype::route lane_route(const hype::scene& sc) { return hype::straight_route(sc.map, 0, 0.0); }

}  // namespace hype_test
