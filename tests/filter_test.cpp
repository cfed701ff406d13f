// Properties of the scalar reference filters, through the public batch API.
#include <cmath>

#include <doctest/doctest.h>

#include "base/footprint_math.h"
#include "reference/reference.h"
#include "test_util.h"

using namespace batchtex;

namespace {

TextureOpt opt_for(Filter f, Wrap w) {
    TextureOpt o;
    o.filter = f;
    o.swrap = o.twrap = w;
    return o;
}

}  // namespace

TEST_CASE("filters: a constant texture gives the constant for any footprint" *
          doctest::test_suite("isa")) {
    const float value[4] = {0.25f, 0.5f, 0.75f, 1.0f};
    for (const auto& wh : {std::pair{64, 64}, {37, 100}, {1, 1}, {1, 9}}) {
        const int w = wh.first, h = wh.second;  // CAPTURE cannot take a structured binding
        const MipPyramid tex(test::constant_image(w, h, 4, value));
        test::Rng rng(uint64_t(w) * 31 + h);
        for (Filter f : kAllFilters)
            for (Wrap wrap : {Wrap::Clamp, Wrap::Periodic, Wrap::Mirror}) {
                const std::string fname = filter_name(f);
                INFO(fname);
                const std::string wname = wrap_name(wrap);
                INFO(wname);
                const TextureOpt opt = opt_for(f, wrap);
                for (int it = 0; it < 300; ++it) {
                    const test::Footprint4 fp = test::random_footprint(rng, 1e-6, 10.0, 1e4);
                    const float s = float(rng.uniform(-3, 4)), t = float(rng.uniform(-3, 4));
                    const auto r =
                        test::sample1(tex, opt, s, t, fp.dsdx, fp.dtdx, fp.dsdy, fp.dtdy);
                    for (int c = 0; c < 4; ++c)
                        REQUIRE(r[c] == doctest::Approx(value[c]).epsilon(1e-5));
                }
            }
    }
}

TEST_CASE("filters: black wrap keeps the constant inside, away from the border" *
          doctest::test_suite("isa")) {
    const float value[1] = {0.5f};
    const MipPyramid tex(test::constant_image(256, 256, 1, value));
    test::Rng rng(5);
    for (Filter f : kAllFilters) {
        const std::string fname = filter_name(f);
        INFO(fname);
        for (int it = 0; it < 200; ++it) {
            // Footprint at most ~1/64 of the texture, centre at least 1/4 from the edge.
            const test::Footprint4 fp = test::random_footprint(rng, 1e-5, 1.0 / 256, 4);
            const float s = float(rng.uniform(0.25, 0.75)), t = float(rng.uniform(0.25, 0.75));
            const auto r = test::sample1(tex, opt_for(f, Wrap::Black), s, t, fp.dsdx, fp.dtdx,
                                         fp.dsdy, fp.dtdy);
            REQUIRE(r[0] == doctest::Approx(0.5).epsilon(1e-5));
        }
    }
}

TEST_CASE("filters: bilinear, bicubic and point reproduce texel values at texel centres" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(37, 20, 3, 9));
    const ImageView base = tex.level(0);
    for (Filter f :
         {Filter::Point, Filter::Bilinear, Filter::Bicubic, Filter::Trilinear, Filter::Aniso})
        for (Wrap wrap : kAllWraps) {
            const std::string fname = filter_name(f);
            INFO(fname);
            const std::string wname = wrap_name(wrap);
            INFO(wname);
            for (int y = 0; y < base.height; ++y)
                for (int x = 0; x < base.width; ++x) {
                    const float s = (x + 0.5f) / base.width, t = (y + 0.5f) / base.height;
                    const auto r = test::sample1(tex, opt_for(f, wrap), s, t, 0, 0, 0, 0);
                    // Absolute 1e-5: u = s * w - 0.5 rounds, so a neighbour can get a weight ~1e-6.
                    for (int c = 0; c < 3; ++c)
                        REQUIRE(r[c] ==
                                doctest::Approx(base.texel(x, y)[c]).epsilon(1e-5).scale(1.0));
                }
        }
}

TEST_CASE("filters: trilinear at an integer level equals bilinear on that level" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(128, 64, 2, 4));
    test::Rng rng(3);
    for (int level = 0; level < tex.nlevels(); ++level) {
        CAPTURE(level);
        // J = 2^level I in level-0 texels: lod is exactly `level` under every norm.
        const float k = std::ldexp(1.0f, level);
        for (LevelNorm norm : kAllNorms) {
            TextureOpt tri = opt_for(Filter::Trilinear, Wrap::Periodic);
            tri.norm = norm;
            for (int it = 0; it < 50; ++it) {
                const float s = float(rng.uniform()), t = float(rng.uniform());
                const auto r = test::sample1(tex, tri, s, t, k / 128, 0, 0, k / 64);
                float expect[4];
                reference::bilinear_at(tex, level, s, t, tri, expect);
                // Equal on the scalar path; within FMA rounding on the kernels.
                for (int c = 0; c < 2; ++c)
                    REQUIRE(r[c] == doctest::Approx(expect[c]).epsilon(1e-6));
            }
        }
    }
}

