#include <algorithm>
#include <array>
#include <cmath>

#include <doctest/doctest.h>

#include "base/footprint_math.h"
#include "test_util.h"

using namespace batchtex;

TEST_CASE("footprint: every norm gives k for a Jacobian k*I") {
    for (float k : {0.25f, 1.0f, 3.0f, 1000.0f}) {
        const Jacobian j{k, 0, 0, k};
        for (LevelNorm n : kAllNorms) {
            const std::string nname = norm_name(n);
            INFO(nname);
            CHECK(footprint_size(j, n) == doctest::Approx(k).epsilon(1e-6));
            CHECK(level_of_detail(j, n, 0.0f) == doctest::Approx(std::log2(k)).epsilon(1e-6));
        }
    }
}

TEST_CASE("footprint: norms of a known anisotropic Jacobian") {
    const Jacobian j{3, 0, 0, 1};  // 3 texels along x, 1 along y
    CHECK(footprint_size(j, LevelNorm::MaxAbs) == doctest::Approx(3));
    CHECK(footprint_size(j, LevelNorm::Rms) == doctest::Approx(std::sqrt(5.0)));
    CHECK(footprint_size(j, LevelNorm::Det) == doctest::Approx(std::sqrt(3.0)));
    CHECK(footprint_size(j, LevelNorm::Svd) == doctest::Approx(3));
    CHECK(level_of_detail(j, LevelNorm::Svd, 1.5f) == doctest::Approx(std::log2(3.0) + 1.5));
}

TEST_CASE("footprint: texel_jacobian scales per axis and sanitises") {
    Jacobian j = texel_jacobian(0.5f, 0.25f, -0.125f, 1.0f, 200, 100);
    CHECK(j.ux == 100.0f);
    CHECK(j.vx == 25.0f);
    CHECK(j.uy == -25.0f);
    CHECK(j.vy == 100.0f);
    const float inf = INFINITY, nan = NAN;
    j = texel_jacobian(nan, inf, -inf, 1e30f, 1, 1);
    CHECK(j.ux == 0.0f);
    CHECK(j.vx == kMaxDerivative);
    CHECK(j.uy == -kMaxDerivative);
    CHECK(j.vy == kMaxDerivative);
}

TEST_CASE("footprint: ellipse axes are the singular values, major direction maps correctly") {
    test::Rng rng(7);
    for (int it = 0; it < 2000; ++it) {
        const Jacobian j{float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)),
                         float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50))};
        const FootprintEllipse e = footprint_ellipse(j);
        // Singular values from the closed form: s1^2 + s2^2 = |J|_F^2, s1 s2 = |det|.
        const double fro =
            double(j.ux) * j.ux + double(j.vx) * j.vx + double(j.uy) * j.uy + double(j.vy) * j.vy;
        const double det = std::abs(double(j.ux) * j.vy - double(j.uy) * j.vx);
        CHECK(double(e.major) * e.major + double(e.minor) * e.minor ==
              doctest::Approx(fro).epsilon(1e-5));
        CHECK(double(e.major) * e.minor == doctest::Approx(det).epsilon(1e-4).scale(fro));
        CHECK(e.major >= e.minor);
        CHECK(std::hypot(e.dir_u, e.dir_v) == doctest::Approx(1.0).epsilon(1e-6));
        // The major direction is where J J^T stretches most: |J^T d| = major.
        const double jt_u = j.ux * e.dir_u + j.vx * e.dir_v, jt_v = j.uy * e.dir_u + j.vy * e.dir_v;
        CHECK(std::hypot(jt_u, jt_v) == doctest::Approx(e.major).epsilon(1e-4));
    }
}

TEST_CASE("footprint: Heckbert's ellipse passes through the image of the unit circle") {
    test::Rng rng(11);
    for (int it = 0; it < 200; ++it) {
        const Jacobian j{float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)),
                         float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5))};
        const HeckbertEllipse h = heckbert_ellipse(j);
        for (int k = 0; k < 8; ++k) {
            const double a = k * 0.785398163;
            const double u = j.ux * std::cos(a) + j.uy * std::sin(a);
            const double v = j.vx * std::cos(a) + j.vy * std::sin(a);
            CHECK(h.A * u * u + h.B * u * v + h.C * v * v ==
                  doctest::Approx(h.F).epsilon(1e-9).scale(h.A * h.C + 1));
        }
    }
}

