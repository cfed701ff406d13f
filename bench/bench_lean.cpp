// LEAN and LEADR benchmarks: the lobe lookup (two pyramids through sample() plus the lobe)
// against the naive normal-map lookup on the LEAN scene's requests, LEADR's and LEAN's
// lookup + shade on the same requests, and the NDF, BRDF and masking kernels per ISA
// against the scalar reference. Items are requests (one lobe or one BRDF value).
#include <cmath>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/env_sampling.h"
#include "batchtex/leadr.h"
#include "batchtex/lean.h"

#include "base/rng.h"
#include "report/leadr_scene.h"
#include "report/lean_scene.h"

using namespace batchtex;

namespace {

struct LeanBenchData {
    LeanMap map, lean_of_heights;
    LeadrMap leadr;
    MipPyramid normals;
    RequestArrays req;
    LeanLobes lobes;
    std::vector<float> d[6];
};

const LeanBenchData& data() {
    static const LeanBenchData kData = [] {
        LeanBenchData b;
        const Image n = procedural_bump_normals(512);
        b.map = LeanMap::from_normals(n, {0.05f});
        b.normals = MipPyramid(n);
        LeadrOptions lo;
        lo.base_roughness = 0.05f;
        b.leadr = LeadrMap::from_heights(procedural_height_map(512), lo);
        b.lean_of_heights = LeanMap::from_normals(b.leadr.slope_normals(), {0.05f});
        GroundPlane::Params p;
        p.texture_size = 512;
        b.req = compact_hits(GroundPlane(p).requests());
        // Random lobes and directions for the evaluators.
        const size_t m = 1 << 16;
        SplitMix64 rng{7};
        b.lobes.resize(m);
        for (size_t i = 0; i < m; ++i) {
            const float bx = float(rng.uniform() - 0.5), by = float(rng.uniform() - 0.5);
            const float v = float(0.01 + 0.1 * rng.uniform());
            const float in[5] = {bx, by, v + bx * bx, v + by * by, bx * by};
            for (int c = 0; c < 5; ++c) b.lobes.channel(c)[i] = in[c];
        }
        lean_finish_lobes(b.lobes, 1e-3f, Isa::Scalar);
        for (auto& d : b.d) d.resize(m);
        for (size_t i = 0; i < m; ++i)
            for (int k = 0; k < 2; ++k) {
                const double z = 0.05 + 0.95 * rng.uniform(), ph = 6.283185307 * rng.uniform();
                const double r = std::sqrt(1 - z * z);
                b.d[3 * k][i] = float(r * std::cos(ph));
                b.d[3 * k + 1][i] = float(r * std::sin(ph));
                b.d[3 * k + 2][i] = float(z);
            }
        return b;
    }();
    return kData;
}

void set_rate(benchmark::State& st, size_t n) {
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
}

void bm_lookup(benchmark::State& st, Filter f, Isa isa, bool lean) {
    const LeanBenchData& b = data();
    TextureOpt opt;
    opt.filter = f;
    SampleConfig c;
    c.threads = 1;
    c.isa = isa;
    LeanLobes lobes;
    std::vector<float> out(3 * b.req.size());
    for (auto _ : st) {
        if (lean)
            b.map.lookup(opt, b.req.view(), lobes, c);
        else
            sample(b.normals, opt, b.req.view(), 3, out.data(), c);
        benchmark::ClobberMemory();
    }
    set_rate(st, b.req.size());
}

// A pixel's whole shading under a point light: lookup, lobe, BRDF (view and light fixed).
void bm_lookup_shade(benchmark::State& st, Filter f, Isa isa, bool leadr) {
    const LeanBenchData& b = data();
    TextureOpt opt;
    opt.filter = f;
    SampleConfig c;
    c.threads = 1;
    c.isa = isa;
    const size_t n = b.req.size();
    LeanLobes lobes;
    std::vector<float> out(n), lx(n, 0.0f), ly(n, 0.2425f), lz(n, 0.9701f), vx(n, 0.0f),
        vy(n, -0.94f), vz(n, 0.342f);
    const DirectionsView l{lx.data(), ly.data(), lz.data(), n};
    const DirectionsView v{vx.data(), vy.data(), vz.data(), n};
    for (auto _ : st) {
        if (leadr) {
            b.leadr.lookup(opt, b.req.view(), lobes, c);
            leadr_radiance(lobes.view(), l, v, LeadrBrdf{0.9f}, out.data(), isa);
        } else {
            b.lean_of_heights.lookup(opt, b.req.view(), lobes, c);
            lean_brdf(lobes.view(), l, v, LeanBrdf{0.9f, LeanMasking::VCavity}, out.data(), isa);
        }
        benchmark::ClobberMemory();
    }
    set_rate(st, n);
}

void bm_leadr(benchmark::State& st, Isa isa, LeadrMasking m, bool masking_only) {
    const LeanBenchData& b = data();
    const size_t n = b.lobes.n;
    std::vector<float> f(n);
    const DirectionsView l{b.d[0].data(), b.d[1].data(), b.d[2].data(), n};
    const DirectionsView v{b.d[3].data(), b.d[4].data(), b.d[5].data(), n};
    for (auto _ : st) {
        if (masking_only)
            leadr_masking(b.lobes.view(), l, v, m, f.data(), isa);
        else
            leadr_radiance(b.lobes.view(), l, v, LeadrBrdf{0.9f, m}, f.data(), isa);
        benchmark::ClobberMemory();
    }
    set_rate(st, n);
}

// Environment shading: 16 lobe samples per request, each an ewa lookup of a 512x256 sky.
void bm_leadr_env(benchmark::State& st, Isa isa) {
    const LeanBenchData& b = data();
    static const EnvMap env = EnvMap::from_latlong(builtin_sky(512, 256));
    const size_t n = 4096;
    const LeanLobesView lobes{b.lobes.channel(0), b.lobes.channel(1), b.lobes.channel(2),
                              b.lobes.channel(3), b.lobes.channel(4), n};
    const DirectionsView v{b.d[3].data(), b.d[4].data(), b.d[5].data(), n};
    std::vector<float> rgb(3 * n);
    SampleConfig c;
    c.threads = 1;
    c.isa = isa;
    for (auto _ : st) {
        leadr_env_radiance(lobes, v, env, LeadrEnvOptions{}, rgb.data(), c);
        benchmark::ClobberMemory();
    }
    set_rate(st, n);
}

void bm_brdf(benchmark::State& st, Isa isa, LeanMasking m) {
    const LeanBenchData& b = data();
    const size_t n = b.lobes.n;
    std::vector<float> f(n);
    const DirectionsView l{b.d[0].data(), b.d[1].data(), b.d[2].data(), n};
    const DirectionsView v{b.d[3].data(), b.d[4].data(), b.d[5].data(), n};
    for (auto _ : st) {
        lean_brdf(b.lobes.view(), l, v, LeanBrdf{0.9f, m}, f.data(), isa);
        benchmark::ClobberMemory();
    }
    set_rate(st, n);
}

void bm_ndf(benchmark::State& st, Isa isa) {
    const LeanBenchData& b = data();
    const size_t n = b.lobes.n;
    std::vector<float> d(n);
    const DirectionsView h{b.d[0].data(), b.d[1].data(), b.d[2].data(), n};
    for (auto _ : st) {
        lean_ndf(b.lobes.view(), h, d.data(), isa);
        benchmark::ClobberMemory();
    }
    set_rate(st, n);
}

const int kRegistered = [] {
    for (Isa isa : supported_isas()) {
        const std::string in = isa_name(isa);
        for (Filter f : {Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
            benchmark::RegisterBenchmark(
                ("lean/lookup/" + std::string(filter_name(f)) + "/" + in).c_str(), bm_lookup, f,
                isa, true)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark(
                ("lean/naive_lookup/" + std::string(filter_name(f)) + "/" + in).c_str(), bm_lookup,
                f, isa, false)
                ->Unit(benchmark::kMillisecond);
        }
        for (Filter f : {Filter::Trilinear, Filter::EWA})
            for (bool leadr : {true, false})
                benchmark::RegisterBenchmark((std::string(leadr ? "leadr" : "lean") +
                                              "/lookup_shade/" + filter_name(f) + "/" + in)
                                                 .c_str(),
                                             bm_lookup_shade, f, isa, leadr)
                    ->Unit(benchmark::kMillisecond);
        for (LeadrMasking m : {LeadrMasking::HeightCorrelated, LeadrMasking::Separable})
            benchmark::RegisterBenchmark(
                ("leadr/radiance_" + std::string(leadr_masking_name(m)) + "/" + in).c_str(),
                bm_leadr, isa, m, false)
                ->Unit(benchmark::kMicrosecond);
        benchmark::RegisterBenchmark(("leadr/env_radiance_16/" + in).c_str(), bm_leadr_env, isa)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("leadr/masking/" + in).c_str(), bm_leadr, isa,
                                     LeadrMasking::HeightCorrelated, true)
            ->Unit(benchmark::kMicrosecond);
        benchmark::RegisterBenchmark(("lean/ndf/" + in).c_str(), bm_ndf, isa)
            ->Unit(benchmark::kMicrosecond);
        for (LeanMasking m : {LeanMasking::Smith, LeanMasking::VCavity})
            benchmark::RegisterBenchmark(
                ("lean/brdf_" + std::string(lean_masking_name(m)) + "/" + in).c_str(), bm_brdf, isa,
                m)
                ->Unit(benchmark::kMicrosecond);
    }
    return 0;
}();

}  // namespace

BENCHMARK_MAIN();