TEST_CASE("filters: magnified requests reduce to bilinear on level 0" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(50, 50, 4, 8));
    test::Rng rng(12);
    for (int it = 0; it < 200; ++it) {
        const float s = float(rng.uniform(-1, 2)), t = float(rng.uniform(-1, 2));
        const test::Footprint4 fp = test::random_footprint(rng, 1e-7, 0.5 / 50, 3);
        TextureOpt bil = opt_for(Filter::Bilinear, Wrap::Mirror);
        bil.mipmap = false;
        const auto expect = test::sample1(tex, bil, s, t, 0, 0, 0, 0);
        // (Not aniso: it blurs a magnified footprint as the truth does, see below.)
        for (Filter f : {Filter::Trilinear, Filter::Bilinear}) {
            const std::string fname = filter_name(f);
            INFO(fname);
            const auto r = test::sample1(tex, opt_for(f, Wrap::Mirror), s, t, fp.dsdx, fp.dtdx,
                                         fp.dsdy, fp.dtdy);
            for (int c = 0; c < 4; ++c) REQUIRE(r[c] == expect[c]);
        }
    }
}

TEST_CASE("filters: aniso of an isotropic footprint is one trilinear probe, widened by a texel" *
          doctest::test_suite("isa")) {
    // An isotropic footprint of k texels has no line: one trilinear probe whose texel size
    // is sqrt(k^2 + 1) level-0 texels (its blur, 4^lod / 4 - 1/12 texel^2, is then the
    // truth's k^2 / 4 + 1/6), magnified footprints included.
    const int n = 64;
    const MipPyramid tex(test::random_image(n, n, 3, 21));
    test::Rng rng(2);
    for (int it = 0; it < 200; ++it) {
        const float s = float(rng.uniform()), t = float(rng.uniform());
        const float k = float(rng.log_uniform(1e-3, 1.0));
        const auto a = test::sample1(tex, opt_for(Filter::Aniso, Wrap::Periodic), s, t, k, 0, 0, k);
        TextureOpt tri = opt_for(Filter::Trilinear, Wrap::Periodic);
        tri.norm = LevelNorm::Svd;
        const float kw = float(std::sqrt(double(k) * n * k * n + 1) / n);
        const auto b = test::sample1(tex, tri, s, t, kw, 0, 0, kw);
        for (int c = 0; c < 3; ++c) REQUIRE(a[c] == doctest::Approx(b[c]).epsilon(1e-5));
    }
}

TEST_CASE("filters: ewa of an isotropic footprint matches a direct Gaussian convolution" *
          doctest::test_suite("isa")) {
    const int n = 64;
    const MipPyramid tex(test::random_image(n, n, 1, 33));
    test::Rng rng(4);
    for (int level = 0; level < 4; ++level) {
        CAPTURE(level);
        const ImageView lv = tex.level(level);
        const float k = std::ldexp(1.0f, level);  // lod exactly `level`: one EWA pass
        // Covariance at the level: 0.25 (k / 2^level)^2 + 0.25 = 0.5 texel^2.
        const double var = 0.5;
        for (int it = 0; it < 40; ++it) {
            const float s = float(rng.uniform()), t = float(rng.uniform());
            const double uc = double(s) * lv.width - 0.5, vc = double(t) * lv.height - 0.5;
            double cut = 0, cut_w = 0, full = 0, full_w = 0;
            for (int y = int(vc) - 12; y <= int(vc) + 12; ++y)
                for (int x = int(uc) - 12; x <= int(uc) + 12; ++x) {
                    const double d2 = (x - uc) * (x - uc) + (y - vc) * (y - vc);
                    const double w = std::exp(-0.5 * d2 / var);
                    const double w_cut = std::max(0.0, w - std::exp(-reference::kEwaCutoff));
                    const float v = lv.texel(((x % lv.width) + lv.width) % lv.width,
                                             ((y % lv.height) + lv.height) % lv.height)[0];
                    full += w * v;
                    full_w += w;
                    cut += w_cut * v, cut_w += w_cut;
                }
            const auto r =
                test::sample1(tex, opt_for(Filter::EWA, Wrap::Periodic), s, t, k / n, 0, 0, k / n);
            // Same Gaussian, same cut (less its edge value): equal to float rounding.
            REQUIRE(r[0] == doctest::Approx(cut / cut_w).epsilon(1e-5));
            // The untruncated Gaussian: the cut changes the weights by at most ~5% of the mass.
            REQUIRE(std::abs(r[0] - full / full_w) < 0.02);
        }
    }
}

