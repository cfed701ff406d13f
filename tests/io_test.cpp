// Image and request files through OpenImageIO, maketx-made mip levels, bad files, and the
// batchtex command's sample subcommand.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <doctest/doctest.h>

#include "test_util.h"

namespace fs = std::filesystem;
using namespace batchtex;
using namespace batchtex::test;

namespace {

// Writes 8-bit texels with OIIO directly (no batchtex encoding), sRGB-tagged as PNG is,
// exactly as given (the file's bytes are px).
void write_png_u8(const std::string& path, int w, int h, int nc, const std::vector<uint8_t>& px) {
    REQUIRE(px.size() == size_t(w) * h * nc);
    auto out = OIIO::ImageOutput::create(path);
    REQUIRE(out);
    OIIO::ImageSpec spec(w, h, nc, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:ColorSpace", "sRGB");
    // The texels are stored as given (PNG's straight alpha): without this OIIO takes them as
    // premultiplied and divides the colour by alpha.
    spec.attribute("oiio:UnassociatedAlpha", 1);
    REQUIRE(out->open(path, spec));
    REQUIRE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
    REQUIRE(out->close());
}

// Writes float texels with OIIO directly, with the given channel names.
void write_exr_float(const std::string& path, int w, int h, const std::vector<std::string>& names,
                     const std::vector<float>& px) {
    const int nc = int(names.size());
    REQUIRE(px.size() == size_t(w) * h * nc);
    auto out = OIIO::ImageOutput::create(path);
    REQUIRE(out);
    OIIO::ImageSpec spec(w, h, nc, OIIO::TypeDesc::FLOAT);
    spec.channelnames = names;
    REQUIRE(out->open(path, spec));
    REQUIRE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
    REQUIRE(out->close());
}

// Every mip level of a file as OIIO reads it (float, all channels).
std::vector<Image> oiio_levels(const std::string& path) {
    std::vector<Image> levels;
    auto in = OIIO::ImageInput::open(path);
    REQUIRE_MESSAGE(in, OIIO::geterror());
    for (int m = 0; in->seek_subimage(0, m); ++m) {
        const OIIO::ImageSpec& s = in->spec();
        Image img(s.width, s.height, s.nchannels);
        REQUIRE(in->read_image(0, m, 0, s.nchannels, OIIO::TypeDesc::FLOAT, img.texels.data()));
        levels.push_back(std::move(img));
    }
    return levels;
}

// Both loaders throw an Error naming the file.
void check_load_error(const std::string& path) {
    const std::string e1 = error_of([&] { load_image(path); });
    CHECK_MESSAGE(contains(e1, path), e1);
    const std::string e2 = error_of([&] { load_texture(path); });
    CHECK_MESSAGE(contains(e2, path), e2);
}

void write_bytes(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << bytes;
    REQUIRE(f.good());
}

RequestArrays random_requests(int w, int h, uint64_t seed) {
    test::Rng rng(seed);
    RequestArrays r;
    r.width = w;
    r.height = h;
    const size_t n = size_t(w) * h;
    for (size_t i = 0; i < n; ++i) {
        r.s.push_back(float(rng.uniform()));
        r.t.push_back(float(rng.uniform()));
        r.dsdx.push_back(float(rng.uniform(-0.01, 0.01)));
        r.dtdx.push_back(float(rng.uniform(-0.01, 0.01)));
        r.dsdy.push_back(float(rng.uniform(-0.01, 0.01)));
        r.dtdy.push_back(float(rng.uniform(-0.01, 0.01)));
    }
    r.hit.assign(n, 1);
    return r;
}

void check_same_texels(const Image& a, const Image& b) {
    REQUIRE(a.width == b.width);
    REQUIRE(a.height == b.height);
    REQUIRE(a.nchannels == b.nchannels);
    size_t bad = 0;
    for (size_t i = 0; i < a.texels.size(); ++i) bad += a.texels[i] != b.texels[i];
    CHECK(bad == 0);
}

// Writes a 300x200 random float EXR next to `out` and runs maketx on it to make `out`;
// returns the source's path.
std::string make_maketx_texture(const std::string& out) {
    // Each test case has its own source file: ctest may run them in parallel.
    const std::string src = out + ".src.exr";
    write_image(src, test::random_image(300, 200, 3, 1234));
    const std::string cmd =
        q(BATCHTEX_MAKETX) + " " + q(src) + " -o " + q(out) + " >/dev/null 2>&1";
    REQUIRE_MESSAGE(run(cmd) == 0, cmd);
    return src;
}

void check_file_mips(const std::string& path) {
    const std::string src = make_maketx_texture(path);
    const MipPyramid tex = load_texture(path);
    const int expect[9][2] = {{300, 200}, {150, 100}, {75, 50}, {37, 25}, {18, 12},
                              {9, 6},     {4, 3},     {2, 1},   {1, 1}};
    REQUIRE(tex.nlevels() == 9);
    CHECK(tex.nchannels() == 3);
    for (int l = 0; l < 9; ++l) {
        CAPTURE(l);
        CHECK(tex.width(l) == expect[l][0]);
        CHECK(tex.height(l) == expect[l][1]);
    }
    const std::vector<Image> file = oiio_levels(path);
    REQUIRE(file.size() == 9);
    for (int l = 0; l < 9; ++l) {
        CAPTURE(l);
        check_same_texels(tex.level(l), file[l]);
    }
    // Level 0 is the source image itself (float in, float out).
    check_same_texels(tex.level(0), load_image(src));
}

}  // namespace

TEST_CASE("io: 8-bit sRGB PNG loads as linear light") {
    const std::string path = test::tmp_path("io_srgb.png");
    const int w = 16, h = 16, nc = 3;
    std::vector<uint8_t> px(size_t(w) * h * nc);
    for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t((i * 7 + i / 3) % 256);
    px[0] = 0;
    px[1] = 255;
    px[2] = 10;  // below the sRGB linear-segment threshold (10/255 < 0.04045)
    write_png_u8(path, w, h, nc, px);

    const Image img = load_image(path);
    REQUIRE(img.width == w);
    REQUIRE(img.height == h);
    REQUIRE(img.nchannels == nc);
    for (size_t i = 0; i < px.size(); ++i) {
        CAPTURE(i);
        CHECK(std::fabs(img.texels[i] - srgb_to_linear(px[i] / 255.0f)) <= 1e-6f);
    }
    CHECK(img.texels[0] == 0.0f);
    CHECK(img.texels[1] == doctest::Approx(1.0).epsilon(1e-6));

    // load_texture as float gives the same level 0 and a full chain down to 1x1; by default
    // it holds the decoded values as half (rounded to nearest: within 2^-11 relative).
    LoadOptions as_float;
    as_float.keep_format = false;
    const MipPyramid tex = load_texture(path, as_float);
    check_same_texels(tex.level(0), img);
    const Image held(load_texture(path).level(0));
    for (size_t i = 0; i < px.size(); ++i)
        CHECK(std::fabs(held.texels[i] - img.texels[i]) <= img.texels[i] * 0x1p-11f);
    CHECK(tex.nlevels() == 5);
    CHECK(tex.width(tex.nlevels() - 1) == 1);
}

TEST_CASE("io: RGBA PNG decodes colour to linear and keeps alpha raw") {
    const std::string path = test::tmp_path("io_srgba.png");
    const int w = 8, h = 8, nc = 4;
    std::vector<uint8_t> px(size_t(w) * h * nc);
    for (int i = 0; i < w * h; ++i) {
        px[i * 4 + 0] = uint8_t(i * 4);
        px[i * 4 + 1] = uint8_t(255 - i * 3);
        px[i * 4 + 2] = uint8_t(i * 11 % 256);
        // Opaque pixels: the colour must be exactly the decoded file value. The others
        // check that alpha is never decoded.
        px[i * 4 + 3] = i < w * h / 2 ? 255 : uint8_t(i * 5 % 256);
    }
    write_png_u8(path, w, h, nc, px);

    const Image img = load_image(path);
    REQUIRE(img.nchannels == 4);
    for (int i = 0; i < w * h; ++i) {
        CAPTURE(i);
        const float* t = img.texels.data() + i * 4;
        CHECK(t[3] == doctest::Approx(px[i * 4 + 3] / 255.0).epsilon(1e-6));
        if (px[i * 4 + 3] == 255)
            for (int c = 0; c < 3; ++c)
                CHECK(std::fabs(t[c] - srgb_to_linear(px[i * 4 + c] / 255.0f)) <= 1e-6f);
    }
}

// OIIO's PNG reader associates alpha by default (in the encoded values, not in linear
// light); the loader asks for straight colour so the sRGB decode sees the file's values.
// Either convention would pass, as long as it is the same for every texel.
TEST_CASE("io: semi-transparent PNG colour is straight or linear-premultiplied") {
    const std::string path = test::tmp_path("io_srgba_semi.png");
    const int w = 8, h = 8, nc = 4;
    std::vector<uint8_t> px(size_t(w) * h * nc);
    for (int i = 0; i < w * h; ++i) {
        px[i * 4 + 0] = uint8_t(100 + i * 2);
        px[i * 4 + 1] = uint8_t(200 - i);
        px[i * 4 + 2] = uint8_t(60 + i);
        px[i * 4 + 3] = uint8_t(64 + i * 2);
    }
    write_png_u8(path, w, h, nc, px);
    for (bool linearize : {true, false}) {
        CAPTURE(linearize);
        LoadOptions opt;
        opt.linearize_srgb = linearize;
        const Image img = load_image(path, opt);
        REQUIRE(img.nchannels == 4);
        int straight = 0, premult = 0;
        for (int i = 0; i < w * h; ++i)
            for (int c = 0; c < 3; ++c) {
                const float v = px[i * 4 + c] / 255.0f;
                const float d = linearize ? srgb_to_linear(v) : v;
                const float a = px[i * 4 + 3] / 255.0f;
                const float got = img.texels[size_t(i) * 4 + c];
                straight += std::fabs(got - d) <= 1e-6f;
                premult += std::fabs(got - d * a) <= 1e-6f;
            }
        CHECK_MESSAGE((straight == w * h * 3 || premult == w * h * 3),
                      "straight matches " << straight << ", premultiplied " << premult << " of "
                                          << w * h * 3 << "; texel 0 is " << img.texels[0]
                                          << ", file " << int(px[0]) << " alpha " << int(px[3]));
    }
}

// OIIO's PNG writer would take the colour as premultiplied and divide it by alpha;
// write_image marks it straight.
TEST_CASE("io: write_image RGBA PNG with alpha < 1 stores and reloads the colour") {
    const std::string path = test::tmp_path("io_write_semi.png");
    Image img(3, 1, 4);
    const float colour[3] = {0.05f, 0.2f, 0.5f};
    for (int x = 0; x < 3; ++x) {
        for (int c = 0; c < 3; ++c) img.texel(x, 0)[c] = colour[c] * (x + 1) / 3.0f;
        img.texel(x, 0)[3] = 0.5f;
    }
    write_image(path, img);

    // The file's bytes, as stored (no alpha association on read).
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    REQUIRE(in);
    std::vector<uint8_t> bytes(3 * 4);
    REQUIRE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, bytes.data()));
    int straight = 0, divided = 0;
    for (int x = 0; x < 3; ++x)
        for (int c = 0; c < 3; ++c) {
            const float v = img.texel(x, 0)[c];
            const int b = bytes[x * 4 + c];
            straight += std::abs(b - int(std::lround(255 * linear_to_srgb(v)))) <= 1;
            divided += std::abs(b - int(std::lround(255 * linear_to_srgb(v / 0.5f)))) <= 1;
        }
    CHECK_MESSAGE((straight == 9 || divided == 9),
                  "file bytes " << int(bytes[0]) << " " << int(bytes[1]) << " " << int(bytes[2]));
    const Image back = load_image(path);
    REQUIRE(back.texels.size() == img.texels.size());
    for (size_t i = 0; i < img.texels.size(); ++i) {
        CAPTURE(i);
        CHECK(back.texels[i] == doctest::Approx(img.texels[i]).epsilon(0.02));
    }
}

