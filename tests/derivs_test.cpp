// The result's derivatives in s and t (sample() with dresultds, dresultdt): against central
// differences of the same filter where it is smooth, exact on constant and linear content,
// every ISA against the scalar reference on white noise, and the result itself unchanged.
//
// Tolerances of the kernels' derivatives against the reference's, on texels in [0, 1]:
//   |simd - ref| <= tol * (1 + |ref| + size), size = the texture's width for d/ds, height
//   for d/dt (a derivative is a texel difference times the level's size, so its rounding
//   scales with the size), tol = kernel_tolerance(filter) (point: both exactly 0).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <doctest/doctest.h>

#include "hard_inputs_table.h"
#include "test_util.h"

using namespace batchtex;

namespace {

constexpr Filter kFilters[] = {Filter::Point,     Filter::Bilinear, Filter::Bicubic,
                               Filter::Trilinear, Filter::Aniso,    Filter::EWA};
constexpr Wrap kWraps[] = {Wrap::Black, Wrap::Clamp, Wrap::Periodic, Wrap::Mirror};

using test::Requests;

struct Out {
    std::vector<float> r, ds, dt;
};

Out run(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req, int nc, Isa isa,
        SampleConfig::Plan plan = SampleConfig::Plan::Auto, bool gather = false) {
    Out o;
    o.r.resize(size_t(nc) * req.n);
    o.ds.resize(o.r.size());
    o.dt.resize(o.r.size());
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.isa = isa;
    cfg.plan = plan;
    cfg.hw_gather = gather;
    sample(tex, opt, req, nc, o.r.data(), o.ds.data(), o.dt.data(), cfg);
    return o;
}

std::vector<float> run_plain(const MipPyramid& tex, const TextureOpt& opt,
                             const SampleRequests& req, int nc, Isa isa,
                             SampleConfig::Plan plan = SampleConfig::Plan::Auto) {
    std::vector<float> r(size_t(nc) * req.n);
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.isa = isa;
    cfg.plan = plan;
    sample(tex, opt, req, nc, r.data(), cfg);
    return r;
}

// Smooth content: a few low frequencies, whole periods across the texture (so periodic wrap
// has no seam), different per channel.
Image smooth_image(int w, int h, int nc) {
    Image img(w, h, nc);
    const double pi2 = 6.283185307179586;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < nc; ++c) {
                const double u = (x + 0.5) / w, v = (y + 0.5) / h;
                img.texels[(size_t(y) * w + x) * nc + c] =
                    float(0.5 + 0.25 * std::sin(pi2 * (u + 0.1 * c)) * std::cos(pi2 * v) +
                          0.15 * std::cos(pi2 * (2 * u - v + 0.2 * c)));
            }
    return img;
}

// Channel 0 = s and channel 1 = t at every texel centre.
Image ramp_image(int w, int h) {
    Image img(w, h, 2);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            img.texels[(size_t(y) * w + x) * 2] = float((x + 0.5) / w);
            img.texels[(size_t(y) * w + x) * 2 + 1] = float((y + 0.5) / h);
        }
    return img;
}

// The coordinate as the filters reduce it (periodic and mirror into [0, 1]).
double reduced(double s, Wrap w) {
    if (w == Wrap::Periodic) return s - std::floor(s);
    if (w == Wrap::Mirror) {
        const double m = std::abs(s) - 2 * std::floor(0.5 * std::abs(s));
        return m > 1 ? 2 - m : m;
    }
    return s;
}

// Whether s is at least `margin` level-0 texels from every cell edge of bilinear lookups
// (point's texel edges with offset 0) on levels of n0 >> l texels, l in [lo, hi], and from
// the wrap's seams.
bool inside_cells(double s, Wrap w, int n0, int lo, int hi, double margin, double offset = 0.5) {
    const double r = reduced(s, w);
    if (w == Wrap::Mirror && (std::abs(s - std::round(s)) * n0 < margin)) return false;
    if (w == Wrap::Periodic && (std::abs(s - std::round(s)) * n0 < margin)) return false;
    for (int l = lo; l <= hi; ++l) {
        const int n = std::max(1, n0 >> l);
        const double u = r * n - offset;
        const double f = u - std::floor(u);
        if (f < margin * n / n0 || f > 1 - margin * n / n0) return false;
    }
    return true;
}

