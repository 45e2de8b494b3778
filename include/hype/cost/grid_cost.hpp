#pragma once
/// \file
/// HYPE's grid-based convolutional cost and its cost-volume policies.
///
///     C(tau) = max_t  sum_{x,y} W_ego(x, y) * (alpha O^t(x, y) + beta D^t(x, y))
///
/// with the ego-shaped kernel W_ego placed at the ego's pose and heading at step t.
///
/// Definitions used here (all policies compute the same quantity):
///  - W_ego has weight 1/N on each of the N cells whose centers lie inside the ego's oriented box
///    (hype::for_each_box_row) and 0 elsewhere: it sums to 1, so the occupancy term is the mean
///    occupancy under the vehicle, independent of the grid resolution and of where the box sits within
///    a cell (a fixed weight res^2 / area would make a uniform field's cost jitter by several percent
///    as the cell count changes with the sub-cell position). Cells off the grid count in N.
///  - O^t is the occupancy probability at future step t (t = 1..T) from an occupancy_view.
///  - D^t(x, y) = (x - p_t.x)^2 + (y - p_t.y)^2, in m^2, where p_t is the box center of the guiding
///    proposal at step t (the "deviation map"). Its kernel sum is the squared distance between the
///    ego's and the proposal's box centers plus the box's own second moment (length^2 + width^2) / 12,
///    which is therefore the minimum of the deviation term, reached when following the proposal.
///  - Off-grid rule: a cell outside the grid has occupancy `outside_occupancy` (default 0: the grid
///    has no prediction there); D is analytic and defined everywhere. No policy reads outside the grid.
///  - Options beyond the paper (all off by default here; hype's planner preset sets the first and the
///    third): the weighted deviation term of a step is bounded by `deviation_cap`; an optional
///    drivable-area term adds `off_road_weight` times the share of the box's four corners on
///    non-drivable cells of a mask bound with set_drivable_area; an optional contact term adds
///    `contact_weight` times the largest occupancy over the cells whose centers lie in the box shrunk by
///    `contact_inset` on each side (the vehicle's own box when the footprint carries a safety margin):
///    under a margin, a plan that touches another road user and one that passes it closely cost almost
///    the same mean occupancy, and this term tells them apart. The aggregation over time
///    (max, plus an optional mean) is the search's (hype::mcts_config::mean_weight); a cost volume gives
///    the cost of one step.
///
/// Policies (both satisfy CostVolume<P, ego_state>; any type with .x, .y, .heading works as a state):
///  - exact_grid_cost: the reference. Computes the exact cell set of the box row by row, sums O cell
///    by cell (float partial sums within a row, double across rows) and D per row in closed form.
///  - fast_grid_cost: the footprint's cells from precomputed patterns (heading bins x sub-cell
///    offsets), the occupancy sum per row from blocked prefix sums built lazily, the deviation sum in
///    closed form from the pattern's moments; cost O(rows of the footprint), no trigonometry. The pose
///    quantization moves boundary cells, so it agrees with exact_grid_cost within a stated tolerance
///    (see the tests). Not safe for concurrent calls on one object (the lazy cache is mutable); use
///    one cost volume per search thread.

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <ranges>
#include <span>
#include <string>
#include <vector>

#include "hype/core/concepts.hpp"
#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/grid.hpp"
#include "hype/core/types.hpp"
#include "hype/cost/footprint.hpp"
#include "hype/grid/occupancy.hpp"

