// LEADR's masking-shadowing and BRDF on SIMD batches, beside LEAN's lobe evaluators
// (lean-inl.h), compiled once per ISA by lean_isa.cpp. Every function mirrors
// src/reference/leadr.cpp operation for operation (no FMA, -ffp-contract=off), except exp
// and erfc, as LEAN's do.
#pragma once

#include "kernels/lean-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

struct LeadrPair {
    F lx, ly, lz, vx, vy, vz, mul, muv, g;
    M valid;
};

BATCHTEX_HOT LeadrPair leadr_pair(const LobeB& b, const F (&l)[3], const F (&v)[3],
                                  bool height_correlated) {
    const F zero(0.0f), one(1.0f);
    const UnitPair u = unit_pair(l, v);  // invalid lanes are zeroed by the caller
    M valid = u.valid;
    LeadrPair p;
    p.lx = u.lx, p.ly = u.ly, p.lz = u.lz;
    p.vx = u.vx, p.vy = u.vy, p.vz = u.vz;
    p.mul = (p.lz + p.lx * b.bx) + p.ly * b.by;
    p.muv = (p.vz + p.vx * b.bx) + p.vy * b.by;
    valid = valid & (p.mul > zero) & (p.muv > zero);
    const F mul = xsimd::select(valid, p.mul, one), muv = xsimd::select(valid, p.muv, one);
    p.mul = mul, p.muv = muv;
    const F al = lobe_area(b, p.lx, p.ly, p.lz);
    const F av = lobe_area(b, p.vx, p.vy, p.vz);
    const F rl = xsimd::max(al / mul, one), rv = xsimd::max(av / muv, one);
    p.g = height_correlated ? one / ((rl + rv) - one) : (one / rl) * (one / rv);
    p.valid = valid;
    return p;
}

BATCHTEX_HOT F leadr_brdf_block(const LobeB& b, const F (&l)[3], const F (&v)[3], const F& f0,
                                bool height_correlated, bool radiance) {
    const F zero(0.0f), one(1.0f);
    const LeadrPair p = leadr_pair(b, l, v, height_correlated);
    F hx = p.lx + p.vx, hy = p.ly + p.vy, hz = p.lz + p.vz;
    const F ih = one / xsimd::sqrt(hx * hx + hy * hy + hz * hz);
    hx = hx * ih, hy = hy * ih, hz = hz * ih;
    const F vh = (p.vx * hx + p.vy * hy) + p.vz * hz;
    const F d = lobe_ndf(b, hx, hy, hz);
    const F c = xsimd::max(one - vh, zero);
    const F c2 = c * c;
    const F fr = f0 + (one - f0) * (c2 * c2 * c);
    F r = ((fr * d) * p.g) / (F(4.0f) * p.muv);
    if (!radiance) {
        const F np = xsimd::sqrt((one + b.bx * b.bx) + b.by * b.by);
        r = r * np / p.mul;
    }
    return xsimd::select(p.valid, r, zero);
}

void leadr_masking_kernel(const LeanKernelArgs& a) noexcept {
    run_lobe_pair(a, [&](const LobeB& b, const F(&l)[3], const F(&v)[3]) {
        const LeadrPair p = leadr_pair(b, l, v, a.height_correlated);
        return xsimd::select(p.valid, p.g, F(0.0f));
    });
}

void leadr_brdf_kernel(const LeanKernelArgs& a) noexcept {
    const F f0(a.f0);
    run_lobe_pair(a, [&](const LobeB& b, const F(&l)[3], const F(&v)[3]) {
        return leadr_brdf_block(b, l, v, f0, a.height_correlated, a.radiance);
    });
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
