// batchtex report: batchtex-style SoA requests through OpenImageIO 2.4's TextureSystem, the
// baseline the benchmark and `batchtex report --compare oiio` measure against in the same
// binary. No OIIO type leaks out.
//
// Conventions are already OIIO's: t = 0 is the top scanline, texel centres sit at
// (i + 0.5) / res, derivatives are full pixel-to-pixel differentials. So s, t and the four
// derivatives go to OIIO unchanged (flip_t stays 0).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "batchtex/image.h"
#include "batchtex/types.h"

namespace batchtex::bench {

/// What OIIO does for each mode (checked against texturesys.cpp of 2.4.7.1):
/// - ClosestNoMip, BilinearNoMip: MipModeNoMIP. Level 0 only, the derivatives are ignored.
/// - BilinearOneLevel, BicubicOneLevel: MipModeOneLevel. The footprint is the box width
///   max(|dsdx|, |dsdy|, |dtdx|, |dtdy|) (conservative_filter); OIIO takes the first level
///   where it is <= 1 texel of min(width, height), i.e. the coarser of the two levels
///   trilinear would blend, not the nearest. Bicubic is OIIO's uniform cubic B-spline
///   (approximating: it smooths even at texel centres), not Catmull-Rom.
/// - Trilinear: MipModeTrilinear with InterpBilinear; same box width, the two levels blended
///   linearly in width (weight 2w - 1 for a width w in (0.5, 1] texels of the coarser level).
/// - Aniso: MipModeAniso, InterpBilinear, anisotropic = 16, conservative_filter = true
///   (OIIO's default: past 16:1 the major axis becomes (major + 16 minor) / 2, then
///   minor = major / 16). Picks levels so the minor axis is about one texel and takes
///   max(1, int(2 aspect - 1)) bilinear probes along the major axis, Gaussian-weighted.
/// - OiioDefault: an untouched TextureOpt, only the wraps set: MipModeDefault (the same
///   anisotropic path as Aniso), anisotropic = 32 and InterpSmartBicubic: the B-spline
///   bicubic for every probe of level 0 (which takes part whenever the minor axis is under
///   about 2 texels of level 0, so magnified texels are blurred) and of any level magnified
///   more than 2x, bilinear otherwise. (In the OneLevel and Trilinear paths SmartBicubic is
///   plain bilinear.) This is what a renderer calling OIIO with default options gets.
enum class OiioMode {
    ClosestNoMip,
    BilinearNoMip,
    BilinearOneLevel,
    BicubicOneLevel,
    Trilinear,
    Aniso,
    OiioDefault,
};

constexpr OiioMode kAllOiioModes[] = {OiioMode::ClosestNoMip,     OiioMode::BilinearNoMip,
                                      OiioMode::BilinearOneLevel, OiioMode::BicubicOneLevel,
                                      OiioMode::Trilinear,        OiioMode::Aniso,
                                      OiioMode::OiioDefault};

/// "closest_nomip", "bilinear_nomip", "bilinear_onelevel", "bicubic_onelevel",
/// "trilinear", "aniso16", "oiio_default".
const char* oiio_mode_name(OiioMode mode) noexcept;

/// One texture file in a private OIIO TextureSystem (created unshared, so its cache and
/// statistics are its own), with its handle and one Perthread.
///
/// Not thread-safe: the Perthread belongs to the object, so use one OiioTexture per thread
/// (each then has its own cache). The cache is sized to hold the whole file, but tiles are
/// read lazily: run one untimed pass before timing.
class OiioTexture {
  public:
    /// Opens tx_file (any file OIIO reads; an untiled or unmipped one is tiled 64x64 and
    /// mipmapped by the cache on the fly, with OIIO's own filter). swrap and twrap override
    /// the file's "wrapmodes" metadata. Throws Error with OIIO's message on failure.
    OiioTexture(const std::string& tx_file, Wrap swrap, Wrap twrap);
    ~OiioTexture();
    OiioTexture(const OiioTexture&) = delete;
    OiioTexture& operator=(const OiioTexture&) = delete;

