// What a call costs beside its requests (registered with the rest of batchtex_bench): a
// renderer that shades in small batches pays a call's fixed work (options checked, the
// kernel table and its arguments set up, the chunks dispatched) once per batch. ns per
// request of sample() for batches of 16 to 4096 requests (one thread) on a 256^2 RGBA float
// texture, rows of a screen-space gradient (coherent, cache-resident), and of
// EnvDistribution::sample for batches of 16 to 4096 samples on the built-in 256x128 sky.
// The per-call cost is the difference from the largest batch's, times the batch size.
//
//   batchtex_bench --benchmark_filter='^calls/' --benchmark_min_time=0.2
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "base/rng.h"

using namespace batchtex;

namespace {

constexpr size_t kRequests = 4096;  // requests per iteration, in batches of n

struct CallBench {
    MipPyramid tex;
    std::vector<float> s, t, dsdx, dtdx, dsdy, dtdy, out;
};

CallBench& call_bench() {
    static CallBench b = [] {
        CallBench c;
        Image img(256, 256, 4);
        SplitMix64 rng{5};
        for (float& v : img.texels) v = float(rng.uniform());
        c.tex = MipPyramid(img);
        // 64 x 64 pixels looking at the texture slightly minified and rotated.
        for (int y = 0; y < 64; ++y)
            for (int x = 0; x < 64; ++x) {
                c.s.push_back((x * 1.3f + y * 0.2f) / 64.0f);
                c.t.push_back((y * 1.3f - x * 0.2f) / 64.0f);
                c.dsdx.push_back(1.3f / 64.0f), c.dtdx.push_back(-0.2f / 64.0f);
                c.dsdy.push_back(0.2f / 64.0f), c.dtdy.push_back(1.3f / 64.0f);
            }
        c.out.resize(4 * kRequests);
        return c;
    }();
    return b;
}

void bm_sample_calls(benchmark::State& st, size_t n, Filter f, Isa isa) {
    CallBench& b = call_bench();
    TextureOpt opt;
    opt.filter = f;
    SampleConfig config;
    config.threads = 1;
    config.isa = isa;
    for (auto _ : st) {
        for (size_t i = 0; i < kRequests; i += n) {
            const SampleRequests req{b.s.data() + i,
                                     b.t.data() + i,
                                     b.dsdx.data() + i,
                                     b.dtdx.data() + i,
                                     b.dsdy.data() + i,
                                     b.dtdy.data() + i,
                                     n};
            sample(b.tex, opt, req, 4, b.out.data() + 4 * i, config);
        }
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(kRequests));
}

void bm_env_calls(benchmark::State& st, size_t n, Isa isa) {
    static const EnvDistribution dist(EnvMap::from_latlong(builtin_sky(256, 128)));
    static const std::vector<uint32_t> u = [] {
        std::vector<uint32_t> w(4 * kRequests);
        SplitMix64 rng{6};
        for (uint32_t& x : w) x = uint32_t(rng.next() >> 32);
        return w;
    }();
    std::vector<float> d(4 * kRequests);
    EnvSampleConfig config;
    config.threads = 1;
    config.isa = isa;
    for (auto _ : st) {
        for (size_t i = 0; i < kRequests; i += n)
            dist.sample({u.data() + i, u.data() + kRequests + i, u.data() + 2 * kRequests + i,
                         u.data() + 3 * kRequests + i, n},
                        {d.data() + i, d.data() + kRequests + i, d.data() + 2 * kRequests + i,
                         d.data() + 3 * kRequests + i},
                        config);
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(kRequests));
}

const bool kRegistered = [] {
    const Isa best = detected_isa();
    for (size_t n : {size_t(16), size_t(64), size_t(256), kRequests}) {
        const std::string size = std::to_string(n);
        for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::EWA})
            benchmark::RegisterBenchmark(
                ("calls/sample/" + size + "/" + filter_name(f) + "/" + isa_name(best)).c_str(),
                bm_sample_calls, n, f, best);
        benchmark::RegisterBenchmark(("calls/envsample/" + size + "/" + isa_name(best)).c_str(),
                                     bm_env_calls, n, best);
    }
    return true;
}();

}  // namespace
