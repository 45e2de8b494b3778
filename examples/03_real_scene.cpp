// Tutorial 3: a real recorded scene.
//
// Loads a bundled CommonRoad scenario (real NGSIM traffic), picks as ego an agent that is present for
// the whole scene, and builds everything the HYPE planner consumes at one planning time:
//   1. the planning case: the ego's logged 1 s of history and 3 s of future, the other agents;
//   2. its route (the lanes the logged future drives through) and K = 3 lane-following proposals;
//   3. the raster inputs of the occupancy network: pose history P, static world S, proposal E;
//   4. the ego-conditioned constant-velocity occupancy for the best proposal;
// prints a short summary and writes a picture, real_scene.svg: lanes, agents, the ego (yellow), the
// proposals and the logged future (black), over the predicted occupancy (red early, blue late).
//
// Usage: 03_real_scene [scenario.xml] [step]   (default: the bundled USA_Lanker-1_1_T-1.xml, step 10)
//
// Expected output for the default: 91 lanes and 24 agents over 41 steps; the ego (agent 1214) at step
// 10 with 22 other agents present; a route of 5 lanes (71 m); three proposals, the best keeping its
// lane towards the 13.4 m/s limit (about 35 m in 3 s), then a change to the left lane and a slower
// keep-lane; about 38% of the grid drivable; an occupancy mass of about 130 m^2 at 0.1 s growing to
// about 165 m^2 at 3 s (the spread boxes of queued cars overlap less as they spread), 4 agents
// yielding to the proposal; real_scene.svg written.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>

int main(int argc, char** argv) {
    const std::filesystem::path file =
        argc > 1 ? std::filesystem::path(argv[1]) : std::filesystem::path(HYPE_DATA_DIR) / "commonroad/USA_Lanker-1_1_T-1.xml";
    const int step = argc > 2 ? std::stoi(argv[2]) : 10;

    // Read the scene: lanes (bounds, topology, speed limits), agents (boxes, tracks), planning problem.
    // Errors name the file and the element, e.g. "USA_X.xml: lanelet 7: leftBound: point 2: <x> ...".
    const hype::scene sc = hype::io::read_commonroad(file);
    std::printf("scene %s: %zu lanes, %zu agents, %d steps of %.1f s\n", sc.id.c_str(), sc.map.size(),
                sc.agents.size(), sc.steps(), sc.dt);

    // 1. The planning case. In CommonRoad files the recorded ego was removed, so an agent present for the
    //    whole scene plays the ego; its logged future is what a planner is compared with.
    const std::size_t ego = hype::choose_ego(sc);
    const hype::planning_case pc = hype::make_case(sc, ego, step, 10, 30);
    const hype::agent_state& now = pc.current();
    std::printf("ego: agent %lld at step %d, (%.1f, %.1f) heading %.2f rad, %.1f m/s; %zu other agents present\n",
                static_cast<long long>(pc.ego_agent().id), step, now.x, now.y, now.heading, now.speed, pc.others.size());

    // 2. Route and proposals. The route follows the lanes of the logged trajectory; the lane-following
    //    model proposes K trajectories along it and its neighbours (ego frame, 3 s at 10 Hz).
    const hype::route rt = hype::logged_route(pc);
    std::printf("route: %zu lanes, %.1f m\n", rt.lanes.size(), rt.length());
    hype::lane_following_proposals proposer;
    const std::vector<hype::proposal> proposals = proposer.propose(pc, rt, 3);
    for (const auto& p : proposals)
        std::printf("  proposal %-34s score %.3f  ends at (%5.1f, %5.1f) m, %4.1f m/s\n", p.label.c_str(), p.score,
                    p.traj.states.back().x, p.traj.states.back().y, p.traj.states.back().speed);

    // 3. Raster inputs on the paper's ego-centric grid (400 x 400 cells of 0.25 m): X = [P | S] and E.
    const hype::input_layout layout;
    hype::raster_tensor x = hype::make_input_tensor(layout), e = hype::make_proposal_tensor(layout);
    hype::build_input(pc, layout, x);
    std::vector<hype::pose2> best_poses;
    for (std::size_t t = 1; t < proposals[0].traj.states.size(); ++t) best_poses.push_back(proposals[0].traj.states[t].pose());
    hype::build_ego_proposal(best_poses, pc.ego_agent().length, pc.ego_agent().width, layout, e);
    auto fraction = [&](const hype::raster_tensor& t, int k) {
        std::size_t n = 0;
        for (float v : t.channel(k)) n += v > 0.0f;
        return static_cast<double>(n) / static_cast<double>(t.channel_size());
    };
    std::printf("rasters: X has %d channels (P: ego %d + others %d, S: %d), E has %d; drivable %.1f%% of the grid, "
                "markings %.1f%%, ego footprint now %.0f cells, others now %.0f cells\n",
                layout.input_channels(), layout.pose_steps(), layout.pose_steps(), layout.static_channels,
                layout.proposal_channels(), 100.0 * fraction(x, layout.drivable_channel()),
                100.0 * fraction(x, layout.marking_channel()), fraction(x, layout.ego_channel(0)) * x.channel_size(),
                fraction(x, layout.others_channel(0)) * x.channel_size());

    // 4. Occupancy of the other agents for the best proposal, ego-conditioned: agents whose lane the
    //    proposal takes ahead of them slow down behind it.
    hype::constant_velocity_occupancy occupancy;  // ego-conditioned by default
    hype::occupancy_context ctx;
    ctx.scene_case = &pc;
    ctx.inputs = &x;
    hype::occupancy_volume occ(ctx.grid, ctx.steps);
    occupancy.predict(ctx, proposals[0], &e, occ);
    std::printf("occupancy mass (m^2, expected occupied area) at 0.1 s %.1f, 1 s %.1f, 2 s %.1f, 3 s %.1f; %zu agent(s) "
                "yield to the proposal\n",
                occ.mass(1), occ.mass(10), occ.mass(20), occ.mass(30), occupancy.conditioned_agents().size());

    // The picture, in the ego frame (the ego at the origin heading right), 100 m x 100 m.
    hype::viz::svg_canvas canvas(hype::viz::grid_area(ctx.grid), 8.0);
    hype::viz::draw_lanes(canvas, sc.map, pc.ego_frame);
    hype::viz::draw_occupancy(canvas, occ.view());
    hype::viz::draw_agents(canvas, pc);
    const char* colors[] = {"#d62728", "#2ca02c", "#9467bd"};
    for (std::size_t k = 0; k < proposals.size(); ++k)
        hype::viz::draw_trajectory(canvas, proposals[k].traj.states, colors[k % 3]);
    std::vector<hype::ego_state> logged;
    for (const auto& s : pc.future) {
        const hype::pose2 q = pc.ego_frame.to_local(s.pose());
        logged.push_back({q.x, q.y, q.heading, s.speed, 0.0, 0.0});
    }
    hype::viz::draw_trajectory(canvas, logged, "#000000", 1.5);
    canvas.text({-48.0, 47.0}, sc.id + ", step " + std::to_string(step) + ": proposals (red best), logged future (black)", 14.0);
    canvas.save("real_scene.svg");
    std::printf("wrote real_scene.svg\n");
    // The check: every agent near the ego is predicted somewhere (the occupied area never vanishes while
    // agents are on the grid), and there is a proposal to draw.
    if (proposals.empty() || (!pc.others.empty() && !(occ.mass(30) > 0.0))) {
        std::printf("check failed: %zu proposals, occupancy mass %.1f m^2 at 3 s\n", proposals.size(), occ.mass(30));
        return 1;
    }
    return 0;
}