TEST_CASE("filters: wrap modes at and beyond the borders" * doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(16, 8, 2, 17));
    const ImageView base = tex.level(0);
    // Coordinates that are exact in float, so s + 1 and -s are exact too.
    const float coords[] = {0.0f, 0.03125f, 0.5f, 0.96875f, 0.25f + 1.0f / 64};
    const float fp[4] = {0.01f, 0.002f, -0.003f, 0.02f};
    for (Filter f : kAllFilters) {
        const std::string fname = filter_name(f);
        INFO(fname);
        for (float s : coords)
            for (float t : coords) {
                CAPTURE(s);
                CAPTURE(t);
                // ks, kt: the sign of the s- and t-derivatives (a mirror image flips them).
                auto at = [&](Wrap w, float ss, float tt, float ks = 1, float kt = 1) {
                    return test::sample1(tex, opt_for(f, w), ss, tt, ks * fp[0], kt * fp[1],
                                         ks * fp[2], kt * fp[3]);
                };
                const auto p = at(Wrap::Periodic, s, t);
                const auto p1 = at(Wrap::Periodic, s + 1, t - 3);
                const auto p2 = at(Wrap::Periodic, s - 2, t + 5);
                const auto m = at(Wrap::Mirror, s, t);
                const auto m1 = at(Wrap::Mirror, -s, 2 - t, -1, -1);
                const auto m2 = at(Wrap::Mirror, s + 2, -t - 4, 1, -1);
                for (int c = 0; c < 2; ++c) {
                    CHECK(p1[c] == doctest::Approx(p[c]).epsilon(1e-6));
                    CHECK(p2[c] == doctest::Approx(p[c]).epsilon(1e-6));
                    CHECK(m1[c] == doctest::Approx(m[c]).epsilon(1e-6));
                    CHECK(m2[c] == doctest::Approx(m[c]).epsilon(1e-6));
                }
            }
    }
    // Clamp: far outside is the edge texel; black: far outside is 0, at the edge half of it.
    TextureOpt bil = opt_for(Filter::Bilinear, Wrap::Clamp);
    const float t = (3 + 0.5f) / 8;
    for (float s : {-0.5f, -1e3f, -1e7f}) {
        const auto r = test::sample1(tex, bil, s, t, 0, 0, 0, 0);
        CHECK(r[0] == doctest::Approx(base.texel(0, 3)[0]));
    }
    for (float s : {1.5f, 1e3f, 1e7f}) {
        const auto r = test::sample1(tex, bil, s, t, 0, 0, 0, 0);
        CHECK(r[1] == doctest::Approx(base.texel(15, 3)[1]));
    }
    bil.swrap = bil.twrap = Wrap::Black;
    CHECK(test::sample1(tex, bil, -0.5f, t, 0, 0, 0, 0)[0] == 0.0f);
    CHECK(test::sample1(tex, bil, 1e7f, t, 0, 0, 0, 0)[0] == 0.0f);
    CHECK(test::sample1(tex, bil, 0.0f, t, 0, 0, 0, 0)[0] ==
          doctest::Approx(0.5 * base.texel(0, 3)[0]));
    // Mixed per-axis wrap: periodic in s, black in t.
    TextureOpt mixed = opt_for(Filter::Bilinear, Wrap::Periodic);
    mixed.twrap = Wrap::Black;
    CHECK(test::sample1(tex, mixed, 1.5f + 1.0f / 32, -0.5f, 0, 0, 0, 0)[0] == 0.0f);
    CHECK(test::sample1(tex, mixed, 1.0f + 1.0f / 32, t, 0, 0, 0, 0)[0] ==
          doctest::Approx(base.texel(0, 3)[0]));
}

TEST_CASE("filters: results stay within the texture's range (no negative lobes)" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(40, 30, 1, 77));
    test::Rng rng(8);
    for (Filter f :
         {Filter::Point, Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA})
        for (Wrap w : kAllWraps) {
            const std::string fname = filter_name(f);
            INFO(fname);
            for (int it = 0; it < 300; ++it) {
                const test::Footprint4 fp = test::random_footprint(rng, 1e-4, 2.0, 100);
                const auto r =
                    test::sample1(tex, opt_for(f, w), float(rng.uniform(-1, 2)),
                                  float(rng.uniform(-1, 2)), fp.dsdx, fp.dtdx, fp.dsdy, fp.dtdy);
                REQUIRE(r[0] >= 0.0f);
                REQUIRE(r[0] <= 1.0f);
            }
        }
}

namespace {

// Requests as SoA arrays, run in one batch on one ISA.
struct Batch {
    std::vector<float> s, t, d[4];
    void add(float ss, float tt, float a, float b, float c, float e) {
        s.push_back(ss), t.push_back(tt);
        d[0].push_back(a), d[1].push_back(b), d[2].push_back(c), d[3].push_back(e);
    }
    SampleRequests view() const {
        return {s.data(), t.data(), d[0].data(), d[1].data(), d[2].data(), d[3].data(), s.size()};
    }
};

std::vector<float> run_batch(const MipPyramid& tex, const TextureOpt& opt, const Batch& b,
                             Isa isa) {
    std::vector<float> out(size_t(tex.nchannels()) * b.s.size());
    sample(tex, opt, b.view(), tex.nchannels(), out.data(), SampleConfig{1, isa});
    return out;
}

// A coordinate in [0, 1) on a 2^-20 grid, so that its mirror images 2 - s and -s are exact.
float grid_coord(test::Rng& rng) {
    return std::ldexp(std::floor(float(rng.uniform()) * 1048576.0f), -20);
}

}  // namespace

