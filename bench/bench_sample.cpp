// batchtex benchmark: workload x filter x implementation, with OpenImageIO's TextureSystem
// in the same binary on the same requests and texture, and a roofline probe. At the end it
// prints one table per workload: ns/sample per path, the ratio to OIIO and to the scalar
// reference, and (ground plane) each mode's RMSE against the supersampled truth.
//
//   batchtex_bench [--dir DIR] [google benchmark flags]
// DIR caches the .tx files and the truth (default /tmp/batchtex-bench).
#include <benchmark/benchmark.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"
#include "kernels/kernel_table.h"
#include "oiio_texture.h"
#include "reference/rng.h"
#include "workloads.h"

using namespace batchtex;
using namespace batchtex::bench;

namespace {

struct Measured {
    double ns = 0;
    double rmse = -1;
};
std::map<std::string, Measured> g_results;

class CollectingReporter : public benchmark::ConsoleReporter {
public:
    void ReportRuns(const std::vector<Run>& runs) override {
        for (const Run& r : runs) {
            if (r.run_type != Run::RT_Iteration || r.error_occurred) continue;
            Measured m;
            const auto items = r.counters.find("items_per_second");
            if (items != r.counters.end() && items->second.value > 0) m.ns = 1e9 / items->second.value;
            const auto rmse = r.counters.find("rmse");
            if (rmse != r.counters.end()) m.rmse = rmse->second.value;
            g_results[r.benchmark_name()] = m;
        }
        ConsoleReporter::ReportRuns(runs);
    }
};

void set_rate(benchmark::State& st, size_t n) { st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n)); }

void bm_batchtex(benchmark::State& st, const Workload* w, Filter f, Isa isa, bool gather, int threads,
                 SampleConfig::Plan plan, bool auto_filter, bool locality) {
    TextureOpt opt;
    opt.filter = f;
    opt.auto_filter = auto_filter;
    const SampleConfig cfg{threads, isa, gather, plan, locality};
    const size_t n = w->req.size();
    std::vector<float> out(4 * n);
    sample(*w->tex, opt, w->req.view(), 4, out.data(), cfg);  // warm caches, fault pages
    for (auto _ : st) {
        sample(*w->tex, opt, w->req.view(), 4, out.data(), cfg);
        benchmark::ClobberMemory();
    }
    set_rate(st, n);
    if (w->truth) st.counters["rmse"] = ground_plane_rmse(*w, out.data());
}

// One OIIO TextureSystem per workload (and thread: OIIO runs single-threaded here).
std::map<const Workload*, std::unique_ptr<OiioTexture>> g_oiio;

void bm_oiio(benchmark::State& st, const Workload* w, OiioMode mode, bool batched) {
    auto& tex = g_oiio[w];
    if (!tex) tex = std::make_unique<OiioTexture>(w->tx_path, Wrap::Periodic, Wrap::Periodic);
    const size_t n = w->req.size();
    std::vector<float> out(4 * n);
    auto run = [&] {
        if (batched) tex->sample_batched(mode, w->req.view(), 4, out.data());
        else tex->sample(mode, w->req.view(), 4, out.data());
    };
    run();  // reads the tiles into OIIO's cache
    for (auto _ : st) {
        run();
        benchmark::ClobberMemory();
    }
    set_rate(st, n);
    if (w->truth) st.counters["rmse"] = ground_plane_rmse(*w, out.data());
}

// The roofline: the 8 texel fetches of trilinear per request (offsets computed beforehand
// with the same footprint decisions), summed with no weights and no address arithmetic.
std::map<const Workload*, std::vector<int32_t>> g_offsets;