namespace hype {

/// Weights and geometry of the HYPE grid cost.
struct grid_cost_config {
    double alpha = 100.0;          ///< weight of the occupancy term (mean occupancy under the ego)
    double beta = 0.1;             ///< weight of the deviation term, 1/m^2
    vehicle_footprint footprint{};  ///< the ego's box
    float outside_occupancy = 0.0f; ///< occupancy of cells outside the grid, in [0, 1]
    /// Upper bound of the weighted deviation term of one step (infinity: the paper's unbounded term). A
    /// bound keeps a large deviation, such as braking to a stop behind a proposal that drives on, cheaper
    /// than a likely collision.
    double deviation_cap = std::numeric_limits<double>::infinity();
    /// Weight of the drivable-area term: off_road_weight times the share of the box's four corners that
    /// lie on cells outside the drivable area (see set_drivable_area). 0: the paper's cost, no such term.
    double off_road_weight = 0.0;
    /// Weight of the contact term: contact_weight times the largest occupancy over the cells whose centers
    /// lie in the footprint shrunk by contact_inset on each side (the fast policy: its quantized pose's
    /// cells, as for the occupancy term). 0: no such term (the paper's cost).
    double contact_weight = 0.0;
    /// m removed from each side of the footprint for the contact term (e.g. the planner's footprint
    /// margin, so that the term samples the vehicle's own box). Must leave a box at least 0.1 m long and wide.
    double contact_inset = 0.0;

    void validate() const {
        require_non_negative(alpha, "grid_cost_config.alpha");
        require_non_negative(beta, "grid_cost_config.beta");
        footprint.validate();
        require(outside_occupancy >= 0.0f && outside_occupancy <= 1.0f,
                "grid_cost_config.outside_occupancy must be in [0, 1]");
        require(!std::isnan(deviation_cap) && deviation_cap >= 0.0,
                "grid_cost_config.deviation_cap must be >= 0 (infinity: no cap)");
        require_non_negative(off_road_weight, "grid_cost_config.off_road_weight");
        require_non_negative(contact_weight, "grid_cost_config.contact_weight");
        require_non_negative(contact_inset, "grid_cost_config.contact_inset");
        require(footprint.length - 2.0 * contact_inset >= 0.1 && footprint.width - 2.0 * contact_inset >= 0.1,
                "grid_cost_config.contact_inset must leave a box at least 0.1 m long and wide");
    }
};

/// The terms of a footprint cost, each already weighted (occupancy: alpha * ..., deviation: beta * ...,
/// off-road: off_road_weight * ..., 0 unless a drivable-area mask is bound; contact: contact_weight * ...).
struct cost_terms {
    double occupancy = 0.0;
    double deviation = 0.0;
    double off_road = 0.0;
    double contact = 0.0;
    [[nodiscard]] double total() const noexcept { return occupancy + deviation + off_road + contact; }
};

namespace detail {

/// State shared by the grid cost policies: the occupancy volume, the reference (proposal) centers and
/// the parameters.
class grid_cost_base {
public:
    explicit grid_cost_base(const grid_cost_config& p) : p_(p) {
        p_.validate();
        second_moment_ =
            (p_.footprint.length * p_.footprint.length + p_.footprint.width * p_.footprint.width) / 12.0;
    }

    [[nodiscard]] const grid_cost_config& config() const noexcept { return p_; }
    [[nodiscard]] const occupancy_view& occupancy() const noexcept { return occ_; }

    /// Replaces the parameters (validated), keeping the buffers. Bind the occupancy again afterwards.
    void set_config(const grid_cost_config& p) {
        p.validate();
        p_ = p;
        second_moment_ =
            (p_.footprint.length * p_.footprint.length + p_.footprint.width * p_.footprint.width) / 12.0;
        occ_ = {};
    }
    /// Steps covered: limited by the occupancy volume and by the reference (which needs T + 1 states).
    [[nodiscard]] std::size_t steps() const noexcept {
        return ref_.empty() ? 0 : std::min(occ_.steps(), ref_.size() - 1);
    }
    /// The smallest possible deviation term, beta (length^2 + width^2) / 12 (following the proposal).
    [[nodiscard]] double minimum_deviation_term() const noexcept { return p_.beta * second_moment_; }