TEST_CASE("filters: under mirror wrap a request equals its mirror images in s and t and both") {
    // White noise on an odd-sized texture and on a one-channel 64x37; rotated footprints up
    // to 16:1 and up to half the texture long, so that aniso's probes and ewa's ellipse
    // reach across tile edges.
    const MipPyramid textures[] = {MipPyramid(test::random_image(45, 29, 4, 41)),
                                   MipPyramid(test::random_image(64, 37, 1, 47))};
    test::Rng rng(43);
    Batch orig, img_s, img_t, img_st;
    for (int i = 0; i < 400; ++i) {
        const float s = grid_coord(rng), t = grid_coord(rng);
        const test::Footprint4 f = test::random_footprint(rng, 1e-3, 0.5, 16);
        // The mirror image about s = 1 (tile 1) or s = 0 (tile -1): s-derivatives negate.
        const float ms = i % 2 ? 2.0f - s : -s, mt = i % 3 ? 2.0f - t : -t;
        orig.add(s, t, f.dsdx, f.dtdx, f.dsdy, f.dtdy);
        img_s.add(ms, t, -f.dsdx, f.dtdx, -f.dsdy, f.dtdy);
        img_t.add(s, mt, f.dsdx, -f.dtdx, f.dsdy, -f.dtdy);
        img_st.add(ms, mt, -f.dsdx, -f.dtdx, -f.dsdy, -f.dtdy);
    }
    const std::pair<Wrap, Wrap> wraps[] = {
        {Wrap::Mirror, Wrap::Mirror}, {Wrap::Mirror, Wrap::Periodic}, {Wrap::Clamp, Wrap::Mirror}};
    for (const MipPyramid& tex : textures)
        for (Isa isa : supported_isas())
            for (Filter f : kAllFilters)
                for (auto [sw, tw] : wraps) {
                    const std::string iname = isa_name(isa), fname = filter_name(f),
                                      sname = wrap_name(sw), tname = wrap_name(tw);
                    INFO(tex.width() << "x" << tex.height() << " " << iname << " " << fname << " "
                                     << sname << "/" << tname);
                    TextureOpt opt = opt_for(f, sw);
                    opt.twrap = tw;
                    const auto a = run_batch(tex, opt, orig, isa);
                    std::vector<const Batch*> images;
                    if (sw == Wrap::Mirror) images.push_back(&img_s);
                    if (tw == Wrap::Mirror) images.push_back(&img_t);
                    if (sw == Wrap::Mirror && tw == Wrap::Mirror) images.push_back(&img_st);
                    for (const Batch* m : images) {
                        const auto b = run_batch(tex, opt, *m, isa);
                        double worst = 0;
                        size_t at = 0;
                        for (size_t k = 0; k < a.size(); ++k)
                            if (std::abs(double(a[k]) - b[k]) > worst)
                                worst = std::abs(double(a[k]) - b[k]), at = k;
                        const size_t i = at % orig.s.size();
                        INFO("image " << (m == &img_s   ? "s"
                                          : m == &img_t ? "t"
                                                        : "st")
                                      << ", request " << i << ": s " << orig.s[i] << " t "
                                      << orig.t[i] << " d " << orig.d[0][i] << " " << orig.d[1][i]
                                      << " " << orig.d[2][i] << " " << orig.d[3][i]);
                        // Texels in [0, 1): a few float roundings (the reductions are exact, so
                        // in practice the bits agree).
                        CHECK(worst <= 1e-6);
                    }
                }
}

TEST_CASE("filters: mirror wrap reflects a rotated footprint (stripes along it stay dark)") {
    // Texel (x, y) of 64^2 is 0.5 + 0.5 cos(2 pi (x + y) / 8); the footprint 12 texels long
    // along the stripes and 1 across, centred on a dark one (texel (30, 30)): aniso and ewa
    // stay near the stripe's value, in tile 0 and in its mirror image in tile 1 alike.
    // Unreflected, the mirror image lies across the stripes and gives their mean, 0.5.
    const int n = 64;
    Image img(n, n, 1);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
            img.texel(x, y)[0] = float(0.5 + 0.5 * std::cos(2 * 3.14159265358979 * (x + y) / 8.0));
    const MipPyramid tex(img);
    const float s = 30.5f / n, t = 30.5f / n;
    const float k = 12.0f / std::sqrt(2.0f) / n, m = 1.0f / std::sqrt(2.0f) / n;
    for (Isa isa : supported_isas())
        for (Filter f : {Filter::Aniso, Filter::EWA}) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname << " " << fname);
            TextureOpt opt = opt_for(f, Wrap::Mirror);
            Batch b;
            b.add(s, t, k, -k, m, m);
            b.add(2 - s, t, -k, -k, -m, m);
            const auto r = run_batch(tex, opt, b, isa);
            MESSAGE(iname << " " << fname << ": tile 0 " << r[0] << ", mirror image in tile 1 "
                          << r[1]);
            CHECK(r[0] < 0.2f);
            CHECK(r[1] == doctest::Approx(r[0]).epsilon(1e-6));
        }
}

namespace {

// A pyramid of a random base whose level `hi` is all ones and every other level all zeros:
// a filter's result is then its weight on level `hi`.
MipPyramid indicator_pyramid(int w, int h, int hi) {
    const MipPyramid p(test::random_image(w, h, 1, 1));
    std::vector<Image> levels;
    for (int l = 0; l < p.nlevels(); ++l) {
        Image lv(p.level(l));
        for (float& v : lv.texels) v = l == hi ? 1.0f : 0.0f;
        levels.push_back(lv);
    }
    return MipPyramid::from_levels(levels);
}

}  // namespace

namespace {

// A level-l texel of an axis n0 texels long, in level-0 texels: n0 / n_l for the floor-halved
// n_l. An axis one texel across below the top level keeps doubling from its last level with
// more texels (as fpm::level_scale takes it), as a power of two's does.
double real_texel_size(int n0, int level) {
    int n = n0, m = 0, prev = n0;
    while (m < level && n > 1) prev = n, n /= 2, ++m;
    if (n > 1) return double(n0) / n;
    return m == 0 ? std::ldexp(1.0, level) : std::ldexp(double(n0) / prev, level - m + 1);
}

}  // namespace

