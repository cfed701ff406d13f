// The tile cache: tiles hold load_texture's bytes, the counters, the cap and its slack, the
// handle cap, and every fault (truncated and corrupt files, a file deleted or replaced after
// open, no file descriptor left). Many threads at once: tile_cache_threads_test.cpp.
#include "batchtex/tile_cache.h"

#include <cerrno>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <doctest/doctest.h>

#include "image/cached_texture.h"
#include "test_util.h"
#include "tile_cache_test_util.h"

using namespace batchtex;
using detail::AcquireResult;
using detail::CachedTexture;

namespace {

struct Case {
    const char* name;
    test::TiledFile file;
    LoadOptions opt;
    const char* ext = ".tx";
};

LoadOptions srgb8_as(TexelFormat f) {
    LoadOptions o;
    o.srgb8_format = f;
    return o;
}
// TIFF keeps no colour space but sRGB: its 8-bit data is sRGB unless this says raw.
LoadOptions raw8() {
    LoadOptions o;
    o.linearize_srgb = false;
    return o;
}
LoadOptions as_float() {
    LoadOptions o;
    o.keep_format = false;
    return o;
}

std::vector<Case> cases() {
    using OIIO::TypeDesc;
    std::vector<Case> c;
    c.push_back({"uint8 RGBA raw 300x37", {300, 37, 4, TypeDesc::UINT8, 64, 0, ""}, raw8()});
    c.push_back({"uint8 RGB sRGB as half", {300, 37, 3, TypeDesc::UINT8, 64, 0, "sRGB"}, {}});
    c.push_back({"uint8 RGBA sRGB kept as codes",
                 {130, 129, 4, TypeDesc::UINT8, 64, 0, ""},
                 srgb8_as(TexelFormat::UInt8)});
    c.push_back({"uint8 RGBA sRGB as uint16",
                 {77, 200, 4, TypeDesc::UINT8, 64, 0, "sRGB"},
                 srgb8_as(TexelFormat::UInt16)});
    c.push_back({"uint16 1 channel", {300, 37, 1, TypeDesc::UINT16, 64, 0, ""}, {}});
    c.push_back({"half 1 channel", {65, 300, 1, TypeDesc::HALF, 64, 0, ""}, {}});
    c.push_back({"float 3 channels", {300, 37, 3, TypeDesc::FLOAT, 64, 0, ""}, {}});
    c.push_back({"uint8 as float (keep_format off)",
                 {100, 70, 4, TypeDesc::UINT8, 64, 0, "sRGB"},
                 as_float()});
    c.push_back({"file tiles of 32", {300, 37, 4, TypeDesc::UINT8, 32, 0, ""}, raw8()});
    c.push_back({"file tiles of 128", {300, 137, 2, TypeDesc::HALF, 128, 0, ""}, {}});
    c.push_back({"mipmapped tiled EXR, half", {300, 37, 4, TypeDesc::HALF, 64, 0, ""}, {}, ".exr"});
    c.push_back({"mipmapped tiled EXR, float, tiles of 32",
                 {90, 45, 3, TypeDesc::FLOAT, 32, 0, ""},
                 {},
                 ".exr"});
    return c;
}

std::string write_case(const Case& c, const std::string& stem) {
    const std::string path = test::tmp_path(stem + c.ext);
    test::write_tiled_file(path, c.file);
    return path;
}

size_t resident_pages(const uint8_t* p, size_t bytes) {
    const size_t page = size_t(sysconf(_SC_PAGESIZE));
    std::vector<unsigned char> v((bytes + page - 1) / page);
    REQUIRE(::mincore(const_cast<uint8_t*>(p), bytes, v.data()) == 0);
    size_t n = 0;
    for (unsigned char c : v) n += c & 1;
    return n;
}

const uint8_t* tile_ptr(const CachedTexture& tex, uint32_t tile) {
    return tex.storage() + tex.levels().tile_offset(tile) * texel_format_size(tex.format());
}

}  // namespace

