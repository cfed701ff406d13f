// Every SIMD ISA the machine has against the scalar reference, filter by filter.
//
// Tolerances. The footprint decisions (level, blend weight, probe count, texel range)
// come from one generic source and agree bit for bit. What differs is the arithmetic of
// the texel sums: FMA in the kernels, and for ewa float sums and xsimd's exp against the
// reference's double sums and std::exp. Hence:
//   point                      : bit-exact
//   bilinear, bicubic, trilinear, aniso : |simd - ref| <= 4e-6 * (1 + |ref|)
//   ewa                        : |simd - ref| <= 2e-5 * (1 + |ref|)
// for texels in [0, 1].
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numeric>
#include <set>

#include <doctest/doctest.h>

#include "kernels/kernels.h"
#include "plan/batch_order.h"
#include "plan/planner.h"
#include "reference/reference.h"
#include "sample_range.h"
#include "test_util.h"

using namespace batchtex;

namespace {

using test::Requests;

// Every footprint class: magnified, isotropic, anisotropic up to 1e3:1, at any angle; a few
// exact zeros; coordinates inside and well outside [0, 1].
Requests random_requests(size_t n, uint64_t seed) {
    test::Rng rng(seed);
    Requests r;
    r.resize(n);
    for (size_t i = 0; i < n; ++i) {
        r.s[i] = float(rng.uniform(-2, 3));
        r.t[i] = float(rng.uniform(-2, 3));
        const test::Footprint4 f = test::random_footprint(rng, 1e-5, 3.0, 1e3);
        float d[4] = {f.dsdx, f.dtdx, f.dsdy, f.dtdy};
        if (rng.uniform() < 0.02) d[0] = d[1] = d[2] = d[3] = 0;
        for (int k = 0; k < 4; ++k) r.d(k)[i] = d[k];
    }
    return r;
}

std::vector<float> run(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                       Isa isa, int nc, bool gather = false, int threads = 1) {
    std::vector<float> out(size_t(nc) * req.n);
    SampleConfig cfg;
    cfg.threads = threads;
    cfg.isa = isa;
    cfg.hw_gather = gather;
    sample(tex, opt, req, nc, out.data(), cfg);
    return out;
}

// Largest |a - b| / (1 + |b|), and where (NaN anywhere counts as infinite unless both are).
struct Diff {
    double worst = 0;
    size_t at = 0;
};
Diff compare(const std::vector<float>& a, const std::vector<float>& b) {
    Diff d;
    for (size_t i = 0; i < a.size(); ++i) {
        if (std::isnan(a[i]) && std::isnan(b[i])) continue;
        double e = std::abs(double(a[i]) - b[i]) / (1.0 + std::abs(double(b[i])));
        if (!(e == e)) e = std::numeric_limits<double>::infinity();
        if (e > d.worst) d.worst = e, d.at = i;
    }
    return d;
}

std::vector<Isa> simd_isas() {
    std::vector<Isa> v;
    for (Isa i : supported_isas())
        if (i != Isa::Scalar) v.push_back(i);
    return v;
}

}  // namespace

TEST_CASE("kernels: every ISA matches the scalar reference, every filter and wrap") {
    const MipPyramid tex(test::random_image(160, 96, 4, 1));
    const MipPyramid tex3(test::random_image(75, 37, 3, 2));  // odd sizes, 3 channels
    const Requests req = random_requests(6000, 3);
    for (Isa isa : simd_isas())
        for (Filter f : kAllFilters)
            for (Wrap w : kAllWraps) {
                const std::string iname = isa_name(isa), fname = filter_name(f),
                                  wname = wrap_name(w);
                INFO(iname);
                INFO(fname);
                INFO(wname);
                TextureOpt opt;
                opt.filter = f;
                opt.swrap = w;
                opt.twrap = w == Wrap::Black ? Wrap::Mirror : w;  // and one mixed pair
                for (const MipPyramid* t : {&tex, &tex3}) {
                    const int nc = t->nchannels();
                    const Diff d = compare(run(*t, opt, req.view(), isa, nc),
                                           run(*t, opt, req.view(), Isa::Scalar, nc));
                    const size_t i = d.at % req.s.size();
                    INFO("request " << i << ": s " << req.s[i] << " t " << req.t[i] << " d "
                                    << req.d(0)[i] << " " << req.d(1)[i] << " " << req.d(2)[i]
                                    << " " << req.d(3)[i]);
                    CHECK(d.worst <= test::kernel_tolerance(f));
                }
            }
}

