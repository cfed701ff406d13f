// Sampling through the tile cache (a TextureSet made with a TileCache): bit for bit what the
// same files loaded whole give, whatever the cap, the thread count and the request order;
// tiles read once per call when the cap holds them; faults fill only the requests that
// read a failed tile, and name the file.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <thread>

#include <doctest/doctest.h>

#include "batchtex/batchtex.h"

#include "test_util.h"
#include "tile_cache_test_util.h"
#include "tile_footprint.h"

namespace batchtex {
namespace {

// Requests that reach every tile edge, wrap, odd tile and level: centres in [-1.5, 2.5],
// random rotated footprints from magnified to the whole texture, a few far, NaN and Inf.
test::Requests hard_requests(size_t n, uint64_t seed) {
    test::Rng rng(seed);
    test::Requests r;
    for (size_t i = 0; i < n; ++i)
        r.add(float(rng.uniform(-1.5, 2.5)), float(rng.uniform(-1.5, 2.5)),
              test::random_footprint(rng, 1e-4, 0.5, 64.0));
    const float inf = std::numeric_limits<float>::infinity();
    r.add(std::nanf(""), 0.5f, 0.01f);
    r.add(0.5f, inf, 0.01f);
    r.add(1e7f, -3e6f, 0.02f, 0.001f, -0.001f, 0.03f);
    r.add(0.25f, 0.75f, inf, 0, 0, 1.0f);
    return r;
}

struct FileCase {
    const char* name;
    test::TiledFile file;
};

std::vector<FileCase> file_cases() {
    std::vector<FileCase> c;
    c.push_back({"rgba8_300x37.tx", {}});
    FileCase half{"rgb_half_257x255.exr", {}};
    half.file.width = 257, half.file.height = 255, half.file.nchannels = 3;
    half.file.type = OIIO::TypeDesc::HALF;
    half.file.seed = 2;
    c.push_back(half);
    FileCase f32{"y_float_130x70_tile32.tx", {}};
    f32.file.width = 130, f32.file.height = 70, f32.file.nchannels = 1;
    f32.file.type = OIIO::TypeDesc::FLOAT, f32.file.tile = 32, f32.file.seed = 3;
    c.push_back(f32);
    return c;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// Index of the first differing value (or -1).
long first_difference(const std::vector<float>& a, const std::vector<float>& b) {
    for (size_t i = 0; i < a.size(); ++i)
        if (std::memcmp(&a[i], &b[i], sizeof(float))) return long(i);
    return -1;
}

// Each request's tiles (detail::request_tiles) on a w x h texture: counted apart from any call.
std::vector<std::vector<uint32_t>> tiles_of(int w, int h, const TextureOpt& opt,
                                            const test::Requests& req) {
    const TiledLevels levels(w, h, 4);
    const detail::TileGeometry geometry(w, h);
    std::vector<std::vector<uint32_t>> tiles(req.size());
    for (size_t i = 0; i < req.size(); ++i)
        detail::request_tiles(geometry.view, levels, opt, req.s[i], req.t[i], req.dsdx[i],
                              req.dtdx[i], req.dsdy[i], req.dtdy[i], tiles[i]);
    return tiles;
}

// 8-bit sRGB kept as codes: one byte a value (tile_values(4) bytes an RGBA tile).
LoadOptions srgb_codes() {
    LoadOptions lo;
    lo.srgb8_format = TexelFormat::UInt8;
    return lo;
}

// A white-noise tiled .tx of w x h (8-bit, 64x64 tiles) written to the scratch file `name`;
// its description, and its path in *path.
test::TiledFile noise_file(const std::string& name, int w, int h, int nchannels,
                           std::string* path) {
    test::TiledFile tf;
    tf.width = w, tf.height = h, tf.nchannels = nchannels;
    *path = test::tmp_path(name);
    test::write_tiled_file(*path, tf);
    return tf;
}

constexpr Wrap kWrapPairs[][2] = {{Wrap::Periodic, Wrap::Mirror},
                                  {Wrap::Mirror, Wrap::Periodic},
                                  {Wrap::Clamp, Wrap::Black},
                                  {Wrap::Black, Wrap::Clamp}};

}  // namespace

// Not rerun per ISA: cached and whole run the same kernels on the same texels (the tiled
// layout's bits are checked per ISA in tiled_layout_test.cpp); what is checked here is the
// cache's part, the tiles each request needs, which the reference's decisions give alike
// on every ISA.
TEST_CASE(
    "out of core: every filter and wrap, caps from one tile up, 1 and 2 threads, equal the "
    "file loaded whole bit for bit") {
    const test::Requests req = hard_requests(test::full_size() ? 2000 : 240, 5);
    for (const FileCase& fc : file_cases()) {
        const std::string path = test::tmp_path(fc.name);
        test::write_tiled_file(path, fc.file);
        for (const auto& wraps : kWrapPairs) {
            const TextureParams params{wraps[0], wraps[1], 0.25f};
            TextureSet whole;
            whole.add_file(path, params);
            const int nc = whole.nchannels();
            for (Filter f : kAllFilters) {
                TextureOpt opt;
                opt.filter = f;
                std::vector<float> want(size_t(nc) * req.size());
                sample(whole, opt, req.view(), nullptr, 0, nc, want.data(), SampleConfig{1});
                const size_t tile_bytes = tile_values(nc) * 4;  // at most float's
                for (size_t cap : {tile_bytes, size_t(16) * tile_bytes, size_t(64) << 20})
                    for (int threads : {1, 2}) {
                        if (cap == tile_bytes && threads == 2) continue;  // slow, adds nothing
                        CAPTURE(fc.name);
                        CAPTURE(std::string(filter_name(f)));
                        CAPTURE(std::string(wrap_name(wraps[0])));
                        CAPTURE(std::string(wrap_name(wraps[1])));
                        CAPTURE(cap);
                        CAPTURE(threads);
                        auto cache = std::make_shared<TileCache>(cap);
                        TextureSet set(cache);
                        set.add_file(path, params);
                        std::vector<float> got(want.size());
                        SampleConfig config;
                        config.threads = threads;
                        const SetSampleReport rep =
                            sample(set, opt, req.view(), nullptr, 0, nc, got.data(), config);
                        CHECK(rep.filled() == 0);
                        CHECK(rep.errors.empty());
                        CHECK_MESSAGE(same_bits(got, want),
                                      "first difference at value " << first_difference(got, want));
                    }
            }
        }
    }
}

TEST_CASE("out of core: derivatives, and a batch mixing cached textures, equal the whole files'") {
    const test::Requests req = hard_requests(300, 6);
    std::vector<std::string> paths;
    for (const FileCase& fc : file_cases()) {
        paths.push_back(test::tmp_path(std::string("mix_") + fc.name));
        test::write_tiled_file(paths.back(), fc.file);
    }
    std::vector<TextureHandle> handles;
    for (size_t i = 0; i < req.size(); ++i) handles.push_back(TextureHandle((i * 7 / 3) % 4));
    for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA}) {
        CAPTURE(std::string(filter_name(f)));
        TextureOpt opt;
        opt.filter = f;
        TextureSet whole;
        auto cache = std::make_shared<TileCache>(size_t(8) * tile_values(4) * 4);
        TextureSet set(cache);
        for (const std::string& p : paths) whole.add_file(p), set.add_file(p);
        const size_t m = 4 * req.size();
        std::vector<float> w(m), wds(m), wdt(m), g(m), gds(m), gdt(m);
        const SetSampleReport rw = sample(whole, opt, req.view(), handles.data(), 0, 4, w.data(),
                                          wds.data(), wdt.data(), SampleConfig{1});
        const SetSampleReport rg = sample(set, opt, req.view(), handles.data(), 0, 4, g.data(),
                                          gds.data(), gdt.data(), SampleConfig{2});
        // Handle 3 is out of range in both.
        CHECK(rw.bad_handle == rg.bad_handle);
        CHECK(rg.bad_handle > 0);
        CHECK(rg.failed_tile == 0);
        CHECK(same_bits(g, w));
        CHECK(same_bits(gds, wds));
        CHECK(same_bits(gdt, wdt));
    }
}

