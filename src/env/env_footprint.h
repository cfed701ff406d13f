// Footprints of direction lookups: a direction and its two differentials to map
// coordinates and their derivatives, through the exact Jacobian of each mapping (double).
#pragma once

#include <algorithm>
#include <cmath>

#include "batchtex/direction.h"

namespace batchtex::env {

/// Map coordinates and the four derivatives of one lookup.
struct MapCoord {
    double s, t, dsdx, dtdx, dsdy, dtdy;
};

/// |ds| beyond half the lat-long map covers every azimuth: clamp there (see EnvMap::lookup).
constexpr double kMaxLatlongDs = 0.5;

/// Lat-long: s = atan2(x, -z) / 2pi, t = atan2(rho, y) / pi with rho = hypot(x, z):
///   ds = (x dz - z dx) / (2 pi rho^2),
///   dt = (y (x dx + z dz) / rho - rho dy) / (pi |d|^2).
/// isotropic: the s-derivatives are multiplied by sin(theta) (the azimuth's metric), so
/// an isotropic filter's level of detail follows the footprint's size on the sphere, not
/// its 1/sin(theta) stretch toward the poles (see EnvMap::lookup).
inline MapCoord latlong_footprint(const double d[3], const double ddx[3], const double ddy[3],
                                  bool isotropic = false) noexcept {
    MapCoord c;
    direction_to_latlong(d[0], d[1], d[2], c.s, c.t);
    const double rho2 = d[0] * d[0] + d[2] * d[2], rho = std::sqrt(rho2);
    const double len2 = rho2 + d[1] * d[1];
    auto clamp_ds = [](double v) { return std::clamp(v, -kMaxLatlongDs, kMaxLatlongDs); };
    if (rho <= 1e-9 * std::sqrt(len2)) {
        // On the pole axis: azimuth is undefined; the footprint covers every azimuth near
        // the pole, and its polar extent is the differential's length off the axis.
        auto polar = [&](const double* v) { return std::hypot(v[0], v[2]) / (kPi * std::sqrt(len2)); };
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

/// Cube: the face and its (s, t) = (sc / m + 1) / 2, (tc / m + 1) / 2 with m = |ma|:
///   ds = (dsc m - sc dm) / (2 m^2), dt likewise.
inline int cube_footprint(const double d[3], const double ddx[3], const double ddy[3],
                          MapCoord& c) noexcept {
    const int face = direction_to_cube(d[0], d[1], d[2], c.s, c.t);
    // (sc, tc, ma) as linear functions of the direction: index and sign per face.
    static constexpr int kAxis[6][3] = {{2, 1, 0}, {2, 1, 0}, {0, 2, 1},
                                        {0, 2, 1}, {0, 1, 2}, {0, 1, 2}};
    static constexpr double kSign[6][3] = {{-1, -1, 1}, {1, -1, -1}, {1, 1, 1},
                                           {1, -1, -1}, {1, -1, 1},  {-1, -1, -1}};
    const int* ax = kAxis[face];
    const double* sg = kSign[face];
    const double sc = sg[0] * d[ax[0]], tc = sg[1] * d[ax[1]], m = sg[2] * d[ax[2]];
    auto deriv = [&](const double* v, double& dsv, double& dtv) {
        const double dsc = sg[0] * v[ax[0]], dtc = sg[1] * v[ax[1]], dm = sg[2] * v[ax[2]];
        dsv = (dsc * m - sc * dm) / (2 * m * m);
        dtv = (dtc * m - tc * dm) / (2 * m * m);
    };
    deriv(ddx, c.dsdx, c.dtdx);
    deriv(ddy, c.dsdy, c.dtdy);
    return face;
}

}  // namespace batchtex::env
