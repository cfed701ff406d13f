// Environment-map importance sampling (env_sampling.h): chi-square goodness of fit against
// an independently computed pdf, exact table reconstruction, sample/pdf consistency,
// adversarial uniforms, zero variance, the index/coin split and the exact pmf it gives over
// all 2^64 words, and SIMD vs the reference.
// Set BATCHTEX_TEST_VERBOSE=1 to print every chi-square p-value.
#include "reference/env_sample.h"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/wait.h>
#include <vector>

#include <doctest/doctest.h>

#include "batchtex/env_sampling.h"

#include "base/cube_series.h"
#include "env/env_impl.h"
#include "kernels/kernels.h"
#include "test_util.h"

using namespace batchtex;

namespace {

// Names as strings, for messages.
std::string nm(Isa i) {
    return isa_name(i);
}
std::string nm(EnvSampleMethod m) {
    return env_method_name(m);
}
std::string nm(EnvLayout l) {
    return env_layout_name(l);
}

// ---- maps -------------------------------------------------------------------------------

Image sky_image(int w, int h, double sun_factor) {
    Image img(w, h, 3);
    double sum = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double up = 1 - (y + 0.5) / h;  // 1 at the top
            float* p = img.texel(x, y);
            p[0] = float(0.1 + 0.6 * up), p[1] = float(0.2 + 0.6 * up),
            p[2] = float(0.4 + 0.6 * up);
            sum += p[1];
        }
    if (sun_factor > 0) {
        float* s = img.texel(w * 3 / 10, h / 4);
        s[0] = s[1] = s[2] = float(sun_factor * sum / (double(w) * h));
    }
    return img;
}

Image one_lit_image(int w, int h, int x, int y) {
    Image img(w, h, 3);
    float* p = img.texel(x, y);
    p[0] = 1, p[1] = 2, p[2] = 3;
    return img;
}

// Random positives with NaN, negative, -Inf and +Inf pixels (one +Inf: it takes the mass).
Image bad_image(int w, int h, bool with_inf) {
    Image img = test::random_image(w, h, 3, 99);
    img.texel(1, 1)[0] = NAN;
    img.texel(5, 2)[1] = -3;
    img.texel(6, 2)[2] = -INFINITY;
    img.texel(9, 5)[0] = NAN, img.texel(9, 5)[1] = NAN;
    for (int x = 0; x < w; ++x) img.texel(x, h - 1)[0] = -1, img.texel(x, h - 1)[1] = -1;
    if (with_inf) img.texel(3, 4)[1] = INFINITY;
    return img;
}

EnvMap cube_map(int n, uint64_t seed) {
    std::array<Image, 6> faces;
    test::Rng rng(seed);
    for (int f = 0; f < 6; ++f) {
        faces[f] = Image(n, n, 3);
        for (float& v : faces[f].texels) v = float(0.5 + rng.uniform() * (f + 1));
    }
    return EnvMap::from_cube(faces);
}

// The luminance the distribution must use, computed here on its own (the documented policy).
double test_luminance(const float* p, int nc) {
    double c[3];
    for (int k = 0; k < 3; ++k) {
        const float v = p[nc >= 3 ? k : 0];
        if (std::isnan(v)) return 0;
        c[k] = v == INFINITY ? double(FLT_MAX) : v;
    }
    const double y = nc >= 3 ? 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2] : c[0];
    return y > 0 ? y : 0;
}

// Pixel probabilities of a lat-long map from first principles: Y x (dphi (cos t0 - cos t1));
// compensated: max(Y - mean, 0) with mean = integral / 4 pi.
std::vector<double> latlong_probabilities(const Image& img, bool compensated = false) {
    std::vector<double> p(size_t(img.width) * img.height), y(p.size()), band(img.height);
    double sum = 0;
    for (int r = 0; r < img.height; ++r) {
        band[r] = (2 * kPi / img.width) *
                  (std::cos(kPi * r / img.height) - std::cos(kPi * (r + 1) / img.height));
        for (int x = 0; x < img.width; ++x) {
            y[size_t(r) * img.width + x] = test_luminance(img.texel(x, r), img.nchannels);
            sum += y[size_t(r) * img.width + x] * band[r];
        }
    }
    const double mean = compensated ? sum / (4 * kPi) : 0;
    sum = 0;
    for (size_t k = 0; k < p.size(); ++k) {
        p[k] = std::max(y[k] - mean, 0.0) * band[k / img.width];
        sum += p[k];
    }
    for (double& v : p) v /= sum;
    return p;
}

// ---- uniforms ---------------------------------------------------------------------------

struct Words {
    std::vector<uint32_t> u[4];
    explicit Words(size_t n, uint64_t seed) {
        test::Rng rng(seed);
        for (auto& v : u) v.resize(n);
        for (size_t i = 0; i < n; ++i)
            for (auto& v : u) v[i] = uint32_t(rng.next() >> 32);
    }
    Words() = default;
    size_t size() const { return u[0].size(); }
    void push(uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
        u[0].push_back(a), u[1].push_back(b), u[2].push_back(c), u[3].push_back(d);
    }
    EnvSampleInput input() const {
        return {u[0].data(), u[1].data(), u[2].data(), u[3].data(), size()};
    }
};

struct Samples {
    std::vector<float> dx, dy, dz, pdf, r, g, b;
    std::vector<uint32_t> pixel;
    explicit Samples(size_t n) : dx(n), dy(n), dz(n), pdf(n), r(n), g(n), b(n), pixel(n) {}
    EnvSampleOutput output() {
        return {dx.data(), dy.data(), dz.data(), pdf.data(),
                r.data(),  g.data(),  b.data(),  pixel.data()};
    }
};

Samples draw(const EnvDistribution& dist, const Words& w, EnvSampleMethod m, Isa isa = Isa::Auto,
             int threads = 0) {
    Samples s(w.size());
    dist.sample(w.input(), s.output(), EnvSampleConfig{m, threads, isa});
    return s;
}

// ---- exact word counts ------------------------------------------------------------------

__extension__ typedef unsigned __int128 U128;

// The 64-bit word X = u0 * 2^32 + u1 of the alias method, and back.
U128 word_of(uint32_t u0, uint32_t u1) {
    return U128(u0) << 32 | u1;
}
void push_word(Words& w, U128 x, uint32_t u2, uint32_t u3) {
    w.push(uint32_t(x >> 32), uint32_t(x), u2, u3);
}

// Where a correct split enters index i with a coin of at least c (0 <= c < 2^32): the
// first X with X n >= i 2^64 + c 2^32, ceil((i 2^64 + c 2^32) / n) (2^64 for i = n).
U128 first_word(uint64_t i, uint64_t c, uint32_t n) {
    const U128 num = (U128(i) << 64) + (U128(c) << 32);
    return (num + n - 1) / n;
}

// ---- chi-square -------------------------------------------------------------------------

// Regularised upper incomplete gamma Q(a, x) (series below a + 1, continued fraction above).
double gamma_q(double a, double x) {
    if (x <= 0) return 1;
    const double lg = std::lgamma(a);
    if (x < a + 1) {
        double sum = 1 / a, term = sum;
        for (int n = 1; n < 100000; ++n) {
            term *= x / (a + n);
            sum += term;
            if (std::fabs(term) < std::fabs(sum) * 1e-15) break;
        }
        return 1 - sum * std::exp(-x + a * std::log(x) - lg);
    }
    double b = x + 1 - a, c = 1e300, d = 1 / b, h = d;
    for (int i = 1; i < 100000; ++i) {
        const double an = -i * (i - a);
        b += 2;
        d = an * d + b;
        if (std::fabs(d) < 1e-300) d = 1e-300;
        c = b + an / c;
        if (std::fabs(c) < 1e-300) c = 1e-300;
        d = 1 / d;
        const double del = d * c;
        h *= del;
        if (std::fabs(del - 1) < 1e-15) break;
    }
    return std::exp(-x + a * std::log(x) - lg) * h;
}

// Seeds per map and method: one in the default runs (each test's power is that of its
// sample count, not of repeats), three in the full-size run (BATCHTEX_TEST_FULL, ctest -L
// full), which repeats every fit with independent words.
const std::vector<uint64_t> kChi2Seeds =
    test::full_size() ? std::vector<uint64_t>{1, 2, 3} : std::vector<uint64_t>{1};
// Every chi-square test in this file (maps x seeds x methods), for the Sidak correction.
const int kChi2Tests = 9 * int(kChi2Seeds.size()) * 2;
const double kAlpha = 1 - std::pow(1 - 0.01, 1.0 / kChi2Tests);

// The grid: nphi x ncos cells equal in solid angle, phi offset so no pixel edge (and not
// the seam) falls on a grid line.
constexpr int kNPhi = 101, kNCos = 51;
constexpr double kPhi0 = 0.37;

