#pragma once
/// \file
/// The raster inputs of the ego-conditioned occupancy model (HYPE, "Ego-Conditioned Occupancy
/// Prediction"): the pose history P and the static world S, stacked into the input X = [P | S], and the
/// ego future proposal E, each an ego-centric stack of H x W grids in a raster_tensor.
///
/// Tensor layout: a raster_tensor is one contiguous float array in channel-major order
/// [channel][row][col] (CHW): element (k, r, c) is at k * rows * cols + r * cols + c, with rows and
/// columns as in hype::grid_spec (row r grows with +y, to the ego's left; column c with +x, ahead).
///
/// Channels of X (input_layout defaults: history_steps = 10, so T_pose = 11; 26 channels in all):
///
/// | channels            | default | content                                                            |
/// |---------------------|---------|--------------------------------------------------------------------|
/// | 0 .. T_pose-1       | 0 .. 10 | ego box at steps t-10 .. t (oldest first; channel 10 is the current step), binary |
/// | T_pose .. 2T_pose-1 | 11 .. 21| other agents' boxes at steps t-10 .. t (oldest first), binary       |
/// | 2 T_pose            | 22      | drivable area: 1 where the center is inside some lane polygon       |
/// | 2 T_pose + 1        | 23      | lane direction, cos of the lane heading in the ego frame (0 off-road) |
/// | 2 T_pose + 2        | 24      | lane direction, sin of the lane heading in the ego frame (0 off-road) |
/// | 2 T_pose + 3        | 25      | lane markings: 1 on drawn lane bounds (see build_static_world)      |
///
/// Channels of E (default future_steps = 30): channel i (0-based) holds the ego box at future step
/// i + 1 of the proposal (binary), i.e. 0.1 s .. 3.0 s at 10 Hz.
///
/// All boxes are in the ego frame of the current step t (the frame of planning_case::ego_frame). The
/// builders first zero the channels they own (only what was written since the last clear, see
/// raster_tensor) and then draw, so each can be called again every planning cycle without a separate
/// clear, and calling them in any order gives the same tensor.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/types.hpp"
#include "hype/grid/grid_stack.hpp"
#include "hype/raster/rasterize.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

/// Channel counts and offsets of the raster inputs, and the grid they are drawn on. The defaults are
/// the paper's: a 400 x 400 grid of 0.25 m centered on the ego, 10 past steps plus the current one
/// (T_pose = 11), 30 future steps (T_future = 30), D_static = 4.
struct input_layout {
    grid_spec grid{};          ///< the ego-centric grid of every channel
    int history_steps = 10;    ///< past steps in P besides the current one (T_pose = history_steps + 1)
    int future_steps = 30;     ///< proposal steps in E (T_future)
    double marking_width = 0.25;  ///< m, width of a drawn lane bound (one cell at 0.25 m)

    /// Number of static-world channels (drivable, direction cos, direction sin, markings).
    static constexpr int static_channels = 4;

    /// T_pose: the steps of the pose history, t - history_steps .. t.
    [[nodiscard]] constexpr int pose_steps() const noexcept { return history_steps + 1; }
    /// Channel of the ego box at step t - age (age 0 = current step, age history_steps = oldest).
    [[nodiscard]] constexpr int ego_channel(int age) const noexcept { return history_steps - age; }
    /// Channel of the other agents' boxes at step t - age.
    [[nodiscard]] constexpr int others_channel(int age) const noexcept { return pose_steps() + history_steps - age; }
    /// First channel of the static world S.
    [[nodiscard]] constexpr int static_offset() const noexcept { return 2 * pose_steps(); }
    [[nodiscard]] constexpr int drivable_channel() const noexcept { return static_offset(); }
    [[nodiscard]] constexpr int direction_cos_channel() const noexcept { return static_offset() + 1; }
    [[nodiscard]] constexpr int direction_sin_channel() const noexcept { return static_offset() + 2; }
    [[nodiscard]] constexpr int marking_channel() const noexcept { return static_offset() + 3; }
    /// Channels of X = [P | S]: 2 T_pose + D_static.
    [[nodiscard]] constexpr int input_channels() const noexcept { return static_offset() + static_channels; }
    /// Channels of E: T_future.
    [[nodiscard]] constexpr int proposal_channels() const noexcept { return future_steps; }
    /// Channel of E holding future step `step` (1 .. future_steps).
    [[nodiscard]] constexpr int proposal_channel(int step) const noexcept { return step - 1; }

