// hype_commonroad_variant IN.xml OUT.xml DT: IN rewritten at time step DT seconds (tests/support/
// commonroad_variant.hpp), for the tool tests of files at other time steps. Exit code 2 on bad
// arguments or a file it cannot rewrite.
#include <cstdio>
#include <exception>
#include <string>

#include "commonroad_variant.hpp"

int main(int argc, char** argv) {
    if (argc != 4) {
        std::fprintf(stderr, "usage: hype_commonroad_variant IN.xml OUT.xml DT\n");
        return 2;
    }
    try {
        std::size_t used = 0;
        const double dt = std::stod(argv[3], &used);
        if (used != std::string(argv[3]).size() || !(dt >= 0.01 && dt <= 1.0)) throw std::runtime_error("DT must be in [0.01, 1]");
        hype_test::write_commonroad_variant(argv[1], argv[2], dt);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "hype_commonroad_variant: %s\n", e.what());
        return 2;
    }
    return 0;
}
