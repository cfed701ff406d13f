// Where each tile of a TIFF lies, and two checks of one tile's deflate stream. libtiff stops
// inflating a tile once it has the tile's bytes, so zlib's Adler-32 at the stream's end is
// never checked: a damaged stream that still decodes gives other texels with no error. The
// tile cache checks each deflate tile: the Adler-32 of the bytes libtiff inflated (rebuilt
// from the texels it returned, the predictor applied again) against the stream's trailer,
// or, where that cannot be rebuilt, the stream inflated again to its end.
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
        int predictor = 1;          // tag 317: 1 none, 2 horizontal differencing, 3 floating point
        int bits_per_sample = 0;    // every sample's (0 when the samples differ)
        int sample_format = 1;      // 1 unsigned, 2 signed, 3 IEEE float
        int samples_per_pixel = 1;  // interleaved (planar files are refused)
        int photometric = -1;
        std::vector<uint64_t> offsets, counts;  // per tile, row by row
        bool deflate() const noexcept { return compression == 8 || compression == 32946; }
    };
    bool little_endian = true;           // the file's byte order
    std::vector<Directory> directories;  // the main chain, in order (a .tx's MIP levels)
};

/// Reads the directories of a classic or BigTIFF file from the descriptor fd. False (and
/// `why`) when it is not a TIFF or a directory is unreadable or not tiled, chunky.
bool read_tiff_tile_index(int fd, TiffTileIndex& index, std::string& why);

/// Reads tile `tile` of directory d (n bytes at its offset) from fd and inflates it to the
/// end of its zlib stream. Empty when whole and its checksum right, else the reason.
std::string check_deflate_tile(int fd, const TiffTileIndex::Directory& d, size_t tile);

/// True when the bytes libtiff inflates for d's tiles can be rebuilt from the texels it
/// returns (tile_adler32): a little-endian file on a little-endian host, 8, 16 or 32 bits a
/// sample, no predictor, horizontal differencing, or the floating-point one (16 and 32-bit
/// floats).
bool tile_sum_rebuildable(const TiffTileIndex& index, const TiffTileIndex::Directory& d);

/// The Adler-32 of the bytes libtiff inflated for one file tile of d, rebuilt from the
/// texels it returned (the predictor undone, host order): `texels` holds the tile's
/// tile_height rows of tile_width texels, `row_stride` bytes apart. The predictor is applied
/// again, row by row, into a scratch row. d must be tile_sum_rebuildable.
uint32_t tile_adler32(const TiffTileIndex::Directory& d, const uint8_t* texels, size_t row_stride);

/// Reads tile `tile`'s zlib header (2 bytes) and Adler-32 trailer (its last 4 bytes) from
/// fd: empty when the header is a valid zlib header and the trailer equals `sum`, else the
/// reason.
std::string check_tile_adler32(int fd, const TiffTileIndex::Directory& d, size_t tile,
                               uint32_t sum);

}  // namespace batchtex::detail
