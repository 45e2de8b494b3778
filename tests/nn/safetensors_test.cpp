// The safetensors reader: valid files load, every malformed file is a clear error.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <type_traits>
#include <vector>

#include <hype/nn/json.hpp>
#include <hype/nn/safetensors.hpp>

namespace {

using hype::nn::safetensors_file;

std::vector<std::uint8_t> file_of(const std::string& header, const std::vector<std::uint8_t>& data) {
    std::vector<std::uint8_t> out;
    out.reserve(8 + header.size() + data.size());
    const std::uint64_t n = header.size();
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(n >> (8 * i)));
    for (char c : header) out.push_back(static_cast<std::uint8_t>(c));
    for (std::uint8_t b : data) out.push_back(b);
    return out;
}

std::vector<std::uint8_t> floats(std::initializer_list<float> v) {
    std::vector<std::uint8_t> out(v.size() * 4);
    std::size_t i = 0;
    for (float f : v) {
        std::memcpy(out.data() + 4 * i, &f, 4);  // the machines we build on are little-endian
        ++i;
    }
    return out;
}

std::string error_of(const std::vector<std::uint8_t>& bytes) {
    try {
        (void)safetensors_file::parse(bytes, "w.safetensors");
    } catch (const hype::parse_error& e) {
        return e.what();
    }
    return "";
}

const std::string valid_header =
    R"({"b":{"dtype":"F32","shape":[2],"data_offsets":[8,16]},"a":{"dtype":"F32","shape":[1,2],"data_offsets":[0,8]},"__metadata__":{"format":"pt"}})";

TEST(Safetensors, ReadsAValidFileInAnyKeyOrder) {
    const auto f = safetensors_file::parse(file_of(valid_header, floats({1, 2, 3, 4})), "w.safetensors");
    EXPECT_EQ(f.entries().size(), 2u);
    EXPECT_EQ(f.metadata().at("format"), "pt");
    const auto a = f.get("a");
    EXPECT_EQ(a.dims(), (hype::nn::shape{1, 2}));
    EXPECT_FLOAT_EQ(a[1], 2.0f);
    hype::nn::tensor b;
    f.load_into("b", b, {2});
    EXPECT_FLOAT_EQ(b[0], 3.0f);
    EXPECT_THROW(f.require_all_used(), hype::parse_error);  // "a" not loaded through load_into
    hype::nn::tensor a2;
    f.load_into("a", a2, {1, 2});
    EXPECT_NO_THROW(f.require_all_used());
}

TEST(Safetensors, ConvertsHalfBfloatAndDouble) {
    // F16 1.5 = 0x3e00, BF16 -2.0 = 0xc000, F64 0.25.
    std::vector<std::uint8_t> data{0x00, 0x3e, 0x00, 0xc0};
    double q = 0.25;
    std::vector<std::uint8_t> d(8);
    std::memcpy(d.data(), &q, 8);
    data.insert(data.end(), d.begin(), d.end());
    const std::string h =
        R"({"h":{"dtype":"F16","shape":[1],"data_offsets":[0,2]},"b":{"dtype":"BF16","shape":[1],"data_offsets":[2,4]},"d":{"dtype":"F64","shape":[1],"data_offsets":[4,12]}})";
    const auto f = safetensors_file::parse(file_of(h, data), "w");
    EXPECT_FLOAT_EQ(f.get("h")[0], 1.5f);
    EXPECT_FLOAT_EQ(f.get("b")[0], -2.0f);
    EXPECT_FLOAT_EQ(f.get("d")[0], 0.25f);
}

TEST(Safetensors, ConvertsSignedAndUnsignedIntegers) {
    // Little-endian two's complement: I8 -5, I16 -2 and 300, I32 -3, I64 -7; U8 200 (not sign-extended).
    const std::vector<std::uint8_t> data{0xfb,                    // I8 -5
                                         0xfe, 0xff, 0x2c, 0x01,  // I16 -2, 300
                                         0xfd, 0xff, 0xff, 0xff,  // I32 -3
                                         0xf9, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,  // I64 -7
                                         0xc8};                   // U8 200
    const std::string h =
        R"({"i8":{"dtype":"I8","shape":[1],"data_offsets":[0,1]},"i16":{"dtype":"I16","shape":[2],"data_offsets":[1,5]},)"
        R"("i32":{"dtype":"I32","shape":[1],"data_offsets":[5,9]},"i64":{"dtype":"I64","shape":[1],"data_offsets":[9,17]},)"
        R"("u8":{"dtype":"U8","shape":[1],"data_offsets":[17,18]}})";
    const auto f = safetensors_file::parse(file_of(h, data), "w");
    EXPECT_EQ(f.get("i8")[0], -5.0f);
    EXPECT_EQ(f.get("i16")[0], -2.0f);
    EXPECT_EQ(f.get("i16")[1], 300.0f);
    EXPECT_EQ(f.get("i32")[0], -3.0f);
    EXPECT_EQ(f.get("i64")[0], -7.0f);
    EXPECT_EQ(f.get("u8")[0], 200.0f);
}

