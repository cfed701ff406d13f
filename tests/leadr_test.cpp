// LEADR mapping: moments of known slope fields, NDF normalisation, Smith masking-shadowing
// (bounds, symmetry, Beckmann's closed form), the white furnace, hard inputs, SIMD against
// the scalar reference on every ISA, the scene and the command.
#include "batchtex/leadr.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "kernel_tolerance.h"
#include "lobe_test_util.h"
#include "report/leadr_scene.h"
#include "test_util.h"

using namespace batchtex;
using namespace batchtex::test;

namespace {

// Random lobes (means up to 1.5, variances 1e-4..0.5, correlations up to the clamp).
LeanLobes random_lobes(size_t n, Rng& rng) {
    LeanLobes lobes;
    lobes.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const double bx = rng.uniform(-1.5, 1.5), by = rng.uniform(-1.5, 1.5);
        const double vx = rng.log_uniform(1e-4, 0.5), vy = rng.log_uniform(1e-4, 0.5);
        const double rho = rng.uniform(-0.99, 0.99);
        lobes.channel(0)[i] = float(bx), lobes.channel(1)[i] = float(by);
        lobes.channel(2)[i] = float(vx), lobes.channel(3)[i] = float(vy);
        lobes.channel(4)[i] = float(rho * std::sqrt(vx * vy));
    }
    return lobes;
}

// Random directions over the sphere (some below the plane), length `len`.
void random_dirs(size_t n, Rng& rng, double len, std::vector<float> (&d)[3]) {
    for (auto& c : d) c.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const double z = rng.uniform(-0.2, 1.0), ph = rng.uniform(0, 2 * kPiD);
        const double r = std::sqrt(std::max(0.0, 1 - z * z));
        d[0][i] = float(len * r * std::cos(ph)), d[1][i] = float(len * r * std::sin(ph));
        d[2][i] = float(len * z);
    }
}

DirectionsView dview(const std::vector<float> (&d)[3]) {
    return {d[0].data(), d[1].data(), d[2].data(), d[0].size()};
}

}  // namespace

TEST_CASE("leadr level 0 holds the central-difference slopes of a quadratic height field") {
    // H = a i^2 + b j^2 + c i j: central differences are exact for a quadratic, so inside
    // the map Bx = -k (2 a i + c j), By = -k (2 b j + c i); the border (Clamp) takes the
    // one-sided difference; Periodic wraps.
    const int w = 13, h = 9;
    const double a = 0.03, b = -0.02, c = 0.01, k = 1.5;
    Image hm(w, h, 2);  // channel 1 is ignored
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            hm.texel(i, j)[0] = float(a * i * i + b * j * j + c * i * j);
            hm.texel(i, j)[1] = 1e30f;
        }
    auto H = [&](int i, int j) { return double(hm.texel(i, j)[0]); };
    for (HeightWrap wrap : {HeightWrap::Clamp, HeightWrap::Periodic}) {
        LeadrOptions o;
        o.height_scale = float(k);
        o.wrap = wrap;
        const LeadrMap m = LeadrMap::from_heights(hm, o);
        CHECK(m.invalid_texels() == 0);
        CHECK(m.width() == w);
        CHECK(m.height() == h);
        const ImageView l0 = m.moments().level(0);
        for (int j = 0; j < h; ++j)
            for (int i = 0; i < w; ++i) {
                double dx, dy;
                if (wrap == HeightWrap::Clamp) {
                    const int i0 = std::max(i - 1, 0), i1 = std::min(i + 1, w - 1);
                    const int j0 = std::max(j - 1, 0), j1 = std::min(j + 1, h - 1);
                    dx = (H(i1, j) - H(i0, j)) / (i1 - i0), dy = (H(i, j1) - H(i, j0)) / (j1 - j0);
                    if (i > 0 && i < w - 1) CHECK(dx == doctest::Approx(2 * a * i + c * j));
                    if (j > 0 && j < h - 1) CHECK(dy == doctest::Approx(2 * b * j + c * i));
                } else {
                    dx = (H((i + 1) % w, j) - H((i + w - 1) % w, j)) / 2;
                    dy = (H(i, (j + 1) % h) - H(i, (j + h - 1) % h)) / 2;
                }
                const float* t = l0.texel(i, j);
                CHECK(t[0] == doctest::Approx(-k * dx).epsilon(1e-6));
                CHECK(t[1] == doctest::Approx(-k * dy).epsilon(1e-6));
                CHECK(t[2] == t[0] * t[0]);
                CHECK(t[3] == t[1] * t[1]);
                CHECK(m.cross().level(0).texel(i, j)[0] == t[0] * t[1]);
            }
        // The slope normals are the unit normals of those slopes.
        const Image n = m.slope_normals();
        const float* t = l0.texel(5, 4);
        const float* nn = n.texel(5, 4);
        CHECK(nn[0] / nn[2] == doctest::Approx(t[0]).epsilon(1e-6));
        CHECK(nn[1] / nn[2] == doctest::Approx(t[1]).epsilon(1e-6));
        CHECK(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2] == doctest::Approx(1).epsilon(1e-6));
    }
}