int grid_cell(float x, float y, float z) {
    const double len = std::sqrt(double(x) * x + double(y) * y + double(z) * z);
    double phi = std::atan2(double(x), -double(z)) - kPhi0;
    phi -= 2 * kPi * std::floor(phi / (2 * kPi));
    const int a = std::min(kNPhi - 1, int(phi / (2 * kPi) * kNPhi));
    const int b = std::clamp(int((y / len + 1) / 2 * kNCos), 0, kNCos - 1);
    return b * kNPhi + a;
}

// Length of [a0, a1] inside [b0, b1].
double overlap(double a0, double a1, double b0, double b1) {
    return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
}

// Expected cell probabilities of a lat-long map, exactly: each pixel is a rectangle in
// (phi, cos theta) with a uniform density over it.
std::vector<double> latlong_expected(const Image& img, bool compensated = false) {
    const std::vector<double> p = latlong_probabilities(img, compensated);
    const int w = img.width, h = img.height;
    const double dphi = 2 * kPi / w, cell_phi = 2 * kPi / kNPhi;
    // fphi[a][col]: the fraction of column col inside grid column a (phi shifted by kPhi0).
    std::vector<double> fphi(size_t(kNPhi) * w, 0), fcos(size_t(kNCos) * h, 0);
    for (int a = 0; a < kNPhi; ++a)
        for (int col = 0; col < w; ++col) {
            const double c0 = kPhi0 + a * cell_phi, c1 = c0 + cell_phi;
            double o = 0;
            for (int wrap = -1; wrap <= 1; ++wrap)
                o +=
                    overlap(col * dphi + wrap * 2 * kPi, (col + 1) * dphi + wrap * 2 * kPi, c0, c1);
            fphi[size_t(a) * w + col] = o / dphi;
        }
    for (int b = 0; b < kNCos; ++b)
        for (int row = 0; row < h; ++row) {
            const double lo = std::cos(kPi * (row + 1) / h), hi = std::cos(kPi * row / h);
            fcos[size_t(b) * h + row] =
                overlap(lo, hi, -1 + 2.0 * b / kNCos, -1 + 2.0 * (b + 1) / kNCos) / (hi - lo);
        }
    std::vector<double> rowsum(size_t(h) * kNPhi, 0), e(size_t(kNPhi) * kNCos, 0);
    for (int row = 0; row < h; ++row)
        for (int a = 0; a < kNPhi; ++a)
            for (int col = 0; col < w; ++col)
                rowsum[size_t(row) * kNPhi + a] +=
                    p[size_t(row) * w + col] * fphi[size_t(a) * w + col];
    for (int b = 0; b < kNCos; ++b)
        for (int row = 0; row < h; ++row)
            if (fcos[size_t(b) * h + row] > 0)
                for (int a = 0; a < kNPhi; ++a)
                    e[size_t(b) * kNPhi + a] +=
                        fcos[size_t(b) * h + row] * rowsum[size_t(row) * kNPhi + a];
    return e;
}

// Expected cell probabilities of a cube map by quadrature (ires^2 midpoints per cell) of the
// pdf computed here: Y / sum(Y solid angle), texel by direction.h's face table.
std::vector<double> cube_expected(const EnvMap& map, int ires) {
    const int n = map.width();
    std::vector<double> y(size_t(6) * n * n);
    double sum = 0;
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const double l = test_luminance(map.face(f).level(0).texel(i, j), map.nchannels());
                y[(size_t(f) * n + j) * n + i] = l;
                sum += l * cube_texel_solid_angle(i, j, n);
            }
    std::vector<double> e(size_t(kNPhi) * kNCos, 0);
    const double cell_phi = 2 * kPi / kNPhi, cell_cos = 2.0 / kNCos;
    const double da = cell_phi * cell_cos / (ires * ires);
    for (int b = 0; b < kNCos; ++b)
        for (int a = 0; a < kNPhi; ++a) {
            double acc = 0;
            for (int qb = 0; qb < ires; ++qb)
                for (int qa = 0; qa < ires; ++qa) {
                    const double phi = kPhi0 + (a + (qa + 0.5) / ires) * cell_phi;
                    const double c = -1 + (b + (qb + 0.5) / ires) * cell_cos,
                                 s = std::sqrt(1 - c * c);
                    double fs, ft;
                    const int f =
                        direction_to_cube(s * std::sin(phi), c, -s * std::cos(phi), fs, ft);
                    const int i = std::clamp(int(fs * n), 0, n - 1),
                              j = std::clamp(int(ft * n), 0, n - 1);
                    acc += y[(size_t(f) * n + j) * n + i];
                }
            e[size_t(b) * kNPhi + a] = acc * da / sum;
        }
    return e;
}

// Pearson chi-square of the samples against expected cell probabilities; cells expected
// below 5 pooled; any sample in a cell of expectation exactly 0 fails. Returns the p-value
// (0 on a zero-cell hit).
double chi2_pvalue(const Samples& s, const std::vector<double>& prob, const char* what) {
    const size_t n = s.dx.size();
    std::vector<double> obs(prob.size(), 0);
    size_t zero_hits = 0;
    for (size_t i = 0; i < n; ++i) obs[size_t(grid_cell(s.dx[i], s.dy[i], s.dz[i]))] += 1;
    double chi2 = 0, pooled_obs = 0, pooled_exp = 0;
    int cells = 0;
    for (size_t c = 0; c < prob.size(); ++c) {
        const double e = prob[c] * double(n);
        if (prob[c] == 0) {
            zero_hits += size_t(obs[c]);
            continue;
        }
        if (e < 5) {
            pooled_obs += obs[c], pooled_exp += e;
            continue;
        }
        chi2 += (obs[c] - e) * (obs[c] - e) / e;
        ++cells;
    }
    if (pooled_exp > 0) {
        chi2 += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
        ++cells;
    }
    const double p = cells > 1 ? gamma_q(0.5 * (cells - 1), 0.5 * chi2) : 1.0;
    if (std::getenv("BATCHTEX_TEST_VERBOSE"))
        std::printf("chi2 %-34s cells %5d  chi2 %10.2f  p %.4f  zero-cell hits %zu\n", what, cells,
                    chi2, p, zero_hits);
    INFO(std::string(what) << ": chi2 " << chi2 << " over " << cells << " cells, zero-cell hits "
                           << zero_hits);
    CHECK(zero_hits == 0);
    return zero_hits ? 0.0 : p;
}

void chi2_all(const EnvMap& map, const std::vector<double>& prob, const char* name, size_t n,
              bool compensated = false) {
    const EnvDistribution dist(map, EnvDistributionOptions{compensated});
    CHECK(dist.stats().compensated == compensated);
    for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf})
        for (uint64_t seed : kChi2Seeds) {
            const Samples s = draw(dist, Words(n, seed * 7919 + uint64_t(m)), m);
            const std::string what =
                std::string(name) + " " + env_method_name(m) + " seed " + std::to_string(seed);
            const double p = chi2_pvalue(s, prob, what.c_str());
            INFO(what << ": p " << p << ", Sidak alpha " << kAlpha);
            CHECK(p > kAlpha);
        }
}

constexpr size_t kChi2N = 300000;

}  // namespace

// ---- goodness of fit --------------------------------------------------------------------

TEST_CASE("envsample: chi-square constant map" * doctest::test_suite("isa")) {
    const float one[3] = {1, 1, 1};
    const Image img = test::constant_image(32, 16, 3, one);
    chi2_all(EnvMap::from_latlong(img), latlong_expected(img), "constant 32x16", kChi2N);
}

TEST_CASE("envsample: chi-square one lit pixel" * doctest::test_suite("isa")) {
    const Image img = one_lit_image(16, 8, 5, 2);
    chi2_all(EnvMap::from_latlong(img), latlong_expected(img), "one lit pixel 16x8", kChi2N);
}

TEST_CASE("envsample: chi-square sky with a sun 1e5 x the mean" * doctest::test_suite("isa")) {
    const Image img = sky_image(64, 32, 1e5);
    chi2_all(EnvMap::from_latlong(img), latlong_expected(img), "sky+sun 64x32", kChi2N);
}

TEST_CASE("envsample: chi-square MIS-compensated sky" * doctest::test_suite("isa")) {
    const Image img = sky_image(64, 32, 30);
    chi2_all(EnvMap::from_latlong(img), latlong_expected(img, true), "compensated sky 64x32",
             kChi2N, true);
}

