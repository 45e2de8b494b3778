#pragma once
/// \file
/// Pictures of a simulated episode (issue 12): an animated SVG that plays in a browser (Firefox,
/// Chromium; SMIL, no scripts) and a still of one step, for docs.
///
/// What they show: the lanes near the ego's path (hype::viz::draw_lanes on an svg_canvas), the traffic's
/// boxes, the ego's box, the plan of each step (shown during its step; needs
/// simulation_config::record_plans), the expert (the logged ego: its trace and its box), a clock and a
/// caption (scene, ego id, method, traffic mode, score). The still adds the path the ego drove up to its step.
///
/// The animation has one frame per history step, shown for dt / speed seconds of wall-clock time; every
/// animated attribute changes in discrete steps (calcMode="discrete") on the same frame times, so all
/// layers stay in step, and the whole loops forever (the last frame stays for end_pause_s first).
///
/// Layout of the document (what tests and tools can rely on): the boxes and lines are in a group with
/// id "world" whose transform maps world metres (y up) to pixels, and their coordinates are world metres
/// rounded to 0.01 m (headings in degrees rounded to 0.1). The ego is the group "ego" moved by
/// <animateTransform id="ego-move"> (translate, one value and one key time per step) and
/// <animateTransform id="ego-turn"> (rotate); each traffic vehicle is a group of class "traffic" with
/// the attribute data-id; each plan a polyline of class "plan" with data-step; the clock a group "clock"
/// of one text per step ("t = 1.2 s", seconds since the episode's start).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <numbers>
#include <ostream>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/core/geometry.hpp"
#include "hype/core/types.hpp"
#include "hype/eval/closed_loop.hpp"
#include "hype/scene/agent.hpp"
#include "hype/scene/lane_map.hpp"
#include "hype/sim/simulator.hpp"
#include "hype/viz/svg.hpp"

namespace hype::sim {

/// The most history steps an episode picture accepts.
inline constexpr std::size_t max_animation_steps = 10000;
/// The most distinct traffic vehicles an episode picture accepts.
inline constexpr std::size_t max_animation_vehicles = 5000;
/// The most traffic boxes (summed over the steps) plus plan points an episode picture accepts.
inline constexpr std::size_t max_animation_samples = 2'000'000;

/// How an episode is drawn.
struct animation_options {
    double pixels_per_meter = 6.0;  ///< scale, unless the picture would exceed max_size_px
    double max_size_px = 1600.0;    ///< the longer side of the picture at most this (the scale shrinks to fit)
    double min_width_px = 480.0;    ///< the view widens to at least this (at most max_size_px), room for the caption
    double margin_m = 30.0;         ///< m of view around the ego's path (its boxes) on every side
    double speed = 1.0;             ///< playback speed: 1 plays in real time, 2 twice as fast
    double end_pause_s = 1.0;       ///< wall-clock s the last frame stays before the loop starts again
    std::string scene;              ///< the scene's name for the caption (empty: left out)
    bool lanes = true;              ///< draw the lanes near the view
    bool expert_trace = true;       ///< draw the expert's (the logged ego's) path over the episode
    bool expert_box = true;         ///< draw the expert's box at each step (an outline)
    bool plans = true;              ///< draw the plan of each step (when the episode has them)
    bool legend = true;             ///< a legend along the bottom
    /// Draw every traffic vehicle of the history; false: only those whose box comes into the view.
    bool all_traffic = false;

