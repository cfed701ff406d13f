// Hard inputs: each has one documented result (see include/batchtex/sampler.h), on every
// filter and wrap mode, and none crashes or returns a non-finite value where the input
// allows a finite one.
#include <algorithm>
#include <cmath>
#include <limits>

#include <doctest/doctest.h>

#include "test_util.h"

using namespace batchtex;

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

struct Req {
    float s, t, dsdx, dtdx, dsdy, dtdy;
};

std::vector<float> run(const MipPyramid& tex, Filter f, Wrap w, const Req& r) {
    TextureOpt o;
    o.filter = f;
    o.swrap = o.twrap = w;
    o.fill = -1.0f;  // distinguishable from any texel
    return test::sample1(tex, o, r.s, r.t, r.dsdx, r.dtdx, r.dsdy, r.dtdy);
}

bool all_finite(const std::vector<float>& v) {
    for (float x : v)
        if (!std::isfinite(x)) return false;
    return true;
}

const Req kNormal{0.3f, 0.6f, 0.004f, 0.001f, -0.002f, 0.005f};

}  // namespace

TEST_CASE("hard inputs: a non-finite s or t gives the fill value" * doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(32, 16, 3, 1));
    const Req rows[] = {
        {kNaN, 0.5f, 0.01f, 0, 0, 0.01f},     {0.5f, kNaN, 0.01f, 0, 0, 0.01f},
        {kInf, 0.5f, 0.01f, 0, 0, 0.01f},     {-kInf, 0.5f, 0.01f, 0, 0, 0.01f},
        {0.5f, kInf, 0.01f, 0, 0, 0.01f},     {0.5f, -kInf, 0, 0, 0, 0},
        {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN}, {kInf, -kInf, kInf, kInf, kInf, kInf}};
    for (Filter f : kAllFilters)
        for (Wrap w : kAllWraps)
            for (const Req& r : rows) {
                const std::string fname = filter_name(f);
                INFO(fname);
                const std::string wname = wrap_name(w);
                INFO(wname);
                for (float v : run(tex, f, w, r)) REQUIRE(v == -1.0f);
            }
}

TEST_CASE("hard inputs: NaN derivatives count as 0, infinite ones as the clamp" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(32, 16, 3, 2));
    for (Filter f : kAllFilters)
        for (Wrap w : kAllWraps) {
            const std::string fname = filter_name(f);
            INFO(fname);
            const std::string wname = wrap_name(w);
            INFO(wname);
            Req nan_row = kNormal, zero_row = kNormal;
            nan_row.dtdx = kNaN;
            zero_row.dtdx = 0;
            CHECK(run(tex, f, w, nan_row) == run(tex, f, w, zero_row));
            Req inf_row = kNormal, max_row = kNormal;
            inf_row.dsdy = -kInf;
            max_row.dsdy = -kMaxDerivative;
            const auto a = run(tex, f, w, inf_row);
            CHECK(all_finite(a));
            CHECK(a == run(tex, f, w, max_row));
            Req huge = kNormal;
            huge.dsdy = -1e30f;
            CHECK(run(tex, f, w, huge) == a);
            Req denorm = kNormal;
            denorm.dsdx = denorm.dtdx = denorm.dsdy = denorm.dtdy = 1e-42f;
            CHECK(all_finite(run(tex, f, w, denorm)));
        }
}

TEST_CASE("hard inputs: degenerate Jacobians give finite, in-range results" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(64, 64, 1, 3));
    const Req rows[] = {
        {0.4f, 0.4f, 0, 0, 0, 0},                       // all zero
        {0.4f, 0.4f, 0.01f, 0.01f, 0.02f, 0.02f},       // rank 1, diagonal
        {0.4f, 0.4f, 0.05f, 0, 0, 0},                   // rank 1, axis-aligned
        {0.4f, 0.4f, 0.1f, 0, 0, 1e-7f},                // eccentricity 1e6, axis-aligned
        {0.4f, 0.4f, 0.07f, 0.07f, -0.7e-7f, 0.7e-7f},  // eccentricity 1e6, diagonal
        {0.4f, 0.4f, 1e-30f, 0, 0, 1e-30f},             // footprint 1e-30
        {0.4f, 0.4f, 1e6f, 0, 0, 1e6f},                 // footprint 1e6 (clamped to 1e4)
    };
    for (Filter f : kAllFilters)
        for (Wrap w : kAllWraps)
            for (const Req& r : rows) {
                const std::string fname = filter_name(f);
                INFO(fname);
                const std::string wname = wrap_name(w);
                INFO(wname);
                CAPTURE(r.dsdx);
                const auto v = run(tex, f, w, r);
                REQUIRE(all_finite(v));
                // Catmull-Rom can leave [0, 1] by up to 9/32 (reference/bicubic.cpp).
                const float slack = f == Filter::Bicubic ? 0.3f : 1e-6f;
                REQUIRE(v[0] >= -slack);
                REQUIRE(v[0] <= 1 + slack);
            }
}

