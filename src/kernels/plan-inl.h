// The planner's buckets of aniso and ewa requests (plan::classify in src/plan/planner.cpp,
// the reference) and the whole-batch sort's keys (plan::batch_keys in
// src/plan/batch_order.cpp) in SIMD blocks: the same float operations in the same order (no
// contraction; the scalar code's comparisons and NaN rules as selects), so that every
// request gets the reference's bucket and key. Compiled once per ISA by kernels_isa.cpp.
#pragma once

#include <cstring>

#include "base/filter_limits.h"
#include "base/footprint_math.h"
#include "kernels/kernel_args.h"
#include "kernels/simd-inl.h"
#include "plan/planner.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

/// std::min(a, b) and std::max(a, b): b where b < a (a < b), else a, NaNs included.
BATCHTEX_HOT F std_min(const F& a, const F& b) {
    return xsimd::select(b < a, b, a);
}
BATCHTEX_HOT F std_max(const F& a, const F& b) {
    return xsimd::select(a < b, b, a);
}

/// floor(2 log2 x) clamped to [0, kShapeClasses): the exponent of x^2; 0 below 1 and NaN.
BATCHTEX_HOT I shape_class_of(const F& x) {
    const F x2 = x * x;
    const I e = ((xsimd::bitwise_cast<I>(x2) >> 23) & I(0xff)) - I(127);
    return xsimd::select(xsimd::bool_cast(x2 >= F(1.0f)), xsimd::min(e, I(plan::kShapeClasses - 1)),
                         I(0));
}

/// 2^floor(log2 x) of x >= 1, from its exponent bits.
BATCHTEX_HOT F pow2_floor_of(const F& x) {
    return xsimd::bitwise_cast<F>(xsimd::bitwise_cast<I>(x) & I(int32_t(0xff800000u)));
}

/// The footprint's squared semi-axes and the major axis' squared direction components
/// (planner.cpp's shape_of).
struct ShapeBlock {
    F major2, minor2, du2, dv2;
};

BATCHTEX_HOT ShapeBlock shape_block(const F& ux, const F& vx, const F& uy, const F& vy) {
    const F A = ux * ux + uy * uy, B = ux * vx + uy * vy, C = vx * vx + vy * vy;
    const F r = xsimd::sqrt((A - C) * (A - C) + F(4.0f) * B * B);
    const F cos2 = xsimd::select(r > F(0.0f), (A - C) / r, F(1.0f));
    return {F(0.5f) * (A + C + r), std_max(F(0.5f) * (A + C - r), F(0.0f)),
            F(0.5f) * (F(1.0f) + cos2), F(0.5f) * (F(1.0f) - cos2)};
}

/// Aniso's bucket (planner.cpp's aniso_bucket): its probes over both lines.
BATCHTEX_HOT I aniso_bucket_block(const ShapeBlock& e, const ClassifyArgs& k) {
    const F nmax(k.nmax), top_texel(k.top_texel), one(1.0f);
    const F minor2 = std_min(std_max(e.minor2, e.major2 * F(k.inv_aniso2)), e.major2);
    const F length = F(0.5f) * xsimd::sqrt(e.major2 - minor2) * F(1.0f / fpm::kAnisoLineStd);
    const F size = std_max(xsimd::sqrt(minor2 + one) * F(k.exp2_bias), length / nmax);
    const F texel = std_min(std_max(size, one), top_texel);
    const F level_texel = pow2_floor_of(texel);
    const F lower = std_min(std_max(xsimd::ceil(length / level_texel), one), nmax);
    const F upper =
        xsimd::select(texel < top_texel, xsimd::ceil(length / (F(2.0f) * level_texel)), F(0.0f));
    return I(1) +
           I(plan::kShapeClasses) * shape_class_of(lower + std_min(std_max(upper, one), lower));
}

