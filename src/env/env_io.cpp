// Environment-map files: layout names, detection, loading, cube packing, writing.
#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include "batchtex/direction.h"
#include "batchtex/env_convert.h"

#include "image/image_write.h"

namespace batchtex {

namespace {

struct FormatName {
    EnvFormat f;
    const char* name;
};
constexpr FormatName kFormats[] = {
    {EnvFormat::Auto, "auto"},           {EnvFormat::LatLong, "latlong"},
    {EnvFormat::CubeFiles, "cube"},      {EnvFormat::HCross, "hcross"},
    {EnvFormat::VCross, "vcross"},       {EnvFormat::HStrip, "hstrip"},
    {EnvFormat::VStrip, "vstrip"},       {EnvFormat::MirrorBall, "mirrorball"},
    {EnvFormat::SphereMap, "spheremap"}, {EnvFormat::Angular, "angular"},
    {EnvFormat::ExrCube, "exrcube"},
};

// OIIO's textureformat of an OpenEXR file whose `envmap` attribute says cube.
constexpr char kExrCubeTag[] = "CubeFace Environment";

// OpenEXR's cube faces (ImfEnvmap.h, CubeMap::direction and pixelPosition), in the order
// +x -x +y -y +z -z of its strip: the face's pixel (x, y) of n (y down within the face)
// looks along axis + a right + b down, a = 2x / (n - 1) - 1, b = 2y / (n - 1) - 1. Each
// face is direction.h's face mirrored: +-x and +-z left-right, +-y top-bottom.
struct ExrFace {
    double axis[3], right[3], down[3];
};
constexpr ExrFace kExrFaces[6] = {
    {{1, 0, 0}, {0, 0, 1}, {0, -1, 0}},  {{-1, 0, 0}, {0, 0, -1}, {0, -1, 0}},
    {{0, 1, 0}, {1, 0, 0}, {0, 0, -1}},  {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}},
    {{0, 0, 1}, {-1, 0, 0}, {0, -1, 0}}, {{0, 0, -1}, {1, 0, 0}, {0, -1, 0}},
};

double dot3(const double a[3], const double b[3]) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// Our cube of n - 1 texels a face from OpenEXR's strip of n pixels a face: each texel the
// bilinear value of the file's face at its centre's direction. (The same face: a texel
// centre lies inside its face.) The centres fall half-way between file pixels, so each
// is the mean of 2 x 2 of them.
std::array<Image, 6> unpack_exr_cube(const Image& img, const std::string& filename) {
    const int n = img.width;
    if (img.height != 6 * n || n < 2)
        throw Error("cannot load '" + filename + "' as exrcube: it is " +
                    std::to_string(img.width) + "x" + std::to_string(img.height) +
                    ", OpenEXR's cube map is n x 6n with n >= 2");
    const int m = n - 1, nc = img.nchannels;
    std::array<Image, 6> faces;
    for (int f = 0; f < 6; ++f) {
        const ExrFace& F = kExrFaces[f];
        faces[f] = Image(m, m, nc);
        for (int j = 0; j < m; ++j)
            for (int i = 0; i < m; ++i) {
                double d[3];
                cube_to_direction(f, (i + 0.5) / m, (j + 0.5) / m, d);
                const double ma = dot3(d, F.axis);
                const double x = (dot3(d, F.right) / ma + 1) * 0.5 * m,
                             y = (dot3(d, F.down) / ma + 1) * 0.5 * m;
                const int x0 = std::min(int(x), m - 1), y0 = std::min(int(y), m - 1);
                const double fx = x - x0, fy = y - y0;
                float* out = faces[f].texel(i, j);
                for (int c = 0; c < nc; ++c) {
                    auto at = [&](int xx, int yy) { return double(img.texel(xx, f * n + yy)[c]); };
                    out[c] = float((1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) +
                                   fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1)));
                }
            }
    }
    return faces;
}

// OpenEXR's strip of n + 1 pixels a face from our cube of n: each pixel a bilinear lookup
// (magnified: no differentials) at its direction; the edge pixels lie on the faces' edges,
// which the lookup blends across.
Image pack_exr_cube(const EnvMap& cube) {
    const int n = cube.width() + 1, nc = cube.nchannels();
    const size_t count = size_t(6) * n * n;
    std::vector<float> dir[3];
    for (auto& v : dir) v.resize(count);
    for (int f = 0; f < 6; ++f)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const double a = 2.0 * x / (n - 1) - 1, b = 2.0 * y / (n - 1) - 1;
                const size_t k = (size_t(f) * n + y) * n + x;
                for (int c = 0; c < 3; ++c)
                    dir[c][k] = float(kExrFaces[f].axis[c] + a * kExrFaces[f].right[c] +
                                      b * kExrFaces[f].down[c]);
            }
    EnvRequests req;
    for (int c = 0; c < 3; ++c) req.dir[c] = dir[c].data();
    req.n = count;
    TextureOpt opt;
    opt.filter = Filter::Bilinear;
    std::vector<float> value(size_t(nc) * count);
    cube.lookup(opt, req, nc, value.data());
    Image out(n, 6 * n, nc);
    for (size_t k = 0; k < count; ++k)
        for (int c = 0; c < nc; ++c) out.texels[k * nc + c] = value[size_t(c) * count + k];
    return out;
}

