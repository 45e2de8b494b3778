// Refines a straight proposal on an empty grid with the full HYPE search stack and, where the optional
// component hype::io is linked (CONSUMER_HAS_HYPE_IO), reads a tiny CommonRoad document; exits 0 on success.
#include <cstdio>
#include <vector>

#include <hype/hype.hpp>

#ifdef CONSUMER_HAS_HYPE_IO
#include <hype/io/commonroad.hpp>

/// Parses a one-lanelet, one-obstacle CommonRoad document; true if it reads back as written.
static bool read_tiny_commonroad() {
    const char* xml = R"(<commonRoad benchmarkID="CONSUMER-1" commonRoadVersion="2020a" timeStepSize="0.1">
  <lanelet id="1">
    <leftBound><point><x>0</x><y>3.5</y></point><point><x>50</x><y>3.5</y></point></leftBound>
    <rightBound><point><x>0</x><y>0</y></point><point><x>50</x><y>0</y></point></rightBound>
  </lanelet>
  <dynamicObstacle id="2">
    <type>car</type>
    <shape><rectangle><length>4.5</length><width>1.8</width></rectangle></shape>
    <initialState>
      <position><point><x>5</x><y>1.75</y></point></position>
      <orientation><exact>0</exact></orientation>
      <time><exact>0</exact></time>
      <velocity><exact>10</exact></velocity>
    </initialState>
  </dynamicObstacle>
</commonRoad>)";
    try {
        const hype::scene sc = hype::io::parse_commonroad(xml, "consumer.xml");
        std::printf("consumer: hype::io read scene %s: %zu lane(s), %zu agent(s)\n", sc.id.c_str(), sc.map.size(),
                    sc.agents.size());
        return sc.id == "CONSUMER-1" && sc.map.size() == 1 && sc.agents.size() == 1 && sc.map.is_drivable({5.0, 1.75});
    } catch (const hype::parse_error& e) {
        std::printf("consumer: %s\n", e.what());
        return false;
    }
}
#endif

int main() {
    hype::kinematic_bicycle bicycle;
    hype::mcts_config cfg;
    cfg.iterations = 50;
    const auto offsets = hype::control_perturbations();
    std::vector<hype::control> nominal(cfg.horizon, hype::control{0.0, 0.0});
    hype::perturbation_heuristic<hype::control> heuristic(offsets, nominal);
    hype::structured_rollout rollout(heuristic, hype::gaussian_control_noise{});

    hype::ego_state start{0.0, 0.0, 0.0, 8.0, 0.0, 0.0};
    const auto reference = hype::simulate(bicycle, start, std::span<const hype::control>(nominal), cfg.dt);
    hype::grid_spec grid;
    std::vector<float> occupancy(cfg.horizon * grid.cells(), 0.0f);
    hype::exact_grid_cost cost;
    cost.set_occupancy({occupancy.data(), cfg.horizon, grid});
    cost.set_reference(reference);

    hype::mcts search(bicycle, cfg);
    hype::rng g(1);
    const auto result = search.search(start, heuristic, cost, rollout, g);
    std::printf("consumer: cost %.4f after %zu iterations\n", result.cost, result.stats.iterations);
    bool ok = result.stats.iterations == cfg.iterations && result.cost <= result.nominal_cost;
#ifdef CONSUMER_HAS_HYPE_IO
    ok = read_tiny_commonroad() && ok;
#endif
    return ok ? 0 : 1;
}
