// The result's derivatives (sample() with dresultds, dresultdt): each filter with and
// without them, per ISA, beside OIIO's TextureSystem texture() with its dresultds and
// dresultdt pointers set and null, on the ground plane's requests (640 x 400, the 1024^2
// RGBA float checkerboard; single-threaded, so that the two libraries compare per core).
//
//   batchtex_bench_derivs [--dir DIR] [google benchmark flags]
// DIR caches the .tx file OIIO reads (default /tmp/batchtex-bench).
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <sys/stat.h>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "ground_plane_data.h"
#include "report/oiio_texture.h"
#include "report/scene.h"

using namespace batchtex;
using namespace batchtex::bench;

namespace {

// The mean |d result / ds| over the requests' first channel: a check that both libraries
// return derivatives of one scale (a counter, not a timing).
double mean_abs(const std::vector<float>& ds, size_t n) {
    double sum = 0;
    for (size_t i = 0; i < n; ++i) sum += std::abs(double(ds[i]));
    return n ? sum / double(n) : 0.0;
}

struct DerivsBenchData {
    const GroundPlaneData& plane = ground_plane_data();
    const MipPyramid& tex = plane.tex;
    const RequestArrays& req = plane.req;
    std::string tx_path;  ///< the same texture as a .tx, for OIIO
};

std::string g_dir = "/tmp/batchtex-bench";

const DerivsBenchData& data() {
    static const DerivsBenchData kData = [] {
        DerivsBenchData b;
        ::mkdir(g_dir.c_str(), 0755);
        b.tx_path = g_dir + "/derivs-groundplane-checker.tx";
        struct stat sb;
        if (::stat(b.tx_path.c_str(), &sb) != 0)
            write_tx(GroundPlane().texture(), b.tx_path, Wrap::Periodic, Wrap::Periodic);
        return b;
    }();
    return kData;
}

void bm_batchtex(benchmark::State& st, Filter f, Isa isa, bool derivs) {
    const DerivsBenchData& d = data();
    TextureOpt opt;
    opt.filter = f;
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.isa = isa;
    const size_t n = d.req.size();
    std::vector<float> out(4 * n), ds(derivs ? 4 * n : 0), dt(ds.size());
    auto run = [&] {
        if (derivs)
            sample(d.tex, opt, d.req.view(), 4, out.data(), ds.data(), dt.data(), cfg);
        else
            sample(d.tex, opt, d.req.view(), 4, out.data(), cfg);
    };
    run();  // warm caches, fault pages
    for (auto _ : st) {
        run();
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
    if (derivs) st.counters["mean_abs_ds"] = mean_abs(ds, n);
}

void bm_oiio(benchmark::State& st, OiioMode mode, bool derivs) {
    const DerivsBenchData& d = data();
    static std::unique_ptr<OiioTexture> tex;
    if (!tex) tex = std::make_unique<OiioTexture>(d.tx_path, Wrap::Periodic, Wrap::Periodic);
    const size_t n = d.req.size();
    std::vector<float> out(4 * n), ds(derivs ? 4 * n : 0), dt(ds.size());
    auto run = [&] {
        tex->sample(mode, d.req.view(), 4, out.data(), derivs ? ds.data() : nullptr,
                    derivs ? dt.data() : nullptr);
    };
    run();  // reads the tiles into OIIO's cache
    for (auto _ : st) {
        run();
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
    if (derivs) st.counters["mean_abs_ds"] = mean_abs(ds, n);
}

}  // namespace

int main(int argc, char** argv) {
    for (int i = 1; i + 1 < argc; ++i)
        if (std::strcmp(argv[i], "--dir") == 0) {
            g_dir = argv[i + 1];
            for (int k = i; k + 2 < argc; ++k) argv[k] = argv[k + 2];
            argc -= 2;
            break;
        }
    for (Filter f : {Filter::Point, Filter::Bilinear, Filter::Bicubic, Filter::Trilinear,
                     Filter::Aniso, Filter::EWA})
        for (Isa i : supported_isas())
            for (bool derivs : {false, true}) {
                const std::string name = std::string("derivs/batchtex/") + filter_name(f) + "/" +
                                         isa_name(i) + "/" + (derivs ? "derivs" : "plain");
                benchmark::RegisterBenchmark(name.c_str(), bm_batchtex, f, i, derivs)
                    ->Unit(benchmark::kNanosecond);
            }
    // OIIO's modes nearest to each filter (ewa has none).
    for (OiioMode m : {OiioMode::ClosestNoMip, OiioMode::BilinearOneLevel,
                       OiioMode::BicubicOneLevel, OiioMode::Trilinear, OiioMode::Aniso})
        for (bool derivs : {false, true}) {
            const std::string name = std::string("derivs/oiio/") + oiio_mode_name(m) + "/" +
                                     (derivs ? "derivs" : "plain");
            benchmark::RegisterBenchmark(name.c_str(), bm_oiio, m, derivs)
                ->Unit(benchmark::kNanosecond);
        }
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
