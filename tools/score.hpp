// hype_predict --score: the prediction metrics of arrays from any model (e.g. Python's), read from a
// safetensors file, as JSON (nlohmann/json). Fuzzed by tests/fuzz/score_fuzz.cpp.
#pragma once

#include <cstddef>
#include <initializer_list>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <hype/core/error.hpp>
#include <hype/core/geometry.hpp>
#include <hype/eval/prediction.hpp>
#include <hype/nn/safetensors.hpp>

namespace hype_tools {

/// The metrics of the arrays of `f`: "proposals" F32 [B, K, T, 2] (positions at future steps 1..T, ego
/// frame), "scores" [B, K] and "truth" [B, T, 2] scored at K = 1, 3, 6 where K allows
/// (hype::score_proposals, means over B); and/or "occupancy" F32 [B, T, H, W] (probabilities) with
/// "target" [B, T, H, W] (occupied where >= 0.5), per step and as the mean over steps
/// (hype::occupancy_metrics). Throws hype::invalid_argument naming the file and the tensor for shapes
/// that disagree, and the reader's errors for a missing tensor.
[[nodiscard]] inline nlohmann::ordered_json score_arrays(const hype::nn::safetensors_file& f) {
    auto dims = [&](const char* key, std::size_t rank) {
        const auto& d = f.info(key).dims;
        if (d.rank != rank) throw hype::invalid_argument(f.name() + ": tensor '" + key + "' must have " + std::to_string(rank) + " dimensions");
        return d;
    };
    nlohmann::ordered_json out = nlohmann::ordered_json::object();
    if (f.contains("proposals")) {
        const auto dp = dims("proposals", 4), ds = dims("scores", 2), dt = dims("truth", 3);
        const std::size_t B = dp.d[0], K = dp.d[1], T = dp.d[2];
        if (dp.d[3] != 2 || ds.d[0] != B || ds.d[1] != K || dt.d[0] != B || dt.d[1] != T || dt.d[2] != 2 || B == 0 || K == 0 || T == 0)
            throw hype::invalid_argument(f.name() + ": proposals [B, K, T, 2], scores [B, K] and truth [B, T, 2] disagree");
        const hype::nn::tensor P = f.get("proposals"), S = f.get("scores"), Y = f.get("truth");
        struct pt {
            double x, y;
        };
        std::vector<std::vector<pt>> trajs(K, std::vector<pt>(T + 1, pt{0.0, 0.0}));
        std::vector<double> scores(K);
        std::vector<hype::vec2> truth(T);
        nlohmann::ordered_json& by_k = out["proposals"] = nlohmann::ordered_json::object();
        for (std::size_t k : {std::size_t{1}, std::size_t{3}, std::size_t{6}}) {
            if (k > K) continue;
            double ade = 0.0, fde = 0.0, miss = 0.0, t1a = 0.0, t1f = 0.0;
            for (std::size_t b = 0; b < B; ++b) {
                for (std::size_t m = 0; m < K; ++m) {
                    scores[m] = S.values()[b * K + m];
                    for (std::size_t t = 0; t < T; ++t)
                        trajs[m][t + 1] = {P.values()[((b * K + m) * T + t) * 2], P.values()[((b * K + m) * T + t) * 2 + 1]};
                }
                for (std::size_t t = 0; t < T; ++t) truth[t] = {Y.values()[(b * T + t) * 2], Y.values()[(b * T + t) * 2 + 1]};
                const auto r = hype::score_proposals(std::span<const std::vector<pt>>(trajs), scores, truth, k);
                ade += r.min_ade;
                fde += r.min_fde;
                miss += r.miss ? 1.0 : 0.0;
                t1a += r.top1_ade;
                t1f += r.top1_fde;
            }
            const double n = static_cast<double>(B);
            by_k[std::to_string(k)] = {{"min_ade", ade / n}, {"min_fde", fde / n}, {"miss_rate", miss / n}, {"top1_ade", t1a / n},
                                       {"top1_fde", t1f / n}};
        }
    }
    if (f.contains("occupancy")) {
        const auto dp = dims("occupancy", 4), dy = dims("target", 4);
        if (!(dp == dy) || dp.numel() == 0) throw hype::invalid_argument(f.name() + ": occupancy and target must have one non-empty shape");
        const std::size_t B = dp.d[0], T = dp.d[1], cells = dp.d[2] * dp.d[3];
        if (T > 10000) throw hype::invalid_argument(f.name() + ": more than 10000 steps");
        const hype::nn::tensor P = f.get("occupancy"), Y = f.get("target");
        hype::occupancy_metrics m(T);
        for (std::size_t b = 0; b < B; ++b)
            for (std::size_t t = 0; t < T; ++t)
                m.add(t + 1, P.values().subspan((b * T + t) * cells, cells), Y.values().subspan((b * T + t) * cells, cells));
        auto one = [](const hype::occupancy_step_metrics& s) {
            return nlohmann::ordered_json{{"pr_auc", s.pr_auc}, {"soft_iou", s.soft_iou}, {"ece", s.ece},
                                          {"brier", s.brier},   {"cells", s.cells},       {"occupied", s.occupied}};
        };
        nlohmann::ordered_json steps = nlohmann::ordered_json::array();
        for (std::size_t t = 1; t <= T; ++t) steps.push_back(one(m.step(t)));
        out["occupancy"] = {{"steps", std::move(steps)}, {"mean", one(m.mean())}};
    }
    return out;
}

}  // namespace hype_tools
