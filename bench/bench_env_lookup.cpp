// Environment lookups by direction: ns/lookup of EnvMap::lookup (mapping + filtering) on a
// lat-long and a cube map, against sample() alone on the lat-long map's own (s, t) and
// derivatives (the filtering without the mapping). One thread, the best ISA.
//   batchtex_bench --benchmark_filter=env_lookup
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "base/rng.h"

namespace {

using namespace batchtex;

constexpr size_t kN = 1 << 16;

struct EnvWorkload {
    EnvMap ll, cube;
    EnvRequestArrays dirs{kN};  // directions and differentials
    std::vector<float> st[6];   // the same lookups as lat-long requests
    EnvRequests req() const { return dirs.view(); }
};

const EnvWorkload& workload() {
    static const EnvWorkload w = [] {
        EnvWorkload e;
        SplitMix64 rng{99};
        Image img(1024, 512, 3);
        for (float& t : img.texels) t = float(rng.uniform());
        e.ll = EnvMap::from_latlong(img);
        TextureOpt o;
        o.filter = Filter::Bilinear;
        e.cube = e.ll.to_cube(256, o);
        (void)e.cube.padded_face(0);  // build the padding outside the timing
        for (auto& a : e.st) a.resize(kN);
        // Random directions, each with a footprint of about one lat-long texel (random
        // orientation, anisotropy up to 4).
        for (size_t i = 0; i < kN; ++i) {
            const double z = 2 * rng.uniform() - 1, phi = 2 * kPi * rng.uniform();
            const double r = std::sqrt(1 - z * z);
            const double d[3] = {r * std::cos(phi), r * std::sin(phi), z};
            double a[3] = {-d[1], d[0], 0};
            if (std::fabs(d[2]) > 0.9) a[0] = 0, a[1] = -d[2], a[2] = d[1];
            const double al = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
            for (double& c : a) c /= al;
            const double b[3] = {d[1] * a[2] - d[2] * a[1], d[2] * a[0] - d[0] * a[2],
                                 d[0] * a[1] - d[1] * a[0]};
            const double size = 2 * kPi / 1024, minor = size / (1 + 3 * rng.uniform());
            for (int k = 0; k < 3; ++k) {
                e.dirs.v[k][i] = float(d[k]);
                e.dirs.v[3 + k][i] = float(size * a[k]);
                e.dirs.v[6 + k][i] = float(minor * b[k]);
            }
            double s, t;
            direction_to_latlong(d[0], d[1], d[2], s, t);
            e.st[0][i] = float(s);
            e.st[1][i] = float(t);
            e.st[2][i] = float(size / (2 * kPi));
            e.st[3][i] = 0;
            e.st[4][i] = 0;
            e.st[5][i] = float(minor / kPi);
        }
        return e;
    }();
    return w;
}

void bm_env_lookup(benchmark::State& state, bool cube, Filter f) {
    const EnvWorkload& w = workload();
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
    const EnvWorkload& w = workload();
    TextureOpt opt;
    opt.filter = f;
    opt.twrap = Wrap::Clamp;
    std::vector<float> out(3 * kN);
    const SampleConfig config{1, active_isa()};
    const SampleRequests r{w.st[0].data(),
                           w.st[1].data(),
                           w.st[2].data(),
                           w.st[3].data(),
                           w.st[4].data(),
                           w.st[5].data(),
                           kN};
    for (auto _ : state) {
        sample(w.ll.face(0), opt, r, 3, out.data(), config);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(kN));
}

BENCHMARK_CAPTURE(bm_env_sample_only, env_lookup / sample_only / bilinear, Filter::Bilinear);
BENCHMARK_CAPTURE(bm_env_lookup, env_lookup / latlong / bilinear, false, Filter::Bilinear);
BENCHMARK_CAPTURE(bm_env_lookup, env_lookup / cube / bilinear, true, Filter::Bilinear);
BENCHMARK_CAPTURE(bm_env_sample_only, env_lookup / sample_only / trilinear, Filter::Trilinear);
BENCHMARK_CAPTURE(bm_env_lookup, env_lookup / latlong / trilinear, false, Filter::Trilinear);
BENCHMARK_CAPTURE(bm_env_lookup, env_lookup / cube / trilinear, true, Filter::Trilinear);
BENCHMARK_CAPTURE(bm_env_sample_only, env_lookup / sample_only / ewa, Filter::EWA);
BENCHMARK_CAPTURE(bm_env_lookup, env_lookup / latlong / ewa, false, Filter::EWA);
BENCHMARK_CAPTURE(bm_env_lookup, env_lookup / cube / ewa, true, Filter::EWA);

}  // namespace