// Bit for bit (NaN results compare equal to NaNs of the same bits).
bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

std::vector<Isa> isas() {
    return supported_isas();
}

}  // namespace

TEST_CASE("derivs: every ISA matches the reference on white noise, the result unchanged" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(160, 96, 4, 31));
    const MipPyramid tex3(test::random_image(75, 37, 3, 32));  // odd sizes, 3 channels
    test::Rng rng(33);
    Requests req;
    // 1213: after bilinear's and trilinear's groups of two blocks, a single block and a tail
    // on every width (W = 4, 8, 16).
    for (int i = 0; i < 1213; ++i) {
        const double u = rng.uniform();
        // Magnified, minified and very anisotropic footprints, coordinates in many tiles.
        const test::Footprint4 f =
            test::random_footprint(rng, u < 0.2 ? 1e-5 : 1e-3, u < 0.2 ? 1e-3 : 0.3, 40);
        req.add(float(rng.uniform(-2, 3)), float(rng.uniform(-2, 3)), f);
    }
    for (Isa isa : isas())
        for (Filter f : kFilters)
            for (Wrap w : kWraps)
                for (const MipPyramid* t : {&tex, &tex3}) {
                    const std::string iname = isa_name(isa), fname = filter_name(f),
                                      wname = wrap_name(w);
                    INFO(iname << " " << fname << " " << wname << " " << t->width());
                    TextureOpt opt;
                    opt.filter = f;
                    opt.swrap = w;
                    opt.twrap = w == Wrap::Black ? Wrap::Mirror : w;
                    opt.fill = 0.25f;
                    const int nc = t->nchannels() + 1;  // one channel past the texture's
                    const Out o = run(*t, opt, req.view(), nc, isa);
                    // The result is bit for bit what sample() without derivatives gives.
                    CHECK(o.r == run_plain(*t, opt, req.view(), nc, isa));
                    const double tol = test::kernel_tolerance(f);
                    double worst_s = 0, worst_t = 0;
                    bool extra_zero = true;
                    const size_t n = req.size();
                    for (size_t i = 0; i < n; ++i) {
                        float r[4], ds[4], dt[4];
                        sample_reference(*t, opt, req.s[i], req.t[i], req.d(0)[i], req.d(1)[i],
                                         req.d(2)[i], req.d(3)[i], r, ds, dt);
                        for (int c = 0; c < t->nchannels(); ++c) {
                            const double es = std::abs(double(o.ds[c * n + i]) - ds[c]) /
                                              (1 + std::abs(ds[c]) + t->width());
                            const double et = std::abs(double(o.dt[c * n + i]) - dt[c]) /
                                              (1 + std::abs(dt[c]) + t->height());
                            worst_s = std::max(worst_s, es == es ? es : 1e30);
                            worst_t = std::max(worst_t, et == et ? et : 1e30);
                        }
                        const size_t extra = size_t(nc - 1) * n + i;
                        extra_zero = extra_zero && o.ds[extra] == 0 && o.dt[extra] == 0 &&
                                     o.r[extra] == opt.fill;
                    }
                    CHECK(worst_s <= tol);
                    CHECK(worst_t <= tol);
                    CHECK(extra_zero);
                }
}