    /// Samples req: result is float[nchannels][req.n] as batchtex::sample writes it, channels
    /// past the file's get 0. A single-threaded loop of the per-point
    /// texture(handle, perthread, opt, s, t, dsdx, dtdx, dsdy, dtdy, nchannels, result).
    /// Throws Error if nchannels < 1 or OIIO reports a failure. dresultds, dresultdt (both or
    /// neither, float[nchannels][req.n] each): texture()'s derivative outputs.
    void sample(OiioMode mode, const SampleRequests& req, int nchannels, float* result,
                float* dresultds = nullptr, float* dresultdt = nullptr) const;

    /// The same through OIIO's batched texture(handle, perthread, TextureOptBatch&, RunMask,
    /// ...) in chunks of Tex::BatchWidth (16) lanes, the tail masked. In 2.4 that call loops
    /// over the lanes and calls the per-point texture(), so this is no faster.
    void sample_batched(OiioMode mode, const SampleRequests& req, int nchannels,
                        float* result) const;

    int nchannels() const noexcept { return nchannels_; }
    int width() const noexcept { return width_; }
    int height() const noexcept { return height_; }
    /// Mip levels in the file (1 for an unmipped file, whatever automip does).
    int nlevels() const noexcept { return nlevels_; }
    /// OIIO's statistics report of this TextureSystem (queries, probes, tile cache hits and
    /// misses, file I/O), level 1 to 5 as TextureSystem::getstats.
    std::string stats(int level = 1) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    int nchannels_ = 0, width_ = 0, height_ = 0, nlevels_ = 0;
};

/// Many texture files in one private OIIO TextureSystem whose tile cache is capped at
/// max_memory_MB and max_open_files, as a renderer would configure it for scenes larger
/// than memory: the baseline of the out-of-core benchmark. Files are opened by the cache
/// when first looked up. Not thread-safe (one Perthread), as OiioTexture.
class OiioTextureSet {
  public:
    /// Throws Error with OIIO's message if a file cannot be opened.
    OiioTextureSet(const std::vector<std::string>& tx_files, double max_memory_MB,
                   int max_open_files, Wrap swrap, Wrap twrap);
    ~OiioTextureSet();
    OiioTextureSet(const OiioTextureSet&) = delete;
    OiioTextureSet& operator=(const OiioTextureSet&) = delete;

    /// Request i looks up file handles[i] (an index into tx_files); result as
    /// OiioTexture::sample. Throws Error if OIIO reports a failure.
    void sample(OiioMode mode, const SampleRequests& req, const uint32_t* handles, int nchannels,
                float* result) const;
    /// The cache's counts: tiles read from files (stat:tiles_created), bytes read
    /// (stat:bytes_read) and the memory its tiles take now (stat:cache_memory_used).
    struct Stats {
        long long tiles_read = 0, bytes_read = 0, cache_memory = 0;
    };
    Stats stats() const;
    std::string stats_report(int level = 1) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Writes img as a texture with maketx's semantics, through ImageBufAlgo::make_texture
/// (MakeTxTexture): float texels, 64x64 tiles, zip, box-filtered mip levels halving with
/// truncation down to 1x1, no resize to a power of two, "wrapmodes" metadata from swrap and
/// twrap. The extension picks the format (.tx is TIFF, .exr a mipmapped OpenEXR).
/// Like maketx, a constant image gets "oiio:ConstantColor" metadata, and OIIO then answers
/// every lookup with a non-black wrap with that colour without filtering.
/// eight_bit: uint8 texels instead (each value v in [0, 1] becomes round(v * 255), no
/// colour conversion: give sRGB-encoded values for an sRGB file), as maketx -d uint8.
/// Throws Error on failure.
void write_tx(const Image& img, const std::string& path, Wrap swrap = Wrap::Black,
              Wrap twrap = Wrap::Black, bool eight_bit = false);

}  // namespace batchtex::bench