TEST_CASE("envsample: MIS compensation zeroes the pdf below the mean") {
    const Image img = sky_image(64, 32, 30);
    const EnvMap map = EnvMap::from_latlong(img);
    const EnvDistribution plain(map), comp(map, EnvDistributionOptions{true});
    REQUIRE(comp.stats().compensated);
    CHECK(comp.stats().integral == plain.stats().integral);
    const std::vector<double> p = latlong_probabilities(img, true);
    size_t zeros = 0;
    for (uint32_t k = 0; k < comp.size(); ++k) {
        CHECK(comp.pixel_probability(k) == doctest::Approx(p[k]).epsilon(1e-12));
        if (p[k] == 0) {
            ++zeros;
            CHECK(comp.pixel_pdf(k) == 0.0f);
            CHECK(comp.alias_threshold(k) == 0);
        }
    }
    CHECK(zeros > 0);
    // A constant map has nothing above its mean: the plain distribution stays.
    const float one[3] = {2, 2, 2};
    const EnvDistribution flat(EnvMap::from_latlong(test::constant_image(8, 4, 3, one)),
                               EnvDistributionOptions{true});
    CHECK_FALSE(flat.stats().compensated);
    CHECK(flat.pixel_pdf(5) == doctest::Approx(1 / (4 * kPi)).epsilon(1e-6));
}

TEST_CASE("envsample: chi-square NaN and negative pixels" * doctest::test_suite("isa")) {
    const Image no_inf = bad_image(16, 8, false);
    chi2_all(EnvMap::from_latlong(no_inf), latlong_expected(no_inf), "NaN+negative 16x8", kChi2N);
}

TEST_CASE("envsample: chi-square NaN, negative and Inf pixels" * doctest::test_suite("isa")) {
    const Image inf = bad_image(16, 8, true);
    chi2_all(EnvMap::from_latlong(inf), latlong_expected(inf), "NaN+negative+Inf 16x8", kChi2N);
}

TEST_CASE("envsample: chi-square 1xN map" * doctest::test_suite("isa")) {
    const Image tall = test::random_image(1, 12, 3, 5);
    chi2_all(EnvMap::from_latlong(tall), latlong_expected(tall), "1x12", kChi2N);
}

TEST_CASE("envsample: chi-square Nx1 map" * doctest::test_suite("isa")) {
    const Image wide = test::random_image(12, 1, 3, 6);
    chi2_all(EnvMap::from_latlong(wide), latlong_expected(wide), "12x1", kChi2N);
}

TEST_CASE("envsample: chi-square cube map" * doctest::test_suite("isa")) {
    const EnvMap map = cube_map(6, 17);
    chi2_all(map, cube_expected(map, 24), "cube 6x6x6", kChi2N / 4);
}

// ---- deterministic checks ---------------------------------------------------------------

TEST_CASE("envsample: alias table reproduces every pixel probability") {
    for (const Image& img : {sky_image(64, 32, 1e5), bad_image(16, 8, false),
                             test::random_image(37, 19, 3, 4), one_lit_image(9, 7, 0, 6)}) {
        const EnvDistribution dist(EnvMap::from_latlong(img));
        const std::vector<double> p = latlong_probabilities(img);
        const uint32_t n = dist.size();
        REQUIRE(n == p.size());
        std::vector<double> rec(n, 0);
        std::vector<int> terms(n, 1);
        double solid = 0;
        for (uint32_t i = 0; i < n; ++i) {
            const uint32_t a = dist.alias_of(i);
            REQUIRE(a < n);
            const double keep = a == i ? 1.0 : dist.alias_threshold(i) * 0x1.0p-32;
            rec[i] += keep;
            rec[a] += 1 - keep;
            ++terms[a];
            solid += dist.pixel_solid_angle(i);
            if (p[i] == 0) {
                CHECK(dist.alias_threshold(i) == 0);  // never kept
                CHECK(dist.pixel_pdf(i) == 0.0f);
            }
        }
        CHECK(std::fabs(solid - 4 * kPi) < 1e-12);
        for (uint32_t i = 0; i < n; ++i) {
            INFO("pixel " << i << " p " << p[i] << " reconstructed " << rec[i] / n);
            // Each threshold is rounded to 2^-32; the double build adds ~1e-15 relative.
            CHECK(std::fabs(rec[i] / n - p[i]) <= terms[i] * 0x1.0p-32 / n + 1e-12 * p[i]);
            CHECK(dist.pixel_probability(i) == doctest::Approx(p[i]).epsilon(1e-12));
            CHECK(double(dist.pixel_pdf(i)) ==
                  doctest::Approx(p[i] / dist.pixel_solid_angle(i)).epsilon(1e-6));
        }
    }
}

TEST_CASE("envsample: build diagnostics and the black map" * doctest::test_suite("isa")) {
    const EnvDistribution bad(EnvMap::from_latlong(bad_image(16, 8, true)));
    CHECK(bad.stats().pixels == 128);
    CHECK(bad.stats().nan == 2);
    CHECK(bad.stats().inf == 1);
    CHECK(bad.stats().negative == 2 + 16);
    CHECK(bad.stats().zero == 2 + 2 + 16);
    CHECK_FALSE(bad.stats().black);

    const Image black(8, 4, 3);
    const EnvDistribution dist(EnvMap::from_latlong(black));
    CHECK(dist.stats().black);
    CHECK(dist.stats().integral == 0);
    const Words w(4096, 3);
    const Samples s = draw(dist, w, EnvSampleMethod::Alias);
    for (size_t i = 0; i < w.size(); ++i) {
        CHECK(s.pdf[i] == doctest::Approx(1 / (4 * kPi)).epsilon(1e-6));
        CHECK(s.r[i] == 0.0f);
    }
    std::vector<float> pdf(w.size());
    dist.pdf(s.dx.data(), s.dy.data(), s.dz.data(), w.size(), pdf.data());
    for (size_t i = 0; i < w.size(); ++i) CHECK(pdf[i] == s.pdf[i]);
    const EnvMap empty;
    CHECK_THROWS_AS(EnvDistribution{empty}, Error);
}

TEST_CASE("envsample: the pdf integrates to 1 over the sphere" * doctest::test_suite("isa")) {
    const EnvMap maps[] = {EnvMap::from_latlong(sky_image(64, 32, 100)),
                           EnvMap::from_latlong(bad_image(16, 8, false)),
                           EnvMap::from_latlong(test::random_image(1, 7, 3, 2)), cube_map(8, 3)};
    for (const EnvMap& map : maps) {
        const EnvDistribution dist(map);
        // Midpoints of an equal-solid-angle (phi, cos theta) grid.
        const int nphi = 1536, ncos = 768;
        std::vector<float> x, y, z;
        for (int b = 0; b < ncos; ++b)
            for (int a = 0; a < nphi; ++a) {
                const double c = -1 + 2 * (b + 0.5) / ncos, s = std::sqrt(1 - c * c),
                             phi = 2 * kPi * (a + 0.5) / nphi;
                x.push_back(float(s * std::sin(phi))), y.push_back(float(c)),
                    z.push_back(float(-s * std::cos(phi)));
            }
        std::vector<float> pdf(x.size());
        dist.pdf(x.data(), y.data(), z.data(), x.size(), pdf.data());
        double integral = 0;
        for (float p : pdf) integral += p;
        integral *= 4 * kPi / double(x.size());
        INFO(nm(map.layout()) << " " << map.width() << "x" << map.height());
        CHECK(integral == doctest::Approx(1).epsilon(2e-3));
    }
}

namespace {
void check_sample_pdf(const EnvMap& map) {
    {
        const EnvDistribution dist(map);
        for (Isa isa : supported_isas())
            for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
                // The big map on the kernels only (the scalar path checks every point).
                const bool big = map.width() == 2048;
                if (big && (isa == Isa::Scalar || m == EnvSampleMethod::Cdf)) continue;
                const Words w(big ? 100000 : 50000, 11);
                const Samples s = draw(dist, w, m, isa);
                std::vector<float> pdf(w.size());
                dist.pdf(s.dx.data(), s.dy.data(), s.dz.data(), w.size(), pdf.data(),
                         EnvSampleConfig{m, 0, isa});
                size_t scalar_moved = 0, unequal = 0, zero = 0, not_pixel = 0, not_unit = 0;
                for (size_t i = 0; i < w.size(); ++i) {
                    unequal += pdf[i] != s.pdf[i];
                    zero += !(s.pdf[i] > 0.0f);
                    not_pixel += dist.pixel_pdf(s.pixel[i]) != s.pdf[i];
                    const double len =
                        std::sqrt(double(s.dx[i]) * s.dx[i] + double(s.dy[i]) * s.dy[i] +
                                  double(s.dz[i]) * s.dz[i]);
                    not_unit += !(std::fabs(len - 1) < 1e-6);
                    if (dist.pixel_of(s.dx[i], s.dy[i], s.dz[i]) != s.pixel[i]) ++scalar_moved;
                }
                INFO(nm(isa) << " " << nm(m) << " on " << nm(map.layout()) << " " << map.width());
                CHECK(unequal == 0);
                CHECK(zero == 0);
                CHECK(not_pixel == 0);
                CHECK(not_unit == 0);
                // The guard band keeps every point (SIMD ones too) farther from its pixel's
                // edges than rounding: the scalar lookup finds the pixel.
                INFO(nm(isa) << " " << nm(m) << ": " << scalar_moved << " differ");
                CHECK(scalar_moved == 0);
            }
    }
}

}  // namespace

