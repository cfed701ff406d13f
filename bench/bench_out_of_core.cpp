// Out of core: 32 textures of 2048^2 8-bit RGBA .tx (maketx style: 64x64 tiles, zip, box
// mips; about 700 MB as pyramids), 1M random requests over all of them (a uniform texture
// each, footprints as the random workload's), through batchtex's tile cache and through
// OIIO's TextureSystem with max_memory_MB at the same cap (64 and 256 MiB). Both hold the
// 8-bit texels as they are (no sRGB decode: OIIO's lookups return the stored values).
// Per iteration: the time, the tiles and bytes read, the distinct tiles the batch touches,
// the peak of the cache and the process's resident memory (and its growth over the call's
// start: the cache, the call's scratch).
//
// Also the coherent case: the ground plane (640 x 400) on one 2048^2 .tx, through a cache
// that holds it against the same file loaded whole.
//
// Items are requests: ns/request = 1e9 / items_per_second. OIIO misses the cache on most
// random lookups (a tile read and inflated for each), so it runs the first
// --oiio-requests of the batch (default 65536) and its rate is per request as ours.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <sys/stat.h>
#include <vector>

#include <benchmark/benchmark.h>

#include "batchtex/batchtex.h"

#include "base/rng.h"
#include "report/oiio_texture.h"
#include "report/scene.h"
#include "tile_footprint.h"
#include "workloads.h"

namespace {

using namespace batchtex;
using namespace batchtex::bench;

constexpr int kTextures = 32;
constexpr int kSize = 2048;
constexpr size_t kRequests = 1000000;
size_t g_oiio_requests = 65536;

bool exists(const std::string& f) {
    struct stat st;
    return ::stat(f.c_str(), &st) == 0;
}

// Resident memory of the process, MiB (/proc/self/statm).
double rss_mb() {
    std::ifstream f("/proc/self/statm");
    size_t pages = 0, resident = 0;
    f >> pages >> resident;
    return double(resident) * 4096.0 / double(1 << 20);
}

// Texture k: a checker of its own period with 8-bit-scale noise on top (so zip has real
// work, as on photographic textures), values in [0, 1].
Image texture(int k) {
    Image img = checkerboard_texture(kSize, 8 + 3 * k, 2);
    SplitMix64 rng{uint64_t(1000 + k)};
    for (float& v : img.texels) v = std::clamp(v * 0.8f + 0.2f * float(rng.uniform()), 0.0f, 1.0f);
    return img;
}

struct OocWorkload {
    std::vector<std::string> files;
    RequestArrays req;
    std::vector<TextureHandle> handles;
    std::vector<uint32_t> handles32;
};

const OocWorkload& workload(const std::string& dir) {
    static const OocWorkload w = [&] {
        OocWorkload o;
        const std::string sub = dir + "/ooc";
        ::mkdir(sub.c_str(), 0755);
        for (int k = 0; k < kTextures; ++k) {
            const std::string f = sub + "/tex" + std::to_string(k) + ".tx";
            if (!exists(f)) {
                std::fprintf(stderr, "bench: writing %s (once)\n", f.c_str());
                write_tx(texture(k), f, Wrap::Periodic, Wrap::Periodic, /*eight_bit=*/true);
            }
            o.files.push_back(f);
        }
        o.req = random_requests(kRequests, 777);
        SplitMix64 rng{4242};
        for (size_t i = 0; i < kRequests; ++i) {
            o.handles.push_back(TextureHandle(rng.uniform() * kTextures));
            o.handles32.push_back(o.handles.back());
        }
        return o;
    }();
    return w;
}

LoadOptions raw8() {
    LoadOptions lo;
    lo.linearize_srgb = false;  // the stored 8-bit values, as OIIO returns them
    return lo;
}

// Distinct tiles the batch touches (the union of every request's tiles).
size_t distinct_tiles(const OocWorkload& w, const TextureOpt& opt) {
    std::vector<std::vector<uint8_t>> seen(kTextures);
    const TiledLevels levels(kSize, kSize, 4);
    const detail::TileGeometry geometry(kSize, kSize);
    std::vector<uint32_t> tiles;
    size_t count = 0;
    for (size_t i = 0; i < w.req.size(); ++i) {
        tiles.clear();
        detail::request_tiles(geometry.view, levels, opt, w.req.s[i], w.req.t[i], w.req.dsdx[i],
                              w.req.dtdx[i], w.req.dsdy[i], w.req.dtdy[i], tiles);
        std::vector<uint8_t>& s = seen[w.handles[i]];
        if (s.empty()) s.assign(levels.tiles(), 0);
        for (uint32_t t : tiles) count += !s[t], s[t] = 1;
    }
    return count;
}

// check: the cache's deflate check (on by default; OIIO has none).
void bm_batchtex(benchmark::State& st, const std::string& dir, Filter f, int cap_mb, int threads,
                 bool check) {
    const OocWorkload& w = workload(dir);
    TextureOpt opt;
    opt.filter = f;
    const double rss_base = rss_mb();  // the workload's arrays, the libraries
    auto cache = std::make_shared<TileCache>(size_t(cap_mb) << 20);
    cache->set_read_threads(threads);
    cache->set_check_deflate(check);
    TextureSet set(cache);
    for (const std::string& file : w.files) set.add_file(file, TextureParams{}, raw8());
    std::vector<float> out(4 * w.req.size());
    SampleConfig config;
    config.threads = threads;
    for (auto _ : st) {
        const SetSampleReport r =
            sample(set, opt, w.req.view(), w.handles.data(), 0, 4, out.data(), config);
        if (r.filled()) st.SkipWithError("requests filled");
        benchmark::DoNotOptimize(out.data());
    }
    const TileCacheStats s = cache->stats();
    const double iters = double(st.iterations());
    st.counters["tiles_read"] = double(s.tiles_read) / iters;
    st.counters["MB_read"] = double(s.bytes_read) / iters / double(1 << 20);
    st.counters["peak_MB"] = double(s.peak_bytes) / double(1 << 20);
    st.counters["rss_MB"] = rss_mb();
    st.counters["rss_growth_MB"] = rss_mb() - rss_base;
    st.counters["distinct_tiles"] = double(distinct_tiles(w, opt));
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(w.req.size()));
}