TEST_CASE("filters: a footprint of one real texel of level l takes level l alone (npot sizes)") {
    // Levels have their real sizes (255 -> 127 -> 63 ...), so a footprint of exactly one
    // level-l texel along each axis, n0 / n_l level-0 texels, must give level l, not a
    // blend with l + 1 by the nominal 2^l. Every ISA and the reference.
    for (const auto& wh : {std::pair{255, 255}, {257, 257}, {300, 37}, {1, 300}}) {
        const int w = wh.first, h = wh.second;  // CAPTURE cannot take a structured binding
        CAPTURE(w);
        CAPTURE(h);
        const MipPyramid tex(test::random_image(w, h, 1, uint64_t(w) * 7 + h));
        test::Rng rng(uint64_t(w) + h);
        for (int level = 1; level + 1 < tex.nlevels(); ++level) {
            CAPTURE(level);
            const ImageView lv = tex.level(level);
            // dsdx = 1 / w_l: one level-l texel.
            auto texel_size = [&](int n0) { return real_texel_size(n0, level); };
            const float dsdx = float(texel_size(w) / w), dtdy = float(texel_size(h) / h);
            const bool square = w == h;
            for (Isa isa : supported_isas()) {
                const std::string iname = isa_name(isa);
                INFO(iname);
                for (int it = 0; it < 8; ++it) {
                    const float s = float(rng.uniform()), t = float(rng.uniform());
                    float expect[1];
                    reference::bilinear_at(tex, level, s, t,
                                           opt_for(Filter::Bilinear, Wrap::Periodic), expect);
                    for (LevelNorm norm : kAllNorms) {
                        TextureOpt tri = opt_for(Filter::Trilinear, Wrap::Periodic);
                        tri.norm = norm;
                        Batch b;
                        b.add(s, t, dsdx, 0, 0, dtdy);
                        CHECK(run_batch(tex, tri, b, isa)[0] ==
                              doctest::Approx(expect[0]).epsilon(1e-5));
                    }
                    // aniso of an isotropic footprint is one probe at the centre, its size
                    // the footprint widened by a level-0 texel: sqrt(T^2 - 1) texels give
                    // one real texel T.
                    if (square) {
                        const double tw = texel_size(w);
                        const float d = float(std::sqrt(tw * tw - 1) / w);
                        Batch b;
                        b.add(s, t, d, 0, 0, d);
                        CHECK(run_batch(tex, opt_for(Filter::Aniso, Wrap::Periodic), b, isa)[0] ==
                              doctest::Approx(expect[0]).epsilon(1e-5));
                    }
                    // ewa on level l alone: the Gaussian of variance 0.5 texel^2 there
                    // (0.25 for the footprint, 0.25 for reconstruction), cut at kEwaCutoff.
                    if (w > 1) {
                        const double uc = double(s) * lv.width - 0.5,
                                     vc = double(t) * lv.height - 0.5;
                        double acc = 0, wsum = 0;
                        for (int y = int(std::floor(vc)) - 4; y <= int(std::floor(vc)) + 5; ++y)
                            for (int x = int(std::floor(uc)) - 4; x <= int(std::floor(uc)) + 5;
                                 ++x) {
                                const double d2 = (x - uc) * (x - uc) + (y - vc) * (y - vc);
                                const double wt =
                                    std::max(0.0, std::exp(-d2) - std::exp(-reference::kEwaCutoff));
                                acc += wt * lv.texel(((x % lv.width) + lv.width) % lv.width,
                                                     ((y % lv.height) + lv.height) % lv.height)[0];
                                wsum += wt;
                            }
                        Batch b;
                        b.add(s, t, dsdx, 0, 0, dtdy);
                        CHECK(run_batch(tex, opt_for(Filter::EWA, Wrap::Periodic), b, isa)[0] ==
                              doctest::Approx(acc / wsum).epsilon(5e-5));
                    }
                }
            }
        }
    }
}

TEST_CASE("filters: the blend toward a level follows the real texel sizes (255^2, 100 texels)") {
    // An isotropic footprint of 100 level-0 texels on 255^2: levels 6 (3x3, texels of 85)
    // and 7 (1x1, 255). Interpolating log texel size, level 7's weight is
    // log(100 / 85) / log(255 / 85); the nominal 2^l would give log2(100) - 6 = 0.64.
    const int n = 255;
    const MipPyramid tex = indicator_pyramid(n, n, 7);
    REQUIRE(tex.nlevels() == 8);
    const double t6 = double(n) / tex.width(6), t7 = double(n) / tex.width(7);
    // (Aniso's probe is the footprint widened by a level-0 texel: sqrt(100^2 + 1).)
    auto weight = [&](double size) { return std::log(size / t6) / std::log(t7 / t6); };
    const float d = 100.0f / n;
    for (Isa isa : supported_isas())
        for (Filter f : {Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname << " " << fname);
            const double expect = weight(f == Filter::Aniso ? std::sqrt(100.0 * 100.0 + 1) : 100.0);
            Batch b;
            b.add(0.3f, 0.6f, d, 0, 0, d);
            CHECK(run_batch(tex, opt_for(f, Wrap::Periodic), b, isa)[0] ==
                  doctest::Approx(expect).epsilon(1e-5));
        }
}

