// Stochastic texture filtering: every ISA gives the reference's bits, the uniforms'
// documented handling, the mean of the draws is the exact filter, and the drawn texels
// follow the exact filter's weights.
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sys/stat.h>

#include "report/scene_file.h"
#include "report/scene_run.h"
#include "test_util.h"

using namespace batchtex;
using test::Rng;

namespace {

const Filter kDrawnFilters[] = {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA};

/// Texel (x, y) = x mod 2 in every channel: the hardest content for a filter's weights.
Image alternating_columns(int w, int h, int nc) {
    Image img(w, h, nc);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < nc; ++c) img.texel(x, y)[c] = float(x % 2);
    return img;
}

using test::Requests;

/// n requests over and around the texture: footprints from zero (magnified) to 40 texels,
/// anisotropy up to 12, every orientation.
Requests random_requests(size_t n, int width, uint64_t seed) {
    Requests r;
    Rng rng(seed);
    for (size_t i = 0; i < n; ++i) {
        const float s = float(rng.uniform(-0.4, 1.4)), t = float(rng.uniform(-0.4, 1.4));
        if (i % 7 == 0) {
            r.add(s, t, 0, 0, 0, 0);
            continue;
        }
        const test::Footprint4 f = test::random_footprint(rng, 0.2 / width, 40.0 / width, 12.0);
        r.add(s, t, f.dsdx, f.dtdx, f.dsdy, f.dtdy);
    }
    return r;
}

/// The inputs with one documented result each: non-finite coordinates and derivatives,
/// huge and far ones.
void add_hard_inputs(Requests& r) {
    const float nan = NAN, inf = INFINITY;
    r.add(nan, 0.5f, 0.01f, 0, 0, 0.01f);
    r.add(0.5f, inf, 0.01f, 0, 0, 0.01f);
    r.add(-inf, nan, 0, 0, 0, 0);
    r.add(0.3f, 0.6f, nan, nan, nan, nan);
    r.add(0.3f, 0.6f, inf, 0, 0, -inf);
    r.add(0.3f, 0.6f, 1e30f, 1e30f, -1e30f, 1e30f);
    r.add(1e7f, -1e7f, 0.02f, 0.001f, -0.001f, 0.02f);
    r.add(0.999999f, 0.0f, 1e-3f, 0.2f, 0, 1e-30f);
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b, size_t& first) {
    for (size_t i = 0; i < a.size(); ++i)
        if (std::memcmp(&a[i], &b[i], 4) != 0 && !(std::isnan(a[i]) && std::isnan(b[i]))) {
            first = i;
            return false;
        }
    return a.size() == b.size();
}

std::vector<float> run(const MipPyramid& tex, const TextureOpt& opt, const Requests& r, int nc,
                       const StochasticOpt& st, Isa isa, int threads = 1) {
    std::vector<float> out(size_t(nc) * r.size());
    SampleConfig cfg;
    cfg.isa = isa;
    cfg.threads = threads;
    sample_stochastic(tex, opt, r.view(), nc, out.data(), st, cfg);
    return out;
}

}  // namespace

