// Tiled pyramids (MipPyramid::tiled(), tiled_view()): the layout itself against an
// independent construction, and every filter, texel format, wrap mode and ISA (the scalar
// reference included), with and without the result's derivatives and stochastically,
// giving bit for bit the linear pyramid's results on white noise, at sizes around the tile
// size and requests across tile edges, far away, non-finite, magnified and minified.
#include <cmath>
#include <cstring>
#include <memory>

#include <doctest/doctest.h>

#include "test_util.h"

using namespace batchtex;
using test::contains;
using test::error_of;
using test::Requests;

namespace {

struct Size {
    int w, h;
};
constexpr Size kSizes[] = {{1, 1},     {37, 300}, {64, 64},  {65, 65},
                           {255, 255}, {257, 3},  {300, 37}, {1, 200}};

// Texel (x, y) of a w-wide level in 64x64 tiles, written out here rather than through
// tiled_index: the tile's row, its column, then the row and column inside the tile.
size_t tiled_texel(int w, int x, int y, int nc) {
    const int tiles_x = (w + 63) / 64;
    const size_t tile = size_t(y / 64) * tiles_x + size_t(x / 64);
    return (tile * 4096 + size_t(y % 64) * 64 + size_t(x % 64)) * size_t(nc);
}

// The tiled storage of `p`'s levels, built texel by texel from level(l).load()'s source
// values (bytes copied in the pyramid's own format).
std::vector<uint8_t> tiled_bytes(const MipPyramid& p) {
    const size_t es = texel_format_size(p.format());
    const int nc = p.nchannels();
    std::vector<size_t> offsets;
    size_t values = 0;
    for (int l = 0; l < p.nlevels(); ++l) {
        offsets.push_back(values);
        values += size_t((p.width(l) + 63) / 64) * size_t((p.height(l) + 63) / 64) * 4096 * nc;
    }
    std::vector<uint8_t> out((values + MipPyramid::kTailPadding) * es, 0);
    for (int l = 0; l < p.nlevels(); ++l) {
        const uint8_t* src = p.raw() + p.level_offset(l) * es;
        for (int y = 0; y < p.height(l); ++y)
            for (int x = 0; x < p.width(l); ++x)
                std::memcpy(out.data() + (offsets[l] + tiled_texel(p.width(l), x, y, nc)) * es,
                            src + (size_t(y) * p.width(l) + x) * nc * es, nc * es);
    }
    return out;
}

constexpr test::FormatCase kFormats[] = {{TexelFormat::Float, 0, "float"},
                                         {TexelFormat::Half, 0, "half"},
                                         {TexelFormat::UInt16, 0, "uint16"},
                                         {TexelFormat::UInt8, 0, "uint8"},
                                         {TexelFormat::UInt8, 0x5u, "uint8 srgb"}};

// White noise with a few NaN and infinite texels (float and half keep them).
MipPyramid noise_pyramid(int w, int h, int nc, const test::FormatCase& f, uint64_t seed) {
    Image img = test::random_image(w, h, nc, seed);
    if (img.texels.size() > 40) {
        img.texels[7] = NAN;
        img.texels[img.texels.size() / 2] = INFINITY;
        img.texels[img.texels.size() - 3] = -INFINITY;
    }
    return MipPyramid(img, f.format, f.srgb);
}

// Requests that stress the layout: texel centres and cell edges on both sides of every
// tile edge along both axes, random positions with rotated anisotropic footprints from
// 100x magnified to minified past the top level, far coordinates and non-finite inputs.
Requests hard_requests(int w, int h, uint64_t seed) {
    test::Rng rng(seed);
    Requests r;
    const double d_small = 0.01 / std::max(w, h);
    for (int e = 64; e < std::max(w, h) + 64; e += 64)
        for (double o : {-1.5, -1.0, -0.5, 0.0, 0.25, 0.5, 1.0}) {
            const float sx = float((e + o) / w), ty = float((e + o) / h);
            const float other = float(rng.uniform(0, 1));
            const test::Footprint4 f = test::random_footprint(rng, d_small, 4.0 / w, 8);
            r.add(sx, other, f);
            r.add(other, ty, f);
            r.add(sx, ty, d_small);
        }
    // Whole SIMD blocks magnified across a tile's last column (its pair in the next tile).
    for (int e = 64; e < w; e += 64)
        for (int i = 0; i < 16; ++i)
            r.add(float((e - 0.5 + 0.03 * i) / w), float(rng.uniform(0, 1)), float(d_small));
    for (int i = 0; i < 40; ++i) {
        const test::Footprint4 f = test::random_footprint(rng, 1e-4, 2.0, 64);
        r.add(float(rng.uniform(-1.5, 2.5)), float(rng.uniform(-1.5, 2.5)), f);
    }
    r.add(1e7f, -3e5f, 0.01f);
    r.add(-12345.678f, 98765.4f, 0.3f, 0.1f, -0.2f, 0.05f);
    r.add(NAN, 0.5f, 0.01f);
    r.add(0.5f, INFINITY, 0.01f);
    r.add(0.3f, 0.7f, NAN, 0.1f, 0.0f, INFINITY);
    r.add(0.3f, 0.7f, 0.0f, 0.0f, 0.0f, 0.0f);
    r.add(0.3f, 0.7f, 1e30f, -1e30f, 1e30f, 1e30f);
    return r;
}

constexpr Filter kFilters[] = {Filter::Point,     Filter::Bilinear, Filter::Bicubic,
                               Filter::Trilinear, Filter::Aniso,    Filter::EWA};
constexpr Wrap kWraps[] = {Wrap::Periodic, Wrap::Mirror, Wrap::Clamp, Wrap::Black};

// The bits of sample() (with derivatives: value, d/ds, d/dt one after another).
std::vector<float> run(const MipPyramid& tex, const TextureOpt& opt, const Requests& r, Isa isa,
                       bool derivs, bool hw_gather) {
    const int nc = tex.nchannels() + 1;  // one fill channel past the texture's
    const size_t m = size_t(nc) * r.size();
    std::vector<float> out(derivs ? 3 * m : m, -7.0f);
    SampleConfig cfg = test::config_for(isa);
    cfg.hw_gather = hw_gather;
    if (derivs)
        sample(tex, opt, r.view(), nc, out.data(), out.data() + m, out.data() + 2 * m, cfg);
    else
        sample(tex, opt, r.view(), nc, out.data(), cfg);
    return out;
}

std::vector<float> run_stochastic(const MipPyramid& tex, const TextureOpt& opt, const Requests& r,
                                  Isa isa) {
    std::vector<float> out(size_t(tex.nchannels()) * r.size(), -7.0f);
    StochasticOpt st;
    st.draws = 2;
    st.seed = 5;
    sample_stochastic(tex, opt, r.view(), tex.nchannels(), out.data(), st, test::config_for(isa));
    return out;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// First index where the bits differ, for the failure message.
size_t first_difference(const std::vector<float>& a, const std::vector<float>& b) {
    for (size_t i = 0; i < a.size() && i < b.size(); ++i)
        if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) return i;
    return a.size();
}

// Every filter, wrap pairing, ISA, with and without derivatives and stochastically, on
// one linear pyramid and its tiled copy; returns the calls compared.
int compare_all(const MipPyramid& lin, const MipPyramid& til, const Requests& req,
                const std::string& what) {
    int calls = 0;
    for (Isa isa : supported_isas())
        for (Filter f : kFilters)
            for (int wi = 0; wi < 4; ++wi) {
                TextureOpt opt;
                opt.filter = f;
                opt.swrap = kWraps[wi];
                opt.twrap = kWraps[(wi + 1) % 4];
                opt.fill = 0.25f;
                // The options that change the level choice or route requests, in turn.
                opt.auto_filter = wi == 1;
                opt.mipmap = wi != 2;
                opt.lod_bias = wi == 3 ? 0.7f : 0.0f;
                const bool gathers = isa >= Isa::AVX2 && wi == 0;
                for (int derivs = 0; derivs < 2; ++derivs) {
                    const std::vector<float> a = run(lin, opt, req, isa, derivs, gathers);
                    const std::vector<float> b = run(til, opt, req, isa, derivs, gathers);
                    ++calls;
                    if (!same_bits(a, b)) {
                        const size_t i = first_difference(a, b);
                        FAIL_CHECK(what << " " << std::string(isa_name(isa)) << " "
                                        << std::string(filter_name(f)) << " wrap " << wi
                                        << std::string(derivs ? " derivs" : "") << ": value " << i
                                        << " linear " << a[i] << " tiled " << b[i]);
                    }
                }
                if (f == Filter::Bicubic) continue;  // no stochastic bicubic
                opt.auto_filter = false;             // nor auto routing
                ++calls;
                if (!same_bits(run_stochastic(lin, opt, req, isa),
                               run_stochastic(til, opt, req, isa)))
                    FAIL_CHECK(what << " " << std::string(isa_name(isa)) << " stochastic "
                                    << std::string(filter_name(f)) << " wrap " << wi);
            }
    return calls;
}

}  // namespace

