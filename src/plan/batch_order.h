// Whole-batch order by texture position: for incoherent batches (random requests over a
// texture larger than the caches), run the requests in order of (level, position) so that
// requests that read the same texels run one after another, then scatter the results back.
// Only the order changes: every request's result is the same in any batch and order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "batchtex/image.h"
#include "batchtex/types.h"

namespace batchtex::plan {

/// Batches smaller than this run in the caller's order (sorting needs many requests per
/// texel neighbourhood to pay).
constexpr size_t kBatchSortMin = 1 << 15;

/// Textures whose texels fit this many bytes stay in the caches whatever the order.
constexpr size_t kBatchSortMinBytes = size_t(8) << 20;

/// Whether sorting the batch pays: a large batch, a texture larger than the caches, a filter
/// that reads many texels a request (aniso, ewa: measured in bench/bench_sample.cpp
/// "+batchsort"), and consecutive requests far apart (a probe of the first requests).
bool batch_sort_pays(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req);

/// Whether a batch runs in screen order: the median step between consecutive requests, at
/// 256 places spread over the batch, in texels of a width x height texture, is at most 64
/// (coherent batches step a texel or so, random ones jump across the texture). Batches of
/// 256 or fewer requests count as coherent.
bool batch_coherent(const SampleRequests& req, int width, int height);

/// A batch in (level, position) order, and the buffers sorting it and scattering its results
/// back took (kept between calls: fresh pages for every batch cost as much as the sort).
struct SortedBatch {
    struct Record {
        uint32_t index;
        uint16_t key;
        float v[6];
    };
    std::vector<uint16_t> keys;
    std::vector<Record> records;
    /// The sorted requests, SoA (s, t, dsdx, dtdx, dsdy, dtdy: n floats each), and the
    /// caller's index of each.
    std::vector<float> in;
    std::vector<uint32_t> order;
    /// scatter_back's records (a word for the index and one per value: 20 bytes a request
    /// of 4 channels) and per-part bucket places.
    std::vector<uint32_t> scatter_records, scatter_places;
    SampleRequests view() const {
        const size_t n = order.size();
        const float* p = in.data();
        return {p, p + n, p + 2 * n, p + 3 * n, p + 4 * n, p + 5 * n, n};
    }
};

/// The requests sorted by (level, Morton position): the level from the footprint's minor
/// axis (max(minor, major / anisotropic), as aniso and ewa choose theirs), the position the
/// centre's cell on a 64 x 64 grid of one repeat of the texture (a cell of a 2048^2
/// texture's level 0 is 32 x 32 texels, 16 KB of RGBA float). Stable; non-finite centres
/// sort to cell 0.
void batch_order(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                 SortedBatch& out);

/// batch_order's two steps. The keys: level << 12 | Morton cell per request (the reference
/// of the kernels' batch_keys, which give the same keys), with inv_aniso2 =
/// batch_key_inv_aniso2(opt).
float batch_key_inv_aniso2(const TextureOpt& opt) noexcept;
void batch_keys(int width0, int height0, float inv_aniso2, const SampleRequests& req,
                uint16_t* keys) noexcept;
/// The sort of req by out.keys (req.n keys, filled by batch_keys or its kernel).
void sort_batch(const SampleRequests& req, SortedBatch& out);

/// Writes the sorted batch's results back to the caller's order: for each of nplanes planes
/// of n floats (from[p * n + j], the j-th sorted request's), to[p][order[j]]. Through
/// buckets of consecutive caller indices: each value is first appended to its bucket with
/// the others of its request, then each bucket is written out while its few lines of every
/// plane stay in cache. Writing each value straight to its place costs a cache miss per
/// value on a batch larger than the caches (about 19 ns a request of 4 floats against 11,
/// measured on 1M random requests). `threads` as SampleConfig's; the result does not
/// depend on it.
void scatter_back(SortedBatch& batch, const float* from, int nplanes, float* const* to,
                  int threads);

}  // namespace batchtex::plan