const std::vector<int32_t>& trilinear_offsets(const Workload* w) {
    std::vector<int32_t>& off = g_offsets[w];
    if (!off.empty()) return off;
    const MipPyramid& tex = *w->tex;
    const int nc = tex.nchannels();
    auto wrap = [](int i, int n) { return ((i % n) + n) % n; };
    for (size_t i = 0; i < w->req.size(); ++i) {
        const Jacobian j = texel_jacobian(w->req.dsdx[i], w->req.dtdx[i], w->req.dsdy[i],
                                          w->req.dtdy[i], tex.width(), tex.height());
        const float lod = std::clamp(level_of_detail(j, LevelNorm::Rms, 0), 0.0f, float(tex.nlevels() - 1));
        const int l0 = int(lod), l1 = std::min(l0 + 1, tex.nlevels() - 1);
        for (int l : {l0, l1}) {
            const int lw = tex.width(l), lh = tex.height(l);
            const float s = w->req.s[i] - std::floor(w->req.s[i]), t = w->req.t[i] - std::floor(w->req.t[i]);
            const int x = int(std::floor(s * lw - 0.5f)), y = int(std::floor(t * lh - 0.5f));
            for (int dy = 0; dy < 2; ++dy)
                for (int dx = 0; dx < 2; ++dx)
                    off.push_back(int32_t(tex.level_offset(l) +
                                          (size_t(wrap(y + dy, lh)) * lw + wrap(x + dx, lw)) * nc));
        }
    }
    while (off.size() % 64) off.push_back(0);
    return off;
}

void bm_roofline(benchmark::State& st, const Workload* w, Isa isa, bool gather) {
    const detail::KernelTable* table = detail::kernel_table_for(isa);
    const std::vector<int32_t>& off = trilinear_offsets(w);
    float sum[4];
    for (auto _ : st) {
        table->fetch_sum(w->tex->data(), off.data(), off.size(), gather, sum);
        benchmark::DoNotOptimize(sum);
    }
    set_rate(st, w->req.size());
}

// Hard inputs: one request set per kind, timed like a normal one (the bound on their cost
// lives here, not in a timed test).
struct HardKind {
    const char* name;
    float s, t, dsdx, dtdx, dsdy, dtdy;  // NaN s/t = random position
};
const float kQ = std::numeric_limits<float>::quiet_NaN(), kI = std::numeric_limits<float>::infinity();
const HardKind kHardKinds[] = {
    {"normal", kQ, kQ, 2e-3f, 5e-4f, -5e-4f, 2e-3f},
    {"normal_16to1", kQ, kQ, 3.2e-2f, 0, 0, 2e-3f},  // the dearest footprint max_aniso allows
    {"nan_s", std::nanf("1"), 0.5f, 2e-3f, 0, 0, 2e-3f},
    {"inf_t", 0.5f, kI, 2e-3f, 0, 0, 2e-3f},
    {"nan_derivs", kQ, kQ, kQ, kQ, kQ, kQ},
    {"inf_derivs", kQ, kQ, kI, kI, -kI, kI},
    {"zero_jacobian", kQ, kQ, 0, 0, 0, 0},
    {"rank1", kQ, kQ, 2e-3f, 2e-3f, 4e-3f, 4e-3f},
    {"ecc_1e6", kQ, kQ, 0.1f, 0, 0, 1e-7f},
    {"ecc_1e6_diag", kQ, kQ, 0.07f, 0.07f, -7e-8f, 7e-8f},
    {"footprint_1e-30", kQ, kQ, 1e-30f, 0, 0, 1e-30f},
    {"footprint_1e30", kQ, kQ, 1e30f, 0, 0, 1e30f},
    {"s_1e7", 1e7f, kQ, 2e-3f, 0, 0, 2e-3f},
    {"s_3e9", 3e9f, kQ, 2e-3f, 0, 0, 2e-3f},
};