TEST_CASE("stochastic: every ISA gives the scalar reference's bits, every filter and wrap") {
    const MipPyramid noise(test::random_image(37, 23, 4, 5));
    const MipPyramid columns(alternating_columns(19, 31, 1));
    Image rgb_img = test::random_image(30, 9, 3, 6);
    // Signed zeros and texels near FLT_MAX (a sum of draws would overflow: the mean is not).
    for (size_t i = 0; i < rgb_img.texels.size(); i += 7) rgb_img.texels[i] = -0.0f;
    for (size_t i = 3; i < rgb_img.texels.size(); i += 11) rgb_img.texels[i] = 3.0e38f;
    const MipPyramid rgb(rgb_img);
    for (const MipPyramid* tex : {&noise, &columns, &rgb}) {
        Requests r = random_requests(1037, tex->width(), 11);  // a tail on every ISA
        add_hard_inputs(r);
        std::vector<float> u(3 * r.size());
        Rng rng(3);
        for (float& v : u) v = float(rng.uniform(-2.0, 3.0));
        u[0] = NAN, u[1] = INFINITY, u[2] = 1.0f, u[3] = -1e-30f;
        const int nc = tex->nchannels() + 1;  // one fill channel
        for (Filter f :
             {Filter::Point, Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA})
            for (Wrap w : kAllWraps)
                for (int draws : {1, 3})
                    for (bool given : {false, true}) {
                        TextureOpt opt;
                        opt.filter = f;
                        opt.swrap = w;
                        opt.twrap = w == Wrap::Black ? Wrap::Periodic : w;
                        opt.fill = 0.25f;
                        opt.anisotropic = 8.0f;
                        StochasticOpt st;
                        st.draws = draws;
                        st.seed = 42;
                        st.u = given ? u.data() : nullptr;
                        const std::vector<float> ref = run(*tex, opt, r, nc, st, Isa::Scalar);
                        for (Isa isa : supported_isas()) {
                            CAPTURE(std::string(isa_name(isa)));
                            CAPTURE(std::string(filter_name(f)));
                            CAPTURE(std::string(wrap_name(w)));
                            CAPTURE(draws);
                            CAPTURE(given);
                            CAPTURE(tex->nchannels());
                            size_t first = 0;
                            const bool same = same_bits(run(*tex, opt, r, nc, st, isa), ref, first);
                            CAPTURE(first);
                            CHECK(same);
                        }
                    }
    }
}

TEST_CASE(
    "stochastic: hashed draws are stochastic_uniform's, whatever the threads; the "
    "one-request reference agrees" *
    doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(64, 48, 4, 9));
    const Requests r = random_requests(10007, 64, 4);  // three chunks and a tail
    const int nc = 4, draws = 2;
    std::vector<float> u(size_t(draws) * r.size());
    for (int k = 0; k < draws; ++k)
        for (size_t i = 0; i < r.size(); ++i)
            u[k * r.size() + i] = stochastic_uniform(7, i, uint32_t(k));
    for (Filter f : kDrawnFilters) {
        CAPTURE(std::string(filter_name(f)));
        TextureOpt opt;
        opt.filter = f;
        StochasticOpt hashed{draws, 7, nullptr}, given{draws, 0, u.data()};
        const std::vector<float> a = run(tex, opt, r, nc, hashed, active_isa(), 1);
        size_t first = 0;
        CHECK(same_bits(run(tex, opt, r, nc, hashed, active_isa(), 2), a, first));
        CHECK(same_bits(run(tex, opt, r, nc, given, active_isa(), 1), a, first));
        // Other seeds give other draws.
        StochasticOpt other{draws, 8, nullptr};
        const std::vector<float> b = run(tex, opt, r, nc, other, active_isa(), 1);
        size_t differ = 0;
        for (size_t i = 0; i < a.size(); ++i) differ += a[i] != b[i];
        CHECK(differ > a.size() / 4);
        // One draw of one request through the reference entry point.
        StochasticOpt one{1, 0, u.data()};
        const std::vector<float> single = run(tex, opt, r, nc, one, active_isa(), 1);
        for (size_t i = 0; i < r.size(); i += 97) {
            float out[4];
            sample_stochastic_reference(tex, opt, r.s[i], r.t[i], r.dsdx[i], r.dtdx[i], r.dsdy[i],
                                        r.dtdy[i], u[i], out);
            for (int c = 0; c < nc; ++c) CHECK(out[c] == single[c * r.size() + i]);
        }
    }
}