    /// The guiding proposal: `reference[t]` is its state at step t (reference[0] = now), so a horizon of
    /// T steps needs T + 1 states. Only positions and headings are used (box centers are derived with
    /// the footprint's center offset). Reuses the buffer's capacity.
    /// Any contiguous range of planar states (a std::vector, a std::span, an array).
    template <std::ranges::contiguous_range R>
        requires PlanarState<std::ranges::range_value_t<R>>
    void set_reference(const R& reference) {
        const std::size_t n = static_cast<std::size_t>(std::ranges::size(reference));
        const auto* states = std::ranges::data(reference);
        ref_.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            const auto& s = states[i];
            if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.heading))
                throw invalid_argument("grid cost: reference state " + std::to_string(i) + " is NaN or infinite");
            const pose2 c = p_.footprint.center({s.x, s.y, s.heading});
            ref_[i] = {c.x, c.y};
        }
    }

protected:
    void set_occupancy_base(const occupancy_view& occ) {
        occ.grid().validate();
        require(occ.data() != nullptr || occ.steps() == 0, "grid cost: occupancy data is null");
        // A box at least 1.5 cells wide always covers a cell center, whatever its pose.
        require(std::min(p_.footprint.length, p_.footprint.width) >= 1.5 * occ.grid().resolution,
                "grid cost: the footprint must be at least 1.5 cells long and wide");
        occ_ = occ;
    }

    // The largest occupancy of step t over row `r`, columns [c0, c1) (cells off the grid read
    // outside_occupancy); `m` is the running maximum.
    [[nodiscard]] float row_max(const float* slab, int r, int c0, int c1, float m) const noexcept {
        const grid_spec& g = occ_.grid();
        if (r < 0 || r >= g.rows) return c1 > c0 ? std::max(m, p_.outside_occupancy) : m;
        const int lo = std::max(c0, 0), hi = std::min(c1, g.cols);
        if (lo > c0 || hi < c1) m = std::max(m, p_.outside_occupancy);
        const float* row = slab + g.index(r, 0);
        float a[4] = {m, m, m, m};
        int c = lo;
        for (; c + 4 <= hi; c += 4)
            for (int l = 0; l < 4; ++l) a[l] = std::max(a[l], row[c + l]);
        for (; c < hi; ++c) a[0] = std::max(a[0], row[c]);
        return std::max(std::max(a[0], a[1]), std::max(a[2], a[3]));
    }

    /// The contact box's inset from the footprint, m, when the contact term of `p` is on (else -1): the
    /// inner box a fast policy's footprint table must hold.
    [[nodiscard]] static double contact_table_inset(const grid_cost_config& p) noexcept {
        return p.contact_weight > 0.0 ? p.contact_inset : -1.0;
    }
    [[nodiscard]] double contact_table_inset() const noexcept { return contact_table_inset(p_); }

    [[nodiscard]] double capped(double deviation_term) const noexcept { return std::min(deviation_term, p_.deviation_cap); }

    // off_road_weight x the share of the box corners on non-drivable cells of the mask (corners off the
    // grid count as drivable: the grid has no map there); 0 without a mask.
    [[nodiscard]] double off_road_term(const pose2& center) const noexcept {
        if (drivable_.empty() || p_.off_road_weight == 0.0) return 0.0;
        const grid_spec& g = drivable_grid_;
        const auto corners = box_corners(center, p_.footprint.length, p_.footprint.width);
        int off = 0;
        for (const vec2& q : corners) {
            if (!g.contains_point(q.x(), q.y())) continue;
            off += drivable_[g.index(g.row_of(q.y()), g.col_of(q.x()))] < 0.5f ? 1 : 0;
        }
        return p_.off_road_weight * 0.25 * off;
    }

    void check_step(std::size_t t) const {
        if (t < 1 || t > steps()) [[unlikely]]
            bad_step(t);
    }
    [[noreturn, gnu::noinline, gnu::cold]] void bad_step(std::size_t t) const {
        throw invalid_argument("grid cost: step " + std::to_string(t) + " outside [1, " + std::to_string(steps()) + "]");
    }

    struct point {
        double x, y;
    };
    grid_cost_config p_;
    occupancy_view occ_{};
    std::vector<point> ref_;
    double second_moment_ = 0.0;
    std::span<const float> drivable_{};
    grid_spec drivable_grid_{};

