// KernelArgs from a pyramid, options and requests, filled the same way for every caller of
// the texture kernels (the sampler's runner, the cube lookup's layered call).
#pragma once

#include <cstddef>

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

/// The requests and results: req's arrays, channel c of request i to
/// result[c * stride + i].
void set_request_args(KernelArgs& a, const SampleRequests& req, float* result, size_t stride);

}  // namespace batchtex::detail