TEST_CASE("stochastic: the hash's uniforms are uniform and independent across draws") {
    // 64 bins of 2^16 uniforms: chi-square with 63 degrees of freedom (mean 63, sd 11.2).
    constexpr int kBins = 64, kN = 1 << 16;
    for (uint32_t draw : {0u, 1u}) {
        std::vector<double> bins(kBins, 0.0);
        double corr = 0;
        for (uint64_t i = 0; i < kN; ++i) {
            const float v = stochastic_uniform(123, i + (uint64_t(1) << 32), draw);
            REQUIRE(v >= 0.0f);
            REQUIRE(v < 1.0f);
            bins[int(v * kBins)] += 1;
            corr += (v - 0.5) * (stochastic_uniform(123, i + (uint64_t(1) << 32), draw + 1) - 0.5);
        }
        double chi2 = 0;
        for (double b : bins) chi2 += (b - kN / kBins) * (b - kN / kBins) / (kN / kBins);
        CHECK(chi2 < 63 + 5 * 11.2);
        // Correlation of draws k and k + 1 of the same request: sd 1 / sqrt(kN).
        CHECK(std::abs(corr / kN * 12.0) < 5.0 / std::sqrt(double(kN)));
    }
}

TEST_CASE("stochastic: uniforms are reduced to [0, 1) as documented" * doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(21, 17, 4, 2));
    Requests r = random_requests(40, 21, 8);
    const size_t n = r.size();
    auto with_u = [&](Filter f, float value_of(size_t)) {
        std::vector<float> u(n);
        for (size_t i = 0; i < n; ++i) u[i] = value_of(i);
        TextureOpt opt;
        opt.filter = f;
        return run(tex, opt, r, 4, StochasticOpt{1, 0, u.data()}, active_isa());
    };
    for (Filter f : kDrawnFilters) {
        CAPTURE(std::string(filter_name(f)));
        size_t first = 0;
        const auto base = with_u(f, [](size_t i) { return float(i % 8) / 8.0f; });
        CHECK(
            same_bits(with_u(f, [](size_t i) { return float(i % 8) / 8.0f + 3.0f; }), base, first));
        CHECK(
            same_bits(with_u(f, [](size_t i) { return float(i % 8) / 8.0f - 1.0f; }), base, first));
        const auto zero = with_u(f, [](size_t) { return 0.0f; });
        CHECK(same_bits(with_u(f, [](size_t) { return NAN; }), zero, first));
        CHECK(same_bits(with_u(f, [](size_t) { return -INFINITY; }), zero, first));
        CHECK(same_bits(with_u(f, [](size_t) { return 1.0f; }), zero, first));
        CHECK(same_bits(with_u(f, [](size_t) { return -1e-30f; }),
                        with_u(f, [](size_t) { return 0x1.fffffep-1f; }), first));
    }
}

TEST_CASE("stochastic: hard inputs give their documented results" * doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(21, 17, 4, 2));
    const float k = kMaxDerivative;
    Requests r;
    r.add(NAN, 0.5f, 0.01f, 0, 0, 0.01f);           // no position: fill
    r.add(0.5f, -INFINITY, 0.01f, 0, 0, 0.01f);     // no position: fill
    r.add(0.3f, 0.6f, INFINITY, 0, 0, -INFINITY);   // = the clamped derivatives below
    r.add(0.3f, 0.6f, k, 0, 0, -k);                 //
    r.add(0.3f, 0.6f, NAN, 0.02f, NAN, 0.01f);      // = NaN taken as 0 below
    r.add(0.3f, 0.6f, 0.0f, 0.02f, 0.0f, 0.01f);    //
    r.add(1e7f + 0.25f, 0.5f, 0.01f, 0, 0, 0.01f);  // periodic: s = 1e7 reduces exactly
    r.add(0.0f, 0.5f, 0.01f, 0, 0, 0.01f);          // (1e7 + 0.25 rounds to 1e7)
    for (Filter f :
         {Filter::Point, Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
        CAPTURE(std::string(filter_name(f)));
        TextureOpt opt;
        opt.filter = f;
        opt.fill = -3.0f;
        const size_t n = r.size();
        // The same uniform for every request, so equal requests give equal draws.
        std::vector<float> u(2 * n, 0.37f);
        const std::vector<float> out =
            run(tex, opt, r, 5, StochasticOpt{2, 0, u.data()}, active_isa());
        for (int c = 0; c < 5; ++c) {
            CAPTURE(c);
            CHECK(out[c * n + 0] == -3.0f);
            CHECK(out[c * n + 1] == -3.0f);
            if (c == 4) continue;  // past the texture's channels: fill
            CHECK(out[c * n + 2] == out[c * n + 3]);
            CHECK(out[c * n + 4] == out[c * n + 5]);
            CHECK(out[c * n + 6] == out[c * n + 7]);
            CHECK(std::isfinite(out[c * n + 2]));
        }
        for (size_t i = 0; i < n; ++i) CHECK(out[4 * n + i] == -3.0f);
    }
}