TEST_CASE("leadr the coarsest level holds the moments of a sinusoid's slope distribution" *
          doctest::test_suite("isa")) {
    // H = A sin(2 pi f x / w) + C cos(2 pi g y / h), periodic: the central difference is
    // exactly A sin(2 pi f / w) cos(...), so over the whole map the slopes have mean 0,
    // Var x = (k A sin(2 pi f / w))^2 / 2, Var y likewise, no correlation. The 1x1 level
    // and a lookup that covers the map (trilinear past the last level) give that lobe.
    const int w = 64, h = 32, f = 3, g = 2;
    const double A = 2.0, C = 0.7, k = 0.8, alpha = 0.2;
    Image hm(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            hm.texel(x, y)[0] =
                float(A * std::sin(2 * kPiD * f * x / w) + C * std::cos(2 * kPiD * g * y / h));
    LeadrOptions o;
    o.height_scale = float(k);
    o.base_roughness = float(alpha);
    const LeadrMap m = LeadrMap::from_heights(hm, o);
    const double ax = k * A * std::sin(2 * kPiD * f / w), ay = k * C * std::sin(2 * kPiD * g / h);
    const double vx = ax * ax / 2, vy = ay * ay / 2, s0 = alpha * alpha / 2;
    const ImageView top = m.moments().level(m.moments().nlevels() - 1);
    CHECK(top.width == 1);
    CHECK(top.height == 1);
    CHECK(std::abs(top.texel(0, 0)[0]) < 1e-6);
    CHECK(std::abs(top.texel(0, 0)[1]) < 1e-6);
    CHECK(top.texel(0, 0)[2] == doctest::Approx(vx).epsilon(1e-5));
    CHECK(top.texel(0, 0)[3] == doctest::Approx(vy).epsilon(1e-5));
    CHECK(std::abs(m.cross().level(m.cross().nlevels() - 1).texel(0, 0)[0]) < 1e-7);
    test::Requests r;
    r.add(0.3f, 0.6f, 2.0f);  // a footprint of two map widths: the last level
    TextureOpt opt;
    opt.filter = Filter::Trilinear;
    opt.swrap = opt.twrap = Wrap::Periodic;
    LeanLobes lobes;
    m.lookup(opt, r.view(), lobes);
    CHECK(std::abs(lobes.channel(0)[0]) < 1e-6);
    CHECK(lobes.channel(2)[0] == doctest::Approx(vx + s0).epsilon(1e-5));
    CHECK(lobes.channel(3)[0] == doctest::Approx(vy + s0).epsilon(1e-5));
    CHECK(std::abs(lobes.channel(4)[0]) < 1e-6);
}

TEST_CASE("leadr lookups on every ISA match the scalar lookup" * doctest::test_suite("isa")) {
    // The lookup is LEAN's (two pyramids through sample(), the lobe finished): on a white
    // noise height map with every filter the lobes agree to the filters' tolerance.
    Rng rng(5);
    Image hm(37, 29, 1);  // npot
    for (float& v : hm.texels) v = float(rng.uniform(-2, 2));
    const LeadrMap m = LeadrMap::from_heights(hm);
    test::Requests r;
    for (int i = 0; i < 203; ++i)
        r.add(float(rng.uniform(-1, 2)), float(rng.uniform(-1, 2)),
              float(rng.log_uniform(1e-3, 0.5)));
    for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
        for (Wrap wr : {Wrap::Black, Wrap::Clamp, Wrap::Periodic, Wrap::Mirror}) {
            TextureOpt opt;
            opt.filter = f;
            opt.swrap = opt.twrap = wr;
            LeanLobes ref, got;
            m.lookup(opt, r.view(), ref, config_for(Isa::Scalar));
            for (Isa isa : supported_isas()) {
                CAPTURE(std::string(isa_name(isa)));
                CAPTURE(std::string(filter_name(f)));
                m.lookup(opt, r.view(), got, config_for(isa));
                double worst = 0;
                for (size_t i = 0; i < ref.data.size(); ++i) {
                    // Slopes here are within [-2, 2], M within [0, 4]: each filtered channel
                    // is within the filter's tolerance t (1 + 4), and Sigma = M - B^2 adds
                    // 2 |B| t (1 + 2) from B^2: 17 t in all.
                    const float tol = 17 * test::kernel_tolerance(f);
                    REQUIRE(std::abs(got.data[i] - ref.data[i]) <= tol);
                    CHECK(std::isfinite(got.data[i]));
                    worst = std::max(worst, double(std::abs(got.data[i] - ref.data[i])));
                }
                if (wr == Wrap::Periodic) MESSAGE("worst absolute difference " << worst);
            }
        }
    }
}

