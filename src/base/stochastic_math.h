// Stochastic texture filtering as one generic source, like footprint_math.h: T is float
// (the scalar reference) or an xsimd batch of floats (the kernels), U the matching 32-bit
// unsigned integer. Only +, -, *, /, sqrt, floor, ceil, min, max, select, integer
// multiply, xor and shifts, with no FP contraction anywhere: a request and its uniform give
// the same draw, bit for bit, on every path.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "base/footprint_math.h"

namespace batchtex::stf {
// Internal linkage, as footprint_math.h (per-ISA TUs must not share instantiations).
namespace {

// Unqualified calls, so that xsimd's overloads are found by argument-dependent lookup.
using fpm::select;
using std::ceil;
using std::floor;
using std::max;
using std::min;
using std::sqrt;

/// Aniso's largest probe count (fpm::aniso_max_probes at the largest max anisotropy, 64),
/// and where the probe CDF of n probes starts in the table of every count's CDF.
constexpr int kMaxProbes = 128;
constexpr int probe_cdf_offset(int n) {
    return n * (n - 1) / 2;
}
constexpr int kProbeCdfSize = probe_cdf_offset(kMaxProbes + 1);

/// The most rows a cut EWA ellipse spans on a level: 2 ceil(sqrt(2 cutoff * (0.25 * 128^2 +
/// 0.25))) + 1 = 365 for the semi-axis cap of 128 texels and the cutoff 4.
constexpr int kEwaMaxRows = 368;

/// The largest float below 1: a uniform is kept in [0, kBelowOne].
constexpr float kBelowOne = 0x1.fffffep-1f;

/// A bijective 32-bit mix with strong avalanche (the "lowbias32" constants of Wellons'
/// hash prospector). U is uint32_t or a batch of them (logical shifts).
template <class U>
U mix32(U x) {
    x = x ^ (x >> 16);
    x = x * U(0x7feb352du);
    x = x ^ (x >> 15);
    x = x * U(0x846ca68bu);
    return x ^ (x >> 16);
}

/// The part of the counter that is the same for a block of requests: the seed, the draw
/// and the high 32 bits of the request index.
inline uint32_t stream_key(uint64_t seed, uint32_t draw, uint32_t index_hi) {
    uint32_t k = mix32(uint32_t(seed) ^ 0x9e3779b9u);
    k = mix32(k ^ uint32_t(seed >> 32));
    k = mix32(k ^ draw);
    return mix32(k ^ index_hi);
}

/// The counter-based hash of (key, low 32 bits of the request index): two more rounds, the
/// key entering each (so that two seeds do not give permutations of one stream).
template <class U>
U counter_hash(U index_lo, uint32_t key) {
    return mix32(mix32(index_lo ^ U(key)) + U(key));
}

/// A caller's uniform reduced to [0, 1): its fractional part u - floor(u), a result that
/// rounds to 1 taken as kBelowOne, NaN and +-Inf as 0.
template <class T>
T sanitize_uniform(T u) {
    const auto finite = (u - u) == T(0.0f);  // false for NaN and +-Inf
    const T v = select(finite, u, T(0.0f));
    return min(v - floor(v), T(kBelowOne));
}

/// A coin of probability p in [0, 1] from a uniform u in [0, 1): heads where u < p. u is
/// remapped to a uniform in [0, 1) of the branch taken (u / p, or (u - p) / (1 - p)), so one
/// uniform serves every decision of a draw.
template <class T>
auto coin(T& u, const T& p) {
    const auto heads = u < p;
    // The branch not taken may divide by zero (p = 0 or 1); select drops it.
    const T r = select(heads, u / p, (u - p) / (T(1.0f) - p));
    u = min(max(r, T(0.0f)), T(kBelowOne));
    return heads;
}

/// u remapped to [0, 1) inside the interval [lo, hi) of a discrete CDF that it fell in.
template <class T>
T remap_interval(const T& u, const T& lo, const T& hi) {
    return min(max((u - lo) / (hi - lo), T(0.0f)), T(kBelowOne));
}

/// Integer-valued n (|n| < 2^22) as an integer, exactly (the float has it in its low bits
/// once 1.5 * 2^23 is added).
template <class T>
typename fpm::BitOps<T>::Int to_int_exact(const T& n) {
    using Ops = fpm::BitOps<T>;
    return Ops::as_int(n + T(12582912.0f)) - Ops::as_int(T(12582912.0f));
}

/// e^x for x <= 0 (EWA's weights): reduction by ln 2 with a two-part constant (n * the
/// first part is exact), degree-6 Taylor polynomial on |r| <= ln2 / 2 (relative error below
/// 1e-7), no fused operations. x is raised to -87 so 2^n stays normal.
template <class T>
T exp_neg(const T& x0) {
    using Ops = fpm::BitOps<T>;
    using Int = typename Ops::Int;
    const T x = min(max(x0, T(-87.0f)), T(0.0f));
    const T n = floor(x * T(1.44269504f) + T(0.5f));
    T r = x - n * T(0.693359375f);
    r = r - n * T(-2.12194440e-4f);
    T p = T(1.0f / 720.0f);
    p = p * r + T(1.0f / 120.0f);
    p = p * r + T(1.0f / 24.0f);
    p = p * r + T(1.0f / 6.0f);
    p = p * r + T(0.5f);
    p = p * r + T(1.0f);
    p = p * r + T(1.0f);
    return p * Ops::as_float((to_int_exact(n) + Int(127)) << 23);
}

/// EWA's conic on one level (reference::ewa_level's covariance, in float): the weight of
/// the texel at (dx, dy) from the centre is exp(-q/2) - e^-cutoff with
/// q = ia dx^2 + 2 ib dx dy + ic dy^2, zero past q = qmax; svv bounds the rows.
template <class T>
struct EwaConic {
    T ia, ib, ic, svv;
};

/// scale = 2^-level, cap the level's semi-axis cap, rx and ry the level's real over nominal
/// texel counts per axis (times 2^level), major and minor the semi-axes in level-0 texels
/// along (du, dv) and its perpendicular, vmax the variance cap of an axis one texel across.
template <class T>
EwaConic<T> ewa_conic(const T& scale, const T& cap, const T& rx, const T& ry, const T& major,
                      const T& minor, const T& du, const T& dv, float vmax) {
    const T a1 = min(major * scale, cap), a2 = min(minor * scale, cap);
    const T l1 = T(0.25f) * a1 * a1, l2 = T(0.25f) * a2 * a2;
    T suu = rx * rx * (l1 * du * du + l2 * dv * dv) + T(0.25f);
    T svv = ry * ry * (l1 * dv * dv + l2 * du * du) + T(0.25f);
    T suv = rx * ry * (l1 - l2) * du * dv;
    const T vm(vmax);
    const auto cu = (rx > T(1.0f)) & (suu > vm), cv = (ry > T(1.0f)) & (svv > vm);
    suv = select(cu, suv * sqrt(vm / suu), suv);
    suu = select(cu, vm, suu);
    suv = select(cv, suv * sqrt(vm / svv), suv);
    svv = select(cv, vm, svv);
    const T det = suu * svv - suv * suv;
    return {svv / det, -suv / det, suu / det, svv};
}

/// The first and last texel column (x0, x1, integer-valued) of the cut ellipse's row at
/// dy from the centre uc; active where the row crosses the ellipse.
template <class T>
auto ewa_row_span(const EwaConic<T>& c, const T& uc, const T& dy, float qmax, T& x0, T& x1) {
    const T disc = c.ib * c.ib * dy * dy - c.ia * (c.ic * dy * dy - T(qmax));
    const auto active = disc > T(0.0f);
    const T root = sqrt(max(disc, T(0.0f)));
    x0 = ceil(uc + (-c.ib * dy - root) / c.ia);
    x1 = floor(uc + (-c.ib * dy + root) / c.ia);
    return active;
}

/// The weight of the texel at dx of a row at dy (cyy = ic dy^2, b2 = 2 ib).
template <class T>
T ewa_weight(const EwaConic<T>& c, const T& dx, const T& b2dy, const T& cyy, float edge) {
    const T q = c.ia * dx * dx + b2dy * dx + cyy;
    return max(exp_neg(T(-0.5f) * q) - T(edge), T(0.0f));
}

}  // namespace
}  // namespace batchtex::stf
