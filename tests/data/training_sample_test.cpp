// Training samples (hype/data/training_sample.hpp): what hype_export writes must be what the planner
// and the proposal network see for the same case (no drift between training and inference).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <hype/models/constant_velocity.hpp>
#include <hype/nn/proposal_net.hpp>
#include <hype/models/proposal_net_model.hpp>
#include <hype/data/training_sample.hpp>
#include <hype/planner/planner.hpp>

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_TRAINING_SAMPLE_IO 1
#endif

namespace {

TEST(TrainingSample, PackBitsPutsTheFirstCellInTheMostSignificantBit) {
    std::vector<float> v(16, 0.0f);
    v[0] = v[7] = v[9] = 1.0f;
    std::uint8_t out[2] = {0xff, 0xff};
    hype::pack_bits(v, out, "test");
    EXPECT_EQ(out[0], 0x81);
    EXPECT_EQ(out[1], 0x40);
    std::vector<float> back(16, 7.0f);
    hype::unpack_bits(std::span<const std::uint8_t>(out, 2), 16, back.data());
    EXPECT_EQ(back, v);
    v[3] = 0.5f;
    EXPECT_THROW(hype::pack_bits(v, out, "test"), hype::invalid_argument);
    EXPECT_THROW(hype::pack_bits(std::span<const float>(v.data(), 12), out, "test"), hype::invalid_argument);
}

TEST(TrainingSample, ConfigurationRejectsWhatCannotBeStored) {
    hype::training_sample_config c;
    EXPECT_NO_THROW(c.validate());
    c.downsample = 3;
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    c.downsample = 4;
    c.layout.grid.rows = 402;  // not a multiple of 4
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    c = {};
    c.layout.future_steps = 20;  // the proposal network predicts 30
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    c = {};
    c.vector.max_agents = 0;
    EXPECT_THROW(hype::training_sample_builder{c}, hype::invalid_argument);
}

#ifdef HYPE_TRAINING_SAMPLE_IO

// The logged ego future as the one proposal (what a U-Net is conditioned on at training time).
struct logged_proposal {
    std::vector<hype::proposal> propose(const hype::planning_case& c, const hype::route&, std::size_t) const {
        hype::proposal p;
        p.score = 1.0;
        p.traj.dt = 0.1;
        p.traj.states.push_back({0.0, 0.0, 0.0, c.current().speed, 0.0, 0.0});
        for (const auto& s : c.future) {
            const hype::pose2 q = c.ego_frame.to_local(s.pose());
            p.traj.states.push_back({q.x, q.y, q.heading, s.speed, 0.0, 0.0});
        }
        return {p};
    }
};

// A plain max pool by f of channel-major planes (the reference the builder's pooling is checked with).
std::vector<float> pooled(std::span<const float> src, std::size_t channels, int rows, int cols, int f) {
    const int h = rows / f, w = cols / f;
    std::vector<float> out(channels * static_cast<std::size_t>(h * w), -std::numeric_limits<float>::infinity());
    for (std::size_t k = 0; k < channels; ++k)
        for (int r = 0; r < rows; ++r)
            for (int c = 0; c < cols; ++c) {
                float& o = out[k * static_cast<std::size_t>(h * w) + static_cast<std::size_t>((r / f) * w + c / f)];
                o = std::max(o, src[k * static_cast<std::size_t>(rows * cols) + static_cast<std::size_t>(r * cols + c)]);
            }
    return out;
}

std::vector<float> unpacked(const std::vector<std::uint8_t>& bits, std::size_t channels, std::size_t cells) {
    std::vector<float> out(channels * cells);
    for (std::size_t k = 0; k < channels; ++k)
        hype::unpack_bits(std::span<const std::uint8_t>(bits.data() + k * cells / 8, cells / 8), cells, out.data() + k * cells);
    return out;
}

std::size_t mismatches(const std::vector<float>& a, const std::vector<float>& b) {
    if (a.size() != b.size()) return a.size() + b.size();
    std::size_t n = 0;
    for (std::size_t i = 0; i < a.size(); ++i) n += a[i] != b[i];
    return n;
}

hype::scene bundled(const char* name) {
    return hype::io::read_commonroad(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad" / name);
}

TEST(TrainingSample, EqualsWhatThePlannerAndTheProposalNetworkBuildForTheSameCase) {
    for (const std::size_t f : {std::size_t{4}, std::size_t{1}}) {
        hype::training_sample_config cfg;
        cfg.downsample = f;
        cfg.vector.max_agents = 12;  // fewer than the scene's agents: the padding and the cut are both exercised
        hype::training_sample_builder builder(cfg);
        hype::planner_config pc;
        pc.rasterize = true;
        pc.proposals = 1;
        pc.search.iterations = 8;
        hype::planner<logged_proposal, hype::oracle_occupancy> planner(pc);
        hype::nn::proposal_net net;
        net.init_random(5);
        hype::proposal_net_model model(std::move(net), cfg.vector);
        const std::size_t cells = cfg.pooled_cells();
        const int F = cfg.layout.future_steps, R = cfg.layout.grid.rows, C = cfg.layout.grid.cols;
        std::size_t seen = 0, cases = 0;
        for (const char* file : {"USA_Lanker-1_1_T-1.xml", "USA_US101-4_1_T-1.xml"}) {
            const hype::scene sc = bundled(file);
            for (std::size_t ego : hype::ego_candidates(sc)) {
                const auto steps = hype::planning_steps(sc, ego, 10, 30, 30);
                if (steps.empty() || seen++ % 3 != 0) continue;  // every third ego
                const hype::planning_case c = hype::make_case(sc, ego, steps.front());
                const hype::route r = hype::logged_route(c);
                const hype::training_sample& s = builder.build(c, r);
                (void)planner.plan(c, r);
                const std::string where = std::string(file) + " ego " + std::to_string(sc.agents[ego].id) + " f " + std::to_string(f);
                // X: the bit channels and the lane direction.
                const std::vector<float> x = pooled(planner.inputs().data(), static_cast<std::size_t>(cfg.layout.input_channels()), R, C,
                                                    static_cast<int>(f));
                const auto bit_channels = cfg.x_bit_channels();
                const std::vector<float> xb = unpacked(s.x_bits, bit_channels.size(), cells);
                std::size_t bad = 0, occupied = 0;
                for (std::size_t j = 0; j < bit_channels.size(); ++j)
                    for (std::size_t i = 0; i < cells; ++i) {
                        const float want = x[static_cast<std::size_t>(bit_channels[j]) * cells + i];
                        bad += xb[j * cells + i] != want;
                        occupied += want != 0.0f;
                    }
                EXPECT_EQ(bad, 0u) << where;
                EXPECT_GT(occupied, 100u) << where;  // boxes, road and markings were drawn
                for (std::size_t i = 0; i < cells; ++i) {
                    ASSERT_EQ(s.x_direction[i], x[static_cast<std::size_t>(cfg.layout.direction_cos_channel()) * cells + i]) << where;
                    ASSERT_EQ(s.x_direction[cells + i], x[static_cast<std::size_t>(cfg.layout.direction_sin_channel()) * cells + i]) << where;
                }
                // E: the planner's raster of the logged proposal.
                EXPECT_EQ(mismatches(unpacked(s.e_bits, static_cast<std::size_t>(F), cells),
                                     pooled(planner.proposal_raster(0).data(), static_cast<std::size_t>(F), R, C, static_cast<int>(f))),
                          0u)
                    << where;
                // Y: the oracle's occupancy the planner searched against, the logged boxes.
                const std::vector<float> y = unpacked(s.y_bits, static_cast<std::size_t>(F), cells);
                EXPECT_EQ(mismatches(y, pooled(planner.occupancy(0).data(), static_cast<std::size_t>(F), R, C, static_cast<int>(f))), 0u)
                    << where;
                if (!c.others.empty()) {
                    double sum = 0.0;
                    for (float v : y) sum += v;
                    EXPECT_GT(sum, 0.0) << where;
                }
                // The proposal network's input, padded to the maxima.
                (void)model.propose(c, r, 1);
                const auto& in = model.last_input();
                const std::size_t T1 = cfg.proposal.history_steps + 1, N = cfg.vector.max_agents, M = cfg.vector.max_lane_segments;
                ASSERT_EQ(s.agent_positions.size(), N * T1 * 2);
                ASSERT_EQ(s.agent_valid.size(), N * T1);
                for (std::size_t i = 0; i < N * T1; ++i) {
                    const bool real = i < in.agents * T1;
                    ASSERT_EQ(s.agent_valid[i], real ? in.valid[i] : 0) << where << " agent entry " << i;
                    if (real && in.valid[i]) {
                        ASSERT_EQ(s.agent_positions[2 * i], in.positions[2 * i]) << where;
                        ASSERT_EQ(s.agent_positions[2 * i + 1], in.positions[2 * i + 1]) << where;
                        ASSERT_EQ(s.agent_headings[i], in.headings[i]) << where;
                    }
                }
                ASSERT_EQ(s.lane_valid.size(), M);
                for (std::size_t m = 0; m < M; ++m) {
                    ASSERT_EQ(s.lane_valid[m], m < in.lane_segments ? 1 : 0) << where;
                    for (std::size_t q = 0; q < 4 && m < in.lane_segments; ++q) ASSERT_EQ(s.lanes[4 * m + q], in.lanes[4 * m + q]) << where;
                }
                EXPECT_EQ(s.route, in.route) << where;
                // The velocity prior's input is the stored speed times the step (tools/train/train_proposal.py).
                EXPECT_FLOAT_EQ(in.ego_step, s.ego_speed * static_cast<float>(cfg.vector.dt)) << where;
                // The target: the logged future in the ego frame.
                for (int t = 0; t < F; ++t) {
                    const hype::pose2 q = c.ego_frame.to_local(c.future[static_cast<std::size_t>(t)].pose());
                    ASSERT_FLOAT_EQ(s.ego_future[3 * static_cast<std::size_t>(t)], static_cast<float>(q.x)) << where;
                    ASSERT_FLOAT_EQ(s.ego_future[3 * static_cast<std::size_t>(t) + 1], static_cast<float>(q.y)) << where;
                }
                EXPECT_EQ(s.ego_id, sc.agents[ego].id);
                EXPECT_EQ(s.step, c.step);
                ++cases;
            }
        }
        EXPECT_GE(cases, 6u);
    }
}

TEST(TrainingSample, ThePriorIsThePlannersConstantVelocityOccupancyOfTheLoggedFuture) {
    // With cfg.prior, the stored prior (conditioned and plain) is, pooled and quantized to 1/255, the
    // occupancy a planner with hype::unet_prior_config's model searches against for the logged proposal.
    hype::training_sample_config cfg;
    cfg.prior = true;
    hype::training_sample_builder builder(cfg);
    hype::planner_config pc;
    pc.rasterize = true;
    pc.proposals = 1;
    pc.search.iterations = 8;
    using cv_planner = hype::planner<logged_proposal, hype::constant_velocity_occupancy>;
    cv_planner conditioned(pc, logged_proposal{}, hype::constant_velocity_occupancy(hype::unet_prior_config(true)));
    cv_planner plain(pc, logged_proposal{}, hype::constant_velocity_occupancy(hype::unet_prior_config(false)));
    const std::size_t cells = cfg.pooled_cells(), F = static_cast<std::size_t>(cfg.layout.future_steps);
    const int R = cfg.layout.grid.rows, C = cfg.layout.grid.cols, f = static_cast<int>(cfg.downsample);
    std::size_t cases = 0, differs = 0;
    const hype::scene sc = bundled("USA_US101-4_1_T-1.xml");
    for (std::size_t ego : hype::ego_candidates(sc)) {
        const auto steps = hype::planning_steps(sc, ego, 10, 30, 30);
        if (steps.empty() || cases >= 4) continue;
        const hype::planning_case c = hype::make_case(sc, ego, steps.front());
        const hype::route r = hype::logged_route(c);
        const hype::training_sample& s = builder.build(c, r);
        ASSERT_EQ(s.prior.size(), F * cells);
        ASSERT_EQ(s.prior_plain.size(), F * cells);
        for (auto [planner, stored] : {std::pair{&conditioned, &s.prior}, std::pair{&plain, &s.prior_plain}}) {
            (void)planner->plan(c, r);
            const std::vector<float> want = pooled(planner->occupancy(0).data(), F, R, C, f);
            std::size_t bad = 0, mass = 0;
            for (std::size_t i = 0; i < want.size(); ++i) {
                bad += (*stored)[i] != static_cast<std::uint8_t>(std::lround(255.0f * want[i]));
                mass += (*stored)[i];
            }
            EXPECT_EQ(bad, 0u) << "ego " << sc.agents[ego].id;
            EXPECT_GT(mass, 1000u) << "ego " << sc.agents[ego].id;
        }
        for (std::size_t i = 0; i < s.prior.size(); ++i) differs += s.prior[i] != s.prior_plain[i];
        ++cases;
    }
    EXPECT_EQ(cases, 4u);
    EXPECT_GT(differs, 0u);  // the logged ego conditions some agent somewhere
    // A shard of such samples holds the two tensors; one without the prior holds neither.
    hype::training_shard shard(cfg);
    shard.add(builder.sample(), 0);
    const std::filesystem::path path = std::filesystem::path(testing::TempDir()) / "prior_shard.safetensors";
    shard.write(path, {"a.xml"}, {"US-101"});
    const auto file = hype::nn::safetensors_file::read(path);
    EXPECT_EQ(file.entries().at("prior").dims, (hype::nn::shape{1, F, 100, 100}));
    EXPECT_EQ(file.entries().at("prior").dtype, "U8");
    EXPECT_EQ(file.entries().count("prior_plain"), 1u);
    hype::training_sample_config no_prior;
    hype::training_shard other(no_prior);
    hype::training_sample_builder plain_builder(no_prior);
    other.add(plain_builder.build(hype::make_case(sc, hype::choose_ego(sc), hype::planning_steps(sc, hype::choose_ego(sc)).front()),
                                  hype::route{}),
              0);
    other.write(path, {"a.xml"}, {"US-101"});
    EXPECT_EQ(hype::nn::safetensors_file::read(path).entries().count("prior"), 0u);
}

TEST(TrainingSample, IsTheSameWhateverWasBuiltBefore) {
    const hype::scene sc = bundled("USA_Lanker-1_1_T-1.xml");
    const auto egos = hype::ego_candidates(sc);
    ASSERT_GE(egos.size(), 2u);
    const hype::planning_case a = hype::make_case(sc, egos[0], hype::planning_steps(sc, egos[0]).front());
    const hype::planning_case b = hype::make_case(sc, egos[1], hype::planning_steps(sc, egos[1]).back());
    hype::training_sample_builder builder;
    const hype::training_sample first = builder.build(a, hype::logged_route(a));
    (void)builder.build(b, hype::logged_route(b));
    const hype::training_sample& again = builder.build(a, hype::logged_route(a));
    EXPECT_EQ(again.x_bits, first.x_bits);
    EXPECT_EQ(again.e_bits, first.e_bits);
    EXPECT_EQ(again.y_bits, first.y_bits);
    EXPECT_EQ(again.x_direction, first.x_direction);
    EXPECT_EQ(again.agent_positions, first.agent_positions);
    EXPECT_EQ(again.agent_valid, first.agent_valid);
    EXPECT_EQ(again.lanes, first.lanes);
    // A case without 3 s of logged future cannot be a sample.
    hype::planning_case short_case = a;
    short_case.future.resize(10);
    EXPECT_THROW((void)builder.build(short_case, hype::logged_route(a)), hype::invalid_argument);
}

TEST(TrainingSample, ShardStoresEverySampleWithItsShapesAndMetadata) {
    const hype::scene sc = bundled("USA_US101-4_1_T-1.xml");
    hype::training_sample_config cfg;
    cfg.vector.max_agents = 6;
    cfg.vector.max_lane_segments = 20;
    hype::training_sample_builder builder(cfg);
    hype::training_shard shard(cfg);
    std::vector<hype::training_sample> kept;
    for (std::size_t ego : hype::ego_candidates(sc)) {
        const auto steps = hype::planning_steps(sc, ego);
        if (steps.empty() || kept.size() == 3) continue;
        const hype::planning_case c = hype::make_case(sc, ego, steps.front());
        kept.push_back(builder.build(c, hype::logged_route(c)));
        shard.add(kept.back(), static_cast<std::int32_t>(kept.size() % 2));
    }
    ASSERT_EQ(shard.size(), 3u);
    const auto path = std::filesystem::temp_directory_path() / "hype_training_shard_test.safetensors";
    EXPECT_THROW(shard.write(path, {"only-one"}, {"site"}), hype::invalid_argument);  // file index 1 has no name
    shard.write(path, {"a.xml", "b.xml"}, {"USA_A", "USA_B"}, {{"stride", "10"}});
    const auto f = hype::nn::safetensors_file::read(path);
    std::filesystem::remove(path);
    EXPECT_EQ(f.metadata().at("format"), "hype-training-1");
    EXPECT_EQ(f.metadata().at("files"), "a.xml\nb.xml");
    EXPECT_EQ(f.metadata().at("sites"), "USA_A\nUSA_B");
    EXPECT_EQ(f.metadata().at("samples"), "3");
    EXPECT_EQ(f.metadata().at("stride"), "10");
    EXPECT_EQ(f.metadata().at("downsample"), "4");
    EXPECT_EQ(f.metadata().at("proposal_history_steps"), "10");
    EXPECT_EQ(f.info("x_bits").dtype, "U8");
    EXPECT_EQ(f.info("x_bits").dims.str(), hype::nn::shape({3, 24, 1250}).str());
    EXPECT_EQ(f.info("x_direction").dims.str(), hype::nn::shape({3, 2, 100, 100}).str());
    EXPECT_EQ(f.info("agent_positions").dims.str(), hype::nn::shape({3, 6, 11, 2}).str());
    EXPECT_EQ(f.info("lanes").dims.str(), hype::nn::shape({3, 20, 4}).str());
    EXPECT_EQ(f.info("ego_id").dtype, "I64");
    const auto xb = f.bytes("x_bits");
    const auto yb = f.bytes("y_bits");
    const hype::nn::tensor pos = f.get("agent_positions"), ids = f.get("ego_id"), files = f.get("file_index"), fut = f.get("ego_future");
    for (std::size_t i = 0; i < 3; ++i) {
        const auto& s = kept[i];
        EXPECT_TRUE(std::equal(s.x_bits.begin(), s.x_bits.end(), xb.begin() + static_cast<std::ptrdiff_t>(i * s.x_bits.size())));
        EXPECT_TRUE(std::equal(s.y_bits.begin(), s.y_bits.end(), yb.begin() + static_cast<std::ptrdiff_t>(i * s.y_bits.size())));
        for (std::size_t k = 0; k < s.agent_positions.size(); ++k) ASSERT_EQ(pos.values()[i * s.agent_positions.size() + k], s.agent_positions[k]);
        for (std::size_t k = 0; k < s.ego_future.size(); ++k) ASSERT_EQ(fut.values()[i * s.ego_future.size() + k], s.ego_future[k]);
        EXPECT_EQ(ids.values()[i], static_cast<float>(s.ego_id));
        EXPECT_EQ(files.values()[i], static_cast<float>((i + 1) % 2));
    }
    shard.clear();
    EXPECT_TRUE(shard.empty());
    EXPECT_THROW(shard.write(path, {"a.xml"}, {"A"}), hype::invalid_argument);
}

#else
TEST(TrainingSampleOnARealScene, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
