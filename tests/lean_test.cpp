// LEAN mapping: moment identities, NDF normalisation and histogram fit, rotation, furnace,
// storage precision, hard inputs, and SIMD against the scalar reference on every ISA.
#include "batchtex/lean.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <doctest/doctest.h>

#include "lobe_test_util.h"
#include "reference/lean.h"
#include "report/lean_scene.h"
#include "test_util.h"

using namespace batchtex;
using namespace batchtex::test;

namespace {

// Normals with slopes (bx, by) uniform in [-a, a]^2, as a 3-channel Signed image.
Image random_normals(int w, int h, double a, uint64_t seed) {
    Image img(w, h, 3);
    Rng rng(seed);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double bx = rng.uniform(-a, a), by = rng.uniform(-a, a);
            const double len = std::sqrt(bx * bx + by * by + 1);
            float* t = img.texel(x, y);
            t[0] = float(bx / len), t[1] = float(by / len), t[2] = float(1 / len);
        }
    return img;
}

// The slope of texel (x, y) as the build computes it (float, after normalisation).
void slope_of(const Image& n, int x, int y, double& bx, double& by) {
    float lobe[5];
    const float* t = n.texel(x, y);
    lean_lobe_of_normal(t[0], t[1], t[2], 0.0f, lobe);
    bx = lobe[0], by = lobe[1];
}

// Weighted mean and covariance of the base slopes of `n` with weights w (one per texel).
void weighted_stats(const Image& n, const std::vector<double>& w, double mean[2], double cov[3]) {
    double sw = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (int y = 0; y < n.height; ++y)
        for (int x = 0; x < n.width; ++x) {
            const double wi = w[size_t(y) * n.width + x];
            if (wi == 0) continue;
            double bx, by;
            slope_of(n, x, y, bx, by);
            sw += wi, sx += wi * bx, sy += wi * by;
            sxx += wi * bx * bx, syy += wi * by * by, sxy += wi * bx * by;
        }
    mean[0] = sx / sw, mean[1] = sy / sw;
    cov[0] = sxx / sw - mean[0] * mean[0];
    cov[1] = syy / sw - mean[1] * mean[1];
    cov[2] = sxy / sw - mean[0] * mean[1];
}

// The lobe's covariance expected from the base slopes' (cov) and s0: the documented
// clamps applied in double (the correlation of a few texels can pass +-0.99).
void expected_lobe_cov(const double cov[3], double s0, double out[3]) {
    out[0] = std::max(cov[0], 0.0) + s0;
    out[1] = std::max(cov[1], 0.0) + s0;
    const double lim = kLeanMaxCorrelation * std::sqrt(out[0] * out[1]);
    out[2] = std::clamp(cov[2], -lim, lim);
}

LeanLobes one_lobe(float bx, float by, float sxx, float syy, float sxy) {
    LeanLobes l;
    l.resize(1);
    l.data = {bx, by, sxx, syy, sxy};
    return l;
}

}  // namespace

TEST_CASE("lean level 0 reproduces the unfiltered normal") {
    const Image n = random_normals(32, 32, 1.5, 11);
    const LeanMap map = LeanMap::from_normals(n, {0.2f});
    const float s0 = map.base_variance();
    CHECK(s0 == doctest::Approx(0.02).epsilon(1e-6));
    test::Requests r;
    std::vector<int> tx, ty;
    Rng rng(3);
    for (int k = 0; k < 40; ++k) {
        const int x = int(rng.uniform() * 32), y = int(rng.uniform() * 32);
        tx.push_back(x), ty.push_back(y);
        r.add((x + 0.5f) / 32, (y + 0.5f) / 32, 1e-4f, 0, 0, 1e-4f);  // magnified
    }
    for (Isa isa : supported_isas())
        for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::Aniso}) {
            CAPTURE(std::string(isa_name(isa)));
            CAPTURE(std::string(filter_name(f)));
            TextureOpt opt;
            opt.filter = f;
            LeanLobes lobes;
            map.lookup(opt, r.view(), lobes, config_for(isa));
            for (size_t i = 0; i < r.s.size(); ++i) {
                float ref[5];
                const float* t = n.texel(tx[i], ty[i]);
                lean_lobe_of_normal(t[0], t[1], t[2], s0, ref);
                // Aniso blurs even a 0.003-texel footprint as the truth does, by blending
                // level 1 in with weight log2(sqrt(1 + minor^2)), about 7e-6 here: the
                // second moments grow by about 3e-4 of the base variance.
                for (int c = 0; c < 5; ++c) {
                    if (f == Filter::Aniso)
                        CHECK(lobes.channel(c)[i] == doctest::Approx(ref[c]).epsilon(1e-3));
                    else
                        CHECK(lobes.channel(c)[i] == ref[c]);
                }
            }
            // The lobe's NDF peaks at the normal's own half vector.
            for (size_t i = 0; i < r.s.size(); ++i) {
                const LeanLobes one =
                    one_lobe(lobes.channel(0)[i], lobes.channel(1)[i], lobes.channel(2)[i],
                             lobes.channel(3)[i], lobes.channel(4)[i]);
                const float* t = n.texel(tx[i], ty[i]);
                float hx[2] = {t[0], t[0] + 0.05f}, hy[2] = {t[1], t[1] - 0.03f},
                      hz[2] = {t[2], t[2]};
                float d_peak, d_off;
                lean_ndf(one.view(), {hx, hy, hz, 1}, &d_peak, isa);
                lean_ndf(one.view(), {hx + 1, hy + 1, hz + 1, 1}, &d_off, isa);
                // Peak value: 1 / (2 pi s0) / cos^4 of the normal.
                const double cos4 = std::pow(double(t[2]), 4);
                CHECK(d_peak == doctest::Approx(1 / (2 * kPiD * s0) / cos4)
                                    .epsilon(f == Filter::Aniso ? 1e-3 : 1e-5));
                // P22 = D cos^4 peaks at the normal's slope (D itself leans outward by 1/cos^4).
                auto c4 = [](float x, float y, float z) {
                    return std::pow(z * z / (x * x + y * y + z * z), 2.0f);
                };
                CHECK(d_off * c4(hx[1], hy[1], hz[1]) < d_peak * c4(hx[0], hy[0], hz[0]));
            }
        }
}