TEST_CASE("leadr NDF integrates to one over the projected area and its mean is the lobe's" *
          doctest::test_suite("isa")) {
    // integral of D(h) (h . z) d omega = 1, and for unit w the signed projected area
    // integral of D(h) (h . w) d omega = mu(w) = wz + w . B (hemisphere quadrature, so the
    // 1 / cos^4 Jacobian is tested), for lobes from a real lookup and hand-made ones.
    Rng rng(9);
    Image hm(32, 32, 1);
    for (float& v : hm.texels) v = float(rng.uniform(-0.5, 0.5));
    LeadrOptions o;
    o.base_roughness = 0.15f;
    const LeadrMap m = LeadrMap::from_heights(hm, o);
    test::Requests r;
    r.add(0.4f, 0.7f, 1.0f / 8);  // a few texels: a wide, correlated lobe
    r.add(0.45f, 0.5f, 1.0f / 64);
    TextureOpt opt;
    opt.filter = Filter::EWA;
    LeanLobes looked;
    m.lookup(opt, r.view(), looked);
    std::vector<std::array<float, 5>> lobes_in = {{0.3f, -0.2f, 0.03f, 0.08f, 0.02f},
                                                  {-0.5f, 0.2f, 0.1f, 0.02f, -0.03f}};
    for (size_t i = 0; i < looked.n; ++i)
        lobes_in.push_back({looked.channel(0)[i], looked.channel(1)[i], looked.channel(2)[i],
                            looked.channel(3)[i], looked.channel(4)[i]});
    const HemiGrid grid(384, 384);
    std::vector<float> d(grid.size());
    for (const auto& a : lobes_in) {
        const float li[5] = {a[0], a[1], a[2], a[3], a[4]};
        CAPTURE(li[0]);
        CAPTURE(li[2]);
        const LeanLobes lobes = repeated_lobe(li, grid.size());
        for (Isa isa : supported_isas()) {
            leadr_ndf(lobes.view(), grid.view(), d.data(), isa);
            CHECK(grid.integrate(d, [&](size_t k) { return grid.z[k]; }) ==
                  doctest::Approx(1.0).epsilon(2e-3));
        }
        const float ws[][3] = {{0.6f, 0.0f, 0.8f}, {-0.3f, 0.9f, 0.3164f}};
        for (const auto& w : ws) {
            const double q = grid.integrate(d, [&](size_t k) {
                return w[0] * grid.x[k] + w[1] * grid.y[k] + w[2] * grid.z[k];
            });
            CHECK(q == doctest::Approx(w[2] + w[0] * li[0] + w[1] * li[1]).epsilon(3e-3));
        }
    }
}

TEST_CASE("leadr masking-shadowing is in [0, 1], symmetric, and Smith's for Beckmann" *
          doctest::test_suite("isa")) {
    const size_t n = 2001;
    Rng rng(21);
    const LeanLobes lobes = random_lobes(n, rng);
    std::vector<float> l[3], v[3];
    random_dirs(n, rng, 1.0, l);
    random_dirs(n, rng, 3.0, v);  // not unit
    for (Isa isa : supported_isas())
        for (LeadrMasking mk : {LeadrMasking::HeightCorrelated, LeadrMasking::Separable}) {
            CAPTURE(std::string(isa_name(isa)));
            CAPTURE(std::string(leadr_masking_name(mk)));
            std::vector<float> g(n), gs(n);
            leadr_masking(lobes.view(), dview(l), dview(v), mk, g.data(), isa);
            leadr_masking(lobes.view(), dview(v), dview(l), mk, gs.data(), isa);
            size_t zero = 0, inside = 0;
            for (size_t i = 0; i < n; ++i) {
                CHECK(g[i] >= 0.0f);
                CHECK(g[i] <= 1.0f);
                CHECK(g[i] == gs[i]);  // the same operations on swapped operands
                const float mul =
                    l[2][i] + l[0][i] * lobes.channel(0)[i] + l[1][i] * lobes.channel(1)[i];
                if (l[2][i] <= 0 || mul <= 0) {
                    CHECK(g[i] == 0.0f);
                    ++zero;
                } else if (g[i] > 0 && g[i] < 1) {
                    ++inside;
                }
            }
            CHECK(zero > 50);     // the test reaches the cut-off
            CHECK(inside > 300);  // and real masking
        }
    // A centred isotropic lobe (Beckmann alpha, per-axis variance alpha^2 / 2): G1 is
    // Smith's closed form 1 / (1 + Lambda), Lambda = (erf(a) - 1) / 2 + exp(-a^2) /
    // (2 a sqrt(pi)), a = 1 / (alpha tan theta); separable G2 = G1(l) G1(v), correlated
    // 1 / (1 + Lambda(l) + Lambda(v)).
    for (double alpha : {0.1, 0.4, 0.9}) {
        const float s = float(alpha * alpha / 2);
        const float li[5] = {0, 0, s, s, 0};
        for (double th : {0.3, 1.0, 1.3, 1.5}) {
            const double th2 = 0.7;
            const double lam1 = [&] {
                const double a = 1 / (alpha * std::tan(th));
                return (std::erf(a) - 1) / 2 + std::exp(-a * a) / (2 * a * std::sqrt(kPiD));
            }();
            const double lam2 = [&] {
                const double a = 1 / (alpha * std::tan(th2));
                return (std::erf(a) - 1) / 2 + std::exp(-a * a) / (2 * a * std::sqrt(kPiD));
            }();
            const LeanLobes one = repeated_lobe(li, 1);
            const float lx[1] = {float(std::sin(th))}, ly[1] = {0}, lz[1] = {float(std::cos(th))};
            const float vx[1] = {0}, vy[1] = {float(std::sin(th2))}, vz[1] = {float(std::cos(th2))};
            for (Isa isa : supported_isas()) {
                float gc, gsep;
                leadr_masking(one.view(), {lx, ly, lz, 1}, {vx, vy, vz, 1},
                              LeadrMasking::HeightCorrelated, &gc, isa);
                leadr_masking(one.view(), {lx, ly, lz, 1}, {vx, vy, vz, 1}, LeadrMasking::Separable,
                              &gsep, isa);
                CAPTURE(alpha);
                CAPTURE(th);
                CHECK(gc == doctest::Approx(1 / (1 + lam1 + lam2)).epsilon(1e-4));
                CHECK(gsep == doctest::Approx(1 / ((1 + lam1) * (1 + lam2))).epsilon(1e-4));
            }
        }
    }
}