TEST_CASE("derivs: sorting by the planner, gathers and the tail change nothing" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(128, 96, 4, 41));
    test::Rng rng(42);
    Requests req;
    for (int i = 0; i < 5000; ++i)
        req.add(float(rng.uniform(-1, 2)), float(rng.uniform(-1, 2)),
                test::random_footprint(rng, 1e-4, 0.2, 30));
    for (Isa isa : isas())
        for (Filter f : kFilters) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname << " " << fname);
            TextureOpt opt;
            opt.filter = f;
            const Out on = run(tex, opt, req.view(), 4, isa, SampleConfig::Plan::On);
            const Out off = run(tex, opt, req.view(), 4, isa, SampleConfig::Plan::Off);
            CHECK(on.r == off.r);
            CHECK(on.ds == off.ds);
            CHECK(on.dt == off.dt);
            CHECK(on.r == run_plain(tex, opt, req.view(), 4, isa, SampleConfig::Plan::On));
            // Hardware gathers (AVX2, AVX-512; ignored before) give the loads' bits.
            const Out g = run(tex, opt, req.view(), 4, isa, SampleConfig::Plan::Off, true);
            CHECK(g.r == off.r);
            CHECK(g.ds == off.ds);
            CHECK(g.dt == off.dt);
            // Auto routing (magnified requests go to bilinear on level 0) too.
            opt.auto_filter = true;
            const Out a = run(tex, opt, req.view(), 4, isa);
            CHECK(a.r == run_plain(tex, opt, req.view(), 4, isa));
            // Each request alone gives what it gets in the batch.
            for (size_t i = 0; i < req.size(); i += 397) {
                SampleRequests one{
                    &req.s[i],    &req.t[i], &req.d(0)[i], &req.d(1)[i], &req.d(2)[i],
                    &req.d(3)[i], 1};
                const Out o1 = run(tex, opt, one, 4, isa);
                for (int c = 0; c < 4; ++c) {
                    CHECK(o1.ds[c] == a.ds[c * req.size() + i]);
                    CHECK(o1.dt[c] == a.dt[c * req.size() + i]);
                }
            }
        }
}

TEST_CASE("derivs: central differences of the same filter where it is smooth" *
          doctest::test_suite("isa")) {
    const int W = 64, H = 48;
    const MipPyramid tex(smooth_image(W, H, 3));
    for (Isa isa : isas())
        for (Filter f : kFilters)
            for (Wrap w : kWraps) {
                const std::string iname = isa_name(isa), fname = filter_name(f),
                                  wname = wrap_name(w);
                INFO(iname << " " << fname << " " << wname);
                TextureOpt opt;
                opt.filter = f;
                opt.swrap = opt.twrap = w;
                test::Rng rng(51 + int(f) * 7 + int(w));
                // Requests in odd, even and negative tiles (mirror reflects in odd ones) with
                // rotated footprints; the piecewise filters' positions inside texel cells of
                // every level they read.
                Requests req;
                while (req.size() < 60) {
                    const double s = rng.uniform(-1.7, 2.7), t = rng.uniform(-1.7, 2.7);
                    test::Footprint4 fp{0, 0, 0, 0};
                    int lo = 0, hi = 0;
                    if (f == Filter::Trilinear) {
                        // Between levels 1 and 2: a rotated isotropic footprint of ~2.8 texels
                        // (of the H axis, the larger level of detail).
                        const double a = rng.uniform(0, 6.28), k = 2.8 / H;
                        if (W != 64 || H != 48) FAIL("levels 1 and 2 assume 64 x 48");
                        fp = {float(k * std::cos(a)), float(k * std::sin(a)),
                              float(-k * std::sin(a)), float(k * std::cos(a))};
                        lo = 1, hi = 2;
                    } else if (f == Filter::Aniso || f == Filter::EWA) {
                        fp = test::random_footprint(rng, 1.5 / W, 6.0 / W, 4);
                    } else if (f == Filter::Bicubic) {
                        lo = hi = 0;  // magnified: level 0
                    }
                    const double offset = f == Filter::Point ? 0.0 : 0.5;
                    if (f != Filter::Aniso && f != Filter::EWA &&
                        !(inside_cells(s, w, W, lo, hi, 0.05, offset) &&
                          inside_cells(t, w, H, lo, hi, 0.05, offset)))
                        continue;
                    // Clamp and black: away from the edges (where clamping kinks the
                    // filters), except that bilinear may straddle a black edge, where it is
                    // linear.
                    if ((w == Wrap::Clamp || w == Wrap::Black) && f != Filter::Bilinear &&
                        (s < 0.15 || s > 0.85 || t < 0.15 || t > 0.85))
                        continue;
                    if ((f == Filter::Aniso || f == Filter::EWA) &&
                        (!inside_cells(s, w, W, 0, -1, 0.5) || !inside_cells(t, w, H, 0, -1, 0.5)))
                        continue;  // away from mirror's and periodic's seams
                    req.add(float(s), float(t), fp);
                }
                const Out o = run(tex, opt, req.view(), 3, isa);
                // Central differences, step h in s (t); the footprint held.
                const float h = f == Filter::EWA || f == Filter::Aniso ? 2e-4f : 1e-4f;
                Requests sp = req, sm = req, tp = req, tm = req;
                for (size_t i = 0; i < req.size(); ++i)
                    sp.s[i] += h, sm.s[i] -= h, tp.t[i] += h, tm.t[i] -= h;
                const std::vector<float> rsp = run_plain(tex, opt, sp.view(), 3, isa),
                                         rsm = run_plain(tex, opt, sm.view(), 3, isa),
                                         rtp = run_plain(tex, opt, tp.view(), 3, isa),
                                         rtm = run_plain(tex, opt, tm.view(), 3, isa);
                std::vector<double> err;
                double largest = 0;
                const size_t n = req.size();
                for (size_t i = 0; i < n; ++i)
                    for (int c = 0; c < 3; ++c) {
                        const size_t k = c * n + i;
                        // The steps as the coordinates really moved (float spacing).
                        const double fs = (double(rsp[k]) - rsm[k]) / (double(sp.s[i]) - sm.s[i]);
                        const double ft = (double(rtp[k]) - rtm[k]) / (double(tp.t[i]) - tm.t[i]);
                        err.push_back(std::abs(fs - o.ds[k]) / (1 + std::abs(fs)));
                        err.push_back(std::abs(ft - o.dt[k]) / (1 + std::abs(ft)));
                        largest = std::max(largest, std::abs(double(o.ds[k])));
                    }
                // Point is piecewise constant: 0, and so are its differences inside a texel.
                // Float differences: ~2^-24 / h ~ 6e-4 of the values. Aniso and ewa are C0
                // only, at every texel edge one of their probes' bilinear cells crosses and
                // wherever a texel crosses ewa's cut, and on a few texels their derivatives
                // jump there by a good part of the slope (ewa's cut weight's slope is
                // e^-4 |dq/du| / 2 of a normalised sum of ~10 texels): so 90% of the
                // differences (inside such pieces) agree as closely, and the rest within
                // the jumps.
                std::sort(err.begin(), err.end());
                const double tol = f == Filter::Point ? 0.0 : 2e-3;
                if (f == Filter::Aniso || f == Filter::EWA) {
                    CHECK(err[err.size() * 9 / 10] <= tol);
                    CHECK(err.back() <= 0.1);
                } else {
                    CHECK(err.back() <= tol);
                }
                // The content's slope is a few units: the derivatives are not all 0.
                if (f != Filter::Point) CHECK(largest > 0.5);
            }
}