    /// Throws hype::invalid_argument naming the first field out of its range.
    void validate() const {
        auto in = [](double v, double lo, double hi, const char* what) {
            if (!(std::isfinite(v) && v >= lo && v <= hi))
                throw invalid_argument(std::string("animation_options.") + what + " must be in [" + std::to_string(lo) + ", " +
                                       std::to_string(hi) + "], got " + std::to_string(v));
        };
        in(pixels_per_meter, 0.01, 1000.0, "pixels_per_meter");
        in(max_size_px, 64.0, 100000.0, "max_size_px");
        in(min_width_px, 0.0, 100000.0, "min_width_px");
        in(margin_m, 0.0, 10000.0, "margin_m");
        in(speed, 0.01, 1000.0, "speed");
        in(end_pause_s, 0.0, 3600.0, "end_pause_s");
    }
};

/// Where an episode picture lies: the world rectangle it shows, its scale and its size in pixels.
struct animation_layout {
    aabb view;                      ///< world metres
    double pixels_per_meter = 1.0;  ///< the scale used
    double width_px = 0.0, height_px = 0.0;
};

/// The layout of the pictures of history `h`: the box of the ego's boxes over the episode grown by
/// margin_m on every side, at pixels_per_meter or less so that the longer side fits max_size_px, and
/// widened evenly to min_width_px (at most max_size_px) where it is narrower.
/// Throws hype::invalid_argument on bad options or an empty history.
[[nodiscard]] inline animation_layout animation_layout_of(const closed_loop_history& h, const animation_options& o = {}) {
    o.validate();
    if (h.ego.empty()) throw invalid_argument("episode picture: empty history (no ego pose)");
    animation_layout lay;
    const double r = 0.5 * std::hypot(h.ego_length, h.ego_width);
    for (const pose2& p : h.ego) {
        lay.view.extend({p.x - r - o.margin_m, p.y - r - o.margin_m});
        lay.view.extend({p.x + r + o.margin_m, p.y + r + o.margin_m});
    }
    const double ex = lay.view.max.x() - lay.view.min.x(), ey = lay.view.max.y() - lay.view.min.y();
    lay.pixels_per_meter = std::min(o.pixels_per_meter, o.max_size_px / std::max(ex, ey));
    const double min_width_m = std::min(o.min_width_px, o.max_size_px) / lay.pixels_per_meter;
    if (ex < min_width_m) {
        lay.view.min.x() -= 0.5 * (min_width_m - ex);
        lay.view.max.x() += 0.5 * (min_width_m - ex);
    }
    lay.width_px = (lay.view.max.x() - lay.view.min.x()) * lay.pixels_per_meter;
    lay.height_px = ey * lay.pixels_per_meter;
    return lay;
}

namespace animation_detail {

/// v with at most `decimals` decimals, trailing zeros dropped ("12.3", "-0.05", "7").
[[nodiscard]] inline std::string anim_num(double v, int decimals = 2) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    std::string s = buf;
    if (s.find('.') != std::string::npos) {
        while (s.back() == '0') s.pop_back();
        if (s.back() == '.') s.pop_back();
    }
    if (s == "-0") s = "0";
    return s;
}

/// One traffic vehicle over the episode: the frames it is in and its pose at each.
struct animation_track {
    agent_class cls = agent_class::car;
    double length = 0.0, width = 0.0;
    std::vector<std::size_t> frames;  ///< increasing
    std::vector<pose2> poses;         ///< one per frame
    bool drawn = false;               ///< whether the picture shows it (set by the writer)
};

/// Throws hype::invalid_argument unless the episode can be drawn (see write_episode_animation); returns
/// its traffic per vehicle id.
[[nodiscard]] inline std::map<std::int64_t, animation_track> checked_animation_tracks(const episode_result& r) {
    const closed_loop_history& h = r.history;
    const std::size_t n = h.ego.size();
    if (n == 0) throw invalid_argument("episode picture: empty history (no ego pose)");
    if (n > max_animation_steps)
        throw invalid_argument("episode picture: the history has " + std::to_string(n) + " steps, at most " +
                               std::to_string(max_animation_steps) + " are drawn");
    hype::require_positive(h.dt, "episode picture: history.dt");
    hype::require_positive(h.ego_length, "episode picture: history.ego_length");
    hype::require_positive(h.ego_width, "episode picture: history.ego_width");
    if (h.traffic.size() != n)
        throw invalid_argument("episode picture: history.traffic has " + std::to_string(h.traffic.size()) +
                               " steps, history.ego " + std::to_string(n));
    if (!h.expert.empty() && h.expert.size() != n)
        throw invalid_argument("episode picture: history.expert has " + std::to_string(h.expert.size()) +
                               " steps, history.ego " + std::to_string(n));
    if (!r.plans.empty() && r.plans.size() != n - 1)
        throw invalid_argument("episode picture: plans has " + std::to_string(r.plans.size()) +
                               " entries, expected one per simulated step (" + std::to_string(n - 1) + ")");
    std::size_t samples = 0;
    for (std::size_t k = 0; k < n; ++k) {
        if (!h.ego[k].is_finite())
            throw invalid_argument("episode picture: the ego pose at step " + std::to_string(k) + " is NaN or infinite");
        if (!h.expert.empty() && !h.expert[k].is_finite())
            throw invalid_argument("episode picture: the expert pose at step " + std::to_string(k) + " is NaN or infinite");
    }
    for (std::size_t k = 0; k < r.plans.size(); ++k) {
        samples += r.plans[k].size();
        for (const pose2& p : r.plans[k])
            if (!p.is_finite())
                throw invalid_argument("episode picture: the plan of step " + std::to_string(k) + " has a NaN or infinite pose");
    }
    std::map<std::int64_t, animation_track> tracks;
    for (std::size_t k = 0; k < n; ++k) {
        samples += h.traffic[k].size();
        if (samples > max_animation_samples)
            throw invalid_argument("episode picture: more than " + std::to_string(max_animation_samples) +
                                   " traffic boxes and plan points");
        for (const closed_loop_agent& a : h.traffic[k]) {
            if (!a.pose.is_finite() || !(std::isfinite(a.length) && a.length > 0.0) || !(std::isfinite(a.width) && a.width > 0.0))
                throw invalid_argument("episode picture: traffic vehicle " + std::to_string(a.id) + " at step " + std::to_string(k) +
                                       " has a NaN or infinite pose or a non-positive box");
            auto [it, fresh] = tracks.try_emplace(a.id);
            animation_track& t = it->second;
            if (fresh) {
                if (tracks.size() > max_animation_vehicles)
                    throw invalid_argument("episode picture: more than " + std::to_string(max_animation_vehicles) + " traffic vehicles");
                t.cls = a.cls;
                t.length = a.length;
                t.width = a.width;
            } else if (t.frames.back() == k) {
                throw invalid_argument("episode picture: traffic vehicle " + std::to_string(a.id) + " appears twice at step " +
                                       std::to_string(k));
            }
            t.frames.push_back(k);
            t.poses.push_back(a.pose);
        }
    }
    return tracks;
}

/// Writes the picture of an episode: animated (`still` < 0) or frozen at step `still`.
class episode_svg_writer {
public:
    /// Checks the options and the episode (throws hype::invalid_argument); `map`, `r` must outlive the writer.
    episode_svg_writer(const lane_map& map, const episode_result& r, const animation_options& o, long long still)
        : map_(map), r_(r), h_(r.history), o_(o), still_(still) {
        o_.validate();
        tracks_ = checked_animation_tracks(r_);
        n_ = h_.ego.size();
        if (still_ >= 0 && static_cast<std::size_t>(still_) >= n_)
            throw invalid_argument("episode still: step " + std::to_string(still_) + " is outside the history's steps [0, " +
                                   std::to_string(n_ - 1) + "]");
        lay_ = animation_layout_of(h_, o_);
        m_ = 1.0 / lay_.pixels_per_meter;  // one pixel in metres
        const double frame = h_.dt / o_.speed;
        duration_ = static_cast<double>(n_ - 1) * frame + std::max(frame, o_.end_pause_s);
        key_times_.reserve(n_);
        for (std::size_t k = 0; k < n_; ++k) key_times_.push_back(anim_num(static_cast<double>(k) * frame / duration_, 6));
        for (auto& entry : tracks_) {
            animation_track& t = entry.second;  // (a plain reference: a lambda cannot capture a structured binding in C++20)
            auto seen = [&](const pose2& p) { return o_.all_traffic || in_view(p, t.length, t.width); };
            if (animated()) {
                t.drawn = std::any_of(t.poses.begin(), t.poses.end(), seen);
            } else {
                const auto it = std::find(t.frames.begin(), t.frames.end(), step());
                t.drawn = it != t.frames.end() && seen(t.poses[static_cast<std::size_t>(it - t.frames.begin())]);
            }
        }
    }