TEST_CASE("leadr BRDF is reciprocal and the white furnace stays at or below one" *
          doctest::test_suite("isa")) {
    const size_t n = 1001;
    Rng rng(33);
    const LeanLobes lobes = random_lobes(n, rng);
    std::vector<float> l[3], v[3];
    random_dirs(n, rng, 1.0, l);
    random_dirs(n, rng, 1.0, v);
    for (Isa isa : supported_isas()) {
        std::vector<float> f(n), fs(n);
        leadr_brdf(lobes.view(), dview(l), dview(v), LeadrBrdf{0.3f}, f.data(), isa);
        leadr_brdf(lobes.view(), dview(v), dview(l), LeadrBrdf{0.3f}, fs.data(), isa);
        for (size_t i = 0; i < n; ++i) {
            CHECK(f[i] >= 0);
            CHECK(std::isfinite(f[i]));
            CHECK(std::abs(f[i] - fs[i]) <= 1e-5f * std::abs(f[i]) + 1e-30f);
        }
    }
    // f0 = 1: the albedo, integral over l of f (l . n_p) = leadr_radiance, is <= 1 for
    // every lobe and view (Smith's masking removes the energy its facets block), and a
    // smooth centred lobe seen from above keeps nearly all of it.
    const float lobes_in[][5] = {{0, 0, 0.005f, 0.005f, 0},
                                 {0, 0, 0.03f, 0.12f, 0.04f},
                                 {0.4f, -0.2f, 0.04f, 0.06f, 0.01f},
                                 {-0.5f, 0.3f, 0.15f, 0.05f, -0.04f}};
    const float views[][3] = {{0, 0, 1}, {0.2f, -0.95f, 0.24f}, {-0.99f, 0, 0.141f}};
    const HemiGrid grid(256, 384);
    std::vector<float> f(grid.size());
    for (LeadrMasking mk : {LeadrMasking::HeightCorrelated, LeadrMasking::Separable})
        for (const auto& li : lobes_in) {
            const LeanLobes lb = repeated_lobe(li, grid.size());
            for (const auto& vv : views) {
                CAPTURE(li[0]);
                CAPTURE(li[3]);
                CAPTURE(vv[0]);
                std::vector<float> vx(grid.size(), vv[0]), vy(grid.size(), vv[1]),
                    vz(grid.size(), vv[2]);
                leadr_radiance(lb.view(), grid.view(), {vx.data(), vy.data(), vz.data(), vx.size()},
                               LeadrBrdf{1.0f, mk}, f.data());
                const double e = grid.integrate(f, [](size_t) { return 1.0; });
                CHECK(e <= 1.0 + 3e-3);
                // A view below the lobe's mean plane sees no facet of it: 0.
                const float muv = vv[2] + vv[0] * li[0] + vv[1] * li[1];
                CHECK((muv > 0 ? e > 0 : e == 0));
                if (li[2] == 0.005f && vv[2] == 1) CHECK(e > 0.97);
            }
        }
}

