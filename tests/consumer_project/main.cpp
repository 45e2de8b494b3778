// Refines a straight proposal on an empty grid with the full HYPE search stack; exits 0 on success.
#include <cstdio>
#include <vector>

#include <hype/hype.hpp>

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
    cost.set_reference(std::span<const hype::ego_state>(reference));

    hype::bicycle_mcts<hype::exact_grid_cost> search(bicycle, cfg);
    hype::rng g(1);
    const auto result = search.search(start, heuristic, cost, rollout, g);
    std::printf("consumer: cost %.4f after %zu iterations\n", result.cost, result.stats.iterations);
    return (result.stats.iterations == cfg.iterations && result.cost <= result.nominal_cost) ? 0 : 1;
}