    /// The whole document.
    [[nodiscard]] std::string str() {
        s_.str("");
        header();
        lanes();
        s_ << "<g id=\"world\" transform=\"matrix(" << anim_num(lay_.pixels_per_meter, 6) << " 0 0 " << anim_num(-lay_.pixels_per_meter, 6)
           << " " << anim_num(-lay_.view.min.x() * lay_.pixels_per_meter) << " " << anim_num(lay_.view.max.y() * lay_.pixels_per_meter)
           << ")\" stroke-linejoin=\"round\">\n";
        expert_trace();
        driven_path();
        plans();
        traffic();
        expert_box();
        ego();
        s_ << "</g>\n";
        overlays();
        s_ << "</svg>\n";
        return s_.str();
    }

private:
    [[nodiscard]] bool animated() const noexcept { return still_ < 0; }
    [[nodiscard]] std::size_t step() const noexcept { return static_cast<std::size_t>(still_); }
    [[nodiscard]] std::string px(double pixels) const { return anim_num(pixels * m_, 3); }  // a width in pixels, in metres
    static std::string xy(const pose2& p) { return anim_num(p.x) + "," + anim_num(p.y); }
    static std::string deg(const pose2& p) { return anim_num(p.heading * 180.0 / std::numbers::pi, 1); }
    static std::string place(const pose2& p) { return "translate(" + xy(p) + ") rotate(" + deg(p) + ")"; }
    [[nodiscard]] std::string timing() const {
        return "dur=\"" + anim_num(duration_, 3) + "s\" repeatCount=\"indefinite\"";
    }