TEST_CASE("kernels: point and bicubic prefetching on a large texture match the reference") {
    // Point and bicubic prefetch the rows of the block eight ahead when the texture has
    // 4 MiB or more and the requests are incoherent (filters-inl.h, prefetch_pays): a
    // 1100 x 1000 RGBA texture (17.6 MB as float, 5.9 MB as uint8), linear and tiled, and
    // random requests far apart, with a tail. Under ASan this also checks that the requests
    // read ahead stay inside the arrays.
    const Image img = test::random_image(1100, 1000, 4, 41);
    const MipPyramid flt(img), u8(img, TexelFormat::UInt8);
    const MipPyramid tiled = flt.tiled();
    const Requests req = random_requests(3001, 42);
    for (Isa isa : simd_isas())
        for (Filter f : {Filter::Point, Filter::Bicubic})
            for (const MipPyramid* t : {&flt, &u8, &tiled})
                for (Wrap w : {Wrap::Periodic, Wrap::Clamp}) {
                    INFO(isa_name(isa) << " " << filter_name(f) << " " << wrap_name(w) << " "
                                       << texel_format_name(t->format())
                                       << (t->layout() == TexelLayout::Tiled ? " tiled" : ""));
                    TextureOpt opt;
                    opt.filter = f;
                    opt.swrap = opt.twrap = w;
                    const Diff d = compare(run(*t, opt, req.view(), isa, 4),
                                           run(*t, opt, req.view(), Isa::Scalar, 4));
                    CHECK(d.worst <= test::kernel_tolerance(f));
                }
}

TEST_CASE("kernels: sizes 1, 7, W-1, W+1, 1023, 100000 and channel counts agree") {
    const MipPyramid tex(test::random_image(64, 64, 2, 4));
    const Requests req = random_requests(100000, 5);
    // Bilinear and trilinear run groups of two blocks, then single blocks, then a padded
    // tail: 12 to 49 take each mix of the three on every width (W = 4, 8, 16).
    for (Isa isa : simd_isas())
        for (Filter f :
             {Filter::Point, Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA})
            for (size_t n : {size_t(1), size_t(7), size_t(3), size_t(5), size_t(9), size_t(15),
                             size_t(17), size_t(12), size_t(24), size_t(40), size_t(31), size_t(33),
                             size_t(47), size_t(48), size_t(49), size_t(1023), size_t(100000)}) {
                if (f == Filter::EWA && n == 100000) continue;  // the reference takes a while
                const std::string iname = isa_name(isa), fname = filter_name(f);
                INFO(iname);
                INFO(fname);
                CAPTURE(n);
                TextureOpt opt;
                opt.filter = f;
                opt.fill = 0.125f;
                SampleRequests v = req.view();
                v.n = n;
                for (int nc : {1, 2, 5}) {  // fewer, equal, more channels than the texture
                    CAPTURE(nc);
                    const auto simd = run(tex, opt, v, isa, nc);
                    const auto ref = run(tex, opt, v, Isa::Scalar, nc);
                    CHECK(compare(simd, ref).worst <= test::kernel_tolerance(f));
                    if (nc == 5)
                        for (size_t i = 2 * n; i < 5 * n; ++i) REQUIRE(simd[i] == 0.125f);
                }
            }
}

TEST_CASE("kernels: hard inputs give the reference's documented result on every ISA") {
    const float kInf = std::numeric_limits<float>::infinity(), kNaN = std::nanf("");
    const MipPyramid tex(test::random_image(32, 16, 3, 6));
    const MipPyramid one(test::random_image(1, 1, 3, 7));
    const MipPyramid row(test::random_image(17, 1, 3, 8));
    Requests r;
    auto add = [&](float s, float t, float a, float b, float c, float d) {
        r.add(s, t, a, b, c, d);
    };
    for (float bad : {kNaN, kInf, -kInf}) {
        add(bad, 0.5f, 0.01f, 0, 0, 0.01f);
        add(0.5f, bad, 0.01f, 0, 0, 0.01f);
        for (int k = 0; k < 4; ++k) {
            float d[4] = {0.01f, 0.002f, -0.001f, 0.02f};
            d[k] = bad;
            add(0.3f, 0.6f, d[0], d[1], d[2], d[3]);
        }
    }
    add(0.3f, 0.6f, 0, 0, 0, 0);                       // zero Jacobian
    add(0.3f, 0.6f, 0.01f, 0.01f, 0.02f, 0.02f);       // rank 1
    add(0.3f, 0.6f, 0.1f, 0, 0, 1e-7f);                // eccentricity 1e6
    add(0.3f, 0.6f, 0.07f, 0.07f, -0.7e-7f, 0.7e-7f);  // diagonal, 1e6
    add(0.3f, 0.6f, 1e-30f, 0, 0, 1e-30f);             // tiny
    add(0.3f, 0.6f, 1e30f, 0, 0, 1e30f);               // huge
    add(0.3f, 0.6f, 1e-42f, 1e-42f, 1e-42f, 1e-42f);   // denormal
    add(0.3f, 0.6f, -0.01f, 0.003f, 0.002f, 0.01f);    // negative determinant
    for (float big : {1e7f, -1e7f, 3e9f, -3e9f, 1e30f}) add(big, 0.25f, 0.01f, 0, 0, 0.01f);
    add((31 + 0.5f) / 32, (15 + 0.5f) / 16, 0, 0, 0, 0);  // last texel
    add(0.0f, 0.0f, 0.03125f, 0, 0, 0.0625f);             // texel corner, level boundary
    for (Isa isa : simd_isas())
        for (Filter f : kAllFilters)
            for (Wrap w : kAllWraps)
                for (const MipPyramid* t : {&tex, &one, &row}) {
                    const std::string iname = isa_name(isa), fname = filter_name(f),
                                      wname = wrap_name(w);
                    INFO(iname);
                    INFO(fname);
                    INFO(wname);
                    TextureOpt opt;
                    opt.filter = f;
                    opt.swrap = opt.twrap = w;
                    opt.fill = -1;
                    const auto simd = run(*t, opt, r.view(), isa, 3);
                    const auto ref = run(*t, opt, r.view(), Isa::Scalar, 3);
                    const Diff d = compare(simd, ref);
                    CAPTURE(d.at % r.s.size());
                    CHECK(d.worst <= test::kernel_tolerance(f));
                    for (float v : simd) CHECK(std::isfinite(v));
                }
}

