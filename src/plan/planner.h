// The planner: per request, a footprint class and a cost bucket, so that the lanes of one
// SIMD batch do similar work (the slowest lane sets a batch's cost) and, under `auto`,
// magnified requests take the cheap filter.
#pragma once

#include <cstddef>
#include <cstdint>

#include "batchtex/types.h"

namespace batchtex::plan {

/// Bucket 0: a magnified request under auto, served by bilinear on level 0 (footprint
/// within one level-0 texel for trilinear, within kEwaRouteMajor for ewa; aniso is never
/// routed).
/// Buckets 1..kBuckets-1: the requested filter, by the shape of its lanes' work, 1 +
/// kShapeClasses * r + c: for aniso, r is the class of its probe count (both lines) and c
/// is 0; for ewa, r is the class of its ellipse's row count and c of its widest row's
/// texels on the lower level (a SIMD block runs its lanes' most rows, each as wide as its
/// widest lane's row: a tall and a wide ellipse in one block cost a square). A class is
/// floor(2 log2 x): half octaves, so the lanes of a sorted block differ by at most 1.41x.
constexpr int kShapeClasses = 15;
constexpr int kBuckets = 1 + kShapeClasses * kShapeClasses;

/// Under auto, ewa's requests with major semi-axis at most this many level-0 texels take
/// bilinear on level 0.
constexpr double kEwaRouteMajor = 0.5;

/// Sorting a chunk pays when its blocks' dearest lanes cost this much more than sorted
/// blocks would (sorting costs about as much as that in gathers and scatters).
constexpr double kSortGain = 1.5;

/// SIMD blocks at the start of a chunk that are classified first, to decide whether the
/// rest needs it.
constexpr size_t kProbeBlocks = 8;

/// Whether planning pays for this filter: only where lanes' work varies (aniso probes,
/// ewa texel loops) or auto can route requests to a cheaper filter. Measured in
/// bench/bench_sample.cpp (plan vs noplan).
bool plan_pays(const TextureOpt& opt) noexcept;

/// What the buckets of aniso and ewa need of the options and the pyramid, once a call.
struct ShapeLimits {
    float inv_aniso2;  ///< 1 / anisotropic^2: the minor axis' cap, squared
    float nmax;        ///< aniso's most probes a line (fpm::aniso_max_probes)
    float exp2_bias;   ///< 2^lod_bias
    float top_texel;   ///< the top level's texel in level-0 texels, 2^(nlevels - 1)
};
ShapeLimits shape_limits(const TextureOpt& opt, int nlevels) noexcept;

/// Whether classify routes magnified requests to bucket 0 (auto, a bias <= 0, trilinear or
/// ewa); without it aniso's and ewa's buckets depend on the footprint's shape alone, which
/// the kernels' classify (KernelTable::classify) computes as classify does.
bool routes(const TextureOpt& opt) noexcept;

/// The bucket of each request in [0, n) of a texture of width0 x height0 texels and nlevels
/// levels: routing from the closed-form singular values of J in level-0 texels
/// (sigma1^2 + sigma2^2 = |J|^2, sigma1 sigma2 = |det J|), the shape from the filter's own
/// footprint decisions (fpm::aniso_plan's probe counts; ewa's ellipse on its level), with
/// the level sizes taken as nominal.
void classify(const TextureOpt& opt, int width0, int height0, int nlevels, const float* dsdx,
              const float* dtdx, const float* dsdy, const float* dtdy, size_t n,
              uint8_t* bucket) noexcept;

/// Whether sorting this chunk (its buckets in caller order) pays for SIMD blocks of
/// `lanes` requests: false for the scalar path (lanes = 1).
bool sort_pays(const uint8_t* bucket, size_t n, int lanes) noexcept;

/// A stable counting sort of [0, n) by bucket: order[k] is the k-th request, and
/// start[b] .. start[b + 1] the range of bucket b in it.
void sort_by_bucket(const uint8_t* bucket, size_t n, uint32_t* order,
                    uint32_t start[kBuckets + 1]) noexcept;

/// The same, and within a bucket in Morton order of the requests' position on a 64 x 64
/// grid of the texture (for cache reuse). scratch has room for n entries.
void sort_by_bucket_and_locality(const uint8_t* bucket, const float* s, const float* t, size_t n,
                                 uint32_t* order, uint32_t* scratch,
                                 uint32_t start[kBuckets + 1]) noexcept;

}  // namespace batchtex::plan
