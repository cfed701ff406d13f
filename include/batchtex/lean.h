// batchtex: LEAN mapping (Olano & Baker, I3D 2010, with the paper's errata): normal maps
// whose unresolved bumps filter into roughness.
//
// Tangent frame: x along +s, y along +t (down the image, t = 0 at the top scanline), z the
// geometric normal. A normal n (unit, nz > 0) has the slope B = (nx / nz, ny / nz): the
// normal projected onto z = 1 (LEAN's sign; a heightfield z = h(x, y) has B = -grad h).
//
// Storage. From the base-level normals the build stores the moments
//     B = (Bx, By),  M = (Bx^2, By^2, Bx By)
// in two MipPyramids built by the colour textures' own box reduction: `moments()` holds
// (Bx, By, Mxx, Myy) (4 channels), `cross()` holds Mxy (1 channel). Every filter of
// sample() (trilinear, aniso, ewa, ...; batched, SIMD, every ISA) applies to them
// unchanged, since a filter is a weighted mean and the moments of a mixture are the
// weighted means of the moments.
//
// Base roughness. The base surface is Beckmann with roughness alpha: per-axis slope
// variance s0 = alpha^2 / 2 (the paper's 1/s, with Blinn-Phong power s = 2 / alpha^2 - 2).
// It is added at lookup (MJP's choice), not folded into M at the top level: both are the
// same under a weighted mean whose weights sum to 1, but adding at lookup keeps the stored
// maps the pure moments of the normals (so black wrap, whose weights sum to less than 1,
// cannot shrink the base lobe), lets one map serve any alpha, and rules out the scale bug of
// adding 1/s to a *scaled* M (giving sc^2/s on unpack) when moments are quantised.
//
// Lobe (what lookup() returns per request), with the clamps:
//     vxx = max(Mxx - Bx^2, 0) + s0,   vyy = max(Myy - By^2, 0) + s0
//     cxy = clamp(Mxy - Bx By, -0.99 sqrt(vxx vyy), +0.99 sqrt(vxx vyy))
//     Sigma = [[vxx, cxy], [cxy, vyy]],  mean slope B
// (float cancellation, quantised storage or bicubic's negative weights can make
// Mxx - Bx^2 negative: it is clamped to 0; the correlation is kept within +-0.99 as
// dj_brdf does, so det Sigma >= 0.0199 s0^2 > 0 and a flat map stays finite: Sigma = s0 I.)
//
// NDF (the slope-space Gaussian P22 of the errata, normalised, with the slope-to-half-vector
// Jacobian): for a half vector h (any length, hz > 0), x = (hx / hz, hy / hz), d = x - B,
//     P22(x) = exp(-q / 2) / (2 pi sqrt(det Sigma)),
//     q = (dx^2 vyy - 2 dx dy cxy + dy^2 vxx) / det Sigma,
//     D(h) = P22(x) / cos^4(theta_h),   cos(theta_h) = hz / |h|,
// so that the integral of D(h) cos(theta_h) d omega_h over the hemisphere is 1
// (d omega_h = cos^3(theta_h) d^2x). D = 0 for hz <= 0 or a non-finite h. exp(-q/2) is
// cut to 0 where q / 2 > 87 (below 1.6e-38 of the peak), in the reference and every ISA
// alike, so a grazing h (huge slope) gives 0, never tiny / cos^4 = inf.
//
// BRDF (single-scattering microfacet, Cook-Torrance form) for unit-or-not l, v with
// lz, vz > 0 (else 0), h = (l + v) / |l + v|:
//     f(l, v) = F(v.h) D(h) G(l, v) / (4 lz vz)
//     F(c) = f0 + (1 - f0) (1 - c)^5                                   (Schlick)
// and G by LeanMasking:
//   Smith:   G = G1(l) G1(v),  G1(w) = wz / max(A(w), wz)
//   VCavity: G = min(1, 2 hz vz / (v.h), 2 hz lz / (v.h))  (Cook-Torrance, w.r.t. the
//            geometric z): independent of the lobe, so f is linear in D and a mixture of
//            per-normal shadings is exactly the shading of the mixed NDF, which is what
//            LEAN's filtering assumes (the scene's default). Its furnace is <= 1 for
//            centred lobes; a lobe whose mean is tilted can reach up to 2.
// Smith's A(w):
//     A(w) = integral of max(0, w.m) D(m) d omega_m = mu Phi(mu / s) + s phi(mu / s),
//            mu = wz + wx Bx + wy By,  s^2 = wx^2 vxx + 2 wx wy cxy + wy^2 vyy,
// with Phi, phi the standard normal cdf and pdf: A is the exact projected area of the
// (shifted, anisotropic) microfacets seen from w, so for a centred lobe G1 is exactly
// Smith's 1 / (1 + Lambda) for Beckmann, and for any lobe the white furnace (f0 = 1)
// gives integral of f(l, v) lz d omega_l <= 1 (the max() keeps G1 <= 1 where the lobe's
// mean tilts away from w).
//
// Hard inputs (one documented result, the same in the reference and every ISA):
// - NaN or infinite normal texels, and zero-length ones, become the flat normal (0, 0, 1)
//   at build (LeanMap::invalid_texels() counts them), so a NaN cannot spread to the
//   coarser levels.
// - Grazing normals: nz is clamped to kLeanMinNz (the normal keeps its azimuth and unit
//   length), so |B| <= sqrt(1 - kLeanMinNz^2) / kLeanMinNz < 32 and M < 1024 (fp16-safe).
//   A normal with nz < 0 is clamped the same way.
// - A request with non-finite s or t gets the flat base lobe: B = 0, Sigma = s0 I.
// - alpha below kLeanMinRoughness is raised to it; a negative or NaN alpha is an Error.
//
// Storage precision (quantised_copy()): B stored as B / sc in snorm, Mxx, Myy as M / sc^2
// in unorm and Mxy as Mxy / sc^2 in snorm, with bits per channel and sc = slope_scale();
// rounding to nearest gives per-channel errors eB = sc / (2 (2^(bits-1) - 1)),
// eM = sc^2 / (2 (2^bits - 1)), eMxy = sc^2 / (2 (2^(bits-1) - 1)), and the covariance
// error is bounded by
//     |dVar| <= eM + 2 |B| eB + eB^2,   |dCov| <= eMxy + 2 max|B| eB + eB^2
// (lean_variance_error_bound). The base variance 1/s must exceed it (Olano's rule), so the
// largest specular power a storage supports is s_max = 1 / bound (lean_max_specular_power):
// with sc = 1 (the covariance term dominates), 8 bits give bound 1.18e-2, s_max = 84.6
// (alpha >= 0.152); 16 bits give bound 4.58e-5, s_max = 21845 (alpha >= 0.0096). Each
// doubling of sc divides s_max by about 4. Float storage (the default) has no such limit
// beyond float rounding of M - B^2 (relative ~1e-7 of M).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "batchtex/export.h"
#include "batchtex/image.h"
#include "batchtex/isa.h"
#include "batchtex/sampler.h"
#include "batchtex/types.h"

