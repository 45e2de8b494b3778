// libFuzzer target: the safetensors reader, every tensor it accepts converted to floats, and both
// networks configured from the file's metadata and loaded from its tensors (the U-Net and the proposal
// network, as hype_demo --learned and hype_evaluate --learned load them). Every input must end in a
// loaded network or in hype's own errors: any other exception escapes and is a finding, and so is a
// crash, a leak, undefined behaviour, a timeout or a large allocation (docs/testing.md, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <vector>

#include <hype/core/error.hpp>
#include <hype/nn/proposal_net.hpp>
#include <hype/nn/safetensors.hpp>
#include <hype/nn/unet.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> bytes(data, data + size);
    try {
        const hype::nn::safetensors_file f = hype::nn::safetensors_file::parse(std::move(bytes), "fuzz.safetensors");
        for (const auto& [name, entry] : f.entries()) (void)f.get(name);
        try {
            hype::nn::ego_unet net(hype::nn::unet_config::from_metadata(f));
            net.load(f);
        } catch (const hype::parse_error&) {
        } catch (const hype::invalid_argument&) {
        }
        try {
            hype::nn::proposal_net net(hype::nn::proposal_net_config::from_metadata(f.metadata(), f.name()));
            net.load(f);
        } catch (const hype::parse_error&) {
        } catch (const hype::invalid_argument&) {
        }
    } catch (const hype::parse_error&) {
    } catch (const hype::invalid_argument&) {
    }
    return 0;
}
