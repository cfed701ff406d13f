// batchtex benchmark: workload x filter x implementation, with OpenImageIO's TextureSystem
// in the same binary on the same requests and texture, and a roofline probe. At the end it
// prints one table per workload: ns/sample per path, the ratio to OIIO and to the scalar
// reference, and (ground plane) each mode's RMSE against the supersampled truth.
//
//   batchtex_bench [--dir DIR] [google benchmark flags]
// DIR caches the .tx files and the truth (default /tmp/batchtex-bench).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <sys/stat.h>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "base/rng.h"
#include "formats.h"
#include "hard_inputs_table.h"
#include "kernels/kernels.h"
#include "report/oiio_texture.h"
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
            if (items != r.counters.end() && items->second.value > 0)
                m.ns = 1e9 / items->second.value;
            const auto rmse = r.counters.find("rmse");
            if (rmse != r.counters.end()) m.rmse = rmse->second.value;
            g_results[r.benchmark_name()] = m;
        }
        ConsoleReporter::ReportRuns(runs);
    }
};

void set_rate(benchmark::State& st, size_t n) {
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
}

void run_batchtex(benchmark::State& st, const Workload* w, const MipPyramid& tex, Filter f, Isa isa,
                  bool gather, int threads, SampleConfig::Plan plan, bool auto_filter,
                  bool locality, SampleConfig::Plan batch_sort) {
    TextureOpt opt;
    opt.filter = f;
    opt.auto_filter = auto_filter;
    const SampleConfig cfg{threads, isa, gather, plan, locality, batch_sort};
    const size_t n = w->req.size();
    std::vector<float> out(4 * n);
    sample(tex, opt, w->req.view(), 4, out.data(), cfg);  // warm caches, fault pages
    for (auto _ : st) {
        sample(tex, opt, w->req.view(), 4, out.data(), cfg);
        benchmark::ClobberMemory();
    }
    set_rate(st, n);
    if (w->truth) st.counters["rmse"] = ground_plane_rmse(*w, out.data());
}

void bm_batchtex(benchmark::State& st, const Workload* w, Filter f, Isa isa, bool gather,
                 int threads, SampleConfig::Plan plan, bool auto_filter, bool locality,
                 SampleConfig::Plan batch_sort) {
    run_batchtex(st, w, *w->tex, f, isa, gather, threads, plan, auto_filter, locality, batch_sort);
}

// Each workload's texture as a tiled pyramid (MipPyramid::tiled(): the tile cache's
// layout), built once, outside any timing.
std::map<const Workload*, std::unique_ptr<const MipPyramid>> g_tiled;

// "+tiled": the default configuration on the tiled copy (the same results, bit for bit).
void bm_batchtex_tiled(benchmark::State& st, const Workload* w, Filter f, Isa isa, bool gather) {
    auto& tex = g_tiled[w];
    if (!tex) tex = std::make_unique<const MipPyramid>(w->tex->tiled());
    const SampleConfig::Plan dflt = SampleConfig::Plan::Auto;
    run_batchtex(st, w, *tex, f, isa, gather, 1, dflt, false, false, dflt);
}

// One OIIO TextureSystem per workload (and thread: OIIO runs single-threaded here).
std::map<const Workload*, std::unique_ptr<OiioTexture>> g_oiio;