TEST_CASE("hard inputs: texels near FLT_MAX give the reference's finite result on every path") {
    // The kernels sum weighted texels in float, the reference in double: a constant 3e38
    // under ewa's hundreds of weights, aniso's probes or bicubic's lobes overflowed the
    // float sum to Inf (a fuzz finding). Every path must give the reference's 3e38.
    const float big = 3e38f;
    const MipPyramid tex(test::constant_image(33, 17, 2, std::vector<float>{big, -big}.data()));
    for (Filter f : {Filter::Bicubic, Filter::Aniso, Filter::EWA}) {
        TextureOpt o;
        o.filter = f;
        o.mipmap = false;
        o.lod_bias = -3.0f;
        for (Isa isa : supported_isas()) {
            const std::string what = std::string(filter_name(f)) + " " + isa_name(isa);
            CAPTURE(what);
            float s = 0.41f, t = 0.37f, dsdx = 0.3f, dtdx = 0.1f, dsdy = -0.05f, dtdy = 0.2f;
            float out[2];
            sample(tex, o, SampleRequests{&s, &t, &dsdx, &dtdx, &dsdy, &dtdy, 1}, 2, out,
                   SampleConfig{1, isa});
            CHECK(std::isfinite(out[0]));
            CHECK(std::isfinite(out[1]));
            CHECK(std::abs(out[0] - big) <= 1e-5f * big);
            CHECK(std::abs(out[1] + big) <= 1e-5f * big);
        }
    }
}

TEST_CASE("hard inputs: in a large batch, every result that overflows a kernel is redone") {
    // The check for non-finite kernel results scans each channel of a chunk at once. Here
    // one channel holds 3e38 in a 9x7 patch and 0.5 elsewhere, the other a smooth ramp, so
    // that only requests near the patch overflow, in that channel alone (and, with
    // derivatives, in the derivatives alone). 6000 random requests (chunks of 4096 and a
    // part), 1 and 2 threads, with and without derivatives: wherever the scalar reference's
    // result is finite, every path's is (the redo's promise), and its value is within 1e-3
    // of the reference's relative to 1 + |ref| (ewa's weights are accurate to about 2e-4
    // relative at the ellipse's rim, where the patch next to 0.5 texels puts a result's
    // weight). Where the reference's own double sum overflows (bicubic's overshoot) a
    // kernel's float sum may still be finite, and is not redone.
    const float big = 3e38f;
    Image img(48, 40, 2);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            img.texel(x, y)[0] = float(x + 2 * y) / 128.0f;
            img.texel(x, y)[1] = x >= 20 && x < 29 && y >= 16 && y < 23 ? big : 0.5f;
        }
    const MipPyramid tex(img);
    test::Rng rng(41);
    const size_t n = 6000;
    std::vector<float> v[6];
    for (auto& a : v) a.resize(n);
    for (size_t i = 0; i < n; ++i) {
        v[0][i] = float(rng.uniform(0.3, 0.75));
        v[1][i] = float(rng.uniform(0.3, 0.75));
        const double major = rng.uniform(0.5, 12.0) / 48, minor = major / rng.uniform(1, 8),
                     ang = rng.uniform(0, 6.283185307179586);
        v[2][i] = float(major * std::cos(ang)), v[3][i] = float(major * std::sin(ang));
        v[4][i] = float(-minor * std::sin(ang)), v[5][i] = float(minor * std::cos(ang));
    }
    const SampleRequests req{
        v[0].data(), v[1].data(), v[2].data(), v[3].data(), v[4].data(), v[5].data(), n};
    for (Filter f : {Filter::Bicubic, Filter::Aniso, Filter::EWA})
        for (bool derivs : {false, true}) {
            TextureOpt o;
            o.filter = f;
            o.lod_bias = -1.0f;
            const size_t values = 2 * n, outputs = derivs ? 3 * values : values;
            std::vector<float> ref(outputs);
            float* const rp = ref.data();
            sample(tex, o, req, 2, rp, derivs ? rp + values : nullptr,
                   derivs ? rp + 2 * values : nullptr, SampleConfig{1, Isa::Scalar});
            size_t near_patch = 0;  // the case under test
            for (size_t i = 0; i < n; ++i) near_patch += std::abs(ref[n + i]) > 1e37f;
            CHECK(near_patch > 50);
            CHECK(near_patch < n / 2);
            for (Isa isa : supported_isas())
                for (int threads : {1, 2}) {
                    std::vector<float> out(outputs);
                    float* const op = out.data();
                    sample(tex, o, req, 2, op, derivs ? op + values : nullptr,
                           derivs ? op + 2 * values : nullptr, SampleConfig{threads, isa});
                    size_t off = 0, first = 0;
                    for (size_t k = 0; k < outputs; ++k) {
                        if (!std::isfinite(ref[k])) continue;
                        const double e = std::abs(double(out[k]) - ref[k]);
                        const bool bad = !std::isfinite(out[k]) ||
                                         (k < values && !(e <= 1e-3 * (1 + std::abs(ref[k]))));
                        if (bad && off++ == 0) first = k;
                    }
                    const std::string what = std::string(filter_name(f)) + " " + isa_name(isa) +
                                             " " + std::to_string(threads) + " threads" +
                                             (derivs ? ", derivatives" : "");
                    INFO(what << ": " << off << " off, first " << first << ": " << out[first]
                              << " against " << ref[first]);
                    CHECK(off == 0);
                }
        }
}