TEST_CASE("tile_cache: every tile holds load_texture's bytes, for every format and file layout") {
    int k = 0;
    for (const Case& c : cases()) {
        const std::string name = c.name;
        CAPTURE(name);
        const std::string path = write_case(c, "tc_formats_" + std::to_string(k++));
        const MipPyramid want = load_texture(path, c.opt);
        TileCache cache(size_t(64) << 20);
        CachedTexture tex(cache, path, c.opt);
        CHECK_FALSE(tex.is_open());
        tex.open();
        REQUIRE_FALSE(tex.whole_backing());
        CHECK(tex.format() == want.format());
        CHECK(tex.srgb_channels() == want.srgb_channels());
        CHECK(tex.nchannels() == want.nchannels());
        CHECK(tex.width() == want.width());
        CHECK(tex.height() == want.height());
        CHECK(tex.levels().nlevels() == want.nlevels());
        CHECK(reinterpret_cast<uintptr_t>(tex.storage()) % 4096 == 0);
        CHECK(tex.storage_bytes() >=
              (tex.levels().values() + MipPyramid::kTailPadding) * texel_format_size(tex.format()));
        const std::vector<uint32_t> tiles = test::all_tiles(tex);
        AcquireResult r;
        tex.acquire(tiles.data(), tiles.size(), r);
        REQUIRE_MESSAGE(r.ok(), (r.errors.empty() ? "" : r.errors[0]));
        size_t bad = 0;
        for (uint32_t t : tiles) bad += test::tile_mismatches(tex, want, t);
        CHECK(bad == 0);
        const TileCacheStats st = cache.stats();
        CHECK(st.tiles_read == tiles.size());
        CHECK(st.misses == tiles.size());
        CHECK(st.hits == 0);
        CHECK(st.evictions == 0);
        CHECK(st.failed_tiles == 0);
        CHECK(st.resident_bytes == tiles.size() * tex.tile_bytes());
        CHECK(st.pinned_tiles == tiles.size());
        CHECK(st.bytes_read >= size_t(want.width()) * want.height() * want.nchannels());
        tex.release(tiles.data(), tiles.size());
        CHECK(cache.stats().pinned_tiles == 0);
        tex.acquire(tiles.data(), tiles.size(), r);
        CHECK(r.ok());
        CHECK(cache.stats().hits == tiles.size());
        CHECK(cache.stats().tiles_read == tiles.size());
        tex.release(tiles.data(), tiles.size());
    }
}

TEST_CASE("tile_cache: a file tile of 128 is read whole and cut, once per cache tile") {
    test::TiledFile f{256, 128, 1, OIIO::TypeDesc::UINT8, 128, 0, ""};
    const std::string path = test::tmp_path("tc_tile128.tx");
    test::write_tiled_file(path, f);
    TileCache cache(size_t(16) << 20);
    CachedTexture tex(cache, path, raw8());
    tex.open();
    const uint32_t t0 = uint32_t(tex.levels().tile_index(0, 0, 0));
    AcquireResult r;
    tex.acquire(&t0, 1, r);
    REQUIRE(r.ok());
    CHECK(cache.stats().bytes_read == 128 * 128);  // the whole file tile, for one 64x64 tile
    tex.release(&t0, 1);
}

TEST_CASE("tile_cache: LRU eviction under a small cap, and evicted tiles leave memory") {
    test::TiledFile f{256, 256, 4, OIIO::TypeDesc::UINT8, 64, 0, ""};
    const std::string path = test::tmp_path("tc_lru.tx");
    test::write_tiled_file(path, f);
    const MipPyramid want = load_texture(path, raw8());
    const size_t tb = 64 * 64 * 4;
    TileCache cache(3 * tb);
    CachedTexture tex(cache, path, raw8());
    AcquireResult r;
    auto use = [&](uint32_t t) {
        tex.acquire(&t, 1, r);
        REQUIRE(r.ok());
        CHECK(test::tile_mismatches(tex, want, t) == 0);
        tex.release(&t, 1);
        CHECK(cache.stats().resident_bytes <= cache.max_bytes());
    };
    use(0), use(1), use(2);
    CHECK(cache.stats().evictions == 0);
    CHECK(resident_pages(tile_ptr(tex, 1), tb) == tb / 4096);
    use(0);  // a hit: 0 becomes the most recent, 1 the least
    CHECK(cache.stats().hits == 1);
    use(3);  // evicts 1
    CHECK(cache.stats().evictions == 1);
    CHECK_FALSE(tex.resident(1));
    CHECK(tex.resident(0));
    CHECK(tex.resident(2));
    CHECK(tex.resident(3));
    // MADV_DONTNEED gave the pages back: none resident, and they read zero.
    CHECK(resident_pages(tile_ptr(tex, 1), tb) == 0);
    CHECK(tile_ptr(tex, 1)[100] == 0);
    use(1);  // read again: evicts 2 (0 was used after 2)
    CHECK_FALSE(tex.resident(2));
    const TileCacheStats st = cache.stats();
    CHECK(st.evictions == 2);
    CHECK(st.tiles_read == 5);
    CHECK(st.misses == 5);
    CHECK(st.hits == 1);
    CHECK(st.resident_bytes == 3 * tb);
    CHECK(st.peak_bytes == 3 * tb);
}

