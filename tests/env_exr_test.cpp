// OpenEXR's own environment-map conventions (ImfEnvmap.h) against batchtex's reading and
// writing of them, checked with OpenEXR's functions: the cube map (`envmap` cube: a 1:6
// strip of faces seen from inside, sampled edge to edge).
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfEnvmap.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenImageIO/imageio.h>
#include <doctest/doctest.h>

#include "batchtex/batchtex.h"

#include "env_test_util.h"

using namespace batchtex;
using namespace batchtex::test;

namespace {

const char* kChannel[4] = {"R", "G", "B", "A"};

// Writes img (float channels R, G, B[, A]) with OpenEXR's own API, with the `envmap`
// attribute if given.
void write_exr(const std::string& path, const Image& img, const Imf::Envmap* envmap) {
    Imf::Header header(img.width, img.height);
    if (envmap) Imf::addEnvmap(header, *envmap);
    Imf::FrameBuffer fb;
    const size_t xs = sizeof(float) * img.nchannels, ys = xs * img.width;
    for (int c = 0; c < img.nchannels; ++c) {
        header.channels().insert(kChannel[c], Imf::Channel(Imf::FLOAT));
        fb.insert(kChannel[c], Imf::Slice(Imf::FLOAT, (char*)(img.texels.data() + c), xs, ys));
    }
    Imf::OutputFile out(path.c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(img.height);
}

// Reads an EXR with OpenEXR's API: its pixels (nc channels) and its envmap attribute
// (-1 without one).
Image read_exr(const std::string& path, int nc, int& envmap) {
    Imf::InputFile in(path.c_str());
    const Imath::Box2i dw = in.header().dataWindow();
    Image img(dw.max.x - dw.min.x + 1, dw.max.y - dw.min.y + 1, nc);
    envmap = Imf::hasEnvmap(in.header()) ? int(Imf::envmap(in.header())) : -1;
    Imf::FrameBuffer fb;
    const size_t xs = sizeof(float) * nc, ys = xs * img.width;
    for (int c = 0; c < nc; ++c)
        fb.insert(kChannel[c], Imf::Slice(Imf::FLOAT, (char*)(img.texels.data() + c), xs, ys));
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.max.y);
    return img;
}

// Bilinear value of channel c at image position (x, y) (pixel centres on integers), within
// the pixel rows [row0, row0 + n).
double bilinear_at(const Image& img, double x, double y, int row0, int n, int c) {
    const int x0 = std::min(int(std::floor(x)), img.width - 2);
    const int y0 = std::min(int(std::floor(y)), row0 + n - 2);
    const double fx = x - x0, fy = y - y0;
    auto at = [&](int i, int j) { return double(img.texel(i, j)[c]); };
    return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) +
           fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
}

}  // namespace

TEST_CASE("env exr: an OpenEXR cube map reads with OpenEXR's own face mapping") {
    // White noise, so a mirrored, turned or swapped face cannot pass.
    const int n = 9, nc = 3;
    const Image strip = random_image(n, 6 * n, nc, 77);
    const std::string path = tmp_path("exr_cube_in.exr");
    const Imf::Envmap cube = Imf::ENVMAP_CUBE;
    write_exr(path, strip, &cube);
    const Imath::Box2i dw(Imath::V2i(0, 0), Imath::V2i(n - 1, 6 * n - 1));
    for (EnvFormat given : {EnvFormat::Auto, EnvFormat::ExrCube}) {
        CAPTURE(env_format_name(given));
        const EnvImage env = load_env(path, given);
        CHECK(env.format == EnvFormat::ExrCube);
        REQUIRE(env.map.layout() == EnvLayout::Cube);
        REQUIRE(env.map.width() == n - 1);
        // Each texel: the file's bilinear value where OpenEXR puts the texel centre's
        // direction (its face and its position in the image).
        double worst = 0;
        for (int f = 0; f < 6; ++f) {
            const Image face = env.map.face_image(f);
            for (int j = 0; j < n - 1; ++j)
                for (int i = 0; i < n - 1; ++i) {
                    double d[3];
                    cube_to_direction(f, (i + 0.5) / (n - 1), (j + 0.5) / (n - 1), d);
                    Imf::CubeMapFace exr_face;
                    Imath::V2f pif;
                    Imf::CubeMap::faceAndPixelPosition(
                        Imath::V3f(float(d[0]), float(d[1]), float(d[2])), dw, exr_face, pif);
                    REQUIRE(int(exr_face) == f);
                    const Imath::V2f p = Imf::CubeMap::pixelPosition(exr_face, dw, pif);
                    for (int c = 0; c < nc; ++c)
                        worst =
                            std::max(worst, std::abs(face.texel(i, j)[c] -
                                                     bilinear_at(strip, p.x, p.y, f * n, n, c)));
                }
        }
        CHECK(worst < 2e-6);
    }
    // Without the attribute the same pixels are a plain 1:6 strip of upright GL faces.
    const std::string plain = tmp_path("exr_cube_plain.exr");
    write_exr(plain, strip, nullptr);
    const EnvImage vs = load_env(plain);
    CHECK(vs.format == EnvFormat::VStrip);
    CHECK(vs.map.width() == n);
}