TEST_CASE("leadr SIMD masking BRDF and radiance match the scalar reference on every ISA") {
    // Same operations in the same order as the reference, no FMA; only exp and erfc differ
    // (lean-inl.h), so 1e-5 relative (plus 1e-30 absolute) as LEAN's evaluators.
    const size_t n = 1003;  // not a multiple of any lane count: the padded tail runs too
    Rng rng(41);
    const LeanLobes lobes = random_lobes(n, rng);
    std::vector<float> l[3], v[3];
    random_dirs(n, rng, 1.0, l);
    random_dirs(n, rng, 0.4, v);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    l[0][5] = nan, v[2][6] = std::numeric_limits<float>::infinity(), l[2][7] = 0;
    const LeadrBrdf b{0.04f, LeadrMasking::HeightCorrelated};
    const LeadrBrdf bs{0.5f, LeadrMasking::Separable};
    std::vector<float> ref[5];
    for (auto& r : ref) r.resize(n);
    leadr_masking(lobes.view(), dview(l), dview(v), b.masking, ref[0].data(), Isa::Scalar);
    leadr_masking(lobes.view(), dview(l), dview(v), bs.masking, ref[1].data(), Isa::Scalar);
    leadr_brdf(lobes.view(), dview(l), dview(v), b, ref[2].data(), Isa::Scalar);
    leadr_radiance(lobes.view(), dview(l), dview(v), b, ref[3].data(), Isa::Scalar);
    leadr_radiance(lobes.view(), dview(l), dview(v), bs, ref[4].data(), Isa::Scalar);
    for (int k = 0; k < 5; ++k)
        for (size_t i : {5, 6, 7}) CHECK(ref[k][i] == 0.0f);
    size_t lit = 0;
    for (size_t i = 0; i < n; ++i) lit += ref[3][i] > 0;
    CHECK(lit > n / 10);  // the rest: the NDF's cut, masked or invalid pairs
    for (Isa isa : supported_isas()) {
        CAPTURE(std::string(isa_name(isa)));
        std::vector<float> got[5];
        for (auto& g : got) g.resize(n);
        leadr_masking(lobes.view(), dview(l), dview(v), b.masking, got[0].data(), isa);
        leadr_masking(lobes.view(), dview(l), dview(v), bs.masking, got[1].data(), isa);
        leadr_brdf(lobes.view(), dview(l), dview(v), b, got[2].data(), isa);
        leadr_radiance(lobes.view(), dview(l), dview(v), b, got[3].data(), isa);
        leadr_radiance(lobes.view(), dview(l), dview(v), bs, got[4].data(), isa);
        double worst = 0;
        for (int k = 0; k < 5; ++k)
            for (size_t i = 0; i < n; ++i) {
                const double err = std::abs(double(got[k][i]) - ref[k][i]);
                if (!(err <= 1e-5 * std::abs(ref[k][i]) + 1e-30)) {
                    CAPTURE(k);
                    CAPTURE(i);
                    CHECK(got[k][i] == ref[k][i]);
                }
                if (ref[k][i] != 0) worst = std::max(worst, err / std::abs(ref[k][i]));
            }
        MESSAGE(std::string(isa_name(isa)) << ": worst relative error " << worst);
    }
}

