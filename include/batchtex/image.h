// batchtex: float images, mip pyramids (in float, half, uint16 or uint8 texels) and loading
// them from files.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "batchtex/export.h"
#include "batchtex/types.h"

namespace batchtex {

struct ImageView;
constexpr size_t tiled_index(int tiles_x, int x, int y, int nchannels) noexcept;  // below

/// How a mip pyramid stores its texels. Every format decodes to linear float on every read
/// (the kernels convert in registers): Half is IEEE binary16; UInt16 is v / 65535 and UInt8
/// v / 255 (as v * float(1/N): within an ulp of the quotient, identical in the kernels and
/// the reference); a UInt8 channel marked sRGB-encoded (MipPyramid::srgb_channels) decodes
/// through the sRGB curve (srgb8_to_linear_table).
enum class TexelFormat : uint8_t { Float, Half, UInt16, UInt8 };
constexpr int kTexelFormats = 4;
constexpr TexelFormat kAllTexelFormats[] = {TexelFormat::Float, TexelFormat::Half,
                                            TexelFormat::UInt16, TexelFormat::UInt8};
/// "float", "half", "uint16", "uint8"; parse_texel_format throws Error naming the value.
BATCHTEX_API const char* texel_format_name(TexelFormat f) noexcept;
BATCHTEX_API TexelFormat parse_texel_format(std::string_view name);
/// Bytes of one channel value.
constexpr size_t texel_format_size(TexelFormat f) noexcept {
    return f == TexelFormat::Float ? 4 : f == TexelFormat::UInt8 ? 1 : 2;
}
/// binary16 to float (exact), and float to binary16 rounded to nearest even (overflow to
/// infinity, NaN kept a NaN).
BATCHTEX_API float half_to_float(uint16_t h) noexcept;
BATCHTEX_API uint16_t float_to_half(float f) noexcept;
/// The 256 linear values of the sRGB-encoded 8-bit codes: srgb_to_linear(v / 255).
BATCHTEX_API const float* srgb8_to_linear_table() noexcept;
/// A value in [0, 1] (clamped; NaN gives 0) to the nearest code: round(v * N).
BATCHTEX_API uint8_t float_to_unorm8(float v) noexcept;
BATCHTEX_API uint16_t float_to_unorm16(float v) noexcept;
/// The nearest sRGB-encoded 8-bit code of a linear value (nearest in the encoded domain:
/// round(linear_to_srgb(v) * 255)).
BATCHTEX_API uint8_t linear_to_srgb8(float v) noexcept;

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

/// A read-only view of texels, row-major as in Image (tiles_x == 0) or in the tiled layout
/// (tiles_x > 0 tiles across, see tiled_index): index(x, y) gives texel (x, y)'s first
/// value for either, and load() goes through it. A float view has `data`; a view of a
/// half, uint16 or uint8 pyramid level has data = null and its values at `raw` in `format`
/// (load() and value() decode any view).
struct BATCHTEX_API ImageView {
    int width = 0;
    int height = 0;
    int nchannels = 0;
    const float* data = nullptr;
    TexelFormat format = TexelFormat::Float;
    const void* raw = nullptr;   ///< the values in `format` (unused for a float view)
    unsigned srgb_channels = 0;  ///< bit c: channel c is sRGB-encoded (UInt8 only)
    int tiles_x = 0;             ///< 0: row-major; else tiled, this many tiles across
    bool tiled() const noexcept { return tiles_x != 0; }
    /// Row-major float views only (a tiled view: use index() or load()).
    const float* texel(int x, int y) const { return data + (size_t(y) * width + x) * nchannels; }
    /// Texels times channels (the values index() reaches; a tiled level holds more).
    size_t size() const { return size_t(width) * height * nchannels; }
    /// Index of texel (x, y)'s first value, in either layout.
    size_t index(int x, int y) const noexcept {
        return tiles_x ? tiled_index(tiles_x, x, y, nchannels)
                       : (size_t(y) * width + x) * nchannels;
    }
    /// Value i (of texel i / nchannels in a row-major view, channel i % nchannels) as
    /// linear float.
    float value(size_t i) const noexcept;
    /// The channels of texel (x, y) as linear float, to out[0 .. nchannels).
    void load(int x, int y, float* out) const noexcept {
        const size_t i = index(x, y);
        for (int c = 0; c < nchannels; ++c) out[c] = value(i + c);
    }
};

inline float ImageView::value(size_t i) const noexcept {
    switch (format) {
        case TexelFormat::Float:
            return data[i];
        case TexelFormat::Half:
            return half_to_float(static_cast<const uint16_t*>(raw)[i]);
        case TexelFormat::UInt16:
            return float(static_cast<const uint16_t*>(raw)[i]) * (1.0f / 65535.0f);
        case TexelFormat::UInt8: {
            const uint8_t v = static_cast<const uint8_t*>(raw)[i];
            if (srgb_channels >> (i % unsigned(nchannels)) & 1u) return srgb8_to_linear_table()[v];
            return float(v) * (1.0f / 255.0f);
        }
    }
    return 0.0f;
}

/// A copy, decoded to linear float, row-major whatever the view's layout.
inline Image::Image(const ImageView& v) : width(v.width), height(v.height), nchannels(v.nchannels) {
    if (v.tiled()) {
        texels.resize(v.size());
        float* out = texels.data();
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x, out += nchannels) v.load(x, y, out);
        return;
    }
    if (v.format == TexelFormat::Float) {
        texels.assign(v.data, v.data + v.size());
        return;
    }
    texels.resize(v.size());
    for (size_t i = 0; i < texels.size(); ++i) texels[i] = v.value(i);
}
inline ImageView Image::view() const {
    return {width, height, nchannels, texels.data()};
}