TEST_CASE("filters: power-of-two textures keep the nominal level choice, bit for bit") {
    // The real level sizes are the nominal 2^-l ones there (fpm::level_scale is 1), so
    // trilinear is the blend of floor(lod) and the next by frac(lod) of the public
    // level_of_detail, exactly as before real sizes were used.
    for (const auto& wh : {std::pair{256, 256}, {256, 32}, {1, 64}}) {
        const int w = wh.first, h = wh.second;  // CAPTURE cannot take a structured binding
        CAPTURE(w);
        CAPTURE(h);
        const MipPyramid tex(test::random_image(w, h, 2, 5));
        test::Rng rng(uint64_t(w) * 3 + h);
        for (int it = 0; it < 300; ++it) {
            const float s = float(rng.uniform(-1, 2)), t = float(rng.uniform(-1, 2));
            const test::Footprint4 fp = test::random_footprint(rng, 1e-4, 2.0, 64);
            for (LevelNorm norm : kAllNorms) {
                TextureOpt tri = opt_for(Filter::Trilinear, Wrap::Periodic);
                tri.norm = norm;
                const Jacobian j = texel_jacobian(fp.dsdx, fp.dtdx, fp.dsdy, fp.dtdy, w, h);
                const float lod = std::min(std::max(level_of_detail(j, norm, 0.0f), 0.0f),
                                           float(tex.nlevels() - 1));
                const float level = std::floor(lod);
                float expect[2];
                reference::trilinear_at(tex, int(level), lod - level, s, t, tri, expect);
                Batch b;
                b.add(s, t, fp.dsdx, fp.dtdx, fp.dsdy, fp.dtdy);
                const auto r = run_batch(tex, tri, b, Isa::Scalar);
                REQUIRE(r[0] == expect[0]);
                REQUIRE(r[1] == expect[1]);
            }
        }
    }
}

namespace {

// One request on one ISA (Scalar is the reference).
float sample_on(Isa isa, const MipPyramid& tex, const TextureOpt& opt, float s, float t, float dsdx,
                float dtdx, float dsdy, float dtdy) {
    std::vector<float> out(tex.nchannels());
    SampleRequests r{&s, &t, &dsdx, &dtdx, &dsdy, &dtdy, 1};
    sample(tex, opt, r, tex.nchannels(), out.data(), SampleConfig{1, isa});
    return out[0];
}

// An n x n one-channel texture of columns: texel (x, y) = pattern[x % pattern size].
Image column_image(int n, const std::vector<float>& pattern) {
    Image img(n, n, 1);
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) img.texel(x, y)[0] = pattern[size_t(x) % pattern.size()];
    return img;
}

}  // namespace

TEST_CASE("filters: aniso's probes are at most one texel apart, so Nyquist columns average out") {
    // Alternating +-1 columns sit at level 0's Nyquist limit; along a footprint of major
    // axis 8 texels the truth's Gaussian (sigma 4 texels) leaves ~0 of them. Probes two
    // texels apart all hit columns of one sign and gave -1 .. 1 as s moved.
    const int n = 256;
    const MipPyramid alt(column_image(n, {1.0f, -1.0f}));
    // Columns of period 4 are level 1's Nyquist limit (level 1 alternates +-1). With
    // lod_bias -2 on J = diag(32, 4) the probes' level comes from the probe budget (at most
    // 2 max_anisotropy probes one texel apart: level 1), not from the bias (level 0, where
    // 16 probes were 4 texels apart and passed these columns at full amplitude).
    const MipPyramid alt4(column_image(n, {1.0f, 1.0f, -1.0f, -1.0f}));
    // Columns of period 8 are level 2's Nyquist limit. A minor axis of 7.39 texels puts
    // the probes' size at 2^2.9 level-0 texels (sqrt(minor^2 + 1)): level 2 blended 0.9
    // toward level 3 (where the columns are 0), so level 2 keeps a weight of 0.1. Probes one probe
    // size apart were 1.87 texels of level 2 apart and gave up to 1.3e-3 (3e-4 one texel apart);
    // with a lod_bias of +1, J = diag(16, 1) on the period-4 columns, 1.41 texels of level 1 apart
    // gave up to 9.3e-3 (1.7e-3 one texel apart).
    const MipPyramid alt8(column_image(n, {1, 1, 1, 1, -1, -1, -1, -1}));
    TextureOpt opt = opt_for(Filter::Aniso, Wrap::Periodic);
    TextureOpt biased = opt, raised = opt;
    biased.lod_bias = -2.0f;
    raised.lod_bias = 1.0f;
    for (Isa isa : supported_isas()) {
        const std::string iname = isa_name(isa);
        INFO(iname);
        for (int q = 0; q < 16; ++q) {
            CAPTURE(q);
            const float s = (100.0f + 0.25f * float(q)) / n, t = 0.37f;
            CHECK(std::abs(sample_on(isa, alt, opt, s, t, 8.0f / n, 0, 0, 0.5f / n)) < 0.02f);
            CHECK(std::abs(sample_on(isa, alt4, biased, s, t, 32.0f / n, 0, 0, 4.0f / n)) < 0.02f);
            CHECK(std::abs(sample_on(isa, alt8, opt, s, t, 64.0f / n, 0, 0, 7.39f / n)) < 6e-4f);
            CHECK(std::abs(sample_on(isa, alt4, raised, s, t, 16.0f / n, 0, 0, 1.0f / n)) < 4e-3f);
        }
    }
}

