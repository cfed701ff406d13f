// The series that places a point in a cube texel, uniform in solid angle (the kernels'
// warp from EnvTables::kCubeSeriesMin texels a face on), as one generic source: T is
// double (the tests, against the reference's exact inversion) or an xsimd batch of floats
// (the kernels). Only +, -, * and fma are used (std::fma for double, xsimd::fma for
// batches, found by argument-dependent lookup).
//
// Over a texel of width d on one face-plane axis, the log of the density is expanded about
// the texel's centre, k1 v + k2 v^2 + k3 v^3 with v = x - 1/2 and k_m of order d^m, and
// its inverse cdf inverted as a series in the k (tools/cube_warp_series.py derives it and
// measures what it leaves out).
#pragma once

#include <cmath>

namespace batchtex::cube_series {
// Internal linkage: per-ISA TUs must not share (merge) instantiations.
namespace {

/// The inverse cdf on [0, 1] of the density exp(k1 v + k2 v^2 + k3 v^3), v = x - 1/2, to
/// third order: x + q (k1 / 2 - (k1^2 - k2) w / 6 + (k1^3 (1 - 6 q) - k1 k2 (2 - 14 q)
/// + k3 (3 - 6 q)) / 24) with q = x (1 - x), w = 2 x - 1.
template <class T>
T warp(const T& x, const T& k1, const T& k2, const T& k3) {
    using std::fma;
    const T one(1.0f);
    const T q = x * (one - x), w = x + x - one;
    const T k11 = k1 * k1;
    const T third = fma(k11 * k1, one - T(6.0f) * q,
                        fma(k1 * k2, T(14.0f) * q - T(2.0f), k3 * (T(3.0f) - T(6.0f) * q)));
    const T p = fma(third, T(1.0f / 24.0f), fma((k2 - k11) * w, T(1.0f / 6.0f), k1 * T(0.5f)));
    return fma(q, p, x);
}

/// The warp terms of the solid-angle density of the face plane, (1 + a^2 + b^2)^-3/2, along
/// one axis: the cell's centre u and width d on it, and rho = 1 / (c + u^2) with
/// c = 1 + (the other coordinate)^2. With z = u^2 rho, the log-density's derivatives at u
/// are -3 u rho, -3 rho (1 - 2 z) and 6 u rho^2 (3 - 4 z); k_m = d^m / m! times the m-th.
/// extra1 is added to the first derivative (marginal_extra, for the marginal).
template <class T>
void terms(const T& u, const T& d, const T& rho, const T& extra1, T& k1, T& k2, T& k3) {
    using std::fma;
    const T z = u * u * rho;
    k1 = d * fma(T(-3.0f) * u, rho, extra1);
    k2 = d * d * (T(-1.5f) * rho) * (T(1.0f) - z - z);
    k3 = u * d * d * d * (rho * rho) * (T(3.0f) - T(4.0f) * z);
}

/// The marginal across a texel (centre am, bm, width d on both axes, rho =
/// 1 / (1 + am^2 + bm^2)) integrates the density over b: to first order in d^2 its log
/// gains d^2 / 24 f_bb / f (f the density), whose derivative in a is
/// d^2 / 4 am rho^2 (1 - 10 bm^2 rho), added to the first log-derivative.
template <class T>
T marginal_extra(const T& am, const T& bm, const T& d, const T& rho) {
    return d * d * T(0.25f) * am * (rho * rho) * (T(1.0f) - T(10.0f) * bm * bm * rho);
}

}  // namespace
}  // namespace batchtex::cube_series