// One thread against two on the same batch, adjacent in one process: each iteration runs the
// whole batch on one thread, then on two, each from a fresh cache (the files in the page
// cache alike), so that a shared machine's drift weighs on both alike. Counters: each
// call's milliseconds and their ratio.
void bm_scaling(benchmark::State& st, const std::string& dir, Filter f, int cap_mb) {
    const OocWorkload& w = workload(dir);
    TextureOpt opt;
    opt.filter = f;
    std::vector<float> out(4 * w.req.size());
    double ms[2] = {0.0, 0.0};
    for (auto _ : st) {
        for (int threads : {1, 2}) {
            auto cache = std::make_shared<TileCache>(size_t(cap_mb) << 20);
            cache->set_read_threads(threads);
            TextureSet set(cache);
            for (const std::string& file : w.files) set.add_file(file, TextureParams{}, raw8());
            SampleConfig config;
            config.threads = threads;
            const auto t0 = std::chrono::steady_clock::now();
            const SetSampleReport r =
                sample(set, opt, w.req.view(), w.handles.data(), 0, 4, out.data(), config);
            ms[threads - 1] +=
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count();
            if (r.filled()) st.SkipWithError("requests filled");
            benchmark::DoNotOptimize(out.data());
        }
    }
    const double iters = double(st.iterations());
    st.counters["ms_1_thread"] = ms[0] / iters;
    st.counters["ms_2_threads"] = ms[1] / iters;
    st.counters["speedup"] = ms[0] / ms[1];
}

void bm_oiio(benchmark::State& st, const std::string& dir, OiioMode mode, int cap_mb) {
    const OocWorkload& w = workload(dir);
    const double rss_base = rss_mb();
    OiioTextureSet oiio(w.files, double(cap_mb), 100, Wrap::Periodic, Wrap::Periodic);
    const size_t n = std::min(g_oiio_requests, w.req.size());
    SampleRequests req = w.req.view();
    req.n = n;
    std::vector<float> out(4 * n);
    for (auto _ : st) {
        oiio.sample(mode, req, w.handles32.data(), 4, out.data());
        benchmark::DoNotOptimize(out.data());
    }
    const OiioTextureSet::Stats s = oiio.stats();
    const double iters = double(st.iterations());
    // Per iteration of n requests, and scaled to the whole batch for comparison.
    st.counters["tiles_read"] = double(s.tiles_read) / iters;
    st.counters["tiles_read_per_1M"] = double(s.tiles_read) / iters * 1e6 / double(n);
    st.counters["MB_read"] = double(s.bytes_read) / iters / double(1 << 20);
    st.counters["rss_MB"] = rss_mb();
    st.counters["rss_growth_MB"] = rss_mb() - rss_base;
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
}