TEST_CASE("lean box levels are the mean and covariance of the base slopes") {
    const int size = 64;
    const Image n = random_normals(size, size, 1.2, 21);
    const LeanMap map = LeanMap::from_normals(n, {0.05f});
    const float s0 = map.base_variance();
    std::vector<double> slopes(2 * size_t(size) * size);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const size_t k = size_t(y) * size + x;
            slope_of(n, x, y, slopes[2 * k], slopes[2 * k + 1]);
        }
    for (Isa isa : supported_isas())
        for (int level = 1; level <= 6; ++level) {
            CAPTURE(std::string(isa_name(isa)));
            CAPTURE(level);
            const int m = size >> level, blk = 1 << level;
            const float d = float(blk) / size;  // footprint of exactly 2^level texels
            test::Requests r;
            for (int y = 0; y < m; ++y)
                for (int x = 0; x < m; ++x) r.add((x + 0.5f) / m, (y + 0.5f) / m, d, 0, 0, d);
            TextureOpt opt;
            opt.filter = Filter::Point;
            LeanLobes lobes;
            map.lookup(opt, r.view(), lobes, config_for(isa));
            double worst_b = 0, worst_s = 0;
            for (int y = 0; y < m; ++y)
                for (int x = 0; x < m; ++x) {
                    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
                    for (int j = 0; j < blk; ++j)
                        for (int i = 0; i < blk; ++i) {
                            const size_t k = size_t(y * blk + j) * size + x * blk + i;
                            const double bx = slopes[2 * k], by = slopes[2 * k + 1];
                            sx += bx, sy += by, sxx += bx * bx, syy += by * by, sxy += bx * by;
                        }
                    const double cnt = double(blk) * blk;
                    const double mean[2] = {sx / cnt, sy / cnt};
                    const double cov[3] = {sxx / cnt - mean[0] * mean[0],
                                           syy / cnt - mean[1] * mean[1],
                                           sxy / cnt - mean[0] * mean[1]};
                    double want[3];
                    expected_lobe_cov(cov, s0, want);
                    const size_t k = size_t(y) * m + x;
                    worst_b = std::max({worst_b, std::abs(lobes.channel(0)[k] - mean[0]),
                                        std::abs(lobes.channel(1)[k] - mean[1])});
                    worst_s = std::max({worst_s, std::abs(lobes.channel(2)[k] - want[0]),
                                        std::abs(lobes.channel(3)[k] - want[1]),
                                        std::abs(lobes.channel(4)[k] - want[2])});
                }
            // Float rounding of six box levels of values up to 1.44 (M) and 1.2 (B).
            CHECK(worst_b < 2e-6);
            CHECK(worst_s < 5e-6);
        }
}

TEST_CASE("lean filtered lobes are the filter-weighted moments of the base slopes") {
    // Every filter is a weighted mean of base texels; its weights (read off by filtering
    // one-hot images with the same filter, request and ISA) give the base slopes' weighted
    // mean and covariance, which the lobe must equal for trilinear, aniso and ewa alike.
    const int size = 16;
    const Image n = random_normals(size, size, 1.0, 31);
    const LeanMap map = LeanMap::from_normals(n, {0.05f});
    const float s0 = map.base_variance();
    Rng rng(5);
    test::Requests r;
    for (int k = 0; k < 12; ++k) {
        const test::Footprint4 f = test::random_footprint(rng, 0.5 / size, 6.0 / size, 8);
        r.add(float(rng.uniform()), float(rng.uniform()), f.dsdx, f.dtdx, f.dsdy, f.dtdy);
    }
    const size_t nr = r.s.size();
    std::vector<MipPyramid> impulses;
    Image one(size, size, 1);
    for (int p = 0; p < size * size; ++p) {
        std::fill(one.texels.begin(), one.texels.end(), 0.0f);
        one.texels[size_t(p)] = 1;
        impulses.emplace_back(one);
    }
    for (Isa isa : supported_isas())
        for (Filter f : {Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
            CAPTURE(std::string(isa_name(isa)));
            CAPTURE(std::string(filter_name(f)));
            TextureOpt opt;
            opt.filter = f;
            LeanLobes lobes;
            map.lookup(opt, r.view(), lobes, config_for(isa));
            std::vector<std::vector<double>> w(nr, std::vector<double>(size_t(size) * size));
            std::vector<float> out(nr);
            for (int p = 0; p < size * size; ++p) {
                sample(impulses[size_t(p)], opt, r.view(), 1, out.data(), config_for(isa));
                for (size_t k = 0; k < nr; ++k) w[k][size_t(p)] = out[k];
            }
            for (size_t k = 0; k < nr; ++k) {
                CAPTURE(k);
                double mean[2], cov[3];
                weighted_stats(n, w[k], mean, cov);
                double want[3];
                expected_lobe_cov(cov, s0, want);
                CHECK(std::abs(lobes.channel(0)[k] - mean[0]) < 1e-5);
                CHECK(std::abs(lobes.channel(1)[k] - mean[1]) < 1e-5);
                CHECK(std::abs(lobes.channel(2)[k] - want[0]) < 2e-5);
                CHECK(std::abs(lobes.channel(3)[k] - want[1]) < 2e-5);
                CHECK(std::abs(lobes.channel(4)[k] - want[2]) < 2e-5);
            }
        }
}

namespace {

double normal_cdf(double x) {
    return 0.5 * std::erfc(-x / std::sqrt(2.0));
}

// Pearson chi-square of one sample per base texel (drawn from that texel's lobe
// N(B_i, s0 I)) against LEAN's coarsest lobe, on 8 x 8 bins of equal probability under
// the lobe (whitened by its Cholesky factor, then each axis through the normal cdf).
double slope_chi2(const Image& n, const LeanMap& map, uint64_t seed) {
    LeanLobes lobes;
    test::Requests r;
    r.add(0.5f, 0.5f, 1, 0, 0, 1);  // the whole map: the 1x1 level
    TextureOpt opt;
    opt.filter = Filter::Point;
    map.lookup(opt, r.view(), lobes);
    const double bx = lobes.channel(0)[0], by = lobes.channel(1)[0];
    const double a = lobes.channel(2)[0], c = lobes.channel(3)[0], b = lobes.channel(4)[0];
    const double l11 = std::sqrt(a), l21 = b / l11, l22 = std::sqrt(c - l21 * l21);
    const double sd0 = std::sqrt(double(map.base_variance()));
    constexpr int kBins = 8;
    std::vector<double> count(kBins * kBins, 0.0);
    Rng rng(seed);
    auto gauss = [&] {  // Box-Muller
        const double u1 = 1 - rng.uniform(), u2 = rng.uniform();
        return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPiD * u2);
    };
    for (int y = 0; y < n.height; ++y)
        for (int x = 0; x < n.width; ++x) {
            double sx, sy;
            slope_of(n, x, y, sx, sy);
            sx += sd0 * gauss(), sy += sd0 * gauss();
            const double z1 = (sx - bx) / l11, z2 = (sy - by - l21 * z1) / l22;
            const int i = std::min(kBins - 1, int(normal_cdf(z1) * kBins));
            const int j = std::min(kBins - 1, int(normal_cdf(z2) * kBins));
            count[size_t(j) * kBins + i] += 1;
        }
    const double expected = double(n.width) * n.height / (kBins * kBins);
    double chi2 = 0;
    for (double o : count) chi2 += (o - expected) * (o - expected) / expected;
    return chi2;
}

}  // namespace