/// EWA's bucket (planner.cpp's ewa_bucket): its rows and widest row on its lower level.
BATCHTEX_HOT I ewa_bucket_block(const ShapeBlock& e, const ClassifyArgs& k) {
    const F top_texel(k.top_texel);
    const F minor2 = std_max(e.minor2, e.major2 * F(k.inv_aniso2));
    const F size = xsimd::sqrt(minor2) * F(k.exp2_bias);
    const F texel = std_min(pow2_floor_of(std_max(size, F(1.0f))), top_texel);
    const F cap = xsimd::select(texel == top_texel, F(float(base::kEwaMaxAxisTop)),
                                F(float(base::kEwaMaxAxis)));
    const F s2 = F(1.0f) / (texel * texel), cap2 = cap * cap;
    const F l1 = F(0.25f) * std_min(e.major2 * s2, cap2),
            l2 = F(0.25f) * std_min(minor2 * s2, cap2);
    const F suu = l1 * e.du2 + l2 * e.dv2 + F(0.25f), svv = l1 * e.dv2 + l2 * e.du2 + F(0.25f);
    const F suv2 = (l1 - l2) * (l1 - l2) * e.du2 * e.dv2;
    const F qmax(float(2.0 * base::kEwaCutoff));
    const F rows = F(2.0f) * xsimd::sqrt(qmax * svv) + F(1.0f);
    const F span = F(2.0f) * xsimd::sqrt(qmax * std_max(suu * svv - suv2, F(0.0f)) / svv) + F(1.0f);
    return I(1) + I(plan::kShapeClasses) * shape_class_of(rows) + shape_class_of(span);
}

/// The Jacobian in level-0 texels of W requests from their derivatives at d[0..3] (dsdx,
/// dtdx, dsdy, dtdy), sanitised as every filter path does.
struct JacobianBlock {
    F ux, vx, uy, vy;
};
BATCHTEX_HOT JacobianBlock texel_jacobian_block(float width0, float height0,
                                                const float* const d[4]) {
    const F w(width0), h(height0);
    return {fpm::sanitize_derivative(F::load_unaligned(d[0])) * w,
            fpm::sanitize_derivative(F::load_unaligned(d[1])) * h,
            fpm::sanitize_derivative(F::load_unaligned(d[2])) * w,
            fpm::sanitize_derivative(F::load_unaligned(d[3])) * h};
}

/// The buckets of W requests from their derivatives at d[0..3].
template <Filter Fl>
BATCHTEX_HOT void classify_block(const ClassifyArgs& k, const float* const d[4], uint8_t* out) {
    const JacobianBlock j = texel_jacobian_block(k.width0, k.height0, d);
    const ShapeBlock e = shape_block(j.ux, j.vx, j.uy, j.vy);
    const I b = Fl == Filter::Aniso ? aniso_bucket_block(e, k) : ewa_bucket_block(e, k);
    alignas(64) int32_t lanes[W];
    b.store_aligned(lanes);
    BATCHTEX_UNROLL for (int l = 0; l < W; ++l) out[l] = uint8_t(lanes[l]);
}

template <Filter Fl>
void classify_range_of(const ClassifyArgs& k, size_t n) noexcept {
    size_t i = 0;
    for (; i + W <= n; i += W) {
        const float* const d[4] = {k.dsdx + i, k.dtdx + i, k.dsdy + i, k.dtdy + i};
        classify_block<Fl>(k, d, k.bucket + i);
    }
    if (i == n) return;
    // The tail through the same block on a zero-padded copy.
    alignas(64) float pad[4][W] = {};
    const float* const src[4] = {k.dsdx, k.dtdx, k.dsdy, k.dtdy};
    for (int c = 0; c < 4; ++c) std::memcpy(pad[c], src[c] + i, (n - i) * sizeof(float));
    const float* const d[4] = {pad[0], pad[1], pad[2], pad[3]};
    uint8_t out[W];
    classify_block<Fl>(k, d, out);
    std::memcpy(k.bucket + i, out, n - i);
}