TEST_CASE("hard inputs: bicubic overshoots a step edge by 2/27 and any texels by at most 9/32") {
    // The bounds reference/bicubic.cpp states (and the 0.3 slack above relies on), on every
    // code path: a 0 -> 1 step along s, sampled finely across it, and the 4x4 pattern that
    // puts 1 under every positive weight product at f = 1/2 in both axes.
    Image step(16, 1, 1);
    for (int x = 8; x < 16; ++x) step.texel(x, 0)[0] = 1;
    Image worst(4, 4, 1);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 4; ++x)
            worst.texel(x, y)[0] = float((x == 1 || x == 2) == (y == 1 || y == 2));
    const MipPyramid step_tex(step), worst_tex(worst);
    std::vector<float> s;
    for (int i = 0; i < 16 * 600; ++i) s.push_back((i + 0.5f) / (16 * 600));
    const std::vector<float> t(s.size(), 0.5f), zero(s.size(), 0.0f);
    const SampleRequests req{s.data(),    t.data(),    zero.data(), zero.data(),
                             zero.data(), zero.data(), s.size()};
    TextureOpt o;
    o.filter = Filter::Bicubic;
    o.mipmap = false;
    o.swrap = o.twrap = Wrap::Clamp;
    for (Isa isa : supported_isas()) {
        INFO(isa_name(isa));
        std::vector<float> v(s.size());
        sample(step_tex, o, req, 1, v.data(), SampleConfig{1, isa});
        const float lo = *std::min_element(v.begin(), v.end()),
                    hi = *std::max_element(v.begin(), v.end());
        CHECK(lo == doctest::Approx(-2.0 / 27).epsilon(1e-4));
        CHECK(hi == doctest::Approx(1 + 2.0 / 27).epsilon(1e-4));
        TextureOpt p = o;
        p.swrap = p.twrap = Wrap::Periodic;
        const float half = 0.5f;
        float r = 0;
        const SampleRequests one{&half,       &half, zero.data(), zero.data(), zero.data(),
                                 zero.data(), 1};
        sample(worst_tex, p, one, 1, &r, SampleConfig{1, isa});
        CHECK(r == doctest::Approx(41.0 / 32).epsilon(1e-6));
    }
}

TEST_CASE("hard inputs: a negative-determinant Jacobian equals its mirror image" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(48, 40, 2, 4));
    test::Rng rng(6);
    for (Filter f : kAllFilters) {
        const std::string fname = filter_name(f);
        INFO(fname);
        for (int it = 0; it < 100; ++it) {
            Req r{float(rng.uniform()),          float(rng.uniform()),
                  float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.1, 0.1)),
                  float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.1, 0.1))};
            // Swapping x and y flips the sign of det J and leaves the footprint the same.
            const Req swapped{r.s, r.t, r.dsdy, r.dtdy, r.dsdx, r.dtdx};
            REQUIRE(run(tex, f, Wrap::Periodic, r) == run(tex, f, Wrap::Periodic, swapped));
        }
    }
}