    /// Throws hype::invalid_argument unless the layout is usable.
    void validate() const {
        grid.validate();
        if (history_steps < 0 || history_steps > 1000)
            throw invalid_argument("input_layout: history_steps must be in [0, 1000], got " +
                                   std::to_string(history_steps));
        if (future_steps < 1 || future_steps > 1000)
            throw invalid_argument("input_layout: future_steps must be in [1, 1000], got " + std::to_string(future_steps));
        require_positive(marking_width, "input_layout.marking_width");
    }

    friend bool operator==(const input_layout&, const input_layout&) = default;
};

static_assert(input_layout{}.input_channels() == 26 && input_layout{}.proposal_channels() == 30);

/// An owning stack of channels, channel-major [channel][row][col] in one contiguous float array: a
/// grid_stack whose layers are the channels (numbered from 0), so clear() zeroes only what was written
/// since the last clear (zeroing a whole 56 x 400 x 400 stack would cost milliseconds per planning
/// cycle, while a cycle writes a small part of it).
///
/// Writes through write_span() and writes reported with mark_written() are tracked span by span;
/// mutable_channel() and mutable_data() mark whole channels as written; the const accessors mark nothing.
class raster_tensor {
public:
    raster_tensor() = default;
    /// `channels` zeroed grids of `grid`. Throws hype::invalid_argument for a bad grid or count.
    raster_tensor(int channels, const grid_spec& grid) { reset(channels, grid); }

    /// Resizes to `channels` grids of `grid` and zeroes everything (keeps the capacity).
    void reset(int channels, const grid_spec& grid) {
        if (channels < 1 || channels > 100000)
            throw invalid_argument("raster_tensor: channels must be in [1, 100000], got " + std::to_string(channels));
        s_.reset(static_cast<std::size_t>(channels), grid);
    }

    [[nodiscard]] int channels() const noexcept { return static_cast<int>(s_.layers()); }
    [[nodiscard]] const grid_spec& grid() const noexcept { return s_.grid(); }
    [[nodiscard]] int rows() const noexcept { return s_.grid().rows; }
    [[nodiscard]] int cols() const noexcept { return s_.grid().cols; }
    /// Columns [first, last) of row r of channel k that may hold written cells (first >= last: none; the
    /// other cells are 0); unchecked: k and r must lie inside the tensor.
    [[nodiscard]] std::pair<int, int> written_columns(int k, int r) const noexcept {
        return s_.written_columns(static_cast<std::size_t>(k), r);
    }
    /// Total number of floats, channels * rows * cols.
    [[nodiscard]] std::size_t size() const noexcept { return s_.size(); }
    [[nodiscard]] bool empty() const noexcept { return s_.empty(); }
    /// Floats per channel, rows * cols.
    [[nodiscard]] std::size_t channel_size() const noexcept { return s_.layer_size(); }
    /// The channels as a read-only stack view.
    [[nodiscard]] grid_stack_view view() const noexcept { return s_.view(); }

    /// The whole tensor, CHW.
    [[nodiscard]] std::span<const float> data() const noexcept { return s_.data(); }
    /// One channel, row-major H x W.
    [[nodiscard]] std::span<const float> channel(int k) const {
        check_channel(k);
        return s_.layer(static_cast<std::size_t>(k));
    }
    /// Element (k, r, c), unchecked.
    [[nodiscard]] float at(int k, int r, int c) const noexcept { return s_.at(static_cast<std::size_t>(k), r, c); }

    /// Mutable access to the whole tensor; marks every channel as fully written.
    [[nodiscard]] std::span<float> mutable_data() noexcept { return s_.mutable_data(); }
    /// Mutable access to one channel; marks it as fully written.
    [[nodiscard]] std::span<float> mutable_channel(int k) {
        check_channel(k);
        return s_.mutable_layer(static_cast<std::size_t>(k));
    }
    /// Pointer to channel k (unchecked) that marks nothing: report what you write with mark_written().
    [[nodiscard]] float* raw_channel(int k) noexcept { return s_.raw_layer(static_cast<std::size_t>(k)); }