TEST_CASE("lean base slope histogram matches the coarse NDF" * doctest::test_suite("isa")) {
    // A Gaussian slope field: every texel's slope from N(mu, C). LEAN's coarsest lobe must
    // fit the histogram of the 4096 base slopes: chi-square below the 0.999 quantile of 63
    // degrees of freedom (103.5; fitting mean and covariance only lowers the statistic).
    const int size = 64;
    const double mu[2] = {0.2, -0.1}, c11 = 0.04, c12 = 0.015, c22 = 0.02;
    const double l11 = std::sqrt(c11), l21 = c12 / l11, l22 = std::sqrt(c22 - l21 * l21);
    Image g(size, size, 3), groove(size, size, 3);
    Rng rng(41);
    auto gauss = [&] {
        const double u1 = 1 - rng.uniform(), u2 = rng.uniform();
        return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPiD * u2);
    };
    auto put = [](Image& img, int x, int y, double bx, double by) {
        const double len = std::sqrt(bx * bx + by * by + 1);
        float* t = img.texel(x, y);
        t[0] = float(bx / len), t[1] = float(by / len), t[2] = float(1 / len);
    };
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const double z1 = gauss(), z2 = gauss();
            put(g, x, y, mu[0] + l11 * z1, mu[1] + l21 * z1 + l22 * z2);
            // A V-groove map: slopes +-0.3 across the grooves, the same mean and a similar
            // covariance, but two spikes, not a Gaussian.
            put(groove, x, y, (x % 2 ? 0.3 : -0.3), 0.05 * gauss());
        }
    const LeanOptions opt{0.02f};
    const double chi_g = slope_chi2(g, LeanMap::from_normals(g, opt), 7);
    const double chi_v = slope_chi2(groove, LeanMap::from_normals(groove, opt), 7);
    MESSAGE("chi2 gaussian field " << chi_g << ", v-groove " << chi_v << " (63 dof, bound 103.5)");
    CHECK(chi_g < 103.5);
    // The same test rejects a slope distribution LEAN's single Gaussian cannot represent.
    CHECK(chi_v > 103.5);
}

TEST_CASE("lean NDF integrates to one and the projected area matches quadrature" *
          doctest::test_suite("isa")) {
    // Quadrature over the hemisphere in (theta, phi), not in slope space, so the
    // slope-to-half-vector Jacobian (1 / cos^4 in D, cos^3 in d omega) is what is tested.
    const float lobes_in[][5] = {{0, 0, 0.02f, 0.02f, 0},
                                 {0.5f, -0.3f, 0.03f, 0.08f, 0.02f},
                                 {-0.6f, 0.2f, 0.1f, 0.02f, -0.03f},
                                 {0.2f, 0.4f, 0.25f, 0.15f, 0.1f}};
    const HemiGrid grid(384, 384);
    std::vector<float> d(grid.size());
    for (const auto& li : lobes_in) {
        CAPTURE(li[0]);
        const LeanLobes lobes = repeated_lobe(li, grid.size());
        for (Isa isa : supported_isas()) {
            CAPTURE(std::string(isa_name(isa)));
            lean_ndf(lobes.view(), grid.view(), d.data(), isa);
            // integral of D(h) cos(theta_h) d omega_h = 1
            CHECK(grid.integrate(d, [&](size_t k) { return grid.z[k]; }) ==
                  doctest::Approx(1.0).epsilon(1e-3));
        }
        // A(w) = integral of max(0, w.m) D(m) d omega_m, for a few w.
        lean_ndf(lobes.view(), grid.view(), d.data());
        const float ws[][3] = {{0, 0, 1}, {0.6f, 0.0f, 0.8f}, {-0.3f, 0.9f, 0.3164f}};
        for (const auto& w : ws) {
            const double q = grid.integrate(d, [&](size_t k) {
                return std::max(0.0f, w[0] * grid.x[k] + w[1] * grid.y[k] + w[2] * grid.z[k]);
            });
            const LeanLobes one = one_lobe(li[0], li[1], li[2], li[3], li[4]);
            const float wx[1] = {w[0]}, wy[1] = {w[1]}, wz[1] = {w[2]};
            float a;
            lean_projected_area(one.view(), {wx, wy, wz, 1}, &a);
            CHECK(a == doctest::Approx(q).epsilon(2e-3));
        }
    }
}

