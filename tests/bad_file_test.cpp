// Bad files the loader must refuse with an Error naming the file and the reason, without
// crashing or allocating what the header claims: declared sizes far past the cap (PNG, EXR),
// corrupt and truncated .tx, mip chains of the wrong sizes, wrong extensions, and request
// files whose channels hold the wrong type. Also the memory cap's exact boundary.
// (tests/io_test.cpp covers missing, zero-length, truncated and garbage files.)
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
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

std::string read_bytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << bytes;
    REQUIRE(f.good());
}

// PNG chunks need a CRC-32 (ISO 3309) over type and data.
uint32_t crc32(const std::string& bytes) {
    uint32_t c = 0xffffffffu;
    for (unsigned char b : bytes) {
        c ^= b;
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
}

std::string be32(uint32_t v) {
    return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
}

std::string png_chunk(const std::string& type, const std::string& data) {
    return be32(uint32_t(data.size())) + type + data + be32(crc32(type + data));
}

// A well-formed PNG header declaring w x h RGB 8-bit, a few bytes of image data, and IEND.
std::string png_declaring(uint32_t w, uint32_t h) {
    std::string ihdr = be32(w) + be32(h) + std::string("\x08\x02\x00\x00\x00", 5);
    return std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) +
           png_chunk("IDAT", std::string("\x78\x9c\x63\x00\x00\x00\x01\x00\x01", 9)) +
           png_chunk("IEND", "");
}

// Both loaders refuse the file with an Error naming it; returns load_texture's message.
std::string check_refused(const std::string& path, const LoadOptions& opt = {}) {
    const std::string e1 = error_of([&] { load_image(path, opt); });
    CHECK_MESSAGE(contains(e1, path), e1);
    const std::string e2 = error_of([&] { load_texture(path, opt); });
    CHECK_MESSAGE(contains(e2, path), e2);
    return e2;
}

// A .tx made by maketx from random texels (float, or 8-bit with "-d uint8" in `args`).
std::string make_tx(const std::string& name, int w, int h, const std::string& args = "") {
    const std::string src = test::tmp_path(name + ".src.exr"), tx = test::tmp_path(name);
    write_image(src, test::random_image(w, h, 3, 77));
    const std::string cmd = std::string("'") + BATCHTEX_MAKETX + "' '" + src + "' " + args +
                            " -o '" + tx + "' >/dev/null 2>&1";
    REQUIRE_MESSAGE(run(cmd) == 0, cmd);
    return tx;
}

}  // namespace

TEST_CASE("bad files: a PNG declaring 100000x100000 is refused from its header") {
    const std::string path = test::tmp_path("bad_huge.png");
    write_bytes(path, png_declaring(100000, 100000));
    // 100000^2 RGB floats are 120 GB: past the default 8 GiB cap, refused before allocating
    // (under ASan an attempt would abort the test).
    const std::string e = check_refused(path);
    CHECK_MESSAGE(contains(e, "max_bytes"), e);
    const std::string e1 = error_of([&] { load_image(path); });
    CHECK_MESSAGE(contains(e1, "needs 120000000000 bytes"), e1);
    // 20000 x 20000 fits the default cap but not a 64 MiB one: refused, not allocated.
    const std::string mid = test::tmp_path("bad_mid.png");
    write_bytes(mid, png_declaring(20000, 20000));
    LoadOptions opt;
    opt.max_bytes = size_t(64) << 20;
    const std::string e2 = check_refused(mid, opt);
    CHECK_MESSAGE(contains(e2, "max_bytes"), e2);
}

TEST_CASE("bad files: a PNG chunk declaring 1.7 GB is refused before libpng allocates it") {
    // Found by the image fuzz target: libpng allocated the declared length of a tEXt chunk
    // (1.8 GB resident, 15 s) inside OIIO's open().
    const std::string path = test::tmp_path("bad_chunk.png");
    std::string png = png_declaring(8, 8);
    const std::string text = png_chunk("tEXt", std::string("Comment\0hello", 13));
    std::string bad = text;
    bad.replace(0, 4, be32(1775154688u));
    png.insert(33, bad);  // after IHDR
    write_bytes(path, png);
    const std::string e = check_refused(path);
    CHECK_MESSAGE(contains(e, "chunk 'tEXt' at byte 33 declares 1775154688 bytes"), e);
}

