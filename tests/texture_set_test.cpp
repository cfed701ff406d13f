// Texture sets: handles, grouping by texture, UDIM tiles, and what a request gets when its
// texture cannot serve it.
#include "batchtex/texture_set.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>

#include "test_util.h"

using namespace batchtex;

namespace {

using Batch = test::Requests;

// Requests over [s0, s1) x [t0, t1) with rotated footprints from magnified to 40 texels.
Batch random_batch(size_t n, uint64_t seed, float s0 = 0, float s1 = 1, float t0 = 0,
                   float t1 = 1) {
    test::Rng rng(seed);
    Batch b;
    for (size_t i = 0; i < n; ++i) {
        b.s.push_back(float(rng.uniform(s0, s1)));
        b.t.push_back(float(rng.uniform(t0, t1)));
        const test::Footprint4 f = test::random_footprint(rng, 1e-4, 0.15, 12);
        b.dsdx.push_back(f.dsdx), b.dtdx.push_back(f.dtdx);
        b.dsdy.push_back(f.dsdy), b.dtdy.push_back(f.dtdy);
    }
    return b;
}

std::vector<float> sample_all(const MipPyramid& tex, const TextureOpt& opt, const Batch& b,
                              int nc) {
    std::vector<float> out(size_t(nc) * b.s.size());
    sample(tex, opt, b.view(), nc, out.data());
    return out;
}

// Each of the set's first `count` textures sampled alone with its own wrap modes and fill.
std::vector<std::vector<float>> per_texture(const TextureSet& set, const TextureOpt& opt,
                                            const Batch& b, TextureHandle count) {
    std::vector<std::vector<float>> alone;
    for (TextureHandle k = 0; k < count; ++k) {
        TextureOpt o = opt;
        o.swrap = set.params(k).swrap, o.twrap = set.params(k).twrap;
        o.fill = set.params(k).fill;
        alone.push_back(sample_all(set.texture(k), o, b, 4));
    }
    return alone;
}

bool same_bits(float a, float b) {
    return std::memcmp(&a, &b, 4) == 0;
}

// Three textures of different sizes, channel counts, wrap modes and fills.
TextureSet noise_rgb_gray() {
    TextureSet set;
    set.add("noise", MipPyramid(test::random_image(67, 45, 4, 1)),
            TextureParams{Wrap::Periodic, Wrap::Mirror, 0.25f});
    set.add("rgb", MipPyramid(test::random_image(30, 97, 3, 3)),
            TextureParams{Wrap::Mirror, Wrap::Periodic, 2.0f});
    set.add("gray", MipPyramid(test::random_image(128, 1, 1, 2)));
    return set;
}

// A set call of batch b with handles h (one per request, 4 channels out) on each thread
// count given: the per-texture calls' bits (the fill where a handle is not one of the set's),
// one group per texture met, every bad handle counted as filled.
void check_against_alone(const TextureSet& set, const TextureOpt& opt, const Batch& b,
                         const std::vector<TextureHandle>& h, std::initializer_list<int> threads) {
    const TextureHandle count = TextureHandle(set.size());
    const std::vector<std::vector<float>> alone = per_texture(set, opt, b, count);
    const size_t n = h.size();
    size_t bad = 0;
    std::vector<bool> met(count, false);
    for (auto x : h) x < count ? void(met[x] = true) : void(++bad);
    for (int t : threads) {
        CAPTURE(t);
        SampleConfig config;
        config.threads = t;
        std::vector<float> out(4 * n);
        const SetSampleReport r = sample(set, opt, b.view(), h.data(), 0, 4, out.data(), config);
        CHECK(r.groups == size_t(std::count(met.begin(), met.end(), true)));
        CHECK(r.bad_handle == bad);
        CHECK(r.filled() == bad);
        size_t differ = 0;
        for (size_t i = 0; i < n; ++i)
            for (int c = 0; c < 4; ++c) {
                const float want = h[i] < count ? alone[h[i]][c * n + i] : opt.fill;
                differ += !same_bits(out[c * n + i], want);
            }
        CHECK(differ == 0);
    }
}

// Writes a UDIM asset's tiles as float EXRs under a fresh folder; the pattern's path.
std::string write_tiles(const std::string& dir, const std::vector<int>& tiles, int w, int h,
                        int nc) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    for (int tile : tiles)
        write_image(udim_name(dir + "/wood.<UDIM>.exr", tile), test::random_image(w, h, nc, tile));
    return dir + "/wood.<UDIM>.exr";
}

}  // namespace

