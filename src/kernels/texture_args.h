// KernelArgs from a pyramid and options, filled the same way for every caller of the
// texture kernels (the sampler's runner, the cube lookup's layered call).
#pragma once

#include "batchtex/image.h"
#include "batchtex/types.h"

#include "kernels/kernel_args.h"

namespace batchtex::detail {

/// The texture part: storage, format, levels, tiles and each level's scale.
void set_texture_args(KernelArgs& a, const MipPyramid& tex);

/// The options part: the filter, its resolved level norm, wraps, mipmap, bias and fill;
/// max_aniso as given (reference::max_anisotropy(o): the kernels' layer does not see the
/// reference).
void set_option_args(KernelArgs& a, const TextureOpt& o, float max_aniso);

}  // namespace batchtex::detail
