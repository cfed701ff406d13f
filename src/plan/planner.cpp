#include "plan/planner.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "batchtex/footprint.h"

#include "base/footprint_math.h"
#include "plan/morton.h"

namespace batchtex::plan {

bool plan_pays(const TextureOpt& opt) noexcept {
    return opt.filter == Filter::Aniso || opt.filter == Filter::EWA;
}

void classify(const TextureOpt& opt, int width0, int height0, const float* dsdx, const float* dtdx,
              const float* dsdy, const float* dtdy, size_t n, uint8_t* bucket) noexcept {
    const float w = float(width0), h = float(height0);
    const double max_aniso = opt.anisotropic >= 1 ? std::min(opt.anisotropic, 64.0f) : 1.0f;
    // Routing is exact for trilinear (it reduces to bilinear on level 0 there); for ewa it
    // is the better filter where texels are magnified 2x or more (measured on the ground
    // plane: RMSE 0.00653 routed vs 0.00690 all-ewa; routing everything under one texel
    // gave 0.00765). Not with a positive bias, which can move trilinear to level 1. Aniso
    // is not routed: it blurs magnified footprints as the truth does, and bilinear there
    // measured worse at every threshold that routed anything (white-noise plane: 0.01518
    // all-aniso, 0.01616 routing major <= 0.5, 0.02626 major <= 1).
    const bool route = opt.auto_filter && opt.lod_bias <= 0.0f &&
                       (opt.filter == Filter::Trilinear || opt.filter == Filter::EWA);
    // aniso's probes are one texel of the level apart: a bias of -1 doubles their count
    // (until fpm::aniso_max_probes raises the level).
    const double probe_scale = opt.filter == Filter::Aniso ? std::exp2(-double(opt.lod_bias)) : 1.0;
    const double route_major2 = opt.filter == Filter::EWA ? kEwaRouteMajor * kEwaRouteMajor : 1.0;
    for (size_t i = 0; i < n; ++i) {
        const double ux = fpm::sanitize_derivative(dsdx[i]) * w,
                     vx = fpm::sanitize_derivative(dtdx[i]) * h;
        const double uy = fpm::sanitize_derivative(dsdy[i]) * w,
                     vy = fpm::sanitize_derivative(dtdy[i]) * h;
        // |J|^2 = major^2 + minor^2 and |det J| = major minor.
        const double fro = ux * ux + vx * vx + uy * uy + vy * vy;
        const double det = std::abs(ux * vy - uy * vx);
        // major^2 >= |J|^2 / 2: only small footprints need the exact major axis.
        if (route && fro <= 2.0 * route_major2 &&
            0.5 * (fro + std::sqrt(std::max(0.0, fro * fro - 4.0 * det * det))) <= route_major2) {
            bucket[i] = 0;
            continue;
        }
        // Work grows with the clamped eccentricity e = major / minor (aniso's probe count is
        // about 2 e, times 2^-bias up to its cap; ewa's ellipse length in texels of its
        // level); |J|^2 / det = e + 1/e is within 2x of it. Bucket 1 + floor(log2), from
        // the exponent bits.
        const double ecc =
            det > 0 ? std::clamp(fro / det * probe_scale, 1.0, max_aniso) : max_aniso;
        uint64_t bits;
        std::memcpy(&bits, &ecc, 8);
        const int e = int((bits >> 52) & 0x7ff) - 1023;  // ecc >= 1: e >= 0
        bucket[i] = uint8_t(std::min(1 + std::max(e, 0), kBuckets - 1));
    }
}

bool sort_pays(const uint8_t* bucket, size_t n, int lanes) noexcept {
    if (lanes <= 1) return false;
    // A SIMD block costs its dearest lane; sorted, blocks are (nearly) uniform.
    auto cost = [](int b) { return b == 0 ? 1.0 : double(1 << (b - 1)); };
    double unsorted = 0, sorted = 0;
    size_t count[kBuckets] = {};
    for (size_t i = 0; i < n; i += size_t(lanes)) {
        int worst = 0;
        for (size_t j = i; j < std::min(n, i + lanes); ++j) {
            worst = std::max(worst, int(bucket[j]));
            ++count[bucket[j]];
        }
        unsorted += cost(worst);
    }
    for (int b = 0; b < kBuckets; ++b) sorted += double((count[b] + lanes - 1) / lanes) * cost(b);
    return unsorted > kSortGain * sorted;
}

void sort_by_bucket(const uint8_t* bucket, size_t n, uint32_t* order,
                    uint32_t start[kBuckets + 1]) noexcept {
    uint32_t count[kBuckets] = {};
    for (size_t i = 0; i < n; ++i) ++count[bucket[i]];
    start[0] = 0;
    for (int b = 0; b < kBuckets; ++b) start[b + 1] = start[b] + count[b];
    uint32_t next[kBuckets];
    std::copy(start, start + kBuckets, next);
    for (size_t i = 0; i < n; ++i) order[next[bucket[i]]++] = uint32_t(i);
}

}  // namespace batchtex::plan

namespace batchtex::plan {

void sort_by_bucket_and_locality(const uint8_t* bucket, const float* s, const float* t, size_t n,
                                 uint32_t* order, uint32_t* scratch,
                                 uint32_t start[kBuckets + 1]) noexcept {
    // Key: bucket (3 bits) above the Morton cell (12 bits), kept in the top of `order`'s
    // companion: keys first go to scratch, then an LSD radix sort in two 8-bit passes.
    uint32_t count_lo[256] = {}, count_hi[256] = {}, c[kBuckets] = {};
    for (size_t i = 0; i < n; ++i) {
        const uint32_t k = uint32_t(bucket[i]) << 12 | morton_cell(s[i], t[i]);
        scratch[i] = k;
        ++count_lo[k & 0xff];
        ++count_hi[k >> 8];
        ++c[bucket[i]];
    }
    uint32_t sum = 0;
    for (uint32_t& x : count_lo) sum += x, x = sum - x;
    sum = 0;
    for (uint32_t& x : count_hi) sum += x, x = sum - x;
    // Pass 1 by the low byte into order; pass 2 by the high byte back, stable.
    for (size_t i = 0; i < n; ++i) order[count_lo[scratch[i] & 0xff]++] = uint32_t(i);
    std::vector<uint32_t> tmp(order, order + n);
    for (size_t j = 0; j < n; ++j) {
        const uint32_t i = tmp[j];
        order[count_hi[scratch[i] >> 8]++] = i;
    }
    start[0] = 0;
    for (int b = 0; b < kBuckets; ++b) start[b + 1] = start[b] + c[b];
}

}  // namespace batchtex::plan
