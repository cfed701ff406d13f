// Stochastic filtering benchmarks: each filter exactly and stochastically with K = 1, 4
// and 16 draws per request (sample_stochastic's mean of K draws), on the ground plane's
// requests (640 x 400, 1024^2 RGBA float checkerboard), per ISA. Items are requests, so
// ns per item is ns per pixel with all K draws.
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "ground_plane_data.h"

using namespace batchtex;

namespace {

const bench::GroundPlaneData& data() {
    return bench::ground_plane_data();
}

// draws 0: the exact filter.
void bm_filter(benchmark::State& st, Filter f, int draws, Isa isa) {
    const bench::GroundPlaneData& d = data();
    TextureOpt opt;
    opt.filter = f;
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.isa = isa;
    const size_t n = d.req.size();
    std::vector<float> out(4 * n);
    uint64_t seed = 0;
    auto run = [&] {
        if (draws == 0)
            sample(d.tex, opt, d.req.view(), 4, out.data(), cfg);
        else
            sample_stochastic(d.tex, opt, d.req.view(), 4, out.data(),
                              StochasticOpt{draws, ++seed, nullptr}, cfg);
    };
    run();  // warm caches, fault pages
    for (auto _ : st) {
        run();
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<Isa> isas;
    for (Isa i : supported_isas()) isas.push_back(i);
    for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA})
        for (Isa i : isas)
            for (int draws : {0, 1, 4, 16}) {
                const std::string name = std::string("stochastic/groundplane/") + filter_name(f) +
                                         "/" + isa_name(i) + "/" +
                                         (draws ? "K" + std::to_string(draws) : "exact");
                benchmark::RegisterBenchmark(name.c_str(), bm_filter, f, draws, i)
                    ->Unit(benchmark::kNanosecond);
            }
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
