// LEAN's lobe, NDF, projected area and BRDF on SIMD batches: one template source compiled
// once per ISA (lean_isa.cpp). Every function mirrors src/reference/lean.cpp operation for
// operation (no FMA, the TU is built with -ffp-contract=off), except exp (exp_fast, relative
// error < 2e-7) and erfc (xsimd's); tests/lean_test.cpp states the tolerance.
#pragma once

#include <cmath>

#include "base/filter_limits.h"
#include "kernels/lean_kernels.h"
#include "kernels/simd-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

constexpr float kLeanInv2Pi = 0.159154943091895335769f;
constexpr float kLeanInvSqrt2 = 0.707106781186547524401f;
constexpr float kLeanInvSqrt2Pi = 0.398942280401432677940f;

struct LobeB {
    F bx, by, sxx, syy, sxy;
};

BATCHTEX_HOT M finite_mask(const F& x) {
    return (x - x) == F(0.0f);
}  // NaN, +-Inf fail

BATCHTEX_HOT LobeB lobe_finish(const F& bx, const F& by, const F& mxx, const F& myy, const F& mxy,
                               const F& s0) {
    const F zero(0.0f);
    const F vxx = xsimd::max(mxx - bx * bx, zero) + s0;
    const F vyy = xsimd::max(myy - by * by, zero) + s0;
    const F lim = F(0.99f) * xsimd::sqrt(vxx * vyy);
    const F cxy = xsimd::min(xsimd::max(mxy - bx * by, -lim), lim);
    return {bx, by, vxx, vyy, cxy};
}

BATCHTEX_HOT F lobe_ndf(const LobeB& b, const F& hx, const F& hy, const F& hz) {
    const M valid = (hz > F(0.0f)) & finite_mask(hx) & finite_mask(hy) & finite_mask(hz);
    const F one(1.0f);
    const F hzs = xsimd::select(valid, hz, one);
    const F inv = one / hzs;
    const F dx = xsimd::select(valid, hx, F(0.0f)) * inv - b.bx;
    const F dy = xsimd::select(valid, hy, F(0.0f)) * inv - b.by;
    const F det = xsimd::max(b.sxx * b.syy - b.sxy * b.sxy, F(1e-20f));
    const F q = ((dx * dx) * b.syy - ((F(2.0f) * dx) * dy) * b.sxy + (dy * dy) * b.sxx) / det;
    const F e = F(-0.5f) * q;
    const M keep = valid & (e >= F(base::kLeanMinExponent));
    const F p22 = exp_fast(e) * (F(kLeanInv2Pi) / xsimd::sqrt(det));
    const F len2 = hx * hx + hy * hy + hz * hz;
    const F c2 = (hz * hz) / len2;
    return xsimd::select(keep, p22 / (c2 * c2), F(0.0f));
}

BATCHTEX_HOT F lobe_area(const LobeB& b, const F& wx, const F& wy, const F& wz) {
    const F mu = (wz + wx * b.bx) + wy * b.by;
    const F s2 = ((wx * wx) * b.sxx + ((F(2.0f) * wx) * wy) * b.sxy) + (wy * wy) * b.syy;
    const F s = xsimd::sqrt(xsimd::max(s2, F(1e-30f)));
    const F r = mu / s;
    const F cdf = F(0.5f) * xsimd::erfc(-r * F(kLeanInvSqrt2));
    const F pdf =
        exp_fast(xsimd::max(F(-0.5f) * (r * r), F(base::kLeanMinExponent))) * F(kLeanInvSqrt2Pi);
    return mu * cdf + s * pdf;
}

/// Light and view directions normalised, for the BRDFs: valid where both lie above the
/// surface and are finite. Invalid lanes compute on a harmless (0, 0, 1) pair and are
/// zeroed by the caller.
struct UnitPair {
    F lx, ly, lz, vx, vy, vz;
    M valid;
};

