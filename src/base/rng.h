// splitmix64: a tiny, well-mixed, seedable generator. The truth's per-pixel streams, the
// tests' fixed-seed inputs and the benchmark's workloads all draw from it.
#pragma once

#include <cstdint>

namespace batchtex {

struct SplitMix64 {
    uint64_t state;
    uint64_t next() {
        uint64_t z = (state += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }
    /// Uniform in [0, 1), 53 bits.
    double uniform() { return double(next() >> 11) * 0x1.0p-53; }
};

}  // namespace batchtex