TEST_CASE("lean white furnace stays at or below one" * doctest::test_suite("isa")) {
    // f0 = 1: the integral of f(l, v) lz over the hemisphere of l. Smith (masking by the
    // lobe's exact projected area) keeps it <= 1 for every lobe and view; V-cavity does for
    // centred lobes (and stays <= 2 for tilted ones). A smooth centred lobe seen from
    // above keeps nearly all its energy.
    const float lobes_in[][5] = {{0, 0, 0.02f, 0.02f, 0},
                                 {0, 0, 0.03f, 0.12f, 0.04f},
                                 {0.4f, -0.2f, 0.04f, 0.06f, 0.01f},
                                 {-0.5f, 0.3f, 0.15f, 0.05f, -0.04f}};
    const float views[][3] = {{0, 0, 1}, {0.2f, -0.95f, 0.24f}, {-0.99f, 0, 0.141f}};
    const HemiGrid grid(256, 384);
    std::vector<float> f(grid.size());
    for (LeanMasking masking : {LeanMasking::Smith, LeanMasking::VCavity})
        for (const auto& li : lobes_in) {
            const LeanLobes lobes = repeated_lobe(li, grid.size());
            const bool centred = li[0] == 0 && li[1] == 0;
            for (const auto& v : views) {
                CAPTURE(std::string(lean_masking_name(masking)));
                CAPTURE(li[0]);
                CAPTURE(li[3]);
                CAPTURE(v[0]);
                std::vector<float> vx(grid.size(), v[0]), vy(grid.size(), v[1]),
                    vz(grid.size(), v[2]);
                lean_brdf(lobes.view(), grid.view(), {vx.data(), vy.data(), vz.data(), vx.size()},
                          LeanBrdf{1.0f, masking}, f.data());
                const double e = grid.integrate(f, [&](size_t k) { return grid.z[k]; });
                CHECK(e <= (masking == LeanMasking::Smith || centred ? 1.0 + 2e-3 : 2.0));
                CHECK(e > 0);
                if (li[2] == 0.02f && v[2] == 1) CHECK(e > 0.97);
            }
        }
}

TEST_CASE("lean rotating the map by 90 degrees swaps the variances and negates the covariance" *
          doctest::test_suite("isa")) {
    const int size = 32;
    const Image n = random_normals(size, size, 1.0, 51);
    // R(x', y') = rot(N(y', W - 1 - x')), rot(vx, vy) = (-vy, vx): the image and its
    // vectors turned by the same +90 degrees.
    Image rn(size, size, 3);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const float* t = n.texel(y, size - 1 - x);
            float* o = rn.texel(x, y);
            o[0] = -t[1], o[1] = t[0], o[2] = t[2];
        }
    const LeanMap a = LeanMap::from_normals(n, {0.1f}), b = LeanMap::from_normals(rn, {0.1f});
    // Point lookups at every level's texel centres, and ewa at rotated requests: a point
    // (s, t) of N is (1 - t, s) of R, its Jacobian turned with it.
    Rng rng(9);
    test::Requests ra, rb;
    for (int level = 0; level <= 5; ++level) {
        const int m = size >> level;
        const float d = float(1 << level) / size;
        for (int y = 0; y < m; ++y)
            for (int x = 0; x < m; ++x) {
                const float s = (x + 0.5f) / m, t = (y + 0.5f) / m;
                ra.add(s, t, d, 0, 0, d);
                rb.add(1 - t, s, 0, d, -d, 0);  // x'' = -y, y'' = x: the same size
            }
    }
    TextureOpt opt;
    opt.filter = Filter::Point;
    LeanLobes la, lb;
    a.lookup(opt, ra.view(), la);
    b.lookup(opt, rb.view(), lb);
    for (size_t i = 0; i < ra.s.size(); ++i) {
        CAPTURE(i);
        CHECK(lb.channel(0)[i] == doctest::Approx(-la.channel(1)[i]).epsilon(1e-5).scale(1));
        CHECK(lb.channel(1)[i] == doctest::Approx(la.channel(0)[i]).epsilon(1e-5).scale(1));
        CHECK(lb.channel(2)[i] == doctest::Approx(la.channel(3)[i]).epsilon(1e-5).scale(1));
        CHECK(lb.channel(3)[i] == doctest::Approx(la.channel(2)[i]).epsilon(1e-5).scale(1));
        CHECK(lb.channel(4)[i] == doctest::Approx(-la.channel(4)[i]).epsilon(1e-5).scale(1));
    }
    // EWA: rotation-covariant up to float rounding of its weights (texel centres map to
    // texel centres).
    test::Requests ea, eb;
    for (int k = 0; k < 64; ++k) {
        const test::Footprint4 f = test::random_footprint(rng, 1.0 / size, 6.0 / size, 6);
        const float s = float(rng.uniform(0.1, 0.9)), t = float(rng.uniform(0.1, 0.9));
        ea.add(s, t, f.dsdx, f.dtdx, f.dsdy, f.dtdy);
        eb.add(1 - t, s, -f.dtdx, f.dsdx, -f.dtdy, f.dsdy);
    }
    opt.filter = Filter::EWA;
    a.lookup(opt, ea.view(), la);
    b.lookup(opt, eb.view(), lb);
    for (size_t i = 0; i < ea.s.size(); ++i) {
        CAPTURE(i);
        CHECK(lb.channel(2)[i] == doctest::Approx(la.channel(3)[i]).epsilon(1e-3).scale(1));
        CHECK(lb.channel(3)[i] == doctest::Approx(la.channel(2)[i]).epsilon(1e-3).scale(1));
        CHECK(lb.channel(4)[i] == doctest::Approx(-la.channel(4)[i]).epsilon(1e-3).scale(1));
    }
}