BATCHTEX_HOT UnitPair unit_pair(const F (&l)[3], const F (&v)[3]) {
    const F zero(0.0f), one(1.0f);
    M valid = (l[2] > zero) & (v[2] > zero);
    BATCHTEX_UNROLL for (int k = 0; k < 3; ++k) valid =
        valid & finite_mask(l[k]) & finite_mask(v[k]);
    F lv[3], vv[3];
    BATCHTEX_UNROLL for (int k = 0; k < 3; ++k) {
        lv[k] = xsimd::select(valid, l[k], k == 2 ? one : zero);
        vv[k] = xsimd::select(valid, v[k], k == 2 ? one : zero);
    }
    const F il = one / xsimd::sqrt(lv[0] * lv[0] + lv[1] * lv[1] + lv[2] * lv[2]);
    const F iv = one / xsimd::sqrt(vv[0] * vv[0] + vv[1] * vv[1] + vv[2] * vv[2]);
    return {lv[0] * il, lv[1] * il, lv[2] * il, vv[0] * iv, vv[1] * iv, vv[2] * iv, valid};
}

BATCHTEX_HOT F lobe_brdf(const LobeB& b, const F (&l)[3], const F (&v)[3], const F& f0,
                         bool vcavity) {
    const F zero(0.0f), one(1.0f);
    const UnitPair u = unit_pair(l, v);
    M valid = u.valid;
    const F lx = u.lx, ly = u.ly, lz = u.lz, vx = u.vx, vy = u.vy, vz = u.vz;
    F hx = lx + vx, hy = ly + vy, hz = lz + vz;
    const F ih = one / xsimd::sqrt(hx * hx + hy * hy + hz * hz);
    hx = hx * ih, hy = hy * ih, hz = hz * ih;
    const F vh = vx * hx + vy * hy + vz * hz;
    const F d = lobe_ndf(b, hx, hy, hz);
    const F c = xsimd::max(one - vh, zero);
    const F c2 = c * c;
    const F fr = f0 + (one - f0) * (c2 * c2 * c);
    F g;
    if (vcavity) {
        const F h2 = F(2.0f) * hz;
        g = xsimd::min(one, xsimd::min((h2 * vz) / vh, (h2 * lz) / vh));
    } else {
        const F gl = lz / xsimd::max(lobe_area(b, lx, ly, lz), lz);
        const F gv = vz / xsimd::max(lobe_area(b, vx, vy, vz), vz);
        g = gl * gv;
    }
    const F f = fr * d * g / (F(4.0f) * lz * vz);
    return xsimd::select(valid, f, zero);
}

/// Runs block(in, out) over n lanes of nin input and nout output streams; the tail goes
/// through the same block on a padded copy (pad[k] fills input k's unused lanes).
template <int NIn, int NOut, class Block>
BATCHTEX_HOT void lean_run(const float* const (&in)[NIn], const float (&pad)[NIn],
                           float* const (&out)[NOut], size_t n, Block&& block) {
    size_t i = 0;
    for (; i + W <= n; i += W) {
        F x[NIn], y[NOut];
        BATCHTEX_UNROLL for (int k = 0; k < NIn; ++k) x[k] = F::load_unaligned(in[k] + i);
        block(x, y);
        BATCHTEX_UNROLL for (int k = 0; k < NOut; ++k) y[k].store_unaligned(out[k] + i);
    }
    if (i == n) return;
    const size_t r = n - i;
    alignas(64) float tin[NIn][W], tout[NOut][W];
    for (int k = 0; k < NIn; ++k)
        for (int j = 0; j < W; ++j) tin[k][j] = size_t(j) < r ? in[k][i + j] : pad[k];
    F x[NIn], y[NOut];
    for (int k = 0; k < NIn; ++k) x[k] = F::load_aligned(tin[k]);
    block(x, y);
    for (int k = 0; k < NOut; ++k) {
        y[k].store_aligned(tout[k]);
        for (size_t j = 0; j < r; ++j) out[k][i + j] = tout[k][j];
    }
}

void lean_finish_kernel(float* lobes, size_t n, float s0) noexcept {
    float* const p[5] = {lobes, lobes + n, lobes + 2 * n, lobes + 3 * n, lobes + 4 * n};
    const float* const in[5] = {p[0], p[1], p[2], p[3], p[4]};
    const float pad[5] = {0, 0, 0, 0, 0};
    const F fs0(s0);
    lean_run<5, 5>(in, pad, p, n, [&](const F(&x)[5], F(&y)[5]) {
        const LobeB b = lobe_finish(x[0], x[1], x[2], x[3], x[4], fs0);
        y[0] = b.bx, y[1] = b.by, y[2] = b.sxx, y[3] = b.syy, y[4] = b.sxy;
    });
}