TEST_CASE("filters: aniso's level follows each axis' real texel size (300x37, 37x300, 1x300)") {
    // A footprint one real level-l texel across along each axis (after aniso's widening by
    // a level-0 texel, and 0.2% over, so that rounding cannot drop it to l - 1) takes level
    // l alone. The real texels differ per axis and from 2^l (300 -> 150 -> 75 -> 37 ...:
    // 75 level-0 texels at level 6 where 2^l says 64), so a level chosen from the nominal
    // sizes blends toward l + 1 there (by 0.2 at level 6 of 300x37). On 1x300 the one-texel
    // axis is the minor one and keeps its nominal 2^l, so both choices agree.
    struct Case {
        int w, h, nominal_blends;  // levels where the nominal choice blends (at least)
    };
    for (const Case& c : {Case{300, 37, 2}, Case{37, 300, 2}, Case{1, 300, 0}}) {
        const int w = c.w, h = c.h;
        CAPTURE(w);
        CAPTURE(h);
        const MipPyramid tex(test::random_image(w, h, 1, uint64_t(w) * 5 + h));
        const TextureOpt opt = opt_for(Filter::Aniso, Wrap::Periodic);
        const float max_aniso = reference::max_anisotropy(opt);
        test::Rng rng(uint64_t(w) + 3 * h);
        int nominal_blends = 0;
        for (int level = 1; level + 1 < tex.nlevels(); ++level) {
            CAPTURE(level);
            // The level's frame: its real texels scaled to 2^l (fpm::level_scale, computed
            // here from the level sizes).
            const float ks = float(std::ldexp(1.0, level) / real_texel_size(w, level)),
                        kt = float(std::ldexp(1.0, level) / real_texel_size(h, level));
            const float texel = std::ldexp(1.0f, level) * 1.002f;
            // In the level's frame (axes scaled by ks, kt) the footprint is a circle of
            // radius m, widened to sqrt(m^2 + tent2): one level texel for m^2 = texel^2 -
            // tent2.
            const float tent2 = fpm::aniso_tent2(fpm::ellipse(1.0f, 0.0f, 0.0f, 1.0f), ks, kt);
            const float m = std::sqrt(texel * texel - tent2);
            const float dsdx = m / ks / float(w), dtdy = m / kt / float(h);
            // The nominal choice: the level of detail of the level-0 footprint itself.
            const fpm::Ellipse<float> e0 = fpm::ellipse(m / ks, 0.0f, 0.0f, m / kt);
            const float nominal = fpm::aniso_lod(e0, max_aniso, 1.0f, 1.0f);
            nominal_blends += nominal - float(level) > 0.05f;
            for (int it = 0; it < 4; ++it) {
                const float s = float(rng.uniform()), t = float(rng.uniform());
                const reference::AnisoSetup a =
                    reference::aniso_setup(tex, opt, {s, t, dsdx, 0.0f, 0.0f, dtdy});
                CHECK(a.level == level);
                CHECK(a.frac < 0.01f);
                float want[1];
                reference::bilinear_at(tex, level, s, t, opt_for(Filter::Bilinear, Wrap::Periodic),
                                       want);
                for (Isa isa : supported_isas()) {
                    const std::string iname = isa_name(isa);
                    INFO(iname);
                    CHECK(std::abs(sample_on(isa, tex, opt, s, t, dsdx, 0, 0, dtdy) - want[0]) <
                          0.01f);
                }
            }
        }
        // The sizes where the real and nominal choices part (none on 1x300).
        if (c.nominal_blends == 0)
            CHECK(nominal_blends == 0);
        else
            CHECK(nominal_blends >= c.nominal_blends);
    }
}

TEST_CASE("filters: on white noise aniso is close to the Gaussian truth at every angle") {
    // The truth of a request: level 0 under the Gaussian pixel filter, i.e. texels weighted
    // by a Gaussian of covariance 0.25 J J^T (sigma 0.5 px) plus the bilinear tent's 1/6
    // texel^2. Footprints 16 x 2 texels at random angles. White noise has as much power at
    // the probe level's Nyquist limit as anywhere: probes two texels apart let it through
    // (aniso's RMSE was 0.99x trilinear's); one texel apart they remove it (0.57x); with
    // the probes widened by a level-0 texel and the line's spread the truth's, 0.45x.
    const int n = 128;
    const MipPyramid tex(test::random_image(n, n, 1, 91));
    const ImageView l0 = tex.level(0);
    test::Rng rng(17);
    const TextureOpt tri = opt_for(Filter::Trilinear, Wrap::Periodic);
    const TextureOpt an = opt_for(Filter::Aniso, Wrap::Periodic);
    std::vector<Isa> isas = supported_isas();
    std::vector<double> err_aniso(isas.size(), 0.0);
    double err_tri = 0;
    const int count = 120;
    for (int it = 0; it < count; ++it) {
        const double a = rng.uniform(0, 6.283185307), c = std::cos(a), sn = std::sin(a);
        // J in texels: major 16 along (c, sn), minor 2 across.
        const double ux = 16 * c, vx = 16 * sn, uy = -2 * sn, vy = 2 * c;
        const float s = float(rng.uniform()), t = float(rng.uniform());
        const double suu = 0.25 * (ux * ux + uy * uy) + 1.0 / 6,
                     svv = 0.25 * (vx * vx + vy * vy) + 1.0 / 6;
        const double suv = 0.25 * (ux * vx + uy * vy), det = suu * svv - suv * suv;
        const double uc = double(s) * n - 0.5, vc = double(t) * n - 0.5;
        double acc = 0, wsum = 0;
        for (int y = int(vc) - 30; y <= int(vc) + 30; ++y)
            for (int x = int(uc) - 30; x <= int(uc) + 30; ++x) {
                const double dx = x - uc, dy = y - vc;
                const double q = (svv * dx * dx - 2 * suv * dx * dy + suu * dy * dy) / det;
                const double w = std::exp(-0.5 * q);
                acc += w * l0.texel(((x % n) + n) % n, ((y % n) + n) % n)[0];
                wsum += w;
            }
        const double truth = acc / wsum;
        const float d[4] = {float(ux / n), float(vx / n), float(uy / n), float(vy / n)};
        const double e = sample_on(Isa::Scalar, tex, tri, s, t, d[0], d[1], d[2], d[3]) - truth;
        err_tri += e * e;
        for (size_t k = 0; k < isas.size(); ++k) {
            const double ea = sample_on(isas[k], tex, an, s, t, d[0], d[1], d[2], d[3]) - truth;
            err_aniso[k] += ea * ea;
        }
    }
    const double rmse_tri = std::sqrt(err_tri / count);
    for (size_t k = 0; k < isas.size(); ++k) {
        const std::string iname = isa_name(isas[k]);
        INFO(iname);
        const double rmse = std::sqrt(err_aniso[k] / count);
        CAPTURE(rmse);
        CAPTURE(rmse_tri);
        CHECK(rmse < 0.52 * rmse_tri);
    }
}