TEST_CASE("lean SIMD lobe NDF area and BRDF match the scalar reference on every ISA") {
    // Tolerances: the lobe uses the reference's operations in the same order and no FMA,
    // so it is bit-identical; the NDF, area and BRDF differ only by exp (exp_fast,
    // relative < 2e-7) and erfc (xsimd's), so they agree to 1e-5 relative (plus 1e-30
    // absolute for values that underflow differently).
    const size_t n = 1003;  // not a multiple of any lane count: the padded tail runs too
    Rng rng(77);
    LeanLobes raw;
    raw.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const double bx = rng.uniform(-2, 2), by = rng.uniform(-2, 2);
        const double vx = rng.log_uniform(1e-7, 1), vy = rng.log_uniform(1e-7, 1);
        const double rho = rng.uniform(-1.2, 1.2);  // past +-0.99: the clamp acts
        raw.channel(0)[i] = float(bx), raw.channel(1)[i] = float(by);
        raw.channel(2)[i] = float(vx + bx * bx), raw.channel(3)[i] = float(vy + by * by);
        raw.channel(4)[i] = float(rho * std::sqrt(vx * vy) + bx * by);
    }
    std::vector<float> dir[6];
    for (auto& d : dir) d.resize(n);
    for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < 2; ++k) {
            const double th = std::acos(rng.uniform(-0.1, 1.0)), ph = rng.uniform(0, 2 * kPiD);
            dir[3 * k][i] = float(std::sin(th) * std::cos(ph));
            dir[3 * k + 1][i] = float(std::sin(th) * std::sin(ph));
            dir[3 * k + 2][i] = float(std::cos(th) * (k == 0 ? 1.0 : 2.5));  // v not unit
        }
    const float nan = std::numeric_limits<float>::quiet_NaN();
    dir[0][5] = nan, dir[5][6] = std::numeric_limits<float>::infinity(), dir[2][7] = 0;
    const DirectionsView l{dir[0].data(), dir[1].data(), dir[2].data(), n};
    const DirectionsView v{dir[3].data(), dir[4].data(), dir[5].data(), n};
    // A(w) is defined for unit w with wz > 0 (what the masking evaluates).
    std::vector<float> wu[3];
    for (auto& d : wu) d.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const double th = std::acos(rng.uniform(1e-3, 1.0)), ph = rng.uniform(0, 2 * kPiD);
        wu[0][i] = float(std::sin(th) * std::cos(ph));
        wu[1][i] = float(std::sin(th) * std::sin(ph));
        wu[2][i] = float(std::cos(th));
    }
    const DirectionsView w{wu[0].data(), wu[1].data(), wu[2].data(), n};

    LeanLobes ref = raw;
    lean_finish_lobes(ref, 5e-7f, Isa::Scalar);
    std::vector<float> d_ref(n), a_ref(n), f_ref(n);
    lean_ndf(ref.view(), l, d_ref.data(), Isa::Scalar);
    lean_projected_area(ref.view(), w, a_ref.data(), Isa::Scalar);
    lean_brdf(ref.view(), l, v, LeanBrdf{0.04f, LeanMasking::Smith}, f_ref.data(), Isa::Scalar);
    std::vector<float> fv_ref(n);
    lean_brdf(ref.view(), l, v, LeanBrdf{0.04f, LeanMasking::VCavity}, fv_ref.data(), Isa::Scalar);
    CHECK(d_ref[5] == 0.0f);
    CHECK(f_ref[5] == 0.0f);
    CHECK(f_ref[6] == 0.0f);
    CHECK(d_ref[7] == 0.0f);
    for (size_t i = 0; i < n; ++i) {
        CHECK(std::isfinite(d_ref[i]));
        CHECK(std::isfinite(f_ref[i]));
        CHECK(std::isfinite(fv_ref[i]));
        CHECK(ref.channel(2)[i] * ref.channel(3)[i] - ref.channel(4)[i] * ref.channel(4)[i] > 0);
    }
    for (Isa isa : supported_isas()) {
        CAPTURE(std::string(isa_name(isa)));
        LeanLobes lob = raw;
        lean_finish_lobes(lob, 5e-7f, isa);
        CHECK(lob.data == ref.data);
        std::vector<float> d(n), a(n), f(n), fv(n);
        lean_ndf(ref.view(), l, d.data(), isa);
        lean_projected_area(ref.view(), w, a.data(), isa);
        lean_brdf(ref.view(), l, v, LeanBrdf{0.04f, LeanMasking::Smith}, f.data(), isa);
        lean_brdf(ref.view(), l, v, LeanBrdf{0.04f, LeanMasking::VCavity}, fv.data(), isa);
        double worst[4] = {0, 0, 0, 0};
        for (size_t i = 0; i < n; ++i) {
            const float got[4] = {d[i], a[i], f[i], fv[i]},
                        want[4] = {d_ref[i], a_ref[i], f_ref[i], fv_ref[i]};
            for (int k = 0; k < 4; ++k) {
                const double err = std::abs(double(got[k]) - want[k]);
                // A(w) is compared on max(A, wz), what the masking uses: where A << wz the
                // closed form cancels (mu Phi + s phi, both tiny) and G1 = 1 either way.
                const double scale = k == 1 ? std::max(double(std::abs(want[k])), double(wu[2][i]))
                                            : std::abs(want[k]);
                if (!(err <= 1e-5 * scale + 1e-30)) {
                    CAPTURE(i);
                    CAPTURE(k);
                    CHECK(got[k] == want[k]);
                }
                if (scale != 0) worst[k] = std::max(worst[k], err / scale);
            }
        }
        MESSAGE(std::string(isa_name(isa))
                << ": worst relative error ndf " << worst[0] << ", area " << worst[1]
                << ", brdf smith " << worst[2] << ", vcavity " << worst[3]);
    }
}

