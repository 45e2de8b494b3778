// The ego-conditioned U-Net against PyTorch (fixtures exported by tools/nn/export_unet_fixtures.py from
// tools/nn/unet.py with random weights), its split into encode / decode, its SIMD kernels and threads,
// the occupancy adapter, and its errors. Tolerance: 1e-4 absolute on the probabilities.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <hype/core/thread_pool.hpp>
#include <hype/nn/unet.hpp>
#include <hype/models/unet_occupancy.hpp>

namespace {

using hype::nn::ego_unet;
using hype::nn::safetensors_file;
using hype::nn::tensor;
using hype::nn::unet_config;

std::filesystem::path unet_data(const std::string& name) { return std::filesystem::path(HYPE_TEST_DATA_DIR) / "nn" / name; }

struct fixture {
    std::string name;
    unet_config cfg;
    safetensors_file weights, io;
    tensor x, e0, e1, y0, y1;
    std::size_t H = 0, W = 0;
};

unet_config make_config(std::size_t in, std::size_t ego, std::size_t out, std::vector<std::size_t> widths, bool cond,
                        std::size_t f) {
    unet_config c;
    c.in_channels = in;
    c.ego_channels = ego;
    c.out_channels = out;
    c.widths = std::move(widths);
    c.conditioned = cond;
    c.downsample = f;
    return c;
}

const std::vector<fixture>& unet_fixtures() {
    static const std::vector<fixture> all = [] {
        std::vector<fixture> v;
        const std::map<std::string, unet_config> configs{
            {"paper_channels", make_config(26, 30, 30, {4, 8, 16}, true, 1)},
            {"depth4", make_config(5, 3, 4, {4, 8, 16, 32}, true, 1)},
            {"unconditioned_f2", make_config(5, 3, 4, {4, 8, 16}, false, 2)},
            {"f4", make_config(5, 3, 4, {4, 8, 16}, true, 4)},
        };
        for (const auto& [name, cfg] : configs) {
            fixture f{name, cfg, safetensors_file::read(unet_data("unet_" + name + ".safetensors")),
                      safetensors_file::read(unet_data("unet_" + name + "_io.safetensors")), {}, {}, {}, {}, {}, 0, 0};
            f.x = f.io.get("x");
            f.e0 = f.io.get("e0");
            f.e1 = f.io.get("e1");
            f.y0 = f.io.get("y0");
            f.y1 = f.io.get("y1");
            f.H = f.x.dim(1);
            f.W = f.x.dim(2);
            v.push_back(std::move(f));
        }
        return v;
    }();
    return all;
}

double max_abs_diff(const float* a, const float* b, std::size_t n) {
    double worst = 0.0;
    for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, static_cast<double>(std::abs(a[i] - b[i])));
    return worst;
}

void expect_close(const tensor& got, const tensor& want, const std::string& what, double tol = 1e-4) {
    ASSERT_EQ(got.dims(), want.dims()) << what;
    EXPECT_LE(max_abs_diff(got.data(), want.data(), got.size()), tol) << what;
}

