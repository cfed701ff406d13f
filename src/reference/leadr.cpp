// Scalar reference of LEADR's masking-shadowing and BRDF. Each line has a twin in
// src/kernels/leadr-inl.h with the same operation order (this file is built with
// -ffp-contract=off, the kernels use no FMA here), so only exp and erfc differ.
#include "reference/leadr.h"

#include <algorithm>
#include <cmath>

namespace batchtex::reference {

namespace {

bool finite3(const float w[3]) {
    return std::isfinite(w[0]) && std::isfinite(w[1]) && std::isfinite(w[2]);
}

// The unit directions, h, and the masking term; false where the pair is invalid.
struct Pair {
    float lx, ly, lz, vx, vy, vz, mul, muv, g;
};

bool make_pair(const LeanLobe& b, const float l[3], const float v[3], bool height_correlated,
               Pair& p) {
    if (!(l[2] > 0.0f) || !(v[2] > 0.0f) || !finite3(l) || !finite3(v)) return false;
    const float il = 1.0f / std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    const float iv = 1.0f / std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    p.lx = l[0] * il, p.ly = l[1] * il, p.lz = l[2] * il;
    p.vx = v[0] * iv, p.vy = v[1] * iv, p.vz = v[2] * iv;
    // Signed projected area of the mean plane seen from w, per unit geometric area.
    p.mul = (p.lz + p.lx * b.bx) + p.ly * b.by;
    p.muv = (p.vz + p.vx * b.bx) + p.vy * b.by;
    if (!(p.mul > 0.0f) || !(p.muv > 0.0f)) return false;
    const float al = lean_projected_area(b, p.lx, p.ly, p.lz);
    const float av = lean_projected_area(b, p.vx, p.vy, p.vz);
    // A / mu = 1 + Lambda >= 1 (A is the one-sided area, mu the signed one).
    const float rl = std::max(al / p.mul, 1.0f), rv = std::max(av / p.muv, 1.0f);
    p.g = height_correlated ? 1.0f / ((rl + rv) - 1.0f) : (1.0f / rl) * (1.0f / rv);
    return true;
}

}  // namespace

float leadr_masking(const LeanLobe& b, const float l[3], const float v[3],
                    bool height_correlated) noexcept {
    Pair p;
    return make_pair(b, l, v, height_correlated, p) ? p.g : 0.0f;
}

float leadr_brdf(const LeanLobe& b, const float l[3], const float v[3], float f0,
                 bool height_correlated, bool radiance) noexcept {
    Pair p;
    if (!make_pair(b, l, v, height_correlated, p)) return 0.0f;
    float hx = p.lx + p.vx, hy = p.ly + p.vy, hz = p.lz + p.vz;
    const float ih = 1.0f / std::sqrt(hx * hx + hy * hy + hz * hz);
    hx = hx * ih, hy = hy * ih, hz = hz * ih;
    const float vh = (p.vx * hx + p.vy * hy) + p.vz * hz;
    const float d = lean_ndf(b, hx, hy, hz);
    const float c = std::max(1.0f - vh, 0.0f);
    const float c2 = c * c;
    const float fr = f0 + (1.0f - f0) * (c2 * c2 * c);
    // Radiance per unit irradiance: F D G2 / (4 mu_v). The BRDF w.r.t. the mean normal
    // n_p = (Bx, By, 1) / sqrt(1 + |B|^2) divides that by l . n_p = mu_l / sqrt(1 + |B|^2).
    const float r = ((fr * d) * p.g) / (4.0f * p.muv);
    if (radiance) return r;
    const float np = std::sqrt((1.0f + b.bx * b.bx) + b.by * b.by);
    return r * np / p.mul;
}

}  // namespace batchtex::reference