// Where each face sits in a packed cube image: grid size, cell per face, and whether the
// face is turned 180 degrees.
struct CubeLayout {
    int cols, rows;
    int cell[6][2];
    bool rot180[6];
};

CubeLayout cube_layout(EnvFormat fmt) {
    switch (fmt) {
        case EnvFormat::HCross:
            return {4, 3, {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 1}, {3, 1}}, {}};
        case EnvFormat::VCross:
            return {3,
                    4,
                    {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 1}, {1, 3}},
                    {false, false, false, false, false, true}};
        case EnvFormat::HStrip:
            return {6, 1, {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}, {5, 0}}, {}};
        case EnvFormat::VStrip:
            return {1, 6, {{0, 0}, {0, 1}, {0, 2}, {0, 3}, {0, 4}, {0, 5}}, {}};
        default:
            throw Error(std::string("'") + env_format_name(fmt) +
                        "' is not a single-image cube layout (hcross, vcross, hstrip, vstrip)");
    }
}

const char* kFaceTag[6] = {"px", "nx", "py", "ny", "pz", "nz"};

std::string face_file(const std::string& pattern, int f) {
    const size_t p = pattern.find('%');
    if (p == std::string::npos)
        throw Error("cube map pattern '" + pattern +
                    "' has no '%' (it is replaced by px, nx, py, ny, pz, nz)");
    return pattern.substr(0, p) + kFaceTag[f] + pattern.substr(p + 1);
}

std::string size_str(int w, int h) {
    return std::to_string(w) + "x" + std::to_string(h);
}

}  // namespace

const char* env_format_name(EnvFormat f) noexcept {
    for (const FormatName& e : kFormats)
        if (e.f == f) return e.name;
    return "?";
}

EnvFormat parse_env_format(std::string_view name) {
    for (const FormatName& e : kFormats)
        if (name == e.name) return e.f;
    if (name == "equirect" || name == "latlon") return EnvFormat::LatLong;
    if (name == "lightprobe") return EnvFormat::Angular;
    throw Error("unknown environment layout '" + std::string(name) +
                "' (latlong, cube, hcross, vcross, hstrip, vstrip, exrcube, mirrorball, "
                "spheremap, angular, auto)");
}

bool is_cube_format(EnvFormat f) noexcept {
    return f == EnvFormat::CubeFiles || f == EnvFormat::HCross || f == EnvFormat::VCross ||
           f == EnvFormat::HStrip || f == EnvFormat::VStrip || f == EnvFormat::ExrCube;
}

bool is_disc_format(EnvFormat f) noexcept {
    return f == EnvFormat::MirrorBall || f == EnvFormat::SphereMap || f == EnvFormat::Angular;
}

EnvFormat detect_env_format(int w, int h, const std::string& filename) {
    if (w == h)
        throw Error("cannot tell the layout of '" + filename + "' (" + size_str(w, h) +
                    ", square: mirrorball, spheremap, angular or a square latlong): give it");
    if (3 * w == 4 * h) return EnvFormat::HCross;
    if (4 * w == 3 * h) return EnvFormat::VCross;
    if (w == 6 * h) return EnvFormat::HStrip;
    if (h == 6 * w) return EnvFormat::VStrip;
    return EnvFormat::LatLong;
}

Image pack_cube(const EnvMap& cube, EnvFormat fmt) {
    if (cube.layout() != EnvLayout::Cube) throw Error("pack_cube: not a cube map");
    if (fmt == EnvFormat::ExrCube) return pack_exr_cube(cube);
    const CubeLayout L = cube_layout(fmt);
    const int n = cube.width(), nc = cube.nchannels();
    Image out(L.cols * n, L.rows * n, nc);  // zero: the empty cells are black
    for (int f = 0; f < 6; ++f) {
        const ImageView face = cube.face(f).level(0);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const int si = L.rot180[f] ? n - 1 - i : i, sj = L.rot180[f] ? n - 1 - j : j;
                std::copy_n(face.texel(si, sj), nc,
                            out.texel(L.cell[f][0] * n + i, L.cell[f][1] * n + j));
            }
    }
    return out;
}

