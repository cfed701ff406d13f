// Helpers of the environment-map tests: smooth synthetic environments and lookups.
#pragma once

#include <array>
#include <cmath>
#include <functional>
#include <vector>

#include "batchtex/batchtex.h"

#include "base/tangent_frame.h"
#include "test_util.h"

namespace batchtex::test {

using EnvFn = std::function<void(const double d[3], float* rgb)>;

/// A smooth 3-channel environment of unit directions: a gradient sky with a soft lobe
/// (values in about [0.2, 2.3]; the lobe is a few tens of degrees wide).
inline void smooth_env(const double d[3], float* rgb) {
    const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const double x = d[0] / len, y = d[1] / len, z = d[2] / len;
    const double lobe = std::exp(6 * (0.6 * x + 0.48 * y + 0.64 * z - 1));
    rgb[0] = float(1 + 0.5 * x + 0.2 * y * z + lobe);
    rgb[1] = float(0.8 + 0.3 * y + 0.2 * x * x + 0.5 * lobe);
    rgb[2] = float(0.6 - 0.3 * z + 0.2 * y + 0.25 * lobe);
}

/// Texel-centre samples of fn as a lat-long map and as a cube map.
inline EnvMap latlong_of(int w, int h, const EnvFn& fn) {
    Image img(w, h, 3);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            double d[3];
            latlong_to_direction((i + 0.5) / w, (j + 0.5) / h, d);
            fn(d, img.texel(i, j));
        }
    return EnvMap::from_latlong(img);
}

inline std::array<Image, 6> cube_faces_of(int n, const EnvFn& fn, int nc = 3) {
    std::array<Image, 6> faces;
    for (int f = 0; f < 6; ++f) {
        faces[f] = Image(n, n, nc);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                double d[3];
                cube_to_direction(f, (i + 0.5) / n, (j + 0.5) / n, d);
                float v[4] = {0, 0, 0, 0};
                fn(d, v);
                std::copy_n(v, nc, faces[f].texel(i, j));
            }
    }
    return faces;
}

/// Six white-noise faces of n x n texels, face f from seed + f (so a swapped, flipped or
/// turned face shows).
inline std::array<Image, 6> random_faces(int n, int nc, uint64_t seed) {
    std::array<Image, 6> faces;
    for (int f = 0; f < 6; ++f) faces[f] = random_image(n, n, nc, seed + uint64_t(f));
    return faces;
}

inline EnvMap cube_of(int n, const EnvFn& fn) {
    return EnvMap::from_cube(cube_faces_of(n, fn));
}

/// A uniformly distributed random unit direction.
inline void random_direction(Rng& rng, double d[3]) {
    const double z = rng.uniform(-1, 1), phi = rng.uniform(0, 2 * kPi);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    d[0] = r * std::cos(phi);
    d[1] = r * std::sin(phi);
    d[2] = z;
}

/// A batch of direction requests stored in SoA vectors.
struct DirBatch : EnvRequestArrays {
    /// d with two random differentials perpendicular to it of length about `size`
    /// (radians), anisotropy up to `aniso`.
    void add_random(Rng& rng, const double d[3], double size, double aniso) {
        double a[3], b[3];
        base::tangent_frame(d, a, b);
        const double ang = rng.uniform(0, 2 * kPi), major = size,
                     minor = size / rng.uniform(1, aniso);
        double dx[3], dy[3];
        for (int k = 0; k < 3; ++k) {
            dx[k] = major * (std::cos(ang) * a[k] + std::sin(ang) * b[k]);
            dy[k] = minor * (-std::sin(ang) * a[k] + std::cos(ang) * b[k]);
        }
        add(d, dx, dy);
    }
    /// n uniformly random directions, each with add_random's differentials.
    void add_random_directions(Rng& rng, int n, double size, double aniso) {
        for (int i = 0; i < n; ++i) {
            double d[3];
            random_direction(rng, d);
            add_random(rng, d, size, aniso);
        }
    }
    EnvRequests requests() const { return view(); }
};

/// lookup() of a batch with the active ISA; float[nc][n].
inline std::vector<float> env_lookup(const EnvMap& m, const TextureOpt& opt, const DirBatch& b,
                                     int nc = 3) {
    std::vector<float> out(size_t(nc) * b.size());
    m.lookup(opt, b.requests(), nc, out.data(), SampleConfig{1, active_isa()});
    return out;
}

inline TextureOpt opt_of(Filter f) {
    TextureOpt o;
    o.filter = f;
    return o;
}

constexpr Filter kEnvFilters[] = {Filter::Bilinear, Filter::Trilinear, Filter::Aniso, Filter::EWA};

}  // namespace batchtex::test
