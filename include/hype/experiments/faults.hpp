#pragma once
/// \file
/// Fault injection for the closed loop: a planning method that plans with another method and fails in a
/// chosen way at a chosen call, so that a test (or a user checking a pipeline) sees what the simulator,
/// hype_simulate and the sweep scripts do with a planner that throws, returns NaN, returns too short a
/// plan, returns a plan that starts 50 m away, or is too slow. make_method builds them by name:
/// "fault-<kind>-at-<K>" (hype/experiments/methods.hpp).

#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <utility>

#include "hype/core/error.hpp"
#include "hype/planner/method.hpp"

namespace hype {

/// How a fault_injection_method fails.
enum class fault_kind {
    throws,      ///< plan() throws hype::invalid_argument
    nan,         ///< the plan's states after the first are NaN
    short_plan,  ///< the plan holds one state
    far_start,   ///< the plan is moved 50 m to the ego's left
    slow,        ///< plan() sleeps fault_injection_method::slow_s before it returns the plan
};

/// "throw", "nan", "short", "far" or "slow".
[[nodiscard]] inline const char* to_string(fault_kind k) noexcept {
    switch (k) {
        case fault_kind::throws: return "throw";
        case fault_kind::nan: return "nan";
        case fault_kind::short_plan: return "short";
        case fault_kind::far_start: return "far";
        case fault_kind::slow: return "slow";
    }
    return "?";
}

/// The fault of a name to_string gives, or nothing.
[[nodiscard]] inline std::optional<fault_kind> fault_kind_of(std::string_view name) noexcept {
    for (const fault_kind k : {fault_kind::throws, fault_kind::nan, fault_kind::short_plan, fault_kind::far_start, fault_kind::slow})
        if (name == to_string(k)) return k;
    return std::nullopt;
}

/// Plans with `inner`, and fails as `kind` says at plan() call `at` after each reset() (0: the first
/// call of an episode) and at no other. Named "fault-<kind>-at-<at>".
class fault_injection_method final : public planning_method {
public:
    /// `slow_s`: how long a slow plan() sleeps (the fault's only use of the clock).
    fault_injection_method(std::unique_ptr<planning_method> inner, fault_kind kind, std::size_t at, double slow_s = 0.5)
        : inner_(std::move(inner)), kind_(kind), at_(at), slow_s_(slow_s) {
        require(inner_ != nullptr, "fault_injection_method: no inner method");
        require(std::isfinite(slow_s) && slow_s >= 0.0 && slow_s <= 60.0, "fault_injection_method: slow_s must be in [0, 60] s");
    }
    [[nodiscard]] std::string name() const override { return std::string("fault-") + to_string(kind_) + "-at-" + std::to_string(at_); }
    void reset(const scene& sc, std::size_t ego) override {
        calls_ = 0;
        inner_->reset(sc, ego);
    }
    [[nodiscard]] method_output plan(const planning_case& c, const route& r) override {
        const bool now = calls_++ == at_;
        if (now && kind_ == fault_kind::throws) throw invalid_argument(name() + ": the injected fault");
        method_output out = inner_->plan(c, r);
        if (!now) return out;
        switch (kind_) {
            case fault_kind::nan:
                for (std::size_t k = 1; k < out.plan.states.size(); ++k) out.plan.states[k].x = std::numeric_limits<double>::quiet_NaN();
                break;
            case fault_kind::short_plan: out.plan.states.resize(1); break;
            case fault_kind::far_start:
                for (ego_state& s : out.plan.states) s.y += 50.0;
                break;
            case fault_kind::slow: std::this_thread::sleep_for(std::chrono::duration<double>(slow_s_)); break;
            case fault_kind::throws: break;
        }
        return out;
    }

private:
    std::unique_ptr<planning_method> inner_;
    fault_kind kind_;
    std::size_t at_;
    double slow_s_;
    std::size_t calls_ = 0;
};

}  // namespace hype