TEST_CASE("kernels: hardware gathers give the same bits as loads") {
    const MipPyramid tex(test::random_image(100, 60, 4, 9));
    const Requests req = random_requests(3000, 10);
    for (Isa isa : simd_isas())
        for (Filter f : kAllFilters) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname);
            INFO(fname);
            TextureOpt opt;
            opt.filter = f;
            CHECK(run(tex, opt, req.view(), isa, 4, true) ==
                  run(tex, opt, req.view(), isa, 4, false));
        }
}

TEST_CASE("kernels: results do not depend on thread count") {
    const MipPyramid tex(test::random_image(128, 128, 4, 11));
    const Requests req = random_requests(50000, 12);
    for (Isa isa : simd_isas())
        for (Filter f : {Filter::Bilinear, Filter::Aniso, Filter::EWA}) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname);
            INFO(fname);
            TextureOpt opt;
            opt.filter = f;
            const auto one = run(tex, opt, req.view(), isa, 4, false, 1);
            CHECK(one == run(tex, opt, req.view(), isa, 4, false, 2));
            CHECK(one == run(tex, opt, req.view(), isa, 4, false, 0));
        }
}

TEST_CASE("kernels: a list of ranges gives each request the bits one range gives it") {
    // The kernels run a list of ranges in one call (a texture set's runs): the requests a
    // range leaves over after its whole blocks join the next ranges'. Ranges of 0 to 200
    // requests (every mix of groups, single blocks and left-over lanes on every width), out
    // of order, some requests in none (their results must stay as they were), against each
    // range run alone, every filter with the plan off and at its default; aniso and ewa also
    // with it forced on, and on coherent requests (the default's one probe over the ranges
    // says run in place, as random footprints do not).
    const MipPyramid tex(test::random_image(67, 45, 4, 17));
    const size_t n = 6000;
    const Requests random = random_requests(n, 18);
    Requests coherent;  // a screen's rows: neighbouring requests alike
    for (size_t i = 0; i < n; ++i) {
        const float x = float(i % 100), y = float(i / 100);
        coherent.add(0.01f * x + 0.003f * y, 0.02f * y, 0.03f, 0.004f, -0.002f, 0.01f);
    }
    test::Rng rng(19);
    std::vector<detail::RequestRange> ranges;
    for (size_t b = 0; b < n;) {
        const size_t len =
            rng.uniform() < 0.3 ? size_t(rng.uniform() * 20) : size_t(rng.uniform() * 200);
        const size_t e = std::min(n, b + len);
        if (rng.uniform() < 0.9) ranges.push_back({b, e});  // else a gap
        b = e + (rng.uniform() < 0.2 ? 1 : 0);
    }
    for (size_t k = ranges.size() - 1; k > 0; --k)
        std::swap(ranges[k], ranges[size_t(rng.uniform() * double(k + 1))]);
    size_t covered = 0;
    for (const detail::RequestRange& r : ranges) covered += r.end - r.begin;
    constexpr int kChannels = 5;  // one past the texture's: fill
    const float kUntouched = -7.0f;
    using Plan = SampleConfig::Plan;
    const Requests* const batches[] = {&random, &coherent};
    std::vector<Isa> isas = simd_isas();
    isas.push_back(Isa::Scalar);
    for (Isa isa : isas)
        for (Filter f : kAllFilters)
            for (Plan plan : {Plan::Off, Plan::Auto, Plan::On})
                for (const Requests* req : batches)
                    for (bool derivs : {false, true}) {
                        const bool planned = f == Filter::Aniso || f == Filter::EWA;
                        if ((plan == Plan::On || req == &coherent) && !planned) continue;
                        INFO(isa_name(isa) << " " << filter_name(f) << (derivs ? " derivs" : "")
                                           << (req == &coherent ? " coherent" : " random")
                                           << " plan " << int(plan));
                        TextureOpt opt;
                        opt.filter = f;
                        opt.fill = 0.375f;
                        SampleConfig config = test::config_for(isa);
                        config.plan = plan;
                        const detail::RangeSampler sampler(tex, opt, kChannels, config);
                        // The list's results at a wider stride than the batch's: channel c
                        // of request i at c * stride + i, in every path.
                        const size_t values = kChannels * n, stride = n + 37;
                        const int planes = derivs ? 3 : 1;
                        std::vector<float> list(planes * kChannels * stride, kUntouched);
                        std::vector<float> alone(planes * values, kUntouched);
                        auto plane = [&](std::vector<float>& v, int k) {
                            return derivs ? v.data() + k * (v.size() / 3) : nullptr;
                        };
                        sampler.run_ranges(req->view(), ranges.data(), ranges.size(), list.data(),
                                           stride, plane(list, 1), plane(list, 2));
                        for (const detail::RequestRange& r : ranges)
                            sampler.run(req->view(), r.begin, r.end, alone.data(), n,
                                        plane(alone, 1), plane(alone, 2));
                        size_t differ = 0, touched = 0;
                        for (size_t p = 0; p < size_t(planes) * kChannels; ++p)
                            for (size_t i = 0; i < n; ++i)
                                differ += std::memcmp(&list[p * stride + i], &alone[p * n + i],
                                                      sizeof(float)) != 0;
                        CHECK(differ == 0);
                        // Requests in no range: untouched in every plane (results and
                        // derivatives are never -7 here: texels in [0, 1), derivatives of a
                        // few texels' differences).
                        for (size_t i = 0; i < list.size(); ++i) touched += list[i] != kUntouched;
                        CHECK(touched == size_t(planes) * kChannels * covered);
                    }
    // A planned chunk whose first blocks are divergent (the probe says sort) but which is
    // coherent as a whole (then it runs in place), at a wider stride than the batch's:
    // sample()'s results at their places.
    Requests mixed = coherent;
    for (size_t i = 0; i < 200; ++i)
        for (int k = 0; k < 4; ++k) mixed.d(k)[i] = random.d(k)[i];
    for (Isa isa : isas)
        for (Filter f : {Filter::Aniso, Filter::EWA}) {
            INFO(isa_name(isa) << " " << filter_name(f) << " mixed");
            TextureOpt opt;
            opt.filter = f;
            const SampleConfig config = test::config_for(isa);
            const size_t stride = n + 37;
            std::vector<float> wide(4 * stride, kUntouched), want(4 * n);
            detail::RangeSampler(tex, opt, 4, config).run(mixed.view(), 0, n, wide.data(), stride);
            sample(tex, opt, mixed.view(), 4, want.data(), config);
            size_t differ = 0;
            for (size_t c = 0; c < 4; ++c)
                for (size_t i = 0; i < n; ++i)
                    differ += std::memcmp(&wide[c * stride + i], &want[c * n + i], 4) != 0;
            CHECK(differ == 0);
        }
    // A reversed range, or one past the batch, is an error.
    const TextureOpt opt;
    const detail::RangeSampler sampler(tex, opt, 4, test::config_for(Isa::Scalar));
    std::vector<float> out(4 * n);
    const detail::RequestRange reversed{10, 5}, past{n - 1, n + 1};
    CHECK_THROWS_AS(sampler.run_ranges(random.view(), &reversed, 1, out.data(), n), Error);
    CHECK_THROWS_AS(sampler.run_ranges(random.view(), &past, 1, out.data(), n), Error);
}