TEST_CASE("texture set: UDIM tile numbers and names") {
    CHECK(udim_tile(0.5f, 0.5f) == 1001);
    CHECK(udim_tile(0.0f, 0.0f) == 1001);
    CHECK(udim_tile(9.99f, 0.0f) == 1010);
    CHECK(udim_tile(0.0f, 1.0f) == 1011);
    CHECK(udim_tile(3.5f, 2.25f) == 1024);
    CHECK(udim_tile(10.0f, 0.0f) == 0);
    CHECK(udim_tile(-0.01f, 0.5f) == 0);
    CHECK(udim_tile(0.5f, -0.01f) == 0);
    CHECK(udim_tile(NAN, 0.5f) == 0);
    CHECK(udim_tile(0.5f, INFINITY) == 0);
    CHECK(udim_name("a/wood.<UDIM>.tx", 1012) == "a/wood.1012.tx");
    CHECK(is_udim_pattern("wood.<UDIM>.tx"));
    CHECK_FALSE(is_udim_pattern("wood.1001.tx"));
}

TEST_CASE("texture set: a mixed batch equals per-texture calls bit for bit" *
          doctest::test_suite("isa")) {
    // Different sizes (npot, 1-row), channel counts, wrap modes and fills per texture.
    TextureSet set;
    const TextureParams p0{Wrap::Periodic, Wrap::Mirror, 0.25f};
    const TextureParams p1{Wrap::Black, Wrap::Clamp, -1.0f};
    const TextureParams p2{Wrap::Mirror, Wrap::Periodic, 2.0f};
    set.add("noise", MipPyramid(test::random_image(67, 45, 4, 1)), p0);
    set.add("gray", MipPyramid(test::random_image(128, 1, 1, 2)), p1);
    set.add("rgb", MipPyramid(test::random_image(30, 97, 3, 3)), p2);
    CHECK(set.size() == 3);
    CHECK(set.find("gray") == 1);
    CHECK(set.find("none") == kNoTexture);
    CHECK(set.nchannels() == 4);
    CHECK(set.bytes() == set.texture(0).bytes() + set.texture(1).bytes() + set.texture(2).bytes());

    const size_t n = 5000;
    const Batch b = random_batch(n, 7, -1.5f, 2.5f, -1.0f, 2.0f);
    test::Rng rng(8);
    auto pick = [&] {
        const double u = rng.uniform();
        return u < 0.05 ? 3 : u < 0.08 ? kNoTexture : TextureHandle(rng.uniform() * 3);
    };
    // Random handles take the sorting path; runs of 64-400 equal handles (bad ones too) the
    // in-place path.
    std::vector<TextureHandle> random_h(n), runs_h;
    for (auto& x : random_h) x = pick();
    while (runs_h.size() < n)
        runs_h.resize(std::min(n, runs_h.size() + 64 + size_t(rng.uniform() * 336)), pick());
    for (int layout = 0; layout < 2; ++layout)
        for (Filter f : kAllFilters) {
            const std::vector<TextureHandle>& h = layout ? runs_h : random_h;
            INFO(filter_name(f) << (layout ? " runs" : " random"));
            TextureOpt opt;
            opt.filter = f;
            opt.fill = 0.5f;
            // One thread, and two (the runs in place split into tasks across threads).
            check_against_alone(set, opt, b, h, {1, 2});
        }
}