TEST_CASE("derivs: constant content gives 0, a linear ramp its slope, mirror flips it" *
          doctest::test_suite("isa")) {
    const float value[3] = {0.3f, 0.7f, 1.0f};
    const MipPyramid flat(test::constant_image(64, 32, 3, value));
    const MipPyramid ramp(ramp_image(64, 64));
    for (Isa isa : isas())
        for (Filter f : kFilters) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname << " " << fname);
            test::Rng rng(61);
            for (Wrap w : kWraps) {
                INFO(std::string(wrap_name(w)));
                TextureOpt opt;
                opt.filter = f;
                opt.swrap = opt.twrap = w;
                Requests req;
                for (int i = 0; i < 200; ++i) {
                    // Black: inside, where the edge's zeros are out of reach.
                    const double lo = w == Wrap::Black ? 0.3 : -2, hi = w == Wrap::Black ? 0.7 : 3;
                    req.add(float(rng.uniform(lo, hi)), float(rng.uniform(lo, hi)),
                            test::random_footprint(rng, 1e-4, w == Wrap::Black ? 0.02 : 0.5, 8));
                }
                const Out o = run(flat, opt, req.view(), 3, isa);
                double worst = 0;
                for (size_t k = 0; k < o.ds.size(); ++k)
                    worst = std::max({worst, double(std::abs(o.ds[k])), double(std::abs(o.dt[k]))});
                // 0 up to the rounding of sum(dw_i) * c = 0 (weights' slopes of order size).
                CHECK(worst <= 64 * 2e-5);
            }
            // The ramp (channel 0 = s, channel 1 = t) in the interior: slope 1 and 0, under
            // clamp, periodic (tiles 1 and -1) and mirror (odd tiles and s < 0: -1).
            struct Case {
                Wrap w;
                double s0, sign;
            };
            for (const Case& cs :
                 {Case{Wrap::Clamp, 0, 1}, Case{Wrap::Periodic, 1, 1}, Case{Wrap::Periodic, -1, 1},
                  Case{Wrap::Mirror, 1, -1}, Case{Wrap::Mirror, 2, 1}, Case{Wrap::Mirror, -1, -1},
                  Case{Wrap::Mirror, -2, 1}}) {
                INFO(std::string(wrap_name(cs.w)) << " tile " << cs.s0);
                TextureOpt opt;
                opt.filter = f;
                opt.swrap = opt.twrap = cs.w;
                Requests req;
                for (int i = 0; i < 200; ++i) {
                    const double a = rng.uniform(0, 6.28), k = rng.log_uniform(1e-4, 0.03);
                    // Trilinear and aniso read coarser levels: footprints of a few texels.
                    const double r = f == Filter::EWA ? 0 : 1;
                    req.add(float(cs.s0 + rng.uniform(0.25, 0.75)),
                            float(cs.s0 + rng.uniform(0.25, 0.75)),
                            {float(r * k * std::cos(a)), float(r * k * std::sin(a)),
                             float(-r * k * std::sin(a) / 3), float(r * k * std::cos(a) / 3)});
                }
                const Out o = run(ramp, opt, req.view(), 2, isa);
                const size_t n = req.size();
                double worst = 0;
                for (size_t i = 0; i < n; ++i) {
                    const double slope = f == Filter::Point ? 0 : cs.sign;
                    worst =
                        std::max({worst, std::abs(o.ds[i] - slope), std::abs(double(o.dt[i])),
                                  std::abs(double(o.ds[n + i])), std::abs(o.dt[n + i] - slope)});
                }
                // Bilinear, trilinear, bicubic and aniso reproduce a linear function exactly:
                // within float rounding (texel differences ~ 2^-24 times the size 64). ewa
                // (magnified here: a 0.46-texel Gaussian over a few texels) does not: its
                // weights are not symmetric about the centre on the texel grid, so its result
                // ripples about the ramp with the grid and its slope about 1 (by up to 0.18,
                // which the central differences above confirm); the sign is the check there.
                CHECK(worst <= (f == Filter::EWA ? 0.25 : 64 * 8 * 1.2e-7));
            }
        }
}