TEST_CASE("tiled pyramid: the layout of TiledLevels, the same texels, mean and copies") {
    for (const Size sz : kSizes)
        for (int nc = 1; nc <= 4; ++nc)
            for (const test::FormatCase& f : kFormats) {
                CAPTURE(sz.w);
                CAPTURE(sz.h);
                CAPTURE(nc);
                const std::string format_name = f.name;
                CAPTURE(format_name);
                const MipPyramid lin = noise_pyramid(sz.w, sz.h, nc, f, 3);
                const MipPyramid til = lin.tiled();
                CHECK(lin.layout() == TexelLayout::Linear);
                REQUIRE(til.layout() == TexelLayout::Tiled);
                REQUIRE(til.nlevels() == lin.nlevels());
                CHECK(til.format() == lin.format());
                CHECK(til.srgb_channels() == lin.srgb_channels());
                const TiledLevels t(sz.w, sz.h, nc);
                REQUIRE(t.nlevels() == til.nlevels());
                CHECK(til.values() == t.values() + MipPyramid::kTailPadding);
                const size_t es = texel_format_size(f.format);
                CHECK(til.bytes() >= til.values() * es);
                CHECK(til.bytes() < til.values() * es + sizeof(float));
                CHECK((til.data() != nullptr) == (f.format == TexelFormat::Float));
                if (til.data()) CHECK(static_cast<const void*>(til.data()) == til.raw());
                for (int l = 0; l < til.nlevels(); ++l) {
                    CHECK(til.width(l) == lin.width(l));
                    CHECK(til.height(l) == lin.height(l));
                    CHECK(til.level_offset(l) == t.offset(l));
                    CHECK(til.tiles_x(l) == t.tiles_x(l));
                    CHECK(lin.tiles_x(l) == 0);
                }
                // The storage, byte for byte, against the construction above.
                const std::vector<uint8_t> expect = tiled_bytes(lin);
                REQUIRE(expect.size() == til.values() * es);
                CHECK(std::memcmp(expect.data(), til.raw(), expect.size()) == 0);
                // Every texel through the views, and their row-major copies.
                for (int l = 0; l < til.nlevels(); ++l) {
                    const ImageView a = lin.level(l), b = til.level(l);
                    CHECK(!a.tiled());
                    CHECK(b.tiles_x == til.tiles_x(l));
                    const Image ia(a), ib(b);
                    REQUIRE(ia.texels.size() == ib.texels.size());
                    CHECK(std::memcmp(ia.texels.data(), ib.texels.data(),
                                      ia.texels.size() * sizeof(float)) == 0);
                }
                const std::vector<double> ma = lin.mean(), mb = til.mean();
                CHECK(std::memcmp(ma.data(), mb.data(), ma.size() * sizeof(double)) == 0);
                // Built from a tiled level: the same next level as from the linear one.
                const Image na = build_next_level(lin.level(0));
                const Image nb = build_next_level(til.level(0));
                CHECK(std::memcmp(na.texels.data(), nb.texels.data(),
                                  na.texels.size() * sizeof(float)) == 0);
                // A tiled pyramid's tiled() is a copy of it.
                const MipPyramid again = til.tiled();
                CHECK(again.layout() == TexelLayout::Tiled);
                CHECK(again.values() == til.values());
                CHECK(std::memcmp(again.raw(), til.raw(), til.values() * es) == 0);
            }
}

