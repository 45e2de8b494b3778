// The proposal network against its PyTorch reference (tools/nn/proposal_net.py; fixtures exported by
// tools/nn/export_proposal_fixtures.py with random weights, with and without the route embedding),
// within 1e-4 absolute; the weight file checks; input checks; the ProposalModel adapter on a real scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <hype/core/thread_pool.hpp>
#include <hype/nn/proposal_net.hpp>
#include <hype/models/proposal_net_model.hpp>

#include "../support/proposals.hpp"

#if __has_include(<hype/io/commonroad.hpp>) && __has_include(<pugixml.hpp>)
#include <hype/io/commonroad.hpp>
#define HYPE_PROPOSAL_TEST_IO 1
#endif

namespace {

using hype::nn::proposal_net;
using hype::nn::proposal_net_config;
using hype::nn::proposal_net_input;
using hype::nn::proposal_net_output;
using hype::nn::safetensors_file;
using hype::nn::tensor;

std::filesystem::path net_data(const std::string& name) { return std::filesystem::path(HYPE_TEST_DATA_DIR) / "nn" / name; }

const safetensors_file& weights(bool route) {
    static const safetensors_file a = safetensors_file::read(net_data("proposal_route.safetensors"));
    static const safetensors_file b = safetensors_file::read(net_data("proposal_noroute.safetensors"));
    return route ? a : b;
}
const safetensors_file& io(bool route) {
    static const safetensors_file a = safetensors_file::read(net_data("proposal_route_io.safetensors"));
    static const safetensors_file b = safetensors_file::read(net_data("proposal_noroute_io.safetensors"));
    return route ? a : b;
}

proposal_net loaded(bool route) {
    const safetensors_file& f = weights(route);
    proposal_net net(proposal_net_config::from_metadata(f.metadata(), f.name()));
    net.load(f);
    return net;
}

// The fixture's input case ("a" or "b"), padded lane segments dropped (the C++ input lists real ones).
proposal_net_input input_of(bool route, const std::string& c, const proposal_net_config& cfg) {
    const safetensors_file& f = io(route);
    const tensor pos = f.get(c + ".pos"), heading = f.get(c + ".heading"), valid = f.get(c + ".valid");
    const tensor lanes = f.get(c + ".lanes"), lane_valid = f.get(c + ".lane_valid"), rt = f.get(c + ".route");
    proposal_net_input in;
    std::size_t m = 0;
    for (float v : lane_valid.values()) m += v != 0.0f;
    in.resize(cfg, pos.dim(0), m);
    std::copy(pos.values().begin(), pos.values().end(), in.positions.begin());
    std::copy(heading.values().begin(), heading.values().end(), in.headings.begin());
    for (std::size_t i = 0; i < valid.size(); ++i) in.valid[i] = valid[i] != 0.0f ? 1 : 0;
    for (std::size_t k = 0, j = 0; k < lane_valid.size(); ++k)
        if (lane_valid[k] != 0.0f) {
            std::copy(lanes.data() + 4 * k, lanes.data() + 4 * k + 4, in.lanes.begin() + static_cast<std::ptrdiff_t>(4 * j));
            ++j;
        }
    if (cfg.route_embedding) std::copy(rt.values().begin(), rt.values().end(), in.route.begin());
    return in;
}

double worst(std::span<const float> a, std::span<const float> b) {
    EXPECT_EQ(a.size(), b.size());
    double w = 0.0;
    for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) w = std::max(w, static_cast<double>(std::abs(a[i] - b[i])));
    return w;
}

void expect_matches(const proposal_net_output& out, bool route, const std::string& c) {
    const tensor traj = io(route).get(c + ".traj"), logits = io(route).get(c + ".logits");
    EXPECT_LE(worst(out.positions, traj.values()), 1e-4) << (route ? "route " : "no route ") << c;
    EXPECT_LE(worst(out.logits, logits.values()), 1e-4) << (route ? "route " : "no route ") << c;
    double sum = 0.0;
    for (float s : out.scores) sum += s;
    EXPECT_NEAR(sum, 1.0, 1e-6);
}