    // The id of the shape in <defs> of a box of this size.
    std::string box_id(double length, double width) {
        const std::string key = anim_num(length) + "x" + anim_num(width);
        auto it = boxes_.find(key);
        if (it == boxes_.end()) it = boxes_.emplace(key, "b" + std::to_string(boxes_.size())).first;
        return it->second;
    }

    void header() {
        s_ << "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" width=\"" << lay_.width_px
           << "\" height=\"" << lay_.height_px << "\" viewBox=\"0 0 " << lay_.width_px << " " << lay_.height_px << "\">\n";
        s_ << "<title>" << viz::xml_escape(caption()) << "</title>\n";
        // The box shapes (metres, heading along +x, a tick from the center to the front).
        std::vector<std::pair<double, double>> sizes{{h_.ego_length, h_.ego_width}};
        for (const auto& [id, t] : tracks_)
            if (t.drawn) sizes.emplace_back(t.length, t.width);
        s_ << "<defs>\n";
        for (const auto& [l, w] : sizes) {
            const std::size_t before = boxes_.size();
            const std::string id = box_id(l, w);
            if (boxes_.size() == before) continue;
            s_ << "<g id=\"" << id << "\"><rect x=\"" << anim_num(-0.5 * l) << "\" y=\"" << anim_num(-0.5 * w) << "\" width=\""
               << anim_num(l) << "\" height=\"" << anim_num(w) << "\"/><path d=\"M0,0H" << anim_num(0.5 * l) << "\" fill=\"none\"/></g>\n";
        }
        s_ << "</defs>\n";
    }

    void lanes() {
        viz::svg_canvas canvas(lay_.view, lay_.pixels_per_meter);
        if (o_.lanes) viz::draw_lanes(canvas, map_, frame2{});
        s_ << "<g id=\"lanes\">\n" << canvas.str() << "</g>\n";
    }

    static std::string points(const std::vector<pose2>& poses, std::size_t count) {
        std::string o;
        for (std::size_t i = 0; i < count && i < poses.size(); ++i) {
            if (i) o += ' ';
            o += xy(poses[i]);
        }
        return o;
    }

    void expert_trace() {
        if (!o_.expert_trace || h_.expert.empty()) return;
        s_ << "<polyline id=\"expert-trace\" points=\"" << points(h_.expert, n_) << "\" fill=\"none\" stroke=\"#2ca02c\" stroke-width=\""
           << px(1.5) << "\" stroke-dasharray=\"" << px(6) << "," << px(4) << "\"/>\n";
    }

    void driven_path() {
        if (animated()) return;
        s_ << "<polyline id=\"driven\" points=\"" << points(h_.ego, step() + 1) << "\" fill=\"none\" stroke=\"#8a6a00\" stroke-width=\""
           << px(2) << "\"/>\n";
    }

    // The visibility animation of something shown on frames [from, to) only (to <= n_).
    std::string shown_during(std::size_t from, std::size_t to) const {
        std::string values, times;
        auto add = [&](const char* v, std::size_t k) {
            if (!values.empty()) {
                values += ';';
                times += ';';
            }
            values += v;
            times += key_times_[k];
        };
        add(from == 0 ? "visible" : "hidden", 0);
        if (from > 0) add("visible", from);
        if (to < n_) add("hidden", to);
        return "<animate attributeName=\"visibility\" calcMode=\"discrete\" values=\"" + values + "\" keyTimes=\"" + times + "\" " +
               timing() + "/>";
    }

