// batchtex: LEADR mapping (Dupuy, Heitz, Iehl, Poulin, Neyret and Ostromoukhov, "Linear
// Efficient Antialiased Displacement and Reflectance Mapping", TOG 32(6), 2013): a
// displacement (height) map whose unresolved bumps filter into an anisotropic rough
// material with Smith masking-shadowing, so a displaced surface seen from afar, including
// at grazing angles, shades as the bumps it hides would.
//
// Surface. The displaced surface is z = k H(x, y) over the geometric plane, H the map's
// channel 0, k = height_scale, x and y in texel steps (x along +s, y along +t: the map's
// texels are taken square on the surface), z along the geometric normal. Its slopes use
// LEAN's sign (lean.h): B = -grad(k H), the normal (Bx, By, 1) / sqrt(1 + |B|^2).
//
// Storage. The build takes B at each texel centre by central differences,
//     Bx = -k (H[x+1, y] - H[x-1, y]) / 2,   By = -k (H[x, y+1] - H[x, y-1]) / 2,
// periodic across the border (HeightWrap::Periodic) or one-sided there (Clamp: the first
// and last texel of a row or column difference with their one neighbour), and stores
// (Bx, By, Bx^2, By^2) and Bx By in two MipPyramids exactly as LeanMap does. Every filter
// of sample() applies to them unchanged (a filter is a weighted mean, and the moments of a
// mixture are the weighted means of the moments). Filtering slopes over the geometric
// plane weights them by projected area, which is the slope distribution P22 microfacet
// theory needs.
//
// Lobe. lookup() returns LEAN's lobe (lean.h: mean slope B, covariance Sigma of the
// filtered slopes plus the base Beckmann variance s0 = alpha^2 / 2, the same clamps), so
// every LEAN evaluator (lean_ndf, lean_projected_area) applies. The NDF D(h) is LEAN's
// Gaussian slope NDF, normalised over the geometric plane: integral of D(h) hz d omega = 1.
//
// Masking-shadowing (Smith, for the Gaussian slope distribution, with the direction
// projected on the anisotropic covariance). For a unit w:
//     mu(w) = wz + wx Bx + wy By          (signed projected area of the mean plane)
//     A(w)  = mu Phi(mu / s) + s phi(mu / s),  s^2 = w^T Sigma w   (lean_projected_area:
//             the one-sided projected area of the microfacets facing w; A >= mu)
//     Lambda(w) = A(w) / mu(w) - 1 >= 0,    G1(w) = 1 / (1 + Lambda(w)) = mu / A
// which is Smith's Lambda of the distribution re-centred on its mean plane (LEADR's
// shear). G2(l, v) = 1 / (1 + Lambda(l) + Lambda(v)) (LeadrMasking::HeightCorrelated, the
// default) or G1(l) G1(v) (Separable); both are in [0, 1] and symmetric in l, v. G2 = 0
// unless lz, vz > 0 (the surface is a height field over z) and mu(l), mu(v) > 0.
//
// BRDF, with respect to the mean normal n_p (so reciprocal: f(l, v) = f(v, l)):
//     f(l, v) = F(v.h) D(h) G2(l, v) sqrt(1 + |B|^2) / (4 mu(l) mu(v)),  h = (l + v) / |l + v|
//     F(c) = f0 + (1 - f0) (1 - c)^5                                     (Schlick)
// and the radiance a light of irradiance E from l reflects toward v is E f (l . n_p):
//     L / E = F(v.h) D(h) G2(l, v) / (4 mu(v))                            (leadr_radiance)
// For a lobe centred on the geometric normal (B = 0) this is the usual Smith microfacet
// BRDF F D G2 / (4 lz vz). For a tilted lobe it normalises by the visible mean plane, not
// by the geometric one: in the separable form L / E = F D G1(l) / (4 A(v)), the average
// over the facets v sees. (LEAN's lean_brdf with Smith divides by max(A, wz) instead,
// which differs for tilted lobes; with VCavity it has no masking from the lobe at all.)
//
// Hard inputs (one documented result, the same in the reference and every ISA):
// - A non-finite height (NaN, Inf) makes every slope difference it takes part in 0; the
//   texels whose slope used one are counted by invalid_texels(). No NaN reaches the maps.
// - A slope longer than kLeadrMaxSlope (a huge k or a cliff) is shortened to it keeping its
//   direction (clamped_texels() counts them), so M < 1024 as in LEAN.
// - 1 x 1 maps, and the x slopes of a 1-wide map (the y slopes of a 1-high one), are 0:
//   the lobe is the base lobe. height_scale 0 gives the flat base lobe everywhere.
// - height_scale NaN or infinite, alpha NaN or < 0, an empty image: Error naming it.
// - A request with non-finite s or t gets the flat base lobe (as LeanMap::lookup).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "batchtex/envmap.h"
#include "batchtex/export.h"
#include "batchtex/image.h"
#include "batchtex/isa.h"
#include "batchtex/lean.h"
#include "batchtex/sampler.h"
#include "batchtex/types.h"

