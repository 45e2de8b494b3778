// Tutorial 2: refining a proposal with the HYPE search.
//
// A proposal (here: drive straight at 10 m/s for 3 s) runs into an obstacle that an occupancy
// predictor has put on the grid. The Monte Carlo Tree Search perturbs the proposal's controls,
// simulates each candidate with the kinematic bicycle, prices it with the grid cost
//     C = max_t  sum W_ego * (alpha O^t + beta D^t)
// and returns the cheapest trajectory it found. This program builds that scene step by step, runs the
// search with both cost policies and prints the cost before and after, and a picture of the result.
//
// Expected output: the proposal costs about 61 (at t = 1.5 s about 60% of its footprint overlaps the
// obstacle, weighted by alpha = 100); the refined trajectory costs about 2.2 (no overlap, the
// deviation from the proposal is what it pays for), passing the obstacle about 2.3 m to one side;
// both policies agree on that, the fast one being two to three times quicker; the picture shows
// the obstacle (#), the proposal (.) and the refined path (o).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <hype/hype.hpp>

int main() {
    using hype::control;
    using hype::ego_state;
    // 1. The vehicle and the search settings: the paper's 200 iterations over 30 steps of 0.1 s;
    //    one tree level holds a perturbation for 5 steps (0.5 s).
    const hype::kinematic_bicycle bicycle;
    hype::mcts_config cfg;
    std::printf("search: %zu iterations, horizon %zu x %.1f s, %zu steps per level, c = %.3f, widening k = %.1f, "
                "gamma = %.1f\n",
                cfg.iterations, cfg.horizon, cfg.dt, cfg.steps_per_level, cfg.exploration, cfg.widening_k,
                cfg.widening_gamma);

    // 2. The proposal: its controls (here: keep speed, keep straight) and the states they produce.
    const ego_state start{-15.0, 0.0, 0.0, 10.0, 0.0, 0.0};
    const std::vector<control> nominal(cfg.horizon, control{0.0, 0.0});
    const auto proposal = hype::simulate(bicycle, start, std::span<const control>(nominal), cfg.dt);
    // The heuristic: nine candidates per node, the proposal's control plus offsets of +-0.5 m/s^2 and
    // +-0.1 rad, nearest first.
    const auto offsets = hype::control_perturbations(0.5, 0.1, 1);
    const hype::perturbation_heuristic<control> heuristic(offsets, nominal);

    // 3. The occupancy: the paper's ego-centric grid (400 x 400 cells of 0.25 m) for each of the 30
    //    future steps, with a static obstacle of radius 1.5 m at the origin, right on the proposal.
    hype::occupancy_volume occ(hype::grid_spec{}, cfg.horizon);
    for (std::size_t t = 1; t <= cfg.horizon; ++t) occ.add_disk(t, 0.0, 0.0, 1.5, 1.0f);

    // Steps 4 to 6 run once per cost policy, so they are written once, for a cost object of either kind.
    auto refine = [&](auto cost, const char* name) {
        // 4. The cost volume: occupancy O^t, the proposal (for the deviation map D^t), weights alpha, beta
        //    (defaults: alpha = 100, beta = 0.1 / m^2, a 4.5 m x 1.8 m footprint).
        cost.set_occupancy(occ.view());
        cost.set_reference(proposal);
        // 5. The structured rollout: the proposal's controls plus Gaussian noise (0.2 m/s^2, 0.03 rad).
        const hype::structured_rollout rollout(heuristic, hype::gaussian_control_noise{0.2, 0.03});
        // 6. The search itself, seeded: the same seed gives the same trajectory.
        hype::mcts search(bicycle, cfg);
        hype::rng g(2024);
        auto r = search.search(start, heuristic, cost, rollout, g);
        std::printf("%-6s policy: proposal cost %7.3f -> refined cost %6.3f   (%zu iterations, %zu nodes, depth %zu, "
                    "%.2f ms)\n",
                    name, r.nominal_cost, r.cost, r.stats.iterations, r.stats.nodes, r.stats.max_depth,
                    1e3 * r.stats.elapsed_s);
        return r;
    };
    const auto exact = refine(hype::exact_grid_cost{}, "exact");
    const auto fast = refine(hype::fast_grid_cost{}, "fast");

    // 7. Where did it go? Lateral offset at the obstacle (t = 1.5 s) and at the end, and a picture.
    std::printf("\nat the obstacle (x = %.1f m): refined y = %+.2f m (exact), %+.2f m (fast); at 3 s: %+.2f m, %+.2f m\n",
                exact.states[15].x, exact.states[15].y, fast.states[15].y, exact.states[30].y, fast.states[30].y);
    const int width = 64, height = 13;  // x from -16 to 16 m, y from -6 to 6 m, 0.5 and 1 m per character
    std::vector<std::string> rows(height, std::string(width, ' '));
    auto plot = [&](double x, double y, char ch) {
        const int c = static_cast<int>(std::floor((x + 16.0) / 0.5)), r = static_cast<int>(std::floor(6.5 - y));
        if (c >= 0 && c < width && r >= 0 && r < height && rows[r][c] != '#') rows[r][c] = ch;
    };
    for (double x = -1.5; x <= 1.5; x += 0.25)
        for (double y = -1.5; y <= 1.5; y += 0.25)
            if (x * x + y * y <= 2.25) {
                const int c = static_cast<int>(std::floor((x + 16.0) / 0.5)), r = static_cast<int>(std::floor(6.5 - y));
                rows[r][c] = '#';
            }
    for (const auto& s : proposal) plot(s.x, s.y, '.');
    for (const auto& s : exact.states) plot(s.x, s.y, 'o');
    std::printf("\n  y ^   (# obstacle, . proposal, o refined with the exact policy; x from -16 to 16 m)\n");
    for (const auto& row : rows) std::printf("    |%s\n", row.c_str());
    return (exact.cost < 0.1 * exact.nominal_cost && fast.cost < 0.1 * fast.nominal_cost) ? 0 : 1;
}