TEST_CASE("lean lobes of single normals match on every ISA and the double path") {
    // The batched float path (naive shading's) is bit-identical on every ISA (same
    // operations, correctly rounded sqrt and division) and within 4e-6 relative of
    // lean_lobe_of_normal's double arithmetic; grazing, reversed, zero and NaN normals
    // clamp or go flat the same way.
    const size_t n = 517;
    Rng rng(13);
    std::vector<float> x(n), y(n), z(n);
    for (size_t i = 0; i < n; ++i) {
        x[i] = float(rng.uniform(-1, 1)), y[i] = float(rng.uniform(-1, 1)),
        z[i] = float(rng.uniform(-0.3, 1.5));
    }
    const float nan = std::numeric_limits<float>::quiet_NaN();
    x[0] = 0, y[0] = 0, z[0] = -1;  // reversed, no azimuth
    x[1] = 0, y[1] = 0, z[1] = 0;   // zero length
    x[2] = nan;
    y[3] = std::numeric_limits<float>::infinity();
    x[4] = 1, y[4] = 0, z[4] = 0;  // grazing
    const DirectionsView nv{x.data(), y.data(), z.data(), n};
    LeanLobes ref;
    lean_lobes_from_normals(nv, 0.01f, ref, Isa::Scalar);
    for (Isa isa : supported_isas()) {
        CAPTURE(std::string(isa_name(isa)));
        LeanLobes got;
        lean_lobes_from_normals(nv, 0.01f, got, isa);
        CHECK(got.data == ref.data);
    }
    for (size_t i = 0; i < n; ++i) {
        CAPTURE(i);
        float d[5];
        lean_lobe_of_normal(x[i], y[i], z[i], 0.01f, d);
        for (int c = 0; c < 5; ++c)
            CHECK(std::abs(ref.channel(c)[i] - d[c]) <= 4e-6f * (std::abs(d[c]) + 1e-3f));
    }
    CHECK(ref.channel(0)[1] == 0);
    CHECK(ref.channel(0)[2] == 0);
    CHECK(ref.channel(1)[3] == 0);
    CHECK(ref.channel(0)[0] ==
          doctest::Approx(std::sqrt(1 - kLeanMinNz * kLeanMinNz) / kLeanMinNz));
}

