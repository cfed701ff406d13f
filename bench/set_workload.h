// The texture-set benchmarks' workload (bench_texture_set.cpp, batchtex_set_once): the
// 640 x 400 ground plane's hits on 64 textures of the 512^2 checker, each scaled a little,
// and the handles of one texture, of 8 x 8 screen blocks and of a random texture a request;
// the same 64 textures held as 8-bit (unsigned normalised, linear) beside the float ones.
#pragma once

#include <vector>

#include "batchtex/batchtex.h"

namespace batchtex::bench {

struct SetWorkload {
    static constexpr int kTextures = 64;
    TextureSet set;
    TextureSet shared;  ///< 64 handles on one tiled pyramid's storage (a control)
    TextureSet set8;    ///< the 64 textures as TexelFormat::UInt8
    RequestArrays req;  ///< compact: hits only
    std::vector<TextureHandle> one, blocks, random;
};

/// Built once, on first use.
const SetWorkload& set_workload();

}  // namespace batchtex::bench