TEST_CASE("stochastic: bad options are an Error naming what is wrong") {
    const MipPyramid tex(test::random_image(8, 8, 4, 1));
    float s = 0.5f, z = 0.0f, out[4];
    const SampleRequests r{&s, &s, &z, &z, &z, &z, 1};
    TextureOpt opt;
    opt.filter = Filter::Bicubic;
    CHECK(test::contains(test::error_of([&] { sample_stochastic(tex, opt, r, 4, out, {}); }),
                         "bicubic"));
    opt.filter = Filter::EWA;
    opt.auto_filter = true;
    CHECK(test::contains(test::error_of([&] { sample_stochastic(tex, opt, r, 4, out, {}); }),
                         "auto"));
    opt.auto_filter = false;
    CHECK(test::contains(test::error_of([&] {
                             sample_stochastic(tex, opt, r, 4, out, StochasticOpt{0, 0, nullptr});
                         }),
                         "draws must be at least 1 (got 0)"));
}

// The mean of N draws of each request against the exact filter: a z-score per request and
// channel (standard error from the draws' own variance), and the sum of squares of the
// requests' channel-0 scores against chi-square. The draws are the same bits on every ISA, so this
// runs once.
TEST_CASE(
    "stochastic: the mean of the draws is the exact filter (white noise, alternating "
    "columns, every wrap, npot)") {
    const MipPyramid noise(test::random_image(37, 29, 3, 17));
    const MipPyramid columns(alternating_columns(23, 13, 1));
    const int kDraws = test::full_size() ? 16384 : 2048;
    for (const MipPyramid* tex : {&noise, &columns}) {
        const int nc = tex->nchannels();
        const Requests base = random_requests(24, tex->width(), 21);
        // Each request kDraws times: request index j * m + i is draw j of request i.
        Requests r;
        for (int j = 0; j < kDraws; ++j)
            for (size_t i = 0; i < base.size(); ++i)
                r.add(base.s[i], base.t[i], base.dsdx[i], base.dtdx[i], base.dsdy[i], base.dtdy[i]);
        const size_t m = base.size();
        uint64_t seed = 99;
        for (Filter f : kDrawnFilters)
            for (Wrap w : kAllWraps) {
                CAPTURE(std::string(filter_name(f)));
                CAPTURE(std::string(wrap_name(w)));
                CAPTURE(tex->width());
                TextureOpt opt;
                opt.filter = f;
                opt.swrap = opt.twrap = w;
                opt.anisotropic = 8.0f;
                const std::vector<float> d =
                    run(*tex, opt, r, nc, StochasticOpt{1, ++seed, nullptr}, Isa::Auto, 0);
                double chi2 = 0;
                int dof = 0;
                for (size_t i = 0; i < m; ++i) {
                    std::vector<float> exact(nc);
                    sample_reference(*tex, opt, base.s[i], base.t[i], base.dsdx[i], base.dtdx[i],
                                     base.dsdy[i], base.dtdy[i], exact.data());
                    for (int c = 0; c < nc; ++c) {
                        double sum = 0, sum2 = 0;
                        for (int j = 0; j < kDraws; ++j) {
                            const double v = d[size_t(c) * r.size() + size_t(j) * m + i];
                            sum += v, sum2 += v * v;
                        }
                        const double mean = sum / kDraws;
                        const double var = std::max(0.0, sum2 / kDraws - mean * mean);
                        const double se = std::sqrt(var / (kDraws - 1));
                        CAPTURE(i);
                        CAPTURE(c);
                        CAPTURE(mean);
                        CAPTURE(exact[c]);
                        if (se < 1e-7) {
                            // Every draw gave one value: texels of total weight q never came
                            // up, which K draws allow with chance (1 - q)^K, so q < 10 / K
                            // (e^-10) and the mean is off by at most q times the texels'
                            // range (2: alternating columns are +-1).
                            CHECK(std::abs(mean - exact[c]) < 2e-5 + 2.0 * 10.0 / kDraws);
                            continue;
                        }
                        const double z = (mean - exact[c]) / se;
                        CHECK(std::abs(z) < 5.5);
                        // The channels share their draws: only channel 0 in the sum.
                        if (c == 0) chi2 += z * z, ++dof;
                    }
                }
                // chi-square(dof): mean dof, sd sqrt(2 dof).
                CHECK(chi2 < dof + 5 * std::sqrt(2.0 * dof) + 5);
            }
    }
}