namespace batchtex {

/// Smallest z of a normal (grazing normals are clamped to it; see above).
constexpr float kLeanMinNz = 1.0f / 32.0f;
/// Smallest base roughness alpha (base variance s0 >= kLeanMinRoughness^2 / 2 = 5e-7).
constexpr float kLeanMinRoughness = 1e-3f;
/// Largest |correlation| of the lobe's covariance.
constexpr float kLeanMaxCorrelation = 0.99f;

/// How a normal map's texels encode the normal.
enum class NormalEncoding {
    Auto,    ///< integer files (8-, 16-bit) Unorm, float files Signed
    Unorm,   ///< n = 2 v - 1 (v in [0, 1] as decoded, never sRGB-linearised)
    Signed,  ///< n = v
};

struct BATCHTEX_API LeanOptions {
    float base_roughness = 0.1f;  ///< Beckmann alpha of the base surface
    NormalEncoding encoding = NormalEncoding::Auto;
    /// Negate the y component (OpenGL-style maps whose green points up, i.e. along -t).
    bool flip_y = false;
};

/// Read-only lobe arrays (float[n] each).
struct BATCHTEX_API LeanLobesView {
    const float *bx = nullptr, *by = nullptr, *sxx = nullptr, *syy = nullptr, *sxy = nullptr;
    size_t n = 0;
};

/// A batch of lobes: mean slope (bx, by) and covariance (sxx, syy, sxy), as float[5][n]
/// in one buffer (channel c of lobe i at data[c * n + i]).
struct BATCHTEX_API LeanLobes {
    size_t n = 0;
    std::vector<float> data;
    void resize(size_t count) {
        n = count;
        data.assign(5 * count, 0.0f);
    }
    float* channel(int c) { return data.data() + size_t(c) * n; }
    const float* channel(int c) const { return data.data() + size_t(c) * n; }
    LeanLobesView view() const {
        return {channel(0), channel(1), channel(2), channel(3), channel(4), n};
    }
};

/// Directions as SoA spans (need not be unit length).
struct BATCHTEX_API DirectionsView {
    const float *x = nullptr, *y = nullptr, *z = nullptr;
    size_t n = 0;
};

class BATCHTEX_API LeanMap {
  public:
    LeanMap() = default;
    /// From normals: each texel's first 3 channels are the normal (2 channels: z =
    /// sqrt(max(0, 1 - x^2 - y^2))), decoded as opt.encoding says (Auto = Signed for an
    /// image already in memory). Throws Error for 1-channel images or a bad alpha.
    static LeanMap from_normals(const Image& normals, const LeanOptions& opt = {});
    /// From a normal-map file (any OIIO format, level 0 only; the file's own mips are
    /// averaged normals, not moments, so they are not used). Throws Error naming the file.
    static LeanMap load(const std::string& filename, const LeanOptions& opt = {});