    /// Records that cells [c0, c1) of row r of channel k were written. Out-of-range rows are ignored and
    /// columns are clamped to the grid; k must be a valid channel (unchecked).
    void mark_written(int k, int r, int c0, int c1) noexcept { s_.mark_written(static_cast<std::size_t>(k), r, c0, c1); }

    /// Writes `value` with `op` into cells [c0, c1) of row r of channel k and records it. Throws
    /// hype::invalid_argument if the channel, row or columns are out of range.
    void write_span(int k, int r, int c0, int c1, float value, raster_op op = raster_op::assign) {
        check_channel(k);
        if (r < 0 || r >= rows() || c0 < 0 || c1 > cols() || c0 > c1)
            throw invalid_argument("raster_tensor::write_span: row " + std::to_string(r) + ", columns [" +
                                   std::to_string(c0) + ", " + std::to_string(c1) + ") are outside the grid");
        if (c0 == c1) return;
        detail::write_run(raw_channel(k) + grid().index(r, c0), c1 - c0, value, op);
        mark_written(k, r, c0, c1);
    }

    /// Rows [first, last) of channel k written since its last clear (first >= last: none).
    [[nodiscard]] std::pair<int, int> written_rows(int k) const {
        check_channel(k);
        return s_.written_rows(static_cast<std::size_t>(k));
    }
    /// Number of cells the next clear() will zero (the tracked extent, at least every cell written).
    [[nodiscard]] std::size_t tracked_cells() const noexcept { return s_.written_cells(); }

    /// Zeroes every cell written since the last clear (or reset), and only those.
    void clear() noexcept { s_.clear(); }
    /// Zeroes the written cells of channels [first, first + count). Throws if the range is invalid.
    void clear_channels(int first, int count) {
        if (first < 0 || count < 0 || first + count > channels())
            throw invalid_argument("raster_tensor::clear_channels: channels [" + std::to_string(first) + ", " +
                                   std::to_string(first + count) + ") are outside [0, " + std::to_string(channels()) + ")");
        s_.clear_layers(static_cast<std::size_t>(first), static_cast<std::size_t>(count));
    }

private:
    void check_channel(int k) const {
        if (k < 0 || k >= channels())
            throw invalid_argument("raster_tensor: channel " + std::to_string(k) + " is outside [0, " +
                                   std::to_string(channels()) + ")");
    }
    grid_stack s_;
};

/// A tensor shaped for X = [P | S] of the layout (zeroed).
[[nodiscard]] inline raster_tensor make_input_tensor(const input_layout& layout) {
    layout.validate();
    return raster_tensor(layout.input_channels(), layout.grid);
}
/// A tensor shaped for E of the layout (zeroed).
[[nodiscard]] inline raster_tensor make_proposal_tensor(const input_layout& layout) {
    layout.validate();
    return raster_tensor(layout.proposal_channels(), layout.grid);
}

/// True for the markings that are painted lines (dashed, solid, broad dashed, broad solid).
[[nodiscard]] constexpr bool is_painted(line_marking m) noexcept {
    return m == line_marking::dashed || m == line_marking::solid || m == line_marking::broad_dashed ||
           m == line_marking::broad_solid;
}

/// Reusable buffers of the builders: with the same workspace, the builders allocate nothing once it has
/// grown to the largest scene seen. The overloads without a workspace use one per thread. Its members
/// are implementation details.
struct raster_workspace {
    scanline_scratch scan;
    std::vector<vec2> left, right;  ///< the current lane's bounds in the ego frame
    std::vector<float> dir_cos, dir_sin;  ///< per centerline segment, in the ego frame
};