TEST_CASE("io: linearize_srgb=false keeps raw 8-bit values") {
    const std::string path = test::tmp_path("io_raw.png");
    const int w = 16, h = 4, nc = 4;
    std::vector<uint8_t> px(size_t(w) * h * nc);
    for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t(i * 13 % 256);
    for (size_t i = 3; i < px.size(); i += 4) px[i] = 255;  // opaque: no alpha association
    write_png_u8(path, w, h, nc, px);

    LoadOptions raw;
    raw.linearize_srgb = false;
    const Image img = load_image(path, raw);
    REQUIRE(img.texels.size() == px.size());
    for (size_t i = 0; i < px.size(); ++i) {
        CAPTURE(i);
        CHECK(std::fabs(img.texels[i] - px[i] / 255.0f) <= 1e-6f);
    }
    const MipPyramid tex = load_texture(path, raw);
    check_same_texels(tex.level(0), img);
}

TEST_CASE("io: write_image PNG round trip is within 8-bit sRGB quantisation") {
    const std::string path = test::tmp_path("io_write.png");
    Image img = test::random_image(13, 7, 3, 77);
    write_image(path, img);
    const Image back = load_image(path);
    REQUIRE(back.nchannels == 3);
    REQUIRE(back.texels.size() == img.texels.size());
    for (size_t i = 0; i < img.texels.size(); ++i) {
        CAPTURE(i);
        // Half an 8-bit step in sRGB, times the largest slope of the decoding curve.
        const float v = img.texels[i];
        const float enc = linear_to_srgb(v);
        const float tol = std::fabs(srgb_to_linear(std::min(1.0f, enc + 0.5f / 255)) -
                                    srgb_to_linear(std::max(0.0f, enc - 0.5f / 255))) +
                          1e-6f;
        CHECK(std::fabs(back.texels[i] - v) <= tol);
    }
}