// Each texel of a small pyramid holds its own id; the exact filter's weight of a texel is
// the filter on the pyramid that is 1 at that texel and 0 elsewhere. The ids drawn for a
// request must follow those weights (chi-square; black wrap's outside weight is id 0).
TEST_CASE("stochastic: drawn texels follow the exact filter's weights (chi-square)") {
    const int w0 = 13, h0 = 11;
    std::vector<Image> levels;
    for (int w = w0, h = h0;; w = std::max(1, w / 2), h = std::max(1, h / 2)) {
        levels.emplace_back(w, h, 1);
        if (w == 1 && h == 1) break;
    }
    std::vector<std::pair<int, int>> ids;  // id - 1 -> (level, texel index)
    for (int l = 0; l < int(levels.size()); ++l)
        for (int i = 0; i < levels[l].width * levels[l].height; ++i) {
            ids.push_back({l, i});
            levels[l].texels[i] = float(ids.size());
        }
    const MipPyramid id_tex = MipPyramid::from_levels(levels);
    REQUIRE(id_tex.nlevels() == int(levels.size()));
    Requests base;
    base.add(0.43f, 0.61f, 0, 0, 0, 0);                          // magnified
    base.add(0.02f, 0.97f, 0.9f / w0, 0.1f / w0, 0, 1.1f / h0);  // at the corner, level blend
    base.add(0.5f, 0.5f, 2.6f / w0, 1.3f / h0, -0.9f / w0, 1.9f / h0);
    base.add(0.3f, 0.05f, 6.0f / w0, 3.0f / h0, -0.3f / w0, 0.6f / h0);  // 8:1, rotated
    base.add(0.9f, 0.4f, 12.0f / w0, 0.0f, 0.0f, 1.5f / h0);
    const int kDraws = test::full_size() ? 40000 : 6000;
    const size_t m = base.size();
    Requests r;
    for (int j = 0; j < kDraws; ++j)
        for (size_t i = 0; i < m; ++i)
            r.add(base.s[i], base.t[i], base.dsdx[i], base.dtdx[i], base.dsdy[i], base.dtdy[i]);
    for (Filter f : kDrawnFilters)
        for (Wrap w : kAllWraps) {
            CAPTURE(std::string(filter_name(f)));
            CAPTURE(std::string(wrap_name(w)));
            TextureOpt opt;
            opt.filter = f;
            opt.swrap = opt.twrap = w;
            // The exact weights: one one-hot pyramid per texel.
            std::vector<std::vector<double>> weight(m, std::vector<double>(ids.size() + 1, 0.0));
            for (size_t k = 0; k < ids.size(); ++k) {
                std::vector<Image> hot = levels;
                for (Image& l : hot) std::fill(l.texels.begin(), l.texels.end(), 0.0f);
                hot[ids[k].first].texels[ids[k].second] = 1.0f;
                const MipPyramid p = MipPyramid::from_levels(hot);
                for (size_t i = 0; i < m; ++i) {
                    float v;
                    sample_reference(p, opt, base.s[i], base.t[i], base.dsdx[i], base.dtdx[i],
                                     base.dsdy[i], base.dtdy[i], &v);
                    weight[i][k + 1] = v;
                }
            }
            for (size_t i = 0; i < m; ++i) {
                double inside = 0;
                for (size_t k = 1; k <= ids.size(); ++k) inside += weight[i][k];
                weight[i][0] = std::max(0.0, 1.0 - inside);  // outside a black edge
            }
            const std::vector<float> d =
                run(id_tex, opt, r, 1, StochasticOpt{1, 5, nullptr}, Isa::Auto, 0);
            for (size_t i = 0; i < m; ++i) {
                CAPTURE(i);
                std::vector<double> count(ids.size() + 1, 0.0);
                bool valid = true;
                for (int j = 0; j < kDraws; ++j) {
                    const float v = d[size_t(j) * m + i];
                    const size_t id = size_t(v);
                    valid = valid && float(id) == v && id <= ids.size() && weight[i][id] > 0;
                    if (id <= ids.size()) count[id] += 1;
                }
                CHECK(valid);  // only texels of positive weight are drawn
                // Bins of expected count >= 5; the rest pooled into one bin.
                double chi2 = 0, pooled_e = 0, pooled_o = 0;
                int bins = 0;
                for (size_t k = 0; k <= ids.size(); ++k) {
                    const double e = weight[i][k] * kDraws;
                    if (e >= 5) {
                        chi2 += (count[k] - e) * (count[k] - e) / e, ++bins;
                    } else {
                        pooled_e += e, pooled_o += count[k];
                    }
                }
                if (pooled_e >= 1)
                    chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e, ++bins;
                const int dof = std::max(1, bins - 1);
                CAPTURE(bins);
                CHECK(chi2 < dof + 5 * std::sqrt(2.0 * dof) + 10);
            }
        }
}