namespace detail {

[[nodiscard]] inline raster_workspace& thread_workspace() {
    thread_local raster_workspace w;
    return w;
}

inline void check_tensor(const raster_tensor& t, int channels, const input_layout& layout, const char* what) {
    if (t.channels() != channels || !(t.grid() == layout.grid))
        throw invalid_argument(std::string(what) + ": the tensor has " + std::to_string(t.channels()) + " channels of " +
                               std::to_string(t.rows()) + " x " + std::to_string(t.cols()) + ", the layout needs " +
                               std::to_string(channels) + " of " + std::to_string(layout.grid.rows) + " x " +
                               std::to_string(layout.grid.cols) + " (or another grid)");
}

/// Draws a closed box into channel k of the tensor with value 1 and records it.
inline void draw_box_channel(raster_tensor& t, int k, const pose2& center, double length, double width) {
    const grid_spec& g = t.grid();
    float* img = t.raw_channel(k);
    for_each_box_span(g, center, length, width, [&](int r, int c0, int c1) {
        std::fill_n(img + g.index(r, c0), c1 - c0, 1.0f);
        t.mark_written(k, r, c0, c1);
    });
}

inline void check_state(const agent& a, const agent_state& s) {
    if (!s.pose().is_finite())
        throw invalid_argument("raster inputs: agent " + std::to_string(a.id) + " has a NaN or infinite pose at step " +
                               std::to_string(s.step));
}

inline void check_size(const agent& a) {
    if (!(std::isfinite(a.length) && a.length >= 0.0 && std::isfinite(a.width) && a.width >= 0.0))
        throw invalid_argument("raster inputs: agent " + std::to_string(a.id) + " has a NaN or negative size");
}

}  // namespace detail

/// Draws the pose history P of a planning case into channels [0, 2 T_pose) of `x` (shaped for X of the
/// layout: layout.input_channels() channels of layout.grid), after zeroing them.
///
/// - Ego channels (layout.ego_channel(age)): the ego's box (c.ego_agent()'s length x width) at its
///   states c.history[size - 1 - age], i.e. the case's own history, so that a simulated ego is drawn
///   where it actually was. Ages beyond the history are left empty.
/// - Other-agent channels (layout.others_channel(age)): the boxes of the agents in c.others (those
///   present at the current step) at their recorded states of step c.step - age; an agent absent at a
///   step is not drawn there.
///
/// Every box is transformed into the ego frame of the current step (c.ego_frame), drawn closed with
/// value 1 (see for_each_box_span), and clipped to the grid; states are box centers. Throws
/// hype::invalid_argument if the case has no scene or history, the tensor does not match the layout, an
/// agent's pose is NaN or its size is NaN or negative.
inline void build_pose_history(const planning_case& c, const input_layout& layout, raster_tensor& x) {
    layout.validate();
    detail::check_tensor(x, layout.input_channels(), layout, "build_pose_history");
    if (c.source == nullptr || c.ego >= c.source->agents.size())
        throw invalid_argument("build_pose_history: the planning case has no scene or its ego index is out of range");
    if (c.history.empty()) throw invalid_argument("build_pose_history: the planning case has no history");
    x.clear_channels(0, 2 * layout.pose_steps());
    const frame2& f = c.ego_frame;
    const agent& ego = c.ego_agent();
    detail::check_size(ego);
    const int n_hist = static_cast<int>(c.history.size());
    for (int age = 0; age <= layout.history_steps && age < n_hist; ++age) {
        const agent_state& s = c.history[static_cast<std::size_t>(n_hist - 1 - age)];
        detail::check_state(ego, s);
        detail::draw_box_channel(x, layout.ego_channel(age), f.to_local(s.pose()), ego.length, ego.width);
    }
    for (std::size_t i : c.others) {
        if (i >= c.source->agents.size())
            throw invalid_argument("build_pose_history: an index in planning_case::others is out of range");
        const agent& a = c.source->agents[i];
        detail::check_size(a);
        for (int age = 0; age <= layout.history_steps; ++age) {
            const agent_state* s = a.state_at(c.step - age);
            if (s == nullptr) continue;
            detail::check_state(a, *s);
            detail::draw_box_channel(x, layout.others_channel(age), f.to_local(s->pose()), a.length, a.width);
        }
    }
}