TEST_CASE("env exr: exrcube writes a cube map that OpenEXR reads as one") {
    const std::array<Image, 6> faces_of_env = random_faces(8, 4, 200);
    EnvImage env;
    env.format = EnvFormat::HCross;
    env.map = EnvMap::from_cube(faces_of_env);
    const std::string path = tmp_path("exr_cube_out.exr");
    write_env(path, env, EnvFormat::ExrCube);
    int envmap = -2;
    const Image strip = read_exr(path, 4, envmap);
    CHECK(envmap == int(Imf::ENVMAP_CUBE));
    const int n = 9;
    REQUIRE(strip.width == n);
    REQUIRE(strip.height == 6 * n);
    // Every file pixel, placed and aimed by OpenEXR, holds batchtex's bilinear lookup at
    // that direction (the edge pixels too, which lie on the faces' edges).
    const Imath::Box2i dw(Imath::V2i(0, 0), Imath::V2i(n - 1, 6 * n - 1));
    std::vector<float> dir[3];
    std::vector<Imath::V2f> pos;
    for (int f = 0; f < 6; ++f)
        for (int py = 0; py < n; ++py)
            for (int px = 0; px < n; ++px) {
                const Imf::CubeMapFace face = Imf::CubeMapFace(f);
                const Imath::V3f d = Imf::CubeMap::direction(face, dw, Imath::V2f(px, py));
                dir[0].push_back(d.x), dir[1].push_back(d.y), dir[2].push_back(d.z);
                pos.push_back(Imf::CubeMap::pixelPosition(face, dw, Imath::V2f(px, py)));
            }
    EnvRequests req;
    for (int c = 0; c < 3; ++c) req.dir[c] = dir[c].data();
    req.n = pos.size();
    TextureOpt opt;
    opt.filter = Filter::Bilinear;
    std::vector<float> want(4 * req.n);
    env.map.lookup(opt, req, 4, want.data());
    double worst = 0;
    for (size_t k = 0; k < req.n; ++k) {
        const float* got = strip.texel(int(std::lround(pos[k].x)), int(std::lround(pos[k].y)));
        for (int c = 0; c < 4; ++c)
            worst = std::max(worst, double(std::abs(got[c] - want[c * req.n + k])));
    }
    CHECK(worst < 1e-5);
    // And without our lookup: a pixel inside a face lies on a corner of our texels, so it
    // is the mean of the four around it (white noise: a mirrored face cannot match).
    worst = 0;
    int inside = 0;
    for (size_t k = 0; k < req.n; ++k) {
        const double d[3] = {dir[0][k], dir[1][k], dir[2][k]};
        double s, t;
        const int f = direction_to_cube(d[0], d[1], d[2], s, t);
        const int i = int(std::lround(s * 8)), j = int(std::lround(t * 8));
        if (i < 1 || i > 7 || j < 1 || j > 7) continue;  // on a face's edge: blended
        ++inside;
        const Image& face = faces_of_env[f];
        const float* got = strip.texel(int(std::lround(pos[k].x)), int(std::lround(pos[k].y)));
        for (int c = 0; c < 4; ++c) {
            const double mean =
                0.25 * (double(face.texel(i - 1, j - 1)[c]) + face.texel(i, j - 1)[c] +
                        face.texel(i - 1, j)[c] + face.texel(i, j)[c]);
            worst = std::max(worst, std::abs(got[c] - mean));
        }
    }
    CHECK(inside == 6 * 7 * 7);
    CHECK(worst < 1e-5);
    // It reads back as an OpenEXR cube; a constant map survives the round trip exactly.
    CHECK(load_env(path).format == EnvFormat::ExrCube);
    CHECK(load_env(path).map.width() == 8);
    std::array<Image, 6> flat;
    for (int f = 0; f < 6; ++f) {
        flat[f] = Image(8, 8, 3);
        for (size_t i = 0; i < flat[f].texels.size(); ++i) flat[f].texels[i] = 0.25f * (1 + i % 3);
    }
    EnvImage c;
    c.map = EnvMap::from_cube(flat);
    write_env(path, c, EnvFormat::ExrCube);
    const EnvImage back = load_env(path);
    for (int f = 0; f < 6; ++f)
        for (size_t i = 0; i < flat[f].texels.size(); ++i)
            REQUIRE(std::abs(back.map.face_image(f).texels[i] - flat[f].texels[i]) < 1e-6f);
}