TEST_CASE("io: float EXR round trip is exact for 1 to 4 channels") {
    for (int nc = 1; nc <= 4; ++nc) {
        CAPTURE(nc);
        const std::string path = test::tmp_path("io_rt" + std::to_string(nc) + ".exr");
        Image img = test::random_image(19, 11, nc, 100 + nc);
        // Values no 8-bit or half path would keep.
        img.texels[0] = -3.25e-7f;
        img.texels[1] = 65519.5f * 3;
        img.texels[2] = 1.0f / 3.0f;
        write_image(path, img);
        const Image back = load_image(path);
        check_same_texels(back, img);
        const MipPyramid tex = load_texture(path);
        check_same_texels(tex.level(0), img);
        CHECK(tex.nlevels() == 5);  // 19x11 9x5 4x2 2x1 1x1
    }
}

TEST_CASE("io: EXR with more than 4 channels keeps the first 4") {
    for (int nc : {5, 7}) {
        CAPTURE(nc);
        const std::string path = test::tmp_path("io_wide" + std::to_string(nc) + ".exr");
        const Image img = test::random_image(9, 6, nc, 200 + nc);
        write_image(path, img);
        // What OIIO itself reads back, all channels, in its channel order.
        const std::vector<Image> file = oiio_levels(path);
        REQUIRE(file.size() == 1);
        REQUIRE(file[0].nchannels == nc);
        const Image back = load_image(path);
        REQUIRE(back.nchannels == 4);
        REQUIRE(back.width == 9);
        REQUIRE(back.height == 6);
        size_t bad_file = 0, bad_orig = 0;
        for (int p = 0; p < 9 * 6; ++p)
            for (int c = 0; c < 4; ++c) {
                bad_file += back.texels[p * 4 + c] != file[0].texels[p * nc + c];
                bad_orig += back.texels[p * 4 + c] != img.texels[p * nc + c];
            }
        CHECK(bad_file == 0);
        // Default names R, G, B, A, channel4... keep their order in the file.
        CHECK(bad_orig == 0);
        const MipPyramid tex = load_texture(path);
        CHECK(tex.nchannels() == 4);
        check_same_texels(tex.level(0), back);
    }
}