/// Draws the static world S of `map`, seen from `ego_frame` (world -> ego), into channels
/// [2 T_pose, 2 T_pose + 4) of `x` (shaped for X of the layout), after zeroing them.
///
/// Only lanes whose bounding box (hype::lane::box, widened by half the marking width) intersects the
/// grid's area in the world are drawn. For each, in map order, with the lane polygon transformed into
/// the ego frame:
/// - drivable: 1 on the cells whose center is inside the lane polygon (for_each_lane_span: even-odd,
///   half-open edges), so the channel is the union of the lane polygons.
/// - direction (cos, sin): the unit direction, in the ego frame, of the centerline segment i of the
///   quad (left[i], left[i+1], right[i+1], right[i]) holding the cell (a zero-length segment takes the
///   direction of the nearest non-degenerate one). Where lanes overlap (intersections, merges), the
///   cell takes the direction closest to the ego's heading, i.e. the largest cos; on ties, the lane
///   drawn first (lower index in the map). Cells off the drivable area hold (0, 0); drivable cells
///   hold a unit vector (to float precision).
/// - markings: 1 within marking_width / 2 of every drawn lane bound (round joins and caps). A bound is
///   drawn if the lane has no neighbour on that side (a road edge), or if its marking is a painted line
///   (is_painted: dashed, solid, broad dashed, broad solid). CommonRoad 2018b files carry no markings
///   (line_marking::unknown), so there only the road edges are drawn; bounds between neighbouring lanes
///   with no or unknown marking are not drawn.
///
/// Throws hype::invalid_argument if the tensor does not match the layout.
inline void build_static_world(const lane_map& map, const frame2& ego_frame, const input_layout& layout,
                               raster_tensor& x, raster_workspace& ws) {
    layout.validate();
    detail::check_tensor(x, layout.input_channels(), layout, "build_static_world");
    const int k_drv = layout.drivable_channel(), k_cos = layout.direction_cos_channel(),
              k_sin = layout.direction_sin_channel(), k_mark = layout.marking_channel();
    x.clear_channels(layout.static_offset(), input_layout::static_channels);
    const grid_spec& g = layout.grid;
    // The grid's area in the world, widened so that markings just off the grid's edge are not culled.
    aabb area;
    for (const vec2& corner : {vec2{g.x_min, g.y_min}, vec2{g.x_max(), g.y_min}, vec2{g.x_max(), g.y_max()},
                               vec2{g.x_min, g.y_max()}})
        area.extend(ego_frame.to_world(corner));
    const vec2 pad = vec2::Constant(0.5 * layout.marking_width + g.resolution);
    area.min -= pad;
    area.max += pad;
    float* drv = x.raw_channel(k_drv);
    float* dcos = x.raw_channel(k_cos);
    float* dsin = x.raw_channel(k_sin);
    float* mark = x.raw_channel(k_mark);
    for (const lane& l : map.lanes()) {
        if (l.box.empty() || !l.box.intersects(area)) continue;
        const std::size_t n = l.left.size();
        ws.left.resize(n);
        ws.right.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            ws.left[i] = ego_frame.to_local(l.left[i]);
            ws.right[i] = ego_frame.to_local(l.right[i]);
        }
        // Per-segment directions of the centerline (the mean of the bounds) in the ego frame.
        ws.dir_cos.assign(n - 1, 0.0f);
        ws.dir_sin.assign(n - 1, 0.0f);
        int last_valid = -1;
        for (std::size_t i = 0; i + 1 < n; ++i) {
            const vec2 d = 0.5 * ((ws.left[i + 1] + ws.right[i + 1]) - (ws.left[i] + ws.right[i]));
            const double len = d.norm();
            if (len > 1e-9) {
                ws.dir_cos[i] = static_cast<float>(d.x() / len);
                ws.dir_sin[i] = static_cast<float>(d.y() / len);
                // Fill the degenerate segments since the previous valid one: before the first valid
                // segment they take its direction, between two valid ones the nearer one's.
                for (int j = last_valid + 1; j < static_cast<int>(i); ++j) {
                    const bool take_this = last_valid < 0 || (static_cast<int>(i) - j) <= (j - last_valid);
                    const auto src = take_this ? i : static_cast<std::size_t>(last_valid);
                    ws.dir_cos[static_cast<std::size_t>(j)] = ws.dir_cos[src];
                    ws.dir_sin[static_cast<std::size_t>(j)] = ws.dir_sin[src];
                }
                last_valid = static_cast<int>(i);
            }
        }
        if (last_valid < 0) {  // the whole centerline is a point: fall back to the left bound's chord, or +x
            const vec2 d = ws.left.back() - ws.left.front();
            const double len = d.norm();
            const float cx = len > 1e-9 ? static_cast<float>(d.x() / len) : 1.0f;
            const float sy = len > 1e-9 ? static_cast<float>(d.y() / len) : 0.0f;
            std::fill(ws.dir_cos.begin(), ws.dir_cos.end(), cx);
            std::fill(ws.dir_sin.begin(), ws.dir_sin.end(), sy);
        } else {
            for (std::size_t j = static_cast<std::size_t>(last_valid) + 1; j + 1 < n; ++j) {
                ws.dir_cos[j] = ws.dir_cos[static_cast<std::size_t>(last_valid)];
                ws.dir_sin[j] = ws.dir_sin[static_cast<std::size_t>(last_valid)];
            }
        }
        for_each_lane_span(
            g, ws.left, ws.right,
            [&](int r, int c0, int c1, std::size_t seg) {
                const float cs = ws.dir_cos[seg], sn = ws.dir_sin[seg];
                const std::size_t base = g.index(r, 0);
                float* pd = drv + base;
                float* pc = dcos + base;
                float* ps = dsin + base;
                for (int col = c0; col < c1; ++col) {  // branch-free, so that it vectorizes
                    const bool take = pd[col] == 0.0f || cs > pc[col];
                    pc[col] = take ? cs : pc[col];
                    ps[col] = take ? sn : ps[col];
                    pd[col] = 1.0f;
                }
                x.mark_written(k_drv, r, c0, c1);
                x.mark_written(k_cos, r, c0, c1);
                x.mark_written(k_sin, r, c0, c1);
            },
            ws.scan);
        auto draw_bound = [&](const std::vector<vec2>& bound) {
            for_each_polyline_span_overlapping(g, bound, layout.marking_width, [&](int r, int c0, int c1) {
                std::fill_n(mark + g.index(r, c0), c1 - c0, 1.0f);
                x.mark_written(k_mark, r, c0, c1);
            });
        };
        if (!l.left_neighbor.exists() || is_painted(l.left_marking)) draw_bound(ws.left);
        if (!l.right_neighbor.exists() || is_painted(l.right_marking)) draw_bound(ws.right);
    }
}

