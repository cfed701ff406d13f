// batchtex: the supersampled Gaussian "truth" every filter is measured against.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "batchtex/image.h"

#include "report/scene.h"

namespace batchtex {

/// Each pixel of the truth is the Gaussian-weighted mean of `samples` subsamples of the
/// base level (bilinear reconstruction, the scene's wrap) at the exact mapping of points
/// jittered over the disc of radius `radius` pixels around the pixel centre: stratified
/// on a grid, mapped to the disc with Shirley and Chiu's concentric map, weighted by
/// exp(-d^2 / (2 sigma^2)). Deterministic for a seed, whatever the thread count.
struct TruthOptions {
    int samples = 512;
    double sigma = 0.5;   ///< pixels; matches the pixel filter ewa and aniso aim at
    double radius = 1.5;  ///< pixels (3 sigma: 1.1% of the Gaussian's mass is cut)
    uint64_t seed = 1;
    Wrap swrap = Wrap::Periodic, twrap = Wrap::Periodic;
    int threads = 0;
    bool progress = false;  ///< a progress bar on stderr
};

Image render_truth(const SceneMapping& scene, const MipPyramid& tex, const TruthOptions& opt);
/// The truth of a shaded texture: `shade` applied to each channel of every subsample's
/// texel value before the pixel filter (points that miss keep the background unshaded).
Image render_truth(const SceneMapping& scene, const MipPyramid& tex, const TruthOptions& opt,
                   const std::function<float(float)>& shade);

/// A cache key for a truth (scene key plus options).
std::string truth_key(const std::string& scene_key, const TruthOptions& opt);

}  // namespace batchtex