RequestArrays hard_requests(const HardKind& k, size_t n) {
    RequestArrays r;
    r.width = int(n);
    r.height = 1;
    SplitMix64 rng{99};
    auto u = [&rng] { return float(rng.uniform()); };
    for (size_t i = 0; i < n; ++i) {
        // A NaN coordinate in the table means "random", except for the nan_s kind itself.
        const bool keep_s = !std::strcmp(k.name, "nan_s");
        r.s.push_back(std::isnan(k.s) && !keep_s ? u() : k.s);
        r.t.push_back(std::isnan(k.t) ? u() : k.t);
        r.dsdx.push_back(k.dsdx), r.dtdx.push_back(k.dtdx), r.dsdy.push_back(k.dsdy), r.dtdy.push_back(k.dtdy);
    }
    r.hit.assign(n, 1);
    return r;
}

void bm_hard(benchmark::State& st, const Workload* w, const RequestArrays* req, Filter f, Isa isa) {
    TextureOpt opt;
    opt.filter = f;
    const SampleConfig cfg{1, isa};
    std::vector<float> out(4 * req->size());
    for (auto _ : st) {
        sample(*w->tex, opt, req->view(), 4, out.data(), cfg);
        benchmark::ClobberMemory();
    }
    set_rate(st, req->size());
}

const char* impl_name(Isa isa, bool gather) {
    static std::string s;
    s = std::string(isa_name(isa)) + (gather ? "+gather" : "");
    return s.c_str();
}

// OIIO's closest equivalent of each batchtex filter.
OiioMode oiio_equivalent(Filter f) {
    switch (f) {
        case Filter::Point: return OiioMode::ClosestNoMip;
        case Filter::Bilinear: return OiioMode::BilinearOneLevel;
        case Filter::Bicubic: return OiioMode::BicubicOneLevel;
        case Filter::Trilinear: return OiioMode::Trilinear;
        default: return OiioMode::Aniso;
    }
}