TEST_CASE("io: maketx .tx keeps the file's mip levels") {
    check_file_mips(test::tmp_path("io_maketx.tx"));
}

TEST_CASE("io: maketx mipmapped .exr keeps the file's mip levels") {
    check_file_mips(test::tmp_path("io_maketx_mip.exr"));
}

TEST_CASE("io: use_file_mips=false builds its own pyramid") {
    const std::string path = test::tmp_path("io_maketx_own.tx");
    make_maketx_texture(path);
    const MipPyramid file = load_texture(path);
    LoadOptions opt;
    opt.use_file_mips = false;
    const MipPyramid own = load_texture(path, opt);
    REQUIRE(own.nlevels() == file.nlevels());
    for (int l = 0; l < own.nlevels(); ++l) {
        CAPTURE(l);
        CHECK(own.width(l) == file.width(l));
        CHECK(own.height(l) == file.height(l));
    }
    check_same_texels(own.level(0), file.level(0));
    // It is the pyramid batchtex builds from level 0, level by level.
    Image expect = own.level(0);
    for (int l = 1; l < own.nlevels(); ++l) {
        CAPTURE(l);
        expect = build_next_level(expect);
        check_same_texels(own.level(l), expect);
    }
    // Every level keeps the mean of level 0 (exact area averages).
    const std::vector<double> mean0 = own.mean();
    for (int l = 1; l < own.nlevels(); ++l) {
        const Image& lv = own.level(l);
        for (int c = 0; c < 3; ++c) {
            double m = 0;
            for (int p = 0; p < lv.width * lv.height; ++p) m += lv.texels[size_t(p) * 3 + c];
            m /= double(lv.width) * lv.height;
            CAPTURE(l);
            CAPTURE(c);
            CHECK(m == doctest::Approx(mean0[c]).epsilon(1e-5));
        }
    }
    // Level 1 halves even sizes (a 2x2 box, like maketx's); 75x50 -> 37x25 is an odd
    // reduction, where batchtex's 3-tap area average is not maketx's filter.
    auto max_diff = [](const Image& a, const Image& b) {
        double d = 0;
        for (size_t i = 0; i < a.texels.size(); ++i)
            d = std::max(d, double(std::fabs(a.texels[i] - b.texels[i])));
        return d;
    };
    CHECK(max_diff(own.level(1), file.level(1)) <= 1e-6);
    CHECK(max_diff(own.level(3), file.level(3)) > 1e-4);
}

