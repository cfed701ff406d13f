// The ground-plane scene, the truth, and properties of the batch API itself.
#include "report/scene.h"

#include <cmath>
#include <thread>

#include <doctest/doctest.h>

#include "report/metrics.h"
#include "report/truth.h"
#include "test_util.h"

using namespace batchtex;

namespace {
GroundPlane small_scene() {
    GroundPlane::Params p;
    p.width = 96;
    p.height = 64;
    p.texture_size = 128;
    p.checks = 8;
    return GroundPlane(p);
}
}  // namespace

TEST_CASE("scene: analytic derivatives match finite differences of the exact mapping") {
    const GroundPlane scene;
    test::Rng rng(1);
    int checked = 0;
    for (int it = 0; it < 2000; ++it) {
        const double x = rng.uniform(0, scene.width()), y = rng.uniform(0, scene.height());
        double d[4], s0, t0, s1, t1;
        if (!scene.derivatives(x, y, d)) continue;
        const double h = 1e-4;
        if (!scene.map(x - h, y, s0, t0) || !scene.map(x + h, y, s1, t1)) continue;
        const double scale = std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2]) + std::abs(d[3]);
        CHECK((s1 - s0) / (2 * h) == doctest::Approx(d[0]).epsilon(1e-5).scale(scale));
        CHECK((t1 - t0) / (2 * h) == doctest::Approx(d[1]).epsilon(1e-5).scale(scale));
        if (!scene.map(x, y - h, s0, t0) || !scene.map(x, y + h, s1, t1)) continue;
        CHECK((s1 - s0) / (2 * h) == doctest::Approx(d[2]).epsilon(1e-5).scale(scale));
        CHECK((t1 - t0) / (2 * h) == doctest::Approx(d[3]).epsilon(1e-5).scale(scale));
        ++checked;
    }
    CHECK(checked > 1000);
}

TEST_CASE("scene: the ground plane holds magnification, minification and anisotropy") {
    const GroundPlane scene;
    const RequestArrays req = scene.requests();
    const MipPyramid tex(scene.texture());
    int magnified = 0, minified = 0, anisotropic = 0;
    for (size_t i = 0; i < req.size(); ++i) {
        if (!req.hit[i]) {
            CHECK(std::isnan(req.s[i]));
            continue;
        }
        REQUIRE(req.s[i] >= 0.0f);
        REQUIRE(req.s[i] <= 1.0f);
        const FootprintEllipse e = footprint_ellipse(texel_jacobian(
            req.dsdx[i], req.dtdx[i], req.dsdy[i], req.dtdy[i], tex.width(), tex.height()));
        magnified += e.major < 1;
        minified += e.minor > 2;
        anisotropic += e.major > 8 * e.minor;
    }
    CHECK(magnified > 1000);
    CHECK(minified > 1000);
    CHECK(anisotropic > 1000);
    // One texel spans `magnification` pixels at the bottom centre.
    const size_t i = size_t(scene.height() - 1) * scene.width() + scene.width() / 2;
    const FootprintEllipse e = footprint_ellipse(texel_jacobian(
        req.dsdx[i], req.dtdx[i], req.dsdy[i], req.dtdy[i], tex.width(), tex.height()));
    CHECK(1.0 / e.major == doctest::Approx(scene.params().magnification).epsilon(0.01));
}

TEST_CASE("scene: requests agree with the exact mapping") {
    const GroundPlane scene = small_scene();
    const RequestArrays req = scene.requests();
    for (int y = 0; y < scene.height(); ++y)
        for (int x = 0; x < scene.width(); ++x) {
            const size_t i = size_t(y) * scene.width() + x;
            double s, t;
            const bool hit = scene.map(x + 0.5, y + 0.5, s, t);
            REQUIRE(bool(req.hit[i]) == hit);
            if (!hit) continue;
            CHECK(req.s[i] == doctest::Approx(s - std::floor(s)).epsilon(1e-6));
            CHECK(req.t[i] == doctest::Approx(t - std::floor(t)).epsilon(1e-6));
        }
}