TEST_CASE("env exr: bad OpenEXR cube maps and cube-face files of other formats give errors") {
    const Imf::Envmap cube = Imf::ENVMAP_CUBE;
    // Not n x 6n, and faces of one pixel (no edge-to-edge step).
    const std::string wrong = tmp_path("exr_cube_wrong.exr"), tiny = tmp_path("exr_cube_1.exr");
    write_exr(wrong, random_image(9, 50, 3, 1), &cube);
    write_exr(tiny, random_image(1, 6, 3, 2), &cube);
    CHECK_THROWS_WITH_AS(load_env(wrong), doctest::Contains("exr_cube_wrong.exr"), Error);
    CHECK_THROWS_WITH_AS(load_env(wrong), doctest::Contains("9x50"), Error);
    CHECK_THROWS_WITH_AS(load_env(tiny), doctest::Contains("n >= 2"), Error);
    // A TIFF marked as a cube-face environment has another layout: an error unless the
    // layout is given.
    const std::string tif = tmp_path("cube_face_env.tif");
    {
        const Image img = random_image(8, 48, 3, 3);
        auto out = OIIO::ImageOutput::create(tif);
        REQUIRE(out);
        OIIO::ImageSpec spec(img.width, img.height, img.nchannels, OIIO::TypeDesc::FLOAT);
        spec.attribute("textureformat", "CubeFace Environment");
        REQUIRE(out->open(tif, spec));
        REQUIRE(out->write_image(OIIO::TypeDesc::FLOAT, img.texels.data()));
        REQUIRE(out->close());
    }
    CHECK_THROWS_WITH_AS(load_env(tif), doctest::Contains("cube_face_env.tif"), Error);
    CHECK_THROWS_WITH_AS(load_env(tif), doctest::Contains("face layout"), Error);
    CHECK(load_env(tif, EnvFormat::VStrip).map.width() == 8);
    // exrcube is an OpenEXR attribute: another file format is refused, and nothing written.
    EnvImage env;
    env.map = EnvMap::from_cube(random_faces(4, 3, 10));
    const std::string png = tmp_path("exr_cube_as.png");
    std::remove(png.c_str());
    CHECK_THROWS_WITH_AS(write_env(png, env, EnvFormat::ExrCube), doctest::Contains("OpenEXR"),
                         Error);
    CHECK_FALSE(std::ifstream(png).good());
    CHECK(parse_env_format("exrcube") == EnvFormat::ExrCube);
    CHECK(std::string(env_format_name(EnvFormat::ExrCube)) == "exrcube");
    CHECK(is_cube_format(EnvFormat::ExrCube));
}
