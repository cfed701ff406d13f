// Scalar reference of LEAN's lobe, NDF, projected area and BRDF. Each line has a twin in
// src/kernels/lean-inl.h with the same operation order (this file is built with
// -ffp-contract=off, the kernels use no FMA here), so only exp and erfc differ.
#include "reference/lean.h"

#include <algorithm>
#include <cmath>

namespace batchtex::reference {

namespace {
constexpr float kInv2Pi = 0.159154943091895335769f;
constexpr float kInvSqrt2 = 0.707106781186547524401f;
constexpr float kInvSqrt2Pi = 0.398942280401432677940f;
constexpr float kMinDet = 1e-20f;
constexpr float kMinS2 = 1e-30f;

bool finite3(float x, float y, float z) {
    return std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
}
}  // namespace

LeanLobe lean_finish(float bx, float by, float mxx, float myy, float mxy, float s0) noexcept {
    float vxx = mxx - bx * bx;
    vxx = std::max(vxx, 0.0f) + s0;
    float vyy = myy - by * by;
    vyy = std::max(vyy, 0.0f) + s0;
    const float lim = 0.99f * std::sqrt(vxx * vyy);
    float cxy = mxy - bx * by;
    cxy = std::min(std::max(cxy, -lim), lim);
    return {bx, by, vxx, vyy, cxy};
}

LeanLobe lean_lobe_from_normal(float x, float y, float z, float s0, float min_nz) noexcept {
    const float len2 = x * x + y * y + z * z;
    float nx = 0.0f, ny = 0.0f, nz = 1.0f;
    if (len2 > 0.0f && std::isfinite(len2)) {
        const float inv = 1.0f / std::sqrt(len2);
        nx = x * inv, ny = y * inv, nz = z * inv;
        if (!(nz >= min_nz)) {
            const float r2 = nx * nx + ny * ny;
            const float sxy = std::sqrt(1.0f - min_nz * min_nz);
            if (r2 > 0.0f) {
                const float k = sxy / std::sqrt(r2);
                nx = nx * k, ny = ny * k;
            } else {
                nx = sxy, ny = 0.0f;
            }
            nz = min_nz;
        }
    }
    return {nx / nz, ny / nz, s0, s0, 0.0f};
}

float lean_ndf(const LeanLobe& b, float hx, float hy, float hz) noexcept {
    if (!(hz > 0.0f) || !finite3(hx, hy, hz)) return 0.0f;
    const float inv = 1.0f / hz;
    const float dx = hx * inv - b.bx, dy = hy * inv - b.by;
    const float det = std::max(b.sxx * b.syy - b.sxy * b.sxy, kMinDet);
    const float q = ((dx * dx) * b.syy - ((2.0f * dx) * dy) * b.sxy + (dy * dy) * b.sxx) / det;
    const float e = -0.5f * q;
    // A cut, not a floor: a grazing h (huge slope) gets 0, not tiny / cos^4 -> inf.
    if (!(e >= kLeanMinExponent)) return 0.0f;
    const float p22 = std::exp(e) * (kInv2Pi / std::sqrt(det));
    const float len2 = hx * hx + hy * hy + hz * hz;
    const float c2 = (hz * hz) / len2;
    return p22 / (c2 * c2);
}

float lean_projected_area(const LeanLobe& b, float wx, float wy, float wz) noexcept {
    const float mu = (wz + wx * b.bx) + wy * b.by;
    const float s2 = ((wx * wx) * b.sxx + ((2.0f * wx) * wy) * b.sxy) + (wy * wy) * b.syy;
    const float s = std::sqrt(std::max(s2, kMinS2));
    const float r = mu / s;
    const float cdf = 0.5f * std::erfc(-r * kInvSqrt2);
    const float pdf = std::exp(std::max(-0.5f * (r * r), kLeanMinExponent)) * kInvSqrt2Pi;
    return mu * cdf + s * pdf;
}

float lean_brdf(const LeanLobe& b, const float l[3], const float v[3], float f0,
                bool vcavity) noexcept {
    if (!(l[2] > 0.0f) || !(v[2] > 0.0f) || !finite3(l[0], l[1], l[2]) ||
        !finite3(v[0], v[1], v[2]))
        return 0.0f;
    const float il = 1.0f / std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    const float iv = 1.0f / std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const float lx = l[0] * il, ly = l[1] * il, lz = l[2] * il;
    const float vx = v[0] * iv, vy = v[1] * iv, vz = v[2] * iv;
    float hx = lx + vx, hy = ly + vy, hz = lz + vz;
    const float ih = 1.0f / std::sqrt(hx * hx + hy * hy + hz * hz);
    hx = hx * ih, hy = hy * ih, hz = hz * ih;
    const float vh = vx * hx + vy * hy + vz * hz;
    const float d = lean_ndf(b, hx, hy, hz);
    const float c = std::max(1.0f - vh, 0.0f);
    const float c2 = c * c;
    const float fr = f0 + (1.0f - f0) * (c2 * c2 * c);
    float g;
    if (vcavity) {
        g = std::min(1.0f, std::min(((2.0f * hz) * vz) / vh, ((2.0f * hz) * lz) / vh));
    } else {
        const float gl = lz / std::max(lean_projected_area(b, lx, ly, lz), lz);
        const float gv = vz / std::max(lean_projected_area(b, vx, vy, vz), vz);
        g = gl * gv;
    }
    return fr * d * g / (4.0f * lz * vz);
}

}  // namespace batchtex::reference