// A safetensors file from named tensors (F32), for the error tests.
std::vector<std::uint8_t> serialize(const std::map<std::string, tensor>& ts, const std::map<std::string, std::string>& meta) {
    std::string h = "{";
    std::size_t off = 0;
    for (const auto& [name, t] : ts) {
        h += "\"" + name + "\":{\"dtype\":\"F32\",\"shape\":[";
        for (std::size_t i = 0; i < t.rank(); ++i) {
            if (i) h += ',';
            h += std::to_string(t.dim(i));
        }
        h += "],\"data_offsets\":[" + std::to_string(off) + "," + std::to_string(off + 4 * t.size()) + "]},";
        off += 4 * t.size();
    }
    h += "\"__metadata__\":{";
    bool first = true;
    for (const auto& [k, v] : meta) {
        if (!first) h += ',';
        h += '"';
        h += k;
        h += "\":\"";
        h += v;
        h += '"';
        first = false;
    }
    h += "}}";
    std::vector<std::uint8_t> out;
    out.reserve(8 + h.size());
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(h.size()) >> (8 * i)));
    for (char ch : h) out.push_back(static_cast<std::uint8_t>(ch));
    for (const auto& [name, t] : ts) {
        const std::size_t at = out.size();
        out.resize(at + 4 * t.size());
        std::memcpy(out.data() + at, t.data(), 4 * t.size());
    }
    return out;
}

std::map<std::string, tensor> tensors_of(const safetensors_file& f) {
    std::map<std::string, tensor> out;
    for (const auto& [name, e] : f.entries()) out.emplace(name, f.get(name));
    return out;
}

std::string load_error(const std::map<std::string, tensor>& ts, bool route) {
    const safetensors_file f = safetensors_file::parse(serialize(ts, weights(route).metadata()), "w.safetensors");
    proposal_net net(proposal_net_config::from_metadata(f.metadata()));
    try {
        net.load(f);
    } catch (const hype::parse_error& e) {
        return e.what();
    }
    return "";
}

TEST(NnProposalNet, MatchesPyTorchWithAndWithoutTheRouteEmbedding) {
    for (const bool route : {true, false}) {
        proposal_net net = loaded(route);
        EXPECT_EQ(net.config().route_embedding, route);
        for (const char* c : {"a", "b"}) {
            const proposal_net_input in = input_of(route, c, net.config());
            proposal_net_output out;
            net.forward(in, out);
            expect_matches(out, route, c);
        }
    }
}

TEST(NnProposalNet, ThreadsAndRepeatedCallsGiveTheSameResult) {
    proposal_net net = loaded(true);
    const proposal_net_input a = input_of(true, "a", net.config()), b = input_of(true, "b", net.config());
    proposal_net_output first, again, other;
    net.forward(a, first);
    net.forward(b, other);  // a different shape in between: the workspaces are reused
    net.forward(a, again);
    EXPECT_EQ(first.positions, again.positions);
    EXPECT_EQ(first.logits, again.logits);
    for (unsigned threads : {2u, 3u, 8u}) {
        hype::thread_pool pool(threads);
        proposal_net_output par;
        net.forward(a, par, &pool);
        expect_matches(par, true, "a");
        EXPECT_LE(worst(par.positions, first.positions), 1e-5) << threads;
        net.forward(b, par, &pool);
        expect_matches(par, true, "b");
    }
}

TEST(NnProposalNet, UnobservedStepsAndPaddingAreIgnored) {
    proposal_net net = loaded(true);
    proposal_net_input in = input_of(true, "a", net.config());
    const std::size_t T1 = net.config().history_steps + 1;
    // Agent 2 is unobserved at its first steps: NaN there changes nothing.
    ASSERT_EQ(in.valid[2 * T1], 0);
    in.positions[2 * T1 * 2] = std::numeric_limits<float>::quiet_NaN();
    in.headings[2 * T1] = std::numeric_limits<float>::infinity();
    proposal_net_output out;
    net.forward(in, out);
    expect_matches(out, true, "a");
    // An extra agent that is never observed and a lane segment out of reach change nothing either.
    proposal_net_input more = input_of(true, "a", net.config());
    proposal_net_input grown;
    grown.resize(net.config(), more.agents + 1, more.lane_segments + 1);
    std::copy(more.positions.begin(), more.positions.end(), grown.positions.begin());
    std::copy(more.headings.begin(), more.headings.end(), grown.headings.begin());
    std::copy(more.valid.begin(), more.valid.end(), grown.valid.begin());
    std::copy(more.lanes.begin(), more.lanes.end(), grown.lanes.begin());
    const float far[4] = {900.0f, 900.0f, 904.0f, 900.0f};
    std::copy(far, far + 4, grown.lanes.end() - 4);
    grown.route = more.route;
    net.forward(grown, out);
    expect_matches(out, true, "a");
}

