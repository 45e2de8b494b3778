// Tutorial 4: plugging your own models into the HYPE planner.
//
// The planner is a template over two concepts (include/hype/models/concepts.hpp):
//   ProposalModel:   m.propose(planning_case, route, k) -> std::vector<proposal>   (ego frame, best first)
//   OccupancyModel:  m.predict(occupancy_context, proposal, const raster_tensor* E, occupancy_volume&)
//                    optionally split into encode(ctx) once + decode(ctx, proposal, E, out) per proposal.
// Anything with those members plugs in: a LibTorch or TensorRT wrapper, a lambda, hype's reference networks.
// This program
//   1. wraps two lambdas as models (a "brake to a stop" proposal model, a "static world" occupancy model),
//   2. shows (in comments) how a LibTorch occupancy network would be wrapped,
//   3. plans with the lambda models on a real scene (the bundled one, or the CommonRoad file given as the
//      first argument),
//   4. loads hype's reference networks from safetensors files and plans with them.
// It exits with 1 if a plan is not what it should be (the lambda plan must brake along the proposal).
//
// Expected output: the lambda models' plan (one proposal braking to a stop, about 25 m ahead), then the reference networks'
// plan with randomly initialized weights (meaningless trajectories, but a complete planning cycle), each
// with its stage timings.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <span>
#include <vector>

#include <hype/hype.hpp>
#include <hype/io/commonroad.hpp>

namespace {

// ---- 1. Models from lambdas ----------------------------------------------------------------------------

/// A ProposalModel made of any callable with propose's signature.
struct lambda_proposals {
    std::function<std::vector<hype::proposal>(const hype::planning_case&, const hype::route&, std::size_t)> fn;
    std::vector<hype::proposal> propose(const hype::planning_case& c, const hype::route& r, std::size_t k) { return fn(c, r, k); }
};

/// An OccupancyModel made of any callable with predict's signature.
struct lambda_occupancy {
    std::function<void(const hype::occupancy_context&, const hype::proposal&, const hype::raster_tensor*, hype::occupancy_volume&)> fn;
    void predict(const hype::occupancy_context& ctx, const hype::proposal& p, const hype::raster_tensor* e, hype::occupancy_volume& out) {
        fn(ctx, p, e, out);
    }
};

static_assert(hype::ProposalModel<lambda_proposals>);
static_assert(hype::OccupancyModel<lambda_occupancy>);
static_assert(!hype::SplitOccupancyModel<lambda_occupancy>);  // predict only: the planner calls it per proposal

// ---- 2. A LibTorch wrapper, sketched -------------------------------------------------------------------
//
// struct torch_unet {                                  // #include <torch/script.h>
//     torch::jit::script::Module module = torch::jit::load("unet.pt");
//     void predict(const hype::occupancy_context& ctx, const hype::proposal&, const hype::raster_tensor* e,
//                  hype::occupancy_volume& out) {
//         const auto& g = ctx.grid;                     // X = [P | S] and E are CHW float tensors already
//         auto x = torch::from_blob(const_cast<float*>(ctx.inputs->data().data()),
//                                   {1, ctx.inputs->channels(), g.rows, g.cols});
//         auto ee = torch::from_blob(const_cast<float*>(e->data().data()), {1, e->channels(), g.rows, g.cols});
//         torch::NoGradGuard no_grad;
//         at::Tensor o = module.forward({x, ee}).toTensor().contiguous();   // [1, T, H, W] in [0, 1]
//         std::copy_n(o.data_ptr<float>(), out.data().size(), out.data().data());
//     }
// };
// Use it as hype::planner<hype::lane_following_proposals, torch_unet>; keep cfg.rasterize = true so that
// the planner builds X and E. For K proposals sharing one encoder, give the wrapper encode()/decode().

}  // namespace