TEST_CASE("isa: the forced ISA is the one that runs, and detection matches /proc/cpuinfo" *
          doctest::test_suite("isa")) {
    const MipPyramid tex(test::random_image(4, 4, 1, 1));
    for (Isa isa : supported_isas()) CHECK(resolved_isa(tex, SampleConfig{0, isa}) == isa);
    CHECK(resolved_isa(tex, SampleConfig{}) == active_isa());
    if (const char* env = std::getenv("BATCHTEX_ISA")) {
        const std::string name = env;
        INFO("BATCHTEX_ISA=" << name);
        const Isa forced = parse_isa(name);
        if (int(forced) <= int(detected_isa())) CHECK(active_isa() == forced);
    } else {
        CHECK(active_isa() == detected_isa());
    }
    // Above what the CPU has is an error, not a silent fallback.
    if (detected_isa() != Isa::AVX512) {
        CHECK_THROWS_AS(
            sample(tex, TextureOpt{}, SampleRequests{}, 1, nullptr, SampleConfig{0, Isa::AVX512}),
            Error);
    }
    std::FILE* f = std::fopen("/proc/cpuinfo", "r");
    if (f) {
        std::string flags;
        char line[4096];
        while (std::fgets(line, sizeof line, f))
            if (std::string(line).rfind("flags", 0) == 0) {
                flags = line;
                break;
            }
        std::fclose(f);
        auto has = [&](const char* flag) {
            return flags.find(std::string(" ") + flag) != std::string::npos;
        };
        const bool avx512 = has("avx512f") && has("avx512bw") && has("avx512dq") &&
                            has("avx512vl") && has("avx512cd");
        // cmake/isas.cmake's features, in /proc/cpuinfo's names (bmi is bmi1 there).
        const bool avx2 = has("avx2") && has("fma") && has("bmi1") && has("bmi2");
        const bool sse4 = has("sse4_2") && has("popcnt");
        const Isa expect = avx512 && avx2 ? Isa::AVX512
                           : avx2         ? Isa::AVX2
                           : sse4         ? Isa::SSE4
                                          : Isa::Scalar;
        CHECK(detected_isa() == expect);
    }
}

