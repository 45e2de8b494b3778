#pragma once
/// \file
/// The two learned components of HYPE as plug-in concepts: a proposal model that suggests K ego
/// trajectories, and an occupancy model that predicts the other road users' occupancy conditioned on
/// one ego proposal. hype ships non-learned plug-ins (lane_following_proposals,
/// constant_velocity_occupancy) and reference networks; wrap LibTorch, TensorRT or your own code the
/// same way.
///
/// Frames: proposals and occupancy live in the ego frame of the planning case (ego at the origin,
/// heading +x), on the ego-centric grid.

#include <concepts>
#include <cstddef>
#include <string>
#include <vector>

#include "hype/core/grid.hpp"
#include "hype/core/types.hpp"
#include "hype/grid/occupancy.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

class raster_tensor;  // hype/raster/inputs.hpp

/// One ego trajectory proposal in the ego frame: states[0] is the current ego state (at the origin,
/// heading 0) and states[t] the state t steps of `traj.dt` later; controls may be empty.
struct proposal {
    trajectory traj;
    double score = 0.0;  ///< the model's preference, higher is better (the scores of one call sum to 1)
    std::string label;   ///< a short human-readable description, e.g. "keep lane, 0.8 v_max"
    /// The proposal leaves the ego's lane for a neighbour (set by models that know, such as lane
    /// following; planner_config::lane_change_margin reads it). false: keeps the lane, or unknown.
    bool lane_change = false;
};

/// A proposal model: `m.propose(c, r, k)` returns k proposals (at least one) for planning case c,
/// guided by route r (world frame), best first.
template <class M>
concept ProposalModel = requires(M& m, const planning_case& c, const route& r, std::size_t k) {
    { m.propose(c, r, k) } -> std::convertible_to<std::vector<proposal>>;
};

/// What an occupancy model may read: the planning case (world-frame tracks, map and the ego frame),
/// the rasterized inputs X = [P | S] of the case (null for models that do not read rasters), the grid
/// and the number of future steps to predict. The pointers are not owned: what they point to must stay
/// valid for the call the context is passed to.
struct occupancy_context {
    const planning_case* scene_case = nullptr;
    const raster_tensor* inputs = nullptr;
    grid_spec grid{};
    std::size_t steps = 30;
    double dt = 0.1;
};

/// An occupancy model: `m.predict(ctx, p, e, out)` writes into `out` (already reset to ctx.grid and
/// ctx.steps and cleared) the probability in [0, 1] that each cell is occupied by another road user at
/// each future step 1..ctx.steps, given the ego proposal p and its raster E (`e`, null for models that
/// do not read rasters).
template <class M>
concept OccupancyModel =
    requires(M& m, const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
        m.predict(ctx, p, e, out);
    };

/// An occupancy model whose work splits into a proposal-independent part, done once per planning cycle
/// (`encode`), and a per-proposal part (`decode`), so that K proposals share the first.
template <class M>
concept SplitOccupancyModel =
    OccupancyModel<M> &&
    requires(M& m, const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
        m.encode(ctx);
        m.decode(ctx, p, e, out);
    };

}  // namespace hype
