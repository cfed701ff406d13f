// Texel formats: half, uint16 and uint8 (linear and sRGB) pyramids through every filter on
// every ISA against the reference, the same results as a float pyramid of the decoded
// values, sRGB filtered in linear light, and loading that keeps the file's format.
//
// Tolerances: the kernels against the reference as for float (tests/kernel_tolerance.h:
// the same arithmetic on the same decoded values); a half, uint16 or uint8 pyramid against a
// float pyramid holding its decoded values: bit for bit on every path (the decode is exact,
// the sums the same).
#include <cmath>
#include <cstring>
#include <filesystem>

#include <OpenImageIO/imageio.h>
#include <doctest/doctest.h>

#include "test_util.h"

using namespace batchtex;
using test::contains;
using test::error_of;

namespace {

using test::Requests;

// Magnified to strongly minified, anisotropic up to 64:1 at any angle (rotated footprints),
// coordinates inside and outside [0, 1].
Requests random_requests(size_t n, uint64_t seed) {
    test::Rng rng(seed);
    Requests r;
    r.resize(n);
    for (size_t i = 0; i < n; ++i) {
        r.s[i] = float(rng.uniform(-1.5, 2.5));
        r.t[i] = float(rng.uniform(-1.5, 2.5));
        const test::Footprint4 f = test::random_footprint(rng, 1e-3, 0.5, 64);
        const float d[4] = {f.dsdx, f.dtdx, f.dsdy, f.dtdy};
        for (int k = 0; k < 4; ++k) r.d(k)[i] = d[k];
    }
    return r;
}

std::vector<float> run(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                       Isa isa, bool hw_gather = false) {
    std::vector<float> out(size_t(tex.nchannels()) * req.n);
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.isa = isa;
    cfg.hw_gather = hw_gather;
    sample(tex, opt, req, tex.nchannels(), out.data(), cfg);
    return out;
}

// The result and its derivatives in s and t, one after another.
std::vector<float> run_derivs(const MipPyramid& tex, const TextureOpt& opt,
                              const SampleRequests& req, Isa isa) {
    const size_t m = size_t(tex.nchannels()) * req.n;
    std::vector<float> out(3 * m);
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.isa = isa;
    sample(tex, opt, req, tex.nchannels(), out.data(), out.data() + m, out.data() + 2 * m, cfg);
    return out;
}

std::vector<float> run_stochastic(const MipPyramid& tex, const TextureOpt& opt,
                                  const SampleRequests& req, Isa isa) {
    std::vector<float> out(size_t(tex.nchannels()) * req.n);
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.isa = isa;
    StochasticOpt st;
    st.draws = 3;
    st.seed = 11;
    sample_stochastic(tex, opt, req, tex.nchannels(), out.data(), st, cfg);
    return out;
}

// Largest |a - b| / (1 + |b|).
double worst(const std::vector<float>& a, const std::vector<float>& b) {
    double w = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        double e = std::abs(double(a[i]) - b[i]) / (1.0 + std::abs(double(b[i])));
        if (!(e == e)) e = 1e30;
        w = std::max(w, e);
    }
    return w;
}

// White noise, or alternating 0/1 columns (the hardest content for a level's filter).
Image content(int w, int h, int nc, bool columns, uint64_t seed) {
    Image img = test::random_image(w, h, nc, seed);
    if (columns)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < nc; ++c) img.texel(x, y)[c] = float((x + c) % 2);
    return img;
}

constexpr test::FormatCase kCases[] = {{TexelFormat::Half, 0, "half"},
                                       {TexelFormat::UInt16, 0, "uint16"},
                                       {TexelFormat::UInt8, 0, "uint8"},
                                       {TexelFormat::UInt8, 0x7, "uint8 srgb"}};

// A float pyramid holding exactly the decoded values of every level of p.
MipPyramid decoded_float(const MipPyramid& p) {
    std::vector<Image> levels;
    for (int l = 0; l < p.nlevels(); ++l) levels.push_back(Image(p.level(l)));
    return MipPyramid::from_levels(levels);
}

}  // namespace

