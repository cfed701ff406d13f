// batchtex: many textures in one batch. Textures are registered once in a TextureSet and
// named by a small handle; a batch carries a handle per request (or one for all), and the
// call groups the requests by texture itself.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "batchtex/export.h"
#include "batchtex/image.h"
#include "batchtex/sampler.h"
#include "batchtex/tile_cache.h"
#include "batchtex/types.h"

namespace batchtex {

namespace detail {
class CachedTexture;
}

/// A texture's index in its set (0, 1, ... in the order they were added).
using TextureHandle = uint32_t;
constexpr TextureHandle kNoTexture = ~TextureHandle(0);

/// The UDIM tile of (s, t): 1001 + floor(s) + 10 floor(t), for 0 <= s < 10 and t >= 0
/// (0 outside, or for a non-finite s or t). udim_name replaces "<UDIM>" in a pattern.
BATCHTEX_API int udim_tile(float s, float t) noexcept;
BATCHTEX_API std::string udim_name(const std::string& pattern, int tile);
/// Whether a file name names a UDIM asset (contains "<UDIM>").
BATCHTEX_API bool is_udim_pattern(std::string_view filename) noexcept;

/// Per-texture options: wrap modes and fill belong to the texture (OIIO keeps them in the
/// .tx file's metadata); a call's TextureOpt gives the filter and its parameters.
struct BATCHTEX_API TextureParams {
    Wrap swrap = Wrap::Periodic;
    Wrap twrap = Wrap::Periodic;
    float fill = 0.0f;
    /// UDIM tiles meet their neighbours at the tile edge: clamp keeps a footprint inside
    /// its own tile (OIIO's and RenderMan's behaviour); this is the default for UDIM.
    static TextureParams udim_default() { return {Wrap::Clamp, Wrap::Clamp, 0.0f}; }
};

/// Textures registered once, sampled together. A texture is a pyramid in memory, a file
/// loaded when it is added, or a UDIM asset ("wood.<UDIM>.tx") whose tiles load the first
/// time a request needs them. Thread-safe: several threads may sample one set at once
/// (tile loading takes a lock; a loaded tile is never moved or freed while the set lives).
/// A set made with a TileCache reads its files through it instead: a file is opened when a
/// request first needs it (its header only), and its 64x64 tiles are read when a batch
/// needs them, under the cache's byte cap (docs/tile-cache.md); results are bit for bit
/// those of the file loaded whole.
class BATCHTEX_API TextureSet {
  public:
    TextureSet();
    explicit TextureSet(std::shared_ptr<TileCache> cache);
    ~TextureSet();
    TextureSet(TextureSet&&) noexcept;
    TextureSet& operator=(TextureSet&&) noexcept;
    TextureSet(const TextureSet&) = delete;
    TextureSet& operator=(const TextureSet&) = delete;

    /// A pyramid under a name (names are unique: a second add of one name is an Error).
    TextureHandle add(const std::string& name, MipPyramid tex, const TextureParams& params = {});
    /// A file: loaded now (Error naming the file if it fails), or for a name containing
    /// "<UDIM>", its tiles on demand. In a set with a cache, nothing is read now: the file
    /// (each UDIM tile's) is opened when first needed, and its failures are reported then. params
    /// defaults to TextureParams{} for a file and to TextureParams::udim_default() for UDIM.
    TextureHandle add_file(const std::string& filename, const LoadOptions& load = {});
    TextureHandle add_file(const std::string& filename, const TextureParams& params,
                           const LoadOptions& load = {});

    size_t size() const noexcept;
    /// The handle of a name, or kNoTexture.
    TextureHandle find(std::string_view name) const noexcept;
    const std::string& name(TextureHandle h) const;
    const TextureParams& params(TextureHandle h) const;
    bool is_udim(TextureHandle h) const;
    /// The pyramid of a plain texture (Error for a UDIM asset, a texture read through the
    /// cache or a bad handle).
    const MipPyramid& texture(TextureHandle h) const;
    /// The set's tile cache (null for a set that loads files whole).
    const std::shared_ptr<TileCache>& cache() const noexcept;
    /// Whether h's texels are read through the cache (a file added to a set with a cache).
    bool is_cached(TextureHandle h) const;
    /// Opens h's file (a cached texture; its header only, once) so that nchannels() counts
    /// it. Error naming the file if it cannot be read.
    void open(TextureHandle h) const;
    /// The largest channel count of the textures loaded or opened so far (UDIM tiles
    /// included).
    int nchannels() const noexcept;
    /// Texel bytes held, over every texture and loaded tile (a cached texture's resident
    /// tiles are the cache's: TileCache::stats()).
    size_t bytes() const noexcept;

    /// Internal: the pyramid of UDIM tile `tile` of h, loaded if needed; null if the tile
    /// has no file or failed to load (the first failure's message goes to *error once).
    const MipPyramid* tile(TextureHandle h, int tile, std::string* error) const;
    /// Internal: the cached texture of h (a plain one, or UDIM tile `tile` of h), or null
    /// if h is not cached or the tile has no file.
    detail::CachedTexture* cached(TextureHandle h, int tile = 0) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// What a set call found besides results: requests that got their texture's fill (the
/// call's opt.fill for a bad handle) because their texture could not serve them, and the
/// errors met (each names the file), at most one per file.
struct BATCHTEX_API SetSampleReport {
    size_t bad_handle = 0;    ///< handle out of range (or kNoTexture)
    size_t missing_tile = 0;  ///< UDIM: s, t outside the tiles, or no file for the tile
    size_t failed_tile = 0;   ///< UDIM: the tile's file failed to load; cached: a tile the
                              ///< request reads, or its file, could not be read
    size_t groups = 0;        ///< textures (or UDIM tiles) the batch touched
    std::vector<std::string> errors;
    size_t filled() const noexcept { return bad_handle + missing_tile + failed_tile; }
};

/// Samples a batch over a set: request i uses texture handles[i], or `handle` for all when
/// handles is null. result is float[nchannels][req.n]. Requests are grouped by texture
/// (and UDIM tile) inside the call; each group runs as sample() would run it alone, so a
/// mixed batch gives, bit for bit, what per-texture calls give. A request whose texture
/// cannot serve it gets fill on every channel and is counted; the rest of the batch is
/// unaffected, and nothing throws for such requests (bad options still throw Error).
BATCHTEX_API SetSampleReport sample(const TextureSet& set, const TextureOpt& opt,
                                    const SampleRequests& req, const TextureHandle* handles,
                                    TextureHandle handle, int nchannels, float* result,
                                    const SampleConfig& config = {});
/// The same with the result's derivatives in s and t (both or neither, each
/// float[nchannels][req.n]; see sample() with dresultds in sampler.h; a UDIM tile's s, t
/// are the request's minus the tile corner, so the derivatives are the same). Filled
/// requests get derivative 0.
BATCHTEX_API SetSampleReport sample(const TextureSet& set, const TextureOpt& opt,
                                    const SampleRequests& req, const TextureHandle* handles,
                                    TextureHandle handle, int nchannels, float* result,
                                    float* dresultds, float* dresultdt,
                                    const SampleConfig& config = {});

}  // namespace batchtex
