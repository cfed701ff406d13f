// What mixing textures in one batch costs: the ground plane's requests (640 x 400) with one
// texture, with a different texture in each of 8 x 8 screen blocks (64 textures), and with a
// random texture per request; the random case also as the caller would do it by hand
// (sort by texture, one sample() call per texture, scatter back), sorting included. The
// blocks also over 64 handles that share one texture's texels (tiled views of one tiled
// pyramid), beside that tiled texture alone: the grouping's cost without the memory of 64
// textures; and one texture and the blocks on the 8-bit copies of the textures (a quarter
// of the float ones' bytes: what the memory of 64 textures costs in the usual format).
// Items are requests: ns/sample = 1e9 / items_per_second.
#include <algorithm>
#include <memory>
#include <numeric>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "set_workload.h"

namespace {

using namespace batchtex;
using bench::set_workload;
using bench::SetWorkload;

// The set a benchmark samples: the float textures, the shared tiled texels, the 8-bit copies.
enum Texels { kFloat, kShared, kUInt8 };
const TextureSet& set_of(const SetWorkload& w, Texels texels) {
    return texels == kShared ? w.shared : texels == kUInt8 ? w.set8 : w.set;
}

void bm_set(benchmark::State& st, Filter f, int which, Texels texels, int threads) {
    const SetWorkload& w = set_workload();
    const std::vector<TextureHandle>* h[] = {&w.one, &w.blocks, &w.random};
    TextureOpt opt;
    opt.filter = f;
    std::vector<float> out(4 * w.req.size());
    for (auto _ : st) {
        sample(set_of(w, texels), opt, w.req.view(), h[which]->data(), 0, 4, out.data(),
               SampleConfig{threads});
        benchmark::DoNotOptimize(out.data());
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(w.req.size()));
}

// One texture, no set: the baseline (kShared: the tiled texture the shared handles view).
void bm_single(benchmark::State& st, Filter f, Texels texels, int threads) {
    const SetWorkload& w = set_workload();
    TextureOpt opt;
    opt.filter = f;
    std::vector<float> out(4 * w.req.size());
    for (auto _ : st) {
        sample(set_of(w, texels).texture(0), opt, w.req.view(), 4, out.data(),
               SampleConfig{threads});
        benchmark::DoNotOptimize(out.data());
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(w.req.size()));
}

// Random textures, the caller sorting by hand: stable sort of indices by texture, gather,
// one call per texture, scatter.
void bm_by_hand(benchmark::State& st, Filter f) {
    const SetWorkload& w = set_workload();
    TextureOpt opt;
    opt.filter = f;
    const size_t n = w.req.size();
    std::vector<float> out(4 * n), sub_out;
    std::vector<uint32_t> order(n);
    std::vector<float> in[6];
    const std::vector<float>* src[6] = {&w.req.s,    &w.req.t,    &w.req.dsdx,
                                        &w.req.dtdx, &w.req.dsdy, &w.req.dtdy};
    for (auto _ : st) {
        std::iota(order.begin(), order.end(), 0u);
        std::stable_sort(order.begin(), order.end(),
                         [&](uint32_t a, uint32_t b) { return w.random[a] < w.random[b]; });
        size_t at = 0;
        while (at < n) {
            const TextureHandle h = w.random[order[at]];
            size_t end = at;
            while (end < n && w.random[order[end]] == h) ++end;
            const size_t m = end - at;
            for (int k = 0; k < 6; ++k) {
                in[k].resize(m);
                for (size_t j = 0; j < m; ++j) in[k][j] = (*src[k])[order[at + j]];
            }
            sub_out.resize(4 * m);
            sample(w.set.texture(h), opt,
                   {in[0].data(), in[1].data(), in[2].data(), in[3].data(), in[4].data(),
                    in[5].data(), m},
                   4, sub_out.data(), SampleConfig{1});
            for (int c = 0; c < 4; ++c)
                for (size_t j = 0; j < m; ++j) out[c * n + order[at + j]] = sub_out[c * m + j];
            at = end;
        }
        benchmark::DoNotOptimize(out.data());
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
}

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
        const std::string base = std::string("set/") + filter_name(f) + "/";
        benchmark::RegisterBenchmark((base + "single").c_str(), bm_single, f, kFloat, 1)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((base + "set_one").c_str(), bm_set, f, 0, kFloat, 1)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((base + "blocks64").c_str(), bm_set, f, 1, kFloat, 1)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((base + "single_tiled").c_str(), bm_single, f, kShared, 1)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((base + "blocks64_shared").c_str(), bm_set, f, 1, kShared, 1)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((base + "single_u8").c_str(), bm_single, f, kUInt8, 1)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((base + "blocks64_u8").c_str(), bm_set, f, 1, kUInt8, 1)
            ->Unit(benchmark::kMillisecond);
        // Two threads, wall time (one thread's CPU time would hide the second's work).
        benchmark::RegisterBenchmark((base + "single/threads:2").c_str(), bm_single, f, kFloat, 2)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
        benchmark::RegisterBenchmark((base + "blocks64/threads:2").c_str(), bm_set, f, 1, kFloat, 2)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
        benchmark::RegisterBenchmark((base + "random64").c_str(), bm_set, f, 2, kFloat, 1)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((base + "random64_by_hand").c_str(), bm_by_hand, f)
            ->Unit(benchmark::kMillisecond);
    }
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
