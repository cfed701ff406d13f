// batchtex: a tile cache shared by textures read on demand, 64x64 tiles at a time, under a
// byte cap (docs/tile-cache.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "batchtex/export.h"

namespace batchtex {

namespace detail {
class TileCacheState;
}

/// What a TileCache has done since it was made (counts of distinct tiles per acquire).
struct BATCHTEX_API TileCacheStats {
    uint64_t tiles_read = 0;    ///< tiles read from their files and made resident
    uint64_t bytes_read = 0;    ///< decoded bytes OIIO delivered for them (the file regions
                                ///< read, in the type requested: more than the tiles' own
                                ///< bytes when a file tile is larger than 64x64)
    uint64_t hits = 0;          ///< acquired tiles found resident or being read by another call
    uint64_t misses = 0;        ///< acquired tiles this call had to read (success or not)
    uint64_t evictions = 0;     ///< resident tiles dropped to stay under the cap
    uint64_t failed_tiles = 0;  ///< acquired tiles reported failed
    size_t resident_bytes = 0;  ///< bytes of resident tiles and of tiles being read
    size_t peak_bytes = 0;      ///< the most resident_bytes has been
    size_t pinned_tiles = 0;    ///< tiles now pinned by an acquire not yet released
    size_t open_files = 0;      ///< file handles now open
    uint64_t file_opens = 0;    ///< file handles opened (header reads included)
    /// Textures whose file cannot be read tile by tile (scanline, no full mip chain, or
    /// use_file_mips = false) are loaded whole at open and held outside the cap: their bytes.
    size_t backing_bytes = 0;
    size_t backing_textures = 0;
};

/// Memory for tiles of many textures under one byte cap, shared by all textures and
/// threads. max_bytes caps the resident tiles; tiles pinned by acquires in progress may
/// take the cache past it by exactly their excess (a request larger than the cap still
/// succeeds; peak_bytes shows it). max_open_files caps the file handles open at once, over
/// every texture (idle handles are closed least recently used first; less than 1 counts as
/// 1). Textures made from a cache keep it alive.
class BATCHTEX_API TileCache {
  public:
    explicit TileCache(size_t max_bytes, int max_open_files = 100);
    ~TileCache();
    TileCache(const TileCache&) = delete;
    TileCache& operator=(const TileCache&) = delete;

    size_t max_bytes() const noexcept;
    int max_open_files() const noexcept;
    TileCacheStats stats() const;
    /// Threads that read the missing tiles of one acquire: 0 (the default) oneTBB's default
    /// arena, 1 the calling thread only, N an arena of N threads.
    void set_read_threads(int threads) noexcept;
    /// Whether each deflate tile of a TIFF (.tx) is inflated a second time, to the end of its
    /// stream, to check zlib's checksum (default true). libtiff stops inflating a tile once
    /// it has its bytes, so without it some damaged tiles decode to other texels with no
    /// error; with it, reading compressible tiles costs about twice the decode time
    /// (docs/tile-cache.md). Applies to reads from then on.
    void set_check_deflate(bool check) noexcept;

    /// The shared state (for the library's cached textures).
    const std::shared_ptr<detail::TileCacheState>& state() const noexcept { return state_; }

  private:
    std::shared_ptr<detail::TileCacheState> state_;
};

}  // namespace batchtex