public:
    /// Binds a drivable-area mask for the off-road term: one value per cell of `grid` (row-major, >= 0.5
    /// drivable), not copied (it must outlive the uses of this object). An empty span unbinds it.
    void set_drivable_area(std::span<const float> mask, const grid_spec& grid) {
        if (!mask.empty()) {
            grid.validate();
            if (mask.size() != grid.cells())
                throw invalid_argument("grid cost: the drivable-area mask has " + std::to_string(mask.size()) +
                                       " cells, the grid " + std::to_string(grid.cells()));
        }
        drivable_ = mask;
        drivable_grid_ = grid;
    }
};

}  // namespace detail

/// Exact reference policy: sums alpha O + beta D over every cell under the footprint.
class exact_grid_cost : public detail::grid_cost_base {
public:
    explicit exact_grid_cost(const grid_cost_config& p = {}) : grid_cost_base(p) {}

    /// Binds an occupancy volume (not copied: it must outlive the uses of this object).
    void set_occupancy(const occupancy_view& occ) { set_occupancy_base(occ); }

    /// Both weighted terms of the cost of placing the ego at reference pose `pose` at step t (1-based).
    [[nodiscard]] cost_terms footprint_terms(const pose2& pose, std::size_t t) const {
        check_step(t);
        const grid_spec& g = occ_.grid();
        const pose2 c = p_.footprint.center(pose);
        const point ref = ref_[t];
        const float* slab = occ_.data() + (t - 1) * g.cells();
        double occ_sum = 0.0, dev_sum = 0.0;
        int cells = 0;
        const double outside = p_.outside_occupancy;
        const double res = g.resolution;
        for_each_box_row(g, c, p_.footprint.length, p_.footprint.width, [&](int r, int c0, int c1) {
            cells += c1 - c0;
            // Deviation over the row's cells x_c = x_{c0} + k res, k = 0..n-1: sum of (x_c - ref.x)^2 + dy^2,
            // summed in closed form (the same sum, without the loop).
            const double dy = g.row_center(r) - ref.y;
            const double a = g.col_center(c0) - ref.x;
            const double n = c1 - c0;
            dev_sum += n * (a * a + dy * dy) + a * res * n * (n - 1.0) +
                       res * res * (n - 1.0) * n * (2.0 * n - 1.0) * (1.0 / 6.0);
            // Occupancy, cell by cell over the in-grid part; off-grid cells count as `outside`.
            if (r < 0 || r >= g.rows) {
                occ_sum += n * outside;
                return;
            }
            const int lo = std::max(c0, 0), hi = std::min(c1, g.cols);
            if (hi > lo) {
                const float* row = slab + g.index(r, lo);
                const int m = hi - lo;
                float o[4] = {0.0f, 0.0f, 0.0f, 0.0f};
                int j = 0;
                for (; j + 4 <= m; j += 4)
                    for (int l = 0; l < 4; ++l) o[l] += row[j + l];
                for (; j < m; ++j) o[0] += row[j];
                occ_sum += static_cast<double>((o[0] + o[1]) + (o[2] + o[3])) + (n - m) * outside;
            } else {
                occ_sum += n * outside;
            }
        });
        const double w = 1.0 / std::max(cells, 1);
        double contact = 0.0;
        if (p_.contact_weight > 0.0) {  // the largest occupancy over the cells of the contact box
            float m = 0.0f;
            for_each_box_row(g, c, p_.footprint.length - 2.0 * p_.contact_inset, p_.footprint.width - 2.0 * p_.contact_inset,
                             [&](int r, int c0, int c1) { m = row_max(slab, r, c0, c1, m); });
            contact = p_.contact_weight * static_cast<double>(m);
        }
        return {p_.alpha * w * occ_sum, capped(p_.beta * w * dev_sum), off_road_term(c), contact};
    }