TEST_CASE(
    "out of core: with a cap that holds them, a call reads each tile it needs once (every "
    "tile, for a texture made resident whole); the next call reads none") {
    std::string path;
    const test::TiledFile tf = noise_file("ooc_counts.tx", 700, 530, 4, &path);
    const test::Requests req = hard_requests(3000, 8);
    const TiledLevels levels(tf.width, tf.height, 4);
    const size_t texture_bytes = levels.tiles() * tile_values(4);
    for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA})
        for (bool whole : {false, true}) {
            CAPTURE(std::string(filter_name(f)));
            CAPTURE(whole);
            TextureOpt opt;
            opt.filter = f;
            // Over a quarter of the cap: the per-request path; at most: resident whole.
            auto cache = std::make_shared<TileCache>(whole ? 4 * texture_bytes : 3 * texture_bytes);
            TextureSet set(cache);
            set.add_file(path, TextureParams{}, srgb_codes());
            std::vector<float> out(4 * req.size());
            sample(set, opt, req.view(), nullptr, 0, 4, out.data(), SampleConfig{1});
            std::set<uint32_t> all;
            for (const auto& t : tiles_of(tf.width, tf.height, opt, req))
                all.insert(t.begin(), t.end());
            const size_t distinct = all.size();
            const TileCacheStats s1 = cache->stats();
            CHECK(s1.tiles_read == (whole ? levels.tiles() : distinct));
            CHECK(s1.evictions == 0);
            CHECK(s1.pinned_tiles == 0);
            sample(set, opt, req.view(), nullptr, 0, 4, out.data(), SampleConfig{2});
            const TileCacheStats s2 = cache->stats();
            CHECK(s2.tiles_read == s1.tiles_read);
            CHECK(s2.hits >= distinct);
        }
}