// Not rerun per ISA: what is checked is the grouping (both sides run the same kernels).
TEST_CASE("texture set: a large random batch, grouped in parallel, equals per-texture calls") {
    const TextureSet set = noise_rgb_gray();
    // More than two chunks of the parallel grouping (16384 requests); texture 2 first met
    // late, in the third chunk, so the groups are made out of handle order.
    const size_t n = 40000;
    const Batch b = random_batch(n, 9, -1.5f, 2.5f, -1.0f, 2.0f);
    test::Rng rng(10);
    std::vector<TextureHandle> h(n);
    for (size_t i = 0; i < n; ++i) {
        const double u = rng.uniform();
        h[i] = u < 0.04   ? 5
               : u < 0.06 ? kNoTexture
                          : TextureHandle(rng.uniform() * (i < 35000 ? 2 : 3));
    }
    for (Filter f : {Filter::Bilinear, Filter::Trilinear}) {
        INFO(filter_name(f));
        TextureOpt opt;
        opt.filter = f;
        opt.fill = 0.5f;
        check_against_alone(set, opt, b, h, {1, 2});
    }
}

// Not rerun per ISA: what is checked is the split of the runs (both sides run the same
// kernels).
TEST_CASE("texture set: runs longer than a task, split over threads, equal per-texture calls") {
    const TextureSet set = noise_rgb_gray();
    // Runs of 3000 to 9000 requests (pieces of 4096 cut from the longer ones), a bad handle's
    // run among them.
    const size_t n = 30000;
    const Batch b = random_batch(n, 13, -1.5f, 2.5f, -1.0f, 2.0f);
    std::vector<TextureHandle> h;
    test::Rng rng(14);
    const TextureHandle pick[] = {0, 1, 2, 7, 1, 0, 2};
    for (int k = 0; h.size() < n; ++k)
        h.resize(std::min(n, h.size() + 3000 + size_t(rng.uniform() * 6000)), pick[k % 7]);
    REQUIRE(std::count(h.begin(), h.end(), TextureHandle(7)) > 0);
    for (Filter f : {Filter::Bilinear, Filter::Aniso}) {  // caller's order; texture order
        INFO(filter_name(f));
        TextureOpt opt;
        opt.filter = f;
        opt.fill = 0.5f;
        check_against_alone(set, opt, b, h, {0, 1, 2});
    }
}

TEST_CASE("texture set: one handle for the whole batch is the single-texture call") {
    TextureSet set;
    set.add("a", MipPyramid(test::random_image(50, 40, 2, 4)));
    const TextureHandle hb = set.add("b", MipPyramid(test::random_image(33, 65, 4, 5)));
    const Batch b = random_batch(3000, 9);
    TextureOpt opt;
    opt.filter = Filter::Aniso;
    std::vector<float> out(4 * 3000);
    const SetSampleReport r = sample(set, opt, b.view(), nullptr, hb, 4, out.data());
    CHECK(r.groups == 1);
    CHECK(r.filled() == 0);
    const std::vector<float> want = sample_all(set.texture(hb), opt, b, 4);
    CHECK(std::memcmp(out.data(), want.data(), out.size() * 4) == 0);
    // A bad handle for the whole batch: all fill, counted, no exception.
    const SetSampleReport bad = sample(set, opt, b.view(), nullptr, 7, 4, out.data());
    CHECK(bad.bad_handle == 3000);
    CHECK(std::all_of(out.begin(), out.end(), [&](float v) { return v == opt.fill; }));
}