    [[nodiscard]] double footprint_cost(const pose2& pose, std::size_t t) const { return footprint_terms(pose, t).total(); }

    /// CostVolume: cost of state `s` at step t.
    template <PlanarState State>
    [[nodiscard]] double step_cost(const State& s, std::size_t t) const {
        return footprint_cost({s.x, s.y, s.heading}, t);
    }
};

/// Fast policy: precomputed footprint patterns, blocked row prefix sums and a closed-form deviation.
///
///  - The footprint's cell set comes from a footprint_table (heading bins x sub-cell offsets), so a pose
///    costs no trigonometry and no per-row geometry; the table is built when the first occupancy volume
///    is bound (a few ms) and shared by copies of the object.
///  - Each grid row of each step is cut into blocks of `block` = 32 columns; a block's inclusive prefix
///    sums are built the first time a footprint touches it (32 additions), so a search pays only for the
///    part of the volume it explores. Validity is tagged with an epoch that set_occupancy advances, so
///    re-binding a volume costs nothing per cell.
///  - Tiles of 8 x 8 cells remember (lazily, per step) whether they hold any occupancy; a footprint inside the grid whose bounding box touches only empty tiles
///    skips the row sums (exactly: its occupancy term is 0). Most of a road scene is empty, so most
///    evaluations take this path.
///  - The deviation sum follows from the pattern's moments about its center: with the pattern's cells
///    moved rigidly to the true box center b, sum |c - p|^2 = s2 + 2 (b - p) . (sx, sy) + n |b - p|^2,
///    which is continuous in the pose (no jumps at quantization boundaries).
/// The only approximation is the pose quantization (center within res / 8, heading within 0.7 degrees
/// by default), which can move cells on the footprint's boundary in or out.
class fast_grid_cost : public detail::grid_cost_base {
public:
    static constexpr int block = 32;
    static constexpr int log2_block = 5;
    static constexpr int tile = 8;  ///< side of the occupancy-emptiness tiles, cells
    static constexpr int log2_tile = 3;

    explicit fast_grid_cost(const grid_cost_config& p = {}, int heading_bins = 256, int subcells = 4)
        : grid_cost_base(p), heading_bins_(heading_bins), subcells_(subcells) {
        require(heading_bins >= 4 && heading_bins <= 4096 && (heading_bins & (heading_bins - 1)) == 0,
                "fast_grid_cost: heading_bins must be a power of two in [4, 4096]");
        require(subcells >= 1 && subcells <= 16 && (subcells & (subcells - 1)) == 0,
                "fast_grid_cost: subcells must be a power of two in [1, 16]");
    }

    /// Uses `table` (for example one built by another cost volume) if it fits this volume's footprint;
    /// the table depends only on the footprint, the resolution and the quantization, so cost volumes can
    /// share one. Returns whether it was taken.
    bool use_table(std::shared_ptr<const footprint_table> table) {
        if (!table || table->length() != p_.footprint.length || table->width() != p_.footprint.width ||
            table->heading_bins() != heading_bins_ || table->subcells() != subcells_ ||
            table->inner_inset() != contact_table_inset())
            return false;
        table_ = std::move(table);
        return true;
    }
    /// The footprint table in use (null before the first set_occupancy).
    [[nodiscard]] const std::shared_ptr<const footprint_table>& table() const noexcept { return table_; }

    /// Replaces the parameters, keeping the buffers; a new footprint drops the table (rebuilt by the next
    /// set_occupancy unless use_table provides one).
    void set_config(const grid_cost_config& p) {
        const bool same_box = p.footprint.length == p_.footprint.length && p.footprint.width == p_.footprint.width &&
                              contact_table_inset(p) == contact_table_inset();
        grid_cost_base::set_config(p);
        if (!same_box) table_.reset();
    }