TEST_CASE("derivs: no position gives fill and 0; one derivative pointer alone is an Error" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(16, 16, 2, 71));
    const float inf = std::numeric_limits<float>::infinity(),
                nan = std::numeric_limits<float>::quiet_NaN();
    std::vector<float> s = {0.3f, nan, inf, 0.6f, -inf}, t = {0.2f, 0.5f, 0.5f, nan, 0.1f};
    std::vector<float> d(s.size(), 0.01f);
    const SampleRequests req{s.data(), t.data(), d.data(), d.data(), d.data(), d.data(), s.size()};
    for (Isa isa : isas())
        for (Filter f : kFilters) {
            TextureOpt opt;
            opt.filter = f;
            opt.fill = 0.5f;
            const Out o = run(tex, opt, req, 2, isa);
            for (size_t i = 1; i < s.size(); ++i)
                for (int c = 0; c < 2; ++c) {
                    CHECK(o.r[c * s.size() + i] == 0.5f);
                    CHECK(o.ds[c * s.size() + i] == 0.0f);
                    CHECK(o.dt[c * s.size() + i] == 0.0f);
                }
        }
    std::vector<float> r(2 * s.size()), ds(r.size());
    CHECK(test::contains(
        test::error_of([&] { sample(tex, TextureOpt{}, req, 2, r.data(), ds.data(), nullptr); }),
        "dresultds and dresultdt"));
}