void bm_oiio(benchmark::State& st, const Workload* w, OiioMode mode, bool batched) {
    auto& tex = g_oiio[w];
    if (!tex) tex = std::make_unique<OiioTexture>(w->tx_path, Wrap::Periodic, Wrap::Periodic);
    const size_t n = w->req.size();
    std::vector<float> out(4 * n);
    auto run = [&] {
        if (batched)
            tex->sample_batched(mode, w->req.view(), 4, out.data());
        else
            tex->sample(mode, w->req.view(), 4, out.data());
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
        const float lod =
            std::clamp(level_of_detail(j, LevelNorm::Rms, 0), 0.0f, float(tex.nlevels() - 1));
        const int l0 = int(lod), l1 = std::min(l0 + 1, tex.nlevels() - 1);
        for (int l : {l0, l1}) {
            const int lw = tex.width(l), lh = tex.height(l);
            const float s = w->req.s[i] - std::floor(w->req.s[i]),
                        t = w->req.t[i] - std::floor(w->req.t[i]);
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
    const detail::KernelTable* table = detail::kernels_for(isa)->texture;
    const std::vector<int32_t>& off = trilinear_offsets(w);
    float sum[4];
    for (auto _ : st) {
        table->fetch_sum(w->tex->data(), off.data(), off.size(), gather, sum);
        benchmark::DoNotOptimize(sum);
    }
    set_rate(st, w->req.size());
}

// Hard inputs: every row of the hard-input table (tests/hard_inputs_table.h), 16384 copies
// of its request on its texture, timed like a normal one. The bound on each row's cost
// relative to the table's `normal` row lives here, not in a timed test.
constexpr size_t kHardCopies = 16384;

struct HardCase {
    const hard::Row* row;
    std::shared_ptr<const MipPyramid> tex;
    RequestArrays req;
};

std::vector<HardCase> hard_cases() {
    std::map<hard::Tex, std::shared_ptr<const MipPyramid>> textures;
    std::vector<HardCase> cases;
    for (const hard::Row& row : hard::rows()) {
        auto& tex = textures[row.tex];
        if (!tex) tex = std::make_shared<const MipPyramid>(hard::make_texture(row.tex));
        const hard::Req q = hard::resolve(row.r, *tex);
        HardCase c{&row, tex, {}};
        c.req.width = int(kHardCopies);
        c.req.height = 1;
        c.req.s.assign(kHardCopies, q.s), c.req.t.assign(kHardCopies, q.t);
        c.req.dsdx.assign(kHardCopies, q.dsdx), c.req.dtdx.assign(kHardCopies, q.dtdx);
        c.req.dsdy.assign(kHardCopies, q.dsdy), c.req.dtdy.assign(kHardCopies, q.dtdy);
        c.req.hit.assign(kHardCopies, 1);
        cases.push_back(std::move(c));
    }
    return cases;
}

void bm_hard(benchmark::State& st, const HardCase* c, Filter f, Isa isa) {
    TextureOpt opt;
    opt.filter = f;
    opt.fill = hard::kFill;
    const SampleConfig cfg{1, isa};
    const int nc = c->tex->nchannels();
    std::vector<float> out(size_t(nc) * c->req.size());
    for (auto _ : st) {
        sample(*c->tex, opt, c->req.view(), nc, out.data(), cfg);
        benchmark::ClobberMemory();
    }
    set_rate(st, c->req.size());
}

std::string hard_name(const hard::Row& r, Filter f, Isa isa) {
    return std::string("hard/") + r.name + "/" + filter_name(f) + "/" + isa_name(isa);
}

// Each row's worst ratio to the normal row (same filter and path) against its bound.
void print_hard_summary(Isa best) {
    if (g_results.find(hard_name(hard::rows()[0], Filter::Point, Isa::Scalar)) == g_results.end())
        return;
    std::printf(
        "\nhard inputs: ns/sample relative to the `normal` row (same filter, same path), worst "
        "over\n"
        "filters on scalar and %s, against the row's cost bound (tests/hard_inputs.md):\n",
        isa_name(best));
    int over = 0;
    for (const hard::Row& r : hard::rows()) {
        double worst = 0;
        std::string at;
        for (Filter f : kAllFilters)
            for (Isa i : {Isa::Scalar, best}) {
                const double ns = g_results[hard_name(r, f, i)].ns;
                const double normal = g_results[hard_name(hard::rows()[0], f, i)].ns;
                if (ns > 0 && normal > 0 && ns / normal > worst)
                    worst = ns / normal, at = std::string(filter_name(f)) + "/" + isa_name(i);
            }
        const bool ok = worst <= r.cost_bound;
        over += !ok;
        std::printf("  %-22s %6.2fx (%s)  bound %.1fx%s\n", r.name, worst, at.c_str(),
                    double(r.cost_bound), ok ? "" : "  OVER");
    }
    std::printf("  %d of %zu rows over their bound\n", over, hard::rows().size());
}

const char* impl_name(Isa isa, bool gather) {
    static std::string s;
    s = std::string(isa_name(isa)) + (gather ? "+gather" : "");
    return s.c_str();
}

// OIIO's closest equivalent of each batchtex filter.
OiioMode oiio_equivalent(Filter f) {
    switch (f) {
        case Filter::Point:
            return OiioMode::ClosestNoMip;
        case Filter::Bilinear:
            return OiioMode::BilinearOneLevel;
        case Filter::Bicubic:
            return OiioMode::BicubicOneLevel;
        case Filter::Trilinear:
            return OiioMode::Trilinear;
        default:
            return OiioMode::Aniso;
    }
}

// "-" for a figure not measured: 0, or a ratio to one (x / 0 is inf).
std::string fmt(double v, const char* f = "%.1f") {
    if (!(v > 0) || !std::isfinite(v)) return "-";
    char b[32];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

void print_summary(const std::vector<Workload>& workloads, const std::vector<Isa>& isas) {
    const Isa best = isas.back();
    std::printf(
        "\nSummary: ns/sample (lower is better), single thread unless noted; "
        "RMSE vs the 512-sample Gaussian truth (ground plane only)\n");
    for (const Workload& w : workloads) {
        std::printf("\n%s (%zu requests, %dx%d RGBA float)\n", w.name.c_str(), w.req.size(),
                    w.tex->width(), w.tex->height());
        std::printf("| filter | scalar |");
        for (Isa i : isas) std::printf(" %s |", isa_name(i));
        std::printf(
            " %s 2T | OIIO mode | OIIO | OIIO / %s | %s / scalar | 2T / 1T | RMSE | OIIO RMSE |\n",
            isa_name(best), isa_name(best), isa_name(best));
        std::printf("|---|---|");
        for (size_t k = 0; k < isas.size(); ++k) std::printf("---|");
        std::printf("---|---|---|---|---|---|---|---|\n");
        for (Filter f : kAllFilters) {
            const std::string base = "sample/" + w.name + "/" + filter_name(f) + "/";
            const Measured sc = g_results[base + "scalar/threads:1"];
            std::printf("| %s | %s |", filter_name(f), fmt(sc.ns).c_str());
            for (Isa i : isas)
                std::printf(" %s |", fmt(g_results[base + isa_name(i) + "/threads:1"].ns).c_str());
            const Measured b1 = g_results[base + isa_name(best) + "/threads:1"];
            const Measured b2 = g_results[base + isa_name(best) + "/threads:2/real_time"];
            const OiioMode om = oiio_equivalent(f);
            const Measured o = g_results["oiio/" + w.name + "/" + oiio_mode_name(om)];
            std::printf(" %s | %s | %s | %s | %s | %s | %s | %s |\n", fmt(b2.ns).c_str(),
                        oiio_mode_name(om), fmt(o.ns).c_str(), fmt(o.ns / b1.ns, "%.1fx").c_str(),
                        fmt(sc.ns / b1.ns, "%.1fx").c_str(), fmt(b1.ns / b2.ns, "%.2fx").c_str(),
                        b1.rmse >= 0 ? fmt(b1.rmse, "%.5f").c_str() : "-",
                        o.rmse >= 0 ? fmt(o.rmse, "%.5f").c_str() : "-");
        }
        std::printf("tiled pyramid (MipPyramid::tiled()), time relative to the linear one:\n");
        for (Filter f : kAllFilters) {
            const std::string base = "sample/" + w.name + "/" + filter_name(f) + "/";
            std::printf("  %-9s", filter_name(f));
            std::vector<std::string> impls = {"scalar"};
            for (Isa i : isas) impls.push_back(isa_name(i));
            for (const std::string& impl : impls) {
                const Measured lin = g_results[base + impl + "/threads:1"],
                               til = g_results[base + impl + "+tiled/threads:1"];
                std::printf("  %s %s", impl.c_str(), fmt(til.ns / lin.ns, "%.2fx").c_str());
            }
            std::printf("\n");
        }
        std::printf(
            "planner (%s, 1 thread), time relative to never sorting (--plan off): always sorting\n"
            "  (on), also by position (on+locality), the default (auto: sorts a chunk only where "
            "it\n"
            "  pays), and the auto filter:\n",
            isa_name(best));
        for (Filter f : kAllFilters) {
            const std::string base =
                "sample/" + w.name + "/" + filter_name(f) + "/" + isa_name(best);
            const Measured plain = g_results[base + "+noplan/threads:1"],
                           plan = g_results[base + "+plan/threads:1"],
                           dflt = g_results[base + "/threads:1"],
                           au = g_results[base + "+auto/threads:1"];
            const Measured loc = g_results[base + "+locality/threads:1"];
            std::printf("  %-9s off %s ns  on %s  on+locality %s  auto %s", filter_name(f),
                        fmt(plain.ns).c_str(), fmt(plan.ns / plain.ns, "%.2fx").c_str(),
                        fmt(loc.ns / plain.ns, "%.2fx").c_str(),
                        fmt(dflt.ns / plain.ns, "%.2fx").c_str());
            if (au.ns > 0)
                std::printf("  filter auto %s (%s ns, RMSE %s)",
                            fmt(au.ns / plain.ns, "%.2fx").c_str(), fmt(au.ns).c_str(),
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
    std::vector<char*> args;
    const std::string dir = take_bench_args(argc, argv, args);
    int bargc = int(args.size());
    benchmark::Initialize(&bargc, args.data());

    // --benchmark_filter=^hard/ runs only the hard-input table: skip building the big workloads.
    bool hard_only = false;
    for (char* a : args) {
        const std::string arg = a;
        if (arg.rfind("--benchmark_filter=", 0) == 0) {
            const std::string f = arg.substr(19);
            hard_only = f.rfind("^hard/", 0) == 0 || f.rfind("hard/", 0) == 0;
        }
    }
    std::vector<Workload> workloads;
    if (!hard_only) {
        try {
            workloads.push_back(ground_plane_workload(2048, dir));
            workloads.push_back(random_workload(2048, kRandomRequests, dir));
            workloads.push_back(random_workload(256, kRandomRequests, dir));
        } catch (const std::exception& e) {
            std::fprintf(stderr, "batchtex_bench: %s\n", e.what());
            return 1;
        }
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
                                         Isa::Scalar, false, 1, off, false, false, off)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark((base + "scalar+tiled/threads:1").c_str(),
                                         bm_batchtex_tiled, &w, f, Isa::Scalar, false)
                ->Unit(benchmark::kMillisecond);
            for (Isa i : isas) {
                benchmark::RegisterBenchmark((base + isa_name(i) + "/threads:1").c_str(),
                                             bm_batchtex, &w, f, i, false, 1, off, false, false,
                                             off)
                    ->Unit(benchmark::kMillisecond);
                benchmark::RegisterBenchmark((base + isa_name(i) + "+tiled/threads:1").c_str(),
                                             bm_batchtex_tiled, &w, f, i, false)
                    ->Unit(benchmark::kMillisecond);
                if (i != Isa::SSE4)
                    benchmark::RegisterBenchmark((base + isa_name(i) + "+gather/threads:1").c_str(),
                                                 bm_batchtex, &w, f, i, true, 1, off, false, false,
                                                 off)
                        ->Unit(benchmark::kMillisecond);
            }
            const Isa best = isas.back();
            benchmark::RegisterBenchmark((base + isa_name(best) + "/threads:2").c_str(),
                                         bm_batchtex, &w, f, best, false, 2, off, false, false, off)
                ->UseRealTime()
                ->Unit(benchmark::kMillisecond);
            // What sorting by footprint cost buys and costs, and what auto routing saves.
            benchmark::RegisterBenchmark((base + isa_name(best) + "+plan/threads:1").c_str(),
                                         bm_batchtex, &w, f, best, false, 1, Plan::On, false, false,
                                         Plan::Off)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark((base + isa_name(best) + "+noplan/threads:1").c_str(),
                                         bm_batchtex, &w, f, best, false, 1, Plan::Off, false,
                                         false, Plan::Off)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark((base + isa_name(best) + "+locality/threads:1").c_str(),
                                         bm_batchtex, &w, f, best, false, 1, Plan::On, false, true,
                                         Plan::Off)
                ->Unit(benchmark::kMillisecond);
            // What sorting the whole batch by texture position buys and costs.
            benchmark::RegisterBenchmark((base + isa_name(best) + "+batchsort/threads:1").c_str(),
                                         bm_batchtex, &w, f, best, false, 1, off, false, false,
                                         Plan::On)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark((base + isa_name(best) + "+nobatchsort/threads:1").c_str(),
                                         bm_batchtex, &w, f, best, false, 1, off, false, false,
                                         Plan::Off)
                ->Unit(benchmark::kMillisecond);
            if (f == Filter::EWA || f == Filter::Aniso)
                benchmark::RegisterBenchmark((base + isa_name(best) + "+auto/threads:1").c_str(),
                                             bm_batchtex, &w, f, best, false, 1, Plan::Auto, true,
                                             false, off)
                    ->Unit(benchmark::kMillisecond);
        }
        for (OiioMode m : kAllOiioModes)
            benchmark::RegisterBenchmark(("oiio/" + w.name + "/" + oiio_mode_name(m)).c_str(),
                                         bm_oiio, &w, m, false)
                ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("oiio/" + w.name + "/trilinear/batched_api").c_str(), bm_oiio,
                                     &w, OiioMode::Trilinear, true)
            ->Unit(benchmark::kMillisecond);
        for (Isa i : isas)
            for (bool g : {false, true}) {
                if (g && i == Isa::SSE4) continue;
                benchmark::RegisterBenchmark(("roofline/" + w.name + "/" + impl_name(i, g)).c_str(),
                                             bm_roofline, &w, i, g)
                    ->Unit(benchmark::kMillisecond);
            }
    }
    if (!workloads.empty()) {
        try {
            register_format_benchmarks(workloads, dir, isas.back());
        } catch (const std::exception& e) {
            std::fprintf(stderr, "batchtex_bench: %s\n", e.what());
            return 1;
        }
    }
    // Hard inputs: every row of the table, every filter, scalar and the best ISA.
    static const std::vector<HardCase> hard = hard_cases();
    for (const HardCase& c : hard)
        for (Filter f : kAllFilters)
            for (Isa i : {Isa::Scalar, isas.back()})
                benchmark::RegisterBenchmark(hard_name(*c.row, f, i).c_str(), bm_hard, &c, f, i)
                    ->Unit(benchmark::kMicrosecond);
    CollectingReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    print_summary(workloads, isas);
    print_format_summary(
        [](const std::string& name) {
            const auto it = g_results.find(name);
            return it == g_results.end() ? 0.0 : it->second.ns;
        },
        isas.back());
    print_hard_summary(isas.back());
    benchmark::Shutdown();
    return 0;
}