TEST_CASE("truth: deterministic per seed, independent of threads, a constant stays constant") {
    const GroundPlane scene = small_scene();
    const MipPyramid tex(scene.texture());
    TruthOptions o;
    o.samples = 32;
    o.threads = 1;
    const Image a = render_truth(scene, tex, o);
    o.threads = 2;
    const Image b = render_truth(scene, tex, o);
    CHECK(a.texels == b.texels);
    o.seed = 2;
    const Image c = render_truth(scene, tex, o);
    CHECK(a.texels != c.texels);

    const float value[4] = {0.3f, 0.6f, 0.1f, 1.0f};
    const MipPyramid flat(test::constant_image(64, 64, 4, value));
    const Image d = render_truth(scene, flat, o);
    const std::vector<float>& bg = scene.background();
    for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x) {
            double s, t;
            if (!scene.map(x + 0.5, y + 0.5, s, t) || y < 30) continue;  // below the horizon
            for (int ch = 0; ch < 3; ++ch)
                REQUIRE(d.texel(x, y)[ch] == doctest::Approx(value[ch]).epsilon(1e-5));
        }
    CHECK(bg.size() == 4);
    CHECK_THROWS_AS(render_truth(scene, tex, TruthOptions{0}), Error);
}

TEST_CASE("truth: filters converge toward it, ewa is closest on the ground plane") {
    const GroundPlane scene = small_scene();
    const MipPyramid tex(scene.texture());
    TruthOptions o;
    o.samples = 256;
    const Image truth = render_truth(scene, tex, o);
    const RequestArrays all = scene.requests();
    const RequestArrays hits = compact_hits(all);
    std::vector<double> rmse;
    for (Filter f : {Filter::Point, Filter::Trilinear, Filter::EWA}) {
        TextureOpt opt;
        opt.filter = f;
        std::vector<float> res(4 * hits.size());
        sample(tex, opt, hits.view(), 4, res.data());
        rmse.push_back(compare_images(compose_image(hits, res.data(), 4, scene.background()), truth,
                                      3, all.hit.data())
                           .rmse);
    }
    CAPTURE(rmse[0]);
    CAPTURE(rmse[1]);
    CAPTURE(rmse[2]);
    CHECK(rmse[0] > rmse[1]);
    CHECK(rmse[1] > rmse[2]);
}

TEST_CASE("sample: results do not depend on thread count or batch split" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(200, 120, 3, 3));
    test::Rng rng(3);
    const size_t n = 20000;
    std::vector<float> s(n), t(n), d[4];
    for (auto& v : d) v.resize(n);
    for (size_t i = 0; i < n; ++i) {
        s[i] = float(rng.uniform(-1, 2));
        t[i] = float(rng.uniform(-1, 2));
        for (auto& v : d) v[i] = float(rng.uniform(-0.05, 0.05));
    }
    const SampleRequests req{s.data(),    t.data(), d[0].data(), d[1].data(), d[2].data(),
                             d[3].data(), n};
    for (Filter f : kAllFilters) {
        const std::string fname = filter_name(f);
        INFO(fname);
        TextureOpt opt;
        opt.filter = f;
        std::vector<float> one(3 * n), two(3 * n), split(3 * n);
        sample(tex, opt, req, 3, one.data(), SampleConfig{1});
        sample(tex, opt, req, 3, two.data(), SampleConfig{2});
        CHECK(one == two);
        // Two halves of the batch, odd split.
        const size_t h = 7777;
        std::vector<float> a(3 * h), b(3 * (n - h));
        sample(tex, opt,
               {s.data(), t.data(), d[0].data(), d[1].data(), d[2].data(), d[3].data(), h}, 3,
               a.data());
        sample(tex, opt,
               {s.data() + h, t.data() + h, d[0].data() + h, d[1].data() + h, d[2].data() + h,
                d[3].data() + h, n - h},
               3, b.data());
        for (int c = 0; c < 3; ++c) {
            std::copy(a.begin() + c * h, a.begin() + (c + 1) * h, split.begin() + c * n);
            std::copy(b.begin() + c * (n - h), b.begin() + (c + 1) * (n - h),
                      split.begin() + c * n + h);
        }
        CHECK(one == split);
    }
}