TEST_CASE("derivs: a texture set gives each texture's derivatives, filled requests 0" *
          doctest::test_suite("isa")) {
    TextureSet set;
    const MipPyramid a(test::random_image(64, 64, 3, 81)), b(test::random_image(40, 24, 2, 82));
    TextureParams pa, pb;
    pb.swrap = pb.twrap = Wrap::Mirror;
    const TextureHandle ha = set.add("a", a, pa), hb = set.add("b", b, pb);
    test::Rng rng(83);
    Requests req;
    std::vector<TextureHandle> handles;
    for (int i = 0; i < 3000; ++i) {
        req.add(float(rng.uniform(-1, 2)), float(rng.uniform(-1, 2)),
                test::random_footprint(rng, 1e-4, 0.1, 8));
        // Mixed per request (gathered), then in long runs (in place); a few bad handles.
        const TextureHandle h = i < 1500 ? (rng.uniform() < 0.5 ? ha : hb) : (i < 2300 ? ha : hb);
        handles.push_back(i % 500 == 7 ? TextureHandle(99) : h);
    }
    const size_t n = req.size();
    for (Isa isa : isas())
        for (Filter f : {Filter::Bilinear, Filter::EWA}) {
            INFO(isa_name(isa) << " " << filter_name(f));
            TextureOpt opt;
            opt.filter = f;
            SampleConfig cfg;
            cfg.isa = isa;
            std::vector<float> r(3 * n), ds(3 * n), dt(3 * n);
            sample(set, opt, req.view(), handles.data(), kNoTexture, 3, r.data(), ds.data(),
                   dt.data(), cfg);
            for (const TextureHandle h : {ha, hb}) {
                TextureOpt o = opt;
                o.swrap = o.twrap = set.params(h).swrap;
                o.fill = set.params(h).fill;
                const Out alone = run(set.texture(h), o, req.view(), 3, isa);
                bool same = true;
                for (size_t i = 0; i < n; ++i)
                    if (handles[i] == h)
                        for (int c = 0; c < 3; ++c)
                            same = same && ds[c * n + i] == alone.ds[c * n + i] &&
                                   dt[c * n + i] == alone.dt[c * n + i] &&
                                   r[c * n + i] == alone.r[c * n + i];
                CHECK(same);
            }
            bool zero = true;
            for (size_t i = 7; i < n; i += 500)
                for (int c = 0; c < 3; ++c) zero = zero && ds[c * n + i] == 0 && dt[c * n + i] == 0;
            CHECK(zero);
        }
}

TEST_CASE("derivs: CLI sample --derivs writes R.ds, R.dt, ... as sample() gives them") {
    const std::string tex_path = test::tmp_path("derivs_cli_tex.exr");
    const std::string req_path = test::tmp_path("derivs_cli_req.exr");
    const std::string out_path = test::tmp_path("derivs_cli_out.exr");
    const std::string log_path = test::tmp_path("derivs_cli_log.txt");
    write_image(tex_path, smooth_image(48, 40, 3));
    RequestArrays req;
    req.width = 13, req.height = 7;
    test::Rng rng(91);
    for (int i = 0; i < req.width * req.height; ++i) {
        req.s.push_back(float(rng.uniform(-1, 2))), req.t.push_back(float(rng.uniform(-1, 2)));
        const test::Footprint4 f = test::random_footprint(rng, 1e-3, 0.05, 4);
        req.dsdx.push_back(f.dsdx), req.dtdx.push_back(f.dtdx), req.dsdy.push_back(f.dsdy),
            req.dtdy.push_back(f.dtdy);
    }
    req.hit.assign(req.s.size(), 1);
    write_request_file(req_path, req);
    const std::string cmd = test::q(BATCHTEX_CLI) + " sample " + test::q(tex_path) + " " +
                            test::q(req_path) + " -o " + test::q(out_path) +
                            " --filter bicubic --wrap mirror --derivs >" + test::q(log_path) +
                            " 2>&1";
    REQUIRE_MESSAGE(test::run(cmd) == 0, cmd << "\n" << test::read_text(log_path));

    const MipPyramid tex = load_texture(tex_path);
    TextureOpt opt;
    opt.filter = Filter::Bicubic;
    opt.swrap = opt.twrap = Wrap::Mirror;
    const size_t n = req.size();
    std::vector<float> r(3 * n), ds(3 * n), dt(3 * n);
    sample(tex, opt, req.view(), 3, r.data(), ds.data(), dt.data());

    auto in = OIIO::ImageInput::open(out_path);
    REQUIRE(in);
    const OIIO::ImageSpec spec = in->spec();
    REQUIRE(spec.nchannels == 9);
    std::vector<float> px(size_t(spec.width) * spec.height * 9);
    REQUIRE(in->read_image(0, 0, 0, 9, OIIO::TypeDesc::FLOAT, px.data()));
    auto channel = [&](const std::string& name) {
        for (int c = 0; c < spec.nchannels; ++c)
            if (spec.channelnames[size_t(c)] == name) return c;
        FAIL("no channel " << name);
        return -1;
    };
    const char* names[3] = {"R", "G", "B"};
    size_t bad = 0;
    for (int c = 0; c < 3; ++c) {
        const int kr = channel(names[c]), ks = channel(std::string(names[c]) + ".ds"),
                  kt = channel(std::string(names[c]) + ".dt");
        for (size_t i = 0; i < n; ++i) {
            bad += px[i * 9 + size_t(kr)] != r[c * n + i];
            bad += px[i * 9 + size_t(ks)] != ds[c * n + i];
            bad += px[i * 9 + size_t(kt)] != dt[c * n + i];
        }
    }
    CHECK(bad == 0);
    // Not with stochastic filtering.
    const std::string bad_cmd = test::q(BATCHTEX_CLI) + " sample " + test::q(tex_path) + " " +
                                test::q(req_path) + " -o " + test::q(out_path) +
                                " --stochastic 2 --derivs >" + test::q(log_path) + " 2>&1";
    CHECK(test::run(bad_cmd) != 0);
    CHECK(test::contains(test::read_text(log_path), "--derivs"));
}