TEST_CASE("hard inputs: a footprint wider than the texture gives the mean (periodic)" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(64, 32, 3, 5));
    const std::vector<double> mean = tex.mean();
    const Req rows[] = {{0.3f, 0.7f, 3, 0, 0, 3},
                        {0.3f, 0.7f, 1e30f, 0, 0, 1e30f},
                        {0.3f, 0.7f, 50, 50, -50, 50},
                        {0.3f, 0.7f, kInf, kInf, kInf, kInf},
                        {0.3f, 0.7f, 1e4f, 0, 0, 1e-3f}};  // long and thin, but long past the size
    for (Filter f : kAllFilters)
        for (const Req& r : rows) {
            const std::string fname = filter_name(f);
            INFO(fname);
            CAPTURE(r.dsdx);
            const auto v = run(tex, f, Wrap::Periodic, r);
            for (int c = 0; c < 3; ++c) REQUIRE(v[c] == doctest::Approx(mean[c]).epsilon(1e-5));
        }
}

TEST_CASE("hard inputs: huge coordinates reduce exactly" * doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(32, 32, 2, 6));
    for (Filter f : kAllFilters) {
        const std::string fname = filter_name(f);
        INFO(fname);
        const Req origin{0.0f, 0.25f, 0.01f, 0, 0, 0.01f};
        for (float big : {1e7f, -1e7f, 3e9f, -3e9f, 1e30f}) {
            CAPTURE(big);
            Req r = origin;
            r.s = big;  // an integer in float: periodic and mirror see s = 0
            CHECK(run(tex, f, Wrap::Periodic, r) == run(tex, f, Wrap::Periodic, origin));
            CHECK(run(tex, f, Wrap::Mirror, r) == run(tex, f, Wrap::Mirror, origin));
            Req edge = origin;
            edge.s = big > 0 ? 3.0f : -2.0f;  // clamp and black clamp to [-2, 3]
            CHECK(run(tex, f, Wrap::Clamp, r) == run(tex, f, Wrap::Clamp, edge));
            for (float v : run(tex, f, Wrap::Black, r)) CHECK(v == 0.0f);
        }
    }
}

TEST_CASE("hard inputs: 1x1, 1xN and Nx1 textures" * doctest::test_suite("isa")) {
    const float value[2] = {0.2f, 0.9f};
    const MipPyramid one(test::constant_image(1, 1, 2, value));
    const MipPyramid row(test::random_image(17, 1, 1, 7));
    const MipPyramid col(test::random_image(1, 23, 1, 8));
    test::Rng rng(9);
    for (Filter f : kAllFilters)
        for (Wrap w : {Wrap::Clamp, Wrap::Periodic, Wrap::Mirror}) {
            const std::string fname = filter_name(f);
            INFO(fname);
            const std::string wname = wrap_name(w);
            INFO(wname);
            for (int it = 0; it < 100; ++it) {
                const float k = float(rng.log_uniform(1e-6, 10));
                const Req r{float(rng.uniform(-2, 3)),
                            float(rng.uniform(-2, 3)),
                            k,
                            float(rng.uniform(-k, k)),
                            0,
                            k * float(rng.uniform(0.01, 1))};
                const auto v = run(one, f, w, r);
                REQUIRE(v[0] == doctest::Approx(0.2f));
                REQUIRE(v[1] == doctest::Approx(0.9f));
                const auto a = run(row, f, w, r);
                const auto b = run(col, f, w, r);
                REQUIRE(all_finite(a));
                REQUIRE(all_finite(b));
                // Constant along the axis of size 1: t does not matter for a row.
                Req r2 = r;
                r2.t = r.t + 0.37f;
                // EWA's cut Gaussian is not separable, and it is summed over discrete rows that all
                // hold the same texels: moving t reweighs them by up to ~1% of the contrast.
                const double tol = f == Filter::EWA ? 1e-2 : 1e-5;
                REQUIRE(run(row, f, w, r2)[0] == doctest::Approx(a[0]).epsilon(tol).scale(1.0));
            }
        }
}

TEST_CASE("hard inputs: the texture's last texel on odd-sized levels is reachable and in bounds" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(75, 37, 1, 10));
    for (int level = 0; level < tex.nlevels(); ++level) {
        const ImageView lv = tex.level(level);
        const float k = std::ldexp(1.0f, level);
        TextureOpt o;
        o.filter = Filter::Point;
        o.swrap = o.twrap = Wrap::Clamp;
        const float s = (lv.width - 0.5f) / lv.width, t = (lv.height - 0.5f) / lv.height;
        const auto v = test::sample1(tex, o, s, t, k / 75, 0, 0, k / 37);
        CHECK(v[0] == lv.texel(lv.width - 1, lv.height - 1)[0]);
    }
}