std::string fmt(double v, const char* f = "%.1f") {
    if (!(v > 0)) return "-";
    char b[32];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

void print_summary(const std::vector<Workload>& workloads, const std::vector<Isa>& isas) {
    const Isa best = isas.back();
    std::printf("\nSummary: ns/sample (lower is better), single thread unless noted; "
                "RMSE vs the 512-sample Gaussian truth (ground plane only)\n");
    for (const Workload& w : workloads) {
        std::printf("\n%s (%zu requests, %dx%d RGBA float)\n", w.name.c_str(), w.req.size(),
                    w.tex->width(), w.tex->height());
        std::printf("| filter | scalar |");
        for (Isa i : isas) std::printf(" %s |", isa_name(i));
        std::printf(" %s 2T | OIIO mode | OIIO | OIIO / %s | %s / scalar | 2T / 1T | RMSE | OIIO RMSE |\n",
                    isa_name(best), isa_name(best), isa_name(best));
        std::printf("|---|---|");
        for (size_t k = 0; k < isas.size(); ++k) std::printf("---|");
        std::printf("---|---|---|---|---|---|---|---|\n");
        for (Filter f : kAllFilters) {
            const std::string base = "sample/" + w.name + "/" + filter_name(f) + "/";
            const Measured sc = g_results[base + "scalar/threads:1"];
            std::printf("| %s | %s |", filter_name(f), fmt(sc.ns).c_str());
            for (Isa i : isas) std::printf(" %s |", fmt(g_results[base + isa_name(i) + "/threads:1"].ns).c_str());
            const Measured b1 = g_results[base + isa_name(best) + "/threads:1"];
            const Measured b2 = g_results[base + isa_name(best) + "/threads:2/real_time"];
            const OiioMode om = oiio_equivalent(f);
            const Measured o = g_results["oiio/" + w.name + "/" + oiio_mode_name(om)];
            std::printf(" %s | %s | %s | %s | %s | %s | %s | %s |\n", fmt(b2.ns).c_str(), oiio_mode_name(om),
                        fmt(o.ns).c_str(), fmt(o.ns / b1.ns, "%.1fx").c_str(),
                        fmt(sc.ns / b1.ns, "%.1fx").c_str(), fmt(b1.ns / b2.ns, "%.2fx").c_str(),
                        b1.rmse >= 0 ? fmt(b1.rmse, "%.5f").c_str() : "-",
                        o.rmse >= 0 ? fmt(o.rmse, "%.5f").c_str() : "-");
        }
        std::printf("planner (%s, 1 thread), time relative to never sorting (--plan off): always sorting\n"
                    "  (on), also by position (on+locality), the default (auto: sorts a chunk only where it\n"
                    "  pays), and the auto filter:\n",
                    isa_name(best));
        for (Filter f : kAllFilters) {
            const std::string base = "sample/" + w.name + "/" + filter_name(f) + "/" + isa_name(best);
            const Measured plain = g_results[base + "+noplan/threads:1"], plan = g_results[base + "+plan/threads:1"],
                           dflt = g_results[base + "/threads:1"], au = g_results[base + "+auto/threads:1"];
            const Measured loc = g_results[base + "+locality/threads:1"];
            std::printf("  %-9s off %s ns  on %s  on+locality %s  auto %s", filter_name(f), fmt(plain.ns).c_str(),
                        fmt(plan.ns / plain.ns, "%.2fx").c_str(), fmt(loc.ns / plain.ns, "%.2fx").c_str(),
                        fmt(dflt.ns / plain.ns, "%.2fx").c_str());
            if (au.ns > 0)
                std::printf("  filter auto %s (%s ns, RMSE %s)", fmt(au.ns / plain.ns, "%.2fx").c_str(), fmt(au.ns).c_str(),
                            au.rmse >= 0 ? fmt(au.rmse, "%.5f").c_str() : "-");
            std::printf("\n");
        }
        std::printf("roofline (trilinear's 8 texel fetches, no arithmetic):");
        for (Isa i : isas)
            for (bool g : {false, true}) {
                const Measured m = g_results["roofline/" + w.name + "/" + impl_name(i, g)];
                if (m.ns > 0) std::printf("  %s %s", impl_name(i, g), fmt(m.ns, "%.2f").c_str());
            }
        std::printf(" ns/sample\n");
        if (w.name == "ground2048") {
            std::printf("hard inputs (ns/sample, and the ratio to a normal request; 16384 each):\n");
            for (Filter f : {Filter::Trilinear, Filter::Aniso, Filter::EWA})
                for (Isa i : {Isa::Scalar, isas.back()}) {
                    const std::string base = std::string("hard/") + filter_name(f) + "/" + isa_name(i) + "/";
                    const double normal = g_results[base + "normal"].ns;
                    std::printf("  %s %s:", filter_name(f), isa_name(i));
                    for (const HardKind& k : kHardKinds) {
                        const double ns = g_results[base + k.name].ns;
                        std::printf(" %s %s (%s)", k.name, fmt(ns).c_str(), fmt(ns / normal, "%.2fx").c_str());
                    }
                    std::printf("\n");
                }
        }
        std::printf("OIIO, every mode:");
        for (OiioMode m : kAllOiioModes) {
            const Measured r = g_results["oiio/" + w.name + "/" + oiio_mode_name(m)];
            std::printf("  %s %s", oiio_mode_name(m), fmt(r.ns).c_str());
            if (r.rmse >= 0) std::printf(" (RMSE %.5f)", r.rmse);
        }
        std::printf("\n");
    }
}

}  // namespace