TEST_CASE("envsample: sample pdf equals pdf(direction) and the pixel") {
    for (const EnvMap& map : {EnvMap::from_latlong(sky_image(256, 128, 1e5)),
                              EnvMap::from_latlong(bad_image(16, 8, false)),
                              EnvMap::from_latlong(one_lit_image(16, 8, 0, 0)), cube_map(8, 5)})
        check_sample_pdf(map);
}

TEST_CASE("envsample: sample pdf equals pdf(direction) on a 2048x1024 map") {
    // The kernels skip the lookup check away from pixel edges: prove it on a large map.
    check_sample_pdf(EnvMap::from_latlong(test::random_image(2048, 1024, 1, 3)));
}

TEST_CASE("envsample: pixel to direction to pixel round trip") {
    const EnvMap maps[] = {EnvMap::from_latlong(test::random_image(64, 32, 3, 1)),
                           EnvMap::from_latlong(test::random_image(1, 9, 3, 1)),
                           EnvMap::from_latlong(test::random_image(9, 1, 3, 1)),
                           EnvMap::from_latlong(test::random_image(3, 2, 3, 1)), cube_map(16, 2)};
    test::Rng rng(3);
    for (const EnvMap& map : maps) {
        const EnvDistribution dist(map);
        for (uint32_t k = 0; k < dist.size(); ++k)
            for (int rep = 0; rep < 4; ++rep) {
                const double su = rep == 0 ? 0.5 : rng.uniform(0.01, 0.99);
                const double sv = rep == 0 ? 0.5 : rng.uniform(0.01, 0.99);
                double d[3];
                dist.pixel_direction(k, su, sv, d);
                INFO(nm(map.layout()) << " pixel " << k << " at " << su << ", " << sv);
                REQUIRE(dist.pixel_of(float(d[0]), float(d[1]), float(d[2])) == k);
            }
    }
}

TEST_CASE("envsample: adversarial uniforms never pick a zero-weight pixel") {
    // Mostly zero: a lit checkerboard of columns, one lit pixel, and NaN/negative pixels.
    Image checker(24, 12, 3);
    for (int y = 0; y < 12; ++y)
        for (int x = 0; x < 24; x += 3) checker.texel(x, y)[1] = float(1 + y);
    const Image maps[] = {checker, one_lit_image(16, 8, 7, 3), one_lit_image(16, 8, 0, 0),
                          one_lit_image(16, 8, 15, 7), bad_image(16, 8, false)};
    for (const Image& img : maps) {
        const EnvDistribution dist(EnvMap::from_latlong(img));
        const uint32_t n = dist.size();
        std::vector<uint32_t> edges = {0,           1,          2, UINT32_MAX, UINT32_MAX - 1,
                                       0x80000000u, 0x7FFFFFFFu};
        // Alias index edges: the first 64-bit word of each index and where its coin crosses
        // the threshold, and their neighbours (u0:u1 together).
        std::vector<U128> alias_words;
        for (uint32_t i = 0; i < n; ++i)
            for (U128 x : {first_word(i, 0, n), first_word(i, dist.alias_threshold(i), n)})
                for (int d = -2; d <= 1; ++d) alias_words.push_back(x + U128(int64_t(d)));
        // CDF bin edges: cumulative probabilities of rows and of pixels in row order.
        double cum = 0;
        for (uint32_t i = 0; i < n; ++i) {
            cum += dist.pixel_probability(i);
            const uint32_t e = uint32_t(std::min(4294967295.0, std::ldexp(cum, 32)));
            for (int d = -2; d <= 2; ++d) edges.push_back(e + uint32_t(d));
        }
        std::vector<uint32_t> coins = {0, 1, UINT32_MAX, UINT32_MAX - 1};
        for (uint32_t i = 0; i < n; ++i) {
            const uint32_t t = dist.alias_threshold(i);
            for (int d = -1; d <= 1; ++d) coins.push_back(t + uint32_t(d));
        }
        Words w;
        for (size_t e = 0; e < edges.size(); ++e)
            for (size_t c = 0; c < 8; ++c) {
                const size_t ci = (e * 8 + c) % coins.size();
                w.push(edges[e], coins[ci], edges[(e + c) % edges.size()],
                       coins[(ci * 7) % coins.size()]);
            }
        for (uint32_t c : coins) w.push(0, c, 0, UINT32_MAX), w.push(UINT32_MAX, c, UINT32_MAX, 0);
        for (size_t e = 0; e < alias_words.size(); ++e)  // (2^64 and -1 wrap to the far end)
            push_word(w, alias_words[e], edges[e % edges.size()], coins[e % coins.size()]);
        // A 2^16 sweep of u0 with a few coins.
        for (uint32_t a = 0; a < 65536; ++a)
            w.push(a << 16 | a, coins[a % coins.size()], a * 2654435761u, ~a);
        for (Isa isa : supported_isas())
            for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
                const Samples s = draw(dist, w, m, isa);
                size_t bad = 0;
                for (size_t i = 0; i < w.size(); ++i)
                    if (!(dist.pixel_probability(s.pixel[i]) > 0) || !(s.pdf[i] > 0)) ++bad;
                INFO(nm(isa) << " " << nm(m) << " on " << img.width << "x" << img.height);
                CHECK(bad == 0);
            }
    }
}

TEST_CASE("envsample: zero variance on a grey map") {
    // Radiance is the pixel's texel and pdf is proportional to its luminance: L / pdf is the
    // integral for every sample (r = g = b so Y = r).
    Image img = test::random_image(48, 24, 1, 8);
    for (size_t i = 0; i < img.texels.size(); i += 5) img.texels[i] *= 100;  // high dynamic range
    const EnvDistribution dist(EnvMap::from_latlong(img));
    const double integral = dist.stats().integral;
    for (Isa isa : supported_isas())
        for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
            const Samples s = draw(dist, Words(20000, 4), m, isa);
            double worst = 0;
            for (size_t i = 0; i < s.pdf.size(); ++i) {
                CHECK(s.r[i] == s.g[i]);
                worst = std::max(worst, std::fabs(double(s.r[i]) / s.pdf[i] / integral - 1));
            }
            INFO(nm(isa) << " " << nm(m));
            CHECK(worst < 1e-6);  // float pdf rounding only
        }
}

TEST_CASE("envsample: the alias split gives every index the same share of the 64-bit words") {
    // Index i owns the words [ceil(i 2^64 / n), ceil((i + 1) 2^64 / n)): floor or ceil of
    // 2^64 / n of them, so no index is off by more than n / 2^64 relative, on tables of up
    // to 2^31 - 1 entries (a 32-bit index was off by up to n / 2^32: 1.5% at 16000x8000).
    // Within an index the coin rises from 0 to 2^32 - 1, crossing each c at
    // ceil((i 2^64 + c 2^32) / n): a threshold keeps its share to 2^-64, whatever n.
    for (uint32_t n : {3u, 1000003u, (1u << 24) + 1, (1u << 25) - 1, 2412u * 1206u, 8000u * 4000u,
                       16000u * 8000u, 0x7FFFFFFFu}) {
        INFO("n " << n);
        const U128 full = U128(1) << 64;
        const uint64_t fl = uint64_t(full / n);
        test::Rng rng(n);
        for (int rep = 0; rep < 2000; ++rep) {
            const uint32_t i = 1 + uint32_t(rng.next() % (n - 2));
            const U128 lo = first_word(i, 0, n), hi = first_word(uint64_t(i) + 1, 0, n);
            const AliasSplit at_lo = alias_split(uint32_t(lo >> 32), uint32_t(lo), n);
            const AliasSplit before = alias_split(uint32_t((lo - 1) >> 32), uint32_t(lo - 1), n);
            const AliasSplit at_hi = alias_split(uint32_t((hi - 1) >> 32), uint32_t(hi - 1), n);
            REQUIRE(at_lo.index == i);
            REQUIRE(at_lo.coin == 0);  // the first word's fraction is below n < 2^32
            REQUIRE(before.index == i - 1);
            REQUIRE(before.coin == UINT32_MAX);
            REQUIRE(at_hi.index == i);
            REQUIRE((hi - lo == fl || hi - lo == fl + 1));
            // A coin c: the words below its crossing have coin < c, the rest >= c.
            const uint32_t c = uint32_t(rng.next() >> 32);
            const U128 x = first_word(i, c, n);
            REQUIRE(x >= lo);
            REQUIRE(x <= hi);
            if (x > lo) REQUIRE(alias_split(uint32_t((x - 1) >> 32), uint32_t(x - 1), n).coin < c);
            if (x < hi) {
                const AliasSplit a = alias_split(uint32_t(x >> 32), uint32_t(x), n);
                REQUIRE(a.index == i);
                REQUIRE(a.coin >= c);
            }
        }
        CHECK(alias_split(0, 0, n).index == 0);
        CHECK(alias_split(UINT32_MAX, UINT32_MAX, n).index == n - 1);
        CHECK(alias_split(UINT32_MAX, UINT32_MAX, n).coin == UINT32_MAX);
    }
    // The kernels' split of the same words (their 32 x 32 -> 64 products and the carry of
    // u0 n + (u1 n >> 32)) on a non-power-of-two table, against the reference: the words
    // at both ends of every index and of its kept part.
    Image img(4097, 3, 1);
    for (size_t i = 0; i < img.texels.size(); ++i) img.texels[i] = float(1 + i % 3);
    const EnvDistribution dist(EnvMap::from_latlong(img));
    const uint32_t n = dist.size();
    Words w;
    for (uint32_t k = 0; k < n; ++k) {
        const U128 lo = first_word(k, 0, n), hi = first_word(uint64_t(k) + 1, 0, n);
        const U128 b = first_word(k, dist.alias_threshold(k), n);
        for (U128 x : {lo, hi - 1, b - (b > lo), b - (b == hi)}) push_word(w, x, 1, 2);
    }
    const Samples ref = draw(dist, w, EnvSampleMethod::Alias, Isa::Scalar);
    for (Isa isa : supported_isas()) {
        const Samples s = draw(dist, w, EnvSampleMethod::Alias, isa);
        INFO(nm(isa));
        for (size_t i = 0; i < w.size(); ++i) REQUIRE(s.pixel[i] == ref.pixel[i]);
    }
}