    /// Binds an occupancy volume (not copied: it must outlive the uses of this object) and invalidates
    /// the prefix cache. The cache buffers are
    /// (re)allocated only when the volume is larger than any seen before, and the footprint table only
    /// when the resolution changes.
    void set_occupancy(const occupancy_view& occ) {
        set_occupancy_base(occ);
        if (!table_ || table_->resolution() != occ.grid().resolution || table_->length() != p_.footprint.length ||
            table_->width() != p_.footprint.width || table_->inner_inset() != contact_table_inset())
            table_ = std::make_shared<const footprint_table>(p_.footprint.length, p_.footprint.width,
                                                             occ.grid().resolution, heading_bins_, subcells_,
                                                             contact_table_inset());
        blocks_per_row_ = (occ.grid().cols + block - 1) / block;
        const std::size_t nblocks =
            occ.steps() * static_cast<std::size_t>(occ.grid().rows) * static_cast<std::size_t>(blocks_per_row_);
        if (prefix_.size() < nblocks * block) prefix_.resize(nblocks * block);
        if (epoch_of_.size() < nblocks) epoch_of_.resize(nblocks, 0);
        tiles_x_ = (occ.grid().cols + tile - 1) / tile;
        tiles_y_ = (occ.grid().rows + tile - 1) / tile;
        const std::size_t ntiles = occ.steps() * static_cast<std::size_t>(tiles_x_) * static_cast<std::size_t>(tiles_y_);
        if (tile_tag_.size() < ntiles) tile_tag_.resize(ntiles, 0);
        if (++epoch_ >= (1u << 31)) {  // wrapped around: really clear the tags once every 2^31 bindings
            std::fill(epoch_of_.begin(), epoch_of_.end(), 0u);
            std::fill(tile_tag_.begin(), tile_tag_.end(), 0u);
            epoch_ = 1;
        }
    }

