// Helpers of the tile cache tests: tiled, mipmapped files of random values written with OIIO,
// and the check that a resident tile holds load_texture's texels.
#pragma once

#include <cstring>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <doctest/doctest.h>

#include "batchtex/image.h"

#include "base/rng.h"
#include "image/cached_texture.h"

namespace batchtex::test {

struct TiledFile {
    int width = 300, height = 37, nchannels = 4;
    OIIO::TypeDesc type = OIIO::TypeDesc::UINT8;
    int tile = 64;            ///< the file's tile size (0: scanline)
    int levels = 0;           ///< mip levels written (0: every one, down to 1x1)
    std::string color_space;  ///< oiio:ColorSpace ("" leaves 8-bit untagged: sRGB)
    std::string compression = "zip";
    uint64_t seed = 1;
    int predictor = 0;  ///< TIFF's predictor tag (tiff:Predictor; 0: OIIO's default)
};

/// Writes a file of white noise (every level its own noise) as `f` describes; the format
/// follows the extension (.tx: TIFF, .exr).
inline void write_tiled_file(const std::string& path, const TiledFile& f) {
    auto out = OIIO::ImageOutput::create(path);
    REQUIRE(out);
    out->threads(1);  // small files; and OIIO's own pool is invisible to ThreadSanitizer
    SplitMix64 rng{f.seed};
    int w = f.width, h = f.height;
    for (int m = 0;; ++m) {
        OIIO::ImageSpec spec(w, h, f.nchannels, f.type);
        if (f.tile > 0) spec.tile_width = spec.tile_height = f.tile;
        if (f.nchannels == 4) spec.alpha_channel = 3;
        spec.attribute("compression", f.compression);
        if (f.predictor != 0) spec.attribute("tiff:Predictor", f.predictor);
        if (!f.color_space.empty()) spec.attribute("oiio:ColorSpace", f.color_space);
        // A file marked a texture: OpenEXR's MIP levels, and TIFF's subimages (as maketx
        // writes them), which OIIO reads back as MIP levels.
        const bool mipmap = out->supports("mipmap");
        if (f.levels != 1) spec.attribute("textureformat", "Plain Texture");
        const auto mode = m == 0   ? OIIO::ImageOutput::Create
                          : mipmap ? OIIO::ImageOutput::AppendMIPLevel
                                   : OIIO::ImageOutput::AppendSubimage;
        REQUIRE_MESSAGE(out->open(path, spec, mode), out->geterror());
        std::vector<float> v(size_t(w) * h * f.nchannels);
        for (float& x : v) x = float(rng.uniform());
        if (f.type == OIIO::TypeDesc::HALF || f.type == OIIO::TypeDesc::FLOAT)
            for (float& x : v) x = x * 4 - 1;  // negative and past 1 as well
        REQUIRE_MESSAGE(out->write_image(OIIO::TypeDesc::FLOAT, v.data()), out->geterror());
        const bool last = (w == 1 && h == 1) || (f.levels > 0 && m + 1 == f.levels);
        if (last) break;
        w = std::max(1, w / 2), h = std::max(1, h / 2);
    }
    REQUIRE(out->close());
}

/// Counts the texels of resident tile `tile` that differ from load_texture's pyramid `p`
/// (byte for byte, through tiled_index), and the padding values that are not zero.
inline size_t tile_mismatches(const detail::CachedTexture& tex, const MipPyramid& p,
                              uint32_t tile) {
    const TiledLevels& lv = tex.levels();
    int l = 0;
    while (l + 1 < lv.nlevels() && lv.tile_index(l + 1, 0, 0) <= tile) ++l;
    const size_t within = tile - lv.tile_index(l, 0, 0);
    const int tx = int(within % size_t(lv.tiles_x(l))), ty = int(within / size_t(lv.tiles_x(l)));
    const int nc = tex.nchannels();
    const size_t es = texel_format_size(tex.format());
    size_t bad = 0;
    for (int y = ty * kTileSize; y < (ty + 1) * kTileSize; ++y)
        for (int x = tx * kTileSize; x < (tx + 1) * kTileSize; ++x) {
            const uint8_t* got =
                tex.storage() + (lv.offset(l) + tiled_index(lv.tiles_x(l), x, y, nc)) * es;
            if (x < lv.width(l) && y < lv.height(l)) {
                const uint8_t* want =
                    p.raw() + (p.level_offset(l) + (size_t(y) * p.width(l) + x) * nc) * es;
                bad += std::memcmp(got, want, nc * es) != 0;
            } else {
                for (size_t b = 0; b < nc * es; ++b) bad += got[b] != 0;
            }
        }
    return bad;
}

inline std::vector<uint32_t> all_tiles(const detail::CachedTexture& tex) {
    std::vector<uint32_t> t(tex.levels().tiles());
    for (size_t i = 0; i < t.size(); ++i) t[i] = uint32_t(i);
    return t;
}

}  // namespace batchtex::test
