#pragma once
/// \file
/// The configuration of hype's ego-conditioned U-Net (hype::nn::unet_config): its channels, levels,
/// conditioning and prior, and the safetensors metadata that records them. The network is
/// hype/nn/unet.hpp.

#include <algorithm>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "hype/core/error.hpp"
#include "hype/nn/safetensors.hpp"

namespace hype::nn {

/// The configuration of an ego_unet (the paper's by default: 26 input, 30 proposal and 30 output
/// channels, four levels of 16, 32, 64 and 128 channels, conditioned, at the grid's resolution).
struct unet_config {
    std::size_t in_channels = 26;   ///< channels of X
    std::size_t ego_channels = 30;  ///< channels of E (read only when conditioned)
    std::size_t out_channels = 30;  ///< occupancy maps, future steps 1 .. out_channels
    std::vector<std::size_t> widths{16, 32, 64, 128};  ///< channels of each level, top (full resolution) first
    bool conditioned = true;        ///< concatenate E_l in every decoder stage (false: the paper's M1 ablation)
    std::size_t downsample = 1;     ///< f: the network runs on X and E max-pooled by f (1, 2 or 4)
    bool prior = false;             ///< correct a constant-velocity prior P (see the file comment; metadata "prior")
    /// With prior: the head is floored at 0 (trained so), the network only raises its prior (metadata
    /// "prior_correction" = "raise_only"; absent or "full": false).
    bool raise_only = false;

    [[nodiscard]] std::size_t depth() const noexcept { return widths.size(); }
    /// Grid rows and columns must be multiples of this: f 2^(depth - 1).
    [[nodiscard]] std::size_t size_multiple() const noexcept {
        return depth() == 0 ? downsample : downsample << (depth() - 1);
    }

    /// Throws hype::invalid_argument unless: 1 <= channels <= 4096, 2 <= depth <= 8, 1 <= widths <= 4096,
    /// downsample in {1, 2, 4}.
    void validate() const {
        auto count = [](std::size_t v, const char* name) {
            if (v < 1 || v > 4096) throw invalid_argument(std::string("unet_config.") + name + " must be in [1, 4096], got " + std::to_string(v));
        };
        count(in_channels, "in_channels");
        count(ego_channels, "ego_channels");
        count(out_channels, "out_channels");
        if (widths.size() < 2 || widths.size() > 8)
            throw invalid_argument("unet_config.widths must have 2 to 8 levels, got " + std::to_string(widths.size()));
        for (std::size_t w : widths) count(w, "widths[]");
        if (downsample != 1 && downsample != 2 && downsample != 4)
            throw invalid_argument("unet_config.downsample must be 1, 2 or 4, got " + std::to_string(downsample));
        if (raise_only && !prior) throw invalid_argument("unet_config.raise_only needs a prior network (prior = true)");
    }

    /// The configuration stored in a weight file's metadata by tools/nn (keys in_channels, ego_channels,
    /// out_channels, widths "16,32,64,128", conditioned "1"/"0", downsample). Throws hype::parse_error
    /// naming the file and key if one is missing or malformed.
    [[nodiscard]] static unet_config from_metadata(const safetensors_file& f) {
        const auto& md = f.metadata();
        auto get = [&](const char* key) -> const std::string& {
            const auto it = md.find(key);
            if (it == md.end()) throw parse_error(f.name() + ": metadata lacks '" + key + "' (not a U-Net file from tools/nn?)");
            return it->second;
        };
        auto number = [&](const char* key, const std::string& s) {
            if (s.empty() || s.size() > 6 || s.find_first_not_of("0123456789") != std::string::npos)
                throw parse_error(f.name() + ": metadata '" + key + "' is not a count: '" + s + "'");
            return static_cast<std::size_t>(std::stoul(s));
        };
        unet_config c;
        c.in_channels = number("in_channels", get("in_channels"));
        c.ego_channels = number("ego_channels", get("ego_channels"));
        c.out_channels = number("out_channels", get("out_channels"));
        c.downsample = number("downsample", get("downsample"));
        const std::string& cond = get("conditioned");
        if (cond != "0" && cond != "1") throw parse_error(f.name() + ": metadata 'conditioned' must be 0 or 1, got '" + cond + "'");
        c.conditioned = cond == "1";
        if (const auto it = md.find("prior"); it != md.end()) {
            if (it->second != "constant-velocity")
                throw parse_error(f.name() + ": metadata 'prior' must be 'constant-velocity', got '" + it->second.substr(0, 64) + "'");
            c.prior = true;
        }
        if (const auto it = md.find("prior_correction"); it != md.end()) {
            if (it->second != "raise_only" && it->second != "full")
                throw parse_error(f.name() + ": metadata 'prior_correction' must be 'full' or 'raise_only', got '" +
                                  it->second.substr(0, 64) + "'");
            c.raise_only = it->second == "raise_only";
        }
        c.widths.clear();
        const std::string& w = get("widths");
        std::size_t at = 0;
        while (at <= w.size()) {
            const std::size_t comma = std::min(w.find(',', at), w.size());
            c.widths.push_back(number("widths", w.substr(at, comma - at)));
            at = comma + 1;
        }
        try {
            c.validate();
        } catch (const invalid_argument& e) {
            throw parse_error(f.name() + ": metadata describes an invalid U-Net: " + e.what());
        }
        return c;
    }

    /// The configuration as safetensors metadata, the inverse of from_metadata (the same keys and
    /// formats as tools/nn/unet.py's EgoUNet.config()).
    [[nodiscard]] std::map<std::string, std::string> metadata() const {
        std::string w;
        for (std::size_t i = 0; i < widths.size(); ++i) {
            if (i) w += ',';
            w += std::to_string(widths[i]);
        }
        std::map<std::string, std::string> m{{"in_channels", std::to_string(in_channels)},
                                             {"ego_channels", std::to_string(ego_channels)},
                                             {"out_channels", std::to_string(out_channels)},
                                             {"widths", w},
                                             {"conditioned", conditioned ? "1" : "0"},
                                             {"downsample", std::to_string(downsample)}};
        if (prior) m["prior"] = "constant-velocity";
        if (raise_only) m["prior_correction"] = "raise_only";
        return m;
    }

    friend bool operator==(const unet_config&, const unet_config&) = default;
};

}  // namespace hype::nn
