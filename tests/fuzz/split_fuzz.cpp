// libFuzzer target: the tools' split file (tools/split.hpp parse_split, read by nlohmann/json), for each
// of the names a split has. Every input must give a set of names or a hype::parse_error naming the file:
// anything else is a finding (docs/testing.md, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <string_view>

#include <hype/core/error.hpp>

#include "split.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    for (const char* part : {"train", "validation", "test"}) {
        try {
            for (const auto& name : hype_tools::parse_split(text, "fuzz.json", part))
                if (name.size() > size) __builtin_trap();  // a name longer than the file
        } catch (const hype::parse_error& e) {
            if (std::string_view(e.what()).find("fuzz.json") == std::string_view::npos) __builtin_trap();  // names the file
        }
    }
    return 0;
}