TEST_CASE("io: missing file gives an Error naming it") {
    const std::string path = test::tmp_path("io_does_not_exist.exr");
    fs::remove(path);
    check_load_error(path);
    const std::string e = error_of([&] { read_request_file(path); });
    CHECK_MESSAGE(contains(e, path), e);
}

TEST_CASE("io: zero-length files give an Error naming them") {
    for (const char* name : {"io_empty.exr", "io_empty.png", "io_empty.tx"}) {
        const std::string path = test::tmp_path(name);
        write_bytes(path, "");
        CAPTURE(path);
        check_load_error(path);
        const std::string e = error_of([&] { read_request_file(path); });
        CHECK_MESSAGE(contains(e, path), e);
    }
}

TEST_CASE("io: truncated PNG and EXR give an Error naming them") {
    const Image img = test::random_image(64, 64, 4, 9);
    for (const char* name : {"io_trunc.png", "io_trunc.exr"}) {
        const std::string path = test::tmp_path(name);
        CAPTURE(path);
        write_image(path, img);
        const auto size = fs::file_size(path);
        REQUIRE(size > 100);
        fs::resize_file(path, size / 2);
        check_load_error(path);
    }
    // A truncated request file too.
    const std::string req = test::tmp_path("io_trunc_req.exr");
    write_request_file(req, random_requests(64, 64, 3));
    fs::resize_file(req, fs::file_size(req) / 2);
    const std::string e = error_of([&] { read_request_file(req); });
    CHECK_MESSAGE(contains(e, req), e);
}

TEST_CASE("io: garbage bytes with an image extension give an Error naming the file") {
    std::string junk;
    test::Rng rng(5);
    for (int i = 0; i < 4096; ++i) junk.push_back(char(rng.next() & 0xff));
    for (const char* name : {"io_garbage.exr", "io_garbage.png", "io_garbage.tx"}) {
        const std::string path = test::tmp_path(name);
        CAPTURE(path);
        write_bytes(path, junk);
        check_load_error(path);
    }
    // Text, and a file with the PNG signature and nothing valid after it.
    const std::string text = test::tmp_path("io_text.exr");
    write_bytes(text, "this is not an image\n");
    check_load_error(text);
    const std::string sig = test::tmp_path("io_sig_only.png");
    write_bytes(sig, std::string("\x89PNG\r\n\x1a\n", 8) + junk.substr(0, 64));
    check_load_error(sig);
}