TEST_CASE(
    "tile_cache: a cap smaller than one tile, and pins over the cap: exactly the pinned excess") {
    test::TiledFile f{256, 256, 4, OIIO::TypeDesc::UINT8, 64, 0, ""};
    const std::string path = test::tmp_path("tc_tiny.tx");
    test::write_tiled_file(path, f);
    const MipPyramid want = load_texture(path, raw8());
    const size_t tb = 64 * 64 * 4;
    TileCache cache(100);  // less than one tile
    CachedTexture tex(cache, path, raw8());
    AcquireResult r;
    const std::vector<uint32_t> five = {0, 1, 2, 3, 4};
    tex.acquire(five.data(), five.size(), r);
    REQUIRE(r.ok());
    for (uint32_t t : five) CHECK(test::tile_mismatches(tex, want, t) == 0);
    CHECK(cache.stats().resident_bytes == 5 * tb);  // pinned: over the cap by them all
    CHECK(cache.stats().peak_bytes == 5 * tb);
    tex.release(five.data(), five.size());
    CHECK(cache.stats().resident_bytes == 0);  // the slack ends with the release
    CHECK(cache.stats().evictions == 5);
    // A cap of 2.5 tiles with 4 pinned: 4 resident (every unpinned one dropped), then 2.
    TileCache cache2(tb * 5 / 2);
    CachedTexture tex2(cache2, path, raw8());
    const std::vector<uint32_t> two = {5, 6}, four = {0, 1, 2, 3};
    tex2.acquire(two.data(), two.size(), r);
    tex2.release(two.data(), two.size());
    CHECK(cache2.stats().resident_bytes == 2 * tb);
    tex2.acquire(four.data(), four.size(), r);
    REQUIRE(r.ok());
    CHECK(cache2.stats().resident_bytes == 4 * tb);
    CHECK(cache2.stats().evictions == 2);
    tex2.release(four.data(), four.size());
    CHECK(cache2.stats().resident_bytes == 2 * tb);
    CHECK(cache2.stats().peak_bytes == 4 * tb);
}

TEST_CASE("tile_cache: a tile listed twice is pinned once; misuse throws") {
    test::TiledFile f{100, 100, 1, OIIO::TypeDesc::UINT8, 64, 0, ""};
    const std::string path = test::tmp_path("tc_misuse.tx");
    test::write_tiled_file(path, f);
    TileCache cache(size_t(1) << 20);
    CachedTexture tex(cache, path);
    AcquireResult r;
    const std::vector<uint32_t> twice = {2, 2, 0};
    tex.acquire(twice.data(), twice.size(), r);
    CHECK(cache.stats().pinned_tiles == 2);
    CHECK(cache.stats().misses == 2);
    tex.release(twice.data(), twice.size());
    CHECK(cache.stats().pinned_tiles == 0);
    const uint32_t past = uint32_t(tex.levels().tiles());
    CHECK(test::error_of([&] { tex.acquire(&past, 1, r); }).find("out of range") !=
          std::string::npos);
    const uint32_t zero = 0;
    CHECK(test::error_of([&] { tex.release(&zero, 1); }).find("not pinned") != std::string::npos);
}

TEST_CASE("tile_cache: scanline files and partial mip chains are loaded whole, outside the cap") {
    const std::string scan = test::tmp_path("tc_scanline.tif");
    test::write_tiled_file(scan, {120, 50, 3, OIIO::TypeDesc::UINT8, 0, 1, ""});
    const std::string partial = test::tmp_path("tc_partial.tx");
    test::write_tiled_file(partial, {120, 50, 3, OIIO::TypeDesc::HALF, 64, 3, ""});
    TileCache cache(4096);
    size_t backing = 0;
    for (const std::string& path : {scan, partial}) {
        CAPTURE(path);
        const MipPyramid want = load_texture(path);
        CachedTexture tex(cache, path);
        tex.open();
        CHECK(tex.whole_backing());
        const std::vector<uint32_t> tiles = test::all_tiles(tex);
        AcquireResult r;
        tex.acquire(tiles.data(), tiles.size(), r);
        CHECK(r.ok());
        size_t bad = 0;
        for (uint32_t t : tiles) bad += test::tile_mismatches(tex, want, t);
        CHECK(bad == 0);
        tex.release(tiles.data(), tiles.size());
        backing = tex.levels().values() * texel_format_size(tex.format());
        CHECK(cache.stats().backing_bytes == backing);
        CHECK(cache.stats().backing_textures == 1);
    }
    const TileCacheStats st = cache.stats();
    CHECK(st.backing_bytes == 0);  // both gone with their textures
    CHECK(st.resident_bytes == 0);
    CHECK(st.tiles_read == 0);
}

TEST_CASE(
    "tile_cache: a file that cannot be opened fails every tile, remembered, and open() throws") {
    TileCache cache(size_t(1) << 20);
    const std::string path = test::tmp_path("tc_missing.tx");
    std::filesystem::remove(path);
    CachedTexture tex(cache, path);
    AcquireResult r;
    const std::vector<uint32_t> tiles = {0, 3};
    tex.acquire(tiles.data(), tiles.size(), r);
    CHECK(r.failed == tiles);
    REQUIRE(r.errors.size() == 1);
    CHECK(r.errors[0].find(path) != std::string::npos);
    // Remembered: the file appearing later does not change the answer.
    test::write_tiled_file(path, {100, 100, 1, OIIO::TypeDesc::UINT8, 64, 0, ""});
    CHECK(test::error_of([&] { tex.open(); }).find(path) != std::string::npos);
    tex.release(tiles.data(), tiles.size());  // not open: nothing to release
    CHECK(cache.stats().failed_tiles == 2);
    CHECK(cache.stats().open_files == 0);
}