TEST_CASE(
    "bad files: an EXR attribute declaring more bytes than the file is refused before OpenEXR "
    "reads it") {
    // Found by the image fuzz target: OpenEXR allocates an attribute of unknown type at its
    // declared size.
    const std::string path = test::tmp_path("bad_attr.exr");
    write_image(path, test::random_image(4, 4, 3, 6));
    std::string bytes = read_bytes(path);
    const std::string key = std::string("dataWindow\0box2i\0", 17);
    const size_t at = bytes.find(key);
    REQUIRE(at != std::string::npos);
    const int32_t huge = 2000000000;
    bytes.replace(at + key.size(), 4, reinterpret_cast<const char*>(&huge), 4);
    write_bytes(path, bytes);
    const std::string e = check_refused(path);
    CHECK_MESSAGE(contains(e, "attribute 'dataWindow' (box2i) declares 2000000000 bytes"), e);
}

TEST_CASE("bad files: an EXR whose data window claims 100000x100000 is refused") {
    const std::string path = test::tmp_path("bad_huge.exr");
    write_image(path, test::random_image(4, 4, 3, 5));
    std::string bytes = read_bytes(path);
    const std::string key = std::string("dataWindow\0box2i\0", 17);
    const size_t at = bytes.find(key);
    REQUIRE(at != std::string::npos);
    // box2i: size (4 bytes), then xmin, ymin, xmax, ymax as little-endian int32.
    const size_t box = at + key.size() + 4;
    const int32_t window[4] = {0, 0, 99999, 99999};
    bytes.replace(box, 16, reinterpret_cast<const char*>(window), 16);
    write_bytes(path, bytes);
    const std::string e = check_refused(path);
    MESSAGE("huge EXR: " << e);
}

TEST_CASE("bad files: a corrupt or truncated .tx gives an Error naming it") {
    const std::string tx = make_tx("bad_src.tx", 96, 64);
    const std::string good = read_bytes(tx);
    REQUIRE(good.size() > 2000);
    // Truncated inside the header and level 0: both loaders refuse it.
    const std::string head = test::tmp_path("bad_trunc_head.tx");
    write_bytes(head, good.substr(0, good.size() / 50));
    check_refused(head);
    // Truncated past level 0 (levels are stored in order, each 64x64 tile padded): the
    // missing levels make load_texture refuse it; load_image needs only level 0.
    for (double frac : {0.3, 0.7, 0.97}) {
        CAPTURE(frac);
        const std::string path = test::tmp_path("bad_trunc.tx");
        write_bytes(path, good.substr(0, size_t(good.size() * frac)));
        const std::string e = error_of([&] { load_texture(path); });
        CHECK_MESSAGE(contains(e, path), e);
        CHECK_MESSAGE(contains(e, "mip level"), e);
        try {
            CHECK(load_image(path).width == 96);
        } catch (const Error& err) {
            CHECK_MESSAGE(contains(err.what(), path), err.what());
        }
    }
    // Tile data overwritten: libtiff stops inflating a tile once it has its bytes, so zlib's
    // checksum is never checked and such damage may load as wrong texels. The contract is
    // no crash (ASan stage) and, where the damage is detected, an Error naming the file.
    std::string corrupt = good;
    for (size_t i = good.size() / 3; i < good.size() * 2 / 3; ++i)
        corrupt[i] = char(0xa5 ^ (i * 31));
    const std::string path = test::tmp_path("bad_corrupt.tx");
    write_bytes(path, corrupt);
    try {
        const MipPyramid tex = load_texture(path);
        CHECK(tex.width() == 96);
        MESSAGE("corrupt .tx tile data: loaded (libtiff does not detect it)");
    } catch (const Error& e) {
        CHECK_MESSAGE(contains(e.what(), path), e.what());
    }
    // The TIFF header's version broken.
    std::string magic = good;
    magic[2] = 'X';
    const std::string mpath = test::tmp_path("bad_magic.tx");
    write_bytes(mpath, magic);
    const std::string e = check_refused(mpath);
    CHECK_MESSAGE(contains(e, "Not a TIFF file"), e);
}

