// What a kernel needs, as plain data (no xsimd type: this header is shared by the
// baseline dispatch code and every per-ISA TU).
#pragma once

#include <cstddef>
#include <cstdint>

#include "batchtex/image.h"
#include "batchtex/types.h"

#include "plan/planner.h"

namespace batchtex::detail {

/// A pyramid of up to kMaxLevels levels (a 2^31-texel-wide texture has 32).
constexpr int kMaxLevels = 32;

struct KernelArgs {
    // Texture: every level back to back in one buffer (MipPyramid::raw()), in `format`
    // (the table's: kernels_for(isa)->texture_format[format]).
    const void* data = nullptr;
    TexelFormat format = TexelFormat::Float;
    unsigned srgb_channels = 0;         ///< UInt8: bit c set, channel c is sRGB-encoded
    const float* srgb_table = nullptr;  ///< UInt8: srgb8_to_linear_table()
    int nlevels = 0;
    int nchannels = 0;  ///< texel stride in values (1..4)
    float width0 = 0, height0 = 0;
    int32_t level_offset[kMaxLevels] = {};  ///< in values; the kernel path needs < 2^31
    /// A tiled pyramid (MipPyramid::layout()): texel (x, y) of level l at level_offset[l] +
    /// tiled_index(level_tiles_x[l], x, y, nchannels) (the kernels compute the tiles across
    /// from the level's width, the same number); else row-major.
    bool tiled = false;
    int32_t level_tiles_x[kMaxLevels] = {};
    /// fpm::level_scale of each level along s and t, as float bits (a table lookup), and
    /// whether any differs from 1 (else the nominal level choice gives the same bits).
    int32_t level_scale_s[kMaxLevels] = {}, level_scale_t[kMaxLevels] = {};
    bool real_levels = false;
    /// The lowest level whose scale along s or t differs from 1 (kMaxLevels if none): a
    /// block whose levels of detail all lie below it minus one takes the nominal choice.
    /// (The default 0 is safe: the blocks it lets skip, every lod0 below -1, take level 0
    /// with no blend either way.)
    int first_scaled_level = 0;
    // Options, resolved once per call.
    Filter filter = Filter::Trilinear;
    LevelNorm norm = LevelNorm::Rms;
    Wrap swrap = Wrap::Periodic, twrap = Wrap::Periodic;
    bool mipmap = true;
    bool hw_gather = false;  ///< fetch texels with hardware gathers instead of loads
    float lod_bias = 0, exp2_bias = 1, max_aniso = 16, fill = 0;
    // Requests and results (float[nchannels_out][n]).
    const float *s = nullptr, *t = nullptr, *dsdx = nullptr, *dtdx = nullptr, *dsdy = nullptr,
                *dtdy = nullptr;
    float* result = nullptr;
    // The result's derivatives in s and t, in result's layout (the run_derivs entries).
    float *dresultds = nullptr, *dresultdt = nullptr;
    size_t n = 0;
    int nchannels_out = 0;
    /// A layered call (bilinear and trilinear only): a stack of equal pyramids, the one of
    /// `data` first, each layer_values values after the one before; request i reads layer
    /// layer[i] (unchecked: the caller keeps it in the stack and the stack below 2^31 values).
    const int32_t* layer = nullptr;
    int32_t layer_values = 0;
    // Stochastic filtering (the `stochastic` entries): the draws averaged per request, the
    // caller's uniforms (float[draws][n]) or null for the hash of (seed, request index,
    // draw), and aniso's probe CDF table (reference::aniso_probe_cdf).
    int draws = 1;
    uint64_t seed = 0;
    const float* uniforms = nullptr;
    const float* probe_cdf = nullptr;
};

/// The planner's buckets (plan::classify, the reference) of aniso or ewa requests where it
/// does not route: derivatives in texture units, the level-0 size and plan::ShapeLimits.
struct ClassifyArgs {
    Filter filter = Filter::Aniso;  ///< Aniso or EWA
    float width0 = 0, height0 = 0;
    float inv_aniso2 = 1, nmax = 2, exp2_bias = 1, top_texel = 1;
    const float *dsdx = nullptr, *dtdx = nullptr, *dsdy = nullptr, *dtdy = nullptr;
    uint8_t* bucket = nullptr;  ///< out: n buckets
};
using ClassifyFn = void (*)(const ClassifyArgs& args, size_t n) noexcept;

/// The arguments of plan::classify(opt, width0, height0, nlevels, dsdx, ...) for the kernels.
inline ClassifyArgs classify_args(const TextureOpt& opt, int width0, int height0, int nlevels,
                                  const float* dsdx, const float* dtdx, const float* dsdy,
                                  const float* dtdy, uint8_t* bucket) noexcept {
    const plan::ShapeLimits k = plan::shape_limits(opt, nlevels);
    ClassifyArgs a;
    a.filter = opt.filter;
    a.width0 = float(width0), a.height0 = float(height0);
    a.inv_aniso2 = k.inv_aniso2, a.nmax = k.nmax, a.exp2_bias = k.exp2_bias;
    a.top_texel = k.top_texel;
    a.dsdx = dsdx, a.dtdx = dtdx, a.dsdy = dsdy, a.dtdy = dtdy;
    a.bucket = bucket;
    return a;
}

/// The whole-batch sort's keys (plan::batch_keys, the reference): level << 12 | Morton cell
/// of each request, for a width0 x height0 texture and plan::batch_key_inv_aniso2.
struct BatchKeyArgs {
    float width0 = 0, height0 = 0, inv_aniso2 = 1;
    const float *s = nullptr, *t = nullptr, *dsdx = nullptr, *dtdx = nullptr, *dsdy = nullptr,
                *dtdy = nullptr;
    uint16_t* keys = nullptr;  ///< out: n keys
};
using BatchKeyFn = void (*)(const BatchKeyArgs& args, size_t n) noexcept;

/// Requests [begin, end) of a batch.
struct RequestRange {
    size_t begin, end;
};

/// Runs the requests of args in ranges[0 .. nranges - 1] through one filter (ranges within
/// the batch, begin <= end, in any order and with gaps: each request's result is the same
/// however the requests are split into ranges).
using KernelFn = void (*)(const KernelArgs& args, const RequestRange* ranges,
                          size_t nranges) noexcept;

/// Runs requests [begin, end) of args through one stochastic filter (a request's draws
/// depend on its index).
using StochasticFn = void (*)(const KernelArgs& args, size_t begin, size_t end) noexcept;

/// The roofline probe: fetches the texels at `count` offsets (a multiple of the lane
/// count) exactly as the filters do, and only sums them (4 floats to out).
using FetchSumFn = void (*)(const float* data, const int32_t* offsets, size_t count, bool hw_gather,
                            float* out) noexcept;

/// One ISA's kernels, indexed by Filter: the exact filters, the same writing the result's
/// derivatives too (dresultds, dresultdt), and the stochastic ones (null for bicubic, whose
/// negative weights are no distribution).
struct KernelTable {
    KernelFn run[6];
    KernelFn run_derivs[6];
    StochasticFn stochastic[6];
    FetchSumFn fetch_sum;
    int lanes;
};

}  // namespace batchtex::detail