// The velocity prior (hype's extension) adds the ego's step (its speed times the step duration) to every
// displacement's x: the same weights with and without it differ by (t ego_step, 0) at future step t, and
// the logits not at all; without the prior the step is ignored.
TEST(NnProposalNet, VelocityPriorAddsTheEgosConstantVelocity) {
    const safetensors_file& f = weights(true);
    const proposal_net_config plain_cfg = proposal_net_config::from_metadata(f.metadata(), f.name());
    ASSERT_FALSE(plain_cfg.velocity_prior);
    const std::size_t F = plain_cfg.future_steps, K = plain_cfg.modes;
    proposal_net plain(plain_cfg);
    plain.load(f);
    proposal_net_config prior_cfg = plain_cfg;
    prior_cfg.velocity_prior = true;
    proposal_net prior(prior_cfg);
    prior.load(f);
    proposal_net_input in = input_of(true, "a", plain_cfg);
    proposal_net_output base, ignored, out;
    plain.forward(in, base);
    for (const float step : {0.0f, 0.8f, 2.5f}) {
        in.ego_step = step;
        plain.forward(in, ignored);
        EXPECT_EQ(ignored.positions, base.positions) << step;
        prior.forward(in, out);
        ASSERT_EQ(out.positions.size(), K * F * 2);
        EXPECT_EQ(out.logits, base.logits) << step;
        double worst_x = 0.0, worst_y = 0.0;
        for (std::size_t k = 0; k < K; ++k)
            for (std::size_t t = 0; t < F; ++t) {
                const std::size_t i = (k * F + t) * 2;
                worst_x = std::max(worst_x, std::abs(static_cast<double>(out.positions[i] - base.positions[i]) - static_cast<double>(t + 1) * step));
                worst_y = std::max(worst_y, static_cast<double>(std::abs(out.positions[i + 1] - base.positions[i + 1])));
            }
        EXPECT_LE(worst_x, 1e-4) << step;
        EXPECT_EQ(worst_y, 0.0) << step;
    }
    in.ego_step = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(prior.forward(in, out), hype::invalid_argument);
    EXPECT_NO_THROW(plain.forward(in, out));  // not read without the prior
    // The metadata key is optional (older files), read back when present, and checked.
    auto meta = f.metadata();
    EXPECT_EQ(meta.count("velocity_prior"), 0u);
    EXPECT_EQ(plain_cfg.metadata().count("velocity_prior"), 0u);
    EXPECT_TRUE(proposal_net_config::from_metadata(prior_cfg.metadata()).velocity_prior);
    meta["velocity_prior"] = "false";
    EXPECT_FALSE(proposal_net_config::from_metadata(meta).velocity_prior);
    meta["velocity_prior"] = "1";
    EXPECT_THROW((void)proposal_net_config::from_metadata(meta), hype::parse_error);
}

TEST(NnProposalNet, WeightFileErrorsNameTheTensor) {
    const auto good = tensors_of(weights(true));
    EXPECT_EQ(load_error(good, true), "");

    auto missing = good;
    missing.erase("al.attn.in_proj_weight");
    std::string e = load_error(missing, true);
    EXPECT_NE(e.find("missing tensor 'al.attn.in_proj_weight'"), std::string::npos) << e;

    auto wrong = good;
    wrong["temporal.pos_embed"] = tensor({10, 16});
    e = load_error(wrong, true);
    EXPECT_NE(e.find("temporal.pos_embed"), std::string::npos) << e;

    auto extra = good;
    extra["decoder.bonus"] = tensor({3});
    e = load_error(extra, true);
    EXPECT_NE(e.find("unexpected tensor 'decoder.bonus'"), std::string::npos) << e;

    // Route weights in a file for a configuration without the route embedding are extra tensors.
    std::map<std::string, std::string> meta = weights(true).metadata();
    meta["route_embedding"] = "false";
    const safetensors_file f = safetensors_file::parse(serialize(good, meta), "m0.safetensors");
    proposal_net m0(proposal_net_config::from_metadata(f.metadata()));
    EXPECT_THROW(m0.load(f), hype::parse_error);
    // And the M0 file lacks them for a configuration with it.
    proposal_net with(proposal_net_config::from_metadata(weights(true).metadata()));
    try {
        with.load(weights(false));
        ADD_FAILURE() << "loaded the wrong file";
    } catch (const hype::parse_error& err) {
        EXPECT_NE(std::string(err.what()).find("proposal_noroute.safetensors"), std::string::npos) << err.what();
    }
}