int main(int argc, char** argv) {
    const auto file =
        argc > 1 ? std::filesystem::path(argv[1]) : std::filesystem::path(HYPE_DATA_DIR) / "commonroad/USA_Lanker-1_1_T-1.xml";
    const hype::scene sc = hype::io::read_commonroad(file);
    const hype::planning_case pc = hype::make_case(sc, hype::choose_ego(sc), 10);
    const hype::route rt = hype::logged_route(pc);

    // ---- 3. Plan with the lambda models -------------------------------------------------------------------
    lambda_proposals brake{[](const hype::planning_case& c, const hype::route&, std::size_t) {
        // Straight ahead, braking at 2 m/s^2 from the current speed to a stop (states as the planner wants
        // them: the ego frame, states[0] at the origin, 31 states 0.1 s apart, consistent speeds).
        hype::proposal p;
        p.label = "brake to a stop";
        p.score = 1.0;
        double x = 0.0, v = c.current().speed;
        for (int t = 0; t <= 30; ++t) {
            p.traj.states.push_back({x, 0.0, 0.0, v, v > 0.0 ? -2.0 : 0.0, 0.0});
            const double v1 = std::max(0.0, v - 0.2);
            x += 0.05 * (v + v1);
            v = v1;
        }
        return std::vector<hype::proposal>{p};
    }};
    lambda_occupancy static_world{[](const hype::occupancy_context& ctx, const hype::proposal&, const hype::raster_tensor*,
                                     hype::occupancy_volume& out) {
        // Every other agent stays where it is now, with certainty.
        const hype::planning_case& c = *ctx.scene_case;
        for (std::size_t i : c.others) {
            const hype::agent& a = c.source->agents[i];
            const hype::vec2 q = c.ego_frame.to_local(a.state_at(c.step)->position());
            for (std::size_t t = 1; t <= ctx.steps; ++t) out.add_disk(t, q.x(), q.y(), 0.5 * a.width, 1.0f);
        }
    }};
    hype::planner_config cfg;
    cfg.proposals = 1;
    hype::planner<lambda_proposals, lambda_occupancy> mine(cfg, brake, static_world);
    (void)mine.plan(pc, rt);  // the first cycle sizes the buffers; time the second
    const auto r1 = mine.plan(pc, rt);
    std::printf("lambda models: plan ends at (%.1f, %.1f) m, cost %.3f; %.2f ms (occupancy %.2f, MCTS %.2f)\n",
                r1.plan.states.back().x, r1.plan.states.back().y, r1.cost, 1e3 * r1.timings.total,
                1e3 * r1.timings.occupancy, 1e3 * r1.timings.mcts);

    // ---- 4. The reference networks, loaded from safetensors files ----------------------------------------
    // A trained network arrives as two files exported from PyTorch (tools/nn: the state_dict() with the
    // configuration as metadata). Having none here, we write untrained ones first, in the CPU real-time
    // configurations of docs/networks.md: the proposal network with E = 64, and the U-Net running on the
    // grid max-pooled by 4 with three levels of 16-32-64 channels.
    const std::filesystem::path dir = std::filesystem::temp_directory_path();
    const auto proposal_file = dir / "hype_example04_proposal.safetensors";
    const auto unet_file = dir / "hype_example04_unet.safetensors";
    {
        hype::nn::proposal_net_config pn;
        pn.embed = 64;
        pn.heads = 4;
        pn.temporal_layers = 2;
        pn.global_layers = 1;
        hype::nn::proposal_net net(pn);
        net.init_random(42);
        net.save(proposal_file);
        hype::nn::unet_config un;
        un.widths = {16, 32, 64};
        un.downsample = 4;
        hype::nn::save_unet(unet_file, un, hype::nn::random_unet_parameters(un, 42));
    }
    // From here on it is what a user with trained weights writes: both configurations come from the files.
    hype::network_planner nets = hype::make_network_planner(proposal_file, unet_file);
    (void)nets.plan(pc, rt);
    const auto r2 = nets.plan(pc, rt);
    std::printf("reference networks (untrained): %zu proposals, plan ends at (%.1f, %.1f) m, cost %.3f; %.1f ms "
                "(proposal %.1f, rasterization %.1f, occupancy %.1f, MCTS %.1f)\n",
                r2.candidates.size(), r2.plan.states.back().x, r2.plan.states.back().y, r2.cost, 1e3 * r2.timings.total,
                1e3 * r2.timings.proposal, 1e3 * r2.timings.rasterization, 1e3 * r2.timings.occupancy, 1e3 * r2.timings.mcts);
    std::filesystem::remove(proposal_file);
    std::filesystem::remove(unet_file);
    // The checks: the lambda plan brakes as its proposal does (2 m/s^2 for 3 s: 6 m/s slower, or stopped)
    // and ends near it, and the networks' cycle planned a complete, finite trajectory.
    const double v0 = pc.current().speed;
    const auto& braked = r1.candidates[0].prop.traj.states.back();
    // "Near it": near the proposal, or near the proposal as the bicycle drives it from the ego's real state
    // (its controls through the jerk limit from the logged acceleration), which is what the planner keeps
    // when the search gains less than planner_config::refine_margin.
    const auto driven = hype::simulate(mine.bicycle(), r1.plan.states[0], std::span<const hype::control>(r1.candidates[0].nominal),
                                       cfg.search.dt);
    const double end_x = r1.plan.states.back().x;
    const bool brakes = r1.plan.states.back().speed <= std::max(0.0, v0 - 6.0) + 1.5 &&
                        std::min(std::abs(end_x - braked.x), std::abs(end_x - driven.back().x)) < 2.0;
    bool finite = r2.plan.states.size() == 31 && !r2.candidates.empty();
    for (const auto& st : r2.plan.states) finite = finite && st.is_finite();
    if (!brakes || !finite) {
        std::printf("check failed: lambda plan %s (from %.2f m/s to %.2f m/s, ends %.2f m from its proposal), network plan %s\n",
                    brakes ? "ok" : "does not brake", v0, r1.plan.states.back().speed,
                    r1.plan.states.back().x - braked.x, finite ? "ok" : "incomplete");
        return 1;
    }
    return 0;
}