/// The tiled texel layout (a tiled MipPyramid, the tile cache's storage): each level is cut
/// into kTileSize x kTileSize tiles, tiles stored row by row, each tile's texels contiguous
/// (its rows top to bottom, channel fastest) and edge tiles padded to the full size. A tile
/// of any format and channel count is a multiple of 4 KiB, so tiles of a page-aligned
/// level lie on whole pages (the cache maps and drops a tile's pages alone).
constexpr int kTileShift = 6;
constexpr int kTileSize = 1 << kTileShift;
/// Tiles across an axis of n texels.
constexpr int tiles_across(int n) noexcept {
    return (n + kTileSize - 1) >> kTileShift;
}
/// Values in one tile.
constexpr size_t tile_values(int nchannels) noexcept {
    return size_t(kTileSize) * kTileSize * size_t(nchannels);
}
/// Values in a tiled level of w x h texels.
constexpr size_t tiled_level_values(int w, int h, int nchannels) noexcept {
    return size_t(tiles_across(w)) * size_t(tiles_across(h)) * tile_values(nchannels);
}
/// Index of texel (x, y)'s first value in a tiled level tiles_x tiles wide.
constexpr size_t tiled_index(int tiles_x, int x, int y, int nchannels) noexcept {
    const size_t tile = size_t(y >> kTileShift) * size_t(tiles_x) + size_t(x >> kTileShift);
    const size_t within = (size_t(y & (kTileSize - 1)) << kTileShift) + size_t(x & (kTileSize - 1));
    return (tile * size_t(kTileSize) * kTileSize + within) * size_t(nchannels);
}

/// The levels of a tiled pyramid of width x height: the sizes by MipPyramid's rule (each
/// axis halved, rounded down, at least 1, down to 1x1), and where each level starts in the
/// tiled layout (levels back to back, each a whole number of tiles). Tiles are also named
/// by one flat index per pyramid: level l's tiles come after every tile of levels < l, row
/// by row (tile_index).
class TiledLevels {
  public:
    static constexpr int kMaxLevels = 32;
    TiledLevels() = default;
    TiledLevels(int width, int height, int nchannels) : nchannels_(nchannels) {
        int w = width, h = height;
        size_t offset = 0, tiles = 0;
        for (;;) {
            level_[nlevels_] = {w, h, tiles_across(w), tiles_across(h), offset, tiles};
            offset += tiled_level_values(w, h, nchannels);
            tiles += size_t(tiles_across(w)) * size_t(tiles_across(h));
            ++nlevels_;
            if ((w == 1 && h == 1) || nlevels_ == kMaxLevels) break;
            w = w > 1 ? w / 2 : 1;
            h = h > 1 ? h / 2 : 1;
        }
        values_ = offset;
        tiles_ = tiles;
    }
    int nlevels() const noexcept { return nlevels_; }
    int nchannels() const noexcept { return nchannels_; }
    int width(int l) const noexcept { return level_[l].width; }
    int height(int l) const noexcept { return level_[l].height; }
    int tiles_x(int l) const noexcept { return level_[l].tiles_x; }
    int tiles_y(int l) const noexcept { return level_[l].tiles_y; }
    /// Level l's first value, in values from the pyramid's first.
    size_t offset(int l) const noexcept { return level_[l].offset; }
    /// Values of every level (without any padding after the last).
    size_t values() const noexcept { return values_; }
    /// Tiles of every level.
    size_t tiles() const noexcept { return tiles_; }
    /// Flat index of tile (tx, ty) of level l, and its first value (tile_offset).
    size_t tile_index(int l, int tx, int ty) const noexcept {
        return level_[l].first_tile + size_t(ty) * size_t(level_[l].tiles_x) + size_t(tx);
    }
    size_t tile_offset(size_t tile) const noexcept { return tile * tile_values(nchannels_); }

