#include "set_workload.h"

#include <memory>
#include <string>

#include "base/rng.h"
#include "report/scene.h"

namespace batchtex::bench {

const SetWorkload& set_workload() {
    static const SetWorkload w = [] {
        SetWorkload s;
        GroundPlane::Params p;
        p.texture_size = 512;
        p.checks = 16;
        p.line_width = 1;
        const GroundPlane scene(p);
        const RequestArrays grid = scene.requests();
        s.req = compact_hits(grid);
        // 64 textures: the checker, each scaled a little (the same cost per lookup).
        const Image base = scene.texture();
        for (int k = 0; k < SetWorkload::kTextures; ++k) {
            Image img = base;
            for (float& v : img.texels) v *= 0.5f + 0.5f * float(k) / SetWorkload::kTextures;
            s.set.add("tex" + std::to_string(k), MipPyramid(img));
            s.set8.add("tex" + std::to_string(k), MipPyramid(img, TexelFormat::UInt8));
        }
        const auto tiled = std::make_shared<const MipPyramid>(MipPyramid(base).tiled());
        for (int k = 0; k < SetWorkload::kTextures; ++k)
            s.shared.add("tex" + std::to_string(k),
                         MipPyramid::tiled_view(tiled->width(), tiled->height(), tiled->nchannels(),
                                                tiled->format(), 0, tiled->raw(), tiled));
        const size_t n = s.req.size();
        s.one.assign(n, 0);
        SplitMix64 rng{99};
        for (size_t i = 0; i < n; ++i) {
            const size_t px = s.req.pixel[i];
            const int x = int(px % size_t(grid.width)), y = int(px / size_t(grid.width));
            s.blocks.push_back(TextureHandle((y * 8 / grid.height) * 8 + x * 8 / grid.width));
            s.random.push_back(TextureHandle(rng.uniform() * SetWorkload::kTextures));
        }
        return s;
    }();
    return w;
}

}  // namespace batchtex::bench
