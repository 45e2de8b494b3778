// libFuzzer target: hype_predict --score (tools/score.hpp score_arrays) on a safetensors file of any
// model's arrays. Every input must end in the metrics as JSON or in hype's own errors: anything else is a
// finding (docs/testing.md, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <vector>

#include <hype/core/error.hpp>
#include <hype/nn/safetensors.hpp>

#include "score.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> bytes(data, data + size);
    try {
        const hype::nn::safetensors_file f = hype::nn::safetensors_file::parse(std::move(bytes), "fuzz.safetensors");
        (void)hype_tools::score_arrays(f).dump();
    } catch (const hype::parse_error&) {
    } catch (const hype::invalid_argument&) {
    }
    return 0;
}