// Sets ImageWidth and ImageLength of the TIFF's IFD number `ifd` (little-endian, as
// maketx writes) to w x h.
void patch_tiff_size(std::string& b, int ifd, uint32_t w, uint32_t h) {
    auto u16 = [&](size_t at) {
        return uint32_t(uint8_t(b[at])) | uint32_t(uint8_t(b[at + 1])) << 8;
    };
    auto u32 = [&](size_t at) { return u16(at) | u16(at + 2) << 16; };
    REQUIRE(b.substr(0, 2) == "II");
    size_t off = u32(4);
    for (int k = 0; k < ifd; ++k) off = u32(off + 2 + 12 * u16(off));
    REQUIRE(off > 0);
    const uint32_t n = u16(off);
    int patched = 0;
    for (uint32_t e = 0; e < n; ++e) {
        const size_t at = off + 2 + 12 * e;
        const uint32_t tag = u16(at), type = u16(at + 2);
        if (tag != 256 && tag != 257) continue;
        const uint32_t v = tag == 256 ? w : h;
        REQUIRE((type == 3 || type == 4));
        for (int i = 0; i < (type == 3 ? 2 : 4); ++i) b[at + 8 + i] = char(v >> (8 * i));
        ++patched;
    }
    REQUIRE(patched == 2);
}

TEST_CASE("bad files: a .tx whose level 1 is larger than level 0 is refused before reading it") {
    // A 32x32 .tx: level 1 (16x16) is one 64x64 tile, so declaring it 64x64 keeps the file
    // readable by libtiff; the loader checks every level's size against the chain first.
    std::string bytes = read_bytes(make_tx("bad_chain_src.tx", 32, 32));
    patch_tiff_size(bytes, 1, 64, 64);
    const std::string path = test::tmp_path("bad_chain.tx");
    write_bytes(path, bytes);
    const std::string e = error_of([&] { load_texture(path); });
    CHECK_MESSAGE(contains(e, path), e);
    CHECK_MESSAGE(contains(e, "mip level 1 is 64x64, expected 16x16"), e);
    // load_image reads level 0 only; use_file_mips = false ignores the file's levels.
    CHECK(load_image(path).width == 32);
    LoadOptions opt;
    opt.use_file_mips = false;
    CHECK(load_texture(path, opt).nlevels() == 6);
}

TEST_CASE("bad files: an EXR named .png and an unknown extension") {
    const Image img = test::random_image(8, 8, 3, 3);
    const std::string exr = test::tmp_path("bad_misnamed_src.exr"),
                      png = test::tmp_path("bad_misnamed.png");
    write_image(exr, img);
    fs::copy_file(exr, png, fs::copy_options::overwrite_existing);
    // OIIO finds the format by content: the file loads as the EXR it is, or is an Error.
    try {
        const Image back = load_image(png);
        CHECK(back.texels == img.texels);
    } catch (const Error& e) {
        CHECK_MESSAGE(contains(e.what(), png), e.what());
    }
    const std::string txt = test::tmp_path("bad_unknown.notanimage");
    write_bytes(txt, "plain text, not an image\n");
    check_refused(txt);
}

