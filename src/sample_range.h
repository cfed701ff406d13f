// sample() on a range of a batch, with the results' channel stride given: what the
// texture-set call runs on each run of requests that share a texture, in place.
#pragma once

#include <cstddef>

#include "batchtex/sampler.h"

namespace batchtex::detail {

/// Requests [begin, end) of req; channel c of request i goes to result[c * stride + i].
/// The same results as sample() on the whole batch.
void sample_range(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                  size_t begin, size_t end, int nchannels, float* result, size_t stride,
                  const SampleConfig& config);

}  // namespace batchtex::detail