TEST_CASE("texel formats: every format, filter and wrap matches the reference on every ISA" *
          doctest::test_suite("isa")) {
    const Requests req = random_requests(160, 5);
    for (const test::FormatCase& fc : kCases)
        for (int nc : {1, 3, 4})
            for (bool columns : {false, true}) {
                const MipPyramid tex(content(37, 23, nc, columns, 9), fc.format, fc.srgb);
                REQUIRE(tex.format() == fc.format);
                for (Filter f : kAllFilters)
                    for (Wrap w : kAllWraps) {
                        TextureOpt opt;
                        opt.filter = f;
                        opt.swrap = w;
                        opt.twrap = kAllWraps[(int(w) + 1) % 4];
                        const std::vector<float> ref = run(tex, opt, req.view(), Isa::Scalar);
                        const bool stochastic = f != Filter::Bicubic;
                        const std::vector<float> sref =
                            stochastic ? run_stochastic(tex, opt, req.view(), Isa::Scalar)
                                       : std::vector<float>{};
                        for (Isa isa : supported_isas()) {
                            if (isa == Isa::Scalar) continue;
                            CAPTURE(fc.name);
                            CAPTURE(nc);
                            CAPTURE(columns);
                            CAPTURE(filter_name(f));
                            CAPTURE(wrap_name(w));
                            CAPTURE(isa_name(isa));
                            CHECK(worst(run(tex, opt, req.view(), isa), ref) <=
                                  test::kernel_tolerance(f));
                            if (stochastic)
                                CHECK(worst(run_stochastic(tex, opt, req.view(), isa), sref) <=
                                      4e-6);
                        }
                    }
            }
}

TEST_CASE(
    "texel formats: a half, uint16 or uint8 pyramid gives the bits of a float pyramid of "
    "its decoded values, derivatives too" *
    doctest::test_suite("isa")) {
    const Requests req = random_requests(200, 8);
    for (const test::FormatCase& fc : kCases)
        for (int nc : {2, 4}) {
            const MipPyramid tex(content(64, 40, nc, false, 3), fc.format, fc.srgb);
            const MipPyramid flt = decoded_float(tex);
            for (Filter f : kAllFilters)
                for (Isa isa : supported_isas()) {
                    CAPTURE(fc.name);
                    CAPTURE(nc);
                    CAPTURE(filter_name(f));
                    CAPTURE(isa_name(isa));
                    TextureOpt opt;
                    opt.filter = f;
                    opt.swrap = Wrap::Periodic;
                    opt.twrap = Wrap::Mirror;
                    const std::vector<float> expect = run(flt, opt, req.view(), isa);
                    CHECK(run(tex, opt, req.view(), isa) == expect);
                    // Hardware gathers (float texels only) leave the other formats on loads.
                    CHECK(run(tex, opt, req.view(), isa, true) == expect);
                    CHECK(run_derivs(tex, opt, req.view(), isa) ==
                          run_derivs(flt, opt, req.view(), isa));
                    if (f != Filter::Bicubic)
                        CHECK(run_stochastic(tex, opt, req.view(), isa) ==
                              run_stochastic(flt, opt, req.view(), isa));
                }
        }
}