TEST_CASE("envsample: the alias index over all 2^64 words of a 2412x1206 table, counted exactly") {
    // 2^32 mod n is n / 2 here (n = 2908872): a 32-bit index gave half the entries 1476
    // words of 2^32 and half 1477, 6.8e-4 apart, which 10^8 samples see (a chi-square over
    // two cells, the entries sampled too often and the others: 3.4 sigma, p 7e-4; on a map
    // of equal weights, but every 97th pixel random and every 9973rd 300 x the rest, the
    // pixels' pmf was off by up to 3.4e-4 relative, 3.3 sigma). Counted exactly instead,
    // with no sampling noise, on the reference's pick over a table of n entries that all
    // keep themselves (so the pick is the index): index i must own exactly the words
    // [ceil(i 2^64 / n), ceil((i + 1) 2^64 / n)), floor or ceil of 2^64 / n of them.
    const uint32_t n = 2412u * 1206u;
    std::vector<uint32_t> identity(size_t(n) * detail::EnvTables::kAliasStride, 0);
    for (uint32_t i = 0; i < n; ++i)
        identity[size_t(i) * detail::EnvTables::kAliasStride] = UINT32_MAX,
                             identity[size_t(i) * detail::EnvTables::kAliasStride + 1] = i;
    detail::EnvTables t;
    t.n = n;
    t.alias = identity.data();
    auto pick = [&](U128 x) {
        return reference::env_pick_alias(t, uint32_t(x >> 32), uint32_t(x));
    };
    size_t wrong = 0;
    U128 a = 0;
    for (uint32_t i = 0; i < n; ++i) {
        const U128 next = first_word(uint64_t(i) + 1, 0, n);
        wrong += pick(a) != i;
        wrong += pick(next - 1) != i;
        a = next;
    }
    INFO(wrong << " of " << 2 * size_t(n)
               << " first and last words of an index picked another one");
    CHECK(wrong == 0);
}

TEST_CASE("envsample: the alias method's exact pmf over all 2^64 words is the pdf (1001x500)") {
    // The whole pick on a real table, counted exactly: entry i owns the words [A_i, A_i+1),
    // A_i = ceil(i 2^64 / n), keeps i below B_i (the first word whose coin reaches its
    // threshold) and takes its alias from B_i on. The pick is checked at both ends of both
    // parts of every entry (the reference; every ISA on every 13th entry), and the pmf
    // these counts give must be pdf x solid angle to float rounding (2^-24), plus the
    // thresholds' rounding to 2^-32 of an entry (a 32-bit index was off by up to
    // n / 2^32 = 1.2e-4, relative). Equal weights, but every 97th pixel random and
    // every 9973rd 300 x the rest, so that there are aliases of every kind.
    constexpr int kW = 1001, kH = 500;
    Image img(kW, kH, 1);
    test::Rng rng(77);
    for (int y = 0; y < kH; ++y) {
        const double omega = latlong_pixel_solid_angle(y, kW, kH);
        for (int x = 0; x < kW; ++x) {
            const size_t k = size_t(y) * kW + x;
            const double w = k % 9973 == 0 ? 300.0 : k % 97 == 0 ? 2 * rng.uniform() : 1.0;
            img.texel(x, y)[0] = float(w / omega);
        }
    }
    const EnvDistribution dist(EnvMap::from_latlong(img));
    const detail::EnvTables& t = dist.impl().t;
    const uint32_t n = dist.size();
    REQUIRE(n == uint32_t(kW) * kH);
    std::vector<double> count(n, 0.0);
    std::vector<uint32_t> terms(n, 1);
    Words w;
    std::vector<uint32_t> want;
    size_t wrong = 0;
    // A_i = Q_i + (R_i > 0) with i 2^64 = Q_i n + R_i, stepped by 2^64 = q n + r.
    const U128 full = U128(1) << 64;
    const U128 q = full / n;
    const uint64_t r = uint64_t(full % n);
    U128 qi = 0;
    uint64_t ri = 0;
    for (uint32_t i = 0; i < n; ++i) {
        const U128 a = qi + (ri > 0);
        const U128 qn = qi + q + (ri + r >= n);
        const uint64_t rn = (ri + r) % n;
        const U128 a_next = qn + (rn > 0);
        const uint32_t thr = dist.alias_threshold(i), ali = dist.alias_of(i);
        const uint64_t num = ri + (uint64_t(thr) << 32);  // < 2^64
        const U128 b = qi + (num + n - 1) / n;
        count[i] += double(b - a);
        count[ali] += double(a_next - b);
        terms[ali] += ali != i;
        auto check = [&](U128 x, uint32_t k) {
            wrong += reference::env_pick_alias(t, uint32_t(x >> 32), uint32_t(x)) != k;
            if (i % 13 == 0)
                push_word(w, x, uint32_t(x) * 2654435761u, uint32_t(x >> 32)), want.push_back(k);
        };
        if (b > a) check(a, i), check(b - 1, i);
        if (a_next > b) check(b, ali), check(a_next - 1, ali);
        qi = qn, ri = rn;
    }
    REQUIRE(qi + (ri > 0) == full);
    CHECK(wrong == 0);
    for (Isa isa : supported_isas()) {
        const Samples s = draw(dist, w, EnvSampleMethod::Alias, isa);
        size_t differ = 0;
        for (size_t i = 0; i < w.size(); ++i) differ += s.pixel[i] != want[i];
        INFO(nm(isa) << ": " << differ << " of " << w.size()
                     << " boundary words picked another pixel");
        CHECK(differ == 0);
    }
    size_t bad = 0;
    double worst = 0;
    for (uint32_t k = 0; k < n; ++k) {
        const double p = count[k] * 0x1.0p-64,
                     want_p = double(dist.pixel_pdf(k)) * dist.pixel_solid_angle(k);
        const double tol = 0x1.0p-23 * want_p + terms[k] * 0x1.0p-32 / n;
        bad += !(std::fabs(p - want_p) <= tol);
        if (want_p > 0) worst = std::max(worst, std::fabs(p / want_p - 1));
    }
    INFO("worst relative error of the sampled pmf " << worst << ", " << bad << " of " << n
                                                    << " pixels off");
    CHECK(bad == 0);
}