TEST_CASE("stochastic: CLI sample --stochastic K --seed S is sample_stochastic's mean of K draws") {
    namespace fs = std::filesystem;
    const std::string tex_path = test::tmp_path("stoch_cli_tex.exr");
    const std::string req_path = test::tmp_path("stoch_cli_req.exr");
    const std::string out_path = test::tmp_path("stoch_cli_out.exr");
    const std::string log_path = test::tmp_path("stoch_cli_log.txt");
    write_image(tex_path, test::random_image(40, 24, 4, 12));
    const Requests r = random_requests(29 * 17, 40, 13);
    RequestArrays req;
    req.width = 29, req.height = 17;
    req.s = r.s, req.t = r.t, req.dsdx = r.dsdx, req.dtdx = r.dtdx, req.dsdy = r.dsdy,
    req.dtdy = r.dtdy;
    req.hit.assign(r.size(), 1);
    write_request_file(req_path, req);
    fs::remove(out_path);
    const std::string cmd = test::q(BATCHTEX_CLI) + " sample " + test::q(tex_path) + " " +
                            test::q(req_path) + " -o " + test::q(out_path) +
                            " --filter aniso --wrap mirror --stochastic 4 --seed 77 >" +
                            test::q(log_path) + " 2>&1";
    REQUIRE_MESSAGE(test::run(cmd) == 0, cmd << "\n" << test::read_text(log_path));
    CHECK(test::contains(test::read_text(log_path), "stochastic: 4 draws per request, seed 77"));

    const MipPyramid tex = load_texture(tex_path);
    TextureOpt opt;
    opt.filter = Filter::Aniso;
    opt.swrap = opt.twrap = Wrap::Mirror;
    const std::vector<float> want = run(tex, opt, r, 4, StochasticOpt{4, 77, nullptr}, Isa::Auto);
    const Image out = load_image(out_path);
    REQUIRE(out.width == 29);
    REQUIRE(out.height == 17);
    REQUIRE(out.nchannels == 4);
    size_t bad = 0;
    for (size_t i = 0; i < r.size(); ++i)
        for (int c = 0; c < 4; ++c) bad += out.texels[i * 4 + c] != want[c * r.size() + i];
    CHECK(bad == 0);

    // Bad values name the option.
    const std::string bad_cmd = test::q(BATCHTEX_CLI) + " sample " + test::q(tex_path) + " " +
                                test::q(req_path) + " -o " + test::q(out_path) +
                                " --stochastic 0 >" + test::q(log_path) + " 2>&1";
    CHECK(test::run(bad_cmd) != 0);
    CHECK(test::contains(test::read_text(log_path), "--stochastic"));
}