TEST_CASE("io: a PNG named .exr loads correctly or gives an Error naming it") {
    const std::string png = test::tmp_path("io_misnamed_src.png");
    const std::string path = test::tmp_path("io_misnamed.exr");
    const int w = 8, h = 8, nc = 3;
    std::vector<uint8_t> px(size_t(w) * h * nc);
    for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t(i * 29 % 256);
    write_png_u8(png, w, h, nc, px);
    fs::copy_file(png, path, fs::copy_options::overwrite_existing);
    bool loaded = false;
    try {
        const Image img = load_image(path);
        loaded = true;
        REQUIRE(img.texels.size() == px.size());
        for (size_t i = 0; i < px.size(); ++i) {
            CAPTURE(i);
            CHECK(std::fabs(img.texels[i] - srgb_to_linear(px[i] / 255.0f)) <= 1e-6f);
        }
        LoadOptions as_float;
        as_float.keep_format = false;
        check_same_texels(load_texture(path, as_float).level(0), img);
    } catch (const Error& e) {
        CHECK_MESSAGE(contains(e.what(), path), e.what());
    }
    MESSAGE("PNG named .exr: " << std::string(loaded ? "loaded as PNG" : "rejected with an Error"));
}

TEST_CASE("io: max_bytes smaller than the image gives an Error naming the cap") {
    const std::string path = test::tmp_path("io_cap.exr");
    write_image(path, test::random_image(256, 256, 4, 11));  // 1 MiB of float texels
    LoadOptions opt;
    opt.max_bytes = size_t(512) << 10;  // 512 KiB
    for (int k = 0; k < 2; ++k) {
        const std::string e = error_of([&] {
            if (k == 0)
                load_image(path, opt);
            else
                load_texture(path, opt);
        });
        CAPTURE(e);
        CHECK(contains(e, path));
        CHECK(contains(e, "cap"));
    }
    // A cap the texture fits in loads it (load_texture holds level 0 and the pyramid).
    opt.max_bytes = size_t(4) << 20;
    CHECK(load_texture(path, opt).width() == 256);
}

TEST_CASE("io: request file round trip") {
    const std::string path = test::tmp_path("io_req.exr");
    RequestArrays r = random_requests(21, 13, 42);
    r.s[0] = -1.5e6f;
    r.t[1] = 1e-30f;
    r.dsdx[2] = -0.0f;
    write_request_file(path, r);
    const RequestArrays back = read_request_file(path);
    CHECK(back.width == r.width);
    CHECK(back.height == r.height);
    REQUIRE(back.size() == r.size());
    CHECK(back.s == r.s);
    CHECK(back.t == r.t);
    CHECK(back.dsdx == r.dsdx);
    CHECK(back.dtdx == r.dtdx);
    CHECK(back.dsdy == r.dsdy);
    CHECK(back.dtdy == r.dtdy);
    CHECK(std::signbit(back.dsdx[2]));
    CHECK(back.hit == std::vector<unsigned char>(r.size(), 1));
    CHECK(back.hit_count() == r.size());

    // Not a full grid: an Error, not a bad file.
    RequestArrays bad = r;
    bad.s.pop_back();
    CHECK_THROWS_AS(write_request_file(test::tmp_path("io_req_bad.exr"), bad), Error);
}

TEST_CASE("io: request channels are read by name in any order") {
    const std::string path = test::tmp_path("io_req_order.exr");
    const int w = 5, h = 3;
    const std::vector<std::string> names = {"dtdy", "s", "foo", "t", "dsdy", "dtdx", "dsdx", "R"};
    std::vector<float> px(size_t(w) * h * names.size());
    // Channel k of pixel p holds 1000 k + p, "foo" and "R" hold junk.
    for (int p = 0; p < w * h; ++p)
        for (size_t k = 0; k < names.size(); ++k) px[p * names.size() + k] = float(1000 * k + p);
    write_exr_float(path, w, h, names, px);
    const RequestArrays r = read_request_file(path);
    REQUIRE(r.width == w);
    REQUIRE(r.height == h);
    REQUIRE(r.size() == size_t(w * h));
    auto value = [&](const char* name, int p) {
        for (size_t k = 0; k < names.size(); ++k)
            if (names[k] == name) return float(1000 * k + p);
        return -1.0f;
    };
    for (int p = 0; p < w * h; ++p) {
        CAPTURE(p);
        CHECK(r.s[p] == value("s", p));
        CHECK(r.t[p] == value("t", p));
        CHECK(r.dsdx[p] == value("dsdx", p));
        CHECK(r.dtdx[p] == value("dtdx", p));
        CHECK(r.dsdy[p] == value("dsdy", p));
        CHECK(r.dtdy[p] == value("dtdy", p));
    }
}