TEST_CASE("envsample: SIMD kernels match the scalar reference on every ISA") {
    const EnvMap maps[] = {EnvMap::from_latlong(sky_image(1024, 512, 1e5)),
                           EnvMap::from_latlong(bad_image(16, 8, true)),
                           EnvMap::from_latlong(test::random_image(1, 12, 1, 3)),
                           EnvMap::from_latlong(test::random_image(12, 1, 2, 3)),
                           EnvMap::from_latlong(test::random_image(3, 2, 4, 3))};
    for (const EnvMap& map : maps) {
        const EnvDistribution dist(map);
        Words w(50001, 21);  // odd: a tail
        for (uint32_t a : {0u, 1u, UINT32_MAX}) w.push(a, a, a, a);
        const Samples ref = draw(dist, w, EnvSampleMethod::Alias, Isa::Scalar, 1);
        // Random directions (and invalid ones) for pdf().
        test::Rng rng(5);
        std::vector<float> x, y, z;
        for (int i = 0; i < 20000; ++i)
            x.push_back(float(rng.uniform(-2, 2))), y.push_back(float(rng.uniform(-2, 2))),
                z.push_back(float(rng.uniform(-2, 2)));
        for (float v : {0.0f, NAN, INFINITY, 1e30f, -1e-30f})
            x.push_back(v), y.push_back(v == 1e30f ? 1e30f : 0.0f),
                z.push_back(v == -1e-30f ? 1e-30f : 0.0f);
        x.insert(x.end(), ref.dx.begin(), ref.dx.end());
        y.insert(y.end(), ref.dy.begin(), ref.dy.end());
        z.insert(z.end(), ref.dz.begin(), ref.dz.end());
        std::vector<float> pref(x.size());
        dist.pdf(x.data(), y.data(), z.data(), x.size(), pref.data(),
                 EnvSampleConfig{EnvSampleMethod::Alias, 1, Isa::Scalar});
        for (Isa isa : supported_isas()) {
            const Samples s = draw(dist, w, EnvSampleMethod::Alias, isa, 2);
            size_t far = 0;
            double worst = 0;
            for (size_t i = 0; i < w.size(); ++i) {
                INFO(nm(isa) << " sample " << i);
                REQUIRE(s.pixel[i] == ref.pixel[i]);
                REQUIRE(s.pdf[i] == ref.pdf[i]);
                REQUIRE((s.r[i] == ref.r[i] || (std::isnan(s.r[i]) && std::isnan(ref.r[i]))));
                REQUIRE((s.b[i] == ref.b[i] || (std::isnan(s.b[i]) && std::isnan(ref.b[i]))));
                const double e =
                    std::max({std::fabs(s.dx[i] - ref.dx[i]), std::fabs(s.dy[i] - ref.dy[i]),
                              std::fabs(s.dz[i] - ref.dz[i])});
                if (e > 2e-6) ++far;  // the stated bound (one path moved the point)
                worst = std::max(worst, e);
            }
            INFO(nm(isa) << ": worst direction error " << worst << ", " << far << " beyond 2e-6");
            CHECK(far == 0);
            std::vector<float> p(x.size());
            dist.pdf(x.data(), y.data(), z.data(), x.size(), p.data(),
                     EnvSampleConfig{EnvSampleMethod::Alias, 2, isa});
            size_t differ = 0;
            for (size_t i = 0; i < x.size(); ++i) {
                if (p[i] != pref[i]) ++differ;
                if (!valid_direction(x[i], y[i], z[i])) REQUIRE(p[i] == 0.0f);
            }
            CHECK(differ <= x.size() / 10000);  // directions within rounding of a pixel edge
        }
    }
}

TEST_CASE("envsample: the cube warp's series against the exact inversion, in double") {
    // base/cube_series.h in double, free of the kernels' float rounding: the marginal
    // against the reference's Newton (cube_marginal_inverse), the conditional against its
    // closed form (cube_conditional_inverse), within about 1.5x the
    // series' truncation error (tools/cube_warp_series.py), on texels at the face's centre,
    // edges and corners and on the centre line of an odd face, in face-plane units.
    struct Case {
        uint32_t n;
        double tol;
    };
    for (const Case c :
         {Case{16, 4e-7}, Case{32, 1.2e-8}, Case{33, 1.2e-8}, Case{64, 4e-10}, Case{300, 1e-12}}) {
        const int n = int(c.n);
        const double d = 2.0 / n;
        double worst_a = 0, worst_b = 0;
        for (int i : {0, 1, n / 3, n / 2 - 1, n / 2, n - 1})
            for (int j : {0, n / 5, n / 2, n - 1}) {
                const double a0 = i * d - 1, b0 = j * d - 1;
                const double am = a0 + d / 2, bm = b0 + d / 2;
                const double rho = 1 / (1 + am * am + bm * bm);
                double k1, k2, k3;
                cube_series::terms(am, d, rho, cube_series::marginal_extra(am, bm, d, rho), k1, k2,
                                   k3);
                for (int q = 0; q <= 16; ++q) {
                    const double x = q / 16.0;
                    const double a = a0 + d * cube_series::warp(x, k1, k2, k3);
                    worst_a = std::max(
                        worst_a, std::fabs(a - reference::cube_marginal_inverse(c.n, i, j, x)));
                    const double cc = 1 + a * a;
                    double m1, m2, m3;
                    cube_series::terms(bm, d, 1 / (cc + bm * bm), 0.0, m1, m2, m3);
                    for (int p = 0; p <= 16; ++p) {
                        const double y = p / 16.0;
                        const double b = b0 + d * cube_series::warp(y, m1, m2, m3);
                        worst_b = std::max(
                            worst_b,
                            std::fabs(b - reference::cube_conditional_inverse(c.n, j, a, y)));
                    }
                }
            }
        if (std::getenv("BATCHTEX_TEST_VERBOSE"))
            std::printf("cube series, %u texels a face: marginal %.3g, conditional %.3g\n", c.n,
                        worst_a, worst_b);
        INFO(c.n << " texels a face: marginal " << worst_a << ", conditional " << worst_b);
        CHECK(worst_a <= c.tol);
        CHECK(worst_b <= c.tol);
    }
}

TEST_CASE("envsample: cube and cdf kernels match the scalar reference on every ISA") {
    // Both layouts and both methods through the kernels: the pixel, pdf and radiance
    // identical, the direction within the stated 2e-6 (the cube's float Newton warp and the
    // lat-long trig; 5e-7 for the cube's series warp), on cube faces of 1 to 300 texels (npot,
    // odd: a texel straddling the face's centre line), a black cube, a map lit in one texel, an
    // npot lat-long map and a black 2 x (2^21 + 1) one (past 2^22 pixels).
    std::array<Image, 6> lit;
    for (Image& f : lit) f = Image(5, 5, 3);
    lit[3].texel(4, 0)[1] = 7;  // -y, at an edge and a corner
    const EnvMap maps[] = {cube_map(1, 31), cube_map(2, 32), cube_map(3, 33), cube_map(7, 34),
                           cube_map(31, 38), cube_map(32, 39), cube_map(33, 40), cube_map(64, 35),
                           cube_map(300, 36), EnvMap::from_cube(lit),
                           EnvMap::from_cube({Image(4, 4, 1), Image(4, 4, 1), Image(4, 4, 1),
                                              Image(4, 4, 1), Image(4, 4, 1), Image(4, 4, 1)}),
                           EnvMap::from_latlong(test::random_image(333, 170, 3, 37)),
                           EnvMap::from_latlong(Image(16, 8, 3)),
                           // Over 2^22 pixels: the kernels' row and column by a double quotient.
                           EnvMap::from_latlong(Image(2, (1 << 21) + 1, 1))};
    for (const EnvMap& map : maps) {
        const EnvDistribution dist(map);
        // Cube faces of kCubeSeriesMin texels or more take the kernels' series warp (its
        // truncation below 1e-8 in face-plane units; tested alone above): what is left is
        // float rounding, and the ISAs' rsqrt and rcp estimates after one Newton step (up to
        // about 2e-7 on a component by their specified bounds; 1.8e-7 measured on Zen 5).
        const bool series = map.layout() == EnvLayout::Cube &&
                            uint32_t(map.width()) >= detail::EnvTables::kCubeSeriesMin;
        const double tolerance = series ? 5e-7 : 2e-6;
        Words w(map.width() >= 300 ? 60001 : 20001, 23);  // odd: a tail
        for (uint32_t a : {0u, 1u, 0x80000000u, UINT32_MAX})
            for (uint32_t b : {0u, UINT32_MAX}) w.push(a, b, a, b), w.push(b, a, ~a, ~b);
        for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
            const Samples ref = draw(dist, w, m, Isa::Scalar, 1);
            for (Isa isa : supported_isas()) {
                if (isa == Isa::Scalar) continue;
                const Samples s = draw(dist, w, m, isa, 2);
                // Direction and pdf alone (the kernels' path without the optional outputs):
                // the same bits.
                Samples plain(w.size());
                dist.sample(w.input(),
                            {plain.dx.data(), plain.dy.data(), plain.dz.data(), plain.pdf.data()},
                            EnvSampleConfig{m, 2, isa});
                CHECK((plain.dx == s.dx && plain.dy == s.dy && plain.dz == s.dz &&
                       plain.pdf == s.pdf));
                std::vector<float> back(w.size());
                dist.pdf(s.dx.data(), s.dy.data(), s.dz.data(), w.size(), back.data(),
                         EnvSampleConfig{m, 1, isa});
                size_t differ = 0, far = 0, pdf_back = 0;
                double worst = 0;
                for (size_t i = 0; i < w.size(); ++i) {
                    differ +=
                        s.pixel[i] != ref.pixel[i] || s.pdf[i] != ref.pdf[i] || s.g[i] != ref.g[i];
                    pdf_back += back[i] != s.pdf[i];
                    const double e =
                        std::max({std::fabs(s.dx[i] - ref.dx[i]), std::fabs(s.dy[i] - ref.dy[i]),
                                  std::fabs(s.dz[i] - ref.dz[i])});
                    far += !(e <= tolerance);
                    worst = std::max(worst, e);
                }
                if (std::getenv("BATCHTEX_TEST_VERBOSE"))
                    std::printf("%s %s %s %dx%d: worst direction error %.3g\n", nm(isa).c_str(),
                                nm(m).c_str(), nm(map.layout()).c_str(), map.width(), map.height(),
                                worst);
                INFO(nm(isa) << " " << nm(m) << " on " << nm(map.layout()) << " " << map.width()
                             << ": worst direction error " << worst);
                CHECK(differ == 0);
                CHECK(pdf_back == 0);
                CHECK(far == 0);
            }
        }
    }
}

