// Helpers shared by the tests: textures, random requests, one-request sampling.
#pragma once

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"
#include "reference/rng.h"

namespace batchtex::test {

/// Deterministic generator for fixed-seed test inputs.
struct Rng : SplitMix64 {
    explicit Rng(uint64_t seed) : SplitMix64{seed} {}
    using SplitMix64::uniform;
    double uniform(double a, double b) { return a + (b - a) * uniform(); }
    /// log-uniform in [a, b], a > 0
    double log_uniform(double a, double b) { return a * std::exp(std::log(b / a) * uniform()); }
};

/// An image of uniform random texels in [0, 1).
inline Image random_image(int w, int h, int nc, uint64_t seed) {
    Image img(w, h, nc);
    Rng rng(seed);
    for (float& v : img.texels) v = float(rng.uniform());
    return img;
}

inline Image constant_image(int w, int h, int nc, const float* value) {
    Image img(w, h, nc);
    for (size_t i = 0; i < img.texels.size(); ++i) img.texels[i] = value[i % nc];
    return img;
}

/// One request through the batch API (what users call), nc = texture channels.
inline std::vector<float> sample1(const MipPyramid& tex, const TextureOpt& opt, float s, float t,
                                  float dsdx, float dtdx, float dsdy, float dtdy) {
    std::vector<float> out(tex.nchannels());
    SampleRequests r{&s, &t, &dsdx, &dtdx, &dsdy, &dtdy, 1};
    sample(tex, opt, r, tex.nchannels(), out.data(), SampleConfig{1, active_isa()});
    return out;
}

/// A scratch file name unique to this process: ctest runs the suite several times at once.
inline std::string tmp_path(const std::string& name) {
    return std::string(BATCHTEX_TEST_TMP) + "/" + std::to_string(::getpid()) + "_" + name;
}

}  // namespace batchtex::test
