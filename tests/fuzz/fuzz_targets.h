// Fuzz targets' entry functions. Each takes one input and returns "" when every documented
// invariant holds, else what broke. libFuzzer calls them through fuzz_main.cpp (built with
// clang, -DBATCHTEX_FUZZ=ON), and tests/fuzz_replay_test.cpp replays the checked-in corpus
// and regression inputs through them in the normal test suite (any compiler).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace batchtex::fuzz {

/// Bytes -> a small texture, options, a config and up to 64 requests; sample() on the
/// scalar path and every ISA. Invariants: only bad options throw (an Error); non-finite s
/// or t give fill; channels past the texture's give fill; for finite texels every other
/// result is finite and within the texels' range (bicubic: 0.5 of the range wider); every
/// ISA matches the scalar reference within the kernels' tolerance; the planner never
/// changes a bit. Then sample_stochastic (but for bicubic and auto): every ISA gives the
/// scalar reference's bits, fill where sample() gives it, and for finite texels each mean
/// of draws lies within the texels' range.
std::string sample_input(const uint8_t* data, size_t size);

/// Byte 0 picks an extension and load options, the rest is the file: load_image and
/// load_texture under LoadOptions::max_bytes = 1 MiB. Invariants: a result or a
/// batchtex::Error naming the file (nothing else thrown, no crash); results within the cap
/// and well-formed.
std::string image_input(const uint8_t* data, size_t size);

/// Byte 0 skipped (the corpus keeps its layout), the rest a scene file's text:
/// parse_scene. Invariants: a scene or a batchtex::Error whose message starts with the file
/// name (nothing else thrown); a scene that parses parses again to the same key().
std::string scene_input(const uint8_t* data, size_t size);

/// Bytes -> a small lat-long or cube environment map (NaN, Inf, negative texels possible)
/// and up to 64 samples' uniform words: EnvDistribution::sample and pdf, both methods, on
/// the scalar path and every ISA. Invariants: unit directions; a positive finite pdf equal
/// to the pixel's stored pdf and to pdf() of the direction; never a pixel of weight 0; the
/// same pixel and pdf on every ISA.
std::string env_input(const uint8_t* data, size_t size);

}  // namespace batchtex::fuzz
