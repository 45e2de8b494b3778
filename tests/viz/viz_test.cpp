#include <gtest/gtest.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <hype/viz/png.hpp>
#include <hype/viz/raster_canvas.hpp>
#include <hype/viz/svg.hpp>

namespace {

// Both canvases are Canvas; a type missing a primitive is not. draw_trajectory takes any range of planar
// states, not only spans.
struct canvas_without_image {
    hype::aabb v;
    const hype::aabb& view() const { return v; }
    void polygon(std::span<const hype::vec2>, const hype::viz::style&) {}
    void polyline(std::span<const hype::vec2>, const hype::viz::style&) {}
    void box(const hype::pose2&, double, double, const hype::viz::style&) {}
    void circle(const hype::vec2&, double, const hype::viz::style&) {}
    void text(const hype::vec2&, const std::string&, double, const std::string&) {}
};
static_assert(hype::viz::Canvas<hype::viz::svg_canvas> && hype::viz::Canvas<hype::viz::raster_canvas>);
static_assert(!hype::viz::Canvas<canvas_without_image>);
template <class R>
concept drawable = requires(hype::viz::svg_canvas& c, const R& r) { hype::viz::draw_trajectory(c, r, "#000000"); };
static_assert(drawable<std::vector<hype::ego_state>> && drawable<std::vector<hype::pose2>>);
static_assert(!drawable<std::vector<double>>);

std::uint32_t be32(const std::vector<std::uint8_t>& b, std::size_t at) {
    return (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) | (std::uint32_t{b[at + 2]} << 8) | b[at + 3];
}

TEST(Png, KnownChecksumsAndBase64Vectors) {
    const std::string iend = "IEND";
    const std::vector<std::uint8_t> iend_bytes(iend.begin(), iend.end());
    EXPECT_EQ(hype::viz::detail::crc32(iend_bytes), 0xAE426082u);  // the CRC every PNG ends with
    const std::string s = "123456789";
    EXPECT_EQ(hype::viz::detail::crc32(std::vector<std::uint8_t>(s.begin(), s.end())), 0xCBF43926u);  // CRC-32 check value
    auto b64 = [](const std::string& x) { return hype::viz::base64(std::vector<std::uint8_t>(x.begin(), x.end())); };
    EXPECT_EQ(b64(""), "");
    EXPECT_EQ(b64("f"), "Zg==");
    EXPECT_EQ(b64("fo"), "Zm8=");
    EXPECT_EQ(b64("foo"), "Zm9v");
    EXPECT_EQ(b64("foobar"), "Zm9vYmFy");
}

TEST(Png, StructureOfAnEncodedImage) {
    const int w = 300, h = 250;  // > 65535 raw bytes: several stored blocks
    std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 3);
    for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>(i * 7);
    const auto png = hype::viz::encode_png(px, w, h, 3);
    const std::vector<std::uint8_t> sig{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    ASSERT_TRUE(std::equal(sig.begin(), sig.end(), png.begin()));
    EXPECT_EQ(be32(png, 8), 13u);  // IHDR length
    EXPECT_EQ(std::string(png.begin() + 12, png.begin() + 16), "IHDR");
    EXPECT_EQ(be32(png, 16), static_cast<std::uint32_t>(w));
    EXPECT_EQ(be32(png, 20), static_cast<std::uint32_t>(h));
    EXPECT_EQ(png[24], 8);  // bit depth
    EXPECT_EQ(png[25], 2);  // RGB
    // Walk the chunks and verify every CRC; the IDAT payload is a zlib stream of stored blocks whose
    // lengths add up to the raw scanlines.
    std::size_t at = 8, raw = 0;
    std::string last;
    while (at < png.size()) {
        const std::uint32_t len = be32(png, at);
        const std::string type(png.begin() + static_cast<std::ptrdiff_t>(at + 4), png.begin() + static_cast<std::ptrdiff_t>(at + 8));
        const std::vector<std::uint8_t> body(png.begin() + static_cast<std::ptrdiff_t>(at + 4),
                                             png.begin() + static_cast<std::ptrdiff_t>(at + 8 + len));
        EXPECT_EQ(hype::viz::detail::crc32(body), be32(png, at + 8 + len)) << type;
        if (type == "IDAT") {
            std::size_t z = at + 8 + 2;  // after the zlib header
            bool final_block = false;
            while (!final_block) {
                final_block = png[z] & 1;
                const std::size_t n = png[z + 1] | (std::size_t{png[z + 2]} << 8);
                const std::size_t nn = png[z + 3] | (std::size_t{png[z + 4]} << 8);
                EXPECT_EQ(n ^ 0xffff, nn);
                raw += n;
                z += 5 + n;
            }
        }
        last = type;
        at += 12 + len;
    }
    EXPECT_EQ(last, "IEND");
    EXPECT_EQ(raw, static_cast<std::size_t>(h) * (static_cast<std::size_t>(w) * 3 + 1));
    EXPECT_THROW((void)hype::viz::encode_png(px, w, h + 1, 3), hype::invalid_argument);
    EXPECT_THROW((void)hype::viz::encode_png(px, w, h, 2), hype::invalid_argument);
}

TEST(Svg, DrawsShapesInMetricCoordinatesWithYUp) {
    hype::aabb view;
    view.extend({-10.0, -5.0});
    view.extend({10.0, 5.0});
    hype::viz::svg_canvas canvas(view, 10.0);
    canvas.box({0.0, 0.0, 0.0}, 4.0, 2.0, {"#ff0000", "#000000", 1.0, 1.0, ""});
    canvas.circle({10.0, 5.0}, 1.0, {"#00ff00", "none", 0.0, 1.0, ""});
    canvas.text({0.0, 0.0}, "a < b & c", 10.0);
    const std::string s = canvas.str();
    EXPECT_NE(s.find("width=\"200\" height=\"100\""), std::string::npos);
    EXPECT_NE(s.find("<circle cx=\"200\" cy=\"0\" r=\"10\""), std::string::npos);  // top-right corner: y up
    EXPECT_NE(s.find("80.00,60.00"), std::string::npos);                         // box rear-right corner (-2, -1)
    EXPECT_NE(s.find("a &lt; b &amp; c"), std::string::npos);
    EXPECT_EQ(s.rfind("</svg>"), s.size() - 7);
    EXPECT_THROW((hype::viz::svg_canvas{hype::aabb{}, 1.0}), hype::invalid_argument);
}

TEST(RasterCanvas, FillsStrokesAndBlendsAtThePixelsTheGeometryCovers) {
    // 20 x 10 m at 2 px/m: 40 x 20 pixels, white; image row 0 is the top (y = 10).
    hype::aabb view;
    view.extend({0.0, 0.0});
    view.extend({20.0, 10.0});
    hype::viz::raster_canvas c(view, 2.0);
    ASSERT_EQ(c.width(), 40);
    ASSERT_EQ(c.height(), 20);
    auto px = [&](int col, int row) {
        const auto p = c.pixels();
        const std::size_t o = (static_cast<std::size_t>(row) * 40 + static_cast<std::size_t>(col)) * 3;
        return std::vector<int>{p[o], p[o + 1], p[o + 2]};
    };
    EXPECT_EQ(px(0, 0), (std::vector<int>{255, 255, 255}));
    // An opaque red box of 4 x 2 m centered at (5, 5), no stroke: pixels (8..11, 8..11) are red.
    c.box({5.0, 5.0, 0.0}, 4.0, 2.0, {"#ff0000", "none", 0.0, 1.0, ""});
    EXPECT_EQ(px(10, 10), (std::vector<int>{255, 0, 0}));
    EXPECT_EQ(px(6, 10), (std::vector<int>{255, 0, 0}));   // x = 3.25: inside [3, 7]
    EXPECT_EQ(px(5, 10), (std::vector<int>{255, 255, 255}));  // x = 2.75: outside
    EXPECT_EQ(px(10, 7), (std::vector<int>{255, 255, 255}));  // y = 6.25: above the box
    // Half-transparent blue over it blends.
    c.box({5.0, 5.0, 0.0}, 1.0, 1.0, {"#0000ff", "none", 0.0, 0.5, ""});
    EXPECT_EQ(px(10, 10), (std::vector<int>{128, 0, 128}));
    // A stroke of one pixel along y = 2.25 from x = 12 to 18.
    const std::vector<hype::vec2> line{{12.0, 2.25}, {18.0, 2.25}};
    c.polyline(line, {"none", "#00ff00", 1.0, 1.0, ""});
    EXPECT_EQ(px(30, 15), (std::vector<int>{0, 255, 0}));
    EXPECT_EQ(px(30, 13), (std::vector<int>{255, 255, 255}));
    // An RGBA image over the whole view: its alpha scales the opacity.
    std::vector<std::uint8_t> rgba(4 * 4 * 2, 0);
    for (std::size_t i = 0; i < 8; ++i) {
        rgba[4 * i + 1] = 255;
        rgba[4 * i + 3] = i == 0 ? 255 : 0;  // only the top-left sample is opaque
    }
    c.image(rgba, 4, 2, view, 1.0);
    EXPECT_EQ(px(0, 0), (std::vector<int>{0, 255, 0}));  // top-left quarter of the view is the first sample
    EXPECT_EQ(px(39, 19), (std::vector<int>{255, 255, 255}));
    // The PNG has the size and the signature.
    const auto png = c.png();
    ASSERT_GT(png.size(), 24u);
    EXPECT_EQ(png[1], 'P');
    EXPECT_EQ(be32(png, 16), 40u);
    EXPECT_EQ(be32(png, 20), 20u);
    // Bad colors are ignored (no fill), bad sizes refused.
    c.box({15.0, 5.0, 0.0}, 2.0, 2.0, {"red", "none", 0.0, 1.0, ""});
    EXPECT_EQ(px(30, 10), (std::vector<int>{255, 255, 255}));
    hype::aabb huge;
    huge.extend({0.0, 0.0});
    huge.extend({1e4, 10.0});
    EXPECT_THROW(hype::viz::raster_canvas(huge, 8.0), hype::invalid_argument);
    EXPECT_THROW(c.image(rgba, 3, 2, view, 1.0), hype::invalid_argument);
}

}  // namespace
