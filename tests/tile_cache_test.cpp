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
#include <zlib.h>

#include <doctest/doctest.h>

#include "image/cached_texture.h"
#include "image/texture_input.h"
#include "image/tiff_tiles.h"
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
    c.push_back({"6 channels, past 4 dropped", {100, 50, 6, TypeDesc::UINT16, 64, 0, ""}, {}});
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

// The first error of an acquire, or "", as a message (a named object: doctest's message
// keeps a reference to it).
std::string first_error(const AcquireResult& r) {
    return r.errors.empty() ? std::string() : r.errors[0];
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
        REQUIRE_MESSAGE(r.ok(), first_error(r));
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

namespace {

// Overwrites `n` bytes at `at` of a file with a fixed pattern.
void overwrite(const std::string& path, size_t at, size_t n, uint8_t byte) {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    REQUIRE(f);
    f.seekp(std::streamoff(at));
    const std::vector<char> junk(n, char(byte));
    f.write(junk.data(), std::streamsize(n));
}

void copy_file(const std::string& from, const std::string& to) {
    std::filesystem::copy_file(from, to, std::filesystem::copy_options::overwrite_existing);
}

// Acquires every tile; returns the tiles that failed, checks the others against `want`.
std::vector<uint32_t> acquire_all(CachedTexture& tex, const MipPyramid& want, AcquireResult& r) {
    REQUIRE_NOTHROW(tex.open());
    const std::vector<uint32_t> tiles = test::all_tiles(tex);
    tex.acquire(tiles.data(), tiles.size(), r);
    size_t bad = 0;
    for (uint32_t t : tiles)
        if (!std::binary_search(r.failed.begin(), r.failed.end(), t))
            bad += test::tile_mismatches(tex, want, t);
    CHECK(bad == 0);
    tex.release(tiles.data(), tiles.size());
    return r.failed;
}

}  // namespace

TEST_CASE("tile_cache: corrupt zlib data in a .tx fails those tiles, naming the file") {
    const std::string good = test::tmp_path("tc_corrupt_good.tx");
    const std::string path = test::tmp_path("tc_corrupt.tx");
    test::write_tiled_file(good, {256, 128, 4, OIIO::TypeDesc::UINT8, 64, 0, ""});
    const MipPyramid want = load_texture(good, raw8());
    for (uint8_t byte : {uint8_t(0xff), uint8_t(0x00), uint8_t(0x5a)}) {
        CAPTURE(int(byte));
        copy_file(good, path);
        overwrite(path, 3000, 2000, byte);  // inside level 0's first tiles
        TileCache cache(size_t(16) << 20);
        CachedTexture tex(cache, path, raw8());
        AcquireResult r;
        const std::vector<uint32_t> failed = acquire_all(tex, want, r);
        CHECK(!failed.empty());
        CHECK(failed.size() < 3);
        REQUIRE(r.errors.size() == 1);
        CHECK(r.errors[0].find(path) != std::string::npos);
        const TileCacheStats st = cache.stats();
        CHECK(st.pinned_tiles == 0);
        CHECK(st.failed_tiles == failed.size());
        CHECK(st.resident_bytes == (tex.levels().tiles() - failed.size()) * tex.tile_bytes());
    }
}

TEST_CASE("tile_cache: a truncated EXR fails the tiles past the cut, naming the file") {
    const std::string good = test::tmp_path("tc_trunc_good.exr");
    const std::string path = test::tmp_path("tc_trunc.exr");
    test::write_tiled_file(good, {256, 256, 3, OIIO::TypeDesc::HALF, 64, 0, ""});
    const MipPyramid want = load_texture(good);
    copy_file(good, path);
    std::filesystem::resize_file(path, std::filesystem::file_size(good) * 6 / 10);
    TileCache cache(size_t(16) << 20);
    CachedTexture tex(cache, path);
    AcquireResult r;
    const std::vector<uint32_t> failed = acquire_all(tex, want, r);
    CHECK(!failed.empty());
    CHECK(failed.size() < tex.levels().tiles());
    REQUIRE(r.errors.size() == 1);
    CHECK(r.errors[0].find(path) != std::string::npos);
    CHECK(cache.stats().pinned_tiles == 0);
}

TEST_CASE(
    "tile_cache: a file deleted or replaced after open: resident tiles stay, missing ones fail") {
    const std::string path = test::tmp_path("tc_replaced.tx");
    const std::string other = test::tmp_path("tc_other.tx");
    const test::TiledFile f{256, 128, 3, OIIO::TypeDesc::UINT8, 64, 0, ""};
    test::write_tiled_file(other, f);
    const MipPyramid want_other = load_texture(other);
    for (const bool replace : {false, true}) {
        CAPTURE(replace);
        test::write_tiled_file(path, f);
        const MipPyramid want = load_texture(path);
        TileCache cache(size_t(16) << 20);
        CachedTexture tex(cache, path), unrelated(cache, other);
        AcquireResult r;
        const std::vector<uint32_t> first = {0, 1};
        tex.acquire(first.data(), first.size(), r);
        REQUIRE(r.ok());
        tex.release(first.data(), first.size());
        if (replace) {
            test::TiledFile g = f;
            g.seed = 99;  // the same size and layout, other texels
            const std::string tmp = test::tmp_path("tc_replacement.tx");
            test::write_tiled_file(tmp, g);
            std::filesystem::rename(tmp, path);
        } else {
            std::filesystem::remove(path);
        }
        const std::vector<uint32_t> more = {0, 1, 2, 5};
        tex.acquire(more.data(), more.size(), r);
        CHECK(r.failed == std::vector<uint32_t>{2, 5});
        REQUIRE(r.errors.size() == 1);
        CHECK(r.errors[0].find(path) != std::string::npos);
        CHECK(r.errors[0].find(replace ? "changed since it was opened" : "No such file") !=
              std::string::npos);
        // The tiles read before stay the original file's.
        CHECK(test::tile_mismatches(tex, want, 0) == 0);
        CHECK(test::tile_mismatches(tex, want, 1) == 0);
        tex.release(more.data(), more.size());
        CHECK(cache.stats().pinned_tiles == 0);
        CHECK(cache.stats().resident_bytes == 2 * tex.tile_bytes());
        // Another texture of the same cache is unaffected.
        CHECK(acquire_all(unrelated, want_other, r).empty());
    }
}

TEST_CASE(
    "tile_cache: max_open_files = 1 over many textures: one handle at a time, all tiles right") {
    constexpr int kTextures = 5;
    std::vector<std::string> paths;
    std::vector<MipPyramid> want;
    for (int i = 0; i < kTextures; ++i) {
        paths.push_back(test::tmp_path("tc_handles_" + std::to_string(i) + ".tx"));
        test::write_tiled_file(paths.back(), {150 + 10 * i, 70, 1 + i % 4, OIIO::TypeDesc::UINT8,
                                              64, 0, "", "zip", uint64_t(i + 10)});
        want.push_back(load_texture(paths.back()));
    }
    TileCache cache(size_t(16) << 20, 1);
    std::vector<std::unique_ptr<CachedTexture>> tex;
    for (const std::string& p : paths) tex.push_back(std::make_unique<CachedTexture>(cache, p));
    AcquireResult r;
    size_t tiles = 0;
    // Interleaved: texture i's tile k, for every k, then the next round.
    for (uint32_t k = 0; k < 6; ++k)
        for (int i = 0; i < kTextures; ++i) {
            tex[i]->open();
            CHECK(cache.stats().open_files <= 1);
            if (k >= tex[i]->levels().tiles()) continue;
            tex[i]->acquire(&k, 1, r);
            REQUIRE(r.ok());
            CHECK(test::tile_mismatches(*tex[i], want[i], k) == 0);
            CHECK(cache.stats().open_files <= 1);
            tex[i]->release(&k, 1);
            ++tiles;
        }
    const TileCacheStats st = cache.stats();
    CHECK(st.tiles_read == tiles);
    CHECK(st.open_files == 1);
    CHECK(st.file_opens > uint64_t(kTextures));  // handles were closed and reopened
}

namespace {

// Lowers the descriptor limit so that only `spare` more descriptors can be opened, for the
// scope; fills the rest of the table up to the limit with /dev/null.
class FewDescriptors {
  public:
    explicit FewDescriptors(int spare) {
        REQUIRE(getrlimit(RLIMIT_NOFILE, &saved_) == 0);
        rlimit low = saved_;
        low.rlim_cur = 1024 < saved_.rlim_cur ? 1024 : saved_.rlim_cur;
        REQUIRE(setrlimit(RLIMIT_NOFILE, &low) == 0);
        for (;;) {
            const int fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
            if (fd < 0) break;
            fds_.push_back(fd);
        }
        for (int i = 0; i < spare && !fds_.empty(); ++i) {
            ::close(fds_.back());
            fds_.pop_back();
        }
    }
    /// Takes every descriptor left.
    void exhaust() {
        for (;;) {
            const int fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
            if (fd < 0) break;
            fds_.push_back(fd);
        }
    }
    ~FewDescriptors() {
        for (int fd : fds_) ::close(fd);
        setrlimit(RLIMIT_NOFILE, &saved_);
    }

  private:
    rlimit saved_{};
    std::vector<int> fds_;
};

}  // namespace

TEST_CASE(
    "tile_cache: out of descriptors (EMFILE): idle handles are closed and the open retried once") {
    std::vector<std::string> paths;
    std::vector<MipPyramid> want;
    for (int i = 0; i < 3; ++i) {
        paths.push_back(test::tmp_path("tc_emfile_" + std::to_string(i) + ".tx"));
        test::write_tiled_file(
            paths.back(), {200, 90, 4, OIIO::TypeDesc::UINT8, 64, 0, "", "zip", uint64_t(i + 20)});
        want.push_back(load_texture(paths.back()));
    }
    TileCache cache(size_t(16) << 20);
    CachedTexture a(cache, paths[0]), b(cache, paths[1]);
    AcquireResult r, rb, ra, rc;
    const uint32_t t0 = 0, t1 = 1;
    a.acquire(&t0, 1, r);  // a's handle stays open, idle
    REQUIRE(r.ok());
    a.release(&t0, 1);
    REQUIRE(cache.stats().open_files == 1);
    TileCache other(size_t(16) << 20);
    CachedTexture c(other, paths[2]);
    // Only acquires while the descriptors are gone, checked after: the sanitizers' runtime
    // needs descriptors too (UBSan's vptr check tests memory through a pipe).
    {
        FewDescriptors few(0);
        // b's open finds no descriptor: a's idle handle is closed, the retry succeeds.
        b.acquire(&t0, 1, rb);
        b.release(&t0, 1);
        // a's next tile needs a handle again: b's idle one is closed for it.
        few.exhaust();
        a.acquire(&t1, 1, ra);
        a.release(&t1, 1);
        // A texture of another cache, with no idle handle to close: it fails.
        few.exhaust();
        c.acquire(&t0, 1, rc);
    }
    CHECK_MESSAGE(rb.ok(), first_error(rb));
    CHECK(test::tile_mismatches(b, want[1], 0) == 0);
    CHECK_MESSAGE(ra.ok(), first_error(ra));
    CHECK(test::tile_mismatches(a, want[0], 1) == 0);
    // The failure names the file, and nothing stays pinned or open.
    CHECK(rc.failed == std::vector<uint32_t>{0});
    REQUIRE(rc.errors.size() == 1);
    CHECK(rc.errors[0].find(paths[2]) != std::string::npos);
    CHECK(rc.errors[0].find("Too many open files") != std::string::npos);
    CHECK(other.stats().open_files == 0);
    CHECK(other.stats().pinned_tiles == 0);
    // The first cache's tiles are untouched.
    CHECK(test::tile_mismatches(a, want[0], 0) == 0);
    CHECK(test::tile_mismatches(b, want[1], 0) == 0);
    CHECK(cache.stats().pinned_tiles == 0);
}

TEST_CASE("tile_cache: a truncated .tx fails to open, naming the file") {
    const std::string good = test::tmp_path("tc_trunc_good.tx");
    const std::string path = test::tmp_path("tc_trunc.tx");
    test::write_tiled_file(good, {256, 256, 4, OIIO::TypeDesc::UINT8, 64, 0, ""});
    const MipPyramid want = load_texture(good, raw8());
    for (const int percent : {95, 60, 10}) {
        CAPTURE(percent);
        copy_file(good, path);
        std::filesystem::resize_file(path, std::filesystem::file_size(good) * percent / 100);
        TileCache cache(size_t(16) << 20);
        CachedTexture tex(cache, path, raw8());
        AcquireResult r;
        const std::vector<uint32_t> first = {0, 1, 2};
        tex.acquire(first.data(), first.size(), r);
        // The directories of the later levels are gone: the file no longer has its full
        // chain, so the cache loads it whole, as load_texture, which fails.
        CHECK_FALSE(tex.is_open());
        CHECK(r.failed == first);
        REQUIRE(r.errors.size() == 1);
        CHECK(r.errors[0].find(path) != std::string::npos);
        tex.release(first.data(), first.size());
        CHECK(cache.stats().pinned_tiles == 0);
    }
}

namespace {

detail::TiffTileIndex tiff_index(const std::string& path) {
    detail::TiffTileIndex index;
    std::string why;
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    REQUIRE(fd >= 0);
    const bool ok = detail::read_tiff_tile_index(fd, index, why);
    ::close(fd);
    REQUIRE_MESSAGE(ok, why);
    return index;
}

struct FlipCounts {
    size_t flips = 0, silent_in_oiio = 0, failed = 0, equal = 0, wrong = 0, wrong_unchecked = 0;
    size_t good_summed = 0;  // tile 0 of the undamaged file checked by its rebuilt sum
};

// Single-bit flips through tile 0's deflate stream (every 307th byte) of a file written as
// `file`, each read by OIIO alone, by the cache unchecked and by the cache checked.
FlipCounts flip_through_tile0(const test::TiledFile& file, const LoadOptions& opt) {
    const std::string good = test::tmp_path("tc_flip_good.tx");
    const std::string path = test::tmp_path("tc_flip.tx");
    test::write_tiled_file(good, file);
    const MipPyramid want = load_texture(good, opt);
    std::string bytes;
    {
        std::ifstream f(good, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(f), {});
    }
    const detail::TiffTileIndex index = tiff_index(good);
    REQUIRE(index.directories[0].deflate());
    REQUIRE(file.width >= 64);
    REQUIRE(file.height >= 64);
    const size_t begin = size_t(index.directories[0].offsets[0]);
    const size_t end = begin + size_t(index.directories[0].counts[0]);
    FlipCounts c;
    const int nc = file.nchannels;
    std::vector<float> ref(64 * 64 * size_t(nc)), got(64 * 64 * size_t(nc));
    {
        auto in = OIIO::ImageInput::open(good);
        REQUIRE(in->read_tiles(0, 0, 0, 64, 0, 64, 0, 1, 0, nc, OIIO::TypeDesc::FLOAT, ref.data()));
    }
    const uint32_t t0 = 0;
    {
        TileCache cache(size_t(4) << 20);
        CachedTexture tex(cache, good, opt);
        AcquireResult r;
        tex.acquire(&t0, 1, r);
        REQUIRE_MESSAGE(r.ok(), first_error(r));
        CHECK(test::tile_mismatches(tex, want, 0) == 0);
        tex.release(&t0, 1);
        const detail::DeflateCheckCounts k = tex.deflate_check_counts();
        c.good_summed = k.summed;
        CHECK(k.summed + k.reinflated == 1);
        CHECK(k.sum_misses == 0);
    }
    for (size_t pos = begin; pos < end; pos += 307) {
        ++c.flips;
        bool silent = false;
        std::string flipped = bytes;
        flipped[pos] = char(flipped[pos] ^ 0x10);
        {
            std::ofstream f(path, std::ios::binary | std::ios::trunc);
            f.write(flipped.data(), std::streamsize(flipped.size()));
        }
        {
            auto in = OIIO::ImageInput::open(path);
            REQUIRE(in);
            const bool ok =
                in->read_tiles(0, 0, 0, 64, 0, 64, 0, 1, 0, nc, OIIO::TypeDesc::FLOAT, got.data());
            const bool error = !ok || in->has_error() || OIIO::has_error();
            in->geterror();
            OIIO::geterror();
            silent = !error && got != ref;
            c.silent_in_oiio += silent;
        }
        TileCache cache(size_t(4) << 20);
        CachedTexture tex(cache, path, opt);
        AcquireResult r;
        // Unchecked, the cache serves what OIIO decodes.
        cache.set_check_deflate(false);
        tex.acquire(&t0, 1, r);
        if (r.ok() && test::tile_mismatches(tex, want, 0) != 0) ++c.wrong_unchecked;
        tex.release(&t0, 1);
        cache.set_check_deflate(true);
        // Checked: a tile read before stays (resident); a fresh texture reads it again.
        CachedTexture fresh(cache, path, opt);
        fresh.acquire(&t0, 1, r);
        if (!r.ok()) {
            ++c.failed;
            CHECK(r.errors[0].find(path) != std::string::npos);
            // What OIIO let through, the check caught.
            if (silent) CHECK(r.errors[0].find("deflate data is damaged") != std::string::npos);
        } else if (test::tile_mismatches(fresh, want, 0) == 0) {
            ++c.equal;
        } else {
            ++c.wrong;
        }
        fresh.release(&t0, 1);
        CHECK(fresh.deflate_check_counts().sum_misses == 0);
    }
    return c;
}

void check_every_flip_caught(const FlipCounts& c, bool silent_expected) {
    CAPTURE(c.flips);
    CAPTURE(c.silent_in_oiio);
    CAPTURE(c.failed);
    CAPTURE(c.equal);
    if (silent_expected) CHECK(c.silent_in_oiio > 0);  // the case exists in these bytes
    CHECK(c.wrong_unchecked == c.silent_in_oiio);      // unchecked, the cache serves it
    CHECK(c.wrong == 0);                               // checked, never
    CHECK(c.equal == 0);                               // Adler-32 catches every single-bit error
    CHECK(c.failed == c.flips);
}

}  // namespace

TEST_CASE("tile_cache: a damaged deflate stream libtiff decodes without an error still fails") {
    // libtiff stops inflating once it has a tile's bytes, so some flips decode to other
    // texels with no error from OIIO; the cache checks each tile's Adler-32 and fails them.
    using OIIO::TypeDesc;
    struct FlipCase {
        const char* name;
        test::TiledFile file;
        LoadOptions opt;
        bool summed;  // checked by the sum rebuilt from the texels (else inflated again)
        // OIIO decodes some flips to other texels with no error. This machine's libtiff
        // (4.5, with libdeflate) reports every flip of these integer files itself: their
        // silent case is the direct one of the rebuilt-sum test below.
        bool silent_expected = false;
    };
    const FlipCase flip_cases[] = {
        {"float RGB, floating-point predictor",
         {96, 64, 3, TypeDesc::FLOAT, 64, 0, "", "zip", 77},
         {},
         true,
         true},
        {"uint8 RGBA raw, horizontal predictor",
         {96, 64, 4, TypeDesc::UINT8, 64, 0, "", "zip", 78, 2},
         raw8(),
         true},
        {"uint8 RGBA raw, no predictor",
         {96, 64, 4, TypeDesc::UINT8, 64, 0, "", "zip", 79, 1},
         raw8(),
         true},
        {"uint16 RGB, horizontal predictor",
         {64, 96, 3, TypeDesc::UINT16, 64, 0, "", "zip", 80, 2},
         {},
         true},
        {"uint16 RGB, no predictor",
         {64, 96, 3, TypeDesc::UINT16, 64, 0, "", "zip", 81, 1},
         {},
         true},
        {"uint8 RGB sRGB decoded to half (a converted read)",
         {96, 64, 3, TypeDesc::UINT8, 64, 0, "", "zip", 82},
         {},
         false},
    };
    for (const FlipCase& fc : flip_cases) {
        const std::string name = fc.name;
        CAPTURE(name);
        const FlipCounts c = flip_through_tile0(fc.file, fc.opt);
        CHECK(c.good_summed == (fc.summed ? 1u : 0u));
        check_every_flip_caught(c, fc.silent_expected);
    }
}

TEST_CASE("tiff_tiles: tile_adler32 sums the bytes with the predictor applied again") {
    detail::TiffTileIndex::Directory d;
    d.compression = 8;
    d.tile_width = 2;
    d.tile_height = 1;
    d.samples_per_pixel = 1;
    auto adler = [](std::vector<uint8_t> b) {
        return uint32_t(adler32(adler32(0L, Z_NULL, 0), b.data(), uInt(b.size())));
    };
    SUBCASE("8-bit, horizontal: 10, 3 are stored 10, 3 - 10 mod 256") {
        d.bits_per_sample = 8;
        d.predictor = 2;
        const uint8_t t[] = {10, 3};
        CHECK(detail::tile_adler32(d, t, 2) == adler({10, 249}));
        CHECK(detail::tile_adler32(d, t, 2) == ((271u << 16) | 260u));  // by hand
        d.predictor = 1;
        CHECK(detail::tile_adler32(d, t, 2) == adler({10, 3}));
    }
    SUBCASE("16-bit, horizontal, two rows and two samples a texel, rows padded apart") {
        d.bits_per_sample = 16;
        d.predictor = 2;
        d.tile_width = 2;
        d.tile_height = 2;
        d.samples_per_pixel = 2;
        // Little-endian samples: row 0 (0x0102, 0x0005), (0x0001, 0x0007); row 1 after 2
        // bytes of padding (the row stride is 10).
        const uint8_t t[] = {2, 1, 5, 0, 1, 0, 7, 0, 99, 99, 0, 0, 0, 0, 1, 0, 1, 0, 98, 98};
        // 0x0001 - 0x0102 = 0xFEFF; 7 - 5 = 2; row 1: 0, 0, 1 - 0 = 1, 1 - 0 = 1.
        CHECK(detail::tile_adler32(d, t, 10) ==
              adler({2, 1, 5, 0, 0xFF, 0xFE, 2, 0, 0, 0, 0, 0, 1, 0, 1, 0}));
    }
    SUBCASE("32-bit float, floating point: byte planes, most significant first, differenced") {
        d.bits_per_sample = 32;
        d.sample_format = 3;
        d.predictor = 3;
        const float v[] = {1.0f, 2.0f};  // 00 00 80 3F, 00 00 00 40
        uint8_t t[8];
        std::memcpy(t, v, 8);
        // Planes: 3F 40 | 80 00 | 00 00 | 00 00, then each byte minus the one before it.
        CHECK(detail::tile_adler32(d, t, 8) == adler({0x3F, 0x01, 0x40, 0x80, 0, 0, 0, 0}));
    }
    CHECK(detail::tile_sum_rebuildable(detail::TiffTileIndex{}, d));
    detail::TiffTileIndex big_endian;
    big_endian.little_endian = false;
    CHECK(!detail::tile_sum_rebuildable(big_endian, d));
    d.predictor = 5;
    CHECK(!detail::tile_sum_rebuildable(detail::TiffTileIndex{}, d));
}

TEST_CASE(
    "tile_cache: deflate tiles are checked by their rebuilt sum where the texels are libtiff's") {
    // Every whole file tile read in the file's own type is checked by the sum of its texels
    // (the predictor applied again); a miss would fall back to the full inflate and count.
    // Edge tiles (their padding is not read) and converted reads are inflated again.
    using OIIO::TypeDesc;
    struct SumCase {
        const char* name;
        test::TiledFile file;
        LoadOptions opt;
        bool summed;
    };
    const SumCase sum_cases[] = {
        {"uint8 RGBA raw, OIIO's default predictor",
         {200, 130, 4, TypeDesc::UINT8, 64, 0, "", "zip", 9},
         raw8(),
         true},
        {"uint8 RGBA raw, no predictor",
         {200, 130, 4, TypeDesc::UINT8, 64, 0, "", "zip", 2, 1},
         raw8(),
         true},
        {"uint8 RGBA raw, file tiles of 32",
         {200, 130, 4, TypeDesc::UINT8, 32, 0, "", "zip", 9},
         raw8(),
         true},
        {"uint8 2 channels raw, file tiles of 128",
         {300, 260, 2, TypeDesc::UINT8, 128, 0, "", "zip", 9},
         raw8(),
         true},
        {"uint16 1 channel, horizontal",
         {150, 140, 1, TypeDesc::UINT16, 64, 0, "", "zip", 3, 2},
         {},
         true},
        {"uint16 RGB, no predictor",
         {150, 140, 3, TypeDesc::UINT16, 64, 0, "", "zip", 4, 1},
         {},
         true},
        {"float RGB, floating point",
         {130, 200, 3, TypeDesc::FLOAT, 64, 0, "", "zip", 5, 3},
         {},
         true},
        {"float RGB, horizontal", {130, 200, 3, TypeDesc::FLOAT, 64, 0, "", "zip", 6, 2}, {}, true},
        {"half written as float, read as half",
         {130, 70, 2, TypeDesc::HALF, 64, 0, "", "zip", 9},
         {},
         true},
        {"uint8 RGB sRGB decoded to half",
         {200, 130, 3, TypeDesc::UINT8, 64, 0, "", "zip", 9},
         {},
         false},
        {"uint8 as float (keep_format off)",
         {200, 130, 4, TypeDesc::UINT8, 64, 0, "", "zip", 9},
         as_float(),
         false},
        {"6 channels, past 4 dropped",
         {150, 70, 6, TypeDesc::UINT16, 64, 0, "", "zip", 9},
         {},
         false},
    };
    for (const SumCase& sc : sum_cases) {
        const std::string name = sc.name;
        CAPTURE(name);
        const std::string path = test::tmp_path("tc_sum.tx");
        test::write_tiled_file(path, sc.file);
        const detail::TiffTileIndex index = tiff_index(path);
        if (sc.file.predictor != 0) CHECK(index.directories[0].predictor == sc.file.predictor);
        // The file tiles each cache tile reads (a larger file tile once per cache tile in it),
        // and those of them wholly inside their level.
        size_t reads = 0, whole = 0;
        for (const auto& d : index.directories)
            for (int y0 = 0; y0 < d.height; y0 += kTileSize)
                for (int x0 = 0; x0 < d.width; x0 += kTileSize)
                    for (int fy = y0 / d.tile_height * d.tile_height;
                         fy < std::min(d.height, y0 + kTileSize); fy += d.tile_height)
                        for (int fx = x0 / d.tile_width * d.tile_width;
                             fx < std::min(d.width, x0 + kTileSize); fx += d.tile_width) {
                            ++reads;
                            whole += fx + d.tile_width <= d.width && fy + d.tile_height <= d.height;
                        }
        const MipPyramid want = load_texture(path, sc.opt);
        TileCache cache(size_t(64) << 20);
        CachedTexture tex(cache, path, sc.opt);
        tex.open();
        REQUIRE(!tex.whole_backing());
        std::vector<uint32_t> all(tex.levels().tiles());
        for (size_t t = 0; t < all.size(); ++t) all[t] = uint32_t(t);
        AcquireResult r;
        tex.acquire(all.data(), all.size(), r);
        REQUIRE_MESSAGE(r.ok(), first_error(r));
        for (uint32_t t : all) CHECK(test::tile_mismatches(tex, want, t) == 0);
        tex.release(all.data(), all.size());
        const detail::DeflateCheckCounts k = tex.deflate_check_counts();
        CHECK(k.sum_misses == 0);
        CHECK(k.summed == (sc.summed ? whole : 0));
        CHECK(k.summed + k.reinflated == reads);
        if (sc.summed) CHECK(whole > 0);
        if (!sc.summed) continue;
        // What the fast check sees when libtiff decodes a damaged stream silently: other
        // texels than the stream's sum was taken of. Tile 0 of level 0 (whole), read as the
        // cache reads it, passes; with one bit of one texel flipped, it fails.
        const detail::TiffTileIndex::Directory& d = index.directories[0];
        const OIIO::TypeDesc type =
            detail::open_texture_input(path, sc.opt, detail::OpenFor::Tiles).read_type();
        const size_t row = size_t(d.tile_width) * size_t(d.samples_per_pixel) * type.size();
        std::vector<uint8_t> texels(row * size_t(d.tile_height));
        {
            auto in = detail::open_image_input(path);
            REQUIRE(in);
            REQUIRE(in->read_tiles(0, 0, 0, d.tile_width, 0, d.tile_height, 0, 1, 0,
                                   d.samples_per_pixel, type, texels.data()));
        }
        const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        REQUIRE(fd >= 0);
        CHECK(detail::check_tile_adler32(fd, d, 0, detail::tile_adler32(d, texels.data(), row)) ==
              "");
        SplitMix64 rng{11};
        for (int flip = 0; flip < 20; ++flip) {
            std::vector<uint8_t> bad = texels;
            const size_t at = size_t(rng.uniform() * double(bad.size()));
            bad[at] = uint8_t(bad[at] ^ (1u << (flip % 8)));
            CHECK(detail::check_tile_adler32(fd, d, 0, detail::tile_adler32(d, bad.data(), row))
                      .find("incorrect data check") != std::string::npos);
        }
        ::close(fd);
    }
}
