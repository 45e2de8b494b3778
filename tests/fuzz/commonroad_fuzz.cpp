// libFuzzer target: the CommonRoad reader and the scene model built from what it reads, as hype_evaluate
// uses them (planning steps, cases, routes, lane-following proposals, the raster inputs X and E, the
// constant-velocity occupancy, the open-loop metrics of the logged future). Every input must end in a
// plan, a scene, or hype's own errors: any other exception escapes and is a finding, and so is a crash,
// a leak, undefined behaviour, a timeout or a large allocation (docs/testing.md, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include <hype/core/error.hpp>
#include <hype/eval/metrics.hpp>
#include <hype/io/commonroad.hpp>
#include <hype/models/constant_velocity.hpp>
#include <hype/models/lane_following.hpp>
#include <hype/raster/inputs.hpp>
#include <hype/scene/route.hpp>
#include <hype/scene/scene.hpp>

namespace {

// At most this many planning cases per input, and rasters on the planner's 100 m x 100 m area at 1 m
// instead of 0.25 m (the same code paths, 1/16 of the cells), so that an input costs milliseconds under
// the sanitizers.
constexpr int max_cases = 2;

hype::input_layout fuzz_layout() {
    hype::input_layout layout;
    layout.grid.rows = layout.grid.cols = 100;
    layout.grid.resolution = 1.0;
    return layout;
}

void use_scene(const hype::scene& sc) {
    (void)hype::ego_candidates(sc);
    if (!sc.agents.empty()) (void)hype::choose_ego(sc);
    const hype::input_layout layout = fuzz_layout();
    int cases = 0;
    for (std::size_t ego = 0; ego < sc.agents.size() && cases < max_cases; ++ego)
        for (int step : hype::planning_steps(sc, ego, 10, 30, 10)) {
            if (cases++ >= max_cases) break;
            const hype::planning_case pc = hype::make_case(sc, ego, step);
            const hype::route rt = hype::logged_route(pc);
            const auto proposals = hype::lane_following_proposals{}.propose(pc, rt, 3);
            hype::raster_tensor x = hype::make_input_tensor(layout);
            hype::build_input(pc, layout, x);
            if (proposals.empty()) continue;
            std::vector<hype::pose2> poses;
            for (std::size_t t = 1; t < proposals[0].traj.states.size(); ++t) poses.push_back(proposals[0].traj.states[t].pose());
            poses.resize(static_cast<std::size_t>(layout.future_steps), poses.empty() ? hype::pose2{} : poses.back());
            hype::raster_tensor e = hype::make_proposal_tensor(layout);
            const hype::agent& a = pc.ego_agent();
            if (a.length > 0.0 && a.width > 0.0) hype::build_ego_proposal(poses, a.length, a.width, layout, e);
            hype::occupancy_context ctx;
            ctx.scene_case = &pc;
            ctx.grid = layout.grid;
            hype::occupancy_volume occ(ctx.grid, ctx.steps);
            hype::constant_velocity_occupancy{}.predict(ctx, proposals[0], nullptr, occ);
            std::vector<hype::pose2> logged{pc.current().pose()};
            for (const auto& s : pc.future) logged.push_back(s.pose());
            (void)hype::evaluate_open_loop(pc, logged);
        }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view xml(reinterpret_cast<const char*>(data), size);
    try {
        use_scene(hype::io::parse_commonroad(xml, "fuzz.xml"));
    } catch (const hype::parse_error&) {
    } catch (const hype::invalid_argument&) {
    }
    return 0;
}
