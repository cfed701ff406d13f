// batchtex: what the LEAN and LEADR scenes share: a shiny ground plane under a directional
// light, methods timed per pixel and a supersampled truth (see lean_scene.h, leadr_scene.h).
#pragma once

#include <cstdint>

#include "batchtex/sampler.h"

#include "report/scene.h"

namespace batchtex {

struct LobeSceneParams {
    GroundPlane::Params plane;  ///< texture_size is set to the map's width
    float base_roughness = 0.05f;
    float f0 = 0.9f;                         ///< a shiny metal
    double light_dir[3] = {0.0, 0.25, 1.0};  ///< world, toward the light (normalised)
    float irradiance = 0.25f;
    TextureOpt opt = [] {
        TextureOpt o;
        o.filter = Filter::EWA;
        return o;
    }();
    SampleConfig config = [] {
        SampleConfig c;
        c.threads = 1;
        return c;
    }();
    int repeat = 3;
    int samples = 256;  ///< truth subsamples per pixel
    uint64_t seed = 1;
    int truth_threads = 0;  ///< 0 = all cores
    bool progress = false;
};

}  // namespace batchtex
