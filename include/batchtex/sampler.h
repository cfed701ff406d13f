// batchtex: batched texture lookups.
#pragma once

#include <cstdint>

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
    /// Sort the whole batch by texture position (level, then Morton order of the centre)
    /// before it runs, and scatter the results back, so that requests reading the same
    /// texels run together: Auto does it for aniso and ewa on large incoherent batches over
    /// a texture larger than the caches (plan::batch_sort_pays), On for every batch, Off
    /// never. It never changes a result.
    Plan batch_sort = Plan::Auto;
};

BATCHTEX_API void sample(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                         int nchannels, float* result, const SampleConfig& config = {});

/// sample() with the result's derivatives in s and t, as OIIO's texture() gives them
/// (dresultds, dresultdt: per unit s and t, both or neither, else an Error), each
/// float[nchannels][req.n] in result's layout. They are the derivatives of the same filter
/// with its footprint decisions held (level, blend, probe count, ellipse: these depend on
/// the Jacobian, not on s, t), through the level's size and the wrap (mirror wrap reflects
/// s in odd tiles, so there the derivative in s changes sign; clamp and black give 0 past
/// [-2, 3], where they clamp the coordinate). Point gives 0; bilinear, bicubic and
/// trilinear are exact per texel cell (one-sided at cell edges, where bilinear is not
/// differentiable); aniso is the weighted mean of its probes' bilinear derivatives (the
/// probes move with the centre); ewa differentiates its normalised Gaussian sum, the
/// normaliser included. Channels past the texture's and requests with a non-finite s or t
/// get 0. result is bit for bit what sample() without derivatives gives.
BATCHTEX_API void sample(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                         int nchannels, float* result, float* dresultds, float* dresultdt,
                         const SampleConfig& config = {});

/// The ISA a call with this config runs (Auto resolved; Scalar when the texture is too
/// large for the kernels' 32-bit offsets).
BATCHTEX_API Isa resolved_isa(const MipPyramid& tex, const SampleConfig& config);

/// Stochastic texture filtering: each draw of a request reads one texel, chosen with
/// probability equal to its weight in opt.filter's exact filter, so the mean of the draws
/// is the filter (within float rounding of the weights) and a nonlinear function of the
/// texture applied to each draw, then averaged, converges to the filtered function (which
/// applying it to the filtered texture does not). One uniform in [0, 1) decides a draw:
/// - point: the point lookup itself (one texel already; no draw).
/// - bilinear: a coin of the fractional texel coordinate along s picks the column, then
///   one along t the row (stf::coin remaps the uniform after each decision).
/// - trilinear: a coin of the level blend picks the level, then bilinear.
/// - aniso: a coin of the level blend picks the lower or the upper level's probe line, a
///   probe of that line is drawn from its weights' CDF, then bilinear at the probe.
/// - ewa: a coin of the level blend, then a texel of the cut Gaussian ellipse drawn through
///   its normalised weights (truncation and edge offset included) by running sums.
/// Bicubic (negative weights) and opt.auto_filter are an Error. A drawn texel outside a
/// black edge gives 0; a request with a non-finite s or t gives opt.fill; derivatives as
/// sample() treats them.
struct BATCHTEX_API StochasticOpt {
    int draws = 1;  ///< K >= 1: the result is the mean of K draws per request
    /// The uniforms: draw k of request i uses u[k * n + i] (float[draws][n]) when u is
    /// given, reduced to [0, 1) by its fractional part (u - floor(u); a result that rounds
    /// to 1 is the largest float below 1; NaN and +-Inf count as 0). Without u it uses
    /// stochastic_uniform(seed, i, k): reproducible at any thread count, batch split and ISA.
    uint64_t seed = 0;
    const float* u = nullptr;
};

/// sample() with stochastic filtering (a sibling entry point, not a SampleConfig field:
/// SampleConfig says how a batch runs, never what it computes, and the draws change the
/// result). result is float[nchannels][req.n]. Every ISA gives the scalar reference's bits.
/// The planner does not run (config.plan and config.locality are ignored): the draws depend
/// on the request's index, not on its place in a sorted chunk.
BATCHTEX_API void sample_stochastic(const MipPyramid& tex, const TextureOpt& opt,
                                    const SampleRequests& req, int nchannels, float* result,
                                    const StochasticOpt& st, const SampleConfig& config = {});

/// The uniform in [0, 1) (a multiple of 2^-24) of draw k of request `index` under a seed: a
/// counter-based hash, the same on every path.
BATCHTEX_API float stochastic_uniform(uint64_t seed, uint64_t index, uint32_t draw) noexcept;

/// One draw of one request through the scalar reference, from uniform u (sanitised as
/// StochasticOpt::u is); out has tex.nchannels() floats. opt.filter must not be bicubic.
BATCHTEX_API void sample_stochastic_reference(const MipPyramid& tex, const TextureOpt& opt, float s,
                                              float t, float dsdx, float dtdx, float dsdy,
                                              float dtdy, float u, float* out) noexcept;

/// One request through the scalar reference of opt.filter; out has tex.nchannels() floats.
BATCHTEX_API void sample_reference(const MipPyramid& tex, const TextureOpt& opt, float s, float t,
                                   float dsdx, float dtdx, float dsdy, float dtdy,
                                   float* out) noexcept;
/// The same with the result's derivatives in s and t (see sample() with dresultds): out,
/// dout_ds and dout_dt have tex.nchannels() floats each.
BATCHTEX_API void sample_reference(const MipPyramid& tex, const TextureOpt& opt, float s, float t,
                                   float dsdx, float dtdx, float dsdy, float dtdy, float* out,
                                   float* dout_ds, float* dout_dt) noexcept;

}  // namespace batchtex