TEST_CASE("leadr hard inputs have their documented results" * doctest::test_suite("isa")) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    // NaN heights: every difference that uses one is 0, counted; nothing non-finite.
    Image hm(8, 6, 1);
    for (int y = 0; y < 6; ++y)
        for (int x = 0; x < 8; ++x) hm.texel(x, y)[0] = float(0.5 * x + 0.25 * y);
    hm.texel(3, 2)[0] = nan;
    hm.texel(6, 4)[0] = std::numeric_limits<float>::infinity();
    LeadrOptions o;
    o.wrap = HeightWrap::Clamp;
    const LeadrMap m = LeadrMap::from_heights(hm, o);
    CHECK(m.invalid_texels() == 8);  // the 4 neighbours of each bad texel
    for (int l = 0; l < m.moments().nlevels(); ++l)
        for (float t : Image(m.moments().level(l)).texels) CHECK(std::isfinite(t));
    const ImageView l0 = m.moments().level(0);
    CHECK(l0.texel(2, 2)[0] == 0.0f);    // x difference through (3, 2)
    CHECK(l0.texel(2, 2)[1] == -0.25f);  // its y difference is clean
    CHECK(l0.texel(3, 2)[0] == -0.5f);   // the bad texel's own slope does not use it
    CHECK(l0.texel(3, 1)[1] == 0.0f);
    CHECK(l0.texel(0, 0)[0] == -0.5f);  // one-sided at the border
    // 1x1, 1xN and zero scale: flat where documented.
    Image one(1, 1, 1);
    one.texels[0] = 5.0f;
    Image col(1, 7, 1);
    for (int y = 0; y < 7; ++y) col.texel(0, y)[0] = float(y * y);
    LeadrOptions zero;
    zero.height_scale = 0.0f;
    Image ramp(8, 8, 1);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) ramp.texel(x, y)[0] = float(3 * x - y);
    const LeadrMap m1 = LeadrMap::from_heights(one), mc = LeadrMap::from_heights(col),
                   mz = LeadrMap::from_heights(ramp, zero);
    test::Requests r;
    r.add(0.5f, 0.5f, 0.01f);
    r.add(0.2f, 0.9f, 0.3f);
    r.add(nan, 0.5f, 0.01f);  // a non-finite request: the flat base lobe
    TextureOpt opt;
    opt.filter = Filter::EWA;
    const float s0 = m1.base_variance();
    for (const LeadrMap* mm : {&m1, &mz}) {
        LeanLobes lb;
        mm->lookup(opt, r.view(), lb);
        for (size_t i = 0; i < lb.n; ++i) {
            CHECK(lb.channel(0)[i] == 0.0f);
            CHECK(lb.channel(1)[i] == 0.0f);
            CHECK(lb.channel(2)[i] == s0);
            CHECK(lb.channel(3)[i] == s0);
            CHECK(lb.channel(4)[i] == 0.0f);
        }
    }
    for (float t : Image(mc.moments().level(0)).texels) CHECK(std::isfinite(t));
    for (int y = 0; y < 7; ++y) CHECK(mc.moments().level(0).texel(0, y)[0] == 0.0f);
    CHECK(mc.moments().level(0).texel(0, 3)[1] == -6.0f);  // -(16 - 4) / 2
    {
        LeanLobes lb;
        m.lookup(opt, r.view(), lb);
        CHECK(lb.channel(0)[2] == 0.0f);
        CHECK(lb.channel(2)[2] == s0);
    }
    // A huge scale: slopes shortened to kLeadrMaxSlope keeping their direction.
    LeadrOptions big;
    big.height_scale = 1e30f;
    const LeadrMap mb = LeadrMap::from_heights(ramp, big);
    CHECK(mb.clamped_texels() == 64);
    const float* t = mb.moments().level(0).texel(4, 4);
    CHECK(std::hypot(t[0], t[1]) == doctest::Approx(kLeadrMaxSlope).epsilon(1e-6));
    CHECK(t[0] / t[1] == doctest::Approx(-3.0).epsilon(1e-5));
    // Errors name what is wrong.
    LeadrOptions bad;
    bad.height_scale = nan;
    CHECK_THROWS_WITH_AS(LeadrMap::from_heights(ramp, bad), doctest::Contains("height_scale"),
                         Error);
    bad.height_scale = 1;
    bad.base_roughness = -1;
    CHECK_THROWS_WITH_AS(LeadrMap::from_heights(ramp, bad), doctest::Contains("base_roughness"),
                         Error);
    CHECK_THROWS_WITH_AS(LeadrMap::from_heights(Image()), doctest::Contains("empty"), Error);
    CHECK_THROWS_WITH_AS(parse_leadr_masking("smith"), doctest::Contains("smith"), Error);
    LeanLobes unused;
    CHECK_THROWS_AS(LeadrMap().lookup(opt, r.view(), unused), Error);
    CHECK_THROWS_WITH_AS(LeadrMap::load("/nonexistent/height.png"),
                         doctest::Contains("/nonexistent/height.png"), Error);
    const LeanLobes one_lobe = [] {
        LeanLobes lb;
        lb.resize(1);
        lb.data = {0, 0, 0.01f, 0.01f, 0};
        return lb;
    }();
    const float x[1] = {0}, z[1] = {1};
    float out;
    CHECK_THROWS_WITH_AS(
        leadr_brdf(one_lobe.view(), {x, x, z, 1}, {x, x, z, 1}, LeadrBrdf{2.0f}, &out),
        doctest::Contains("f0"), Error);
    CHECK_THROWS_WITH_AS(
        leadr_masking(one_lobe.view(), {x, x, z, 0}, {x, x, z, 1}, LeadrMasking::Separable, &out),
        doctest::Contains("l has 0"), Error);
}

namespace {
LeadrSceneParams small_scene() {
    LeadrSceneParams p;
    p.plane.width = 96;
    p.plane.height = 60;
    p.samples = 16;
    p.repeat = 1;
    return p;
}
}  // namespace

