#include "plan/batch_order.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "base/footprint_math.h"
#include "base/parallel.h"
#include "plan/morton.h"

namespace batchtex::plan {

namespace {

// The footprint's level estimate, 0..15: floor(log2) of max(minor, major / max_aniso) in
// level-0 texels, from |J|^2 = major^2 + minor^2 and |det J| = major minor (levels past
// 15 are at most 1/32768 of the texture across: one bucket). Branch-free, as cell64.
uint32_t level_of(float ux, float vx, float uy, float vy, float inv_aniso2) {
    const float fro = ux * ux + vx * vx + uy * uy + vy * vy;
    const float det = std::abs(ux * vy - uy * vx);
    const float disc = fro * fro - 4.0f * det * det;
    const float major2 = 0.5f * (fro + std::sqrt(disc > 0.0f ? disc : 0.0f));
    const float minor2 = det * det / (major2 > 0.0f ? major2 : 1.0f);
    const float a = major2 * inv_aniso2;
    float size2 = minor2 > a ? minor2 : a;
    size2 = size2 > 1.0f ? size2 : 1.0f;  // NaN too
    uint32_t bits;
    std::memcpy(&bits, &size2, 4);
    const uint32_t e = ((bits >> 23) & 0xff) - 127;  // floor(log2(size^2)) >= 0
    return std::min(e / 2, 15u);
}

}  // namespace

bool batch_sort_pays(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req) {
    if (req.n < kBatchSortMin || tex.bytes() < kBatchSortMinBytes) return false;
    if (opt.filter != Filter::Aniso && opt.filter != Filter::EWA) return false;
    return !batch_coherent(req, tex.width(), tex.height());
}

bool batch_coherent(const SampleRequests& req, int width, int height) {
    constexpr size_t kSteps = 256;
    if (req.n <= kSteps) return true;
    // The median step between requests i and i + 1 at kSteps places spread over the batch,
    // in texels (spread: a ground plane's first rows, at the horizon, jump far).
    double steps[kSteps];
    const double w = width, h = height;
    for (size_t k = 0; k < kSteps; ++k) {
        const size_t i = k * (req.n - 1) / kSteps;
        const double ds = std::abs(double(req.s[i + 1]) - double(req.s[i])) * w;
        const double dt = std::abs(double(req.t[i + 1]) - double(req.t[i])) * h;
        const double d = ds + dt;
        steps[k] = std::isfinite(d) ? d : 0.0;
    }
    std::nth_element(steps, steps + kSteps / 2, steps + kSteps);
    return steps[kSteps / 2] <= 64.0;
}

float batch_key_inv_aniso2(const TextureOpt& opt) noexcept {
    const float max_aniso = std::clamp(opt.anisotropic, 1.0f, 64.0f);
    return 1.0f / (max_aniso * max_aniso);
}

void batch_keys(int width0, int height0, float inv_aniso2, const SampleRequests& req,
                uint16_t* keys) noexcept {
    const float w = float(width0), h = float(height0);
    for (size_t i = 0; i < req.n; ++i) {
        const float ux = fpm::sanitize_derivative(req.dsdx[i]) * w,
                    vx = fpm::sanitize_derivative(req.dtdx[i]) * h;
        const float uy = fpm::sanitize_derivative(req.dsdy[i]) * w,
                    vy = fpm::sanitize_derivative(req.dtdy[i]) * h;
        keys[i] =
            uint16_t(level_of(ux, vx, uy, vy, inv_aniso2) << 12 | morton_cell(req.s[i], req.t[i]));
    }
}

void batch_order(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                 SortedBatch& out) {
    out.keys.resize(req.n);
    batch_keys(tex.width(), tex.height(), batch_key_inv_aniso2(opt), req, out.keys.data());
    sort_batch(req, out);
}

void sort_batch(const SampleRequests& req, SortedBatch& out) {
    const size_t n = req.n;
    // Key: level (4 bits) above the Morton cell (12 bits). An LSD radix sort in two 8-bit
    // passes (stable) that carries each request with it, so that no pass reads at random:
    // the first scatters whole requests by the low byte into out.records, the second
    // scatters them by the high byte into the SoA arrays and the order.
    uint32_t count[2][256] = {};
    for (size_t i = 0; i < n; ++i) {
        const uint16_t key = out.keys[i];
        ++count[0][key & 0xff];
        ++count[1][key >> 8];
    }
    for (auto& c : count) {
        uint32_t sum = 0;
        for (uint32_t& x : c) {
            const uint32_t k = x;
            x = sum;
            sum += k;
        }
    }
    out.records.resize(n);
    const float* src[6] = {req.s, req.t, req.dsdx, req.dtdx, req.dsdy, req.dtdy};
    for (size_t i = 0; i < n; ++i) {
        SortedBatch::Record& r = out.records[count[0][out.keys[i] & 0xff]++];
        r.index = uint32_t(i);
        r.key = out.keys[i];
        for (int k = 0; k < 6; ++k) r.v[k] = src[k][i];
    }
    out.in.resize(6 * n);
    out.order.resize(n);
    for (const SortedBatch::Record& r : out.records) {
        const size_t p = count[1][r.key >> 8]++;
        out.order[p] = r.index;
        for (int k = 0; k < 6; ++k) out.in[size_t(k) * n + p] = r.v[k];
    }
}

namespace {

// scatter_back's buckets: 2048 caller indices, 8 KB of each plane (1M random requests of 4
// channels, on their own: 11-13 ns a request with buckets of 1024 to 4096 indices, 20 with
// 16384, 19 writing each value straight to its place).
constexpr int kScatterBucketBits = 11;
// The sorted requests are appended in at most kScatterParts parts (each part its row of
// places per bucket), of at least two buckets' worth: enough tasks for the threads, and a
// table of places that grows as n / 32 words, not as n^2.
constexpr size_t kScatterParts = 64;

// One part's appends: each request's caller index, then its NP values (NP = 0: nplanes).
template <int NP>
void append_part(const uint32_t* order, size_t b, size_t e, const float* from, size_t n,
                 int nplanes, uint32_t* places, uint32_t* records) {
    const size_t np = NP ? size_t(NP) : size_t(nplanes), stride = np + 1;
    for (size_t j = b; j < e; ++j) {
        const uint32_t i = order[j];
        uint32_t* r = records + size_t(places[i >> kScatterBucketBits]++) * stride;
        r[0] = i;
        for (size_t p = 0; p < np; ++p) std::memcpy(&r[1 + p], &from[p * n + j], 4);
    }
}

template <int NP>
void write_buckets(const uint32_t* records, size_t b, size_t e, int nplanes, float* const* to) {
    const size_t np = NP ? size_t(NP) : size_t(nplanes), stride = np + 1;
    for (size_t k = b; k < e; ++k) {
        const uint32_t* r = records + k * stride;
        for (size_t p = 0; p < np; ++p) std::memcpy(&to[p][r[0]], &r[1 + p], 4);
    }
}

template <int NP>
void scatter_planes(SortedBatch& batch, const float* from, int nplanes, float* const* to,
                    int threads) {
    const std::vector<uint32_t>& order = batch.order;
    const size_t n = order.size();
    const size_t bucket = size_t(1) << kScatterBucketBits;
    const size_t nbuckets = (n + bucket - 1) / bucket;
    // Parts of whole buckets (so that the last pass's tasks write whole buckets too).
    const size_t part = std::max(2 * bucket, (n / kScatterParts + bucket - 1) / bucket * bucket);
    const size_t nparts = (n + part - 1) / part;
    // places[p * nbuckets + k]: where part p's first request of bucket k goes. Bucket k
    // holds exactly the caller indices [k * bucket, (k + 1) * bucket) (order is a
    // permutation), so it starts at k * bucket.
    std::vector<uint32_t>& places = batch.scatter_places;
    places.assign(nparts * nbuckets, 0);
    base::parallel_chunks(n, part, threads, [&](size_t b, size_t e) {
        uint32_t* count = places.data() + b / part * nbuckets;
        for (size_t j = b; j < e; ++j) ++count[order[j] >> kScatterBucketBits];
    });
    std::vector<uint32_t> at(nbuckets);
    for (size_t k = 0; k < nbuckets; ++k) at[k] = uint32_t(k * bucket);
    for (size_t p = 0; p < nparts; ++p)
        for (size_t k = 0; k < nbuckets; ++k) {
            uint32_t& c = places[p * nbuckets + k];
            const uint32_t count = c;
            c = at[k];
            at[k] += count;
        }
    std::vector<uint32_t>& records = batch.scatter_records;
    records.resize(n * (size_t(nplanes) + 1));
    base::parallel_chunks(n, part, threads, [&](size_t b, size_t e) {
        append_part<NP>(order.data(), b, e, from, n, nplanes, places.data() + b / part * nbuckets,
                        records.data());
    });
    // Buckets are disjoint in the caller's indices: tasks of whole buckets write apart.
    base::parallel_chunks(n, part, threads, [&](size_t b, size_t e) {
        write_buckets<NP>(records.data(), b, e, nplanes, to);
    });
}

}  // namespace

void scatter_back(SortedBatch& batch, const float* from, int nplanes, float* const* to,
                  int threads) {
    switch (nplanes) {
        case 1:
            return scatter_planes<1>(batch, from, nplanes, to, threads);
        case 3:
            return scatter_planes<3>(batch, from, nplanes, to, threads);
        case 4:
            return scatter_planes<4>(batch, from, nplanes, to, threads);
        default:
            return scatter_planes<0>(batch, from, nplanes, to, threads);
    }
}

}  // namespace batchtex::plan