TEST_CASE("io: request file without dsdx gives an Error naming the channel and file") {
    const std::string path = test::tmp_path("io_req_nodsdx.exr");
    const std::vector<std::string> names = {"s", "t", "dtdx", "dsdy", "dtdy"};
    write_exr_float(path, 4, 2, names, std::vector<float>(4 * 2 * names.size(), 0.25f));
    const std::string e = error_of([&] { read_request_file(path); });
    CAPTURE(e);
    CHECK(contains(e, path));
    CHECK(contains(e, "dsdx"));

    // An ordinary RGB image is not a request file either.
    const std::string rgb = test::tmp_path("io_req_rgb.exr");
    write_image(rgb, test::random_image(4, 4, 3, 1));
    const std::string e2 = error_of([&] { read_request_file(rgb); });
    CHECK_MESSAGE(contains(e2, rgb), e2);
}

TEST_CASE("io: CLI sample matches batchtex::sample") {
    const std::string tex_path = test::tmp_path("io_cli_tex.exr");
    const std::string req_path = test::tmp_path("io_cli_req.exr");
    const std::string out_path = test::tmp_path("io_cli_out.exr");
    const std::string stdout_path = test::tmp_path("io_cli_stdout.txt");
    const std::string stderr_path = test::tmp_path("io_cli_stderr.txt");
    write_image(tex_path, test::random_image(64, 48, 4, 31));
    const RequestArrays req = random_requests(37, 23, 32);
    write_request_file(req_path, req);
    fs::remove(out_path);

    const std::string cmd = q(BATCHTEX_CLI) + " sample " + q(tex_path) + " " + q(req_path) +
                            " -o " + q(out_path) + " --filter bilinear >" + q(stdout_path) + " 2>" +
                            q(stderr_path);
    const int rc = run(cmd);
    REQUIRE_MESSAGE(rc == 0, cmd << "\nstderr: " << read_text(stderr_path));

    const MipPyramid tex = load_texture(tex_path);
    TextureOpt opt;
    opt.filter = Filter::Bilinear;
    const int nc = tex.nchannels();
    std::vector<float> result(size_t(nc) * req.size());
    sample(tex, opt, req.view(), nc, result.data());

    const Image out = load_image(out_path);
    REQUIRE(out.width == 37);
    REQUIRE(out.height == 23);
    REQUIRE(out.nchannels == nc);
    size_t bad = 0;
    for (size_t i = 0; i < req.size(); ++i)
        for (int c = 0; c < nc; ++c) bad += out.texels[i * nc + c] != result[c * req.size() + i];
    CHECK(bad == 0);

    const std::string text = read_text(stdout_path);
    bool found = false;
    std::istringstream lines(text);
    for (std::string line; std::getline(lines, line);)
        if (line.rfind("ns/sample: ", 0) == 0) found = true;
    CHECK_MESSAGE(found, "stdout:\n" << text);
}

TEST_CASE("io: CLI sample with a missing texture fails naming the file") {
    const std::string tex_path = test::tmp_path("io_cli_missing_tex.exr");
    const std::string req_path = test::tmp_path("io_cli_req2.exr");
    const std::string out_path = test::tmp_path("io_cli_out2.exr");
    const std::string stderr_path = test::tmp_path("io_cli_stderr2.txt");
    fs::remove(tex_path);
    fs::remove(out_path);
    write_request_file(req_path, random_requests(4, 4, 1));
    const std::string cmd = q(BATCHTEX_CLI) + " sample " + q(tex_path) + " " + q(req_path) +
                            " -o " + q(out_path) + " >/dev/null 2>" + q(stderr_path);
    const int rc = run(cmd);
    CHECK(rc != 0);
    CHECK(rc != -1);  // exited, did not crash
    const std::string err = read_text(stderr_path);
    CHECK_MESSAGE(contains(err, tex_path), err);
    CHECK_FALSE(fs::exists(out_path));
}