TEST_CASE("texel formats: storage bytes, decode and rounding on store") {
    const Image img = test::random_image(64, 64, 4, 2);
    const MipPyramid f(img), h(img, TexelFormat::Half), u16(img, TexelFormat::UInt16),
        u8(img, TexelFormat::UInt8);
    CHECK(u8.bytes() <= f.bytes() / 4 + 16);
    CHECK(h.bytes() <= f.bytes() / 2 + 16);
    CHECK(u16.bytes() == h.bytes());
    CHECK(h.data() == nullptr);
    CHECK(f.data() != nullptr);
    // Level 0 rounded to nearest: within half a step of the float value.
    const ImageView l8 = u8.level(0), l16 = u16.level(0), lh = h.level(0);
    for (size_t i = 0; i < img.texels.size(); ++i) {
        const float v = img.texels[i];
        REQUIRE(std::abs(l8.value(i) - v) <= 0.5f / 255 + 1e-7f);
        REQUIRE(std::abs(l16.value(i) - v) <= 0.5f / 65535 + 1e-7f);
        REQUIRE(std::abs(lh.value(i) - v) <= v * 0x1p-11f + 0x1p-25f);
    }
    // Upper levels are the float pyramid's levels, rounded (built in float, not from the
    // rounded level below).
    for (int l = 1; l < f.nlevels(); ++l) {
        const ImageView a = f.level(l), b = u8.level(l);
        for (size_t i = 0; i < a.size(); ++i)
            REQUIRE(b.value(i) == float(float_to_unorm8(a.data[i])) * (1.0f / 255.0f));
    }
    // Half: every binary16 value round-trips, and float_to_half rounds to nearest even.
    for (uint32_t b = 0; b < 0x10000; ++b) {
        const float v = half_to_float(uint16_t(b));
        if (v == v) REQUIRE(float_to_half(v) == b);
    }
    CHECK(float_to_half(1.0f + 0x1p-11f) == 0x3C00);  // a tie: to even
    CHECK(float_to_half(1.0f + 0x1p-11f + 0x1p-20f) == 0x3C01);
    CHECK(float_to_half(65520.0f) == 0x7C00);
    CHECK(float_to_half(65519.0f) == 0x7BFF);
    CHECK(float_to_half(0x1p-25f) == 0);  // a tie with 0: to even
    CHECK(float_to_half(0x1p-24f) == 1);
}

TEST_CASE("texel formats: sRGB uint8 is filtered in linear light" * doctest::test_suite("isa")) {
    // Alternating columns of sRGB codes 0 and 255 (grey, no alpha).
    MipPyramid::RawLevel lv;
    lv.width = 16, lv.height = 4, lv.nchannels = 1;
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 16; ++x) lv.bytes.push_back(x % 2 ? 255 : 0);
    const MipPyramid tex = MipPyramid::from_raw_levels({lv}, TexelFormat::UInt8, 1);
    // Level 1 averages the decoded values: linear 0.5, stored as the sRGB code nearest it.
    CHECK(tex.raw()[tex.level_offset(1)] == linear_to_srgb8(0.5f));
    CHECK(std::abs(tex.level(1).value(0) - 0.5f) < 0.003f);
    for (Isa isa : supported_isas()) {
        CAPTURE(isa_name(isa));
        TextureOpt opt;
        opt.filter = Filter::Bilinear;
        opt.mipmap = false;
        // Halfway between a 0 and a 255 column: the linear mean, not sRGB 0.5 (0.214).
        float s = 1.0f / 16, t = 0.5f, d = 0;
        SampleRequests r{&s, &t, &d, &d, &d, &d, 1};
        float out = -1;
        SampleConfig cfg;
        cfg.isa = isa;
        sample(tex, opt, r, 1, &out, cfg);
        CHECK(out == doctest::Approx(0.5f).epsilon(1e-6));
        // Trilinear at a footprint of 2 texels: level 1's linear 0.5.
        opt.filter = Filter::Trilinear;
        opt.mipmap = true;
        float dd = 2.0f / 16;
        SampleRequests r2{&s, &t, &dd, &d, &d, &dd, 1};
        sample(tex, opt, r2, 1, &out, cfg);
        CHECK(std::abs(out - 0.5f) < 0.003f);
    }
}

