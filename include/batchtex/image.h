// batchtex: float images, mip pyramids and loading them from files.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "batchtex/export.h"
#include "batchtex/types.h"

namespace batchtex {

struct ImageView;

/// A float image, texels interleaved (row-major, channel fastest), row 0 at the top.
struct BATCHTEX_API Image {
    int width = 0;
    int height = 0;
    int nchannels = 0;
    std::vector<float> texels;

    Image() = default;
    Image(int w, int h, int nc) : width(w), height(h), nchannels(nc), texels(size_t(w) * h * nc) {}
    Image(const ImageView& v);  ///< a copy
    float* texel(int x, int y) { return texels.data() + (size_t(y) * width + x) * nchannels; }
    const float* texel(int x, int y) const {
        return texels.data() + (size_t(y) * width + x) * nchannels;
    }
    ImageView view() const;
};

/// A read-only view of float texels laid out as in Image.
struct BATCHTEX_API ImageView {
    int width = 0;
    int height = 0;
    int nchannels = 0;
    const float* data = nullptr;
    const float* texel(int x, int y) const { return data + (size_t(y) * width + x) * nchannels; }
    size_t size() const { return size_t(width) * height * nchannels; }
};

inline Image::Image(const ImageView& v)
    : width(v.width), height(v.height), nchannels(v.nchannels), texels(v.data, v.data + v.size()) {}
inline ImageView Image::view() const {
    return {width, height, nchannels, texels.data()};
}

/// A mip pyramid. Level 0 is the finest. Each level keeps its real size: a level of
/// w x h is followed by max(1, w/2) x max(1, h/2) (rounding down, as OpenEXR and maketx do),
/// down to 1x1. Trilinear, aniso and ewa choose levels by these real sizes, per axis (a
/// 255-texel axis has 127, 63, ..., 1: texels up to 2x the nominal 2^l); point, bilinear
/// and bicubic take the nominal nearest level. Texel coordinates use the real size.
/// All levels live in one buffer, back to back, with the texture's own channel count and
/// kTailPadding zero floats after the last texel (so a kernel may load 4 floats at any
/// texel of a 1-, 2- or 3-channel texture).
class BATCHTEX_API MipPyramid {
  public:
    static constexpr int kTailPadding = 3;

    MipPyramid() = default;
    /// Builds the levels from a base image (see build_next_level).
    explicit MipPyramid(const Image& base);
    /// Takes ready-made levels (from a .tx or mipmapped EXR); completes the chain to 1x1
    /// if it stops early. Throws Error if the sizes are not a valid chain.
    static MipPyramid from_levels(const std::vector<Image>& levels);

    int nlevels() const noexcept { return int(levels_.size()); }
    int nchannels() const noexcept { return nchannels_; }
    int width(int l = 0) const noexcept { return levels_[l].width; }
    int height(int l = 0) const noexcept { return levels_[l].height; }
    ImageView level(int l) const noexcept {
        return {levels_[l].width, levels_[l].height, nchannels_, data_.data() + levels_[l].offset};
    }
    /// Offset of level l's first texel in data(), in floats.
    size_t level_offset(int l) const noexcept { return levels_[l].offset; }
    /// Every level's texels, back to back, then kTailPadding zeros.
    const float* data() const noexcept { return data_.data(); }
    /// Mean of every channel of level 0 (double-accumulated).
    std::vector<double> mean() const;
    /// Bytes of texel storage over all levels.
    size_t bytes() const noexcept { return data_.size() * sizeof(float); }

  private:
    struct Level {
        int width, height;
        size_t offset;
    };
    // Lays out levels of these sizes (the first is the base) and returns their storage.
    void allocate(int width, int height, int nchannels);
    std::vector<Level> levels_;
    std::vector<float> data_;
    int nchannels_ = 0;
};

/// The next (coarser) level: each axis of size n > 1 becomes m = n/2 (rounded down), and
/// output texel i is the exact area average of the input over [i*n/m, (i+1)*n/m): a
/// 2-tap box for even n, a 3-tap weighted box for odd n. Every input texel's weights sum to
/// m/n, so the level's mean equals the input's mean exactly (up to float rounding).
BATCHTEX_API Image build_next_level(const ImageView& in);
inline Image build_next_level(const Image& in) {
    return build_next_level(in.view());
}

/// How texel values are decoded on load.
struct BATCHTEX_API LoadOptions {
    /// 8- and 16-bit integer data tagged sRGB (or untagged 8-bit, as PNG and JPEG usually
    /// are) is decoded to linear light; the alpha channel never is. false keeps raw values.
    /// Colour is read as stored (straight alpha, not premultiplied).
    bool linearize_srgb = true;
    /// Use the file's own mip levels when it has them (.tx, mipmapped EXR).
    bool use_file_mips = true;
    /// Cap on the float texel bytes the loader holds at once, checked from the file's
    /// headers before any texel is read; past it, an Error naming the file and the bytes.
    /// load_image: the image (w * h * channels * 4). load_texture: the levels it reads
    /// (level 0, and the file's own mip levels) plus the whole pyramid built from them.
    /// OIIO's own buffer of one scanline or tile, in the file's format, must fit it too.
    size_t max_bytes = size_t(8) << 30;
};

/// Loads a texture from any file OIIO reads (PNG, JPEG, EXR, HDR, TIFF, .tx), 1 to 4
/// channels (channels past 4 are dropped). Throws Error naming the file and the reason.
BATCHTEX_API MipPyramid load_texture(const std::string& filename, const LoadOptions& opt = {});

/// What a texture file holds, read from its headers (no texel is decoded).
struct BATCHTEX_API TextureFileInfo {
    struct Level {
        int width, height;
    };
    std::vector<Level> levels;  ///< the file's own mip levels (one for a plain image)
    int nchannels = 0;
    std::string format;  ///< texel format in the file: uint8, uint16, half, float, ...
    bool tiled = false;
    int tile_width = 0, tile_height = 0;
    std::string color_space;  ///< the file's oiio:ColorSpace, if any
    std::string format_name;  ///< OIIO's name of the file format ("openexr", "tiff", ...)
};
/// Throws Error naming the file if it cannot be opened.
BATCHTEX_API TextureFileInfo read_texture_info(const std::string& filename);

/// Loads only the top-level image (no pyramid), with the same rules.
BATCHTEX_API Image load_image(const std::string& filename, const LoadOptions& opt = {});

/// Writes an image; the format follows the extension. Float formats (.exr, .hdr) get the
/// values as they are; 8-bit formats (.png, .jpg) get them sRGB-encoded and clamped.
/// channel_names, if given, names the channels (EXR). Throws Error on failure.
BATCHTEX_API void write_image(const std::string& filename, const Image& img,
                              const std::vector<std::string>& channel_names = {});

/// sRGB transfer functions (IEC 61966-2-1).
BATCHTEX_API float srgb_to_linear(float v) noexcept;
BATCHTEX_API float linear_to_srgb(float v) noexcept;

}  // namespace batchtex