TEST_CASE("lean hard inputs have their documented results" * doctest::test_suite("isa")) {
    SUBCASE("a flat map is the base Beckmann lobe at every level and filter") {
        const float up[3] = {0, 0, 1};
        const LeanMap map = LeanMap::from_normals(test::constant_image(16, 16, 3, up), {0.05f});
        Rng rng(1);
        test::Requests r;
        for (int k = 0; k < 50; ++k) {
            const test::Footprint4 f = test::random_footprint(rng, 1e-4, 4.0, 16);
            r.add(float(rng.uniform()), float(rng.uniform()), f.dsdx, f.dtdx, f.dsdy, f.dtdy);
        }
        for (Filter f : {Filter::Point, Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
            TextureOpt opt;
            opt.filter = f;
            LeanLobes lobes;
            map.lookup(opt, r.view(), lobes);
            for (size_t i = 0; i < lobes.n; ++i) {
                CHECK(lobes.channel(0)[i] == 0);
                CHECK(lobes.channel(2)[i] == map.base_variance());
                CHECK(lobes.channel(4)[i] == 0);
            }
        }
        // D = exp(-tan^2 / alpha^2) / (pi alpha^2 cos^4): Beckmann.
        const LeanLobes one = one_lobe(0, 0, map.base_variance(), map.base_variance(), 0);
        for (double th : {0.0, 0.02, 0.05, 0.1}) {
            const float hx = float(std::sin(th)), hy = 0, hz = float(std::cos(th));
            float d;
            lean_ndf(one.view(), {&hx, &hy, &hz, 1}, &d);
            const double a2 = 0.05 * 0.05, t2 = std::tan(th) * std::tan(th);
            CHECK(d == doctest::Approx(std::exp(-t2 / a2) / (kPiD * a2 * std::pow(std::cos(th), 4)))
                           .epsilon(1e-4));
        }
    }
    SUBCASE("grazing, reversed, NaN and zero normals") {
        Image img(4, 1, 3);
        const float nan = std::numeric_limits<float>::quiet_NaN();
        const float texels[] = {1, 0, 0, 0.3f, -0.2f, -0.9f, nan, 0, 1, 0, 0, 0};
        std::copy(texels, texels + 12, img.texels.begin());
        const LeanMap map = LeanMap::from_normals(img, {0.1f});
        CHECK(map.invalid_texels() == 2);
        CHECK(map.clamped_texels() == 2);
        const ImageView l0 = map.moments().level(0);
        const double bmax = std::sqrt(1 - kLeanMinNz * kLeanMinNz) / kLeanMinNz;
        CHECK(l0.texel(0, 0)[0] == doctest::Approx(bmax).epsilon(1e-5));
        CHECK(l0.texel(0, 0)[1] == 0);
        // (0.3, -0.2) keeps its azimuth at the grazing limit.
        CHECK(l0.texel(1, 0)[0] / l0.texel(1, 0)[1] == doctest::Approx(-1.5).epsilon(1e-5));
        CHECK(std::hypot(l0.texel(1, 0)[0], l0.texel(1, 0)[1]) ==
              doctest::Approx(bmax).epsilon(1e-5));
        for (int x = 2; x < 4; ++x)
            for (int c = 0; c < 4; ++c) CHECK(l0.texel(x, 0)[c] == 0);
        for (int l = 0; l < map.moments().nlevels(); ++l)
            for (size_t i = 0; i < map.moments().level(l).size(); ++i)
                CHECK(std::isfinite(map.moments().level(l).data[i]));
        CHECK(map.slope_scale() == 32.0f);
    }
    SUBCASE("invalid requests get the flat base lobe") {
        const LeanMap map = LeanMap::from_normals(random_normals(8, 8, 1, 3), {0.1f});
        const float nan = std::numeric_limits<float>::quiet_NaN();
        test::Requests r;
        r.add(nan, 0.5f, 0.1f, 0, 0, 0.1f);
        r.add(0.5f, std::numeric_limits<float>::infinity(), 0.1f, 0, 0, 0.1f);
        LeanLobes lobes;
        map.lookup(TextureOpt{}, r.view(), lobes);
        for (size_t i = 0; i < 2; ++i) {
            CHECK(lobes.channel(0)[i] == 0);
            CHECK(lobes.channel(1)[i] == 0);
            CHECK(lobes.channel(2)[i] == map.base_variance());
            CHECK(lobes.channel(3)[i] == map.base_variance());
            CHECK(lobes.channel(4)[i] == 0);
        }
    }
    SUBCASE("bad options and files are Errors naming the problem") {
        const Image n = random_normals(4, 4, 1, 1);
        CHECK_THROWS_AS(LeanMap::from_normals(n, {-0.1f}), Error);
        CHECK_THROWS_AS(LeanMap::from_normals(n, {std::numeric_limits<float>::quiet_NaN()}), Error);
        CHECK(LeanMap::from_normals(n, {0.0f}).base_roughness() == kLeanMinRoughness);
        const float g[1] = {0.5f};
        CHECK_THROWS_WITH_AS(LeanMap::from_normals(test::constant_image(4, 4, 1, g)),
                             doctest::Contains("channels"), Error);
        CHECK_THROWS_WITH_AS(LeanMap::load("/nonexistent/normals.png"),
                             doctest::Contains("/nonexistent/normals.png"), Error);
        CHECK_THROWS_AS(LeanMap::from_normals(n).quantised_copy(12), Error);
        const LeanMap empty;
        CHECK(empty.width() == 0);
        LeanLobes none;
        CHECK_THROWS_WITH_AS(empty.lookup(TextureOpt{}, SampleRequests{}, none),
                             doctest::Contains("empty"), Error);
        LeanLobes one = one_lobe(0, 0, 1, 1, 0);
        float x = 0, y = 0, z = 1, f;
        CHECK_THROWS_AS(lean_brdf(one.view(), {&x, &y, &z, 1}, {&x, &y, &z, 1}, LeanBrdf{1.5f}, &f),
                        Error);
        CHECK_THROWS_WITH_AS(parse_lean_masking("ggx"), doctest::Contains("ggx"), Error);
        CHECK_THROWS_AS(lean_ndf(one.view(), {&x, &y, &z, 2}, &f), Error);
    }
}

TEST_CASE("lean quantised storage keeps the covariance error within its bound" *
          doctest::test_suite("isa")) {
    // |B| <= 1 (sc = 1): every level's lobe from 8- and 16-bit storage differs from the
    // float one by at most lean_variance_error_bound, and the bound is not vacuous (the
    // observed worst case reaches a good part of it).
    const Image n = random_normals(64, 64, 1.0, 61);
    const LeanMap map = LeanMap::from_normals(n, {0.1f});
    REQUIRE(map.slope_scale() == 1.0f);
    test::Requests r;
    for (int level = 0; level <= 6; ++level) {
        const int m = 64 >> level;
        const float d = float(1 << level) / 64;
        for (int y = 0; y < m; ++y)
            for (int x = 0; x < m; ++x) r.add((x + 0.5f) / m, (y + 0.5f) / m, d, 0, 0, d);
    }
    TextureOpt opt;
    opt.filter = Filter::Point;
    LeanLobes exact;
    map.lookup(opt, r.view(), exact);
    for (int bits : {8, 16}) {
        CAPTURE(bits);
        const LeanMap q = map.quantised_copy(bits);
        LeanLobes got;
        q.lookup(opt, r.view(), got);
        double worst = 0;
        for (size_t i = 0; i < r.s.size(); ++i) {
            const double bmax =
                std::max(std::abs(exact.channel(0)[i]), std::abs(exact.channel(1)[i]));
            // The lobe clamps (variance >= 0) only shrink an error.
            const double bound =
                lean_variance_error_bound(bits, 1.0, std::min(1.0, bmax + 1e-3)) + 1e-7;
            for (int c = 2; c < 5; ++c) {
                const double e = std::abs(double(got.channel(c)[i]) - exact.channel(c)[i]);
                CHECK(e <= bound);
                worst = std::max(worst, e / lean_variance_error_bound(bits, 1.0, 1.0));
            }
        }
        MESSAGE(bits << "-bit: worst covariance error " << worst << " of the bound, s_max "
                     << lean_max_specular_power(bits));
        CHECK(worst > 0.3);
    }
    CHECK(lean_max_specular_power(8) == doctest::Approx(1 / (1 / 254.0 + 2 / 254.0 + 1 / 64516.0)));
    CHECK(lean_max_specular_power(16) > 20000);
}

TEST_CASE("lean 8- and 16-bit normal-map files decode without sRGB") {
    const Image n = random_normals(16, 16, 0.8, 71);
    for (int bits : {8, 16}) {
        CAPTURE(bits);
        const std::string file = test::tmp_path("lean_normals_" + std::to_string(bits) + ".png");
        {
            auto out = OIIO::ImageOutput::create(file);
            REQUIRE(out);
            OIIO::ImageSpec spec(16, 16, 3,
                                 bits == 8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::UINT16);
            std::vector<float> enc(n.texels.size());
            for (size_t i = 0; i < enc.size(); ++i) enc[i] = 0.5f * n.texels[i] + 0.5f;
            REQUIRE(out->open(file, spec));
            REQUIRE(out->write_image(OIIO::TypeDesc::FLOAT, enc.data()));
            out->close();
        }
        const LeanMap from_file = LeanMap::load(file, {0.1f});
        const LeanMap exact = LeanMap::from_normals(n, {0.1f});
        const ImageView a = from_file.moments().level(0), b = exact.moments().level(0);
        double worst = 0;
        for (size_t i = 0; i < a.size(); i += 4)
            for (int c = 0; c < 2; ++c)
                worst = std::max(worst, double(std::abs(a.data[i + c] - b.data[i + c])));
        // Slopes up to 0.8 from normals quantised to 2 / (2^bits - 1) per component.
        CHECK(worst < (bits == 8 ? 2e-2 : 1e-4));
        std::remove(file.c_str());
    }
}

namespace {
LeanSceneParams small_scene() {
    LeanSceneParams p;
    p.plane.width = 96;
    p.plane.height = 60;
    p.samples = 16;
    p.repeat = 1;
    return p;
}
}  // namespace

TEST_CASE("lean scene beats naive filtered normals and its truth is deterministic" *
          doctest::test_suite("isa")) {
    const Image normals = procedural_bump_normals(128);
    LeanSceneParams p = small_scene();
    p.truth_threads = 1;
    const LeanSceneResult a = render_lean_scene(normals, p);
    p.truth_threads = 2;
    p.config.isa = Isa::Scalar;
    const LeanSceneResult b = render_lean_scene(normals, p);
    CHECK(a.pixels > 0);
    CHECK(a.truth.texels == b.truth.texels);  // whatever the thread count
    MESSAGE("rmse naive " << a.naive_rmse << ", lean " << a.lean_rmse);
    CHECK(std::isfinite(a.lean_rmse));
    CHECK(a.lean_rmse < 0.7 * a.naive_rmse);
    // The SIMD path's images agree with the scalar reference's (BRDF tolerance 1e-5 and
    // the filters' own).
    double worst = 0, peak = 0;
    for (size_t i = 0; i < a.lean.texels.size(); ++i) {
        worst = std::max(worst, double(std::abs(a.lean.texels[i] - b.lean.texels[i])));
        peak = std::max(peak, double(b.lean.texels[i]));
    }
    CHECK(worst <= 1e-4 * peak);
    for (float v : a.lean.texels) CHECK(std::isfinite(v));
}

TEST_CASE("lean CLI writes lean.csv with naive and lean rows") {
    // (One run: starting the tool takes about a second on a loaded machine. Bad files are
    // tested through the library, which the tool reports as batchtex ERROR, exit 1.)
    namespace fs = std::filesystem;
    const std::string dir = test::tmp_path("lean_cli");
    fs::remove_all(dir);
    const std::string cmd =
        std::string("'") + BATCHTEX_CLI + "' lean -o '" + dir +
        "' --width 48 --height 32 --samples 4 --size 64 --repeat 1 --filter trilinear -q";
    REQUIRE(std::system(cmd.c_str()) == 0);
    std::ifstream in(dir + "/lean.csv");
    std::string header, naive, lean;
    std::getline(in, header);
    std::getline(in, naive);
    std::getline(in, lean);
    CHECK(header == "method,ns_per_sample,rmse");
    CHECK(naive.rfind("naive,", 0) == 0);
    CHECK(lean.rfind("lean,", 0) == 0);
    for (const char* f :
         {"naive.exr", "lean.png", "truth.exr", "naive_error.png", "lean_error.exr"})
        CHECK(fs::exists(dir + "/" + f));
    fs::remove_all(dir);
}

TEST_CASE("lean lookups under mirror wrap equal their mirror images (aniso and ewa, every ISA)") {
    // LEAN's moments go through sample(), so a lookup in an odd mirror tile filters along
    // the mirrored footprint as the texture filters do: its images in s, in t and in both
    // read the same texels with the same weights. Random unit normals on 45x29.
    Image n(45, 29, 3);
    test::Rng rng(71);
    for (size_t i = 0; i < n.texels.size(); i += 3) {
        const double x = rng.uniform(-0.6, 0.6), y = rng.uniform(-0.6, 0.6);
        n.texels[i] = float(x), n.texels[i + 1] = float(y),
        n.texels[i + 2] = float(std::sqrt(1 - x * x - y * y));
    }
    const LeanMap map = LeanMap::from_normals(n, {0.1f});
    const int count = 200;
    // Groups of count requests: the originals, then their images about s = 1, t = 1, both
    // (s' = 2 - s, the s-derivatives negated; likewise t).
    std::vector<float> s(4 * count), t(4 * count), d[4];
    for (auto& v : d) v.resize(4 * count);
    for (int i = 0; i < count; ++i) {
        const test::Footprint4 f = test::random_footprint(rng, 1e-3, 0.5, 16);
        const float s0 = std::ldexp(std::floor(float(rng.uniform()) * 1048576.0f), -20);
        const float t0 = std::ldexp(std::floor(float(rng.uniform()) * 1048576.0f), -20);
        for (int g = 0; g < 4; ++g) {
            const bool in_s = g & 1, in_t = g & 2;
            const size_t k = size_t(g) * count + size_t(i);
            s[k] = in_s ? 2 - s0 : s0, t[k] = in_t ? 2 - t0 : t0;
            d[0][k] = in_s ? -f.dsdx : f.dsdx, d[2][k] = in_s ? -f.dsdy : f.dsdy;
            d[1][k] = in_t ? -f.dtdx : f.dtdx, d[3][k] = in_t ? -f.dtdy : f.dtdy;
        }
    }
    const SampleRequests req{s.data(),    t.data(),    d[0].data(), d[1].data(),
                             d[2].data(), d[3].data(), s.size()};
    for (Isa isa : supported_isas())
        for (Filter f : {Filter::Aniso, Filter::EWA}) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname << " " << fname);
            TextureOpt opt;
            opt.filter = f;
            opt.swrap = opt.twrap = Wrap::Mirror;
            LeanLobes lobes;
            map.lookup(opt, req, lobes, SampleConfig{1, isa});
            for (int g = 1; g < 4; ++g) {
                CAPTURE(g);
                double worst = 0;
                for (int c = 0; c < 5; ++c)
                    for (int i = 0; i < count; ++i)
                        worst = std::max(worst, double(std::abs(lobes.channel(c)[i] -
                                                                lobes.channel(c)[g * count + i])));
                CHECK(worst <= 1e-6);
            }
        }
}
