// Environment lookups by direction: lookups/s of EnvMap::lookup (mapping + filtering) on a
// lat-long and a cube map, against sample() alone on the lat-long map with the very (s, t)
// and derivatives the lookup makes (the same filter without the mapping). One thread, the
// best ISA.
//   batchtex_bench --benchmark_filter=env_lookup
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "env_workloads.h"

namespace {

using namespace batchtex;

constexpr size_t kN = bench::EnvWorkload::kN;
using bench::EnvWorkload;

void bm_env_lookup(benchmark::State& state, bool cube, Filter f) {
    const EnvWorkload& w = bench::env_lookup_workload();
    TextureOpt opt;
    opt.filter = f;
    std::vector<float> out(3 * kN);
    const SampleConfig config{1, active_isa()};
    const EnvRequests r = w.req();
    for (auto _ : state) {
        (cube ? w.cube : w.ll).lookup(opt, r, 3, out.data(), config);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(kN));
}

void bm_env_sample_only(benchmark::State& state, Filter f) {
    const EnvWorkload& w = bench::env_lookup_workload();
    const TextureOpt opt = bench::env_texture_opt(f);
    std::vector<float> out(3 * kN);
    const SampleConfig config{1, active_isa()};
    const SampleRequests r = w.texture_requests(f);
    for (auto _ : state) {
        sample(w.ll.face(0), opt, r, 3, out.data(), config);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(kN));
}

// The fastest of the repetitions as well: the machine is shared, and contention only
// ever adds time.
double min_of(const std::vector<double>& v) {
    return *std::min_element(v.begin(), v.end());
}

const bool kRegistered = [] {
    for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
        const std::string name = filter_name(f);
        benchmark::RegisterBenchmark(("env_lookup/sample_only/" + name).c_str(), bm_env_sample_only,
                                     f)
            ->ComputeStatistics("min", min_of);
        for (bool cube : {false, true})
            benchmark::RegisterBenchmark(
                ("env_lookup/" + std::string(cube ? "cube/" : "latlong/") + name).c_str(),
                bm_env_lookup, cube, f)
                ->ComputeStatistics("min", min_of);
    }
    return true;
}();

}  // namespace
