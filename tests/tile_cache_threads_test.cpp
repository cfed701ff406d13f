// Many threads on one tile cache: eight threads acquire random tile sets of three textures
// under a cap of a few tiles (constant eviction, tiles read by one thread and waited for by
// others), every acquired tile checked against load_texture. Part of batchtex_tsan_tests, so
// the TSan stage of tools/test.sh runs it under ThreadSanitizer.
#include <atomic>
#include <thread>

#include <doctest/doctest.h>

#include "batchtex/tile_cache.h"

#include "image/cached_texture.h"
#include "test_util.h"
#include "tile_cache_test_util.h"

using namespace batchtex;

namespace {

// Under ThreadSanitizer a call's reads stay on its thread, and OIIO uses no thread pool of its
// own: neither Debian's oneTBB nor OIIO is instrumented, so TSan cannot see their
// hand-overs (see concurrency_test.cpp; OIIO's pool, writing the test files, was reported
// so). The other stages read in parallel over oneTBB.
#if defined(__SANITIZE_THREAD__)
constexpr bool kTsan = true;
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
constexpr bool kTsan = true;
#else
constexpr bool kTsan = false;
#endif
#else
constexpr bool kTsan = false;
#endif
constexpr int kReadThreads = kTsan ? 1 : 0;

}  // namespace

TEST_CASE("tsan: eight threads acquire random tiles of three textures under a tiny cap") {
    const test::TiledFile files[] = {
        {300, 37, 4, OIIO::TypeDesc::UINT8, 64, 0, "", "zip", 41},
        {200, 190, 1, OIIO::TypeDesc::HALF, 32, 0, "", "zip", 42},
        {130, 70, 3, OIIO::TypeDesc::FLOAT, 64, 0, "", "zip", 43},
    };
    if (kTsan) OIIO::attribute("threads", 1);
    LoadOptions raw;
    raw.linearize_srgb = false;
    std::vector<std::string> paths;
    std::vector<MipPyramid> want;
    for (size_t i = 0; i < 3; ++i) {
        paths.push_back(test::tmp_path("tc_threads_" + std::to_string(i) + ".tx"));
        test::write_tiled_file(paths.back(), files[i]);
        want.push_back(load_texture(paths.back(), raw));
    }
    constexpr int kThreads = 8, kIterations = 40, kMaxTiles = 4;
    for (const int max_open_files : {100, 2}) {
        CAPTURE(max_open_files);
        const size_t largest_tile = 64 * 64 * 3 * 4;
        TileCache cache(3 * largest_tile, max_open_files);
        cache.set_read_threads(kReadThreads);
        std::vector<std::unique_ptr<detail::CachedTexture>> tex;
        for (const std::string& p : paths)
            tex.push_back(std::make_unique<detail::CachedTexture>(cache, p, raw));
        std::atomic<size_t> mismatches{0}, failures{0}, acquired{0}, over_open{0};
        std::vector<std::thread> threads;
        for (int k = 0; k < kThreads; ++k)
            threads.emplace_back([&, k] {
                test::Rng rng(uint64_t(1000 + k));
                detail::AcquireResult r;
                for (int it = 0; it < kIterations; ++it) {
                    const size_t i = size_t(rng.uniform() * 3) % 3;
                    detail::CachedTexture& t = *tex[i];
                    t.open();  // concurrent first opens too
                    const size_t ntiles = t.levels().tiles();
                    std::vector<uint32_t> set(1 + size_t(rng.uniform() * kMaxTiles) % kMaxTiles);
                    for (uint32_t& x : set)
                        x = uint32_t(size_t(rng.uniform() * double(ntiles)) % ntiles);
                    t.acquire(set.data(), set.size(), r);
                    failures += r.failed.size();
                    std::sort(set.begin(), set.end());
                    set.erase(std::unique(set.begin(), set.end()), set.end());
                    acquired += set.size();
                    for (uint32_t x : set) mismatches += test::tile_mismatches(t, want[i], x);
                    if (cache.stats().open_files > size_t(max_open_files)) ++over_open;
                    t.release(set.data(), set.size());
                }
            });
        for (std::thread& th : threads) th.join();
        CHECK(mismatches == 0);
        CHECK(failures == 0);
        CHECK(over_open == 0);
        const TileCacheStats st = cache.stats();
        CHECK(st.hits + st.misses == acquired);
        CHECK(st.tiles_read == st.misses);
        CHECK(st.failed_tiles == 0);
        CHECK(st.evictions > 0);
        CHECK(st.pinned_tiles == 0);
        CHECK(st.resident_bytes <= cache.max_bytes());
        // Over the cap only by what the threads pinned at once.
        CHECK(st.peak_bytes <=
              std::max(cache.max_bytes(), size_t(kThreads * kMaxTiles) * largest_tile));
        CHECK(st.open_files <= size_t(max_open_files));
    }
}

TEST_CASE("tsan: four threads acquiring the same tiles at once read each tile once") {
    if (kTsan) OIIO::attribute("threads", 1);
    const std::string path = test::tmp_path("tc_threads_same.tx");
    test::write_tiled_file(path, {300, 200, 4, OIIO::TypeDesc::UINT8, 64, 0, "", "zip", 51});
    LoadOptions raw;
    raw.linearize_srgb = false;
    const MipPyramid want = load_texture(path, raw);
    for (int round = 0; round < 3; ++round) {
        TileCache cache(size_t(64) << 20);
        cache.set_read_threads(kReadThreads);
        detail::CachedTexture tex(cache, path, raw);
        constexpr int kThreads = 4;
        std::atomic<int> ready{0};
        std::atomic<size_t> mismatches{0}, failures{0};
        size_t ntiles = 0;
        std::vector<std::thread> threads;
        for (int k = 0; k < kThreads; ++k)
            threads.emplace_back([&] {
                ++ready;
                while (ready.load() < kThreads) std::this_thread::yield();
                tex.open();
                const std::vector<uint32_t> tiles = test::all_tiles(tex);
                detail::AcquireResult r;
                tex.acquire(tiles.data(), tiles.size(), r);
                failures += r.failed.size();
                for (uint32_t t : tiles) mismatches += test::tile_mismatches(tex, want, t);
                tex.release(tiles.data(), tiles.size());
            });
        for (std::thread& th : threads) th.join();
        ntiles = tex.levels().tiles();
        CHECK(mismatches == 0);
        CHECK(failures == 0);
        const TileCacheStats st = cache.stats();
        CHECK(st.tiles_read == ntiles);  // never twice, whoever read it
        CHECK(st.misses == ntiles);
        CHECK(st.hits == (kThreads - 1) * ntiles);
        CHECK(st.file_opens >= 1);
    }
}