    [[nodiscard]] cost_terms footprint_terms(const pose2& pose, std::size_t t) const {
        check_step(t);
        const grid_spec& g = occ_.grid();
        const pose2 center = p_.footprint.center(pose);
        const footprint_table::lookup lk = table_->find(g, center);
        const footprint_table::pattern& pat = *lk.pat;
        const point ref = ref_[t];
        const double outside = p_.outside_occupancy;
        // The center's pattern, moved rigidly from the quantized center to the true one: continuous in the pose.
        const double dx = center.x - ref.x, dy = center.y - ref.y;
        const double dev_sum = pat.s2 + 2.0 * (dx * pat.sx + dy * pat.sy) + pat.n * (dx * dx + dy * dy);
        const double w = 1.0 / std::max(pat.n, 1.0);
        // Fast path: a footprint that lies inside the grid over tiles without any occupancy has no occupancy term.
        // (The contact box's cells are a subset of the footprint's: its term is 0 there too.)
        if (inside_and_empty(t, lk.row + pat.dr_min, lk.row + pat.dr_max, lk.col + pat.dc_min, lk.col + pat.dc_max))
            return {0.0, capped(p_.beta * w * dev_sum), off_road_term(center), 0.0};
        // Locals, so that the compiler need not reload members after the cache writes below.
        const int rows = g.rows, cols = g.cols;
        const std::size_t bpr = static_cast<std::size_t>(blocks_per_row_);
        const std::size_t row_key0 = (t - 1) * static_cast<std::size_t>(rows);
        const std::uint32_t epoch = epoch_;
        const float* const prefix = prefix_.data();
        const std::uint32_t* const tags = epoch_of_.data();
        const int arow = lk.row, acol = lk.col;
        float occ_sum = 0.0f;
        int off_grid = 0;
        const footprint_table::span* sp = table_->spans() + pat.first;
        const footprint_table::span* const sp_end = sp + pat.count;
        for (; sp != sp_end; ++sp) {
            const int r = arow + sp->dr;
            const int c0 = acol + sp->c0, c1 = acol + sp->c1;
            if (static_cast<unsigned>(r) >= static_cast<unsigned>(rows)) {
                off_grid += c1 - c0;
                continue;
            }
            const int lo = std::max(c0, 0), hi = std::min(c1, cols);
            if (hi <= lo) {
                off_grid += c1 - c0;
                continue;
            }
            off_grid += (c1 - c0) - (hi - lo);
            const int last = hi - 1;
            const int b0 = lo >> log2_block;
            const std::size_t key = (row_key0 + static_cast<std::size_t>(r)) * bpr + static_cast<std::size_t>(b0);
            if (tags[key] != epoch) build_block(key);
            const float* p = prefix + key * block;
            const int from = lo & (block - 1);
            const float head = from > 0 ? p[from - 1] : 0.0f;
            const int b1 = last >> log2_block;
            if (b1 == b0) {  // within one block
                occ_sum += p[last & (block - 1)] - head;
            } else if (b1 == b0 + 1) {  // across two blocks (a footprint row is shorter than a block)
                if (tags[key + 1] != epoch) build_block(key + 1);
                occ_sum += (p[block - 1] - head) + p[block + (last & (block - 1))];
            } else {
                occ_sum += multi_block_sum(key, p, head, b0, last);
            }
        }
        const double occ_total = static_cast<double>(occ_sum) + off_grid * outside;
        double contact = 0.0;
        // The contact term: the largest occupancy over the contact box's cells, a subset of the footprint's
        // (so 0 when the footprint holds no occupancy at all).
        if (p_.contact_weight > 0.0 && pat.inner_count > 0 && occ_total > 0.0) {
            const float* slab = occ_.data() + (t - 1) * g.cells();
            float m = 0.0f;
            const footprint_table::span* ip = table_->spans() + pat.inner_first;
            for (const footprint_table::span* const ip_end = ip + pat.inner_count; ip != ip_end; ++ip)
                m = row_max(slab, arow + ip->dr, acol + ip->c0, acol + ip->c1, m);
            contact = p_.contact_weight * static_cast<double>(m);
        }
        return {p_.alpha * w * occ_total, capped(p_.beta * w * dev_sum), off_road_term(center), contact};
    }

    [[nodiscard]] double footprint_cost(const pose2& pose, std::size_t t) const { return footprint_terms(pose, t).total(); }

    template <PlanarState State>
    [[nodiscard]] double step_cost(const State& s, std::size_t t) const {
        return footprint_cost({s.x, s.y, s.heading}, t);
    }

    /// Number of prefix blocks built since the last set_occupancy (for diagnostics).
    [[nodiscard]] std::size_t blocks_built() const noexcept {
        return static_cast<std::size_t>(std::count(epoch_of_.begin(), epoch_of_.end(), epoch_));
    }

private:
    // Sum of the occupancy of (global) row `row` over columns [lo, hi), 0 <= lo < hi <= cols.
    // Sum over a row range that crosses blocks: from the first block's `head` offset to column `last`.
    [[gnu::noinline]] float multi_block_sum(std::size_t key0, const float* p0, float head, int b0, int last) const {
        float sum = p0[block - 1] - head;
        const int b1 = last >> log2_block;
        for (int b = b0 + 1; b <= b1; ++b) {
            const std::size_t key = key0 + static_cast<std::size_t>(b - b0);
            if (epoch_of_[key] != epoch_) build_block(key);
            const float* p = prefix_.data() + key * block;
            sum += (b == b1) ? p[last & (block - 1)] : p[block - 1];
        }
        return sum;
    }