    void plans() {
        if (!o_.plans || r_.plans.empty()) return;
        s_ << "<g id=\"plans\" fill=\"none\" stroke=\"#d62728\" stroke-width=\"" << px(2) << "\">\n";
        for (std::size_t k = 0; k < r_.plans.size(); ++k) {
            if (!animated() && k != step()) continue;
            s_ << "<polyline class=\"plan\" data-step=\"" << k << "\" points=\"" << points(r_.plans[k], r_.plans[k].size()) << "\"";
            if (animated()) {
                s_ << " visibility=\"" << (k == 0 ? "visible" : "hidden") << "\">" << shown_during(k, k + 1) << "</polyline>\n";
            } else {
                s_ << "/>\n";
            }
        }
        s_ << "</g>\n";
    }

    // Whether a box at p comes into the view.
    [[nodiscard]] bool in_view(const pose2& p, double length, double width) const noexcept {
        const double r = 0.5 * std::hypot(length, width);
        return p.x + r >= lay_.view.min.x() && p.x - r <= lay_.view.max.x() && p.y + r >= lay_.view.min.y() && p.y - r <= lay_.view.max.y();
    }

    static const char* fill_of(agent_class c) noexcept {
        switch (c) {
            case agent_class::truck:
            case agent_class::bus: return "fill=\"#5576c4\" stroke=\"#15306e\"";
            case agent_class::motorcycle:
            case agent_class::bicycle: return "fill=\"#a078d0\" stroke=\"#4b2a7a\"";
            case agent_class::pedestrian: return "fill=\"#5fbf7f\" stroke=\"#1f6f3f\"";
            default: return "fill=\"#6f8fd8\" stroke=\"#1f3f88\"";
        }
    }

    // The two transform animations (translate, then rotate added to it) of poses over frames `frames`
    // (increasing; the first value holds from time 0), and the pose before the first frame.
    std::string motion(const std::vector<std::size_t>& frames, const std::vector<pose2>& poses, const char* id = nullptr) const {
        std::string moves, turns, times;
        for (std::size_t i = 0; i < frames.size(); ++i) {
            if (i) {
                moves += ';';
                turns += ';';
                times += ';';
            }
            moves += xy(poses[i]);
            turns += deg(poses[i]);
            times += i == 0 ? std::string("0") : key_times_[frames[i]];
        }
        const std::string common = "attributeName=\"transform\" calcMode=\"discrete\" keyTimes=\"" + times + "\" " + timing();
        const std::string idm = id ? std::string(" id=\"") + id + "-move\"" : "", idt = id ? std::string(" id=\"") + id + "-turn\"" : "";
        return "<animateTransform" + idm + " type=\"translate\" values=\"" + moves + "\" " + common + "/><animateTransform" + idt +
               " type=\"rotate\" additive=\"sum\" values=\"" + turns + "\" " + common + "/>";
    }

    void traffic() {
        s_ << "<g id=\"traffic\" stroke-width=\"" << px(1) << "\" opacity=\"0.9\">\n";
        for (const auto& [id, t] : tracks_) {
            if (!t.drawn) continue;
            const std::string use = "<use xlink:href=\"#" + box_id(t.length, t.width) + "\"/>";
            const std::string head = "<g class=\"traffic\" data-id=\"" + std::to_string(id) + "\" data-class=\"" +
                                     std::string(hype::to_string(t.cls)) + "\" " + fill_of(t.cls);
            if (!animated()) {
                const auto it = std::find(t.frames.begin(), t.frames.end(), step());
                const pose2& p = t.poses[static_cast<std::size_t>(it - t.frames.begin())];
                s_ << head << " transform=\"" << place(p) << "\">" << use << "</g>\n";
                continue;
            }
            // Every frame from the first to the last (a gap keeps the pose before it, hidden).
            std::vector<std::size_t> frames;
            std::vector<pose2> poses;
            std::string values, times;
            bool shown = t.frames.front() == 0;
            values = shown ? "visible" : "hidden";
            times = "0";
            for (std::size_t i = 0, k = t.frames.front(); k <= t.frames.back(); ++k) {
                const bool here = t.frames[i] == k;
                frames.push_back(k);
                poses.push_back(t.poses[here ? i : i - 1]);
                if (here) ++i;
                if (here != shown && k > 0) {
                    values += here ? ";visible" : ";hidden";
                    times += ";" + key_times_[k];
                    shown = here;
                }
            }
            if (t.frames.back() + 1 < n_) {
                values += ";hidden";
                times += ";" + key_times_[t.frames.back() + 1];
            }
            s_ << head << " transform=\"" << place(poses.front()) << "\"" << (t.frames.front() == 0 ? "" : " visibility=\"hidden\"") << ">";
            if (values != "visible")
                s_ << "<animate attributeName=\"visibility\" calcMode=\"discrete\" values=\"" << values << "\" keyTimes=\"" << times
                   << "\" " << timing() << "/>";
            if (frames.size() > 1) s_ << motion(frames, poses);
            s_ << use << "</g>\n";
        }
        s_ << "</g>\n";
    }

