// The environment-sampling kernels of each SIMD ISA (src/kernels/env_isa.cpp): lat-long
// and cube maps, alias and cdf method. Each runs the samples [begin, end) of a call.
#pragma once

#include <cstddef>

#include "batchtex/env_sampling.h"

#include "base/env_tables.h"

namespace batchtex::detail {

/// Cube lookups' slots (EnvKernels::cube_slots): three per request, slot k of request i at
/// k stride + i: its face (kNoFace where not blended), weight, and coordinates s, t, dsdx,
/// dtdx, dsdy, dtdy on the padded face.
struct CubeSlots {
    int32_t* face = nullptr;
    float* w = nullptr;
    float* c[6] = {};
    size_t stride = 0;
};

struct EnvKernels {
    void (*sample)(const EnvTables& t, const EnvSampleInput& in, const EnvSampleOutput& out,
                   size_t begin, size_t end) noexcept;
    void (*pdf)(const EnvTables& t, const float* dx, const float* dy, const float* dz, float* pdf,
                size_t begin, size_t end) noexcept;
    /// Vector trig for the tests: sin and cos of x in [-pi, pi], atan2(y, x).
    void (*sincos)(const float* x, float* s, float* c, size_t n) noexcept;
    void (*atan2)(const float* y, const float* x, float* r, size_t n) noexcept;
    int width;
    /// The cdf method (sample: the alias method); both take either layout.
    void (*sample_cdf)(const EnvTables& t, const EnvSampleInput& in, const EnvSampleOutput& out,
                       size_t begin, size_t end) noexcept;
    /// Direction lookups, requests [begin, end): the lat-long coordinates
    /// (env::latlong_footprint: s, t, dsdx, dtdx, dsdy, dtdy into out[0..5] at the request's
    /// index), and the cube slots (env::cube_blend_faces and cube_footprint_on; s and t times
    /// scale plus off, the derivatives times scale, for the padded faces).
    void (*latlong_coords)(const EnvRequests& req, bool isotropic, float* const out[6],
                           size_t begin, size_t end) noexcept;
    void (*cube_slots)(const EnvRequests& req, float scale, float off, const CubeSlots& out,
                       size_t begin, size_t end) noexcept;
    static constexpr int kNoFace = 6;
};

}  // namespace batchtex::detail