  private:
    struct Level {
        int width = 0, height = 0, tiles_x = 0, tiles_y = 0;
        size_t offset = 0, first_tile = 0;
    };
    Level level_[kMaxLevels];
    int nlevels_ = 0, nchannels_ = 0;
    size_t values_ = 0, tiles_ = 0;
};

/// A mip pyramid. Level 0 is the finest. Each level keeps its real size: a level of
/// w x h is followed by max(1, w/2) x max(1, h/2) (rounding down, as OpenEXR and maketx do),
/// down to 1x1. Trilinear, aniso and ewa choose levels by these real sizes, per axis (a
/// 255-texel axis has 127, 63, ..., 1: texels up to 2x the nominal 2^l); point, bilinear
/// and bicubic take the nominal nearest level. Texel coordinates use the real size.
/// All levels share one texel format (format()) and live in one buffer, back to back, with
/// the texture's own channel count and kTailPadding zero values after the last texel (so a
/// kernel may load a whole 4-channel texel at any texel of a 1-, 2- or 3-channel texture).
/// The levels are in one of two layouts (layout()): Linear, each level row-major (texel
/// (x, y) of level l at level_offset(l) + (y * width(l) + x) * nchannels values from raw()),
/// or Tiled, each level in the tiled layout of TiledLevels (texel (x, y) at
/// level_offset(l) + tiled_index(tiles_x(l), x, y, nchannels)). level(l).index() and
/// load() address either; the sampler, its kernels and the reference read both, bit for bit
/// alike. A tiled pyramid either owns its storage (tiled()) or views external storage
/// (tiled_view(), the tile cache's mapping).
enum class TexelLayout : uint8_t { Linear, Tiled };

class BATCHTEX_API MipPyramid {
  public:
    static constexpr int kTailPadding = 3;

    MipPyramid() = default;
    /// Builds the levels from a base image (see build_next_level), as float.
    explicit MipPyramid(const Image& base);
    /// Builds the levels from a base image in linear float and stores them in `format`
    /// (upper levels built in float from the float base, each level rounded to nearest on
    /// store). srgb_channels (UInt8 only): the channels stored sRGB-encoded.
    MipPyramid(const Image& base, TexelFormat format, unsigned srgb_channels = 0);
    /// Takes ready-made levels (from a .tx or mipmapped EXR); completes the chain to 1x1
    /// if it stops early. Throws Error if the sizes are not a valid chain.
    static MipPyramid from_levels(const std::vector<Image>& levels);
    /// The same, each level stored in `format` (rounded to nearest; missing upper levels
    /// built in float from the last float level given).
    static MipPyramid from_levels(const std::vector<Image>& levels, TexelFormat format,
                                  unsigned srgb_channels = 0);
    /// The same for levels already in `format` (each level's values, row-major, channel
    /// fastest: width * height * nchannels values of texel_format_size(format) bytes), kept
    /// bit for bit; missing upper levels are built in linear float from the last one given
    /// and rounded to nearest on store. Throws Error on a bad chain or a short level.
    struct RawLevel {
        int width = 0, height = 0, nchannels = 0;
        std::vector<uint8_t> bytes;
    };
    static MipPyramid from_raw_levels(const std::vector<RawLevel>& levels, TexelFormat format,
                                      unsigned srgb_channels = 0);

    /// A tiled copy (owning, same format, every texel's bits kept). A tiled pyramid gives
    /// a copy of itself (of a view: a view of the same storage).
    MipPyramid tiled() const;
    /// A tiled pyramid over external storage, not copied: `storage` holds the levels of
    /// width x height x nchannels laid out exactly as TiledLevels(width, height, nchannels)
    /// says, in `format`, then kTailPadding values (TiledLevels::values() + kTailPadding
    /// values of texel_format_size(format) bytes, aligned to that size). `owner` (may be
    /// null) is kept alive by the view and every copy of it; copies share the storage.
    /// Throws Error on a bad size, channel count or format, or null or misaligned storage.
    static MipPyramid tiled_view(int width, int height, int nchannels, TexelFormat format,
                                 unsigned srgb_channels, const uint8_t* storage,
                                 std::shared_ptr<const void> owner);