TEST_CASE("envsample: cube pdf() equals the reference's on hard directions on every ISA") {
    // The kernels' cube lookup runs the reference's double arithmetic, so pdf() is the same
    // for any direction: face edges and corners (both signs, +-0), the axes, tiny, huge,
    // denormal and invalid (zero, NaN, Inf) directions, and directions one float step either
    // side of every texel edge of a 5x5 face.
    const EnvMap map = cube_map(5, 41);
    const EnvDistribution dist(map);
    std::vector<float> x, y, z;
    auto add = [&](float a, float b, float c) { x.push_back(a), y.push_back(b), z.push_back(c); };
    const float vals[] = {0.0f,  -0.0f,  1.0f,    -1.0f, 0.5f,     -0.5f,     1e-30f,   -1e-30f,
                          1e30f, 1e-45f, FLT_MAX, NAN,   INFINITY, -INFINITY, 0.999999f};
    for (float a : vals)
        for (float b : vals)
            for (float c : vals) add(a, b, c);
    for (int f = 0; f < 6; ++f)
        for (int e = 0; e <= 5; ++e)
            for (int q = 0; q <= 10; ++q) {
                double d[3];
                cube_to_direction(f, e / 5.0, q / 10.0, d);
                for (int k = 0; k < 3; ++k) {
                    add(float(d[0]), float(d[1]), float(d[2]));
                    for (float dir : {-1.0f, 1.0f}) {
                        float v[3] = {float(d[0]), float(d[1]), float(d[2])};
                        v[k] = std::nextafter(v[k], dir * INFINITY);
                        add(v[0], v[1], v[2]);
                    }
                }
            }
    std::vector<float> ref(x.size()), p(x.size());
    dist.pdf(x.data(), y.data(), z.data(), x.size(), ref.data(),
             EnvSampleConfig{EnvSampleMethod::Alias, 1, Isa::Scalar});
    for (size_t i = 0; i < x.size(); ++i)
        if (!valid_direction(x[i], y[i], z[i])) REQUIRE(ref[i] == 0.0f);
    for (Isa isa : supported_isas()) {
        dist.pdf(x.data(), y.data(), z.data(), x.size(), p.data(),
                 EnvSampleConfig{EnvSampleMethod::Alias, 1, isa});
        size_t differ = 0;
        for (size_t i = 0; i < x.size(); ++i) differ += p[i] != ref[i];
        INFO(nm(isa) << ": " << differ << " of " << x.size() << " differ");
        CHECK(differ == 0);
    }
}

TEST_CASE("envsample: extreme and edge words keep the pixel, pdf and direction on every ISA") {
    // The fuzz findings (tests/fuzz/regressions/env): all-ones words on a 12x6 map put the
    // point at the pixel's corner by the seam and the pole, where the float warp rounded
    // into the neighbour (the SIMD path moved it to the centre, 19 degrees from the
    // reference's) and the SIMD pdf() found the neighbour of the reference's cdf sample.
    const EnvMap maps[] = {EnvMap::from_latlong(test::random_image(12, 6, 3, 41)),
                           EnvMap::from_latlong(test::random_image(3, 2, 3, 42)),
                           EnvMap::from_latlong(test::random_image(7, 3, 1, 43)),
                           EnvMap::from_latlong(test::random_image(1, 5, 3, 44)),
                           EnvMap::from_latlong(test::random_image(5, 1, 3, 45)),
                           EnvMap::from_latlong(test::random_image(8, 4, 3, 46)),
                           // Wide and tall: the guard band at its widest (the error bound
                           // grows with the size), on a sample of the pixels.
                           EnvMap::from_latlong(test::random_image(4096, 4, 1, 48)),
                           EnvMap::from_latlong(test::random_image(4, 2048, 1, 49)),
                           cube_map(2, 47)};
    for (const EnvMap& map : maps) {
        const EnvDistribution dist(map);
        const detail::EnvTables& t = dist.impl().t;
        const uint32_t n = dist.size();
        // In-pixel words: the extremes, the top 24-bit steps, and the guard band's edges.
        std::vector<uint32_t> in_pixel = {
            0u, 1u, 255u, 256u, 0x7FFFFFFFu, 0x80000000u, 0xFFFFFEFFu, 0xFFFFFF00u, UINT32_MAX};
        for (float b : {t.lo_u, t.hi_u, t.lo_v, t.hi_v}) {
            const uint32_t e = uint32_t(std::min(4294967295.0, std::ldexp(double(b), 32)));
            for (int d : {-256, 0, 256}) in_pixel.push_back(e + uint32_t(d));
        }
        std::sort(in_pixel.begin(), in_pixel.end());
        in_pixel.erase(std::unique(in_pixel.begin(), in_pixel.end()), in_pixel.end());
        // Pick words: the first and last 64-bit word u0:u1 of each alias index and the two
        // either side of its coin's threshold (all zeros and all ones included); for cdf
        // the first and last u0 of the index with u1 = 0 and all ones too (rows and columns
        // across the range).
        Words w;
        const uint32_t step = n > 1024 ? n / 41 : 1;
        for (uint32_t k = 0; k < n; k = k + step < n || k == n - 1 ? k + step : n - 1) {
            const U128 first = first_word(k, 0, n), end = first_word(uint64_t(k) + 1, 0, n);
            const U128 b = first_word(k, dist.alias_threshold(k), n);
            const U128 picks[6] = {first,
                                   end - 1,
                                   b - (b > first),
                                   b - (b == end),
                                   word_of(uint32_t(first >> 32), 0),
                                   word_of(uint32_t((end - 1) >> 32), UINT32_MAX)};
            for (U128 x : picks)
                for (uint32_t u2 : in_pixel)
                    for (uint32_t u3 : in_pixel) push_word(w, x, u2, u3);
        }
        for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
            const Samples ref = draw(dist, w, m, Isa::Scalar, 1);
            for (Isa isa : supported_isas()) {
                const Samples s = isa == Isa::Scalar ? ref : draw(dist, w, m, isa, 1);
                std::vector<float> back(w.size());
                dist.pdf(s.dx.data(), s.dy.data(), s.dz.data(), w.size(), back.data(),
                         EnvSampleConfig{m, 1, isa});
                size_t pdf_differs = 0, not_pixel = 0, moved = 0, far = 0, not_ref = 0;
                double worst = 0;
                for (size_t i = 0; i < w.size(); ++i) {
                    pdf_differs += back[i] != s.pdf[i];
                    not_pixel += dist.pixel_pdf(s.pixel[i]) != s.pdf[i];
                    moved += dist.pixel_of(s.dx[i], s.dy[i], s.dz[i]) != s.pixel[i];
                    not_ref += s.pixel[i] != ref.pixel[i] || s.pdf[i] != ref.pdf[i];
                    const double e =
                        std::max({std::fabs(s.dx[i] - ref.dx[i]), std::fabs(s.dy[i] - ref.dy[i]),
                                  std::fabs(s.dz[i] - ref.dz[i])});
                    far += !(e <= 2e-6);
                    worst = std::max(worst, e);
                }
                INFO(nm(isa) << " " << nm(m) << " on " << nm(map.layout()) << " " << map.width()
                             << "x" << map.height() << ", " << w.size()
                             << " samples: worst direction error " << worst);
                CHECK(pdf_differs == 0);  // pdf(sample direction) == sample pdf, exactly
                CHECK(not_pixel == 0);
                CHECK(moved == 0);  // the direction's pixel is the one returned
                CHECK(not_ref == 0);
                CHECK(far == 0);  // within the stated 2e-6 of the reference
            }
        }
    }
}

TEST_CASE(
    "envsample: a pixel whose float pdf underflows next to an infinite one is never sampled") {
    // Fuzz finding (tests/fuzz/regressions/env/cdf_pdf_underflow_next_to_inf): the cdf
    // method's u1 = 0 took the first column of positive double weight, whose float pdf was 0.
    Image img(8, 4, 3);
    for (float& v : img.texels) v = 1e-30f;
    img.texel(5, 2)[1] = INFINITY;
    const EnvDistribution dist(EnvMap::from_latlong(img));
    CHECK(dist.stats().inf == 1);
    CHECK(dist.stats().zero == dist.size() - 1);
    for (uint32_t k = 0; k < dist.size(); ++k) {
        INFO("pixel " << k);
        CHECK((dist.pixel_pdf(k) > 0.0f) == (dist.pixel_probability(k) > 0.0));
    }
    Words w;
    for (uint32_t a = 0; a < 4096; ++a)
        for (uint32_t c : {0u, 1u, 0x80000000u, UINT32_MAX})
            w.push(a << 20 | a, c, a * 2654435761u, c);
    for (Isa isa : supported_isas())
        for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
            const Samples s = draw(dist, w, m, isa);
            size_t bad = 0;
            for (size_t i = 0; i < w.size(); ++i)
                bad += !(s.pdf[i] > 0.0f) || s.pixel[i] != 5 + 2 * 8;
            INFO(nm(isa) << " " << nm(m));
            CHECK(bad == 0);
        }
}

