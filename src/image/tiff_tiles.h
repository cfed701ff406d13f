// Where each tile of a TIFF lies, and a check of one tile's deflate stream to its end.
// libtiff stops inflating a tile once it has the tile's bytes, so zlib's Adler-32 check at
// the stream's end is never reached: a damaged stream that still decodes gives other texels
// with no error. The tile cache inflates each deflate tile again, to the end, to catch it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace batchtex::detail {

struct TiffTileIndex {
    struct Directory {
        int width = 0, height = 0, tile_width = 0, tile_height = 0;
        int compression = 1;
        std::vector<uint64_t> offsets, counts;  // per tile, row by row
        bool deflate() const noexcept { return compression == 8 || compression == 32946; }
    };
    std::vector<Directory> directories;  // the main chain, in order (a .tx's MIP levels)
};

/// Reads the directories of a classic or BigTIFF file from the descriptor fd. False (and
/// `why`) when it is not a TIFF or a directory is unreadable or not tiled, chunky.
bool read_tiff_tile_index(int fd, TiffTileIndex& index, std::string& why);

/// Reads tile `tile` of directory d (n bytes at its offset) from fd and inflates it to the
/// end of its zlib stream. Empty when whole and its checksum right, else the reason.
std::string check_deflate_tile(int fd, const TiffTileIndex::Directory& d, size_t tile);

}  // namespace batchtex::detail