TEST_CASE("texture set: UDIM tiles equal the tile files sampled alone; holes get fill") {
    const std::string dir = test::tmp_path("udim");
    // Tiles 1001, 1002 and 1011 exist; 1012 (s in [1, 2), t in [1, 2)) is a hole.
    const std::string pattern = write_tiles(dir, {1001, 1002, 1011}, 40, 24, 3);
    TextureSet set;
    const TextureHandle h = set.add_file(pattern);
    CHECK(set.is_udim(h));
    CHECK(set.params(h).swrap == Wrap::Clamp);
    CHECK(set.bytes() == 0);  // nothing loaded yet
    const size_t n = 4000;
    const Batch b = random_batch(n, 11, 0.0f, 2.0f, 0.0f, 2.0f);
    for (Filter f : {Filter::Bilinear, Filter::Trilinear, Filter::EWA}) {
        INFO(filter_name(f));
        TextureOpt opt;
        opt.filter = f;
        std::vector<float> out(3 * n);
        const SetSampleReport r = sample(set, opt, b.view(), nullptr, h, 3, out.data());
        size_t hole = 0, differ = 0;
        for (int tile : {1001, 1002, 1011}) {
            const MipPyramid alone(load_image(udim_name(pattern, tile)));
            TextureOpt o = opt;
            o.swrap = o.twrap = Wrap::Clamp;
            for (size_t i = 0; i < n; ++i) {
                if (udim_tile(b.s[i], b.t[i]) != tile) continue;
                const std::vector<float> want = test::sample1(
                    alone, o, b.s[i] - std::floor(b.s[i]), b.t[i] - std::floor(b.t[i]), b.dsdx[i],
                    b.dtdx[i], b.dsdy[i], b.dtdy[i]);
                for (int c = 0; c < 3; ++c) differ += !same_bits(out[c * n + i], want[c]);
            }
        }
        for (size_t i = 0; i < n; ++i)
            if (udim_tile(b.s[i], b.t[i]) == 1012) {
                ++hole;
                for (int c = 0; c < 3; ++c) CHECK(out[c * n + i] == set.params(h).fill);
            }
        CHECK(differ == 0);
        CHECK(hole > 500);
        CHECK(r.missing_tile == hole);
        CHECK(r.failed_tile == 0);
        CHECK(r.groups == 3);
        CHECK(r.errors.empty());
    }
    CHECK(set.bytes() > 0);
    CHECK(test::error_of([&] { set.texture(h); }).find("UDIM") != std::string::npos);
    std::filesystem::remove_all(dir);
}

TEST_CASE(
    "texture set: a tile file gone or broken before it is needed gives fill and an error "
    "naming it") {
    const std::string dir = test::tmp_path("udim_bad");
    const std::string pattern = write_tiles(dir, {1001, 1002, 1003}, 16, 16, 1);
    TextureSet set;
    const TextureHandle h = set.add_file(pattern);
    std::filesystem::remove(udim_name(pattern, 1002));
    {
        std::ofstream f(udim_name(pattern, 1003), std::ios::binary | std::ios::trunc);
        f << "not an image at all";
    }
    const size_t n = 3000;
    const Batch b = random_batch(n, 12, 0.0f, 3.0f, 0.0f, 1.0f);
    TextureOpt opt;
    std::vector<float> out(n);
    for (int pass = 0; pass < 2; ++pass) {  // the second call finds the same state
        const SetSampleReport r = sample(set, opt, b.view(), nullptr, h, 1, out.data());
        size_t in1 = 0, gone = 0;
        for (size_t i = 0; i < n; ++i) {
            const int tile = udim_tile(b.s[i], b.t[i]);
            in1 += tile == 1001;
            gone += tile == 1002 || tile == 1003;
            if (tile != 1001) CHECK(out[i] == 0.0f);
        }
        CHECK(r.failed_tile == gone);
        CHECK(r.groups == 1);
        REQUIRE(r.errors.size() == 2);
        const std::string all = r.errors[0] + "\n" + r.errors[1];
        CHECK(test::contains(all, udim_name(pattern, 1002)));
        CHECK(test::contains(all, udim_name(pattern, 1003)));
        // The good tile is still right.
        const MipPyramid alone(load_image(udim_name(pattern, 1001)));
        TextureOpt o = opt;
        o.swrap = o.twrap = Wrap::Clamp;
        size_t differ = 0;
        for (size_t i = 0; i < n; ++i)
            if (udim_tile(b.s[i], b.t[i]) == 1001)
                differ += !same_bits(out[i], test::sample1(alone, o, b.s[i], b.t[i], b.dsdx[i],
                                                           b.dtdx[i], b.dsdy[i], b.dtdy[i])[0]);
        CHECK(in1 > 500);
        CHECK(differ == 0);
    }
    std::filesystem::remove_all(dir);
}