TEST_CASE("leadr scene: LEADR is closer to the ray-traced truth than LEAN, deterministically" *
          doctest::test_suite("isa")) {
    const Image hm = procedural_height_map(128);
    LeadrSceneParams p = small_scene();
    p.truth_threads = 1;
    const LeadrSceneResult a = render_leadr_scene(hm, p);
    p.truth_threads = 2;
    p.config.isa = Isa::Scalar;
    const LeadrSceneResult b = render_leadr_scene(hm, p);
    REQUIRE(a.methods.size() == 4);
    CHECK(a.methods[3] == "leadr");
    CHECK(a.pixels > 3000);
    CHECK(a.truth.texels == b.truth.texels);  // whatever the thread count
    MESSAGE("rmse naive " << a.rmse[0] << ", lean " << a.rmse[1] << ", lean_smith " << a.rmse[2]
                          << ", leadr " << a.rmse[3]);
    CHECK(a.rmse[3] < a.rmse[1]);
    CHECK(a.rmse[3] < 0.7 * a.rmse[0]);
    // At grazing view LEAN without masking is too bright; LEADR's mean is much closer.
    bool graze = false;
    for (const LeadrBand& band : a.bands)
        if (band.split == "view_angle" && band.lo == 80 && band.pixels > 100) {
            graze = true;
            CHECK(std::abs(band.mean[3] - band.truth_mean) <
                  0.5 * std::abs(band.mean[1] - band.truth_mean));
        }
    CHECK(graze);
    double worst = 0, peak = 0;
    for (size_t i = 0; i < a.images[3].texels.size(); ++i) {
        worst = std::max(worst, double(std::abs(a.images[3].texels[i] - b.images[3].texels[i])));
        peak = std::max(peak, double(b.images[3].texels[i]));
    }
    CHECK(worst <= 1e-4 * peak);
    CHECK_THROWS_WITH_AS(render_leadr_scene(Image(8, 4, 1), p), doctest::Contains("square"), Error);
    // Heights displace about their mean (an offset map renders), but not past the camera.
    Image offset = hm;
    for (float& h : offset.texels) h += 100.0f;
    LeadrSceneParams q = small_scene();
    q.samples = 1;
    CHECK(render_leadr_scene(offset, q).mean_truth > 0);
    q.height_scale = 100;
    CHECK_THROWS_WITH_AS(render_leadr_scene(hm, q), doctest::Contains("inside the height field"),
                         Error);
}

TEST_CASE("leadr CLI writes leadr.csv and leadr_bands.csv") {
    namespace fs = std::filesystem;
    const std::string dir = test::tmp_path("leadr_cli");
    fs::remove_all(dir);
    const std::string cmd =
        std::string("'") + BATCHTEX_CLI + "' leadr -o '" + dir +
        "' --width 48 --height 32 --samples 4 --size 64 --repeat 1 --filter trilinear -q";
    REQUIRE(std::system(cmd.c_str()) == 0);
    std::ifstream in(dir + "/leadr.csv");
    std::string line;
    std::vector<std::string> lines;
    while (std::getline(in, line)) lines.push_back(line);
    REQUIRE(lines.size() == 5);
    CHECK(lines[0] == "method,ns_per_sample,rmse");
    CHECK(lines[1].rfind("naive,", 0) == 0);
    CHECK(lines[2].rfind("lean,", 0) == 0);
    CHECK(lines[3].rfind("lean_smith,", 0) == 0);
    CHECK(lines[4].rfind("leadr,", 0) == 0);
    std::ifstream bands(dir + "/leadr_bands.csv");
    std::getline(bands, line);
    CHECK(line == "split,lo,hi,pixels,method,rmse,mean");
    size_t rows = 0;
    while (std::getline(bands, line)) ++rows;
    CHECK(rows == 10 * 5);  // 5 distance and 5 view-angle bands, 4 methods and the truth
    for (const char* f : {"naive.exr", "lean.png", "lean_smith.exr", "leadr.png", "truth.exr",
                          "leadr_error.png", "lean_error.exr"})
        CHECK(fs::exists(dir + "/" + f));
    fs::remove_all(dir);
}