TEST_CASE(
    "out of core: under a small cap the cache stays within it (one pass's tiles), and "
    "results do not depend on the cap") {
    std::string path;
    const test::TiledFile tf = noise_file("ooc_cap.tx", 1000, 600, 4, &path);
    const test::Requests req = hard_requests(4000, 9);
    TextureOpt opt;
    opt.filter = Filter::Aniso;
    std::vector<float> big(4 * req.size()), small(big.size());
    {
        auto cache = std::make_shared<TileCache>(size_t(256) << 20);
        TextureSet set(cache);
        set.add_file(path, TextureParams{}, srgb_codes());
        sample(set, opt, req.view(), nullptr, 0, 4, big.data(), SampleConfig{1});
    }
    const size_t cap = 40 * tile_values(4);  // 40 uint8 RGBA tiles, 640 KiB
    auto cache = std::make_shared<TileCache>(cap);
    TextureSet set(cache);
    set.add_file(path, TextureParams{}, srgb_codes());
    sample(set, opt, req.view(), nullptr, 0, 4, small.data(), SampleConfig{2});
    CHECK(same_bits(small, big));
    const TileCacheStats s = cache->stats();
    CHECK(s.evictions > 0);
    // A pass takes at most the cap unless one request alone needs more (its tiles are then
    // its own pass): the peak is the cap or one request's footprint.
    size_t largest = 0;
    for (const auto& t : tiles_of(tf.width, tf.height, opt, req))
        largest = std::max(largest, t.size());
    CHECK(s.peak_bytes <= std::max(cap, largest * tile_values(4)));
}