TEST(NnProposalNet, ConfigurationIsValidated) {
    auto bad = [](auto edit) {
        proposal_net_config c;
        edit(c);
        return c;
    };
    EXPECT_NO_THROW(proposal_net_config{}.validate());
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.heads = 3; })), hype::invalid_argument);
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.embed = 0; })), hype::invalid_argument);
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.radius = -1.0; })), hype::invalid_argument);
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.radius = std::nan(""); })), hype::invalid_argument);
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.modes = 0; })), hype::invalid_argument);
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.temporal_layers = 0; })), hype::invalid_argument);
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.global_layers = 0; })), hype::invalid_argument);
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.history_steps = 0; })), hype::invalid_argument);
    EXPECT_THROW(proposal_net(bad([](proposal_net_config& c) { c.route_waypoints = 0; })), hype::invalid_argument);
    EXPECT_NO_THROW(proposal_net(bad([](proposal_net_config& c) {
        c.route_waypoints = 0;
        c.route_embedding = false;
    })));
    // Metadata: missing and unreadable fields are parse errors; bad values invalid arguments.
    auto meta = weights(true).metadata();
    EXPECT_EQ(proposal_net_config::from_metadata(meta).embed, 16u);
    auto m = meta;
    m.erase("radius");
    EXPECT_THROW((void)proposal_net_config::from_metadata(m), hype::parse_error);
    m = meta;
    m["embed"] = "16.5";
    EXPECT_THROW((void)proposal_net_config::from_metadata(m), hype::parse_error);
    m = meta;
    m["route_embedding"] = "yes";
    EXPECT_THROW((void)proposal_net_config::from_metadata(m), hype::parse_error);
    m = meta;
    m["heads"] = "5";
    EXPECT_THROW((void)proposal_net_config::from_metadata(m), hype::invalid_argument);
    // from_file reads the configuration from the metadata.
    proposal_net net = proposal_net::from_file(net_data("proposal_noroute.safetensors"));
    EXPECT_FALSE(net.config().route_embedding);
    EXPECT_EQ(net.config().heads, 4u);
}

TEST(NnProposalNet, BadInputsAreRejected) {
    proposal_net net = loaded(true);
    const proposal_net_config& cfg = net.config();
    const std::size_t T1 = cfg.history_steps + 1;
    const proposal_net_input good = input_of(true, "a", cfg);
    proposal_net_output out;
    {
        proposal_net unloaded(cfg);
        EXPECT_THROW(unloaded.forward(good, out), hype::invalid_argument);
    }
    auto expect_bad = [&](auto edit, const char* what) {
        proposal_net_input in = good;
        edit(in);
        EXPECT_THROW(net.forward(in, out), hype::invalid_argument) << what;
    };
    expect_bad([](proposal_net_input& in) { in.agents = 0; }, "no agents");
    expect_bad([](proposal_net_input& in) { in.positions.pop_back(); }, "short positions");
    expect_bad([](proposal_net_input& in) { in.lane_segments += 1; }, "lane count");
    expect_bad([](proposal_net_input& in) { in.route.resize(3); }, "route size");
    expect_bad([&](proposal_net_input& in) { in.valid[T1 - 1] = 0; }, "ego not observed now");
    expect_bad([&](proposal_net_input& in) { in.positions[2 * (T1 + 3)] = std::nanf(""); }, "NaN position");
    expect_bad([&](proposal_net_input& in) { in.headings[T1 - 1] = std::numeric_limits<float>::infinity(); }, "inf heading");
    expect_bad([](proposal_net_input& in) { in.lanes[5] = std::nanf(""); }, "NaN lane");
    expect_bad([](proposal_net_input& in) { in.route[4] = std::nanf(""); }, "NaN route");
}

