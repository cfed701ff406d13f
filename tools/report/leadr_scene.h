// batchtex: the LEADR scene: a shiny ground plane displaced by a height map, receding to
// the horizon under a directional light, shaded four ways (naive filtered normals, LEAN,
// LEAN with Smith masking, LEADR) and as a supersampled, ray-traced truth, with the error
// and time of each, overall and split by distance and by view angle (batchtex leadr).
//
// Geometry (every method and the truth alike). The surface is z = k (H - mean H) over the
// plane (leadr.h's units: texel widths), H bilinear between texel centres, periodic; the
// map must be square. Each pixel's ray, and each truth subsample's, is traced against that
// height field (hierarchical march over 8x8-texel blocks, then bisection): the hit point
// (with parallax) is where the methods look the maps up, with the flat plane's
// derivatives, and where the view vector v starts.
// Shading: radiance toward the camera from a light of irradiance E from direction l
// (tangent frame x = +s, y = +t, z = up; world (X, Y, Z) of GroundPlane maps to (X, Z, Y)):
//   naive:      the slope normals (LeadrMap::slope_normals) through sample() with the
//               filter, renormalised, as a single-normal lobe (B its slope, s0 I), shaded
//               with leadr_radiance.
//   lean:       LeanMap of the same normals, lean_brdf with V-cavity G (LEAN's scene
//               default), L = E lz f.
//   lean_smith: the same lobes, lean_brdf with LEAN's Smith G.
//   leadr:      LeadrMap::lookup, leadr_radiance (p.masking), L = E (l . n_p) f.
//   truth:      per pixel `samples` stratified subsamples (the 0.5 px Gaussian of
//               tools/report/truth.cpp), each traced to its hit on the height field, shaded
//               there with the bilinear level-0 slope's lobe (base roughness only) by the
//               scalar leadr_radiance, times a shadow ray toward the light traced against
//               the same height field: masking and shadowing by the displacement itself.
// ns_per_sample times each method's per-pixel shading (lookups, lobe and BRDF; hit points
// and view vectors precomputed, as a renderer's geometry stage gives them), median of
// `repeat` runs as the LEAN scene times them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "batchtex/image.h"
#include "batchtex/leadr.h"
#include "batchtex/sampler.h"

#include "report/lobe_scene.h"
#include "report/scene.h"

namespace batchtex {

struct LeadrSceneParams : LobeSceneParams {
    float height_scale = 1.0f;  ///< k (the built-in map is already in texel widths)
    HeightWrap wrap = HeightWrap::Periodic;
    LeadrMasking masking = LeadrMasking::HeightCorrelated;
    /// Light by this environment instead of the directional light (not owned; null: the
    /// light). Methods naive and leadr only, through leadr_env_radiance with env_samples
    /// lobe samples per pixel; the truth samples one facet of the base lobe per subsample
    /// and traces a shadow ray along its reflection. Radiance is the mean of R, G, B.
    const EnvMap* env = nullptr;
    int env_samples = 16;
    /// Render the truth again with seed + 1 to measure its own noise (twice the cost).
    bool truth_noise = false;
};

/// One band of the error split: pixels whose key (footprint major axis in texels, or view
/// angle from the normal in degrees) lies in [lo, hi).
struct LeadrBand {
    std::string split;  ///< "distance" or "view_angle"
    double lo = 0, hi = 0;
    size_t pixels = 0;
    std::vector<double> rmse;  ///< per method, in LeadrSceneResult::methods order
    std::vector<double> mean;  ///< per method: mean radiance over the band (bias check)
    double truth_mean = 0;
    double truth_noise = -1;  ///< the truth's own RMSE noise (-1 unless measured)
};

struct LeadrSceneResult {
    std::vector<std::string> methods;   ///< naive, lean, lean_smith, leadr
    std::vector<Image> images, errors;  ///< radiance and |method - truth|, 3 equal channels
    std::vector<double> ns, rmse;       ///< per method: per shaded pixel; over them
    Image truth;
    std::vector<LeadrBand> bands;
    size_t pixels = 0;
    double mean_truth = 0;    ///< mean radiance of the truth over the shaded pixels
    double truth_noise = -1;  ///< the truth's own RMSE noise (-1 unless measured)
};

/// Renders the scene for a height map (channel 0; square).
LeadrSceneResult render_leadr_scene(const Image& heights, const LeadrSceneParams& p);

/// The built-in height map, in texel widths (height scale 1): sums of sines (ridges along s
/// plus 48 random waves of wavelengths 8 to 32 texels, so the slopes are nearly Gaussian, rms
/// slope 0.42, larger along s), 1 channel, size x size, periodic.
Image procedural_height_map(int size, uint64_t seed = 1);

}  // namespace batchtex
