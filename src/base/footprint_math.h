// Footprint decisions as one generic source. T is float (the scalar reference and the
// public footprint functions) or an xsimd batch of floats (the kernels, which specialise
// BitOps for batches). Only +, -, *, /,
// sqrt, min, max, floor, ceil, select and bit casts are used, and every TU that includes
// it is built with -ffp-contract=off: the same request gives the same bits on every path,
// so the level, blend weight and probe count never differ between reference and SIMD.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "batchtex/footprint.h"

namespace batchtex::fpm {
// Internal linkage: per-ISA TUs must not share (merge) instantiations: the linker would keep
// one copy, compiled with some ISA's flags, for every caller.
namespace {

/// Jacobian entries are scaled by the largest before squaring; a largest entry below this
/// is taken as this (1/x of a denormal would overflow).
constexpr float kTinyEntry = 1e-30f;

// Bit casts and int -> float for the scalar path; the kernels' simd-inl.h specialises
// BitOps for xsimd batches. select() for batches comes from xsimd by ADL.
template <class T>
struct BitOps;
template <>
struct BitOps<float> {
    using Int = int32_t;
    static Int as_int(float x) {
        Int i;
        std::memcpy(&i, &x, 4);
        return i;
    }
    static float as_float(Int i) {
        float x;
        std::memcpy(&x, &i, 4);
        return x;
    }
    static float to_float(Int i) { return float(i); }
};
inline float select(bool m, float a, float b) {
    return m ? a : b;
}
using std::abs;
using std::ceil;
using std::floor;
using std::max;
using std::min;
using std::sqrt;

/// log2 of a positive normal float: exponent plus 2/ln2 atanh((m-1)/(m+1)) on
/// m in [sqrt(1/2), sqrt(2)). Error < 1e-9 (series tail), exact for powers of two.
template <class T>
T log2_pos(T x) {
    using Ops = BitOps<T>;
    using I = typename Ops::Int;
    const I bits = Ops::as_int(x);
    const I e = (bits >> 23) - I(127);
    T m = Ops::as_float((bits & I(0x007fffff)) | I(0x3f800000));  // [1, 2)
    const auto big = m > T(1.41421356f);
    m = select(big, m * T(0.5f), m);
    const T ef = Ops::to_float(e) + select(big, T(1.0f), T(0.0f));
    const T z = (m - T(1.0f)) / (m + T(1.0f)), z2 = z * z;
    // 2/ln2 * (z + z^3/3 + z^5/5 + z^7/7 + z^9/9)
    const T c1 = T(2.8853900817779268f), c3 = T(0.9617966939259756f), c5 = T(0.5770780163555853f),
            c7 = T(0.4121985831111324f), c9 = T(0.3205988979753252f);
    return ef + z * (c1 + z2 * (c3 + z2 * (c5 + z2 * (c7 + z2 * c9))));
}

/// NaN -> 0, then clamped to +-kMaxDerivative.
template <class T>
T sanitize_derivative(T d) {
    const T k = T(kMaxDerivative);
    // d == d, not d != d: xsimd 8.1 compares != as ordered on AVX, false for NaN.
    return select(d == d, min(max(d, -k), k), T(0.0f));
}

/// Footprint size under a norm (uniform over a batch), J in texels.
template <class T>
T footprint_size(T ux, T vx, T uy, T vy, LevelNorm norm);

/// Singular values (major >= minor >= 0) of J and the unit major direction (du, dv).
template <class T>
struct Ellipse {
    T major, minor, du, dv;
};

template <class T>
Ellipse<T> ellipse(T ux, T vx, T uy, T vy) {
    // Work relative to the largest entry: entries reach ~1e11 and their 4th powers would
    // overflow float.
    // (Floored at kTinyEntry so that 1/scale stays finite for denormal entries.)
    const T entry = max(max(abs(ux), abs(vx)), max(abs(uy), abs(vy)));
    const auto zero = entry == T(0.0f);
    const T scale = max(entry, T(kTinyEntry)), inv = T(1.0f) / scale;
    ux = ux * inv, vx = vx * inv, uy = uy * inv, vy = vy * inv;
    // Eigen-decompose J J^T = [[a, b], [b, d]].
    const T a = ux * ux + uy * uy, b = ux * vx + uy * vy, d = vx * vx + vy * vy;
    const T mid = T(0.5f) * (a + d), half = T(0.5f) * (a - d);
    const T disc = sqrt(half * half + b * b);
    const T l1 = mid + disc;
    const T major = sqrt(l1);
    // minor = |det| / major: no cancellation where mid - disc would have it.
    const T minor = min(abs(ux * vy - uy * vx) / select(zero, T(1.0f), major), major);
    // Eigenvector of l1, from the better-conditioned row.
    const auto a_small = a < d;
    const T eu = select(a_small, b, l1 - d), ev = select(a_small, l1 - a, b);
    const T len = sqrt(eu * eu + ev * ev);
    const auto directed = (disc > T(1e-6f) * l1) & (len > T(0.0f));
    const T safe_len = select(directed, len, T(1.0f));
    return {select(zero, T(0.0f), major * scale), select(zero, T(0.0f), minor * scale),
            select(directed, eu / safe_len, T(1.0f)), select(directed, ev / safe_len, T(0.0f))};
}

template <class T>
T footprint_size(T ux, T vx, T uy, T vy, LevelNorm norm) {
    switch (norm) {
        case LevelNorm::MaxAbs:
            return max(max(abs(ux), abs(vx)), max(abs(uy), abs(vy)));
        case LevelNorm::Auto:  // callers resolve it per filter (resolved_norm); else rms
        case LevelNorm::Rms: {
            // Relative to the largest entry, so the squares cannot overflow; summed in pairs
            // so that swapping x and y gives the same bits.
            const T scale = max(max(max(abs(ux), abs(vx)), max(abs(uy), abs(vy))), T(kTinyEntry));
            const T inv = T(1.0f) / scale;
            const T x = ux * inv, y = vx * inv, z = uy * inv, w = vy * inv;
            return scale * sqrt(T(0.5f) * ((x * x + y * y) + (z * z + w * w)));
        }
        case LevelNorm::Det: {
            const T scale = max(max(max(abs(ux), abs(vx)), max(abs(uy), abs(vy))), T(kTinyEntry));
            const T inv = T(1.0f) / scale;
            return scale * sqrt(abs((ux * inv) * (vy * inv) - (uy * inv) * (vx * inv)));
        }
        case LevelNorm::Svd:
            return ellipse(ux, vx, uy, vy).major;
    }
    return T(0.0f);
}

/// log2(max(size, kMinFootprint)) + bias.
template <class T>
T level_of_detail(T size, float bias) {
    return log2_pos(max(size, T(kMinFootprint))) + T(bias);
}

/// The level point, bilinear and bicubic use: round to nearest, clamped to the pyramid.
template <class T>
T nearest_level(T lod, int nlevels) {
    return min(max(floor(lod + T(0.5f)), T(0.0f)), T(float(nlevels - 1)));
}

/// A level of detail clamped to the pyramid: the lower level and the blend toward the next.
template <class T>
void split_level(T lod, int nlevels, T& level, T& frac) {
    const T c = min(max(lod, T(0.0f)), T(float(nlevels - 1)));
    level = floor(c);
    frac = c - level;
}

/// Aniso's probes weigh exp(-kAnisoWeightExp x^2) at x in (-1/2, 1/2) along their line: a
/// Gaussian of sigma 1/4 of the line, cut at +-2 sigma.
constexpr float kAnisoWeightExp = 8.0f;

/// The standard deviation of x under that weight over the whole interval (the limit of
/// many probes), as a fraction of the line's length.
constexpr float kAnisoLineStd = 0.21990642f;

/// Aniso's largest probe count for a max anisotropy: two per unit of it.
inline float aniso_max_probes(float max_aniso) {
    return 2.0f * std::floor(max_aniso);
}

/// The most probes any option allows (max anisotropy kMaxAnisotropy = 64).
constexpr int kAnisoProbeLimit = 128;

/// Aniso's probe walk along its line, the same float operations on every path: positions
/// x_0 = dx / 2 - 1/2, x_{i+1} = x_i + dx (dx = 1 / n) and weights exp(-8 x_i^2) by their
/// exact ratios, w_{i+1} = w_i r_i, r_{i+1} = r_i q (r_i = exp(-8 dx (2 x_i + dx)),
/// q = exp(-16 dx^2)): two multiplies a probe instead of an exp. The seeds w_0, r_0, q come
/// from a table (exp in double, rounded); float rounding keeps every weight within 2.1e-4
/// relative of exp(-8 x^2) for n <= kAnisoProbeLimit.
template <class T>
struct AnisoWalk {
    T x, dx, w, r, q;
    void step() {
        x = x + dx;
        w = w * r;
        r = r * q;
    }
};

/// Per probe count n = 0 .. kAnisoProbeLimit: the walk's seeds, and 1 / the standard
/// deviation of the walk's n positions under its weights (0 for n < 2: a single probe has
/// no line). That rises toward 1 / kAnisoLineStd = 4.547 (n = 2: 4, n = 3: 4.466), so a
/// line of sd times it is never longer than the one aniso_plan counted its probes for.
/// (A row's four floats side by side: one 16-byte load a lane in the kernels.)
struct alignas(16) AnisoLineRow {
    float inv_std, w0, r0, q;
};
struct AnisoLineTable {
    AnisoLineRow row[kAnisoProbeLimit + 1];
};

/// The walk's start for n probes (n >= 1), seeds looked up by the caller.
template <class T>
AnisoWalk<T> aniso_walk(T n, T w0, T r0, T q) {
    const T dx = T(1.0f) / n;
    return {T(0.5f) * dx - T(0.5f), dx, w0, r0, q};
}

inline const AnisoLineTable& aniso_line_table() {
    struct Builder {
        AnisoLineTable t;
        Builder() {
            const double k = kAnisoWeightExp;
            for (int n = 0; n <= kAnisoProbeLimit; ++n) {
                const float fn = float(std::max(n, 1));
                const float dx = 1.0f / fn, x0 = 0.5f * dx - 0.5f;
                AnisoLineRow& r = t.row[n];
                r.w0 = float(std::exp(-k * double(x0) * x0));
                r.r0 = float(std::exp(-k * double(dx) * (2.0 * x0 + dx)));
                r.q = float(std::exp(-2.0 * k * double(dx) * dx));
                // The spread of the positions and weights the walk itself gives.
                AnisoWalk<float> wk = aniso_walk(fn, r.w0, r.r0, r.q);
                double sw = 0, sxx = 0;
                for (int i = 0; i < n; ++i, wk.step())
                    sw += wk.w, sxx += double(wk.w) * wk.x * wk.x;
                r.inv_std = n < 2 ? 0.0f : float(1.0 / std::sqrt(sxx / sw));
            }
        }
    };
    static const Builder b;
    return b.t;
}

/// The minor semi-axis after the eccentricity cap (major / max_aniso).
template <class T>
T aniso_minor(const Ellipse<T>& e, float max_aniso) {
    return max(max(e.minor, e.major / T(max_aniso)), T(kMinFootprint));
}

/// The standard deviation, in the ellipse's texels, that aniso's probe line adds along the
/// major axis: 0.5 sqrt(major^2 - minor^2) (after the cap). Each probe blurs like the
/// minor axis in every direction, so the line adds what the major axis has beyond it, and
/// probes and line together have the truth's covariance 0.25 J J^T.
template <class T>
T aniso_line_sd(const Ellipse<T>& e, float max_aniso) {
    const T minor = min(aniso_minor(e, max_aniso), e.major);
    return T(0.5f) * sqrt((e.major - minor) * (e.major + minor));
}

/// The texel size of aniso's probes, in the ellipse's texels: the minor axis widened by
/// one level-0 texel in quadrature, times 2^bias, raised where the line would need more
/// than aniso_max_probes probes one such texel apart. tent2 is one level-0 texel squared
/// along the minor axis in the ellipse's texels (1 for level-0 texels).
// Why the extra texel: a trilinear probe on level l (box prefilter of 2^l texels, then a
// tent) blurs by a variance of 4^l / 4 - 1/12 texel^2 per axis, the truth (the footprint's
// 0.25 minor^2 on top of level 0's bilinear tent, 1/6) by 0.25 minor^2 + 1/6: equal for
// 4^l = minor^2 + 1.
template <class T>
T aniso_probe_size(const Ellipse<T>& e, float max_aniso, float exp2_bias, T tent2) {
    const float nmax = aniso_max_probes(max_aniso);
    const T minor = aniso_minor(e, max_aniso);
    const T widened = sqrt(minor * minor + tent2);
    return max(widened * T(exp2_bias),
               aniso_line_sd(e, max_aniso) * T(1.0f / (kAnisoLineStd * nmax)));
}

/// tent2 of aniso_probe_size for an ellipse of a Jacobian whose s and t axes were scaled
/// by ks and kt: the variance along the minor axis (-dv, du) of the scaled unit tent.
template <class T>
T aniso_tent2(const Ellipse<T>& e, T ks, T kt) {
    return (ks * ks) * (e.dv * e.dv) + (kt * kt) * (e.du * e.du);
}

/// Aniso's level of detail before clamping to the pyramid (aniso_plan's lod, bit for bit).
template <class T>
T aniso_lod(const Ellipse<T>& e, float max_aniso, float exp2_bias, T tent2) {
    return log2_pos(aniso_probe_size(e, max_aniso, exp2_bias, tent2));
}

/// Aniso's probe counts (see src/reference/aniso.cpp) for the ellipse in the chosen level's
/// texels, 1 .. aniso_max_probes each: on that level (lower) at most one of its texels
/// (min(texel, next_texel / 2)) apart along the line of aniso_line_sd (whose length is its
/// sd over kAnisoLineStd), and on the next level (upper) at most one of its texels apart,
/// next_texel (2^(level + 1) in those units), never more than on the lower level. At the
/// cap of aniso_max_probes the lower level's probes are up to one probe texel apart (up to
/// two of its texels): aniso_probe_size raises the probe texel, not the level, to fit the
/// line into the cap.
template <class T>
void aniso_plan(const Ellipse<T>& e, float max_aniso, float exp2_bias, T tent2, int nlevels,
                T next_texel, T& lower, T& upper) {
    const float nmax = aniso_max_probes(max_aniso);
    const T size = aniso_probe_size(e, max_aniso, exp2_bias, tent2);
    // 2^(nlevels - 1), exactly (a shift, not std::ldexp's library call in every block).
    const float top = nlevels >= 1 ? float(uint64_t(1) << (nlevels - 1)) : 0.5f;
    const T texel = min(max(size, T(1.0f)), T(top));
    const T length = aniso_line_sd(e, max_aniso) * T(1.0f / kAnisoLineStd);
    lower = min(max(ceil(length / min(texel, T(0.5f) * next_texel) * T(1.0f - 1e-5f)), T(1.0f)),
                T(nmax));
    upper = min(max(ceil(length / max(texel, next_texel) * T(1.0f - 1e-5f)), T(1.0f)), lower);
}

/// ewa's level of detail: that of the minor semi-axis after the eccentricity cap (as
/// ewa_minor + level_of_detail compute it, bit for bit).
template <class T>
T minor_lod(const Ellipse<T>& e, float max_aniso, float bias) {
    return log2_pos(max(max(e.minor, e.major / T(max_aniso)), T(kMinFootprint))) + T(bias);
}

/// EWA's minor semi-axis after the eccentricity cap, and its level of detail.
template <class T>
T ewa_minor(const Ellipse<T>& e, float max_aniso) {
    return max(e.minor, e.major / T(max_aniso));
}

/// Coordinate reduction for a wrap mode (see reference::reduce_coord). Mirror reduces |s|
/// (mirror wrap is symmetric about 0), so that every step is exact in float: |s| - 2k by
/// Sterbenz for k >= 1, then 2 - m for m in (1, 2).
template <class T>
T reduce_coord(T s, Wrap w, float far_coord) {
    switch (w) {
        case Wrap::Periodic:
            return s - floor(s);
        case Wrap::Mirror: {
            const T a = abs(s);
            const T m = a - T(2.0f) * floor(T(0.5f) * a);
            return select(m > T(1.0f), T(2.0f) - m, m);
        }
        case Wrap::Clamp:
        case Wrap::Black:
            return min(max(s, T(-far_coord)), T(1.0f + far_coord));
    }
    return s;
}

/// The slope (+1 or -1) of reduce_coord at s: -1 where mirror wrap reflects s (an odd tile
/// of |s|, or s < 0 in an even one), +1 otherwise and for every other wrap.
template <class T>
T reduce_slope(T s, Wrap w) {
    if (w != Wrap::Mirror) return T(1.0f);
    const T a = abs(s);
    const T m = a - T(2.0f) * floor(T(0.5f) * a);
    const T sign = select(s < T(0.0f), T(-1.0f), T(1.0f));
    return select(m > T(1.0f), -sign, sign);
}

/// The slope of reduce_coord at s: reduce_slope for mirror, 1 for periodic, and for clamp
/// and black 1 inside [-far_coord, 1 + far_coord] and 0 past it (where s is clamped). The
/// derivatives of a filtered result in s and t are its derivatives in the reduced
/// coordinates times these.
template <class T>
T coord_slope(T s, Wrap w, float far_coord) {
    switch (w) {
        case Wrap::Mirror:
            return reduce_slope(s, w);
        case Wrap::Clamp:
        case Wrap::Black:
            return select((s >= T(-far_coord)) & (s <= T(1.0f + far_coord)), T(1.0f), T(0.0f));
        default:
            return T(1.0f);
    }
}

/// A request reduced for its wrap modes, its footprint with it: where mirror wrap reflects
/// s (t), the u (v) row of J changes sign, so that a footprint that is oriented (aniso's
/// probe line, ewa's ellipse) is reflected together with its centre. Multiplying by +-1 is
/// exact, so a request and its mirror image reduce to the same bits.
template <class T>
void reduce_request(T& s, T& t, T& ux, T& vx, T& uy, T& vy, Wrap sw, Wrap tw, float far_coord) {
    if (sw == Wrap::Mirror) {
        const T k = reduce_slope(s, sw);
        ux = ux * k, uy = uy * k;
    }
    if (tw == Wrap::Mirror) {
        const T k = reduce_slope(t, tw);
        vx = vx * k, vy = vy * k;
    }
    s = reduce_coord(s, sw, far_coord);
    t = reduce_coord(t, tw, far_coord);
}

/// Nominal over real texel size of level l (of nlevels) along an axis of n0 texels:
/// n_l 2^l / n0, where n_l = max(1, floor(n0 / 2^l)) is the level's real size (the pyramid
/// halves rounding down), in (1/2, 1] and exactly 1 for a power of two. A footprint of E
/// level-0 texels covers E * level_scale / 2^l texels of level l. An axis that is one
/// texel across before the top level keeps the scale of its last level with more texels
/// (1 for an axis one texel wide from level 0): from there every level is the whole axis
/// along it, so it asks for coarser levels no more than it did (its texels taken as
/// doubling on, as a power of two's do), and the other axis goes on choosing the levels.
/// At the top level (1x1) an axis that gets there last has its real size, the whole axis.
inline float level_scale(int n0, int l, int nlevels) {
    if ((n0 & (n0 - 1)) == 0) return 1.0f;  // a power of two halves exactly: n 2^m = n0
    int m = 0, n = n0, prev = n0;
    while (m < l && n > 1) prev = n, n /= 2, ++m;
    if (n == 1 && m > 0 && m < nlevels - 1) n = prev, --m;            // one texel before the top
    return float(double(n) * double(uint64_t(1) << m) / double(n0));  // n 2^m, exact
}

/// The lower level and the blend toward the next from the real level sizes. lod0 is the
/// level of detail in nominal terms (as level_of_detail gives it) and lod_at(L), for
/// integer-valued L, the same footprint's level of detail with its axes scaled by level
/// L's level_scale (so lod_at(0) == lod0, and lod0 - 1 < lod_at(L) <= lod0). The chosen
/// level l is the one whose real texels the footprint fits: lod_at(l) >= l > lod_at(l + 1) - 1,
/// and the blend interpolates lod_at(.) - level linearly between l and l + 1. With
/// nominal sizes this is split_level, bit for bit.
template <class T, class LodAt>
void split_real_level(T lod0, int nlevels, LodAt&& lod_at, T& level, T& frac) {
    const T top = T(float(nlevels - 1));
    const T L = floor(min(max(lod0, T(0.0f)), top));
    const T at_L = lod_at(L);
    // lod_at(L) > lod0 - 1: the answer is L, or L - 1 where L's real texels are too coarse.
    const auto down = (at_L < L) & (L > T(0.0f));
    level = select(down, L - T(1.0f), L);
    const T other = lod_at(select(down, L - T(1.0f), min(L + T(1.0f), top)));
    const T lo = select(down, other, at_L), hi = select(down, at_L, other);
    // (lo - l) / ((lo - l) - (hi - l - 1)), written so that lo == hi gives lo - l exactly.
    const T f = (lo - level) / (T(1.0f) + (lo - hi));
    frac = select(level >= top, T(0.0f), min(max(f, T(0.0f)), T(1.0f)));
}

}  // namespace
}  // namespace batchtex::fpm