TEST_CASE("envsample: vector sin, cos and atan2 accuracy on every ISA") {
    std::vector<float> x, s(200001), c(200001), ya, xa, r;
    for (int i = 0; i <= 200000; ++i) x.push_back(float(-kPi + 2 * kPi * i / 200000));
    test::Rng rng(9);
    for (int i = 0; i < 200000; ++i) {
        const double a = rng.uniform(-kPi, kPi), m = rng.log_uniform(1e-20, 1e20);
        ya.push_back(float(m * std::sin(a))), xa.push_back(float(m * std::cos(a)));
    }
    for (float v : {0.0f, -0.0f, 1.0f, -1.0f})
        for (float u : {0.0f, -0.0f, 1.0f, -1.0f}) ya.push_back(v), xa.push_back(u);
    r.resize(ya.size());
    for (Isa isa : supported_isas()) {
        if (!detail::kernels_for(isa)) continue;  // scalar: no vector trig
        const detail::EnvKernels* k = detail::kernels_for(isa)->env;
        k->sincos(x.data(), s.data(), c.data(), x.size());
        double es = 0, ec = 0, ea = 0;
        for (size_t i = 0; i < x.size(); ++i) {
            es = std::max(es, std::fabs(s[i] - std::sin(double(x[i]))));
            ec = std::max(ec, std::fabs(c[i] - std::cos(double(x[i]))));
        }
        k->atan2(ya.data(), xa.data(), r.data(), ya.size());
        for (size_t i = 0; i < ya.size(); ++i) {
            const double d = std::fabs(r[i] - std::atan2(double(ya[i]), double(xa[i])));
            ea = std::max(ea, d);
        }
        INFO(nm(isa) << ": sin " << es << " cos " << ec << " atan2 " << ea);
        CHECK(es < 2e-7);
        CHECK(ec < 2e-7);
        CHECK(ea < 4e-7);
    }
}

TEST_CASE("envsample: results do not depend on threads and bad calls throw" *
          doctest::test_suite("isa")) {
    const EnvDistribution dist(EnvMap::from_latlong(sky_image(128, 64, 1e5)));
    const Words w(30000, 2);
    for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
        const Samples a = draw(dist, w, m, Isa::Auto, 1), b = draw(dist, w, m, Isa::Auto, 2);
        CHECK(a.dx == b.dx);
        CHECK(a.dz == b.dz);
        CHECK(a.pixel == b.pixel);
    }
    Samples s(1);
    EnvSampleInput in = w.input();
    in.u2 = nullptr;
    CHECK_THROWS_AS(dist.sample(in, s.output()), Error);
    EnvSampleOutput out = s.output();
    out.pdf = nullptr;
    CHECK_THROWS_AS(dist.sample(w.input(), out), Error);
    CHECK_THROWS_AS(parse_env_method("walker"), Error);
    CHECK(parse_env_method("cdf") == EnvSampleMethod::Cdf);
}

// ---- the commands -----------------------------------------------------------------------

namespace {
int run_cli(const std::string& args, const std::string& out) {
    const std::string cmd = std::string("'") + BATCHTEX_CLI + "' " + args + " >'" + out + "' 2>&1";
    const int status = std::system(cmd.c_str());
    return status == -1 || !WIFEXITED(status) ? -1 : WEXITSTATUS(status);
}
std::string slurp(const std::string& path) {
    std::string s;
    if (FILE* f = std::fopen(path.c_str(), "rb")) {
        char buf[4096];
        size_t k;
        while ((k = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, k);
        std::fclose(f);
    }
    return s;
}
}  // namespace

TEST_CASE("envsample: the envsample and envpdf commands agree and follow the convention") {
    // Lit only at the image centre: every sample looks along +z.
    Image img(64, 32, 3);
    for (int y = 15; y <= 16; ++y)
        for (int x = 31; x <= 32; ++x)
            img.texel(x, y)[0] = img.texel(x, y)[1] = img.texel(x, y)[2] = 1;
    const std::string map = test::tmp_path("env_centre.exr"),
                      samples = test::tmp_path("env_samples.exr");
    const std::string pdfs = test::tmp_path("env_pdf.exr"), log = test::tmp_path("env_cli.txt");
    write_image(map, img);
    int rc = run_cli("envsample '" + map + "' -n 3000 --seed 5 -o '" + samples + "'", log);
    REQUIRE_MESSAGE(rc == 0, slurp(log));
    CHECK(slurp(log).find("ns/sample: ") != std::string::npos);
    const ChannelArrays s = read_named_channels(samples, {"dx", "dy", "dz", "pdf", "r", "g", "b"});
    CHECK(s.width == 1024);
    CHECK(s.height == 3);
    const EnvDistribution dist(EnvMap::from_latlong(img));
    for (size_t i = 0; i < size_t(s.width) * s.height; ++i) {
        if (i >= 3000) {
            REQUIRE(s.channels[3][i] == 0.0f);  // past N
            continue;
        }
        REQUIRE(s.channels[2][i] > 0.99f);
        REQUIRE(s.channels[3][i] == dist.pixel_pdf(dist.pixel_of(s.channels[0][i], s.channels[1][i],
                                                                 s.channels[2][i])));
        REQUIRE(s.channels[4][i] == 1.0f);
    }
    rc = run_cli("envpdf '" + map + "' '" + samples + "' -o '" + pdfs + "'", log);
    REQUIRE_MESSAGE(rc == 0, slurp(log));
    const ChannelArrays p = read_named_channels(pdfs, {"pdf"});
    REQUIRE(p.channels[0].size() == s.channels[3].size());
    for (size_t i = 0; i < 3000; ++i) REQUIRE(p.channels[0][i] == s.channels[3][i]);
    // Bad input names what is wrong (the bad --method is covered by parse_env_method).
    CHECK(run_cli("envpdf builtin:sky '" + map + "' -o '" + pdfs + "'", log) == 1);
    CHECK(slurp(log).find("no channel named 'dx'") != std::string::npos);
}

TEST_CASE("envsample: envpdf gives envsample's pdf with and without --mis-compensation") {
    // Without the option the test above checks it. With it, on a gradient sky (no sun):
    // compensation zeroes the pdf of the lower, dimmer half and raises the rest, so the
    // compensated pdfs differ from the plain ones at most sampled directions. (--method is
    // accepted as envsample takes it; both methods have the same pdf.)
    const Image img = sky_image(64, 32, 0);
    const std::string map = test::tmp_path("env_sky_mis.exr"),
                      log = test::tmp_path("env_cli_mis.txt");
    const std::string samples = test::tmp_path("env_mis_samples.exr"),
                      pdfs = test::tmp_path("env_mis_pdf.exr");
    write_image(map, img);
    const size_t n = 5000;
    int rc = run_cli("envsample '" + map + "' -n " + std::to_string(n) +
                         " --seed 9 --mis-compensation -o '" + samples + "'",
                     log);
    REQUIRE_MESSAGE(rc == 0, slurp(log));
    rc = run_cli(
        "envpdf '" + map + "' '" + samples + "' --mis-compensation --method cdf -o '" + pdfs + "'",
        log);
    REQUIRE_MESSAGE(rc == 0, slurp(log));
    const ChannelArrays s = read_named_channels(samples, {"dx", "dy", "dz", "pdf"});
    const ChannelArrays p = read_named_channels(pdfs, {"pdf"});
    REQUIRE(p.channels[0].size() == s.channels[3].size());
    const EnvDistribution comp(EnvMap::from_latlong(img), EnvDistributionOptions{true});
    const EnvDistribution plain(EnvMap::from_latlong(img));
    REQUIRE(comp.stats().compensated);
    size_t differ = 0, not_comp = 0, as_plain = 0;
    for (size_t i = 0; i < n; ++i) {
        REQUIRE(s.channels[3][i] > 0.0f);  // a sampled direction
        differ += p.channels[0][i] != s.channels[3][i];
        const uint32_t k = comp.pixel_of(s.channels[0][i], s.channels[1][i], s.channels[2][i]);
        not_comp += s.channels[3][i] != comp.pixel_pdf(k);
        as_plain += s.channels[3][i] == plain.pixel_pdf(k);
    }
    CHECK(differ == 0);
    CHECK(not_comp == 0);
    CHECK(as_plain < n / 100);  // the option matters here
}