    void expert_box() {
        if (!o_.expert_box || h_.expert.empty()) return;
        s_ << "<g id=\"expert-box\" fill=\"none\" stroke=\"#2ca02c\" stroke-width=\"" << px(1.5) << "\" stroke-dasharray=\"" << px(4) << ","
           << px(3) << "\" transform=\"" << place(animated() ? h_.expert.front() : h_.expert[step()]) << "\">";
        if (animated()) s_ << motion(all_frames(), h_.expert, "expert");
        s_ << "<use xlink:href=\"#" << box_id(h_.ego_length, h_.ego_width) << "\"/></g>\n";
    }

    void ego() {
        s_ << "<g id=\"ego\" fill=\"#f2c230\" stroke=\"#8a6a00\" stroke-width=\"" << px(1.5) << "\" transform=\""
           << place(animated() ? h_.ego.front() : h_.ego[step()]) << "\">";
        if (animated()) s_ << motion(all_frames(), h_.ego, "ego");
        s_ << "<use xlink:href=\"#" << box_id(h_.ego_length, h_.ego_width) << "\"/></g>\n";
    }

    [[nodiscard]] std::vector<std::size_t> all_frames() const {
        std::vector<std::size_t> f(n_);
        for (std::size_t k = 0; k < n_; ++k) f[k] = k;
        return f;
    }

    [[nodiscard]] std::string caption() const {
        std::string c;
        if (!o_.scene.empty()) c += o_.scene + " | ";
        c += "ego " + std::to_string(r_.ego_id) + " | " + (r_.method.empty() ? std::string("?") : r_.method) + " | ";
        c += r_.mode == traffic_mode::reactive ? "reactive | " : "non-reactive | ";
        char score[32];
        std::snprintf(score, sizeof score, "score %.3f", r_.report.score);
        c += r_.failed ? "failed: " + r_.error : std::string(score);
        return c;
    }

    [[nodiscard]] std::string clock(std::size_t k) const {
        const double tenths = h_.dt * 10.0;
        const int decimals = std::abs(tenths - std::round(tenths)) < 1e-9 ? 1 : 2;
        char buf[64];
        std::snprintf(buf, sizeof buf, "t = %.*f s", decimals, static_cast<double>(k) * h_.dt);
        return buf;
    }