TEST_CASE("planner: sorting never changes a result, on every path") {
    const MipPyramid tex(test::random_image(128, 96, 4, 13));
    const Requests req = random_requests(20000, 14);
    std::vector<Isa> isas = supported_isas();
    for (Isa isa : isas)
        for (Filter f : kAllFilters) {
            const std::string iname = isa_name(isa), fname = filter_name(f);
            INFO(iname);
            INFO(fname);
            TextureOpt opt;
            opt.filter = f;
            std::vector<float> on(4 * req.s.size()), off(4 * req.s.size());
            SampleConfig c;
            c.isa = isa;
            c.plan = SampleConfig::Plan::On;
            sample(tex, opt, req.view(), 4, on.data(), c);
            c.plan = SampleConfig::Plan::Off;
            sample(tex, opt, req.view(), 4, off.data(), c);
            CHECK(on == off);
            c.plan = SampleConfig::Plan::On;
            c.locality = true;
            sample(tex, opt, req.view(), 4, on.data(), c);
            CHECK(on == off);
        }
}

// The largest over the smallest of each bucket's values (buckets with one value: 1).
double worst_spread(const std::vector<uint8_t>& bucket, const std::vector<double>& value) {
    std::vector<double> lo(plan::kBuckets, 1e300), hi(plan::kBuckets, 0.0);
    for (size_t i = 0; i < bucket.size(); ++i) {
        lo[bucket[i]] = std::min(lo[bucket[i]], value[i]);
        hi[bucket[i]] = std::max(hi[bucket[i]], value[i]);
    }
    double worst = 1.0;
    for (int b = 0; b < plan::kBuckets; ++b)
        if (hi[b] > 0) worst = std::max(worst, hi[b] / lo[b]);
    return worst;
}

TEST_CASE("planner: a bucket's requests do alike work (aniso probes, ewa rows and row width)") {
    // Footprints from magnified to a quarter of the texture, up to 100:1, any angle: each
    // bucket must hold requests whose work differs by at most 2x (classes are half octaves,
    // the estimate is within a few percent), so that sorted blocks waste little.
    const MipPyramid tex(test::random_image(512, 512, 1, 3));
    const Requests req = random_requests(20000, 21);
    const size_t n = req.s.size();
    std::vector<uint8_t> bucket(n);
    TextureOpt opt;
    opt.filter = Filter::Aniso;
    plan::classify(opt, tex.width(), tex.height(), tex.nlevels(), req.dsdx.data(), req.dtdx.data(),
                   req.dsdy.data(), req.dtdy.data(), n, bucket.data());
    std::vector<double> probes(n);
    for (size_t i = 0; i < n; ++i) {
        const reference::AnisoSetup a = reference::aniso_setup(
            tex, opt, {req.s[i], req.t[i], req.d(0)[i], req.d(1)[i], req.d(2)[i], req.d(3)[i]});
        probes[i] = a.lower + (a.level + 1 < tex.nlevels() ? a.upper : 0.0f);
    }
    CHECK(worst_spread(bucket, probes) <= 2.0);
    // The probe counts span 2 to 64: many buckets.
    CHECK(std::set<uint8_t>(bucket.begin(), bucket.end()).size() >= 8);

    opt.filter = Filter::EWA;
    plan::classify(opt, tex.width(), tex.height(), tex.nlevels(), req.dsdx.data(), req.dtdx.data(),
                   req.dsdy.data(), req.dtdy.data(), n, bucket.data());
    std::vector<double> rows(n), width(n);
    for (size_t i = 0; i < n; ++i) {
        const reference::EwaSetup e = reference::ewa_setup(
            tex, opt, {req.s[i], req.t[i], req.d(0)[i], req.d(1)[i], req.d(2)[i], req.d(3)[i]});
        // ewa_level's covariance on the lower level and its extents (qmax = 8).
        const double scale = std::ldexp(1.0, -e.level);
        const double cap = e.level == tex.nlevels() - 1 ? 4.0 : 128.0;
        const double a1 = std::min(e.major * scale, cap), a2 = std::min(e.minor * scale, cap);
        const double l1 = 0.25 * a1 * a1, l2 = 0.25 * a2 * a2;
        const double suu = l1 * e.du * e.du + l2 * e.dv * e.dv + 0.25;
        const double svv = l1 * e.dv * e.dv + l2 * e.du * e.du + 0.25;
        const double suv = (l1 - l2) * e.du * e.dv;
        rows[i] = 2.0 * std::sqrt(8.0 * svv) + 1.0;
        width[i] = 2.0 * std::sqrt(8.0 * (suu * svv - suv * suv) / svv) + 1.0;
    }
    CHECK(worst_spread(bucket, rows) <= 2.0);
    CHECK(worst_spread(bucket, width) <= 2.0);

    // Sorting pays for blocks that mix tall and wide ellipses of the same area (each block
    // then costs a square), not for blocks of one shape.
    const float k = 1.0f / 512;
    std::vector<float> tall_wide[4], same[4];
    for (int i = 0; i < 64; ++i) {
        const bool tall = i % 2 == 0;
        const float d[4] = {tall ? k : 16 * k, 0, 0, tall ? 16 * k : k};
        for (int c = 0; c < 4; ++c)
            tall_wide[c].push_back(d[c]), same[c].push_back(c == 0 ? k : c == 3 ? 16 * k : 0);
    }
    std::vector<uint8_t> b(64);
    plan::classify(opt, 512, 512, tex.nlevels(), tall_wide[0].data(), tall_wide[1].data(),
                   tall_wide[2].data(), tall_wide[3].data(), 64, b.data());
    CHECK(plan::sort_pays(b.data(), 64, 8));
    plan::classify(opt, 512, 512, tex.nlevels(), same[0].data(), same[1].data(), same[2].data(),
                   same[3].data(), 64, b.data());
    CHECK_FALSE(plan::sort_pays(b.data(), 64, 8));
}

