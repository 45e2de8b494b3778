#pragma once
/// \file
/// Oracle occupancy: the other agents' logged future boxes, rasterized. An OccupancyModel for
/// diagnosis, not for driving: with the occupancy the open-loop metric checks against, every collision
/// that remains is the search's, the cost's or the selection's fault, not the prediction's.
///
/// For each future step t = 1..ctx.steps, every agent other than the ego that the recording has at step
/// `case.step + t` writes `value` into the cells whose centers lie in its box (grown by `margin` on each
/// side), moved into the ego frame; boxes combine by max. Agents that leave the recording are not
/// predicted past their last logged step (there is nothing to hit there either). The prediction does
/// not depend on the proposal: encode() renders it once per cycle and decode() copies it.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/grid/occupancy.hpp"
#include "hype/models/concepts.hpp"
#include "hype/raster/rasterize.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

struct oracle_occupancy_config {
    double margin = 0.0;  ///< m added to each side of every logged box
    float value = 1.0f;   ///< occupancy written inside the boxes, in (0, 1]

    void validate() const {
        require(std::isfinite(margin) && margin >= 0.0 && margin <= 10.0,
                "oracle_occupancy_config.margin must be in [0, 10] m");
        require(value > 0.0f && value <= 1.0f, "oracle_occupancy_config.value must be in (0, 1]");
    }
};

class oracle_occupancy {
public:
    oracle_occupancy() : oracle_occupancy(oracle_occupancy_config{}) {}
    explicit oracle_occupancy(const oracle_occupancy_config& p) : p_(p) { p_.validate(); }

    [[nodiscard]] const oracle_occupancy_config& config() const noexcept { return p_; }

    /// Renders the logged future of every other agent of the case.
    void encode(const occupancy_context& ctx) {
        if (!ctx.scene_case || !ctx.scene_case->source) throw invalid_argument("oracle_occupancy: no planning case");
        ctx.grid.validate();
        const planning_case& c = *ctx.scene_case;
        const scene& sc = *c.source;
        if (base_.grid() != ctx.grid || base_.steps() != ctx.steps)
            base_.reset(ctx.grid, ctx.steps);
        else
            base_.clear();
        for (std::size_t i = 0; i < sc.agents.size(); ++i) {
            if (i == c.ego) continue;
            const agent& a = sc.agents[i];
            for (std::size_t t = 1; t <= ctx.steps; ++t) {
                const agent_state* s = a.state_at(c.step + static_cast<int>(t));
                if (!s) continue;
                if (!s->pose().is_finite())
                    throw invalid_argument("oracle_occupancy: agent " + std::to_string(a.id) + " has a NaN state at step " +
                                           std::to_string(s->step));
                for_each_box_span(ctx.grid, c.ego_frame.to_local(s->pose()), a.length + 2.0 * p_.margin,
                                  a.width + 2.0 * p_.margin, [&](int r, int c0, int c1) {
                                      float* row = base_.row(t, r, c0, c1);
                                      for (int k = c0; k < c1; ++k) row[k] = std::max(row[k], p_.value);
                                  });
            }
        }
        encoded_ = true;
    }

    /// Copies the rendered prediction (the same for every proposal).
    void decode(const occupancy_context& ctx, const proposal& /*p*/, const raster_tensor* /*e*/, occupancy_volume& out) {
        if (!encoded_) throw invalid_argument("oracle_occupancy: decode before encode");
        if (out.grid() != ctx.grid || out.steps() != ctx.steps) out.reset(ctx.grid, ctx.steps);
        out.assign(base_);
    }

    /// OccupancyModel: encode then decode.
    void predict(const occupancy_context& ctx, const proposal& p, const raster_tensor* e, occupancy_volume& out) {
        encode(ctx);
        decode(ctx, p, e, out);
    }

private:
    oracle_occupancy_config p_;
    occupancy_volume base_;
    bool encoded_ = false;
};

static_assert(OccupancyModel<oracle_occupancy>);
static_assert(SplitOccupancyModel<oracle_occupancy>);

}  // namespace hype