TEST_CASE("footprint: degenerate Jacobians give finite ellipses") {
    FootprintEllipse e = footprint_ellipse(Jacobian{0, 0, 0, 0});
    CHECK(e.major == 0.0f);
    CHECK(e.minor == 0.0f);
    CHECK(e.dir_u == 1.0f);
    e = footprint_ellipse(Jacobian{2, 2, 4, 4});  // rank 1: both columns along (1, 1)
    CHECK(e.minor == doctest::Approx(0.0).epsilon(1e-6));
    CHECK(e.major == doctest::Approx(std::sqrt(40.0)));
    CHECK(std::abs(e.dir_u) == doctest::Approx(std::sqrt(0.5)));
    CHECK(std::abs(e.dir_v) == doctest::Approx(std::sqrt(0.5)));
    const Jacobian huge = texel_jacobian(1e30f, 1e30f, -1e30f, 1e30f, 1 << 16, 1 << 16);
    e = footprint_ellipse(huge);
    CHECK(std::isfinite(e.major));
    CHECK(std::isfinite(e.minor));
    CHECK(std::isfinite(level_of_detail(huge, LevelNorm::Rms, 0)));
    CHECK(std::isfinite(level_of_detail(Jacobian{}, LevelNorm::Det, 0)));
}

TEST_CASE("footprint: aniso's probe walk gives exp(-8 x^2) and a line no longer than counted") {
    // Weights by their ratios stay within 2.1e-4 of the Gaussian for every count, and the
    // table's 1 / std_n never exceeds its limit 1 / kAnisoLineStd: a line sd * table[n]
    // long keeps the probes at most as far apart as aniso_plan counted them.
    const fpm::AnisoLineTable& t = fpm::aniso_line_table();
    CHECK(t.row[0].inv_std == 0.0f);
    CHECK(t.row[1].inv_std == 0.0f);
    CHECK(t.row[2].inv_std == doctest::Approx(4.0).epsilon(1e-4));
    for (int n = 1; n <= fpm::kAnisoProbeLimit; ++n) {
        CAPTURE(n);
        fpm::AnisoWalk<float> w = fpm::aniso_walk(float(n), t.row[n].w0, t.row[n].r0, t.row[n].q);
        for (int i = 0; i < n; ++i, w.step()) {
            const double x = (i + 0.5) / n - 0.5;
            REQUIRE(w.x == doctest::Approx(x).epsilon(1e-5));
            REQUIRE(std::abs(w.w / std::exp(-8.0 * double(w.x) * w.x) - 1) < 2.1e-4);
        }
        if (n >= 2) {
            REQUIRE(t.row[n].inv_std <= 1.0f / fpm::kAnisoLineStd);
        }
    }
}

TEST_CASE("footprint: aniso's lower probes are at most one texel of their level apart") {
    // For random footprints, anisotropy caps and lod biases (negative and positive) on a
    // 2048^2 pyramid: the line that aniso_plan counts its probes for, over the count, is at
    // most one texel of the lower level (2^level level-0 texels) and, on the upper level,
    // one of its texels, unless the count is at the cap of 2 max_anisotropy probes.
    test::Rng rng(31);
    const int nlevels = 12;
    int capped = 0, checked = 0;
    for (int it = 0; it < 20000; ++it) {
        const float major = float(std::exp2(rng.uniform(-2, 11)));
        const float minor = major / float(std::exp2(rng.uniform(0, 8)));
        const float a = float(rng.uniform(0, 6.283185307));
        const float ux = major * std::cos(a), vx = major * std::sin(a);
        const float uy = -minor * std::sin(a), vy = minor * std::cos(a);
        const fpm::Ellipse<float> e = fpm::ellipse(ux, vx, uy, vy);
        const float max_aniso = std::array<float, 3>{1.0f, 4.0f, 16.0f}[it % 3];
        const float bias = std::array<float, 5>{-2.0f, -0.5f, 0.0f, 0.7f, 2.0f}[it % 5];
        const float exp2_bias = std::exp2(bias);
        const float lod = fpm::aniso_lod(e, max_aniso, exp2_bias, 1.0f);
        const int level = std::min(std::max(int(std::floor(lod)), 0), nlevels - 1);
        float lower, upper;
        fpm::aniso_plan(e, max_aniso, exp2_bias, 1.0f, nlevels, std::ldexp(1.0f, level + 1), lower,
                        upper);
        CAPTURE(major);
        CAPTURE(minor);
        CAPTURE(max_aniso);
        CAPTURE(bias);
        const float length = fpm::aniso_line_sd(e, max_aniso) / fpm::kAnisoLineStd;
        const float nmax = fpm::aniso_max_probes(max_aniso);
        if (lower >= nmax) {
            ++capped;
            continue;
        }
        ++checked;
        REQUIRE(length / lower <= std::ldexp(1.0f, level) * 1.0001f);
        REQUIRE(length / upper <= std::ldexp(1.0f, level + 1) * 1.0001f);
    }
    // Both kinds occur, and most lines are checked.
    CHECK(capped > 100);
    CHECK(checked > 10000);
}