TEST_CASE("planner: every ISA's buckets are classify's, bit for bit" * doctest::test_suite("isa")) {
    // Random footprints from magnified to 3 texture widths at up to 1000:1, then the hard
    // ones: zero, denormal, huge, infinite and NaN derivatives, degenerate and 1e6:1
    // ellipses. 20011 requests: a tail on every width.
    Requests req = random_requests(20011, 23);
    const float inf = std::numeric_limits<float>::infinity();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float hard[] = {0.0f, 1e-40f, -1e-30f, 1e-7f, 0.5f, -3.0f, 1e5f, 1e30f, -inf, inf, nan};
    test::Rng rng(24);
    for (size_t i = 0; i < req.s.size(); i += 7)
        for (int k = 0; k < 4; ++k)
            if (rng.uniform() < 0.5) req.d(k)[i] = hard[size_t(rng.uniform() * 11) % 11];
    const size_t n = req.s.size();
    std::vector<uint8_t> want(n), got(n);
    struct Size {
        int w, h, levels;
    };
    for (Isa isa : supported_isas()) {
        const detail::ClassifyFn fn = detail::classify_kernel_for(isa);
        if (!fn) continue;  // the scalar path classifies with plan::classify itself
        for (Filter f : {Filter::Aniso, Filter::EWA})
            for (float aniso : {1.0f, 4.0f, 16.0f, 64.0f})
                for (float bias : {-2.0f, 0.0f, 1.5f})
                    for (const Size size : {Size{512, 512, 10}, Size{300, 37, 9}, Size{1, 1, 1}}) {
                        INFO(isa_name(isa) << " " << filter_name(f) << " aniso " << aniso
                                           << " bias " << bias << " " << size.w << "x" << size.h);
                        TextureOpt opt;
                        opt.filter = f;
                        opt.anisotropic = aniso;
                        opt.lod_bias = bias;
                        REQUIRE_FALSE(plan::routes(opt));
                        plan::classify(opt, size.w, size.h, size.levels, req.dsdx.data(),
                                       req.dtdx.data(), req.dsdy.data(), req.dtdy.data(), n,
                                       want.data());
                        std::fill(got.begin(), got.end(), uint8_t(255));
                        fn(detail::classify_args(opt, size.w, size.h, size.levels, req.dsdx.data(),
                                                 req.dtdx.data(), req.dsdy.data(), req.dtdy.data(),
                                                 got.data()),
                           n);
                        size_t differ = 0;
                        for (size_t i = 0; i < n; ++i) differ += got[i] != want[i];
                        CHECK(differ == 0);
                    }
    }
}

