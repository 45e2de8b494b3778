#pragma once
/// \file
/// Proposals of two models searched together: a ProposalModel made of a first model (for instance the
/// learned proposal network) and a second one (for instance hype's lane following), so that one
/// planning cycle refines both and the lowest-cost refinement wins, whichever model proposed it
/// (hype's extension; the paper plans with the network's proposals alone).
///
///     hype::mixed_proposals<hype::proposal_net_model, hype::lane_following_proposals> m(net, {}, 3);
///     m.propose(c, r, 6);  // the network's 3 modes, then lane following's 3 best
///
/// `propose(c, r, k)` asks the first model for min(first_count, k) proposals and the second for the
/// rest, cuts either if it returns more, and returns the first model's, then the second's, each in its
/// own order (best first). The scores are rescaled so that each model's proposals share the total in
/// proportion to their count and all sum to 1 (within a model, in proportion to its scores; equally
/// where they are not finite and positive). Errors (hype::invalid_argument): first_count 0 at
/// construction, k 0, or neither model returning a proposal.

#include <cmath>
#include <cstddef>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/models/concepts.hpp"
#include "hype/scene/route.hpp"
#include "hype/scene/scene.hpp"

namespace hype {

template <ProposalModel First, ProposalModel Second>
class mixed_proposals {
public:
    /// `first_count`: how many of the k proposals of a call the first model gives (at most k).
    mixed_proposals(First first, Second second, std::size_t first_count)
        : first_(std::move(first)), second_(std::move(second)), first_count_(first_count) {
        if (first_count_ == 0) throw invalid_argument("mixed_proposals: first_count must be at least 1");
    }

    [[nodiscard]] std::vector<proposal> propose(const planning_case& c, const route& r, std::size_t k) {
        if (k == 0) throw invalid_argument("mixed_proposals: asked for 0 proposals");
        const std::size_t ka = first_count_ < k ? first_count_ : k;
        std::vector<proposal> out = first_.propose(c, r, ka);
        if (out.size() > ka) out.resize(ka);
        const std::size_t na = out.size();
        if (k > ka) {
            std::vector<proposal> more = second_.propose(c, r, k - ka);
            if (more.size() > k - ka) more.resize(k - ka);
            out.insert(out.end(), std::make_move_iterator(more.begin()), std::make_move_iterator(more.end()));
        }
        if (out.empty()) throw invalid_argument("mixed_proposals: neither model returned a proposal");
        const double n = static_cast<double>(out.size());
        share(out, 0, na, static_cast<double>(na) / n);
        share(out, na, out.size(), static_cast<double>(out.size() - na) / n);
        return out;
    }

    [[nodiscard]] First& first() noexcept { return first_; }
    [[nodiscard]] Second& second() noexcept { return second_; }
    [[nodiscard]] std::size_t first_count() const noexcept { return first_count_; }

private:
    // Rescales the scores of out[from, to) to sum to `total`.
    static void share(std::vector<proposal>& out, std::size_t from, std::size_t to, double total) {
        if (from == to) return;
        double sum = 0.0;
        bool usable = true;
        for (std::size_t i = from; i < to; ++i) {
            usable = usable && std::isfinite(out[i].score) && out[i].score >= 0.0;
            sum += out[i].score;
        }
        usable = usable && std::isfinite(sum) && sum > 0.0;
        for (std::size_t i = from; i < to; ++i)
            out[i].score = usable ? out[i].score / sum * total : total / static_cast<double>(to - from);
    }

    First first_;
    Second second_;
    std::size_t first_count_;
};

}  // namespace hype