TEST(NnProposalNet, RandomInitializationIsDeterministicAndFinite) {
    proposal_net_config cfg;  // the paper's configuration
    proposal_net a(cfg), b(cfg);
    a.init_random(7);
    b.init_random(7);
    proposal_net_input in = input_of(true, "a", loaded(true).config());
    // Route of the right length for this configuration.
    in.route.resize(cfg.route_waypoints * 3);
    for (std::size_t k = 0; k < cfg.route_waypoints; ++k) {
        in.route[3 * k] = 2.0f * static_cast<float>(k);
        in.route[3 * k + 1] = in.route[3 * k + 2] = 0.0f;
    }
    proposal_net_output oa, ob;
    a.forward(in, oa);
    b.forward(in, ob);
    EXPECT_EQ(oa.positions, ob.positions);
    EXPECT_EQ(oa.logits, ob.logits);
    ASSERT_EQ(oa.positions.size(), 3u * 30u * 2u);
    for (float v : oa.positions) EXPECT_TRUE(std::isfinite(v));
}

TEST(NnProposalNet, AdapterSmoothsJitterAndKeepsLowDegreePaths) {
    hype::nn::proposal_net net;
    net.init_random(2);
    hype::proposal_net_model model(std::move(net));
    ASSERT_EQ(model.config().smoothing_degree, 4u);
    // A quartic path through the origin is reproduced.
    std::vector<hype::pose2> p(31), q;
    for (int t = 1; t <= 30; ++t) {
        const double s = 0.1 * t;
        p[static_cast<std::size_t>(t)] = {8.0 * s + 0.5 * s * s, 0.2 * s * s * s - 0.03 * s * s * s * s, 0.0};
    }
    q = p;
    model.smooth(q);
    for (std::size_t t = 0; t < p.size(); ++t) {
        EXPECT_NEAR(q[t].x, p[t].x, 1e-9);
        EXPECT_NEAR(q[t].y, p[t].y, 1e-9);
    }
    // Step-to-step jitter of 5 cm on a straight line is mostly gone, and the origin stays.
    for (std::size_t t = 1; t < p.size(); ++t) p[t] = {0.8 * static_cast<double>(t), t % 2 ? 0.05 : -0.05, 0.0};
    q = p;
    model.smooth(q);
    EXPECT_EQ(q[0].x, 0.0);
    EXPECT_EQ(q[0].y, 0.0);
    for (std::size_t t = 1; t < q.size(); ++t) EXPECT_LT(std::abs(q[t].y), 0.03) << t;
    // Degree 0: unchanged.
    hype::nn::proposal_net net0;
    net0.init_random(2);
    hype::proposal_net_model_config c;
    c.smoothing_degree = 0;
    hype::proposal_net_model raw(std::move(net0), c);
    q = p;
    raw.smooth(q);
    for (std::size_t t = 0; t < p.size(); ++t) EXPECT_EQ(q[t].y, p[t].y);
    c.smoothing_degree = 9;
    hype::nn::proposal_net net9;
    net9.init_random(2);
    EXPECT_THROW(hype::proposal_net_model(std::move(net9), c), hype::invalid_argument);
}

