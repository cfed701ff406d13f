// MipPyramid's storage rule for linear float values, shared by the pyramid and the tile cache.
#pragma once

#include <cstddef>
#include <cstdint>

#include "batchtex/image.h"

namespace batchtex::detail {

/// Linear float values stored in `format`, rounded to nearest; UInt8 channels whose bit is
/// set in srgb_channels sRGB-encoded (n values, texels of nchannels).
void store_texel_values(TexelFormat format, unsigned srgb_channels, int nchannels, const float* v,
                        size_t n, uint8_t* dst);

}  // namespace batchtex::detail
