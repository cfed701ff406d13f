// Many threads on one sampler at once: one MipPyramid (and one EnvDistribution), eight
// caller threads each calling
// sample() with its own options, ISA, plan and thread count, all at the same time; every
// result must be the single-threaded one bit for bit. The TSan stage of tools/test.sh runs
// these cases (-tc='tsan*') under ThreadSanitizer; the other stages run them as well.
#include <atomic>
#include <thread>

#include <doctest/doctest.h>

#include "batchtex/env_sampling.h"

#include "test_util.h"

using namespace batchtex;

namespace {

// Under ThreadSanitizer the calls stay on their caller threads: Debian's oneTBB is not
// instrumented, so TSan cannot see a TBB worker's hand-over back to the caller and reports
// the caller's later free of memory a worker read, without a libtbb frame to suppress
// (2 runs in 10 failed that way). The other stages split calls over TBB workers as well.
// (GCC defines __SANITIZE_THREAD__, clang 14 only answers __has_feature.)
#if defined(__SANITIZE_THREAD__)
constexpr bool kSplitOverTbb = false;
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
constexpr bool kSplitOverTbb = false;
#else
constexpr bool kSplitOverTbb = true;
#endif
#else
constexpr bool kSplitOverTbb = true;
#endif

struct Job {
    TextureOpt opt;
    SampleConfig cfg;
    std::vector<float> expect;
};

}  // namespace

TEST_CASE(
    "tsan: one pyramid, many threads with different options and ISAs give the single-threaded "
    "results") {
    const MipPyramid tex(test::random_image(96, 80, 4, 31));
    test::Rng rng(32);
    const size_t n = 6000;  // two 4096-request chunks: TBB splits a call too
    std::vector<float> s(n), t(n), d[4];
    for (auto& v : d) v.resize(n);
    for (size_t i = 0; i < n; ++i) {
        s[i] = float(rng.uniform(-1, 2));
        t[i] = float(rng.uniform(-1, 2));
        const test::Footprint4 f = test::random_footprint(rng, 1e-4, 0.2, 64);
        d[0][i] = f.dsdx, d[1][i] = f.dtdx, d[2][i] = f.dsdy, d[3][i] = f.dtdy;
    }
    const SampleRequests req{s.data(),    t.data(), d[0].data(), d[1].data(), d[2].data(),
                             d[3].data(), n};
    const std::vector<Isa> isas = supported_isas();
    std::vector<Job> jobs;
    int k = 0;
    for (Filter f : kAllFilters)
        for (Wrap w : {Wrap::Periodic, Wrap::Black, Wrap::Mirror}) {
            Job j;
            j.opt.filter = f;
            j.opt.swrap = w;
            j.opt.twrap = kAllWraps[k % 4];
            j.opt.auto_filter = (f == Filter::EWA || f == Filter::Aniso) && k % 2;
            j.opt.lod_bias = float(k % 3) * 0.5f - 0.5f;
            j.cfg.isa = isas[size_t(k) % isas.size()];
            j.cfg.plan = SampleConfig::Plan(k % 3);
            j.cfg.locality = k % 5 == 0;
            j.cfg.batch_sort = SampleConfig::Plan((k + 1) % 3);
            j.cfg.threads = 1;
            j.expect.resize(4 * n);
            sample(tex, j.opt, req, 4, j.expect.data(), j.cfg);
            j.cfg.threads = kSplitOverTbb && k % 3 == 0 ? 2 : 1;  // some also split over TBB
            jobs.push_back(std::move(j));
            ++k;
        }
    constexpr int kThreads = 8;
    std::atomic<int> mismatches{0}, ready{0};
    std::vector<std::thread> callers;
    for (int c = 0; c < kThreads; ++c)
        callers.emplace_back([&, c] {
            ready.fetch_add(1);
            while (ready.load() < kThreads) std::this_thread::yield();  // start together
            std::vector<float> out(4 * n);
            // Each thread runs every job, starting at its own offset, so different jobs
            // overlap in time.
            for (size_t i = 0; i < jobs.size(); ++i) {
                const Job& j = jobs[(i + size_t(c) * 3) % jobs.size()];
                sample(tex, j.opt, req, 4, out.data(), j.cfg);
                if (out != j.expect) mismatches.fetch_add(1);
            }
        });
    for (auto& c : callers) c.join();
    CHECK(mismatches.load() == 0);
}

TEST_CASE(
    "tsan: one environment distribution, many threads sampling at once give the single-threaded "
    "results") {
    Image img(64, 32, 3);
    test::Rng rng(41);
    for (float& v : img.texels) v = float(rng.uniform());
    img.texel(10, 5)[0] = 50.0f;  // a bright pixel, so the tables are not uniform
    const EnvDistribution dist(EnvMap::from_latlong(img));
    const size_t n = 5000;
    std::vector<uint32_t> u[4];
    for (auto& v : u) {
        v.resize(n);
        for (uint32_t& w : v) w = uint32_t(rng.next());
    }
    const EnvSampleInput in{u[0].data(), u[1].data(), u[2].data(), u[3].data(), n};
    struct EnvJob {
        EnvSampleConfig cfg;
        std::vector<float> dir, pdf, back;
    };
    const std::vector<Isa> isas = supported_isas();
    std::vector<EnvJob> jobs;
    for (size_t k = 0; k < 2 * isas.size(); ++k) {
        EnvJob j;
        j.cfg = {k % 2 ? EnvSampleMethod::Cdf : EnvSampleMethod::Alias, 1, isas[k / 2]};
        j.dir.resize(3 * n), j.pdf.resize(n), j.back.resize(n);
        dist.sample(in, {j.dir.data(), j.dir.data() + n, j.dir.data() + 2 * n, j.pdf.data()},
                    j.cfg);
        dist.pdf(j.dir.data(), j.dir.data() + n, j.dir.data() + 2 * n, n, j.back.data(), j.cfg);
        j.cfg.threads = kSplitOverTbb && k % 3 == 0 ? 2 : 1;
        jobs.push_back(std::move(j));
    }
    constexpr int kThreads = 8;
    std::atomic<int> mismatches{0}, ready{0};
    std::vector<std::thread> callers;
    for (int c = 0; c < kThreads; ++c)
        callers.emplace_back([&, c] {
            ready.fetch_add(1);
            while (ready.load() < kThreads) std::this_thread::yield();
            std::vector<float> dir(3 * n), pdf(n), back(n);
            for (size_t i = 0; i < jobs.size(); ++i) {
                const EnvJob& j = jobs[(i + size_t(c)) % jobs.size()];
                dist.sample(in, {dir.data(), dir.data() + n, dir.data() + 2 * n, pdf.data()},
                            j.cfg);
                dist.pdf(dir.data(), dir.data() + n, dir.data() + 2 * n, n, back.data(), j.cfg);
                if (dir != j.dir || pdf != j.pdf || back != j.back) mismatches.fetch_add(1);
            }
        });
    for (auto& c : callers) c.join();
    CHECK(mismatches.load() == 0);
}
