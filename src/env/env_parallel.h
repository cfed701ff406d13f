// The per-request mapping math of the environment lookups over oneTBB, in fixed chunks
// (each request is independent, so results do not depend on the thread count).
#pragma once

#include <cstddef>

#include "batchtex/sampler.h"

#include "base/parallel.h"

namespace batchtex::env {

template <class Fn>
void parallel_chunks(size_t n, const SampleConfig& config, Fn&& fn) {
    base::parallel_chunks(n, 8192, config.threads, fn);
}

}  // namespace batchtex::env
