// The environment workloads of the env and env_lookup benchmarks and of batchtex_env_once:
// the sampling benchmarks' maps, and the lookup workload (65536 random directions with
// footprints of about one lat-long texel, on a 1024x512 RGB lat-long map of white noise and
// its 256-texel cube, and the same lookups as lat-long texture requests).
#pragma once

#include <vector>

#include "batchtex/batchtex.h"

namespace batchtex::bench {

/// The sampling benchmarks' map by size: width > 0 the built-in sky at width x width / 2;
/// width < 0 that sky at 4 |width| x 2 |width| resampled to a cube of |width| texels a
/// face (bilinear).
EnvMap env_bench_map(int width);

/// The sampling benchmarks' uniforms for a map of env_bench_map(width): n independent
/// random words in each of u[0..3].
void env_bench_words(int width, size_t n, std::vector<uint32_t> (&u)[4]);

struct EnvWorkload {
    static constexpr size_t kN = 1 << 16;
    EnvMap ll, cube;
    EnvRequestArrays dirs{kN};  // directions and differentials
    // The same lookups as lat-long texture requests: the footprints EnvMap::lookup makes
    // (env_footprint.h, exact in double), for the isotropic filters (s-derivatives times
    // sin theta) and for aniso and ewa.
    std::vector<float> st[6], st_iso[6];
    EnvRequests req() const { return dirs.view(); }
    /// The texture requests of filter f (the isotropic ones' or aniso's and ewa's).
    SampleRequests texture_requests(Filter f) const;
};

/// Built once, on first use.
const EnvWorkload& env_lookup_workload();

/// The options sample() takes on the lat-long map for the texture requests (the wrap modes
/// EnvMap::lookup sets).
TextureOpt env_texture_opt(Filter f);

}  // namespace batchtex::bench