TEST(Safetensors, MalformedFilesAreClearErrors) {
    const auto data = floats({1, 2, 3, 4});
    auto has = [](const std::string& msg, const std::string& part) {
        return msg.find(part) != std::string::npos && msg.find("w.safetensors") != std::string::npos;
    };
    EXPECT_TRUE(has(error_of({1, 2, 3}), "truncated"));  // not even the length
    auto too_long = file_of(valid_header, data);
    too_long[0] = 0xff;  // the header length points past the end
    EXPECT_TRUE(has(error_of(too_long), "truncated"));
    const auto whole = file_of(valid_header, data);
    const std::vector<std::uint8_t> cut(whole.begin(), whole.end() - 4);  // the last tensor's bytes are missing
    EXPECT_TRUE(has(error_of(cut), "outside"));
    EXPECT_TRUE(has(error_of(file_of("{not json", data)), "not valid JSON"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}} extra)", floats({1, 2}))), "trailing"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"Q7","shape":[2],"data_offsets":[0,8]}})", floats({1, 2}))), "unknown dtype"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", floats({1, 2}))), "needs 12"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                                     floats({1, 2, 3}))),
                    "overlaps"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", floats({1, 2}))), "hole"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", floats({1, 2}))), "after the last"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[1]}})", {})), "lacks"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                                     floats({1, 2}))),
                    "twice"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", floats({1}))), "not valid JSON"));
    EXPECT_TRUE(has(error_of({}), "truncated"));
    EXPECT_THROW((void)safetensors_file::read("/nonexistent/w.safetensors"), hype::parse_error);
}

// The reader's limits (safetensors_limits): inputs that once crashed it or made it return a tensor whose
// shape claims more elements than it holds are parse_errors naming the file.
TEST(Safetensors, LimitsAreErrorsNotCrashes) {
    auto has = [](const std::string& msg, const std::string& part) {
        return msg.find(part) != std::string::npos && msg.find("w.safetensors") != std::string::npos;
    };
    // An unknown field nested 100k deep (a stack overflow before).
    const std::string deep = std::string(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4],"x":)") +
                             std::string(100000, '[') + std::string(100000, ']') + "}}";
    EXPECT_TRUE(has(error_of(file_of(deep, floats({1}))), "nested deeper than 64 levels"));
    // 64 levels are fine.
    const std::string ok = std::string(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4],"x":)") +
                           std::string(63, '[') + std::string(63, ']') + "}}";
    EXPECT_EQ(error_of(file_of(ok, floats({1}))), "");
    // The limit is exact: an unknown value of 64 nested arrays is read, one of 65 is refused.
    const std::string at_limit = std::string(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4],"x":)") +
                                 std::string(64, '[') + std::string(64, ']') + "}}";
    EXPECT_EQ(error_of(file_of(at_limit, floats({1}))), "");
    const std::string over = std::string(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4],"x":)") +
                             std::string(65, '[') + std::string(65, ']') + "}}";
    EXPECT_TRUE(has(error_of(file_of(over, floats({1}))), "nested deeper than 64 levels"));
    // Shapes whose element count overflows 64 bits: 7 x 7905747460161236407 x 4 bytes wraps to 4 bytes,
    // 2^32 x 2^32 to 0 bytes; 2^62 + 1 elements would make get() throw std::length_error.
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[7,7905747460161236407],"data_offsets":[0,4]}})", floats({1}))),
                    "more than 2^40 elements"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,0]}})", {})),
                    "more than 2^40 elements"));
    EXPECT_TRUE(has(error_of(file_of(R"({"a":{"dtype":"F32","shape":[4611686018427387905],"data_offsets":[0,4]}})", floats({1}))),
                    "more than 2^40 elements"));
    // A zero dimension is an empty tensor, not an overflow.
    EXPECT_EQ(error_of(file_of(R"({"a":{"dtype":"F32","shape":[0,4294967296],"data_offsets":[0,0]}})", {})), "");
    // A header length above 100 MB is refused before anything is read as JSON.
    auto huge = file_of(valid_header, floats({1, 2, 3, 4}));
    const std::uint64_t n = 200'000'000;
    for (int i = 0; i < 8; ++i) huge[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(n >> (8 * i));
    EXPECT_TRUE(has(error_of(huge), "more than the limit of 100000000 bytes"));
    // A directory is not a file.
    EXPECT_THROW((void)safetensors_file::read(std::filesystem::temp_directory_path()), hype::parse_error);
}

