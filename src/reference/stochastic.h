// The scalar reference of stochastic texture filtering: one draw of a request reads one
// texel, chosen with probability equal to its weight in the exact filter. Built with
// -ffp-contract=off; the kernels (src/kernels/stochastic-inl.h) give the same bits.
#pragma once

#include <cstdint>

#include "batchtex/image.h"
#include "batchtex/types.h"

#include "reference/reference.h"

namespace batchtex::reference {

/// The CDF of aniso's probe weights for every probe count n = 1 .. stf::kMaxProbes, n floats
/// from stf::probe_cdf_offset(n): the partial sums of the weights exp(-8 x_i^2),
/// x_i = (i + 0.5) / n - 0.5, as reference::aniso computes them (in float, summed in
/// double), over their total, the last exactly 1. Built once, on first use.
const float* aniso_probe_cdf() noexcept;

/// One draw of opt.filter (point, bilinear, trilinear, aniso or ewa) for a request with
/// finite s, t from a uniform u in [0, 1) (already sanitised): the drawn texel's channels
/// to out[0..nc), 0 where black wrap puts it outside.
void stochastic_draw(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float u,
                     float* out) noexcept;

/// The uniform of draw k of request i under a seed (the public stochastic_uniform).
float hashed_uniform(uint64_t seed, uint64_t index, uint32_t draw) noexcept;

}  // namespace batchtex::reference