    void overlays() {
        const double w = lay_.width_px, hgt = lay_.height_px;
        // About 0.6 em a character in a sans-serif font: smaller where the caption would not fit.
        const double font = std::clamp((w - 16.0) / (0.6 * static_cast<double>(std::max<std::size_t>(1, caption().size()))), 7.0, 13.0);
        s_ << "<g id=\"caption\" font-family=\"sans-serif\" font-size=\"" << anim_num(font, 1) << "\">"
           << "<rect x=\"0\" y=\"0\" width=\"" << anim_num(w) << "\" height=\"40\" fill=\"#ffffff\" opacity=\"0.8\"/>"
           << "<text x=\"8\" y=\"16\" fill=\"#000000\">" << viz::xml_escape(caption()) << "</text></g>\n";
        s_ << "<g id=\"clock\" font-family=\"sans-serif\" font-size=\"13\" font-weight=\"bold\" fill=\"#000000\" "
              "transform=\"translate(8,34)\">\n";
        if (animated()) {
            for (std::size_t k = 0; k < n_; ++k)
                s_ << "<text" << (k == 0 ? "" : " visibility=\"hidden\"") << ">" << clock(k) << shown_during(k, k + 1) << "</text>\n";
        } else {
            s_ << "<text>" << clock(step()) << "</text>\n";
        }
        s_ << "</g>\n";
        if (!o_.legend) return;
        struct item {
            const char* label;
            const char* swatch;  // drawn at x in [0, 14], y in [-9, 0]
        };
        std::vector<item> items{{"ego", "<rect x=\"0\" y=\"-9\" width=\"14\" height=\"8\" fill=\"#f2c230\" stroke=\"#8a6a00\"/>"},
                                {"traffic", "<rect x=\"0\" y=\"-9\" width=\"14\" height=\"8\" fill=\"#6f8fd8\" stroke=\"#1f3f88\"/>"}};
        if (o_.plans && !r_.plans.empty())
            items.push_back({"plan", "<path d=\"M0,-5H14\" stroke=\"#d62728\" stroke-width=\"2\"/>"});
        if ((o_.expert_trace || o_.expert_box) && !h_.expert.empty())
            items.push_back({"expert (log)", "<path d=\"M0,-5H14\" stroke=\"#2ca02c\" stroke-width=\"1.5\" stroke-dasharray=\"4,2\"/>"});
        if (!animated()) items.push_back({"driven", "<path d=\"M0,-5H14\" stroke=\"#8a6a00\" stroke-width=\"2\"/>"});
        s_ << "<g id=\"legend\" font-family=\"sans-serif\" font-size=\"11\" fill=\"#000000\">"
           << "<rect x=\"0\" y=\"" << anim_num(hgt - 18) << "\" width=\""
           << anim_num(std::min(w, 90.0 * static_cast<double>(items.size()) + 8.0))
           << "\" height=\"18\" fill=\"#ffffff\" opacity=\"0.8\"/>";
        for (std::size_t i = 0; i < items.size(); ++i)
            s_ << "<g transform=\"translate(" << 8 + 90 * i << "," << anim_num(hgt - 4) << ")\">" << items[i].swatch
               << "<text x=\"18\" y=\"0\">"
               << items[i].label << "</text></g>";
        s_ << "</g>\n";
    }

    const lane_map& map_;
    const episode_result& r_;
    const closed_loop_history& h_;
    animation_options o_;
    long long still_;
    std::map<std::int64_t, animation_track> tracks_;
    std::size_t n_ = 0;
    animation_layout lay_;
    double m_ = 1.0;
    double duration_ = 1.0;
    std::vector<std::string> key_times_;
    std::map<std::string, std::string> boxes_;
    std::ostringstream s_;
};

}  // namespace animation_detail

/// Writes one self-contained animated SVG of episode `r` (see the file's comment for what it shows and
/// how the document is laid out): it plays in Firefox and Chromium without scripts, looping. The plans
/// are drawn when `r.plans` holds them (simulation_config::record_plans). Throws hype::invalid_argument,
/// naming what is wrong, on bad options or an episode that cannot be drawn: an empty history, per-step
/// vectors of different sizes, plans neither empty nor one per simulated step (history.ego.size() - 1),
/// a NaN or infinite pose, a traffic vehicle twice at one step, or more than max_animation_steps steps,
/// max_animation_vehicles traffic vehicles or max_animation_samples traffic boxes and plan points. The
/// document is built first and written at once; the stream's state is the caller's to check.
inline void write_episode_animation(std::ostream& out, const lane_map& map, const episode_result& r, const animation_options& o = {}) {
    animation_detail::episode_svg_writer w(map, r, o, -1);
    out << w.str();
}

/// Writes the picture of episode `r` frozen at history step `step` (0 is the episode's start): the same
/// layers as write_episode_animation at that step (the plan made at it, if any), plus the path the ego
/// drove up to it, without any animation. Throws hype::invalid_argument as write_episode_animation does,
/// and for a step outside [0, history.ego.size() - 1].
inline void write_episode_still(std::ostream& out, const lane_map& map, const episode_result& r, int step,
                                const animation_options& o = {}) {
    if (step < 0) throw invalid_argument("episode still: step " + std::to_string(step) + " is negative");
    animation_detail::episode_svg_writer w(map, r, o, step);
    out << w.str();
}

}  // namespace hype::sim
