// The tile cache: reading a whole texture tile by tile against load_texture, the cost of
// an acquire whose tiles are all resident, and a cap far below the working set (every
// acquire evicts and reads), and the check of each tile's deflate stream alone. Two
// 1024x1024 RGBA 8-bit .tx (64x64 tiles, zip, every MIP level), written at start: white
// noise, and smooth content.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fcntl.h>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <benchmark/benchmark.h>

#include "batchtex/image.h"
#include "batchtex/tile_cache.h"

#include "base/rng.h"
#include "image/cached_texture.h"
#include "image/tiff_tiles.h"

using namespace batchtex;

namespace {

LoadOptions raw8() {
    LoadOptions o;
    o.linearize_srgb = false;  // the file's codes as they are (uint8 storage)
    return o;
}

// Content 0: white noise (zlib stores it nearly as is); 1: smooth waves with a little noise
// (compresses about 3:1, as photographic textures do).
std::string write_texture(int content) {
    const std::string p = "/tmp/batchtex_bench_tile_cache_" + std::to_string(::getpid()) + "_" +
                          std::to_string(content) + ".tx";
    auto out = OIIO::ImageOutput::create(p);
    SplitMix64 rng{7};
    for (int w = 1024, m = 0;; w = w / 2, ++m) {
        OIIO::ImageSpec spec(w, w, 4, OIIO::TypeDesc::UINT8);
        spec.tile_width = spec.tile_height = 64;
        spec.alpha_channel = 3;
        spec.attribute("compression", "zip");
        spec.attribute("textureformat", "Plain Texture");
        out->open(p, spec, m == 0 ? OIIO::ImageOutput::Create : OIIO::ImageOutput::AppendSubimage);
        std::vector<uint8_t> v(size_t(w) * w * 4);
        for (size_t i = 0; i < v.size(); ++i) {
            const size_t x = (i / 4) % size_t(w), y = (i / 4) / size_t(w), c = i % 4;
            const double wave = 0.5 + 0.4 * std::sin(0.05 * double(x) * (1.0 + double(c))) *
                                          std::cos(0.03 * double(y));
            v[i] = content == 0 ? uint8_t(rng.next() >> 56)
                                : uint8_t(std::min(255.0, wave * 250.0 + double(rng.next() >> 61)));
        }
        out->write_image(OIIO::TypeDesc::UINT8, v.data());
        if (w == 1) break;
    }
    out->close();
    return p;
}

const std::string& texture_file(int content = 0) {
    static const std::string paths[2] = {write_texture(0), write_texture(1)};
    return paths[content];
}

std::vector<uint32_t> all_tiles(const detail::CachedTexture& tex) {
    std::vector<uint32_t> t(tex.levels().tiles());
    for (size_t i = 0; i < t.size(); ++i) t[i] = uint32_t(i);
    return t;
}

void BM_load_texture(benchmark::State& state) {
    const std::string& path = texture_file(int(state.range(0)));
    for (auto _ : state) {
        MipPyramid p = load_texture(path, raw8());
        benchmark::DoNotOptimize(p.raw());
    }
}
BENCHMARK(BM_load_texture)->ArgName("smooth")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Every tile of a fresh cache, read with `threads` reading threads (0: oneTBB's default).
void BM_cold_all_tiles(benchmark::State& state) {
    const std::string& path = texture_file(int(state.range(1)));
    size_t tiles = 0;
    for (auto _ : state) {
        TileCache cache(size_t(1) << 30);
        cache.set_read_threads(int(state.range(0)));
        cache.set_check_deflate(state.range(2) != 0);
        detail::CachedTexture tex(cache, path, raw8());
        tex.open();
        const std::vector<uint32_t> t = all_tiles(tex);
        detail::AcquireResult r;
        tex.acquire(t.data(), t.size(), r);
        if (!r.ok()) state.SkipWithError(r.errors[0].c_str());
        tex.release(t.data(), t.size());
        tiles += t.size();
    }
    state.SetItemsProcessed(int64_t(tiles));
}
BENCHMARK(BM_cold_all_tiles)
    ->ArgNames({"threads", "smooth", "check"})
    ->Args({1, 0, 1})
    ->Args({0, 0, 1})
    ->Args({1, 0, 0})
    ->Args({1, 1, 1})
    ->Args({1, 1, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The cache's second inflate of every tile's deflate stream, to its checksum (part of each
// cold read above), alone.
void BM_deflate_check(benchmark::State& state) {
    const std::string& path = texture_file(int(state.range(0)));
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    detail::TiffTileIndex index;
    std::string why;
    if (!detail::read_tiff_tile_index(fd, index, why)) state.SkipWithError(why.c_str());
    size_t tiles = 0;
    for (auto _ : state)
        for (const auto& d : index.directories)
            for (size_t t = 0; t < d.offsets.size(); ++t, ++tiles)
                if (!detail::check_deflate_tile(fd, d, t).empty()) state.SkipWithError("damaged");
    ::close(fd);
    state.SetItemsProcessed(int64_t(tiles));
}
BENCHMARK(BM_deflate_check)->ArgName("smooth")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The rebuilt-sum check alone over every whole tile: the predictor applied again to texels
// read once beforehand (as the cache reads them, raw uint8), the Adler-32, and the reads of
// each stream's header and trailer.
void BM_tile_sum_check(benchmark::State& state) {
    const std::string& path = texture_file(int(state.range(0)));
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    detail::TiffTileIndex index;
    std::string why;
    if (!detail::read_tiff_tile_index(fd, index, why)) state.SkipWithError(why.c_str());
    struct WholeTile {
        size_t level, tile;
        std::vector<uint8_t> texels;
    };
    std::vector<WholeTile> tiles;
    {
        auto in = OIIO::ImageInput::open(path);
        for (size_t l = 0; l < index.directories.size(); ++l) {
            const auto& d = index.directories[l];
            for (int ty = 0; ty + d.tile_height <= d.height; ty += d.tile_height)
                for (int tx = 0; tx + d.tile_width <= d.width; tx += d.tile_width) {
                    WholeTile t{l,
                                size_t(ty / d.tile_height) * size_t(d.width / d.tile_width) +
                                    size_t(tx / d.tile_width),
                                std::vector<uint8_t>(size_t(d.tile_width) * d.tile_height * 4)};
                    if (!in->read_tiles(0, int(l), tx, tx + d.tile_width, ty, ty + d.tile_height, 0,
                                        1, 0, 4, OIIO::TypeDesc::UINT8, t.texels.data()))
                        state.SkipWithError("cannot read a tile");
                    tiles.push_back(std::move(t));
                }
        }
    }
    for (auto _ : state)
        for (const WholeTile& t : tiles) {
            const auto& d = index.directories[t.level];
            const uint32_t sum = detail::tile_adler32(d, t.texels.data(), size_t(d.tile_width) * 4);
            if (!detail::check_tile_adler32(fd, d, t.tile, sum).empty())
                state.SkipWithError("sum missed");
        }
    ::close(fd);
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(tiles.size()));
}
BENCHMARK(BM_tile_sum_check)->ArgName("smooth")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// An acquire and release of 64 resident tiles: the bookkeeping alone.
void BM_warm_acquire(benchmark::State& state) {
    TileCache cache(size_t(1) << 30);
    detail::CachedTexture tex(cache, texture_file(), raw8());
    tex.open();
    const std::vector<uint32_t> all = all_tiles(tex);
    detail::AcquireResult r;
    tex.acquire(all.data(), all.size(), r);
    tex.release(all.data(), all.size());
    const std::vector<uint32_t> t(all.begin(), all.begin() + 64);
    for (auto _ : state) {
        tex.acquire(t.data(), t.size(), r);
        tex.release(t.data(), t.size());
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * 64);
}
BENCHMARK(BM_warm_acquire);

// Random sets of 16 tiles under a cap of 32 tiles (of 341): nearly every tile a miss and an
// eviction, on the calling thread.
void BM_thrash(benchmark::State& state) {
    TileCache cache(32 * 64 * 64 * 4);
    cache.set_read_threads(1);
    detail::CachedTexture tex(cache, texture_file(), raw8());
    tex.open();
    const size_t n = tex.levels().tiles();
    SplitMix64 rng{3};
    std::vector<uint32_t> t(16);
    detail::AcquireResult r;
    for (auto _ : state) {
        for (uint32_t& x : t) x = uint32_t(rng.next() % n);
        tex.acquire(t.data(), t.size(), r);
        tex.release(t.data(), t.size());
    }
    const TileCacheStats st = cache.stats();
    state.counters["miss_rate"] = double(st.misses) / double(st.hits + st.misses);
    state.SetItemsProcessed(int64_t(state.iterations()) * 16);
}
BENCHMARK(BM_thrash)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    texture_file();
    benchmark::RunSpecifiedBenchmarks();
    std::remove(texture_file(0).c_str());
    std::remove(texture_file(1).c_str());
    return 0;
}