#ifdef HYPE_PROPOSAL_TEST_IO
TEST(NnProposalNet, AdapterOnARealSceneReturnsKProposalsFromTheOrigin) {
    const hype::scene sc = hype::io::read_commonroad(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad/USA_Lanker-1_1_T-1.xml");
    const std::size_t ego = hype::choose_ego(sc);
    const auto steps = hype::planning_steps(sc, ego);
    ASSERT_FALSE(steps.empty());
    const hype::planning_case pc = hype::make_case(sc, ego, steps.front());
    const hype::route rt = hype::logged_route(pc);
    for (const bool route : {true, false}) {
        hype::proposal_net_model_config p;
        p.max_agents = 8;
        p.max_lane_segments = 40;
        hype::proposal_net_model model(loaded(route), p);
        for (std::size_t k = 1; k <= 3; ++k) {
            const auto props = model.propose(pc, rt, k);
            ASSERT_EQ(props.size(), k);
            ASSERT_NO_FATAL_FAILURE(hype_test::expect_ego_frame_proposals(props));
            for (const auto& pr : props) {
                EXPECT_EQ(pr.traj.states[0].heading, 0.0);
                EXPECT_DOUBLE_EQ(pr.traj.dt, 0.1);
            }
            for (std::size_t i = 1; i < k; ++i) EXPECT_GE(props[i - 1].score, props[i].score);
            // Deterministic.
            const auto again = model.propose(pc, rt, k);
            for (std::size_t i = 0; i < k; ++i) {
                EXPECT_EQ(again[i].score, props[i].score);
                EXPECT_EQ(again[i].traj.states.back(), props[i].traj.states.back());
            }
        }
        // The input: the ego first at the origin, the others nearest first, at most the limits.
        const auto& in = model.last_input();
        const std::size_t T1 = 11;
        EXPECT_LE(in.agents, 8u);
        EXPECT_EQ(in.agents, std::min<std::size_t>(8, 1 + pc.others.size()));
        EXPECT_NEAR(in.positions[(T1 - 1) * 2], 0.0f, 1e-4);
        EXPECT_NEAR(in.positions[(T1 - 1) * 2 + 1], 0.0f, 1e-4);
        float last = 0.0f;
        for (std::size_t n = 1; n < in.agents; ++n) {
            const float x = in.positions[(n * T1 + T1 - 1) * 2], y = in.positions[(n * T1 + T1 - 1) * 2 + 1];
            EXPECT_GE(std::hypot(x, y), last - 1e-3f);
            last = std::hypot(x, y);
        }
        EXPECT_GT(in.lane_segments, 0u);
        EXPECT_LE(in.lane_segments, 40u);
        for (std::size_t m = 0; m < in.lane_segments; ++m) EXPECT_LE(std::hypot(in.lanes[4 * m], in.lanes[4 * m + 1]), 50.0f + 1e-3f);
        if (route) {
            EXPECT_NEAR(in.route[0], 0.0f, 5.0f);  // the ego's projection onto its own route
            EXPECT_GT(in.route[3 * 7], in.route[0]);  // waypoints ahead
        }
    }
    // A model with the paper's configuration and random weights, two threads.
    hype::nn::proposal_net big;
    big.init_random(3);
    hype::proposal_net_model_config p2;
    p2.threads = 2;
    hype::proposal_net_model model(std::move(big), p2);
    const auto props = model.propose(pc, rt, 3);
    ASSERT_EQ(props.size(), 3u);
    for (const auto& pr : props) {
        ASSERT_EQ(pr.traj.states.size(), 31u);
        for (const auto& s : pr.traj.states) ASSERT_TRUE(s.is_finite());
    }
}

TEST(NnProposalNet, AdapterRejectsBadRequests) {
    const hype::scene sc = hype::io::read_commonroad(std::filesystem::path(HYPE_TEST_DATA_DIR) / "commonroad/USA_Lanker-1_1_T-1.xml");
    const std::size_t ego = hype::choose_ego(sc);
    const hype::planning_case pc = hype::make_case(sc, ego, hype::planning_steps(sc, ego).front());
    const hype::route rt = hype::logged_route(pc);
    hype::proposal_net_model model(loaded(true));
    EXPECT_THROW((void)model.propose(pc, rt, 0), hype::invalid_argument);
    EXPECT_THROW((void)model.propose(pc, rt, 4), hype::invalid_argument);
    EXPECT_THROW((void)model.propose(hype::planning_case{}, rt, 1), hype::invalid_argument);
    hype::planning_case nan_case = pc;
    nan_case.history[3].x = std::nan("");
    EXPECT_THROW((void)model.propose(nan_case, rt, 1), hype::invalid_argument);
    // Without a route the waypoints run straight ahead; it still proposes.
    EXPECT_EQ(model.propose(pc, hype::route{}, 2).size(), 2u);
    EXPECT_THROW(hype::proposal_net_model(proposal_net(loaded(true).config())), hype::invalid_argument);
    hype::proposal_net_model_config p;
    p.max_agents = 0;
    EXPECT_THROW(hype::proposal_net_model(loaded(true), p), hype::invalid_argument);
}
#else
TEST(ProposalNetOnARealScene, NeedsTheCommonRoadReader) { GTEST_SKIP() << "hype::io (pugixml) is not available"; }
#endif

}  // namespace