// The coherent ground plane: the same .tx through a cache that holds it, and loaded whole.
struct GroundWorkload {
    std::string file;
    RequestArrays req;
};

const GroundWorkload& ground(const std::string& dir) {
    static const GroundWorkload g = [&] {
        GroundWorkload w;
        GroundPlane::Params p;
        p.texture_size = kSize;
        p.checks = 64;
        p.line_width = 4;
        const GroundPlane scene(p);
        w.file = dir + "/ooc/ground" + std::to_string(kSize) + "-8bit.tx";
        if (!exists(w.file))
            write_tx(scene.texture(), w.file, Wrap::Periodic, Wrap::Periodic, true);
        w.req = compact_hits(scene.requests());
        return w;
    }();
    return g;
}

// cap_mb 0: loaded whole; 256: a cap the texture (22 MB) is resident whole under; 48: the
// per-request path (over a quarter of the cap), the texture still fitting. tiled: loaded
// whole and copied to the tiled layout the cache holds (cap_mb 0): what the kernels' tiled
// addressing costs, apart from the cache's own work.
void bm_ground(benchmark::State& st, const std::string& dir, Filter f, int cap_mb, bool tiled) {
    const GroundWorkload& g = ground(dir);
    TextureOpt opt;
    opt.filter = f;
    const bool cached = cap_mb > 0;
    std::shared_ptr<TileCache> cache;
    if (cached) cache = std::make_shared<TileCache>(size_t(cap_mb) << 20);
    TextureSet set = cached ? TextureSet(cache) : TextureSet();
    if (tiled)
        set.add(g.file, load_texture(g.file, raw8()).tiled());
    else
        set.add_file(g.file, TextureParams{}, raw8());
    std::vector<float> out(4 * g.req.size());
    const SampleConfig config{1};
    sample(set, opt, g.req.view(), nullptr, 0, 4, out.data(), config);  // tiles read once
    for (auto _ : st) {
        sample(set, opt, g.req.view(), nullptr, 0, 4, out.data(), config);
        benchmark::DoNotOptimize(out.data());
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(g.req.size()));
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<char*> args;
    std::vector<std::string> values;
    const std::string dir = take_bench_args(argc, argv, args, {"--oiio-requests"}, &values);
    if (!values[0].empty()) g_oiio_requests = size_t(std::stoull(values[0]));
    int bargc = int(args.size());
    benchmark::Initialize(&bargc, args.data());
    const Filter filters[] = {Filter::Trilinear, Filter::Aniso, Filter::EWA};
    for (int cap : {64, 256}) {
        for (Filter f : filters)
            for (int threads : {1, 2})
                for (bool check : {true, false}) {
                    if (!check && threads == 2) continue;
                    benchmark::RegisterBenchmark(
                        ("ooc/" + std::string(filter_name(f)) + "/cap" + std::to_string(cap) +
                         "/batchtex" + (check ? "" : "+nocheck") +
                         "/threads:" + std::to_string(threads))
                            .c_str(),
                        bm_batchtex, dir, f, cap, threads, check)
                        ->Unit(benchmark::kMillisecond)
                        ->UseRealTime();
                }
        for (OiioMode m : {OiioMode::Trilinear, OiioMode::Aniso})
            benchmark::RegisterBenchmark(
                ("ooc/oiio_" + std::string(oiio_mode_name(m)) + "/cap" + std::to_string(cap))
                    .c_str(),
                bm_oiio, dir, m, cap)
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime();
    }
    for (int cap : {64, 256})
        for (Filter f : filters)
            benchmark::RegisterBenchmark(("ooc_scaling/" + std::string(filter_name(f)) + "/cap" +
                                          std::to_string(cap) + "/batchtex")
                                             .c_str(),
                                         bm_scaling, dir, f, cap)
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime();
    for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA})
        for (int cap : {0, -1, 256, 48}) {
            const char* how = cap == 0     ? "/memory"
                              : cap == -1  ? "/memory_tiled"
                              : cap == 256 ? "/cached"
                                           : "/cached_per_request";
            benchmark::RegisterBenchmark(
                ("ooc/ground/" + std::string(filter_name(f)) + how).c_str(), bm_ground, dir, f,
                std::max(cap, 0), cap == -1)
                ->Unit(benchmark::kMillisecond);
        }
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