TEST(Safetensors, LoadIntoNamesTheTensorAndTheExpectation) {
    const auto f = safetensors_file::parse(file_of(valid_header, floats({1, 2, 3, 4})), "w.safetensors");
    hype::nn::tensor t;
    try {
        f.load_into("encoder.0.weight", t, {16, 26, 3, 3});
        FAIL();
    } catch (const hype::parse_error& e) {
        EXPECT_NE(std::string(e.what()).find("missing tensor 'encoder.0.weight' (expected F32 [16, 26, 3, 3])"), std::string::npos) << e.what();
    }
    try {
        f.load_into("a", t, {2, 1});
        FAIL();
    } catch (const hype::parse_error& e) {
        EXPECT_NE(std::string(e.what()).find("'a' has shape [1, 2], expected [2, 1]"), std::string::npos) << e.what();
    }
    const std::string ih = R"({"i":{"dtype":"I32","shape":[1],"data_offsets":[0,4]}})";
    const auto fi = safetensors_file::parse(file_of(ih, floats({0})), "w.safetensors");
    EXPECT_THROW(fi.load_into("i", t, {1}), hype::parse_error);  // weights must be float
}

}  // namespace

namespace {

TEST(Safetensors, WriterRoundTrips) {
    hype::nn::tensor a({2, 3}), b({4});
    for (std::size_t i = 0; i < a.size(); ++i) a[i] = 0.5f * static_cast<float>(i) - 1.0f;
    for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<float>(i * i);
    const auto path = std::filesystem::temp_directory_path() / "hype_writer_test.safetensors";
    hype::nn::write_safetensors(path, {{"layer.weight", &a}, {"layer.bias", &b}}, {{"note", "a \"quoted\" value"}});
    const auto f = hype::nn::safetensors_file::read(path);
    EXPECT_EQ(f.metadata().at("note"), "a \"quoted\" value");
    hype::nn::tensor a2, b2;
    f.load_into("layer.weight", a2, {2, 3});
    f.load_into("layer.bias", b2, {4});
    EXPECT_NO_THROW(f.require_all_used());
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a2[i], a[i]);
    for (std::size_t i = 0; i < b.size(); ++i) EXPECT_EQ(b2[i], b[i]);
    std::filesystem::remove(path);
}

}  // namespace

// hype::nn::json_reader (hype/nn/json.hpp) owns the name it reports: a reader built from a temporary
// std::string, as tools/inputs.hpp builds one from path.string(), still names the file once the
// temporary is gone. (It once kept a reference to the name: the error printed freed memory.)
namespace {

TEST(JsonReader, ErrorNamesTheSourceAfterTheNameStringIsGone) {
    const std::string name = "/data/splits/a-held-out-split.json";  // longer than any small-string buffer
    const std::string text = R"({"train": ["USA_Lanker-1_1_T-1", "USA_US1)";  // truncated inside a string
    hype::nn::json_reader j(text, std::string(name), "the split file");  // the temporary dies here
    // Strings of the name's length, allocated now, take the memory the temporary name had.
    const std::vector<std::string> reuse(8, std::string(name.size(), '#'));
    std::string msg;
    try {
        j.expect('{');
        (void)j.string();
        j.expect(':');
        j.expect('[');
        do (void)j.string();
        while (j.comma());
    } catch (const hype::parse_error& e) {
        msg = e.what();
    }
    EXPECT_EQ(msg, name + ": the split file is not valid JSON of the expected form: unterminated string at byte 41");
    EXPECT_EQ(j.name(), name);
    EXPECT_EQ(reuse.front(), std::string(name.size(), '#'));
}

// The safetensors reader's JSON errors keep their form: the file, "safetensors header", what, the byte.
TEST(JsonReader, SafetensorsHeaderErrorsNameTheFileAndTheByte) {
    EXPECT_EQ(error_of(file_of(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]})", floats({1}))),
              "w.safetensors: safetensors header is not valid JSON of the expected form: expected '}' at byte 53");
}

// The reader views its text: a temporary std::string as the text does not compile (it would dangle);
// a named string, a string_view and a literal do.
static_assert(!std::is_constructible_v<hype::nn::json_reader, std::string, std::string, std::string>);
static_assert(std::is_constructible_v<hype::nn::json_reader, const std::string&, std::string, std::string>);
static_assert(std::is_constructible_v<hype::nn::json_reader, std::string&, std::string, std::string>);
static_assert(std::is_constructible_v<hype::nn::json_reader, std::string_view, std::string, std::string>);
static_assert(std::is_constructible_v<hype::nn::json_reader, const char (&)[3], const char*, const char*>);

}  // namespace