    // True if rows r0..r1 and columns c0..c1 (inclusive) lie inside the grid and every tile they touch
    // has zero occupancy at step t. Tile emptiness is computed lazily and tagged with the epoch:
    // tag == 2 * epoch means empty, 2 * epoch + 1 means occupied.
    bool inside_and_empty(std::size_t t, int r0, int r1, int c0, int c1) const {
        const grid_spec& g = occ_.grid();
        if (r0 < 0 || c0 < 0 || r1 >= g.rows || c1 >= g.cols) return false;
        const std::size_t tx_n = static_cast<std::size_t>(tiles_x_);
        const std::size_t base = (t - 1) * static_cast<std::size_t>(tiles_y_) * tx_n;
        const std::uint32_t empty = 2u * epoch_;
        const std::uint32_t* tags = tile_tag_.data();
        const int tx0 = c0 >> log2_tile, tx1 = c1 >> log2_tile;
        for (int ty = r0 >> log2_tile; ty <= (r1 >> log2_tile); ++ty) {
            const std::size_t row_key = base + static_cast<std::size_t>(ty) * tx_n;
            for (int tx = tx0; tx <= tx1; ++tx) {
                const std::size_t key = row_key + static_cast<std::size_t>(tx);
                std::uint32_t tag = tags[key];
                if ((tag >> 1) != epoch_) tag = scan_tile(key, t, ty, tx);
                if (tag != empty) return false;
            }
        }
        return true;
    }

    [[gnu::noinline]] std::uint32_t scan_tile(std::size_t key, std::size_t t, int ty, int tx) const {
        const grid_spec& g = occ_.grid();
        const float* slab = occ_.data() + (t - 1) * g.cells();
        const int r_end = std::min(g.rows, (ty + 1) * tile), c_end = std::min(g.cols, (tx + 1) * tile);
        float total = 0.0f;  // occupancies are >= 0: the sum is 0 only if all of them are 0
        for (int r = ty * tile; r < r_end; ++r) {
            const float* row = slab + g.index(r, 0);
            for (int c = tx * tile; c < c_end; ++c) total += row[c];
        }
        const std::uint32_t tag = 2u * epoch_ + (total != 0.0f ? 1u : 0u);
        tile_tag_[key] = tag;
        return tag;
    }

    // Builds the inclusive prefix sums of cache block `key` (= global row * blocks_per_row + block).
    [[gnu::noinline]] void build_block(std::size_t key) const {
        const grid_spec& g = occ_.grid();
        const std::size_t bpr = static_cast<std::size_t>(blocks_per_row_);
        const std::size_t row = key / bpr;
        const int c0 = static_cast<int>(key % bpr) * block;
        const int n = std::min(block, g.cols - c0);
        const float* src = occ_.data() + row * static_cast<std::size_t>(g.cols) + static_cast<std::size_t>(c0);
        float* p = prefix_.data() + key * block;
        float acc = 0.0f;
        for (int k = 0; k < n; ++k) {
            acc += src[k];
            p[k] = acc;
        }
        epoch_of_[key] = epoch_;
    }

    int heading_bins_ = 256;
    int subcells_ = 4;
    std::shared_ptr<const footprint_table> table_;
    int blocks_per_row_ = 0;
    int tiles_x_ = 0, tiles_y_ = 0;
    std::uint32_t epoch_ = 0;  // < 2^31 so that tile tags 2 * epoch + bit fit in 32 bits
    mutable std::vector<float> prefix_;
    mutable std::vector<std::uint32_t> epoch_of_;
    mutable std::vector<std::uint32_t> tile_tag_;
};

/// A cost policy the planner can drive (hype::planner's `Cost`): a cost volume over ego states, built
/// from grid_cost_config, whose parameters, occupancy and reference can be replaced every cycle.
template <class C>
concept GridCostPolicy =
    CostVolume<C, ego_state> && std::constructible_from<C, const grid_cost_config&> &&
    requires(C& c, const C& cc, const grid_cost_config& p, const occupancy_view& occ, const std::vector<ego_state>& ref) {
        { cc.config() } -> std::convertible_to<const grid_cost_config&>;
        c.set_config(p);
        c.set_occupancy(occ);
        c.set_reference(ref);
    };

static_assert(GridCostPolicy<exact_grid_cost> && GridCostPolicy<fast_grid_cost>);

}  // namespace hype