TEST_CASE("tiled_view: over external storage, shared by copies, owner kept, bad input") {
    const test::FormatCase& f = kFormats[4];
    const MipPyramid lin = noise_pyramid(65, 300, 3, f, 9);
    const MipPyramid til = lin.tiled();
    auto buffer = std::make_shared<std::vector<uint8_t>>(tiled_bytes(lin));
    std::weak_ptr<std::vector<uint8_t>> alive = buffer;
    const uint8_t* storage = buffer->data();
    MipPyramid view = MipPyramid::tiled_view(65, 300, 3, f.format, f.srgb, storage,
                                             std::shared_ptr<const void>(buffer));
    buffer.reset();
    CHECK(!alive.expired());
    CHECK(view.layout() == TexelLayout::Tiled);
    CHECK(view.raw() == storage);
    CHECK(view.values() == til.values());
    CHECK(view.bytes() == til.values());  // uint8: one byte a value
    CHECK(view.srgb_channels() == lin.srgb_channels());
    for (int l = 0; l < view.nlevels(); ++l) {
        CHECK(view.level_offset(l) == til.level_offset(l));
        CHECK(view.tiles_x(l) == til.tiles_x(l));
    }
    const MipPyramid copy = view;
    CHECK(copy.raw() == storage);
    view = MipPyramid();
    CHECK(!alive.expired());

    Requests req = hard_requests(65, 300, 4);
    for (Isa isa : supported_isas())
        for (Filter filter : kFilters) {
            TextureOpt opt;
            opt.filter = filter;
            CHECK(same_bits(run(copy, opt, req, isa, false, false),
                            run(til, opt, req, isa, false, false)));
        }
    // Writes to the storage show through the view (nothing copied).
    const float before = copy.level(0).value(copy.level(0).index(64, 299) + 1);
    const_cast<uint8_t*>(storage)[copy.level(0).index(64, 299) + 1] ^= 0x80;
    CHECK(copy.level(0).value(copy.level(0).index(64, 299) + 1) != before);

    // A float view over float storage; a null owner is allowed.
    const MipPyramid flin = noise_pyramid(300, 37, 4, kFormats[0], 2);
    const std::vector<uint8_t> fbytes = tiled_bytes(flin);
    std::vector<float> fstore(fbytes.size() / 4);
    std::memcpy(fstore.data(), fbytes.data(), fbytes.size());
    const MipPyramid fview =
        MipPyramid::tiled_view(300, 37, 4, TexelFormat::Float, 0,
                               reinterpret_cast<const uint8_t*>(fstore.data()), nullptr);
    CHECK(fview.data() == fstore.data());
    CHECK(fview.bytes() == fstore.size() * 4);
    CHECK(std::memcmp(fview.raw(), flin.tiled().raw(), fview.bytes()) == 0);

    const auto* p = reinterpret_cast<const uint8_t*>(fstore.data());
    CHECK(contains(error_of([&] {
                       MipPyramid::tiled_view(300, 37, 4, TexelFormat::Float, 0, nullptr, nullptr);
                   }),
                   "null storage"));
    CHECK(contains(error_of([&] {
                       MipPyramid::tiled_view(300, 37, 4, TexelFormat::Float, 0, p + 2, nullptr);
                   }),
                   "not aligned"));
    CHECK(contains(
        error_of([&] { MipPyramid::tiled_view(300, 37, 4, TexelFormat::Half, 0, p + 1, nullptr); }),
        "not aligned"));
    CHECK(contains(
        error_of([&] { MipPyramid::tiled_view(0, 37, 4, TexelFormat::Float, 0, p, nullptr); }),
        "0x37x4"));
    CHECK(contains(
        error_of([&] { MipPyramid::tiled_view(30, 37, 5, TexelFormat::Float, 0, p, nullptr); }),
        "1 to 4 channels"));
    CHECK(contains(
        error_of([&] { MipPyramid::tiled_view(30, 37, 4, TexelFormat(9), 0, p, nullptr); }),
        "texel format"));
}