/// The table entry: aniso's or ewa's buckets of requests [0, n).
void classify_range(const ClassifyArgs& k, size_t n) noexcept {
    if (k.filter == Filter::EWA)
        classify_range_of<Filter::EWA>(k, n);
    else
        classify_range_of<Filter::Aniso>(k, n);
}

// ---- the whole-batch sort's keys -------------------------------------------------------

/// batch_order.cpp's level_of: floor(log2) of max(minor, major / anisotropic) in level-0
/// texels, 0..15, from |J|^2 and |det J|.
BATCHTEX_HOT I batch_level_of(const F& ux, const F& vx, const F& uy, const F& vy,
                              float inv_aniso2) {
    const F zero(0.0f), one(1.0f);
    const F fro = ux * ux + vx * vx + uy * uy + vy * vy;
    const F det = xsimd::abs(ux * vy - uy * vx);
    const F disc = fro * fro - F(4.0f) * det * det;
    const F major2 = F(0.5f) * (fro + xsimd::sqrt(xsimd::select(disc > zero, disc, zero)));
    const F minor2 = det * det / xsimd::select(major2 > zero, major2, one);
    const F a = major2 * F(inv_aniso2);
    F size2 = xsimd::select(minor2 > a, minor2, a);
    size2 = xsimd::select(size2 > one, size2, one);                          // NaN too
    const I e = ((xsimd::bitwise_cast<I>(size2) >> 23) & I(0xff)) - I(127);  // >= 0
    return xsimd::min(e >> 1, I(15));
}

/// morton.h's cell64: the cell 0..63 of v within its repeat, 0 for NaN and +-Inf.
BATCHTEX_HOT I cell64_of(const F& v) {
    const F x = (v - xsimd::floor(v)) * F(64.0f);
    return xsimd::select(xsimd::bool_cast((x >= F(0.0f)) & (x < F(64.0f))), xsimd::to_int(x), I(0));
}

/// morton.h's spread6: the low 6 bits of x spread to the even bits.
BATCHTEX_HOT I spread6_of(I x) {
    x = x & I(0x3f);
    x = (x | (x << 4)) & I(0x30f);
    x = (x | (x << 2)) & I(0x1333);
    return (x | (x << 1)) & I(0x1555);
}

/// The keys of W requests at offset i of k's arrays (or of the padded copies p).
BATCHTEX_HOT void batch_key_block(const BatchKeyArgs& k, const float* const p[6], uint16_t* out) {
    const JacobianBlock j = texel_jacobian_block(k.width0, k.height0, p + 2);
    const I key = (batch_level_of(j.ux, j.vx, j.uy, j.vy, k.inv_aniso2) << 12) |
                  spread6_of(cell64_of(F::load_unaligned(p[0]))) |
                  (spread6_of(cell64_of(F::load_unaligned(p[1]))) << 1);
    alignas(64) int32_t lanes[W];
    key.store_aligned(lanes);
    BATCHTEX_UNROLL for (int l = 0; l < W; ++l) out[l] = uint16_t(lanes[l]);
}

/// The table entry: the keys of requests [0, n).
void batch_keys_range(const BatchKeyArgs& k, size_t n) noexcept {
    const float* const src[6] = {k.s, k.t, k.dsdx, k.dtdx, k.dsdy, k.dtdy};
    size_t i = 0;
    for (; i + W <= n; i += W) {
        const float* const p[6] = {src[0] + i, src[1] + i, src[2] + i,
                                   src[3] + i, src[4] + i, src[5] + i};
        batch_key_block(k, p, k.keys + i);
    }
    if (i == n) return;
    alignas(64) float pad[6][W] = {};
    for (int c = 0; c < 6; ++c) std::memcpy(pad[c], src[c] + i, (n - i) * sizeof(float));
    const float* const p[6] = {pad[0], pad[1], pad[2], pad[3], pad[4], pad[5]};
    uint16_t out[W];
    batch_key_block(k, p, out);
    std::memcpy(k.keys + i, out, (n - i) * sizeof(uint16_t));
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
