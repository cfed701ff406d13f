// Footprints of direction lookups: a direction and its two differentials to map
// coordinates and their derivatives, through the exact Jacobian of each mapping (double).
// The scalar reference of the kernels' mapping (env-inl.h) and the Scalar code path.
#pragma once

#include <algorithm>
#include <cmath>

#include "batchtex/direction.h"

#include "base/env_lookup_limits.h"

namespace batchtex::env {

/// Map coordinates and the four derivatives of one lookup.
struct MapCoord {
    double s, t, dsdx, dtdx, dsdy, dtdy;
};

/// Lat-long: s = atan2(x, -z) / 2pi, t = atan2(rho, y) / pi with rho = hypot(x, z):
///   ds = (x dz - z dx) / (2 pi rho^2),
///   dt = (y (x dx + z dz) / rho - rho dy) / (pi |d|^2).
/// isotropic: the s-derivatives are multiplied by sin(theta) (the azimuth's metric), so
/// an isotropic filter's level of detail follows the footprint's size on the sphere, not
/// its 1/sin(theta) stretch toward the poles (see EnvMap::lookup).
inline MapCoord latlong_footprint(const double d[3], const double ddx[3], const double ddy[3],
                                  bool isotropic = false) noexcept {
    MapCoord c;
    const double rho2 = d[0] * d[0] + d[2] * d[2], rho = std::sqrt(rho2);
    const double len2 = rho2 + d[1] * d[1];
    // direction_to_latlong in double (float's hypot rounds at the ends of the range: a
    // direction of three equal denormal or three FLT_MAX components lost 4 degrees).
    double s, t;
    direction_to_latlong(d[0], d[1], d[2], s, t);
    c.s = s;
    c.t = t;
    auto clamp_ds = [](double v) { return std::clamp(v, -kMaxLatlongDs, kMaxLatlongDs); };
    if (rho <= kPoleAxis * std::sqrt(len2)) {
        // On the pole axis: azimuth is undefined; the footprint covers every azimuth near
        // the pole, and its polar extent is the differential's length off the axis.
        auto polar = [&](const double* v) {
            return std::hypot(v[0], v[2]) / (kPi * std::sqrt(len2));
        };
        const double px = polar(ddx), py = polar(ddy);
        c.dsdx = px > 0 && !isotropic ? kMaxLatlongDs : 0;
        c.dsdy = 0;
        c.dtdx = px;
        c.dtdy = py;
        return c;
    }
    const double metric = isotropic ? rho / std::sqrt(len2) : 1.0;  // sin(theta)
    auto ds = [&](const double* v) {
        return clamp_ds(metric * (d[0] * v[2] - d[2] * v[0]) / (2 * kPi * rho2));
    };
    auto dt = [&](const double* v) {
        return (d[1] * (d[0] * v[0] + d[2] * v[2]) / rho - rho * v[1]) / (kPi * len2);
    };
    c.dsdx = ds(ddx);
    c.dtdx = dt(ddx);
    c.dsdy = ds(ddy);
    c.dtdy = dt(ddy);
    return c;
}

/// Cube: (s, t) = (sc / m + 1) / 2, (tc / m + 1) / 2 on a given face, with m = ma as
/// signed for that face (the direction must be in the face's open half space, m > 0; off
/// the face the coordinates continue on its plane), and
///   ds = (dsc m - sc dm) / (2 m^2), dt likewise.
inline void cube_footprint_on(int face, const double d[3], const double ddx[3], const double ddy[3],
                              MapCoord& c) noexcept {
    // (sc, tc, ma) as linear functions of the direction: index and sign per face.
    static constexpr int kAxis[6][3] = {{2, 1, 0}, {2, 1, 0}, {0, 2, 1},
                                        {0, 2, 1}, {0, 1, 2}, {0, 1, 2}};
    static constexpr double kSign[6][3] = {{-1, -1, 1}, {1, -1, -1}, {1, 1, 1},
                                           {1, -1, -1}, {1, -1, 1},  {-1, -1, -1}};
    const int* ax = kAxis[face];
    const double* sg = kSign[face];
    const double sc = sg[0] * d[ax[0]], tc = sg[1] * d[ax[1]], m = sg[2] * d[ax[2]];
    const double inv = 0.5 / m;  // direction_to_cube's arithmetic
    c.s = sc * inv + 0.5;
    c.t = tc * inv + 0.5;
    auto deriv = [&](const double* v, double& dsv, double& dtv) {
        const double dsc = sg[0] * v[ax[0]], dtc = sg[1] * v[ax[1]], dm = sg[2] * v[ax[2]];
        dsv = (dsc * m - sc * dm) / (2 * m * m);
        dtv = (dtc * m - tc * dm) / (2 * m * m);
    };
    deriv(ddx, c.dsdx, c.dtdx);
    deriv(ddy, c.dsdy, c.dtdy);
}

/// The direction's own face (direction.h's tie rule) and its footprint there.
inline int cube_footprint(const double d[3], const double ddx[3], const double ddy[3],
                          MapCoord& c) noexcept {
    const int face = cube_face(d[0], d[1], d[2]);
    cube_footprint_on(face, d, ddx, ddy, c);
    return face;
}

/// The faces a cube lookup blends and their weights (not normalised), primary first:
/// the faces of the direction's (up to) three half spaces whose axis component
/// m_f = |d_f| / |d| is within delta = min(kMaxCubeBlend, kCubeBlendReach * radius) of the
/// largest, weighted by smoothstep(1 - (m_max - m_f) / delta). The weights are continuous
/// in the direction and equal on a cube edge, so the blended result has no seam whatever
/// the footprint. Returns the count (1 when the footprint is zero or invalid).
inline int cube_blend_faces(const double d[3], const double ddx[3], const double ddy[3],
                            int faces[3], double w[3]) noexcept {
    const int primary = cube_face(d[0], d[1], d[2]);
    faces[0] = primary;
    w[0] = 1;
    const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const double rx = std::sqrt(ddx[0] * ddx[0] + ddx[1] * ddx[1] + ddx[2] * ddx[2]);
    const double ry = std::sqrt(ddy[0] * ddy[0] + ddy[1] * ddy[1] + ddy[2] * ddy[2]);
    double radius = std::max(rx, ry) / len;  // NaN when a differential is NaN
    if (!(radius > 0)) return 1;
    const double delta = std::min(kMaxCubeBlend, kCubeBlendReach * radius);
    const double mmax = std::fabs(d[primary / 2]) / len;
    int count = 1;
    for (int a = 0; a < 3; ++a) {
        if (a == primary / 2) continue;
        const double m = std::fabs(d[a]) / len;
        const double u = 1 - (mmax - m) / delta;
        if (!(u > 0) || d[a] == 0) continue;
        const double tt = std::min(1.0, u);
        faces[count] = 2 * a + (d[a] < 0 ? 1 : 0);
        w[count] = tt * tt * (3 - 2 * tt);
        ++count;
    }
    return count;
}

}  // namespace batchtex::env
