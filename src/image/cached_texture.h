// A texture read on demand through a TileCache: one virtual tiled pyramid whose tiles are
// read from the file into place when acquired and dropped (MADV_DONTNEED) when evicted
// (docs/tile-cache.md).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "batchtex/image.h"
#include "batchtex/tile_cache.h"

namespace batchtex::detail {

/// What one acquire could not make resident.
struct AcquireResult {
    /// Flat indices of the tiles that failed, ascending, each once.
    std::vector<uint32_t> failed;
    /// One message per failed file, naming the file and the reason.
    std::vector<std::string> errors;
    bool ok() const noexcept { return failed.empty(); }
    void clear() {
        failed.clear();
        errors.clear();
    }
};

class CachedTextureImpl;

/// How a texture's deflate tiles were checked so far (for tests).
struct DeflateCheckCounts {
    size_t summed = 0;      ///< by the Adler-32 of the bytes rebuilt from the texels read
    size_t reinflated = 0;  ///< by inflating the stream again to its end
    size_t sum_misses = 0;  ///< rebuilt sums that missed on a whole stream (then turned off)
};

/// One texture file behind a TileCache. Not copyable or movable (the cache refers to it);
/// it must outlive every acquire on it. The cache lives as long as its textures.
class CachedTexture {
  public:
    CachedTexture(const TileCache& cache, std::string filename, const LoadOptions& opt = {});
    ~CachedTexture();
    CachedTexture(const CachedTexture&) = delete;
    CachedTexture& operator=(const CachedTexture&) = delete;

    /// Reads the file's header (once; thread-safe, idempotent). Throws Error naming the file
    /// if it cannot be used; the failure is remembered and thrown again by later calls.
    void open();
    bool is_open() const noexcept { return opened_.load(std::memory_order_acquire); }
    const std::string& filename() const noexcept { return filename_; }

    // After open():
    const TiledLevels& levels() const noexcept { return levels_; }
    TexelFormat format() const noexcept { return format_; }
    unsigned srgb_channels() const noexcept { return srgb_channels_; }
    int nchannels() const noexcept { return levels_.nchannels(); }
    int width() const noexcept { return levels_.width(0); }
    int height() const noexcept { return levels_.height(0); }
    /// The tiled pyramid's base: levels().values() values plus MipPyramid::kTailPadding
    /// zeros, in format(), page aligned. Only resident tiles hold texels (others read zero).
    const uint8_t* storage() const noexcept { return storage_; }
    size_t storage_bytes() const noexcept { return storage_bytes_; }
    /// Bytes of one tile.
    size_t tile_bytes() const noexcept {
        return tile_values(levels_.nchannels()) * texel_format_size(format_);
    }
    /// True when the file cannot be read tile by tile and the whole pyramid was loaded at
    /// open (held outside the cache's cap; every tile always resident).
    bool whole_backing() const noexcept { return whole_backing_; }

    /// Makes tiles resident (reading the missing ones, in parallel) and pins them until
    /// release() of the same list. Indices are flat tile indices (TiledLevels::tile_index);
    /// a tile listed twice is pinned once. Faults (the file cannot be opened or read, it
    /// changed since open, no file handle) never throw: the tiles are listed in `result`
    /// with one error per file, and they hold no memory (still pinned: release the same
    /// list). Throws Error on misuse only (an index out of range).
    void acquire(const uint32_t* tiles, size_t n, AcquireResult& result);
    /// Unpins tiles an acquire pinned (the same list; failed tiles included).
    void release(const uint32_t* tiles, size_t n);
    /// True when tile is resident now (for tests; racy by nature).
    bool resident(uint32_t tile) const;
    /// How the deflate tiles read so far were checked.
    DeflateCheckCounts deflate_check_counts() const;

  private:
    friend class CachedTextureImpl;
    std::string filename_;
    std::atomic<bool> opened_{false};
    TiledLevels levels_;
    TexelFormat format_ = TexelFormat::Float;
    unsigned srgb_channels_ = 0;
    bool whole_backing_ = false;
    uint8_t* storage_ = nullptr;
    size_t storage_bytes_ = 0;
    std::unique_ptr<CachedTextureImpl> impl_;
};

}  // namespace batchtex::detail