    const MipPyramid& moments() const noexcept { return moments_; }  ///< Bx, By, Mxx, Myy
    const MipPyramid& cross() const noexcept { return cross_; }      ///< Mxy
    float base_roughness() const noexcept { return alpha_; }
    float base_variance() const noexcept { return s0_; }  ///< alpha^2 / 2
    /// Sets alpha (clamped up to kLeanMinRoughness; NaN or < 0 is an Error).
    void set_base_roughness(float alpha);
    /// Texels replaced by the flat normal at build (non-finite or zero length).
    size_t invalid_texels() const noexcept { return invalid_; }
    /// Texels whose nz was clamped to kLeanMinNz.
    size_t clamped_texels() const noexcept { return clamped_; }
    /// The smallest power of two >= max |Bx|, |By| over the map (at least 1): the sc of
    /// quantised storage.
    float slope_scale() const noexcept { return scale_; }
    int width() const noexcept {
        return moments_.nlevels() ? moments_.width() : 0;
    }  ///< 0 when empty
    int height() const noexcept { return moments_.nlevels() ? moments_.height() : 0; }

    /// A copy whose every level's texels are rounded to `bits`-bit storage (8 or 16) as
    /// the header describes (each level rounded on its own, as a file's mips would be).
    LeanMap quantised_copy(int bits) const;

    /// Mean slope and covariance for each request: both pyramids through sample() with
    /// opt (opt.fill is ignored: invalid requests get the flat base lobe), then the lobe
    /// formed and clamped (SIMD on config's ISA). out is resized to req.n.
    void lookup(const TextureOpt& opt, const SampleRequests& req, LeanLobes& out,
                const SampleConfig& config = {}) const;

  private:
    MipPyramid moments_, cross_;
    float alpha_ = 0.1f, s0_ = 0.005f, scale_ = 1.0f;
    size_t invalid_ = 0, clamped_ = 0;
};

/// Forms the lobes in place from filtered moments: channels (Bx, By, Mxx, Myy, Mxy) of
/// `lobes` become (Bx, By, vxx, vyy, cxy) with base variance s0 (the clamps above).
BATCHTEX_API void lean_finish_lobes(LeanLobes& lobes, float s0, Isa isa = Isa::Auto);

/// The lobe of a single normal (unit or not; clamped as the build clamps) with base
/// variance s0: B its slope, Sigma = s0 I. What LEAN gives at level 0.
BATCHTEX_API void lean_lobe_of_normal(float nx, float ny, float nz, float s0,
                                      float out[5]) noexcept;

/// Lobes of single normals in batches (what naive normal-map shading uses: each filtered
/// normal renormalised and shaded as B its slope, Sigma = s0 I). Float arithmetic, so it
/// agrees with lean_lobe_of_normal (double) to float rounding. out is resized to n.
BATCHTEX_API void lean_lobes_from_normals(const DirectionsView& normals, float s0, LeanLobes& out,
                                          Isa isa = Isa::Auto);

/// D(h) for each lobe and half vector (the NDF above). d has lobes.n floats; h.n must
/// equal lobes.n. isa: Auto = active_isa(), Scalar = the reference.
BATCHTEX_API void lean_ndf(const LeanLobesView& lobes, const DirectionsView& h, float* d,
                           Isa isa = Isa::Auto);

/// The BRDF's masking-shadowing term (see above).
enum class LeanMasking { Smith, VCavity };

struct BATCHTEX_API LeanBrdf {
    float f0 = 0.04f;  ///< Schlick reflectance at normal incidence, in [0, 1]
    LeanMasking masking = LeanMasking::Smith;
};

BATCHTEX_API const char* lean_masking_name(LeanMasking m) noexcept;    ///< "smith", "vcavity"
BATCHTEX_API LeanMasking parse_lean_masking(const std::string& name);  ///< throws Error naming it

/// f(l, v) for each lobe and pair of directions (the BRDF above).
BATCHTEX_API void lean_brdf(const LeanLobesView& lobes, const DirectionsView& l,
                            const DirectionsView& v, const LeanBrdf& brdf, float* f,
                            Isa isa = Isa::Auto);

/// A(w) of each lobe for direction w: the projected area of its microfacets (see above).
BATCHTEX_API void lean_projected_area(const LeanLobesView& lobes, const DirectionsView& w, float* a,
                                      Isa isa = Isa::Auto);

/// The covariance error bound of `bits`-bit storage for slopes |B| <= max_slope with
/// scale sc (see the header comment), and the largest specular power it supports.
BATCHTEX_API double lean_variance_error_bound(int bits, double sc, double max_slope);
BATCHTEX_API double lean_max_specular_power(int bits, double sc = 1.0);

/// Loads a normal-map file (level 0, never sRGB-linearised) and decodes it: Auto takes
/// Unorm for integer files and Signed for float ones. Throws Error naming the file.
BATCHTEX_API Image load_normal_map(const std::string& filename,
                                   NormalEncoding encoding = NormalEncoding::Auto,
                                   bool flip_y = false);

/// Decodes a loaded normal-map image by encoding: Unorm maps 2v - 1; Signed keeps v.
/// (Exposed so callers can build naive filtered-normal textures from the same decode.)
BATCHTEX_API Image decode_normals(const Image& raw, NormalEncoding encoding, bool flip_y);

}  // namespace batchtex