TEST_CASE("batch sort: every ISA's keys are batch_keys', bit for bit" *
          doctest::test_suite("isa")) {
    // Random centres in many repeats and footprints up to 1000:1, then hard values in every
    // input: zero, denormal, huge, infinite, NaN. 20011 requests: a tail on every width.
    Requests req = random_requests(20011, 25);
    const float inf = std::numeric_limits<float>::infinity();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float hard[] = {0.0f, 1e-40f, -1e-30f, 1e-7f, 0.5f, -3.0f, 1e5f, 1e30f, -inf, inf, nan};
    test::Rng rng(26);
    for (size_t i = 0; i < req.s.size(); i += 5) {
        for (int k = 0; k < 4; ++k)
            if (rng.uniform() < 0.5) req.d(k)[i] = hard[size_t(rng.uniform() * 11) % 11];
        if (rng.uniform() < 0.3) req.s[i] = hard[size_t(rng.uniform() * 11) % 11];
        if (rng.uniform() < 0.3) req.t[i] = hard[size_t(rng.uniform() * 11) % 11];
    }
    const size_t n = req.s.size();
    std::vector<uint16_t> want(n), got(n);
    for (Isa isa : supported_isas()) {
        const detail::BatchKeyFn fn = detail::batch_keys_kernel_for(isa);
        if (!fn) continue;  // the scalar path takes plan::batch_keys itself
        for (float aniso : {1.0f, 16.0f, 64.0f})
            for (const int size : {2048, 300, 1}) {
                INFO(isa_name(isa) << " aniso " << aniso << " size " << size);
                TextureOpt opt;
                opt.anisotropic = aniso;
                const float k = plan::batch_key_inv_aniso2(opt);
                plan::batch_keys(size, size / 2 + 1, k, req.view(), want.data());
                std::fill(got.begin(), got.end(), uint16_t(0xffff));
                detail::BatchKeyArgs a;
                a.width0 = float(size), a.height0 = float(size / 2 + 1), a.inv_aniso2 = k;
                a.s = req.s.data(), a.t = req.t.data(), a.dsdx = req.dsdx.data();
                a.dtdx = req.dtdx.data(), a.dsdy = req.dsdy.data(), a.dtdy = req.dtdy.data();
                a.keys = got.data();
                fn(a, n);
                size_t differ = 0;
                for (size_t i = 0; i < n; ++i) differ += got[i] != want[i];
                CHECK(differ == 0);
                // Many keys: levels and cells both vary.
                CHECK(std::set<uint16_t>(want.begin(), want.end()).size() > 200);
            }
    }
}

TEST_CASE("batch sort: scatter_back writes every plane's values to their caller's places") {
    // Batches under one bucket, with a partial bucket, of two parts and a partial one (parts
    // are two buckets at least), and of many parts, 1 to 12 planes (the specialised counts
    // and the general one), one and two threads: the same as writing each value straight
    // to its place.
    test::Rng rng(27);
    for (const size_t n : {size_t(1), size_t(2047), size_t(3 * 2048 + 17), size_t(5 * 2048),
                           size_t(64 * 2048 + 2048 * 70 + 3)})
        for (const int nplanes : {1, 2, 3, 4, 5, 12}) {
            plan::SortedBatch batch;
            batch.order.resize(n);
            std::iota(batch.order.begin(), batch.order.end(), 0u);
            for (size_t j = n; j > 1; --j)
                std::swap(batch.order[j - 1], batch.order[size_t(rng.uniform() * double(j)) % j]);
            std::vector<float> from(size_t(nplanes) * n);
            for (float& v : from) v = float(rng.uniform());
            std::vector<float> want(from.size());
            for (int p = 0; p < nplanes; ++p)
                for (size_t j = 0; j < n; ++j)
                    want[size_t(p) * n + batch.order[j]] = from[size_t(p) * n + j];
            for (int threads : {1, 2}) {
                INFO("n " << n << " planes " << nplanes << " threads " << threads);
                std::vector<float> got(from.size(), -1.0f);
                std::vector<float*> to(static_cast<size_t>(nplanes));
                for (int p = 0; p < nplanes; ++p) to[size_t(p)] = got.data() + size_t(p) * n;
                plan::scatter_back(batch, from.data(), nplanes, to.data(), threads);
                CHECK(std::memcmp(got.data(), want.data(), got.size() * sizeof(float)) == 0);
            }
        }
}