int main(int argc, char** argv) {
    std::string dir = "/tmp/batchtex-bench";
    std::vector<char*> args;
    for (int i = 0; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--dir") && i + 1 < argc) {
            dir = argv[++i];
            continue;
        }
        args.push_back(argv[i]);
    }
    ::mkdir(dir.c_str(), 0755);
    int bargc = int(args.size());
    benchmark::Initialize(&bargc, args.data());

    std::vector<Workload> workloads;
    try {
        workloads.push_back(ground_plane_workload(2048, dir));
        workloads.push_back(random_workload(2048, 1000000, dir));
        workloads.push_back(random_workload(256, 1000000, dir));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "batchtex_bench: %s\n", e.what());
        return 1;
    }
    std::vector<Isa> isas;
    for (Isa i : supported_isas())
        if (i != Isa::Scalar) isas.push_back(i);

    for (const Workload& w : workloads) {
        for (Filter f : kAllFilters) {
            const std::string base = "sample/" + w.name + "/" + filter_name(f) + "/";
            using Plan = SampleConfig::Plan;
            const Plan off = Plan::Auto;  // the default: plans only where it pays
            benchmark::RegisterBenchmark((base + "scalar/threads:1").c_str(), bm_batchtex, &w, f,
                                         Isa::Scalar, false, 1, off, false, false)
                ->Unit(benchmark::kMillisecond);
            for (Isa i : isas) {
                benchmark::RegisterBenchmark((base + isa_name(i) + "/threads:1").c_str(), bm_batchtex, &w,
                                             f, i, false, 1, off, false, false)
                    ->Unit(benchmark::kMillisecond);
                if (i != Isa::SSE4)
                    benchmark::RegisterBenchmark((base + isa_name(i) + "+gather/threads:1").c_str(),
                                                 bm_batchtex, &w, f, i, true, 1, off, false, false)
                        ->Unit(benchmark::kMillisecond);
            }
            const Isa best = isas.back();
            benchmark::RegisterBenchmark((base + isa_name(best) + "/threads:2").c_str(), bm_batchtex,
                                         &w, f, best, false, 2, off, false, false)
                ->UseRealTime()
                ->Unit(benchmark::kMillisecond);
            // What sorting by footprint cost buys and costs, and what auto routing saves.
            benchmark::RegisterBenchmark((base + isa_name(best) + "+plan/threads:1").c_str(), bm_batchtex,
                                         &w, f, best, false, 1, Plan::On, false, false)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark((base + isa_name(best) + "+noplan/threads:1").c_str(), bm_batchtex,
                                         &w, f, best, false, 1, Plan::Off, false, false)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark((base + isa_name(best) + "+locality/threads:1").c_str(), bm_batchtex,
                                         &w, f, best, false, 1, Plan::On, false, true)
                ->Unit(benchmark::kMillisecond);
            if (f == Filter::EWA || f == Filter::Aniso)
                benchmark::RegisterBenchmark((base + isa_name(best) + "+auto/threads:1").c_str(),
                                             bm_batchtex, &w, f, best, false, 1, Plan::Auto, true, false)
                    ->Unit(benchmark::kMillisecond);
        }
        for (OiioMode m : kAllOiioModes)
            benchmark::RegisterBenchmark(("oiio/" + w.name + "/" + oiio_mode_name(m)).c_str(), bm_oiio, &w,
                                         m, false)
                ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("oiio/" + w.name + "/trilinear/batched_api").c_str(), bm_oiio, &w,
                                     OiioMode::Trilinear, true)
            ->Unit(benchmark::kMillisecond);
        for (Isa i : isas)
            for (bool g : {false, true}) {
                if (g && i == Isa::SSE4) continue;
                benchmark::RegisterBenchmark(("roofline/" + w.name + "/" + impl_name(i, g)).c_str(),
                                             bm_roofline, &w, i, g)
                    ->Unit(benchmark::kMillisecond);
            }
    }
    // Hard inputs on the ground plane's texture.
    static std::vector<RequestArrays> hard;
    for (const HardKind& k : kHardKinds) hard.push_back(hard_requests(k, 16384));
    for (Filter f : {Filter::Trilinear, Filter::Aniso, Filter::EWA})
        for (Isa i : {Isa::Scalar, isas.back()})
            for (size_t k = 0; k < hard.size(); ++k)
                benchmark::RegisterBenchmark((std::string("hard/") + filter_name(f) + "/" + isa_name(i) + "/" +
                                              kHardKinds[k].name)
                                                 .c_str(),
                                             bm_hard, &workloads[0], &hard[k], f, i)
                    ->Unit(benchmark::kMicrosecond);
    CollectingReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    print_summary(workloads, isas);
    benchmark::Shutdown();
    return 0;
}