namespace batchtex {

/// Longest slope |B| the build keeps (see above).
constexpr float kLeadrMaxSlope = 32.0f;

/// How the build differences heights at the map's border.
enum class HeightWrap {
    Periodic,  ///< the map tiles: central differences wrap around
    Clamp,     ///< one-sided differences at the border
};

struct BATCHTEX_API LeadrOptions {
    float height_scale = 1.0f;    ///< k: height in texel widths per unit of the map's value
    float base_roughness = 0.1f;  ///< Beckmann alpha of the base surface
    HeightWrap wrap = HeightWrap::Periodic;
};

class BATCHTEX_API LeadrMap {
  public:
    LeadrMap() = default;
    /// From a height map (channel 0 of `heights`). Throws Error for an empty image, a
    /// non-finite height scale or a bad alpha.
    static LeadrMap from_heights(const Image& heights, const LeadrOptions& opt = {});
    /// From a height-map file (any OIIO format, level 0, channel 0, values as decoded:
    /// 8/16-bit files in [0, 1], never sRGB-linearised). Throws Error naming the file.
    static LeadrMap load(const std::string& filename, const LeadrOptions& opt = {});

    const MipPyramid& moments() const noexcept { return moments_; }  ///< Bx, By, Mxx, Myy
    const MipPyramid& cross() const noexcept { return cross_; }      ///< Mxy
    float height_scale() const noexcept { return scale_; }
    float base_roughness() const noexcept { return alpha_; }
    float base_variance() const noexcept { return s0_; }  ///< alpha^2 / 2
    /// Sets alpha (clamped up to kLeanMinRoughness; NaN or < 0 is an Error).
    void set_base_roughness(float alpha);
    /// Texels whose slope used a non-finite height (that difference taken as 0).
    size_t invalid_texels() const noexcept { return invalid_; }
    /// Texels whose slope was shortened to kLeadrMaxSlope.
    size_t clamped_texels() const noexcept { return clamped_; }
    int width() const noexcept { return moments_.nlevels() ? moments_.width() : 0; }
    int height() const noexcept { return moments_.nlevels() ? moments_.height() : 0; }

    /// The unit normals (Bx, By, 1) / sqrt(1 + |B|^2) of the level-0 slopes (3 channels,
    /// Signed): the normal map of the same surface, for LeanMap or naive shading.
    Image slope_normals() const;

    /// Mean slope and covariance for each request, as LeanMap::lookup (both pyramids
    /// through sample() with opt, opt.fill ignored, then the lobe formed and clamped on
    /// config's ISA). out is resized to req.n.
    void lookup(const TextureOpt& opt, const SampleRequests& req, LeanLobes& out,
                const SampleConfig& config = {}) const;