TEST_CASE("stochastic: scene files take runs' stochastic K and a shading, and refuse bad ones") {
    const SceneDesc sc = parse_scene(R"({
      "geometry": {"type": "infinite_plane"}, "texture": {"type": "checker", "size": 64},
      "shading": {"type": "power", "exponent": 8},
      "runs": ["ewa", {"filter": "trilinear", "stochastic": 4}]})",
                                     "s.json");
    REQUIRE(sc.runs.size() == 2);
    CHECK(sc.runs[0].stochastic == 0);
    CHECK(sc.runs[1].stochastic == 4);
    CHECK(sc.runs[1].label() == "stochastic trilinear, 4 spp");
    CHECK(test::contains(sc.runs[1].settings(), "stochastic=4"));
    REQUIRE(sc.shading);
    CHECK((*sc.shading)(0.5f) == doctest::Approx(std::pow(0.5, 8)));
    CHECK(sc.key() != parse_scene(R"({"geometry": {"type": "infinite_plane"},
      "texture": {"type": "checker", "size": 64}})",
                                  "s.json")
                          .key());  // the truth of a shaded scene is another truth
    ShadingDesc threshold;
    CHECK(threshold(0.51f) == 1.0f);
    CHECK(threshold(0.5f) == 0.0f);
    auto error = [](const char* text) {
        return test::error_of([&] { parse_scene(text, "bad.json"); });
    };
    const std::string e1 = error(R"({"geometry": {"type": "infinite_plane"},
      "texture": {"type": "checker"}, "runs": [{"filter": "bicubic", "stochastic": 2}]})");
    CHECK_MESSAGE(test::contains(e1, "runs[0].stochastic"), e1);
    CHECK_MESSAGE(test::contains(e1, "bicubic"), e1);
    const std::string e2 = error(R"({"geometry": {"type": "infinite_plane"},
      "texture": {"type": "checker"}, "runs": [{"filter": "ewa", "stochastic": 0}]})");
    CHECK_MESSAGE(test::contains(e2, "out of range"), e2);
    const std::string e3 = error(R"({"geometry": {"type": "infinite_plane"},
      "texture": {"type": "checker"}, "shading": {"type": "gamma"}})");
    CHECK_MESSAGE(test::contains(e3, "'gamma' is not a shading type"), e3);
}