TEST_CASE("sample: channels past the texture's get fill, bad options and arrays are errors" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(8, 8, 2, 4));
    float s = 0.5f, t = 0.5f, z = 0.0f;
    float out[4];
    TextureOpt opt;
    opt.fill = 0.25f;
    sample(tex, opt, {&s, &t, &z, &z, &z, &z, 1}, 4, out);
    CHECK(out[2] == 0.25f);
    CHECK(out[3] == 0.25f);
    CHECK(out[0] != 0.25f);
    TextureOpt bad = opt;
    bad.anisotropic = 0.5f;
    CHECK_THROWS_AS(sample(tex, bad, {&s, &t, &z, &z, &z, &z, 1}, 2, out), Error);
    bad.anisotropic = 65;
    CHECK_THROWS_AS(sample(tex, bad, {&s, &t, &z, &z, &z, &z, 1}, 2, out), Error);
    bad.anisotropic = NAN;
    CHECK_THROWS_AS(sample(tex, bad, {&s, &t, &z, &z, &z, &z, 1}, 2, out), Error);
    bad = opt;
    bad.lod_bias = INFINITY;
    CHECK_THROWS_AS(sample(tex, bad, {&s, &t, &z, &z, &z, &z, 1}, 2, out), Error);
    CHECK_THROWS_AS(sample(tex, opt, {&s, nullptr, &z, &z, &z, &z, 1}, 2, out), Error);
    CHECK_THROWS_AS(sample(tex, opt, {&s, &t, &z, &z, &z, &z, 1}, 0, out), Error);
    sample(tex, opt, {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, 0}, 2,
           nullptr);  // n = 0: no-op
}

TEST_CASE("names: parse and print round trip, unknown names are errors naming the value") {
    for (Filter f : kAllFilters) CHECK(parse_filter(filter_name(f)) == f);
    for (Wrap w : kAllWraps) CHECK(parse_wrap(wrap_name(w)) == w);
    for (LevelNorm n : kAllNorms) CHECK(parse_norm(norm_name(n)) == n);
    CHECK(parse_wrap("repeat") == Wrap::Periodic);
    try {
        parse_filter("gaussian");
        FAIL("no error");
    } catch (const Error& e) {
        CHECK(std::string(e.what()).find("gaussian") != std::string::npos);
    }
}

TEST_CASE("metrics: compare_images on known images") {
    Image a(2, 1, 1), b(2, 1, 1);
    a.texels = {0.5f, 0.5f};
    b.texels = {0.5f, 0.3f};
    ErrorStats e = compare_images(a, b, 1);
    CHECK(e.rmse == doctest::Approx(std::sqrt(0.02)));
    CHECK(e.max_abs == doctest::Approx(0.2));
    CHECK(e.pixels == 2);
    const unsigned char mask[2] = {1, 0};
    e = compare_images(a, b, 1, mask);
    CHECK(e.rmse == 0.0);
    CHECK(std::isinf(e.psnr));
    CHECK_THROWS_AS(compare_images(a, Image(3, 1, 1), 1), Error);
}

TEST_CASE("sample: many caller threads at once on one texture give the single-threaded result") {
    const MipPyramid tex(test::random_image(128, 128, 4, 21));
    test::Rng rng(22);
    const size_t n = 30000;
    std::vector<float> s(n), t(n), d[4];
    for (auto& v : d) v.resize(n);
    for (size_t i = 0; i < n; ++i) {
        s[i] = float(rng.uniform(-1, 2));
        t[i] = float(rng.uniform(-1, 2));
        const test::Footprint4 f = test::random_footprint(rng, 1e-4, 0.1, 64);
        d[0][i] = f.dsdx, d[1][i] = f.dtdx, d[2][i] = f.dsdy, d[3][i] = f.dtdy;
    }
    const SampleRequests req{s.data(),    t.data(), d[0].data(), d[1].data(), d[2].data(),
                             d[3].data(), n};
    for (Filter f : {Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
        const std::string fname = filter_name(f);
        INFO(fname);
        TextureOpt opt;
        opt.filter = f;
        opt.auto_filter = f == Filter::EWA;  // the planner's per-thread scratch in use
        std::vector<float> expect(4 * n);
        sample(tex, opt, req, 4, expect.data(), SampleConfig{1});
        std::vector<std::vector<float>> got(6, std::vector<float>(4 * n));
        std::vector<std::thread> callers;
        for (int k = 0; k < 6; ++k)
            callers.emplace_back(
                [&, k] { sample(tex, opt, req, 4, got[k].data(), SampleConfig{k % 2 ? 0 : 1}); });
        for (auto& c : callers) c.join();
        for (const auto& g : got) CHECK(g == expect);
    }
}
