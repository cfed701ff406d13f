// Which tiles of a tiled pyramid a request reads: what the tile cache must make resident
// before the kernels run it. Computed from the reference's own footprint decisions (level,
// blend, probe line, ellipse), so it covers every texel a filter weighs; texels the kernels
// fetch with weight zero (lanes past their probe count, the next level of a lane that does
// not blend) may lie outside and are never needed: a zero weight adds nothing whatever the
// texel holds.
#pragma once

#include <cstdint>
#include <vector>

#include "batchtex/image.h"
#include "batchtex/types.h"

namespace batchtex::detail {

/// A tiled pyramid of a texture's shape for request_tiles' decisions (which depend only
/// on the level sizes): one zero uint8 channel, for callers that hold no texture of it.
struct TileGeometry {
    std::vector<uint8_t> zeros;
    MipPyramid view;
    TileGeometry(int width, int height)
        : zeros(TiledLevels(width, height, 1).values() + MipPyramid::kTailPadding, 0),
          view(MipPyramid::tiled_view(width, height, 1, TexelFormat::UInt8, 0, zeros.data(),
                                      nullptr)) {}
};

/// Appends to `tiles` the flat tile indices (TiledLevels::tile_index, each once) that
/// request (s, t, dsdx ...) may read under `opt` (filter, wrap modes, bias, mipmap; auto
/// routing included) on a pyramid of `levels`, and returns its sort key: the Morton order
/// of its (reduced) centre, then its lower level. A request
/// with a non-finite s or t reads nothing (it gets fill) and appends no tile.
/// `geometry` is any pyramid of the same shape (the reference decides from its sizes).
uint64_t request_tiles(const MipPyramid& geometry, const TiledLevels& levels, const TextureOpt& opt,
                       float s, float t, float dsdx, float dtdx, float dsdy, float dtdy,
                       std::vector<uint32_t>& tiles);

}  // namespace batchtex::detail