// The claim of the shaded scene, on a small one: shading the exactly filtered texture keeps
// its error as time goes on, stochastic filtering then shading each draw converges below it;
// the variance falls as 1 / K.
TEST_CASE("stochastic: filtering after shading beats shading the filtered texture") {
    SceneDesc d = parse_scene(R"({
      "image": {"width": 96, "height": 60},
      "geometry": {"type": "infinite_plane", "magnification": 0.5},
      "texture": {"type": "noise", "size": 128, "band": [2, 16], "waves": 24, "seed": 4},
      "shading": {"type": "threshold", "level": 0.5},
      "truth": {"samples": 64}, "timing": {"repeat": 1},
      "runs": ["aniso", {"filter": "aniso", "stochastic": 4},
               {"filter": "aniso", "stochastic": 16}, {"filter": "aniso", "stochastic": 64}]})",
                              "shaded.json");
    SceneRecord rec;
    const PreparedScene sc(d, rec);
    const Image truth = scene_truth(sc, "", false, rec);
    std::vector<RowResult> rows;
    for (const RunSpec& run : d.runs) rows.push_back(run_batchtex(sc, truth, run, 1, false, rec));
    CHECK(rows[0].variance < 0);  // deterministic
    CHECK(rows[0].stochastic == 0);
    CHECK(rows[3].stochastic == 64);
    for (size_t i = 1; i < rows.size(); ++i) CHECK(rows[i].variance > 0);
    const double ratio = rows[1].variance / rows[2].variance;  // K 4 -> 16: 4x
    CHECK(ratio > 2.5);
    CHECK(ratio < 6.0);
    MESSAGE("exact " << rows[0].error.all.rmse << ", stochastic 4/16/64 spp "
                     << rows[1].error.all.rmse << " " << rows[2].error.all.rmse << " "
                     << rows[3].error.all.rmse);
    CHECK(rows[2].error.all.rmse < rows[1].error.all.rmse);
    CHECK(rows[3].error.all.rmse < rows[2].error.all.rmse);
    CHECK(rows[3].error.all.rmse < 0.7 * rows[0].error.all.rmse);
    // They converge to the exact filter of the shaded pyramid: RMSE^2 = limit^2 + variance
    // (the draws' error is independent of the limit's).
    const RowResult limit = run_shaded_limit(sc, truth, d.runs[1], 1, false, rec);
    CHECK(limit.limit);
    CHECK(limit.label == "limit aniso");
    for (size_t i = 1; i < rows.size(); ++i) {
        const double want = limit.error.all.rmse * limit.error.all.rmse + rows[i].variance;
        const double got = rows[i].error.all.rmse * rows[i].error.all.rmse;
        CAPTURE(i);
        CHECK(got == doctest::Approx(want).epsilon(0.1));
    }
}

TEST_CASE("stochastic: batchtex report writes the variance column and the convergence plot data") {
    const std::string dir = std::string(BATCHTEX_TEST_TMP) + "/stochastic_report";
    ::mkdir(dir.c_str(), 0755);
    const std::string scene = dir + "/tiny.json";
    {
        std::ofstream f(scene);
        f << R"({"image": {"width": 48, "height": 32},
          "geometry": {"type": "infinite_plane", "magnification": 2},
          "texture": {"type": "checker", "size": 64, "checks": 8},
          "truth": {"samples": 8}, "timing": {"repeat": 1},
          "runs": ["bilinear", {"filter": "bilinear", "stochastic": 1},
                   {"filter": "bilinear", "stochastic": 4}]})";
    }
    const std::string out = dir + "/out";
    const std::string cmd = test::q(BATCHTEX_CLI) + " report " + test::q(scene) + " -o " +
                            test::q(out) + " -q > " + test::q(dir + "/stdout.txt") + " 2>&1";
    REQUIRE_MESSAGE(test::run(cmd) == 0, test::read_text(dir + "/stdout.txt"));
    const std::string csv = test::read_text(out + "/report.csv");
    const std::string header = csv.substr(0, csv.find('\n'));
    CHECK(test::contains(header, ",variance"));
    CHECK(test::contains(csv, "stochastic bilinear, 4 spp"));
    const std::string dat = test::read_text(out + "/convergence.dat");
    CHECK(test::contains(dat, "# stochastic bilinear"));
    CHECK(test::contains(dat, "\"4 spp\""));
    CHECK(test::contains(dat, "# exact bilinear"));
    CHECK(test::contains(test::read_text(out + "/convergence.gp"), "convergence.png"));
}
