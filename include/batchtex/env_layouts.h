// batchtex: the disc layouts of an environment (one square image holding the whole sphere),
// in the direction convention of direction.h (right-handed, +y up, lat-long centre = +z).
// Templates on float or double, like direction.h.
//
// Every disc layout uses the square image's own coordinates (u, v) in [0, 1]^2 (v = 0 at
// the top scanline) and the disc coordinates x = 2u - 1 (right), y = 1 - 2v (up),
// r = sqrt(x^2 + y^2) <= 1. The image centre looks along +z, image up is +y, image right is
// +x, and the rim r = 1 looks along -z. Pixels with r > 1 hold no direction.
//
// mirrorball: a chrome sphere photographed from far away (orthographic) by a camera at +z
//   looking along -z. The pixel at (x, y) sees the sphere's normal N = (x, y, sqrt(1-r^2))
//   and the reflected view ray d = V - 2 (V.N) N with V = (0, 0, -1):
//       d = (2 x Nz, 2 y Nz, 2 Nz^2 - 1).
//   So r = sin(theta / 2) for the angle theta between d and +z: the centre reflects the
//   camera's side (+z), and all of the rim reflects -z, the direction straight behind the
//   ball (the blind spot: directions within a few degrees of -z squeeze into a thin ring
//   at the rim, and a real photograph also shows the camera there). Equal-area: a disc
//   area dA (in x, y units) subtends 4 dA steradians.
// spheremap: the classic OpenGL sphere map (GL_SPHERE_MAP texture coordinates) of a unit
//   eye-space reflection vector R: m = 2 sqrt(Rx^2 + Ry^2 + (Rz + 1)^2), s = Rx / m + 1/2,
//   t_gl = Ry / m + 1/2, with t_gl = 0 on the image's bottom row (OpenGL's texture origin),
//   so v = 1 - t_gl. The sphere map IS the orthographic mirror ball seen from +z: the two
//   layouts are one mapping written two ways (the tests check that they agree); both names
//   are kept because users arrive with one or the other.
// angular: Debevec's angular map (the "light probe" format of his gallery): the angle from
//   +z grows linearly with the radius, theta = pi r, and the azimuth is the image's. No
//   blind spot, but the rim is a single direction (-z), so it is singular there.
#pragma once

#include <cmath>

#include "batchtex/direction.h"

namespace batchtex {

/// Disc coordinates of an image position.
template <class T>
inline void disc_xy(T u, T v, T& x, T& y) noexcept {
    x = 2 * u - 1;
    y = 1 - 2 * v;
}

template <class T>
inline void disc_uv(T x, T y, T& u, T& v) noexcept {
    u = (x + 1) * T(0.5);
    v = (1 - y) * T(0.5);
}

/// Image position (u, v) of a mirror ball to the unit direction it reflects; false (and d
/// left alone) outside the disc.
template <class T>
inline bool mirrorball_to_direction(T u, T v, T d[3]) noexcept {
    T x, y;
    disc_xy(u, v, x, y);
    const T r2 = x * x + y * y;
    if (!(r2 <= 1)) return false;
    const T nz = std::sqrt(1 - r2);  // the ball's normal (x, y, nz); reflect V = -z about it
    d[0] = 2 * x * nz;
    d[1] = 2 * y * nz;
    d[2] = 2 * nz * nz - 1;
    return true;
}

/// A valid direction to the mirror-ball image position that reflects it: the normal
/// halfway between d and the camera (+z). -z itself (the blind spot) goes to the rim's
/// rightmost point.
template <class T>
inline void direction_to_mirrorball(T x, T y, T z, T& u, T& v) noexcept {
    const T len = std::sqrt(x * x + y * y + z * z);
    const T hx = x / len, hy = y / len, hz = z / len + 1;  // d + camera direction
    const T hl = std::sqrt(hx * hx + hy * hy + hz * hz);
    if (!(hl > 0)) {
        disc_uv(T(1), T(0), u, v);
        return;
    }
    disc_uv(hx / hl, hy / hl, u, v);
}

/// OpenGL's sphere-map texture coordinates of a valid direction, as image (u, v).
template <class T>
inline void direction_to_spheremap(T x, T y, T z, T& u, T& v) noexcept {
    const T len = std::sqrt(x * x + y * y + z * z);
    const T rx = x / len, ry = y / len, rz = z / len;
    const T m = 2 * std::sqrt(rx * rx + ry * ry + (rz + 1) * (rz + 1));
    if (!(m > 0)) {  // R = -z: the sphere map's singular point, on the rim as above
        u = 1;
        v = T(0.5);
        return;
    }
    u = rx / m + T(0.5);
    const T t_gl = ry / m + T(0.5);
    v = 1 - t_gl;
}

/// The inverse of direction_to_spheremap, solved from the GL formula: with (x, y) the disc
/// coordinates (x, y) = 2 (Rx, Ry) / m, so r^2 = (1 - Rz) / 2, i.e. Rz = 1 - 2 r^2 and
/// m = 4 sqrt(1 - r^2), hence (Rx, Ry) = 2 sqrt(1 - r^2) (x, y). False outside the disc.
template <class T>
inline bool spheremap_to_direction(T u, T v, T d[3]) noexcept {
    const T s = u, t_gl = 1 - v;
    const T x = 2 * s - 1, y = 2 * t_gl - 1;
    const T r2 = x * x + y * y;
    if (!(r2 <= 1)) return false;
    const T k = 2 * std::sqrt(1 - r2);
    d[0] = k * x;
    d[1] = k * y;
    d[2] = 1 - 2 * r2;
    return true;
}

/// Angular map position to the unit direction; false outside the disc.
template <class T>
inline bool angular_to_direction(T u, T v, T d[3]) noexcept {
    T x, y;
    disc_xy(u, v, x, y);
    const T r = std::sqrt(x * x + y * y);
    if (!(r <= 1)) return false;
    const T theta = T(kPi) * r;
    // sin(theta) / r = pi sinc(theta), well defined at the centre.
    const T k = r > T(1e-6) ? std::sin(theta) / r : T(kPi) * (1 - theta * theta / 6);
    d[0] = k * x;
    d[1] = k * y;
    d[2] = std::cos(theta);
    return true;
}

/// A valid direction to its angular-map position (-z goes to the rim's rightmost point).
template <class T>
inline void direction_to_angular(T x, T y, T z, T& u, T& v) noexcept {
    const T rho = std::hypot(x, y);
    const T r = std::atan2(rho, z) * T(1 / kPi);
    if (!(rho > 0)) {
        disc_uv(z >= 0 ? T(0) : T(1), T(0), u, v);
        return;
    }
    disc_uv(r * x / rho, r * y / rho, u, v);
}

}  // namespace batchtex