TEST_CASE("texel formats: loading keeps the file's format, or float when asked") {
    namespace fs = std::filesystem;
    // An 8-bit RGBA PNG: sRGB colour (untagged 8-bit), linear alpha.
    const std::string png = test::tmp_path("fmt_rgba8.png");
    Image img = test::random_image(33, 17, 4, 4);
    write_image(png, img);
    LoadOptions as_codes;
    as_codes.srgb8_format = TexelFormat::UInt8;
    const MipPyramid kept = load_texture(png, as_codes);
    CHECK(kept.format() == TexelFormat::UInt8);
    CHECK(kept.srgb_channels() == 0x7u);
    LoadOptions as_float;
    as_float.keep_format = false;
    const MipPyramid flt = load_texture(png, as_float);
    CHECK(flt.format() == TexelFormat::Float);
    CHECK(kept.bytes() <= flt.bytes() / 4 + 16);
    // Level 0: the same decoded values (the sRGB table is the float decode of each code).
    const ImageView a = kept.level(0), b = flt.level(0);
    for (size_t i = 0; i < a.size(); ++i) REQUIRE(std::abs(a.value(i) - b.data[i]) <= 1e-6f);
    // sRGB 8-bit stored as linear half (the default).
    const MipPyramid h = load_texture(png);
    CHECK(h.format() == TexelFormat::Half);
    for (size_t i = 0; i < a.size(); ++i)
        REQUIRE(std::abs(h.level(0).value(i) - b.data[i]) <= b.data[i] * 0x1p-11f + 1e-7f);
    // A 16-bit linear TIFF and a half EXR keep theirs, bit for bit.
    for (auto [type, fmt, ext] : {std::tuple{OIIO::TypeDesc::UINT16, TexelFormat::UInt16, ".tif"},
                                  std::tuple{OIIO::TypeDesc::HALF, TexelFormat::Half, ".exr"}}) {
        const std::string path = test::tmp_path(std::string("fmt_wide") + ext);
        auto out = OIIO::ImageOutput::create(path);
        REQUIRE(out);
        OIIO::ImageSpec spec(21, 10, 3, type);
        spec.attribute("oiio:ColorSpace", "linear");
        REQUIRE(out->open(path, spec));
        const Image src = test::random_image(21, 10, 3, 6);
        REQUIRE(out->write_image(OIIO::TypeDesc::FLOAT, src.texels.data()));
        REQUIRE(out->close());
        const MipPyramid p = load_texture(path);
        CHECK(p.format() == fmt);
        CHECK(p.srgb_channels() == 0u);
        const MipPyramid pf = load_texture(path, as_float);
        for (size_t i = 0; i < pf.level(0).size(); ++i)
            REQUIRE(p.level(0).value(i) == pf.level(0).data[i]);
    }
}

TEST_CASE("texel formats: batchtex info prints the format held, each level's bytes and the total") {
    const std::string png = test::tmp_path("fmt_info.png"), log = test::tmp_path("fmt_info.txt");
    write_image(png, test::random_image(20, 12, 4, 3));
    LoadOptions as_codes;
    as_codes.srgb8_format = TexelFormat::UInt8;
    const MipPyramid tex = load_texture(png, as_codes);
    REQUIRE(test::run(test::q(BATCHTEX_CLI) + " info --srgb8 uint8 " + test::q(png) + " >" +
                      test::q(log) + " 2>&1") == 0);
    std::string text = test::read_text(log);
    CHECK_MESSAGE(contains(text,
                           "texel format in memory: uint8, 4 channels (channels 0 1 2 "
                           "sRGB-encoded"),
                  text);
    CHECK_MESSAGE(contains(text, "level 0: 20 x 12, 960 bytes  (from the file)"), text);
    CHECK_MESSAGE(contains(text, "level 1: 10 x 6, 240 bytes\n"), text);
    CHECK_MESSAGE(contains(text, "bytes: " + std::to_string(tex.bytes())), text);
    // The default holds 8-bit sRGB as linear half.
    REQUIRE(test::run(test::q(BATCHTEX_CLI) + " info " + test::q(png) + " >" + test::q(log) +
                      " 2>&1") == 0);
    text = test::read_text(log);
    CHECK_MESSAGE(contains(text, "texel format in memory: half, 4 channels (8/16-bit sRGB"), text);
    CHECK_MESSAGE(contains(text, "level 0: 20 x 12, 1920 bytes"), text);
    CHECK_MESSAGE(contains(text, "bytes: " + std::to_string(load_texture(png).bytes())), text);
    REQUIRE(test::run(test::q(BATCHTEX_CLI) + " info --float " + test::q(png) + " >" +
                      test::q(log) + " 2>&1") == 0);
    text = test::read_text(log);
    CHECK_MESSAGE(contains(text, "texel format in memory: float, 4 channels (8/16-bit sRGB"), text);
    CHECK_MESSAGE(contains(text, "level 0: 20 x 12, 3840 bytes"), text);
}
