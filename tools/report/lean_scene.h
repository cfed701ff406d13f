// batchtex: the LEAN scene: a shiny, bumpy ground plane receding to the horizon under a
// directional light, rendered with naive filtered normals, with LEAN, and as a supersampled
// truth, with the error and time of each (batchtex lean; a scene for batchtex report).
//
// Shading (every method the same BRDF, lean.h's f(l, v): Schlick f0, p.masking): radiance
// L = E f(l, v) lz for a light of irradiance E from direction l (tangent frame x = +s,
// y = +t, z = up; world (X, Y, Z) of GroundPlane maps to (X, Z, Y)), viewed from the
// camera (v from the exact point of the pixel centre). Points that miss the plane are 0.
//   naive: the normal map (cleaned unit normals, 3 channels) through sample() with the
//          filter, renormalised, shaded as a single normal: B its slope, Sigma = s0 I.
//   lean:  LeanMap::lookup() with the same filter and the lobe it returns.
//   truth: per pixel, `samples` stratified points over the disc of radius 1.5 px,
//          Gaussian weights (sigma 0.5 px: tools/report/truth.cpp's pixel filter), each
//          shaded with the base-level normal (bilinear on level 0, renormalised) at the
//          exact scene mapping, with its own view vector; TBB over rows, deterministic for
//          a seed whatever the thread count.
// ns_per_sample times the whole per-pixel work of a method (texture lookups, lobe and
// BRDF; view vectors precomputed), median of `repeat` runs on config's threads and ISA:
// the calling thread's CPU time with config.threads = 1 (the default; robust to other load
// on a shared machine), wall time otherwise.
#pragma once

#include <cstdint>

#include "batchtex/image.h"
#include "batchtex/lean.h"
#include "batchtex/sampler.h"

#include "report/lobe_scene.h"
#include "report/scene.h"

namespace batchtex {

struct LeanSceneParams : LobeSceneParams {
    /// VCavity: f linear in D, so the truth's per-normal shadings mix as LEAN's NDF does.
    LeanMasking masking = LeanMasking::VCavity;
};

struct LeanSceneResult {
    Image naive, lean, truth;              ///< radiance, 3 equal channels
    Image naive_error, lean_error;         ///< |method - truth|
    double naive_ns = 0, lean_ns = 0;      ///< per textured pixel
    double naive_rmse = 0, lean_rmse = 0;  ///< over the textured pixels
    size_t pixels = 0;
};

/// Renders the scene for a normal map (decoded, Signed: see decode_normals).
LeanSceneResult render_lean_scene(const Image& normals, const LeanSceneParams& p);

/// The built-in bump map: a periodic heightfield of sums of sines (ridges along s plus
/// random waves, wavelengths 8 to 32 texels, rms slope about 0.4), as unit normals
/// (3 channels, Signed), size x size.
Image procedural_bump_normals(int size, uint64_t seed = 1);

}  // namespace batchtex