TEST_CASE("texture set: bad registrations are errors naming what is wrong") {
    TextureSet set;
    set.add("a", MipPyramid(test::random_image(8, 8, 1, 1)));
    CHECK(test::contains(
        test::error_of([&] { set.add("a", MipPyramid(test::random_image(4, 4, 1, 2))); }),
        "'a' is already in the set"));
    const std::string none = test::tmp_path("nothing_here.<UDIM>.exr");
    CHECK(test::contains(test::error_of([&] { set.add_file(none); }), "no tile file"));
    const std::string missing = test::tmp_path("missing.exr");
    CHECK(test::contains(test::error_of([&] { set.add_file(missing); }), missing));
    CHECK(test::contains(test::error_of([&] { set.name(5); }), "handle 5"));
    CHECK(set.size() == 1);
}

TEST_CASE("texture set: CLI sample with several textures and a texture channel, and info") {
    namespace fs = std::filesystem;
    const std::string a = test::tmp_path("set_cli_a.exr"), b = test::tmp_path("set_cli_b.exr");
    const std::string req_path = test::tmp_path("set_cli_req.exr");
    const std::string out_path = test::tmp_path("set_cli_out.exr");
    const std::string log = test::tmp_path("set_cli_stdout.txt");
    write_image(a, test::random_image(40, 30, 3, 21));
    write_image(b, test::random_image(17, 64, 3, 22));
    const Batch batch = random_batch(20 * 10, 23);
    RequestArrays req;
    req.width = 20, req.height = 10;
    req.s = batch.s, req.t = batch.t, req.dsdx = batch.dsdx, req.dtdx = batch.dtdx;
    req.dsdy = batch.dsdy, req.dtdy = batch.dtdy;
    // 0, 1, then bad ones: out of range, negative, not an integer.
    const float idx[] = {0, 1, 1, 0, 2, -1, 0.5f, 1};
    for (size_t i = 0; i < req.s.size(); ++i) req.texture.push_back(idx[i % 8]);
    write_request_file(req_path, req);
    fs::remove(out_path);
    const std::string cmd = test::q(BATCHTEX_CLI) + " sample " + test::q(a) + " " + test::q(b) +
                            " " + test::q(req_path) + " -o " + test::q(out_path) +
                            " --filter aniso --wrap clamp >" + test::q(log) + " 2>&1";
    REQUIRE_MESSAGE(test::run(cmd) == 0, test::read_text(log));
    const std::string text = test::read_text(log);
    CHECK_MESSAGE(test::contains(text, "textures: 2"), text);
    CHECK_MESSAGE(test::contains(text, "filled: 75 (texture index out of range: 75"), text);

    const MipPyramid ta = load_texture(a), tb = load_texture(b);
    TextureOpt opt;
    opt.filter = Filter::Aniso;
    opt.swrap = opt.twrap = Wrap::Clamp;
    const std::vector<float> ra = sample_all(ta, opt, batch, 3), rb = sample_all(tb, opt, batch, 3);
    const Image out = load_image(out_path);
    REQUIRE(out.nchannels == 3);
    const size_t n = req.s.size();
    size_t differ = 0;
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
            const float k = idx[i % 8];
            const float want = k == 0 ? ra[c * n + i] : k == 1 ? rb[c * n + i] : 0.0f;
            differ += out.texels[i * 3 + c] != want;
        }
    CHECK(differ == 0);

    // info: the file's format and levels, the in-memory levels and their bytes.
    const std::string info =
        test::q(BATCHTEX_CLI) + " info " + test::q(b) + " >" + test::q(log) + " 2>&1";
    REQUIRE(test::run(info) == 0);
    const std::string itext = test::read_text(log);
    CHECK_MESSAGE(test::contains(itext, "3 channels of float"), itext);
    CHECK_MESSAGE(test::contains(itext, "texel format in memory: float, 3 channels"), itext);
    CHECK_MESSAGE(test::contains(itext, "level 0: 17 x 64, 13056 bytes  (from the file)"), itext);
    CHECK_MESSAGE(test::contains(itext, "level 6: 1 x 1"), itext);
    CHECK_MESSAGE(test::contains(itext, "bytes: " + std::to_string(tb.bytes())), itext);
    const std::string bad = test::q(BATCHTEX_CLI) + " info " + test::q(test::tmp_path("nope.exr")) +
                            " >" + test::q(log) + " 2>&1";
    CHECK(test::run(bad) == 1);
    CHECK(test::contains(test::read_text(log), "nope.exr"));
}