TEST_CASE("filters: aniso blurs magnified and nearly isotropic footprints as the truth does") {
    // The truth of a request: level 0's bilinear reconstruction under the Gaussian pixel
    // filter (sigma 0.5 px), integrated on a grid of pixel offsets. Footprints of 0.3 to 3
    // texels, eccentricity up to 4, at random angles, on white noise. One trilinear probe
    // (aniso's isotropic case before its probes were widened by a level-0 texel) or one
    // bilinear one (its magnified case) keeps what the truth blurs away. Here aniso's RMSE
    // is 0.37x trilinear's.
    const int n = 64;
    const MipPyramid tex(test::random_image(n, n, 1, 93));
    test::Rng rng(29);
    const TextureOpt tri = opt_for(Filter::Trilinear, Wrap::Periodic);
    const TextureOpt an = opt_for(Filter::Aniso, Wrap::Periodic);
    const TextureOpt bil = opt_for(Filter::Bilinear, Wrap::Periodic);
    std::vector<Isa> isas = supported_isas();
    std::vector<double> err_aniso(isas.size(), 0.0);
    double err_tri = 0;
    const int count = 100, grid = 13;  // grid x grid offsets over +-3 sigma
    for (int it = 0; it < count; ++it) {
        const double major = rng.log_uniform(0.3, 3.0), minor = major / rng.uniform(1.0, 4.0);
        const double a = rng.uniform(0, 6.283185307), c = std::cos(a), sn = std::sin(a);
        const double ux = major * c, vx = major * sn, uy = -minor * sn, vy = minor * c;
        const float s = float(rng.uniform()), t = float(rng.uniform());
        double acc = 0, wsum = 0;
        for (int i = 0; i < grid; ++i)
            for (int j = 0; j < grid; ++j) {
                const double px = 1.5 * (2.0 * i / (grid - 1) - 1),
                             py = 1.5 * (2.0 * j / (grid - 1) - 1);
                const double w = std::exp(-2.0 * (px * px + py * py));
                float v[1];
                reference::bilinear_at(tex, 0, float(s + (ux * px + uy * py) / n),
                                       float(t + (vx * px + vy * py) / n), bil, v);
                acc += w * v[0];
                wsum += w;
            }
        const double truth = acc / wsum;
        const float d[4] = {float(ux / n), float(vx / n), float(uy / n), float(vy / n)};
        const double e = sample_on(Isa::Scalar, tex, tri, s, t, d[0], d[1], d[2], d[3]) - truth;
        err_tri += e * e;
        for (size_t k = 0; k < isas.size(); ++k) {
            const double ea = sample_on(isas[k], tex, an, s, t, d[0], d[1], d[2], d[3]) - truth;
            err_aniso[k] += ea * ea;
        }
    }
    const double rmse_tri = std::sqrt(err_tri / count);
    for (size_t k = 0; k < isas.size(); ++k) {
        const std::string iname = isa_name(isas[k]);
        INFO(iname);
        const double rmse = std::sqrt(err_aniso[k] / count);
        CAPTURE(rmse);
        CAPTURE(rmse_tri);
        CHECK(rmse < 0.6 * rmse_tri);
    }
}

TEST_CASE("filters: the default norm resolves per filter (svd for point and bicubic, rms else)" *
          doctest::test_suite("isa")) {
    CHECK(TextureOpt{}.norm == LevelNorm::Auto);
    CHECK(parse_norm("auto") == LevelNorm::Auto);
    CHECK(std::string(norm_name(LevelNorm::Auto)) == "auto");
    for (Filter f : kAllFilters) {
        const LevelNorm want =
            f == Filter::Point || f == Filter::Bicubic ? LevelNorm::Svd : LevelNorm::Rms;
        CHECK(resolved_norm(f, LevelNorm::Auto) == want);
        for (LevelNorm n : kAllNorms) CHECK(resolved_norm(f, n) == n);
    }
    // The default gives the resolved norm's bits on every path, where the norms' levels
    // differ (anisotropic footprints).
    const MipPyramid tex(test::random_image(64, 48, 4, 31));
    test::Rng rng(37);
    Batch b;
    for (int i = 0; i < 300; ++i) {
        const test::Footprint4 fp = test::random_footprint(rng, 1e-3, 0.5, 16);
        b.add(float(rng.uniform()), float(rng.uniform()), fp.dsdx, fp.dtdx, fp.dsdy, fp.dtdy);
    }
    for (Isa isa : supported_isas())
        for (Filter f : {Filter::Point, Filter::Bilinear, Filter::Bicubic, Filter::Trilinear}) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname << " " << fname);
            TextureOpt def = opt_for(f, Wrap::Periodic), exp = def, other = def;
            exp.norm = resolved_norm(f, LevelNorm::Auto);
            other.norm = exp.norm == LevelNorm::Svd ? LevelNorm::Rms : LevelNorm::Svd;
            const auto r = run_batch(tex, def, b, isa);
            CHECK(r == run_batch(tex, exp, b, isa));
            CHECK(r != run_batch(tex, other, b, isa));
        }
}