void lean_from_normals_kernel(const LeanKernelArgs& a) noexcept {
    const float* const in[3] = {a.ax, a.ay, a.az};
    const float pad[3] = {0, 0, 1};
    float* const out[5] = {a.out, a.out + a.n, a.out + 2 * a.n, a.out + 3 * a.n, a.out + 4 * a.n};
    const F s0(a.f0), min_nz(a.min_nz), sxy(std::sqrt(1.0f - a.min_nz * a.min_nz));
    lean_run<3, 5>(in, pad, out, a.n, [&](const F(&x)[3], F(&y)[5]) {
        const F zero(0.0f), one(1.0f);
        const F len2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
        const M valid = (len2 > zero) & finite_mask(len2);
        const F inv = one / xsimd::sqrt(xsimd::select(valid, len2, one));
        F nx = x[0] * inv, ny = x[1] * inv, nz = x[2] * inv;
        const M graze = valid & !(nz >= min_nz);
        const F r2 = nx * nx + ny * ny;
        const M has_xy = r2 > zero;
        const F k = sxy / xsimd::sqrt(xsimd::select(has_xy, r2, one));
        nx = xsimd::select(graze, xsimd::select(has_xy, nx * k, sxy), nx);
        ny = xsimd::select(graze, xsimd::select(has_xy, ny * k, zero), ny);
        nz = xsimd::select(graze, min_nz, nz);
        nx = xsimd::select(valid, nx, zero);
        ny = xsimd::select(valid, ny, zero);
        nz = xsimd::select(valid, nz, one);
        y[0] = nx / nz;
        y[1] = ny / nz;
        y[2] = s0;
        y[3] = s0;
        y[4] = zero;
    });
}

void lean_ndf_kernel(const LeanKernelArgs& a) noexcept {
    const float* const in[8] = {a.bx, a.by, a.sxx, a.syy, a.sxy, a.ax, a.ay, a.az};
    const float pad[8] = {0, 0, 1, 1, 0, 0, 0, 1};
    float* const out[1] = {a.out};
    lean_run<8, 1>(in, pad, out, a.n, [](const F(&x)[8], F(&y)[1]) {
        y[0] = lobe_ndf({x[0], x[1], x[2], x[3], x[4]}, x[5], x[6], x[7]);
    });
}

void lean_area_kernel(const LeanKernelArgs& a) noexcept {
    const float* const in[8] = {a.bx, a.by, a.sxx, a.syy, a.sxy, a.ax, a.ay, a.az};
    const float pad[8] = {0, 0, 1, 1, 0, 0, 0, 1};
    float* const out[1] = {a.out};
    lean_run<8, 1>(in, pad, out, a.n, [](const F(&x)[8], F(&y)[1]) {
        y[0] = lobe_area({x[0], x[1], x[2], x[3], x[4]}, x[5], x[6], x[7]);
    });
}

/// a.out[i] = fn(lobe, l, v) over the lobe channels and the two directions a holds (l in
/// ax, ay, az; v in vx, vy, vz): the layout of every BRDF-like kernel.
template <class Fn>
void run_lobe_pair(const LeanKernelArgs& a, Fn&& fn) {
    const float* const in[11] = {a.bx, a.by, a.sxx, a.syy, a.sxy, a.ax,
                                 a.ay, a.az, a.vx,  a.vy,  a.vz};
    const float pad[11] = {0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 1};
    float* const out[1] = {a.out};
    lean_run<11, 1>(in, pad, out, a.n, [&](const F(&x)[11], F(&y)[1]) {
        const F l[3] = {x[5], x[6], x[7]}, v[3] = {x[8], x[9], x[10]};
        y[0] = fn(LobeB{x[0], x[1], x[2], x[3], x[4]}, l, v);
    });
}

void lean_brdf_kernel(const LeanKernelArgs& a) noexcept {
    const F f0(a.f0);
    run_lobe_pair(a, [&](const LobeB& b, const F(&l)[3], const F(&v)[3]) {
        return lobe_brdf(b, l, v, f0, a.vcavity);
    });
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
