// batchtex: the one direction convention of environment maps, shared by lookup,
// sampling, pdf and layout conversion. Every function is a template on float or double.
//
// World axes: right-handed, +y up.
//
// Lat-long (the directions of OpenEXR's LatLongMap, OIIO's environment() with y up, and
// Mitsuba; OpenEXR samples edge to edge, texel centres here are at (i + 0.5) / w): s in
// [0, 1) across the image, t in [0, 1] down it; the polar angle from +y is
// theta = pi t and the azimuth phi = 2 pi s, and
//     d = (sin(theta) sin(phi), cos(theta), -sin(theta) cos(phi)).
// So the top row looks up (+y), the image centre (s, t) = (0.5, 0.5) looks along +z,
// s = 0.25 along +x, s = 0.75 along -x, and the left and right edges along -z.
//
// Cube: the OpenGL / Vulkan face table. Faces are numbered +x, -x, +y, -y, +z, -z = 0..5;
// each face is an image with t = 0 at its top scanline, and a direction's face coordinates
// are s = (sc / |ma| + 1) / 2, t = (tc / |ma| + 1) / 2 with
//     face  ma   sc   tc          face  ma   sc   tc
//     +x    x   -z   -y           -x    x   +z   -y
//     +y    y   +x   +z           -y    y   +x   -z
//     +z    z   +x   -y           -z    z   -x   -y
// Ties between axes of equal magnitude go z over y over x (Vulkan's rule), and a zero
// component counts as positive (+0 and -0 alike), so every direction has exactly one face.
// These faces unfold into the usual horizontal cross: -x +z +x -z across the middle,
// +y above +z and -y below it, all upright.
//
// A direction is valid when its components are finite and not all zero; functions that
// take a direction need not normalise it. Invalid directions are the caller's to screen
// (valid_direction): lookups return the fill value for them, pdf() returns 0.
#pragma once

#include <cmath>

namespace batchtex {

constexpr double kPi = 3.14159265358979323846;

template <class T>
inline bool valid_direction(T x, T y, T z) noexcept {
    return std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && (x != 0 || y != 0 || z != 0);
}

/// Lat-long (s, t) to the unit direction d.
template <class T>
inline void latlong_to_direction(T s, T t, T d[3]) noexcept {
    const T theta = T(kPi) * t, phi = T(2 * kPi) * s;
    const T st = std::sin(theta);
    d[0] = st * std::sin(phi);
    d[1] = std::cos(theta);
    d[2] = -st * std::cos(phi);
}

/// A valid direction to lat-long: s in [0, 1), t in [0, 1]. Both angles through atan2, so
/// they stay accurate at the poles and on the seam.
template <class T>
inline void direction_to_latlong(T x, T y, T z, T& s, T& t) noexcept {
    t = std::atan2(std::hypot(x, z), y) * T(1 / kPi);
    s = std::atan2(x, -z) * T(0.5 / kPi);
    if (s < 0) s += 1;
    if (s >= 1) s = 0;  // -tiny + 1 rounds to 1: the same azimuth as 0
}

/// The cube face of a valid direction (0..5 = +x, -x, +y, -y, +z, -z), ties z > y > x.
template <class T>
inline int cube_face(T x, T y, T z) noexcept {
    const T ax = std::fabs(x), ay = std::fabs(y), az = std::fabs(z);
    if (az >= ax && az >= ay) return z >= 0 ? 4 : 5;
    if (ay >= ax) return y >= 0 ? 2 : 3;
    return x >= 0 ? 0 : 1;
}

/// A valid direction to its face and face coordinates (s, t) in [0, 1].
template <class T>
inline int direction_to_cube(T x, T y, T z, T& s, T& t) noexcept {
    const int face = cube_face(x, y, z);
    T sc, tc, ma;
    switch (face) {
        case 0:
            sc = -z;
            tc = -y;
            ma = x;
            break;
        case 1:
            sc = z;
            tc = -y;
            ma = -x;
            break;
        case 2:
            sc = x;
            tc = z;
            ma = y;
            break;
        case 3:
            sc = x;
            tc = -z;
            ma = -y;
            break;
        case 4:
            sc = x;
            tc = -y;
            ma = z;
            break;
        default:
            sc = -x;
            tc = -y;
            ma = -z;
            break;
    }
    const T inv = T(0.5) / ma;
    s = sc * inv + T(0.5);
    t = tc * inv + T(0.5);
    return face;
}

/// Face coordinates to the direction through them on the cube [-1, 1]^3 (not normalised:
/// the face's own axis is +-1).
template <class T>
inline void cube_to_direction(int face, T s, T t, T d[3]) noexcept {
    const T a = 2 * s - 1, b = 2 * t - 1;
    switch (face) {
        case 0:
            d[0] = 1;
            d[1] = -b;
            d[2] = -a;
            break;
        case 1:
            d[0] = -1;
            d[1] = -b;
            d[2] = a;
            break;
        case 2:
            d[0] = a;
            d[1] = 1;
            d[2] = b;
            break;
        case 3:
            d[0] = a;
            d[1] = -1;
            d[2] = -b;
            break;
        case 4:
            d[0] = a;
            d[1] = -b;
            d[2] = 1;
            break;
        default:
            d[0] = -a;
            d[1] = -b;
            d[2] = -1;
            break;
    }
}

/// Exact solid angle of one pixel of row `row` of a lat-long map of width x height:
/// dphi (cos theta0 - cos theta1), written as 2 dphi sin(theta_c) sin(dtheta / 2) so it
/// does not cancel near the poles. Sums to 4 pi over the map.
inline double latlong_pixel_solid_angle(int row, int width, int height) noexcept {
    const double dtheta = kPi / height, dphi = 2 * kPi / width;
    return 2 * dphi * std::sin((row + 0.5) * dtheta) * std::sin(0.5 * dtheta);
}

/// Exact solid angle of texel (i, j) of an n x n cube face (the same on every face):
/// the signed area of the texel's corners under A(x, y) = atan2(x y, sqrt(x^2 + y^2 + 1))
/// on the face plane at distance 1. In double: in float the difference cancels for large n.
inline double cube_texel_solid_angle(int i, int j, int n) noexcept {
    auto area = [](double x, double y) { return std::atan2(x * y, std::sqrt(x * x + y * y + 1)); };
    const double x0 = 2.0 * i / n - 1, x1 = 2.0 * (i + 1) / n - 1;
    const double y0 = 2.0 * j / n - 1, y1 = 2.0 * (j + 1) / n - 1;
    return area(x0, y0) - area(x0, y1) - area(x1, y0) + area(x1, y1);
}

}  // namespace batchtex