TEST_CASE("batch sort: sorting the whole batch never changes a result, on every path") {
    // Npot noise, every wrap pair, non-finite and far centres among the requests, one and
    // two threads: the sorted path's results equal the caller-order ones bit for bit.
    const MipPyramid tex(test::random_image(75, 41, 4, 21));
    Requests req = random_requests(6000, 22);
    const float inf = std::numeric_limits<float>::infinity();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (size_t i = 0; i < 6000; i += 97) req.s[i] = i % 2 ? nan : inf;
    for (size_t i = 5; i < 6000; i += 89) req.t[i] = i % 2 ? 1e9f : -3e7f;
    const size_t n = req.s.size();
    for (Isa isa : supported_isas())
        for (Filter f : kAllFilters) {
            INFO(isa_name(isa) << " " << filter_name(f));
            TextureOpt opt;
            opt.filter = f;
            opt.swrap = kAllWraps[size_t(f) % 4];
            opt.twrap = kAllWraps[(size_t(f) + 1) % 4];
            opt.fill = -7.0f;
            SampleConfig c;
            c.isa = isa;
            c.batch_sort = SampleConfig::Plan::Off;
            // Results and their derivatives (12 channels: result, d/ds, d/dt).
            std::vector<float> off(12 * n), on(12 * n);
            auto run = [&](std::vector<float>& out) {
                sample(tex, opt, req.view(), 4, out.data(), out.data() + 4 * n, out.data() + 8 * n,
                       c);
            };
            run(off);
            for (int threads : {1, 2}) {
                c.threads = threads;
                c.batch_sort = SampleConfig::Plan::On;
                std::fill(on.begin(), on.end(), 0.0f);
                run(on);
                CHECK(std::memcmp(on.data(), off.data(), on.size() * sizeof(float)) == 0);
                sample(tex, opt, req.view(), 4, on.data(), c);  // without derivatives
                CHECK(std::memcmp(on.data(), off.data(), 4 * n * sizeof(float)) == 0);
            }
        }
}

TEST_CASE("batch sort: auto sorts large incoherent aniso and ewa batches on large textures only") {
    const MipPyramid big(test::random_image(1536, 1024, 4, 23));  // 24 MiB level 0
    const MipPyramid small(test::random_image(256, 256, 4, 24));
    REQUIRE(big.bytes() >= plan::kBatchSortMinBytes);
    REQUIRE(small.bytes() < plan::kBatchSortMinBytes);
    const size_t n = plan::kBatchSortMin;
    test::Rng rng(25);
    test::Requests random, coherent;
    for (size_t i = 0; i < n; ++i) {
        random.add(float(rng.uniform()), float(rng.uniform()), 1e-3f);
        // Screen order: a row of 256 pixels a texel or so apart.
        coherent.add(float(i % 256) / 1536.0f, float(i / 256) / 1024.0f, 1e-3f);
    }
    TextureOpt aniso, ewa, tri;
    aniso.filter = Filter::Aniso;
    ewa.filter = Filter::EWA;
    tri.filter = Filter::Trilinear;
    CHECK(plan::batch_sort_pays(big, aniso, random.view()));
    CHECK(plan::batch_sort_pays(big, ewa, random.view()));
    CHECK_FALSE(plan::batch_sort_pays(big, tri, random.view()));
    CHECK_FALSE(plan::batch_sort_pays(big, aniso, coherent.view()));
    CHECK_FALSE(plan::batch_sort_pays(small, aniso, random.view()));
    SampleRequests fewer = random.view();
    fewer.n = n - 1;
    CHECK_FALSE(plan::batch_sort_pays(big, ewa, fewer));
}

TEST_CASE(
    "planner: auto is exact for trilinear and aniso, and ewa's 2x-magnified requests take "
    "bilinear") {
    const MipPyramid tex(test::random_image(64, 64, 4, 15));
    const Requests req = random_requests(20000, 16);
    const size_t n = req.s.size();
    for (Isa isa : supported_isas()) {
        const std::string iname = isa_name(isa);
        INFO(iname);
        SampleConfig c;
        c.isa = isa;
        for (Filter f : {Filter::Trilinear, Filter::Aniso}) {
            TextureOpt opt;
            opt.filter = f;
            std::vector<float> exact(4 * n), routed(4 * n);
            sample(tex, opt, req.view(), 4, exact.data(), c);
            opt.auto_filter = true;
            sample(tex, opt, req.view(), 4, routed.data(), c);
            CHECK(exact == routed);
        }
        TextureOpt ewa;
        ewa.filter = Filter::EWA;
        TextureOpt bil;
        bil.filter = Filter::Bilinear;
        bil.mipmap = false;
        std::vector<float> e(4 * n), b(4 * n), a(4 * n);
        sample(tex, ewa, req.view(), 4, e.data(), c);
        sample(tex, bil, req.view(), 4, b.data(), c);
        ewa.auto_filter = true;
        sample(tex, ewa, req.view(), 4, a.data(), c);
        size_t magnified = 0;
        for (size_t i = 0; i < n; ++i) {
            const FootprintEllipse fe = footprint_ellipse(
                texel_jacobian(req.d(0)[i], req.d(1)[i], req.d(2)[i], req.d(3)[i], 64, 64));
            // Away from the boundary (major = 0.5 texel for ewa), where the planner's closed
            // form and the ellipse could disagree.
            if (std::abs(fe.major - 0.5f) < 1e-3f) continue;
            const bool mag = fe.major < 0.5f;
            magnified += mag;
            for (int ch = 0; ch < 4; ++ch)
                REQUIRE(a[ch * n + i] == (mag ? b[ch * n + i] : e[ch * n + i]));
        }
        CHECK(magnified > 1000);
    }
}