bool identical(const tensor& a, const tensor& b) {
    return a.dims() == b.dims() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(UNet, ConfigurationsComeFromTheMetadata) {
    for (const fixture& f : unet_fixtures()) EXPECT_EQ(unet_config::from_metadata(f.weights), f.cfg) << f.name;
}

TEST(UNet, EncodeOnceDecodeTwiceMatchesPyTorch) {
    for (const fixture& f : unet_fixtures()) {
        ego_unet net(f.cfg);
        net.load(f.weights);
        net.encode(f.x.data(), f.H, f.W);
        tensor y;
        net.decode(f.e0.data(), y);
        expect_close(y, f.y0, f.name + " y0");
        net.decode(f.e1.data(), y);
        expect_close(y, f.y1, f.name + " y1");
        // The coarse output is the upsampled one's every f-th cell.
        const tensor& coarse = net.decode(f.e1.data());
        const std::size_t s = f.cfg.downsample;
        ASSERT_EQ(coarse.dims(), (hype::nn::shape{f.cfg.out_channels, f.H / s, f.W / s}));
        for (std::size_t c = 0; c < f.cfg.out_channels; ++c)
            for (std::size_t r = 0; r < f.H; ++r)
                for (std::size_t k = 0; k < f.W; ++k)
                    ASSERT_EQ(y[(c * f.H + r) * f.W + k], coarse[(c * (f.H / s) + r / s) * (f.W / s) + k / s]);
    }
}

TEST(UNet, SplitDecodesEqualFullForwards) {
    for (const fixture& f : unet_fixtures()) {
        ego_unet net(f.cfg);
        net.load(f.weights);
        tensor a0, a1, b0, b1;
        net.encode(f.x.data(), f.H, f.W);
        net.decode(f.e0.data(), a0);
        net.decode(f.e1.data(), a1);
        net.forward(f.x.data(), f.e0.data(), f.H, f.W, b0);
        net.forward(f.x.data(), f.e1.data(), f.H, f.W, b1);
        EXPECT_TRUE(identical(a0, b0)) << f.name;
        EXPECT_TRUE(identical(a1, b1)) << f.name;
        if (f.cfg.conditioned)
            EXPECT_FALSE(identical(a0, a1)) << f.name << ": the proposal must change the prediction";
        else
            EXPECT_TRUE(identical(a0, a1)) << f.name << ": the unconditioned network ignores E";
    }
}

TEST(UNet, ThreadsGiveTheSameBits) {
    hype::thread_pool pool(3);
    for (const fixture& f : unet_fixtures()) {
        ego_unet one(f.cfg), many(f.cfg);
        one.load(f.weights);
        many.load(f.weights);
        many.set_thread_pool(&pool);
        tensor a, b;
        one.forward(f.x.data(), f.e0.data(), f.H, f.W, a);
        many.forward(f.x.data(), f.e0.data(), f.H, f.W, b);
        EXPECT_TRUE(identical(a, b)) << f.name;
    }
}

TEST(UNet, EverySimdKernelMatchesPyTorch) {
    using hype::nn::conv_simd;
    for (conv_simd s : {conv_simd::portable, conv_simd::avx2, conv_simd::avx512}) {
        if (!hype::nn::conv_simd_supported(s)) continue;
        for (const fixture& f : unet_fixtures()) {
            ego_unet net(f.cfg);
            net.load(f.weights);
            net.set_simd(s);
            tensor y;
            net.forward(f.x.data(), f.e0.data(), f.H, f.W, y);
            expect_close(y, f.y0, f.name + " kernel " + std::to_string(static_cast<int>(s)));
        }
    }
}

// ---- the occupancy adapter -------------------------------------------------------------------------

hype::grid_spec grid_of(const fixture& f) {
    hype::grid_spec g;
    g.rows = static_cast<int>(f.H);
    g.cols = static_cast<int>(f.W);
    g.resolution = 0.5;
    g.x_min = -0.25 * static_cast<double>(f.W);
    g.y_min = -0.25 * static_cast<double>(f.H);
    return g;
}

hype::raster_tensor raster_of(const tensor& t, const hype::grid_spec& g) {
    hype::raster_tensor r(static_cast<int>(t.dim(0)), g);
    auto d = r.mutable_data();
    std::copy(t.values().begin(), t.values().end(), d.begin());
    return r;
}

const fixture& find(const std::string& name) {
    for (const fixture& f : unet_fixtures())
        if (f.name == name) return f;
    throw std::runtime_error("no fixture " + name);
}

TEST(UNetOccupancy, WritesTheNetworkOutputIntoTheVolume) {
    for (const char* name : {"paper_channels", "f4"}) {
        const fixture& f = find(name);
        for (unsigned threads : {1u, 2u}) {
            hype::unet_occupancy model(f.weights, threads);
            EXPECT_EQ(model.config(), f.cfg);
            const hype::grid_spec g = grid_of(f);
            const hype::raster_tensor x = raster_of(f.x, g), e0 = raster_of(f.e0, g), e1 = raster_of(f.e1, g);
            hype::occupancy_context ctx;
            ctx.inputs = &x;
            ctx.grid = g;
            ctx.steps = f.cfg.out_channels;
            model.encode(ctx);
            hype::occupancy_volume out0, out1;
            const hype::proposal p;
            model.decode(ctx, p, &e0, out0);
            model.decode(ctx, p, &e1, out1);
            ASSERT_EQ(out0.steps(), ctx.steps);
            ASSERT_EQ(out0.grid(), g);
            EXPECT_LE(max_abs_diff(out0.data().data(), f.y0.data(), f.y0.size()), 1e-4) << name;
            EXPECT_LE(max_abs_diff(out1.data().data(), f.y1.data(), f.y1.size()), 1e-4) << name;
            EXPECT_EQ(out0.written_cells(), f.y0.size()) << "every cell goes through row()";
            out0.clear();
            EXPECT_EQ(out0.written_cells(), 0u);
            for (float v : out0.data()) ASSERT_EQ(v, 0.0f);

            // Fewer steps than the network predicts: the first ones; predict() = encode + decode.
            ctx.steps = 2;
            hype::occupancy_volume few;
            model.predict(ctx, p, &e0, few);
            ASSERT_EQ(few.steps(), 2u);
            EXPECT_LE(max_abs_diff(few.data().data(), f.y0.data(), few.data().size()), 1e-4);
        }
    }
}

TEST(UNetOccupancy, ClearErrorsForMissingOrMismatchedRasters) {
    const fixture& f = find("paper_channels");
    hype::unet_occupancy model(f.weights);
    const hype::grid_spec g = grid_of(f);
    const hype::raster_tensor x = raster_of(f.x, g), e = raster_of(f.e0, g);
    hype::occupancy_context ctx;
    ctx.grid = g;
    ctx.steps = 30;
    const hype::proposal p;
    hype::occupancy_volume out;
    EXPECT_THROW(model.decode(ctx, p, &e, out), hype::invalid_argument);  // before encode
    EXPECT_THROW(model.encode(ctx), hype::invalid_argument);              // no X (rasterize off)
    ctx.inputs = &e;
    EXPECT_THROW(model.encode(ctx), hype::invalid_argument);  // 30 channels, not 26
    hype::grid_spec other = g;
    other.resolution = 0.25;
    const hype::raster_tensor x_other = raster_of(f.x, other);
    ctx.inputs = &x_other;
    EXPECT_THROW(model.encode(ctx), hype::invalid_argument);  // another grid
    ctx.inputs = &x;
    model.encode(ctx);
    EXPECT_THROW(model.decode(ctx, p, nullptr, out), hype::invalid_argument);  // no E
    EXPECT_THROW(model.decode(ctx, p, &x, out), hype::invalid_argument);       // 26 channels, not 30
    ctx.steps = 31;
    EXPECT_THROW(model.decode(ctx, p, &e, out), hype::invalid_argument);  // more steps than outputs
    ctx.steps = 30;
    EXPECT_NO_THROW(model.decode(ctx, p, &e, out));
    // A grid the U-Net cannot halve twice.
    hype::grid_spec odd = g;
    odd.rows = 18;
    hype::raster_tensor x_odd(26, odd);
    ctx.inputs = &x_odd;
    ctx.grid = odd;
    EXPECT_THROW(model.encode(ctx), hype::invalid_argument);
}

// ---- weight files and input sizes ------------------------------------------------------------------

// A safetensors file in memory: name -> (dtype "F32" or "I32", shape, values).
struct entry {
    std::string dtype;
    std::vector<std::size_t> shape;
    std::vector<float> values;
};

safetensors_file make_file(const std::map<std::string, entry>& entries, const std::map<std::string, std::string>& meta) {
    std::string header = "{";
    std::size_t offset = 0;
    std::vector<std::uint8_t> body;
    for (const auto& [name, e] : entries) {
        if (header.size() > 1) header += ",";
        header += "\"" + name + "\":{\"dtype\":\"" + e.dtype + "\",\"shape\":[";
        for (std::size_t i = 0; i < e.shape.size(); ++i) {
            if (i) header += ",";
            header += std::to_string(e.shape[i]);
        }
        header += "],\"data_offsets\":[" + std::to_string(offset) + "," + std::to_string(offset + 4 * e.values.size()) + "]}";
        for (float v : e.values) {
            std::uint32_t u = 0;
            if (e.dtype == "F32") {
                std::memcpy(&u, &v, 4);
            } else {
                const auto i = static_cast<std::int32_t>(v);
                std::memcpy(&u, &i, 4);
            }
            for (int b = 0; b < 4; ++b) body.push_back(static_cast<std::uint8_t>((u >> (8 * b)) & 0xffu));
        }
        offset += 4 * e.values.size();
    }
    if (!meta.empty()) {
        header += ",\"__metadata__\":{";
        bool first = true;
        for (const auto& [k, v] : meta) {
            header += (first ? "\"" : ",\"") + k + "\":\"" + v + "\"";
            first = false;
        }
        header += "}";
    }
    header += "}";
    std::vector<std::uint8_t> bytes(8);
    for (int b = 0; b < 8; ++b) bytes[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>((header.size() >> (8 * b)) & 0xffu);
    bytes.insert(bytes.end(), header.begin(), header.end());
    bytes.insert(bytes.end(), body.begin(), body.end());
    return safetensors_file::parse(std::move(bytes), "edited.safetensors");
}

std::map<std::string, entry> entries_of(const safetensors_file& f) {
    std::map<std::string, entry> out;
    for (const auto& [name, e] : f.entries()) {
        const tensor t = f.get(name);
        out[name] = entry{"F32", std::vector<std::size_t>(e.dims.d.begin(), e.dims.d.begin() + static_cast<long>(e.dims.rank)),
                          std::vector<float>(t.values().begin(), t.values().end())};
    }
    return out;
}

void expect_parse_error_naming(const unet_config& cfg, const safetensors_file& f, const std::string& tensor_name) {
    ego_unet net(cfg);
    try {
        net.load(f);
        ADD_FAILURE() << "no error for " << tensor_name;
    } catch (const hype::parse_error& e) {
        EXPECT_NE(std::string(e.what()).find("'" + tensor_name + "'"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(net.loaded());
    EXPECT_THROW(net.encode(nullptr, 16, 16), hype::invalid_argument);
}

TEST(UNet, LoadNamesTheMissingWrongOrExtraTensor) {
    const fixture& f = find("paper_channels");
    const auto base = entries_of(f.weights);
    const auto& meta = f.weights.metadata();
    {
        auto e = base;
        e.erase("dec.1.0.bias");
        expect_parse_error_naming(f.cfg, make_file(e, meta), "dec.1.0.bias");
    }
    {
        auto e = base;
        e["down.2.0.weight"].shape = {16, 8, 1, 9};  // same count, wrong shape
        expect_parse_error_naming(f.cfg, make_file(e, meta), "down.2.0.weight");
    }
    {
        auto e = base;
        e["up.0.weight"].dtype = "I32";
        expect_parse_error_naming(f.cfg, make_file(e, meta), "up.0.weight");
    }
    {
        auto e = base;
        e["dec.2.0.weight"] = entry{"F32", {1}, {0.0f}};  // a level the configuration does not have
        expect_parse_error_naming(f.cfg, make_file(e, meta), "dec.2.0.weight");
    }
    // Weights of another configuration: the unconditioned network has no E channels in dec.<l>.0.
    unet_config uncond = f.cfg;
    uncond.conditioned = false;
    expect_parse_error_naming(uncond, f.weights, "dec.0.0.weight");
    // The unchanged file loads, and with a prefix only the prefixed tensors count.
    ego_unet net(f.cfg);
    EXPECT_NO_THROW(net.load(make_file(base, meta)));
    std::map<std::string, entry> prefixed;
    for (const auto& [k, v] : base) prefixed["occ." + k] = v;
    prefixed["other.weight"] = entry{"F32", {1}, {1.0f}};
    EXPECT_NO_THROW(net.load(make_file(prefixed, {}), "occ."));
    EXPECT_TRUE(net.loaded());
    // Metadata errors.
    auto bad = meta;
    bad["widths"] = "4,x,16";
    EXPECT_THROW((void)unet_config::from_metadata(make_file(base, bad)), hype::parse_error);
    bad = meta;
    bad.erase("downsample");
    EXPECT_THROW((void)unet_config::from_metadata(make_file(base, bad)), hype::parse_error);
}

TEST(UNet, InvalidConfigurationsAndSizesAreRejected) {
    unet_config c;
    EXPECT_NO_THROW(c.validate());
    EXPECT_EQ(c.size_multiple(), 8u);
    c.downsample = 3;
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    c.downsample = 4;
    EXPECT_EQ(c.size_multiple(), 32u);
    c.widths = {16};
    EXPECT_THROW(ego_unet{c}, hype::invalid_argument);
    c.widths = {16, 0};
    EXPECT_THROW(c.validate(), hype::invalid_argument);
    c = unet_config{};
    c.in_channels = 0;
    EXPECT_THROW(c.validate(), hype::invalid_argument);

    const fixture& f = find("depth4");  // multiples of 8
    ego_unet net(f.cfg);
    EXPECT_THROW(net.encode(f.x.data(), f.H, f.W), hype::invalid_argument);  // not loaded
    net.load(f.weights);
    EXPECT_THROW((void)net.decode(f.e0.data()), hype::invalid_argument);  // before encode
    EXPECT_THROW(net.encode(f.x.data(), 44, 40), hype::invalid_argument);
    EXPECT_THROW(net.encode(f.x.data(), 48, 0), hype::invalid_argument);
    EXPECT_THROW(net.encode(nullptr, 48, 40), hype::invalid_argument);
    net.encode(f.x.data(), f.H, f.W);
    EXPECT_THROW((void)net.decode(static_cast<const float*>(nullptr)), hype::invalid_argument);  // conditioned
    hype::grid_spec g;
    g.rows = 48;
    g.cols = 40;
    const hype::raster_tensor wrong_channels(4, g);
    EXPECT_THROW(net.encode(wrong_channels), hype::invalid_argument);
    EXPECT_THROW((void)net.decode(wrong_channels), hype::invalid_argument);
    g.cols = 48;
    const hype::raster_tensor wrong_size(3, g);
    EXPECT_THROW((void)net.decode(wrong_size), hype::invalid_argument);
}

}  // namespace