TEST_CASE("bad files: the memory cap is exact and checked before anything is read") {
    const std::string path = test::tmp_path("bad_cap.exr");
    write_image(path, test::random_image(100, 30, 3, 8));
    // load_image: exactly the image's float bytes.
    const size_t image = size_t(100) * 30 * 3 * 4;
    LoadOptions opt;
    opt.max_bytes = image;
    CHECK(load_image(path, opt).width == 100);
    opt.max_bytes = image - 1;
    CHECK(contains(error_of([&] { load_image(path, opt); }), "max_bytes"));
    // load_texture: level 0 as read plus the whole pyramid (the chain to 1x1, padded).
    size_t chain = 0;
    for (int w = 100, h = 30;; w = std::max(1, w / 2), h = std::max(1, h / 2)) {
        chain += size_t(w) * h * 3 * 4;
        if (w == 1 && h == 1) break;
    }
    chain += MipPyramid::kTailPadding * sizeof(float);
    opt.max_bytes = image + chain;
    const MipPyramid tex = load_texture(path, opt);
    CHECK(tex.bytes() == chain);
    opt.max_bytes = image + chain - 1;
    const std::string e = error_of([&] { load_texture(path, opt); });
    CHECK_MESSAGE(contains(e, path), e);
    CHECK_MESSAGE(contains(e, std::to_string(image + chain)), e);
    // A wide 1-row texture's pyramid is twice its base, not the 4/3 of a square one.
    const std::string wide = test::tmp_path("bad_cap_wide.exr");
    write_image(wide, test::random_image(4096, 1, 1, 9));
    const size_t wide_base = 4096 * 4,
                 wide_chain = 8191 * 4 + MipPyramid::kTailPadding * sizeof(float);
    opt.max_bytes = wide_base + wide_base * 4 / 3;  // what a 4/3 estimate would have allowed
    CHECK(contains(error_of([&] { load_texture(wide, opt); }), "max_bytes"));
    opt.max_bytes = wide_base + wide_chain;
    CHECK(load_texture(wide, opt).bytes() == wide_chain);
    // A .tx's own levels count as read: file levels plus the pyramid.
    const std::string tx = make_tx("bad_cap.tx", 64, 64);
    LoadOptions txopt;
    txopt.max_bytes = 2 * load_texture(tx).bytes();
    CHECK(load_texture(tx, txopt).width() == 64);
    txopt.max_bytes -= 64;
    CHECK(contains(error_of([&] { load_texture(tx, txopt); }), "max_bytes"));
}

TEST_CASE("bad files: an 8-bit .tx with a corrupt mip level is an Error naming the file") {
    const std::string tx = make_tx("bad_tx8.tx", 32, 32, "-d uint8");
    LoadOptions as_codes;
    as_codes.srgb8_format = TexelFormat::UInt8;
    const MipPyramid good = load_texture(tx, as_codes);
    CHECK(good.format() == TexelFormat::UInt8);
    CHECK(good.nlevels() == 6);
    // Level 1 declared larger than level 0: refused before any level is read.
    std::string bytes = read_bytes(tx);
    patch_tiff_size(bytes, 1, 64, 64);
    const std::string path = test::tmp_path("bad_tx8_chain.tx");
    write_bytes(path, bytes);
    for (const LoadOptions& opt : {as_codes, LoadOptions{}}) {
        const std::string e = error_of([&] { load_texture(path, opt); });
        CHECK_MESSAGE(contains(e, path), e);
        CHECK_MESSAGE(contains(e, "mip level 1 is 64x64, expected 16x16"), e);
    }
    // Truncated: refused, naming the file.
    const std::string cut = test::tmp_path("bad_tx8_cut.tx");
    const std::string all = read_bytes(tx);
    write_bytes(cut, all.substr(0, all.size() * 7 / 10));
    const std::string e2 = error_of([&] { load_texture(cut, as_codes); });
    CHECK_MESSAGE(contains(e2, cut), e2);
}

TEST_CASE("bad files: a request channel of the wrong type names the channel and the type") {
    const std::string path = test::tmp_path("bad_req_type.exr");
    {
        auto out = OIIO::ImageOutput::create(path);
        REQUIRE(out);
        OIIO::ImageSpec spec(4, 2, 6, OIIO::TypeDesc::FLOAT);
        spec.channelnames = {"s", "t", "dsdx", "dtdx", "dsdy", "dtdy"};
        spec.channelformats = {OIIO::TypeDesc::UINT,  OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::FLOAT,
                               OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::FLOAT};
        REQUIRE(out->open(path, spec));
        std::vector<float> px(4 * 2 * 6, 0.25f);
        REQUIRE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
        REQUIRE(out->close());
    }
    const std::string e = error_of([&] { read_request_file(path); });
    CHECK_MESSAGE(contains(e, path), e);
    CHECK_MESSAGE(contains(e, "channel 's'"), e);
    CHECK_MESSAGE(contains(e, "uint"), e);
}