  private:
    MipPyramid moments_, cross_;
    float scale_ = 1.0f, alpha_ = 0.1f, s0_ = 0.005f;
    size_t invalid_ = 0, clamped_ = 0;
};

/// The masking-shadowing term G2 (see above).
enum class LeadrMasking { HeightCorrelated, Separable };
BATCHTEX_API const char* leadr_masking_name(
    LeadrMasking m) noexcept;  ///< "correlated", "separable"
BATCHTEX_API LeadrMasking parse_leadr_masking(const std::string& name);  ///< throws Error naming it

struct BATCHTEX_API LeadrBrdf {
    float f0 = 0.04f;  ///< Schlick reflectance at normal incidence, in [0, 1]
    LeadrMasking masking = LeadrMasking::HeightCorrelated;
};

/// D(h) for each lobe and half vector: LEAN's NDF (lean_ndf), named here for LEADR users.
inline void leadr_ndf(const LeanLobesView& lobes, const DirectionsView& h, float* d,
                      Isa isa = Isa::Auto) {
    lean_ndf(lobes, h, d, isa);
}

/// G2(l, v) for each lobe and pair of directions (need not be unit length). isa: Auto =
/// active_isa(), Scalar = the reference.
BATCHTEX_API void leadr_masking(const LeanLobesView& lobes, const DirectionsView& l,
                                const DirectionsView& v, LeadrMasking masking, float* g,
                                Isa isa = Isa::Auto);

/// f(l, v) with respect to each lobe's mean normal (the BRDF above).
BATCHTEX_API void leadr_brdf(const LeanLobesView& lobes, const DirectionsView& l,
                             const DirectionsView& v, const LeadrBrdf& brdf, float* f,
                             Isa isa = Isa::Auto);

/// L / E = f(l, v) (l . n_p): the radiance toward v per unit irradiance of a light from l.
BATCHTEX_API void leadr_radiance(const LeanLobesView& lobes, const DirectionsView& l,
                                 const DirectionsView& v, const LeadrBrdf& brdf, float* r,
                                 Isa isa = Isa::Auto);

/// Shading under an environment map (leadr_env_radiance): filtered importance sampling of
/// the lobe (Krivanek and Colbert 2008). Per request, `samples` slopes are drawn from the
/// lobe's Gaussian N(B, Sigma) (Box-Muller on jittered strata of the unit square, so radius
/// and angle are stratified; microfacet normals m with pdf D(m) mz), each reflects v
/// into l = 2 (v.m) m - v (pdf p(l) = D(m) mz / (4 |v.m|)), and
///     L(v) = 1/N sum Lenv(l) r(l, v) / p(l),   r = leadr_radiance,
/// with Lenv looked up by EnvMap::lookup (env_opt's filter) over a footprint of solid angle
/// 1 / (N p(l)) around l: the differentials are two vectors perpendicular to l of length
/// sqrt(1 / (N p(l))), so a few samples of a wide lobe read a blurred environment instead
/// of noise, and a narrow lobe reads it sharp. Samples with lz <= 0 or below the mean plane
/// give 0 (the surface hides the lower hemisphere; no interreflection). The random numbers
/// of request i depend only on seed and i, so results do not depend on batching, threads
/// or ISA beyond the kernels' own tolerances.
struct BATCHTEX_API LeadrEnvOptions {
    LeadrBrdf brdf;
    int samples = 16;  ///< lobe samples per request (>= 1)
    uint64_t seed = 1;
    TextureOpt env_opt = [] {
        TextureOpt o;
        o.filter = Filter::EWA;
        return o;
    }();
    /// World directions (the environment's frame) of the tangent frame's x, y and z axes;
    /// the default is the ground plane's: x -> +X, y -> +Z, z (the normal) -> +Y.
    float frame[3][3] = {{1, 0, 0}, {0, 0, 1}, {0, 1, 0}};
};

/// L(v) under env for each lobe and view v (tangent frame; need not be unit length):
/// rgb is float[3][n] (a 1- or 2-channel map gives grey). config: threads over chunks of
/// requests, and the ISA of the BRDF kernels and env lookups. Throws Error for samples < 1,
/// an empty map, or mismatched arrays.
BATCHTEX_API void leadr_env_radiance(const LeanLobesView& lobes, const DirectionsView& v,
                                     const EnvMap& env, const LeadrEnvOptions& options, float* rgb,
                                     const SampleConfig& config = {});

/// Loads a height-map file's channel 0 (level 0, never sRGB-linearised) as a 1-channel
/// image. Throws Error naming the file.
BATCHTEX_API Image load_height_map(const std::string& filename);

}  // namespace batchtex
