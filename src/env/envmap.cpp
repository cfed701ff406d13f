// EnvMap construction.
#include "batchtex/envmap.h"

#include <string>

namespace batchtex {

EnvMap EnvMap::from_latlong(const Image& img) {
    if (img.width < 1 || img.height < 1 || img.nchannels < 1)
        throw Error("lat-long environment map: empty image");
    EnvMap m;
    m.layout_ = EnvLayout::LatLong;
    m.faces_.emplace_back(img);
    return m;
}

EnvMap EnvMap::from_cube(const std::array<Image, 6>& faces) {
    static const char* kFace[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
    const int n = faces[0].width, nc = faces[0].nchannels;
    for (int f = 0; f < 6; ++f) {
        const Image& im = faces[f];
        if (im.width < 1 || im.width != im.height)
            throw Error(std::string("cube map face ") + kFace[f] + " is " +
                        std::to_string(im.width) + "x" + std::to_string(im.height) +
                        ": faces must be square and not empty");
        if (im.width != n || im.nchannels != nc)
            throw Error(std::string("cube map face ") + kFace[f] + " is " +
                        std::to_string(im.width) + "x" + std::to_string(im.height) + " with " +
                        std::to_string(im.nchannels) + " channels; face +x is " +
                        std::to_string(n) + "x" + std::to_string(n) + " with " +
                        std::to_string(nc));
    }
    EnvMap m;
    m.layout_ = EnvLayout::Cube;
    for (const Image& im : faces) m.faces_.emplace_back(im);
    return m;
}

const char* env_layout_name(EnvLayout l) noexcept {
    return l == EnvLayout::Cube ? "cube" : "latlong";
}

}  // namespace batchtex
