// batchtex: importance sampling of environment maps (lat-long or cube, direction.h's
// convention). A distribution over the map's level-0 pixels proportional to
//     weight_i = Y_i * solid_angle_i
// (Y = Rec.709 luminance 0.2126 r + 0.7152 g + 0.0722 b of channels 0..2; channel 0 for a
// 1- or 2-channel map; solid angle exact, latlong_pixel_solid_angle / cube_texel_solid_angle,
// in double), with a point uniform in solid angle inside the chosen pixel. The density in
// solid angle is therefore piecewise constant,
//     pdf(w) = Y_i / sum_j (Y_j * solid_angle_j)      for w in pixel i,
// the same for both methods, and the returned radiance is the pixel's level-0 texel
// (nearest, matching the pdf: for a grey map L / pdf is the same for every sample).
//
// Sanitisation (the texels themselves are never changed, only the weights):
//  - a NaN in channels 0..2 -> weight 0 (counted in nan)
//  - +Inf in a channel -> that channel counts as the largest finite float (counted in inf),
//    so an infinite pixel takes essentially all the samples; -Inf is a negative value
//  - luminance < 0 -> weight 0 (counted in negative)
//  - a positive weight whose pdf rounds to 0 in float (Y_i below 2^-149 of the integral,
//    e.g. next to an infinite pixel) -> weight 0 (counted in zero)
//  - no positive weight at all (black map) -> weight_i = solid_angle_i, i.e. uniform over the
//    sphere, pdf 1 / (4 pi); stats().black says so (the caller should give such a light a
//    selection probability of 0).
// A pixel of weight 0 is never sampled (whatever the uniforms) and its pdf is exactly 0.
//
// pdf() is the solid-angle pdf of this map alone: the caller multiplies by its own
// light-selection probability for MIS.
//
// Pixel indices: lat-long row * width + col; cube face * n * n + row * n + col (faces in
// direction.h's order, row 0 at a face's top).
//
// Uniforms: four 32-bit words per sample, SoA, each uniform over [0, 2^32):
//   u0, u1  alias method: the 64-bit word X = u0 * 2^32 + u1 times n (alias_split below):
//          the index is X n >> 64, the coin the next 32 bits (keep when coin < threshold).
//          Every index gets floor or ceil(2^64 / n) of the 2^64 words (relative error
//          below n / 2^64 < 2^-33, under the pdf's float rounding), and within an index the
//          coin is uniform to 2^-64 (a 32-bit index alone gave floor or ceil(2^32 / n)
//          words: on an 8000x4000 map 0.6% too many for some pixels, 0.16% too few for
//          the others, which pdf() does not see).
//          cdf method: u0 the row, u1 the column (each word * 2^-32 on its cdf).
//   u2, u3  the point in the pixel: (u >> 8) * 2^-24 in [0, 1), azimuth and cos(theta)
//          (lat-long) or the two face axes (cube). On a lat-long map each is clamped to
//          a guard band [m, 1 - m]: m = 2e-6 x width for the azimuth, 3.2e-6 x height
//          for theta (each at most 0.25), about four times what float rounding can move a
//          point, so no point lies within rounding of its pixel's edge, where the scalar
//          and the vector lookups could disagree. (Points in the band move by at most m
//          of a pixel, inside it; the pixel, its probability and the pdf are unchanged.)
//          A cube map clamps both to [m, 1 - m] with m = 8e-6 x the face size (at most
//          0.25), for the same reason (its float warp's bound: env_distribution.cpp).
// The coin has 32 bits of its own whatever n, so a table of 2^24 or more entries is not
// biased (one float for both would leave it 24 - log2 n bits).
//
// All const methods are thread-safe (the tables are read-only after construction).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "batchtex/envmap.h"
#include "batchtex/export.h"
#include "batchtex/image.h"
#include "batchtex/isa.h"

