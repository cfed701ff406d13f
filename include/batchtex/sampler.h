// batchtex: batched texture lookups.
#pragma once

#include "batchtex/export.h"
#include "batchtex/image.h"
#include "batchtex/isa.h"
#include "batchtex/types.h"

namespace batchtex {

/// Samples a batch: result is float[nchannels][req.n] (channel c of request i at
/// result[c * req.n + i]). Channels past the texture's get opt.fill.
///
/// Hard inputs have one documented result on every path:
/// - s or t NaN or +-Inf: no position, every channel is opt.fill.
/// - a NaN derivative counts as 0, +-Inf or |d| > kMaxDerivative as +-kMaxDerivative.
/// - zero Jacobian: magnification (bilinear on level 0 for trilinear and aniso; a
///   Gaussian of 0.5 texel on level 0 for ewa).
/// - periodic and mirror coordinates are reduced exactly before they are scaled, so
///   s = 1e7 is s = 0; clamp and black coordinates are clamped to [-2, 3].
/// How a batch runs (never what it computes: results do not depend on any of these,
/// except that the SIMD paths differ from the scalar reference within the tolerances
/// tests/kernel_test.cpp states).
struct BATCHTEX_API SampleConfig {
    int threads = 0;      ///< 0 = all cores
    Isa isa = Isa::Auto;  ///< Auto = active_isa(); an ISA the CPU lacks is an Error
    bool hw_gather =
        false;  ///< fetch texels with hardware gathers (AVX2, AVX-512) instead of loads
    /// Sort each chunk of requests by footprint class and cost before the kernels run,
    /// and scatter the results back: Auto does it where it pays (aniso, ewa, and auto
    /// routing), On always, Off never. It never changes a result.
    enum class Plan { Auto, On, Off } plan = Plan::Auto;
    /// Where a chunk is sorted, also order each cost bucket by position (Morton order on a
    /// 64 x 64 grid) for cache reuse. Plan::Auto does it for ewa only, where the benchmark
    /// ("+locality") shows it paying (0.93x -> 0.86x of unsorted on random 256^2, 0.76x ->
    /// 0.75x on random 2048^2); for the other filters it cost more than it saved.
    /// true: for every sorted chunk.
    bool locality = false;
};

BATCHTEX_API void sample(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                         int nchannels, float* result, const SampleConfig& config = {});

/// The ISA a call with this config runs (Auto resolved; Scalar when the texture is too
/// large for the kernels' 32-bit offsets).
BATCHTEX_API Isa resolved_isa(const MipPyramid& tex, const SampleConfig& config);

/// One request through the scalar reference of opt.filter; out has tex.nchannels() floats.
BATCHTEX_API void sample_reference(const MipPyramid& tex, const TextureOpt& opt, float s, float t,
                                   float dsdx, float dtdx, float dsdy, float dtdy,
                                   float* out) noexcept;

}  // namespace batchtex
