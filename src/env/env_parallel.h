// The per-request mapping math of the environment lookups over oneTBB, in fixed chunks
// (each request is independent, so results do not depend on the thread count).
#pragma once

#include <algorithm>
#include <cstddef>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "batchtex/sampler.h"

namespace batchtex::env {

template <class Fn>
void parallel_chunks(size_t n, const SampleConfig& config, Fn&& fn) {
    constexpr size_t kChunk = 8192;
    const size_t nchunks = (n + kChunk - 1) / kChunk;
    auto body = [&](const tbb::blocked_range<size_t>& r) {
        for (size_t k = r.begin(); k != r.end(); ++k) fn(k * kChunk, std::min(n, (k + 1) * kChunk));
    };
    const tbb::blocked_range<size_t> all(0, nchunks, 1);
    if (config.threads == 1 || nchunks <= 1) {
        for (size_t k = 0; k < nchunks; ++k) fn(k * kChunk, std::min(n, (k + 1) * kChunk));
    } else if (config.threads <= 0) {
        tbb::parallel_for(all, body);
    } else {
        tbb::task_arena arena(config.threads);
        arena.execute([&] { tbb::parallel_for(all, body); });
    }
}

}  // namespace batchtex::env