namespace batchtex {

enum class EnvSampleMethod { Alias, Cdf };
BATCHTEX_API const char* env_method_name(EnvSampleMethod m) noexcept;
/// "alias" or "cdf"; throws Error naming any other.
BATCHTEX_API EnvSampleMethod parse_env_method(std::string_view name);

/// What the build found in the map (see the sanitisation rules above).
struct BATCHTEX_API EnvBuildStats {
    size_t pixels = 0;
    size_t nan = 0;       ///< pixels with a NaN in channels 0..2 (weight 0)
    size_t inf = 0;       ///< pixels with +Inf in channels 0..2 (clamped to FLT_MAX for the weight)
    size_t negative = 0;  ///< pixels with luminance < 0 (weight 0)
    size_t zero = 0;      ///< pixels of weight 0, for any reason (including the above)
    bool black = false;   ///< no positive weight: uniform over solid angle instead
    /// sum_i Y_i * solid_angle_i of the sanitised map (the integral of Y over the sphere).
    double integral = 0;
    /// The MIS-compensated distribution is in use (EnvDistributionOptions).
    bool compensated = false;
};

/// MIS compensation (Karlik et al. 2019, "MIS compensation: optimizing sampling techniques
/// in multiple importance sampling"): weights max(Y_i - mean, 0) x solid_angle_i, with
/// mean the solid-angle-weighted mean luminance (integral / 4 pi), so that dim regions
/// are left to the BSDF's technique. The pdf is then 0 wherever Y <= mean: use it only
/// combined with a technique that covers those directions (MIS), never on its own. A
/// map with no pixel above its mean (constant) keeps the plain distribution
/// (stats().compensated says which).
struct BATCHTEX_API EnvDistributionOptions {
    bool mis_compensation = false;
};

/// Inputs of sample(): n samples, four uniform words each (see above). All non-null.
struct BATCHTEX_API EnvSampleInput {
    const uint32_t* u0 = nullptr;
    const uint32_t* u1 = nullptr;
    const uint32_t* u2 = nullptr;
    const uint32_t* u3 = nullptr;
    size_t n = 0;
};

/// Outputs of sample(), SoA, n entries each. dx, dy, dz (a unit direction) and pdf are
/// required; r, g, b (the pixel's level-0 radiance) and pixel may be null (not written).
struct BATCHTEX_API EnvSampleOutput {
    float* dx = nullptr;
    float* dy = nullptr;
    float* dz = nullptr;
    float* pdf = nullptr;
    float* r = nullptr;
    float* g = nullptr;
    float* b = nullptr;
    uint32_t* pixel = nullptr;
};

struct BATCHTEX_API EnvSampleConfig {
    EnvSampleMethod method = EnvSampleMethod::Alias;
    int threads = 0;      ///< 0 = all cores
    Isa isa = Isa::Auto;  ///< Auto = active_isa(); an ISA the CPU lacks is an Error
};

/// The sampling tables of one environment map, with its own copy of the level-0 radiance
/// (the EnvMap need not outlive it). 60 bytes per pixel for an RGB map: the alias entry
/// (16: threshold, alias, both pdfs), the pdf (4), the radiance (12), the cdf method's
/// conditional (8, and 4 more as the kernels' 32-bit thresholds, up to twice that for a
/// width that is not a power of two), and each pixel's probability and solid angle in
/// double (16).
class BATCHTEX_API EnvDistribution {
  public:
    /// Builds both methods' tables. Throws Error for an empty map or one of 2^31 or more
    /// pixels.
    explicit EnvDistribution(const EnvMap& map, const EnvDistributionOptions& options = {});
    ~EnvDistribution();
    EnvDistribution(EnvDistribution&&) noexcept;
    EnvDistribution& operator=(EnvDistribution&&) noexcept;

    const EnvBuildStats& stats() const noexcept;
    EnvLayout layout() const noexcept;
    /// Number of pixels (alias table entries).
    uint32_t size() const noexcept;

    /// Draws in.n samples. Results do not depend on threads, batch size or method of
    /// dispatch, except that each ISA's float warp (vector trigonometry; the cube's
    /// Newton or series in float) rounds differently from the scalar reference (direction
    /// within 2e-6, the pixel and pdf the same).
    void sample(const EnvSampleInput& in, const EnvSampleOutput& out,
                const EnvSampleConfig& config = {}) const;
    /// The solid-angle pdf at each direction (need not be normalised); 0 for an invalid
    /// direction (non-finite or zero) and in pixels of weight 0. For a direction returned by
    /// sample() on the same ISA it is exactly the pdf sample() returned.
    void pdf(const float* dx, const float* dy, const float* dz, size_t n, float* pdf,
             const EnvSampleConfig& config = {}) const;

    // Per-pixel queries (scalar, for tests and tools).
    /// The pixel a valid direction falls in (the lookup pdf() uses on the scalar path).
    uint32_t pixel_of(float x, float y, float z) const noexcept;
    /// The direction of the point (su, sv) in [0, 1)^2 of a pixel (the warp sample() uses).
    void pixel_direction(uint32_t pixel, double su, double sv, double d[3]) const noexcept;
    /// p_i = weight_i / sum of weights (double), and the pixel's solid angle.
    double pixel_probability(uint32_t pixel) const noexcept;
    double pixel_solid_angle(uint32_t pixel) const noexcept;
    /// The stored pdf of a pixel (what sample() and pdf() return for it).
    float pixel_pdf(uint32_t pixel) const noexcept;
    /// Alias table entry i: keep i when the coin (alias_split) < threshold, else take alias.
    uint32_t alias_threshold(uint32_t i) const noexcept;
    uint32_t alias_of(uint32_t i) const noexcept;

    struct Impl;  ///< opaque (src/env/env_impl.h)
    /// For the library's own tests and benchmarks.
    const Impl& impl() const noexcept { return *impl_; }

  private:
    std::unique_ptr<Impl> impl_;
};

/// A procedural lat-long sky for the commands and benchmarks (width x height, RGB): a blue
/// gradient above the horizon, grey ground below, and a sun of angular radius 0.5 degrees
/// (at least the one pixel holding its centre; elevation 30 degrees, s = 0.3) whose
/// radiance is 1e5 x the mean of the rest.
BATCHTEX_API Image builtin_sky(int width, int height);

/// Named float channels of an image file, one value per pixel (e.g. dx, dy, dz of a
/// direction file); any other channels are ignored. Throws Error naming the file and the
/// missing channel.
struct BATCHTEX_API ChannelArrays {
    int width = 0, height = 0;
    std::vector<std::vector<float>> channels;  ///< in the order asked for
};
BATCHTEX_API ChannelArrays read_named_channels(const std::string& filename,
                                               const std::vector<std::string>& names);

/// The alias method's split of two words (the scalar definition the reference uses and
/// the kernels follow; exposed so tests can check it directly): with X = u0 * 2^32 + u1,
/// index = X n >> 64 (in [0, n)) and coin = bits 32..63 of X n; the entry is kept when
/// coin < threshold. X n >> 32 = u0 n + (u1 n >> 32) < 2^64 for n < 2^32.
struct BATCHTEX_API AliasSplit {
    uint32_t index;
    uint32_t coin;
};
inline AliasSplit alias_split(uint32_t u0, uint32_t u1, uint32_t n) noexcept {
    const uint64_t s = uint64_t(u0) * n + ((uint64_t(u1) * n) >> 32);
    return {uint32_t(s >> 32), uint32_t(s)};
}

}  // namespace batchtex