TEST_CASE("derivs: every hard input keeps its result and gets the reference's derivatives" *
          doctest::test_suite("isa")) {
    // Each row of the hard-input table, in a batch of 19 copies (a full block and a tail).
    constexpr size_t kCopies = 19;
    for (const hard::Row& row : hard::rows()) {
        const MipPyramid tex = hard::make_texture(row.tex);
        const hard::Req q = hard::resolve(row.r, tex);
        Requests req;
        for (size_t k = 0; k < kCopies; ++k) req.add(q.s, q.t, {q.dsdx, q.dtdx, q.dsdy, q.dtdy});
        float scale = 0;  // the largest finite |texel|: derivatives scale with it
        for (size_t k = 0; k < tex.bytes() / sizeof(float); ++k)
            if (std::isfinite(tex.data()[k])) scale = std::max(scale, std::abs(tex.data()[k]));
        const int nc = tex.nchannels();
        for (Isa isa : isas())
            for (Filter f : kFilters)
                for (Wrap w : kWraps) {
                    const std::string where = std::string(row.name) + " " + isa_name(isa) + " " +
                                              filter_name(f) + " " + wrap_name(w);
                    INFO(where);
                    TextureOpt opt;
                    opt.filter = f;
                    opt.swrap = opt.twrap = w;
                    opt.fill = hard::kFill;
                    const Out o = run(tex, opt, req.view(), nc, isa);
                    CHECK(same_bits(o.r, run_plain(tex, opt, req.view(), nc, isa)));
                    float r[4], ds[4], dt[4];
                    sample_reference(tex, opt, q.s, q.t, q.dsdx, q.dtdx, q.dsdy, q.dtdy, r, ds, dt);
                    // ewa: rows at texel centres and exact power-of-two footprints put
                    // texels exactly on the cut, a kink of the weights, where the kernels
                    // (float) and the reference (double) may take its two sides: their
                    // derivatives differ there by one texel's cut slope (e^-4 |dq/du| / 2 of
                    // a normalised sum), within 2e-2 of the scale.
                    const double tol = f == Filter::EWA ? 2e-2 : test::kernel_tolerance(f);
                    bool ok = true;
                    std::string first;
                    for (int c = 0; c < nc; ++c)
                        for (size_t k = 0; k < kCopies; ++k)
                            for (int d = 0; d < 2; ++d) {
                                const float got = (d ? o.dt : o.ds)[c * kCopies + k];
                                const float ref = (d ? dt : ds)[c];
                                const double size = d ? tex.height() : tex.width();
                                const bool good =
                                    !std::isfinite(ref) || !std::isfinite(got)
                                        ? !std::isfinite(ref) && !std::isfinite(got)
                                        : std::abs(double(got) - ref) <=
                                              tol * (1 + std::abs(ref) + size * scale);
                                if (!good && ok)
                                    first = "channel " + std::to_string(c) + " d/d" +
                                            (d ? "t" : "s") + ": " + std::to_string(got) +
                                            " against " + std::to_string(ref);
                                ok = ok && good;
                            }
                    CHECK_MESSAGE(ok, first);
                }
    }
}