TEST_CASE("leadr environment shading converges to the lobe's integral against the map" *
          doctest::test_suite("isa")) {
    // A smooth lat-long map Lenv(d) = 1 + 0.8 d.y + 0.3 d.x (linear in the direction, so
    // the lookup's blur leaves it nearly unchanged): the estimate with many samples equals
    // the hemisphere quadrature of Lenv(l) leadr_radiance(l, v), and a constant map gives
    // the albedo. The ISAs agree to the kernels' tolerance (the same random numbers).
    const int W = 256, H = 128;
    Image img(W, H, 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double d[3];
            latlong_to_direction((x + 0.5) / W, (y + 0.5) / H, d);
            float* t = img.texel(x, y);
            t[0] = float(1 + 0.8 * d[1] + 0.3 * d[0]);
            t[1] = 1.0f;  // the constant map's channel
            t[2] = float(1 + 0.8 * d[1] + 0.3 * d[0]);
        }
    const EnvMap env = EnvMap::from_latlong(img);
    const float lobes_in[][5] = {{0, 0, 0.02f, 0.02f, 0},
                                 {0.3f, -0.2f, 0.05f, 0.12f, 0.03f},
                                 {-0.2f, 0.1f, 0.3f, 0.2f, -0.05f}};
    const float views[][3] = {{0, 0, 1}, {0.3f, -0.8f, 0.52f}};
    const size_t reps = 8;  // independent estimates (request i's random numbers depend on i)
    const HemiGrid grid(256, 384);
    std::vector<float> f(grid.size());
    LeadrEnvOptions o;
    o.brdf.f0 = 0.5f;
    o.samples = 128;
    for (const auto& li : lobes_in)
        for (const auto& vv : views) {
            CAPTURE(li[0]);
            CAPTURE(li[2]);
            CAPTURE(vv[1]);
            const LeanLobes lb = repeated_lobe(li, grid.size());
            std::vector<float> vx(grid.size(), vv[0]), vy(grid.size(), vv[1]),
                vz(grid.size(), vv[2]);
            leadr_radiance(lb.view(), grid.view(), {vx.data(), vy.data(), vz.data(), vx.size()},
                           o.brdf, f.data());
            // Tangent (x, y, z) -> world (x, z, y): the default frame.
            const double want =
                grid.integrate(f, [&](size_t k) { return 1 + 0.8 * grid.z[k] + 0.3 * grid.x[k]; });
            const double albedo = grid.integrate(f, [](size_t) { return 1.0; });
            const LeanLobes lr = repeated_lobe(li, reps);
            std::vector<float> rx(reps, vv[0]), ry(reps, vv[1]), rz(reps, vv[2]);
            std::vector<float> ref(3 * reps);
            leadr_env_radiance(lr.view(), {rx.data(), ry.data(), rz.data(), reps}, env, o,
                               ref.data(), config_for(Isa::Scalar));
            double mean = 0, mean_c = 0;
            for (size_t i = 0; i < reps; ++i) mean += ref[i] / double(reps);
            for (size_t i = 0; i < reps; ++i) mean_c += ref[reps + i] / double(reps);
            CHECK(mean == doctest::Approx(want).epsilon(0.02));
            CHECK(mean_c == doctest::Approx(albedo).epsilon(0.02));
            for (Isa isa : supported_isas()) {
                std::vector<float> got(3 * reps);
                leadr_env_radiance(lr.view(), {rx.data(), ry.data(), rz.data(), reps}, env, o,
                                   got.data(), config_for(isa));
                for (size_t i = 0; i < got.size(); ++i)
                    CHECK(got[i] == doctest::Approx(ref[i]).epsilon(1e-4));
            }
        }
    LeadrEnvOptions bad;
    bad.samples = 0;
    const LeanLobes one = repeated_lobe(lobes_in[0], 1);
    const float z[1] = {0}, u[1] = {1};
    float out[3];
    CHECK_THROWS_WITH_AS(leadr_env_radiance(one.view(), {z, z, u, 1}, env, bad, out),
                         doctest::Contains("samples"), Error);
    CHECK_THROWS_WITH_AS(
        leadr_env_radiance(one.view(), {z, z, u, 1}, EnvMap(), LeadrEnvOptions{}, out),
        doctest::Contains("empty"), Error);
}

TEST_CASE("leadr scene under an environment: LEADR keeps the grazing sky reflection" *
          doctest::test_suite("isa")) {
    // A sky brighter overhead than at the horizon: at grazing view naive shading's mirror
    // lobe reflects the dim horizon, while the masked, wider LEADR lobe (and the truth's
    // bumps) reflect more of the sky above it.
    const int W = 128, H = 64;
    Image sky(W, H, 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const float g = 1.0f - float(y) / H;  // 1 at the top, 0 at the bottom
            float* t = sky.texel(x, y);
            t[0] = 0.15f + 0.35f * g, t[1] = 0.12f + 0.48f * g, t[2] = 0.1f + 0.9f * g;
        }
    const EnvMap env = EnvMap::from_latlong(sky);
    const Image hm = procedural_height_map(128);
    LeadrSceneParams p = small_scene();
    p.env = &env;
    p.env_samples = 8;
    p.truth_threads = 1;
    const LeadrSceneResult a = render_leadr_scene(hm, p);
    p.truth_threads = 2;
    const LeadrSceneResult b = render_leadr_scene(hm, p);
    REQUIRE(a.methods.size() == 2);
    CHECK(a.methods[1] == "leadr");
    CHECK(a.truth.texels == b.truth.texels);
    CHECK(a.images[1].texels == b.images[1].texels);  // whatever the thread count
    MESSAGE("env rmse naive " << a.rmse[0] << ", leadr " << a.rmse[1]);
    CHECK(a.mean_truth > 0.2);
    bool graze = false;
    for (const LeadrBand& band : a.bands)
        if (band.split == "view_angle" && band.lo == 85 && band.pixels > 100) {
            graze = true;
            MESSAGE("85-90: naive " << band.mean[0] << ", leadr " << band.mean[1] << ", truth "
                                    << band.truth_mean);
            CHECK(std::abs(band.mean[1] - band.truth_mean) <
                  0.6 * std::abs(band.mean[0] - band.truth_mean));
        }
    CHECK(graze);
}