    TexelLayout layout() const noexcept { return layout_; }
    int nlevels() const noexcept { return int(levels_.size()); }
    int nchannels() const noexcept { return nchannels_; }
    int width(int l = 0) const noexcept { return levels_[l].width; }
    int height(int l = 0) const noexcept { return levels_[l].height; }
    TexelFormat format() const noexcept { return format_; }
    /// Bit c: channel c is stored sRGB-encoded (UInt8 pyramids only; decoded on read).
    unsigned srgb_channels() const noexcept { return srgb_channels_; }
    /// Level l in the pyramid's layout (tiles_x set for a tiled one).
    ImageView level(int l) const noexcept {
        ImageView v{levels_[l].width, levels_[l].height, nchannels_, nullptr};
        v.format = format_;
        v.srgb_channels = srgb_channels_;
        v.raw = raw() + levels_[l].offset * texel_format_size(format_);
        if (format_ == TexelFormat::Float) v.data = data() + levels_[l].offset;
        v.tiles_x = levels_[l].tiles_x;
        return v;
    }
    /// Offset of level l's first value from raw(), in values (not bytes), in either layout.
    size_t level_offset(int l) const noexcept { return levels_[l].offset; }
    /// Tiles across level l of a tiled pyramid; 0 for a linear one.
    int tiles_x(int l) const noexcept { return levels_[l].tiles_x; }
    /// Every level's values, back to back in the layout, then kTailPadding zeros: float
    /// pyramids only (null for any other format: use raw()).
    const float* data() const noexcept {
        return format_ == TexelFormat::Float ? reinterpret_cast<const float*>(raw()) : nullptr;
    }
    /// The same storage as bytes, in format().
    const uint8_t* raw() const noexcept {
        return view_ ? view_ : reinterpret_cast<const uint8_t*>(data_.data());
    }
    /// Values over all levels (a tiled level: whole tiles), with the padding.
    size_t values() const noexcept { return values_; }
    /// Mean of every channel of level 0 (double-accumulated, texels in row-major order in
    /// either layout).
    std::vector<double> mean() const;
    /// Bytes of texel storage over all levels, as held (in format(); a view: the bytes it
    /// spans).
    size_t bytes() const noexcept {
        return view_ ? values_ * texel_format_size(format_) : data_.size() * sizeof(float);
    }

  private:
    struct Level {
        int width, height;
        size_t offset;
        int tiles_x;  // 0 in a linear pyramid
    };
    // Lays out levels of these sizes (the first is the base) and their storage.
    void allocate(int width, int height, int nchannels, TexelFormat format);
    uint8_t* raw_mut() noexcept { return reinterpret_cast<uint8_t*>(data_.data()); }
    // Level l's values from linear float, rounded to nearest in format_.
    void store_level(int l, const Image& img);
    std::vector<Level> levels_;
    std::vector<float> data_;            // float-aligned storage of every format (empty in a view)
    const uint8_t* view_ = nullptr;      // a view's external storage
    std::shared_ptr<const void> owner_;  // keeps a view's storage alive
    size_t values_ = 0;
    TexelLayout layout_ = TexelLayout::Linear;
    int nchannels_ = 0;
    TexelFormat format_ = TexelFormat::Float;
    unsigned srgb_channels_ = 0;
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
    /// Cap on the texel bytes the loader holds at once, checked from the file's headers
    /// before any texel is read; past it, an Error naming the file and the bytes.
    /// load_image: the image (w * h * channels * 4). load_texture: the levels it reads
    /// (level 0, and the file's own mip levels, as float or in the kept format) plus the
    /// whole pyramid built from them (in its format), and for a format other than float
    /// twice level 0 as float (the levels are built in float).
    /// OIIO's own buffer of one scanline or tile, in the file's format, must fit it too.
    size_t max_bytes = size_t(8) << 30;
    /// Keep the file's texel format in memory (8-bit as UInt8, 16-bit as UInt16, half as
    /// Half; float and every other type as Float), decoded to linear float in the kernels.
    /// false: every texture as Float (the decoded values, as before).
    bool keep_format = true;
    /// With keep_format: how 8-bit sRGB data (see linearize_srgb) is held. Half (the
    /// default) stores the decoded linear values as half (half of float's bytes, about
    /// float's speed, within 2^-11 relative of the float decode); UInt16 likewise as linear
    /// 16-bit; UInt8 keeps the sRGB codes (a quarter of float's bytes) and decodes them in
    /// the kernels through a 256-entry table, one gather per channel, which costs 1.3x to
    /// 2.3x float's time; Float as float. docs/texture-sets.md ("Texel formats") measures
    /// the choices. 16-bit sRGB data is always decoded, to Float.
    TexelFormat srgb8_format = TexelFormat::Half;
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
    /// OIIO's "textureformat", or empty: e.g. "Plain Texture", "LatLong Environment",
    /// "CubeFace Environment" (an OpenEXR cube map's `envmap` attribute; DDS, KTX and
    /// tagged TIFF cube maps say it too).
    std::string texture_format;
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