/// build_static_world with this thread's workspace.
inline void build_static_world(const lane_map& map, const frame2& ego_frame, const input_layout& layout,
                               raster_tensor& x) {
    build_static_world(map, ego_frame, layout, x, detail::thread_workspace());
}

/// Draws the ego future proposal E into `e` (shaped for E of the layout: layout.proposal_channels()
/// channels of layout.grid), after zeroing it: channel i holds the closed box of `length` x `width` (m)
/// centered at poses_ego_frame[i], the proposal's pose at future step i + 1 in the ego frame of the
/// current step (box centers; for a rear-axle reference use hype::vehicle_footprint::center first).
///
/// Throws hype::invalid_argument if the number of poses is not layout.future_steps, a pose is NaN or
/// infinite, a size is not positive and finite, or the tensor does not match the layout.
inline void build_ego_proposal(std::span<const pose2> poses_ego_frame, double length, double width,
                               const input_layout& layout, raster_tensor& e) {
    layout.validate();
    detail::check_tensor(e, layout.proposal_channels(), layout, "build_ego_proposal");
    if (poses_ego_frame.size() != static_cast<std::size_t>(layout.future_steps))
        throw invalid_argument("build_ego_proposal: " + std::to_string(poses_ego_frame.size()) +
                               " poses given, the layout has " + std::to_string(layout.future_steps) + " future steps");
    require_positive(length, "build_ego_proposal: length");
    require_positive(width, "build_ego_proposal: width");
    e.clear();
    for (int i = 0; i < layout.future_steps; ++i)
        detail::draw_box_channel(e, layout.proposal_channel(i + 1), poses_ego_frame[static_cast<std::size_t>(i)],
                                 length, width);
}

/// The input X of one planning case: build_pose_history and build_static_world of the case's map, in
/// its ego frame. Throws as they do.
inline void build_input(const planning_case& c, const input_layout& layout, raster_tensor& x, raster_workspace& ws) {
    if (c.source == nullptr) throw invalid_argument("build_input: the planning case has no scene");
    build_pose_history(c, layout, x);
    build_static_world(c.source->map, c.ego_frame, layout, x, ws);
}

/// build_input with this thread's workspace.
inline void build_input(const planning_case& c, const input_layout& layout, raster_tensor& x) {
    build_input(c, layout, x, detail::thread_workspace());
}

}  // namespace hype
