// The bundled scenes written at other time steps (tests/support/commonroad_variant.hpp) and read back
// through the reader and hype::resample_scene: at 0.1 s they hold the original agents at the original
// steps, every state that was a sample equal to the original's, and the others within centimeters.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstddef>
#include <filesystem>
#include <string>

#include "hype/io/commonroad.hpp"
#include "hype/scene/resample.hpp"

#include "../support/commonroad_variant.hpp"

namespace {

const std::filesystem::path variant_data = std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad";

struct variant_gap {
    double max_position = 0.0;  // m, over the states that were not samples
    double max_speed = 0.0;     // m/s
    std::size_t exact = 0, states = 0;
};

// Reads the variant of `file` at `dt`, resamples it to 0.1 s and compares it with the original.
variant_gap compare_variant(const std::filesystem::path& file, double dt) {
    const std::filesystem::path out =
        std::filesystem::temp_directory_path() / ("hype_variant_" + std::to_string(static_cast<int>(dt * 1000)) + "_" + file.filename().string());
    hype_test::write_commonroad_variant(file, out, dt);
    const hype::scene orig = hype::io::read_commonroad(file);
    const hype::scene raw = hype::io::read_commonroad(out);
    std::filesystem::remove(out);
    EXPECT_NEAR(raw.dt, dt, 1e-12);
    const hype::resample_result r = hype::resample_scene(raw, hype::planner_time_step);
    EXPECT_TRUE(r.resampled);
    EXPECT_EQ(r.dropped_agents, 0u) << file;
    variant_gap g;
    EXPECT_EQ(r.sc.agents.size(), orig.agents.size()) << file;
    if (r.sc.agents.size() != orig.agents.size()) return g;
    for (std::size_t i = 0; i < orig.agents.size(); ++i) {
        const hype::agent &a = orig.agents[i], &b = r.sc.agents[i];
        EXPECT_EQ(a.id, b.id);
        // A track that starts or ends at an odd step loses that step at 0.2 s (and at 0.04 s, whose
        // samples near it are not 0.1 s apart): at most one step at each end.
        EXPECT_GE(b.first_step(), a.first_step()) << file << " agent " << a.id;
        EXPECT_LE(b.first_step(), a.first_step() + 1) << file << " agent " << a.id;
        EXPECT_LE(b.last_step(), a.last_step()) << file << " agent " << a.id;
        EXPECT_GE(b.last_step(), a.last_step() - 1) << file << " agent " << a.id;
        for (const hype::agent_state& q : b.track) {
            const hype::agent_state* p = a.state_at(q.step);
            if (!p) continue;
            ++g.states;
            // At 0.2 s the even steps are the file's samples; at 0.04 s too (2.5 k is whole for even k).
            if (p->step % 2 == 0) {
                EXPECT_EQ(p->x, q.x) << file << " agent " << a.id << " step " << p->step;
                EXPECT_EQ(p->y, q.y);
                EXPECT_EQ(p->speed, q.speed);
                ++g.exact;
            } else {
                g.max_position = std::max(g.max_position, std::hypot(p->x - q.x, p->y - q.y));
                g.max_speed = std::max(g.max_speed, std::abs(p->speed - q.speed));
            }
        }
    }
    return g;
}

TEST(TimeSteps, TheBundledScenesAtTwoTenthsAndFourHundredthsReadBackAtOneTenth) {
    std::size_t files = 0;
    for (const auto& file : hype::io::list_commonroad_files(variant_data)) {
        for (const double dt : {0.2, 0.04}) {
            const variant_gap g = compare_variant(file, dt);
            std::printf("%s at %.2f s: %zu states, %zu samples, off by at most %.3f m and %.3f m/s\n",
                        file.filename().string().c_str(), dt, g.states, g.exact, g.max_position, g.max_speed);
            EXPECT_GT(g.exact, g.states / 3) << file << " at " << dt;
            // NGSIM's cars move about 1 m per 0.1 s: the chord between the neighbouring samples misses the
            // recorded point by at most 0.24 m, the speeds by up to 1 m/s of the recording's noise (measured).
            EXPECT_LT(g.max_position, 0.3) << file << " at " << dt;
            EXPECT_LT(g.max_speed, 1.5) << file << " at " << dt;
        }
        ++files;
    }
    EXPECT_EQ(files, 4u);
}

}  // namespace
