// Sampling one texture through the tile cache: sort the batch by the tiles its requests
// read, make each pass's tiles resident once, run the kernels, scatter back.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "batchtex/sampler.h"

namespace batchtex::detail {

class CachedTexture;

/// What an out-of-core call could not serve: requests that got fill because a tile they
/// read failed (or the file could not be opened), and one error per file.
struct CachedSampleReport {
    size_t failed = 0;
    std::vector<std::string> errors;
};

/// sample() on a texture held in a tile cache, bit for bit what sample() gives on the same
/// texture loaded whole, whatever the cache's cap, the thread count or the request order.
/// A texture of at most cap_bytes / 4 is made resident whole for the call and the batch
/// runs as sample() runs it. Otherwise the batch is sorted by (Morton order of the centre,
/// level), cut into passes whose tiles fit cap_bytes (the cache's cap), and each pass's tiles are
/// acquired (read once, in parallel), the kernels run on the pass, and the tiles released. A
/// request that reads a tile that failed gets opt.fill (derivatives 0) and is counted; no I/O fault
/// throws.
CachedSampleReport sample_cached(CachedTexture& tex, const TextureOpt& opt,
                                 const SampleRequests& req, int nchannels, float* result, float* ds,
                                 float* dt, const SampleConfig& config, size_t cap_bytes);

}  // namespace batchtex::detail