TEST_CASE(
    "out of core: a missing file and a corrupt one fill only their requests, counted, with "
    "an error naming the file") {
    const std::string good = test::tmp_path("ooc_good.tx"), gone = test::tmp_path("ooc_gone.tx"),
                      cut = test::tmp_path("ooc_cut.tx");
    test::TiledFile tf;
    tf.width = 520, tf.height = 300;
    test::write_tiled_file(good, tf);
    test::write_tiled_file(gone, tf);
    std::filesystem::copy_file(good, cut, std::filesystem::copy_options::overwrite_existing);
    {
        // 16 KiB of level 0's compressed tiles overwritten: those tiles fail to inflate.
        std::fstream f(cut, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(std::streamoff(std::filesystem::file_size(cut) / 4));
        const std::string junk(16384, char(0x5a));
        f.write(junk.data(), std::streamsize(junk.size()));
    }

    const test::Requests req = hard_requests(900, 10);
    std::vector<TextureHandle> handles;
    for (size_t i = 0; i < req.size(); ++i) handles.push_back(TextureHandle(i % 3));
    TextureOpt opt;
    opt.filter = Filter::Trilinear;
    const TextureParams params{Wrap::Periodic, Wrap::Periodic, 0.5f};
    auto cache = std::make_shared<TileCache>(size_t(64) << 20);
    TextureSet set(cache);
    set.add_file(good, params);
    set.add_file(gone, params);  // nothing is read yet: removing it now is found at first use
    set.add_file(cut, params);
    std::filesystem::remove(gone);
    std::vector<float> out(4 * req.size());
    const SetSampleReport rep =
        sample(set, opt, req.view(), handles.data(), 0, 4, out.data(), SampleConfig{2});

    // The good texture's requests as the file loaded whole gives them.
    TextureSet whole;
    whole.add_file(good, params);
    std::vector<float> want(out.size());
    sample(whole, opt, req.view(), nullptr, 0, 4, want.data(), SampleConfig{1});
    size_t good_ok = 0, gone_filled = 0, cut_filled = 0, cut_ok = 0;
    for (size_t i = 0; i < req.size(); ++i) {
        bool filled = true, same = true;
        for (int c = 0; c < 4; ++c) {
            filled = filled && out[size_t(c) * req.size() + i] == 0.5f;
            same = same && std::memcmp(&out[size_t(c) * req.size() + i],
                                       &want[size_t(c) * req.size() + i], 4) == 0;
        }
        if (handles[i] == 0) good_ok += same;
        if (handles[i] == 1) gone_filled += filled;
        if (handles[i] == 2) cut_filled += filled, cut_ok += same;
    }
    CHECK(good_ok == (req.size() + 2) / 3);
    CHECK(gone_filled == (req.size() + 1) / 3);
    CHECK(cut_filled > 0);
    CHECK(cut_ok > 0);  // the tiles before the cut are read and right
    CHECK(rep.failed_tile >= gone_filled);
    CHECK(rep.failed_tile <= gone_filled + cut_filled);
    bool names_gone = false, names_cut = false;
    for (const std::string& e : rep.errors) {
        names_gone = names_gone || test::contains(e, gone);
        names_cut = names_cut || test::contains(e, cut);
    }
    CHECK(names_gone);
    CHECK(names_cut);
    CHECK(cache->stats().pinned_tiles == 0);
}

TEST_CASE("batchtex sample --cache-mb: the same results as loading whole, and the cache's counts") {
    const std::string tex = test::tmp_path("ooc_cli.tx"), reqf = test::tmp_path("ooc_cli_req.exr");
    test::TiledFile tf;
    tf.width = 400, tf.height = 260;
    test::write_tiled_file(tex, tf);
    const test::Requests req = hard_requests(500, 11);
    RequestArrays ra;
    ra.width = int(req.size()), ra.height = 1;
    ra.s = req.s, ra.t = req.t, ra.dsdx = req.dsdx, ra.dtdx = req.dtdx, ra.dsdy = req.dsdy,
    ra.dtdy = req.dtdy;
    ra.hit.assign(req.size(), 1);
    write_request_file(reqf, ra);
    const std::string a = test::tmp_path("ooc_cli_a.exr"), b = test::tmp_path("ooc_cli_b.exr"),
                      log = test::tmp_path("ooc_cli_log.txt");
    const std::string cli = std::string(BATCHTEX_CLI) + " sample " + test::q(tex) + " " +
                            test::q(reqf) + " --filter ewa -o ";
    REQUIRE(test::run(cli + test::q(a) + " > /dev/null") == 0);
    REQUIRE(test::run(cli + test::q(b) + " --cache-mb 1 > " + test::q(log)) == 0);
    const std::string text = test::read_text(log);
    CHECK(test::contains(text, "tiles read: "));
    CHECK(test::contains(text, "bytes read: "));
    CHECK(test::contains(text, "peak cache bytes: "));
    const Image ia = load_image(a, LoadOptions{false, false}),
                ib = load_image(b, LoadOptions{false, false});
    CHECK(same_bits(ia.texels, ib.texels));
    CHECK(test::contains(test::error_of([&] {
                             if (test::run(cli + test::q(b) + " --cache-mb 0 2> " + test::q(log)) !=
                                 0)
                                 throw Error(test::read_text(log));
                         }),
                         "--cache-mb"));
}

TEST_CASE(
    "out of core: a shuffled batch gets the same results, shuffled, and concurrent calls on "
    "one set agree") {
    std::string path;
    const test::TiledFile tf = noise_file("ooc_order.tx", 640, 333, 3, &path);
    const test::Requests req = hard_requests(2500, 12);
    std::vector<size_t> perm(req.size());
    for (size_t i = 0; i < perm.size(); ++i) perm[i] = i;
    test::Rng rng(13);
    for (size_t i = perm.size() - 1; i > 0; --i)
        std::swap(perm[i], perm[size_t(rng.uniform() * double(i + 1)) % (i + 1)]);
    test::Requests shuffled;
    for (size_t i : perm)
        shuffled.add(req.s[i], req.t[i], req.dsdx[i], req.dtdx[i], req.dsdy[i], req.dtdy[i]);
    TextureOpt opt;
    opt.filter = Filter::EWA;
    auto cache = std::make_shared<TileCache>(24 * tile_values(3) * 2);  // half texels
    TextureSet set(cache);
    set.add_file(path);
    const size_t n = req.size();
    std::vector<float> a(3 * n), b(3 * n);
    sample(set, opt, req.view(), nullptr, 0, 3, a.data(), SampleConfig{1});
    sample(set, opt, shuffled.view(), nullptr, 0, 3, b.data(), SampleConfig{2});
    size_t same = 0;
    for (size_t k = 0; k < n; ++k)
        for (int c = 0; c < 3; ++c)
            same += std::memcmp(&a[size_t(c) * n + perm[k]], &b[size_t(c) * n + k], 4) == 0;
    CHECK(same == 3 * n);

    // Four threads, each its own batch (a rotation of the shuffled one) on the shared set.
    std::vector<std::vector<float>> out(4, std::vector<float>(3 * n));
    std::vector<std::thread> threads;
    for (int k = 0; k < 4; ++k)
        threads.emplace_back([&, k] {
            sample(set, opt, k % 2 ? shuffled.view() : req.view(), nullptr, 0, 3, out[k].data(),
                   SampleConfig{1});
        });
    for (std::thread& t : threads) t.join();
    CHECK(same_bits(out[0], a));
    CHECK(same_bits(out[2], a));
    CHECK(same_bits(out[1], b));
    CHECK(same_bits(out[3], b));
    CHECK(cache->stats().pinned_tiles == 0);
}

// Batches larger than the chunks the set and the cached path split their work into (the
// gathers and scatters, 16384 requests; the sort by tile key, 8192, and its merges) and a
// cap that evicts at almost every pass (the evicted tiles' drops run in parallel): 1 and 2
// threads, and the files loaded whole, agree bit for bit.
TEST_CASE(
    "out of core: large incoherent batches over two textures, 1 and 2 threads, equal the "
    "files loaded whole") {
    std::string path_a, path_b;
    noise_file("ooc_large_a.tx", 640, 333, 4, &path_a);
    noise_file("ooc_large_b.tx", 300, 520, 4, &path_b);
    const test::Requests req = hard_requests(40000, 21);
    std::vector<TextureHandle> handles(req.size());
    test::Rng rng(22);
    for (TextureHandle& h : handles) h = rng.uniform() < 0.5 ? 0 : 1;
    TextureOpt opt;
    opt.filter = Filter::Trilinear;
    TextureSet whole;
    whole.add_file(path_a), whole.add_file(path_b);
    const size_t m = 4 * req.size();
    std::vector<float> want(m), want_ds(m), want_dt(m);
    sample(whole, opt, req.view(), handles.data(), 0, 4, want.data(), want_ds.data(),
           want_dt.data(), SampleConfig{1});
    const size_t tile_bytes = tile_values(4);
    for (size_t cap : {size_t(24) * tile_bytes, size_t(64) << 20})
        for (int threads : {1, 2}) {
            CAPTURE(cap);
            CAPTURE(threads);
            auto cache = std::make_shared<TileCache>(cap);
            TextureSet set(cache);
            set.add_file(path_a), set.add_file(path_b);
            std::vector<float> got(m), got_ds(m), got_dt(m);
            SampleConfig config;
            config.threads = threads;
            const SetSampleReport rep = sample(set, opt, req.view(), handles.data(), 0, 4,
                                               got.data(), got_ds.data(), got_dt.data(), config);
            CHECK(rep.filled() == 0);
            CHECK_MESSAGE(same_bits(got, want),
                          "first difference at value " << first_difference(got, want));
            CHECK(same_bits(got_ds, want_ds));
            CHECK(same_bits(got_dt, want_dt));
            const TileCacheStats st = cache->stats();
            CHECK(st.pinned_tiles == 0);
            CHECK(st.resident_bytes <= cap);
            if (cap < tile_bytes * 100) CHECK(st.evictions > 0);
        }
}

TEST_CASE("out of core: a UDIM asset through the cache equals it loaded whole, holes counted") {
    const std::string dir = test::tmp_path("ooc_udim");
    std::filesystem::create_directories(dir);
    const std::string pattern = dir + "/wood.<UDIM>.tx";
    for (int tile : {1001, 1002, 1012}) {
        test::TiledFile tf;
        tf.width = 96 + tile % 7, tf.height = 70, tf.seed = uint64_t(tile);
        test::write_tiled_file(udim_name(pattern, tile), tf);
    }
    test::Rng rng(14);
    test::Requests req;
    for (int i = 0; i < 600; ++i)
        req.add(float(rng.uniform(0.0, 3.0)), float(rng.uniform(0.0, 2.0)),
                test::random_footprint(rng, 1e-3, 0.3, 16.0));
    TextureSet whole;
    whole.add_file(pattern);
    auto cache = std::make_shared<TileCache>(6 * tile_values(4) * 2);
    TextureSet set(cache);
    set.add_file(pattern);
    for (Filter f : {Filter::Bicubic, Filter::Aniso}) {
        CAPTURE(std::string(filter_name(f)));
        TextureOpt opt;
        opt.filter = f;
        std::vector<float> a(4 * req.size()), b(a.size());
        const SetSampleReport ra =
            sample(whole, opt, req.view(), nullptr, 0, 4, a.data(), SampleConfig{1});
        const SetSampleReport rb =
            sample(set, opt, req.view(), nullptr, 0, 4, b.data(), SampleConfig{2});
        CHECK(ra.missing_tile > 0);  // 1003, 1011, 1013 have no file
        CHECK(rb.missing_tile == ra.missing_tile);
        CHECK(rb.failed_tile == 0);
        CHECK(same_bits(a, b));
    }
}

TEST_CASE("out of core: a call with bad options throws the usual Error and leaves no tile pinned") {
    std::string path;
    const test::TiledFile tf = noise_file("ooc_badopt.tx", 300, 200, 4, &path);
    const test::Requests req = hard_requests(500, 15);
    const TiledLevels levels(tf.width, tf.height, 4);
    const size_t texture_bytes = levels.tiles() * tile_values(4);
    TextureOpt bad;
    bad.lod_bias = std::numeric_limits<float>::infinity();
    for (size_t cap : {4 * texture_bytes, texture_bytes}) {  // resident whole; per request
        CAPTURE(cap);
        auto cache = std::make_shared<TileCache>(cap);
        TextureSet set(cache);
        set.add_file(path, TextureParams{}, srgb_codes());
        std::vector<float> out(4 * req.size());
        CHECK(test::contains(
            test::error_of([&] { sample(set, bad, req.view(), nullptr, 0, 4, out.data()); }),
            "lod_bias"));
        CHECK(cache->stats().pinned_tiles == 0);
    }
}

}  // namespace batchtex