std::array<Image, 6> unpack_cube(const Image& img, EnvFormat fmt, const std::string& filename) {
    if (fmt == EnvFormat::ExrCube) return unpack_exr_cube(img, filename);
    const CubeLayout L = cube_layout(fmt);
    const int n = img.width / L.cols;
    if (n < 1 || img.width != L.cols * n || img.height != L.rows * n)
        throw Error("cannot load '" + filename + "' as " + env_format_name(fmt) + ": it is " +
                    size_str(img.width, img.height) + ", the layout needs " +
                    std::to_string(L.cols) + "n x " + std::to_string(L.rows) + "n");
    std::array<Image, 6> faces;
    for (int f = 0; f < 6; ++f) {
        faces[f] = Image(n, n, img.nchannels);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const int si = L.rot180[f] ? n - 1 - i : i, sj = L.rot180[f] ? n - 1 - j : j;
                std::copy_n(img.texel(L.cell[f][0] * n + i, L.cell[f][1] * n + j), img.nchannels,
                            faces[f].texel(si, sj));
            }
    }
    return faces;
}

EnvImage load_env(const std::string& filename, EnvFormat fmt, const LoadOptions& opt) {
    if (fmt == EnvFormat::Auto && filename.find('%') != std::string::npos)
        fmt = EnvFormat::CubeFiles;
    EnvImage env;
    if (fmt == EnvFormat::CubeFiles) {
        std::array<Image, 6> faces;
        for (int f = 0; f < 6; ++f) {
            const std::string file = face_file(filename, f);
            faces[f] = load_image(file, opt);
            if (faces[f].width != faces[f].height)
                throw Error("cube face '" + file + "' is " +
                            size_str(faces[f].width, faces[f].height) + ": faces must be square");
            if (f > 0 &&
                (faces[f].width != faces[0].width || faces[f].nchannels != faces[0].nchannels))
                throw Error(
                    "cube face '" + file + "' is " + size_str(faces[f].width, faces[f].height) +
                    " with " + std::to_string(faces[f].nchannels) + " channels, but '" +
                    face_file(filename, 0) + "' is " + size_str(faces[0].width, faces[0].height) +
                    " with " + std::to_string(faces[0].nchannels));
        }
        env.format = fmt;
        env.map = EnvMap::from_cube(faces);
        return env;
    }
    if (fmt == EnvFormat::Auto) {
        // OpenEXR marks its cube maps; another format's cube-face environment (a DDS or KTX
        // cube, a tagged TIFF) has a face layout of its own, which the aspect ratio would
        // misread. (A file the header read cannot open is load_image's to report.)
        TextureFileInfo info;
        try {
            info = read_texture_info(filename);
        } catch (const Error&) {
        }
        if (info.texture_format == kExrCubeTag) {
            if (info.format_name != "openexr")
                throw Error("cannot load '" + filename + "': it is a " + info.format_name +
                            " cube-face environment, whose face layout batchtex does not know; "
                            "give its layout: exrcube if it holds OpenEXR's strip (a file "
                            "converted from one), else hcross, vcross, hstrip or vstrip");
            fmt = EnvFormat::ExrCube;
        }
    }
    Image img = load_image(filename, opt);
    if (fmt == EnvFormat::Auto) fmt = detect_env_format(img.width, img.height, filename);
    env.format = fmt;
    if (fmt == EnvFormat::LatLong) {
        env.map = EnvMap::from_latlong(img);
    } else if (is_cube_format(fmt)) {
        env.map = EnvMap::from_cube(unpack_cube(img, fmt, filename));
    } else {
        if (img.width != img.height)
            throw Error("cannot load '" + filename + "' as " + env_format_name(fmt) + ": it is " +
                        size_str(img.width, img.height) + ", a disc layout needs a square image");
        env.disc = MipPyramid(img);
    }
    return env;
}

EnvMap load_envmap(const std::string& filename, EnvFormat fmt, const LoadOptions& opt) {
    EnvImage env = load_env(filename, fmt, opt);
    if (!env.is_disc()) return env.map;
    TextureOpt to;
    to.filter = Filter::EWA;
    return convert_env(env, EnvFormat::LatLong, 2 * env.disc.width(), to).map;
}

void write_env(const std::string& filename, const EnvImage& env, EnvFormat fmt) {
    if (fmt == EnvFormat::Auto) fmt = env.format;
    if (env.is_disc()) {
        if (fmt != env.format)
            throw Error(std::string("cannot write a ") + env_format_name(env.format) +
                        " image as " + env_format_name(fmt) + " (convert it first)");
        write_image(filename, Image(env.disc.level(0)));
        return;
    }
    const bool cube = env.map.layout() == EnvLayout::Cube;
    if (fmt == EnvFormat::LatLong && !cube) {
        write_image(filename, env.map.face_image(0));
    } else if (cube && fmt == EnvFormat::CubeFiles) {
        for (int f = 0; f < 6; ++f) write_image(face_file(filename, f), env.map.face_image(f));
    } else if (cube && fmt == EnvFormat::ExrCube) {
        detail::write_image_with_texture_format(filename, pack_cube(env.map, fmt), {}, kExrCubeTag);
    } else if (cube && is_cube_format(fmt)) {
        write_image(filename, pack_cube(env.map, fmt));
    } else {
        throw Error(std::string("cannot write a ") + env_layout_name(env.map.layout()) +
                    " map as " + env_format_name(fmt) + " (convert it first)");
    }
}

}  // namespace batchtex
