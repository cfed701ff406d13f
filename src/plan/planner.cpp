#include "plan/planner.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include "batchtex/footprint.h"

#include "base/filter_limits.h"
#include "base/footprint_math.h"
#include "plan/morton.h"

namespace batchtex::plan {

bool plan_pays(const TextureOpt& opt) noexcept {
    return opt.filter == Filter::Aniso || opt.filter == Filter::EWA;
}

namespace {

// floor(2 log2 x) clamped to [0, kShapeClasses): the exponent of x^2 (x >= 1; smaller, and
// NaN, are class 0).
int shape_class(float x) {
    const float x2 = x * x;
    if (!(x2 >= 1.0f)) return 0;
    uint32_t bits;
    std::memcpy(&bits, &x2, 4);
    return std::min(int((bits >> 23) & 0xff) - 127, kShapeClasses - 1);
}

int shape_bucket(int r, int c) {
    return 1 + kShapeClasses * r + c;
}

// The footprint's ellipse in level-0 texels from J J^T = [[A, B], [B, C]]: squared semi-axes
// and the major axis' squared direction components (du^2 = (1 + cos 2 theta) / 2), in closed
// form (no eigenvector, no trigonometry: the classes need no more than a few percent).
struct Shape {
    float major2, minor2, du2, dv2;
};

Shape shape_of(float ux, float vx, float uy, float vy) {
    const float A = ux * ux + uy * uy, B = ux * vx + uy * vy, C = vx * vx + vy * vy;
    const float r = std::sqrt((A - C) * (A - C) + 4.0f * B * B);
    const float cos2 = r > 0.0f ? (A - C) / r : 1.0f;
    const float major2 = 0.5f * (A + C + r);
    return {major2, std::max(0.5f * (A + C - r), 0.0f), 0.5f * (1.0f + cos2), 0.5f * (1.0f - cos2)};
}

// 2^floor(log2 x) of x >= 1, from its exponent bits.
float pow2_floor(float x) {
    uint32_t bits;
    std::memcpy(&bits, &x, 4);
    bits &= 0xff800000u;
    float p;
    std::memcpy(&p, &bits, 4);
    return p;
}

// Aniso's probes over both its lines, as fpm::aniso_plan counts them (nominal level sizes,
// the tent of one level-0 texel): the line of 0.5 sqrt(major^2 - minor^2) / kAnisoLineStd
// over the lower level's texel and over the upper's.
int aniso_bucket(const Shape& e, const ShapeLimits& k) {
    const float nmax = k.nmax, top_texel = k.top_texel;
    const float minor2 = std::min(std::max(e.minor2, e.major2 * k.inv_aniso2), e.major2);
    const float length = 0.5f * std::sqrt(e.major2 - minor2) * (1.0f / fpm::kAnisoLineStd);
    const float size = std::max(std::sqrt(minor2 + 1.0f) * k.exp2_bias, length / nmax);
    const float texel = std::min(std::max(size, 1.0f), top_texel);
    const float level_texel = pow2_floor(texel);
    const float lower = std::min(std::max(std::ceil(length / level_texel), 1.0f), nmax);
    const float upper = texel < top_texel ? std::ceil(length / (2.0f * level_texel)) : 0.0f;
    return shape_bucket(shape_class(lower + std::min(std::max(upper, 1.0f), lower)), 0);
}

// EWA's rows and widest row on its lower level, as the kernels' ewa_at lays the ellipse out
// (nominal level sizes): the covariance 0.25 diag(a1^2, a2^2) rotated, plus the texel's 0.25.
int ewa_bucket(const Shape& e, const ShapeLimits& k) {
    const float top_texel = k.top_texel;
    const float minor2 = std::max(e.minor2, e.major2 * k.inv_aniso2);
    const float size = std::sqrt(minor2) * k.exp2_bias;
    const float texel = std::min(pow2_floor(std::max(size, 1.0f)), top_texel);
    const float cap = float(texel == top_texel ? base::kEwaMaxAxisTop : base::kEwaMaxAxis);
    const float s2 = 1.0f / (texel * texel), cap2 = cap * cap;
    const float l1 = 0.25f * std::min(e.major2 * s2, cap2),
                l2 = 0.25f * std::min(minor2 * s2, cap2);
    const float suu = l1 * e.du2 + l2 * e.dv2 + 0.25f, svv = l1 * e.dv2 + l2 * e.du2 + 0.25f;
    const float suv2 = (l1 - l2) * (l1 - l2) * e.du2 * e.dv2;
    const float qmax = float(2.0 * base::kEwaCutoff);
    const float rows = 2.0f * std::sqrt(qmax * svv) + 1.0f;
    const float span = 2.0f * std::sqrt(qmax * std::max(suu * svv - suv2, 0.0f) / svv) + 1.0f;
    return shape_bucket(shape_class(rows), shape_class(span));
}

// A bucket's work relative to bucket 1's; a block costs what its lanes' largest r and
// largest c together cost: 2^((r + c) / 2), from a table (sort_pays runs once a chunk, and
// a call of a few requests is one chunk).
double bucket_cost(int r, int c) {
    static const auto table = [] {
        std::array<double, 2 * kShapeClasses - 1> t{};
        for (size_t k = 0; k < t.size(); ++k) t[k] = std::exp2(0.5 * double(k));
        return t;
    }();
    return table[size_t(r + c)];
}

}  // namespace

ShapeLimits shape_limits(const TextureOpt& opt, int nlevels) noexcept {
    const float max_aniso =
        opt.anisotropic >= 1 ? std::min(opt.anisotropic, base::kMaxAnisotropy) : 1.0f;
    return {1.0f / (max_aniso * max_aniso), fpm::aniso_max_probes(max_aniso),
            std::exp2(opt.lod_bias), std::ldexp(1.0f, std::max(nlevels - 1, 0))};
}

bool routes(const TextureOpt& opt) noexcept {
    return opt.auto_filter && opt.lod_bias <= 0.0f &&
           (opt.filter == Filter::Trilinear || opt.filter == Filter::EWA);
}

void classify(const TextureOpt& opt, int width0, int height0, int nlevels, const float* dsdx,
              const float* dtdx, const float* dsdy, const float* dtdy, size_t n,
              uint8_t* bucket) noexcept {
    const float w = float(width0), h = float(height0);
    const ShapeLimits limits = shape_limits(opt, nlevels);
    // Routing is exact for trilinear (it reduces to bilinear on level 0 there); for ewa it
    // is the better filter where texels are magnified 2x or more (measured on the ground
    // plane: RMSE 0.00653 routed vs 0.00690 all-ewa; routing everything under one texel
    // gave 0.00765). Not with a positive bias, which can move trilinear to level 1. Aniso
    // is not routed: it blurs magnified footprints as the truth does, and bilinear there
    // measured worse at every threshold that routed anything (white-noise plane: 0.01518
    // all-aniso, 0.01616 routing major <= 0.5, 0.02626 major <= 1).
    const bool route = routes(opt);
    const double route_major2 = opt.filter == Filter::EWA ? kEwaRouteMajor * kEwaRouteMajor : 1.0;
    for (size_t i = 0; i < n; ++i) {
        const float ux = fpm::sanitize_derivative(dsdx[i]) * w,
                    vx = fpm::sanitize_derivative(dtdx[i]) * h;
        const float uy = fpm::sanitize_derivative(dsdy[i]) * w,
                    vy = fpm::sanitize_derivative(dtdy[i]) * h;
        if (route) {
            // |J|^2 = major^2 + minor^2 and |det J| = major minor; major^2 >= |J|^2 / 2:
            // only small footprints need the exact major axis.
            const double fro =
                double(ux) * ux + double(vx) * vx + double(uy) * uy + double(vy) * vy;
            const double det = std::abs(double(ux) * vy - double(uy) * vx);
            if (fro <= 2.0 * route_major2 &&
                0.5 * (fro + std::sqrt(std::max(0.0, fro * fro - 4.0 * det * det))) <=
                    route_major2) {
                bucket[i] = 0;
                continue;
            }
        }
        switch (opt.filter) {
            case Filter::Aniso:
                bucket[i] = uint8_t(aniso_bucket(shape_of(ux, vx, uy, vy), limits));
                break;
            case Filter::EWA:
                bucket[i] = uint8_t(ewa_bucket(shape_of(ux, vx, uy, vy), limits));
                break;
            default:  // the same work in every lane
                bucket[i] = uint8_t(shape_bucket(0, 0));
        }
    }
}

bool sort_pays(const uint8_t* bucket, size_t n, int lanes) noexcept {
    if (lanes <= 1) return false;
    // Each bucket's (r, c) and cost, from a table: a set's runs of a few dozen requests each
    // ask, so this is per call, not per chunk.
    struct BucketShape {
        uint8_t r, c;
        double cost;
    };
    static const auto shapes = [] {
        std::array<BucketShape, kBuckets> t{};
        for (int b = 0; b < kBuckets; ++b) {
            const int r = b == 0 ? 0 : (b - 1) / kShapeClasses;
            const int c = b == 0 ? 0 : (b - 1) % kShapeClasses;
            t[size_t(b)] = {uint8_t(r), uint8_t(c), bucket_cost(r, c)};
        }
        return t;
    }();
    // A SIMD block costs its lanes' largest r with their largest c; sorted, blocks are
    // (nearly) uniform: each request costs its bucket's share of a block (in whole blocks
    // of a bucket as a chunk fills them: a probe of a few blocks spreads over more buckets
    // than it fills).
    double unsorted = 0, sorted = 0;
    for (size_t i = 0; i < n; i += size_t(lanes)) {
        int rmax = 0, cmax = 0;
        for (size_t j = i; j < std::min(n, i + lanes); ++j) {
            const BucketShape& e = shapes[bucket[j]];
            rmax = std::max(rmax, int(e.r)), cmax = std::max(cmax, int(e.c));
            sorted += e.cost;
        }
        unsorted += bucket_cost(rmax, cmax);
    }
    return unsorted > kSortGain * sorted / double(lanes);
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
    // Key: bucket (8 bits) above the Morton cell (12 bits): keys first go to scratch, then
    // an LSD radix sort in two 10-bit passes.
    static_assert(kBuckets <= 256, "bucket keys are 8 bits");
    uint32_t count_lo[1024] = {}, count_hi[1024] = {}, c[kBuckets] = {};
    for (size_t i = 0; i < n; ++i) {
        const uint32_t k = uint32_t(bucket[i]) << 12 | morton_cell(s[i], t[i]);
        scratch[i] = k;
        ++count_lo[k & 0x3ff];
        ++count_hi[k >> 10];
        ++c[bucket[i]];
    }
    uint32_t sum = 0;
    for (uint32_t& x : count_lo) sum += x, x = sum - x;
    sum = 0;
    for (uint32_t& x : count_hi) sum += x, x = sum - x;
    // Pass 1 by the low bits into order; pass 2 by the high bits back, stable.
    for (size_t i = 0; i < n; ++i) order[count_lo[scratch[i] & 0x3ff]++] = uint32_t(i);
    std::vector<uint32_t> tmp(order, order + n);
    for (size_t j = 0; j < n; ++j) {
        const uint32_t i = tmp[j];
        order[count_hi[scratch[i] >> 10]++] = i;
    }
    start[0] = 0;
    for (int b = 0; b < kBuckets; ++b) start[b + 1] = start[b] + c[b];
}

}  // namespace batchtex::plan
