// Environment-map sampling benchmarks (registered with the rest of batchtex_bench):
// samples/s of EnvDistribution::sample (direction + pdf; "+rgb" adds the radiance and the
// pixel index) for the alias and the cdf method on every code path, on the built-in sky at
// 1024x512 and 4096x2048 and resampled to cubes of 296 and 1024 texels a face, 1 and 2
// threads, and pdf() on the samples' directions. Uniforms are independent random words (incoherent:
// every sample a random pixel), 2^20 samples per iteration.
//
//   batchtex_bench --benchmark_filter='^env/' --benchmark_min_time=0.2
#include <algorithm>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "env/env_impl.h"
#include "env_workloads.h"
#include "reference/env_sample.h"

using namespace batchtex;

namespace {

constexpr size_t kN = size_t(1) << 20;

struct EnvBench {
    EnvMap map;
    std::unique_ptr<EnvDistribution> dist;
    std::vector<uint32_t> u[4];
    std::vector<float> dx, dy, dz, pdf, r, g, b;
    std::vector<uint32_t> pixel;
};

// Built on first use, so that only the benchmarks that run pay for their map.
EnvBench& env_bench(int width) {
    static std::map<int, std::unique_ptr<EnvBench>> cache;
    auto& slot = cache[width];
    if (!slot) {
        slot = std::make_unique<EnvBench>();
        EnvBench& e = *slot;
        e.map = bench::env_bench_map(width);
        e.dist = std::make_unique<EnvDistribution>(e.map);
        bench::env_bench_words(width, kN, e.u);
        for (auto* v : {&e.dx, &e.dy, &e.dz, &e.pdf, &e.r, &e.g, &e.b}) v->resize(kN);
        e.pixel.resize(kN);
        // Directions for the pdf benchmark: the samples themselves.
        e.dist->sample({e.u[0].data(), e.u[1].data(), e.u[2].data(), e.u[3].data(), kN},
                       {e.dx.data(), e.dy.data(), e.dz.data(), e.pdf.data()}, {});
    }
    return *slot;
}

void bm_env_sample(benchmark::State& st, int width, EnvSampleMethod m, Isa isa, int threads,
                   bool rgb) {
    EnvBench& e = env_bench(width);
    std::vector<float> dx(kN), dy(kN), dz(kN), pdf(kN);
    EnvSampleOutput out{dx.data(), dy.data(), dz.data(), pdf.data()};
    if (rgb) out.r = e.r.data(), out.g = e.g.data(), out.b = e.b.data(), out.pixel = e.pixel.data();
    const EnvSampleInput in{e.u[0].data(), e.u[1].data(), e.u[2].data(), e.u[3].data(), kN};
    const EnvSampleConfig cfg{m, threads, isa};
    for (auto _ : st) {
        e.dist->sample(in, out, cfg);
        benchmark::DoNotOptimize(pdf.data());
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(kN));
}

void bm_env_pdf(benchmark::State& st, int width, Isa isa, int threads) {
    EnvBench& e = env_bench(width);
    std::vector<float> pdf(kN);
    const EnvSampleConfig cfg{EnvSampleMethod::Alias, threads, isa};
    for (auto _ : st) {
        e.dist->pdf(e.dx.data(), e.dy.data(), e.dz.data(), kN, pdf.data(), cfg);
        benchmark::DoNotOptimize(pdf.data());
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(kN));
}

// The pick alone (no point in the pixel), scalar: the alias table's one entry against the
// cdf method's two binary searches, on the same map and words.
void bm_env_pick(benchmark::State& st, int width, bool cdf) {
    EnvBench& e = env_bench(width);
    const detail::EnvTables& t = e.dist->impl().t;
    for (auto _ : st) {
        uint32_t acc = 0;
        for (size_t i = 0; i < kN; ++i)
            acc += cdf ? reference::env_pick_cdf(t, e.u[0][i], e.u[1][i])
                       : reference::env_pick_alias(t, e.u[0][i], e.u[1][i]);
        benchmark::DoNotOptimize(acc);
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(kN));
}

void bm_env_build(benchmark::State& st, int width) {
    const EnvMap map = EnvMap::from_latlong(builtin_sky(width, width / 2));
    for (auto _ : st) {
        EnvDistribution d(map);
        benchmark::DoNotOptimize(&d);
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(map.width()) * map.height());
}

// The fastest of the repetitions as well: the machine is shared, and contention only
// ever adds time.
double min_of(const std::vector<double>& v) {
    return *std::min_element(v.begin(), v.end());
}

// A map's name in the benchmark names: WxH, or cubeN.
std::string size_name(int width) {
    return width > 0 ? std::to_string(width) + "x" + std::to_string(width / 2)
                     : "cube" + std::to_string(-width);
}

const bool kRegistered = [] {
    // Cache-resident tables (the sky at 128x64, a cube of 32 texels a face): the sampling
    // loop's own cost, against which the larger maps' table reads show.
    for (int width : {128, -32})
        for (Isa isa : supported_isas()) {
            if (isa == Isa::Scalar) continue;
            benchmark::RegisterBenchmark(
                ("env/sample/" + size_name(width) + "/alias/" + isa_name(isa) + "/threads:1")
                    .c_str(),
                bm_env_sample, width, EnvSampleMethod::Alias, isa, 1, false)
                ->UseRealTime()
                ->ComputeStatistics("min", min_of);
        }
    // Lat-long 1024x512 and 4096x2048, cube 296 and 1024 texels a face (296: about the
    // pixels of 1024x512).
    for (int width : {1024, 4096, -296, -1024}) {
        const std::string size = size_name(width);
        for (int threads : {1, 2}) {
            const std::string tail = "/threads:" + std::to_string(threads);
            for (Isa isa : supported_isas()) {
                for (EnvSampleMethod m : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
                    const std::string base =
                        "env/sample/" + size + "/" + env_method_name(m) + "/" + isa_name(isa);
                    benchmark::RegisterBenchmark((base + tail).c_str(), bm_env_sample, width, m,
                                                 isa, threads, false)
                        ->UseRealTime()
                        ->ComputeStatistics("min", min_of);
                    if (m == EnvSampleMethod::Alias)
                        benchmark::RegisterBenchmark((base + "+rgb" + tail).c_str(), bm_env_sample,
                                                     width, m, isa, threads, true)
                            ->UseRealTime()
                            ->ComputeStatistics("min", min_of);
                }
                benchmark::RegisterBenchmark(
                    ("env/pdf/" + size + "/" + isa_name(isa) + tail).c_str(), bm_env_pdf, width,
                    isa, threads)
                    ->UseRealTime()
                    ->ComputeStatistics("min", min_of);
            }
        }
        for (bool cdf : {false, true})
            benchmark::RegisterBenchmark(
                ("env/pick/" + size + (cdf ? "/cdf" : "/alias") + "/scalar/threads:1").c_str(),
                bm_env_pick, width, cdf)
                ->UseRealTime()
                ->ComputeStatistics("min", min_of);
        if (width > 0)
            benchmark::RegisterBenchmark(("env/build/" + size).c_str(), bm_env_build, width)
                ->Unit(benchmark::kMillisecond);
    }
    return true;
}();

}  // namespace