TEST_CASE("tiled pyramid: every filter, format, wrap and ISA gives the linear bits" *
          doctest::test_suite("isa")) {
    int calls = 0;
    for (size_t si = 0; si < std::size(kSizes); ++si) {
        const Size sz = kSizes[si];
        const Requests req = hard_requests(sz.w, sz.h, 17 + si);
        // RGBA (the paired fetch) at every size, and one other channel count in turn (the
        // full run: every channel count, and every format at the larger sizes).
        std::vector<int> channels = {4, 1 + int(si % 3)};
        if (test::full_size()) channels = {1, 2, 3, 4};
        for (int nc : channels)
            for (size_t fi = 0; fi < std::size(kFormats); ++fi) {
                const test::FormatCase& f = kFormats[fi];
                if (!test::full_size() && (si + fi + nc) % 2 == 1 && sz.w * sz.h > 4096) continue;
                const MipPyramid lin = noise_pyramid(sz.w, sz.h, nc, f, 100 + si);
                const std::string what = std::to_string(sz.w) + "x" + std::to_string(sz.h) + "x" +
                                         std::to_string(nc) + " " + f.name;
                calls += compare_all(lin, lin.tiled(), req, what);
            }
    }
    MESSAGE(calls << " calls compared");
    CHECK(calls > 1000);
}

TEST_CASE("tiled disc environment: lookups read it, power refuses it") {
    EnvImage lin;
    lin.format = EnvFormat::MirrorBall;
    lin.disc = MipPyramid(test::random_image(65, 65, 3, 21));
    EnvImage til = lin;
    til.disc = lin.disc.tiled();
    // Lookups go through sample(): the same bits.
    test::Rng rng(8);
    EnvRequestArrays req;
    for (int i = 0; i < 64; ++i) {
        const double d[3] = {rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
        const double dx[3] = {0.01 * rng.uniform(), 0, 0}, dy[3] = {0, 0.02 * rng.uniform(), 0};
        req.add(d, dx, dy);
    }
    TextureOpt opt;
    opt.filter = Filter::EWA;
    std::vector<float> a(3 * req.size()), b(3 * req.size());
    lin.lookup(opt, req.view(), 3, a.data(), test::config_for(Isa::Scalar));
    til.lookup(opt, req.view(), 3, b.data(), test::config_for(Isa::Scalar));
    CHECK(same_bits(a, b));
    CHECK(lin.power(0) > 0);
    CHECK(contains(error_of([&] { til.power(0); }), "must be a linear float pyramid (got tiled"));
}
