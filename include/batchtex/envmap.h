// batchtex: environment maps (lighting from infinity), lat-long or cube, in the direction
// convention of direction.h.
#pragma once

#include <array>
#include <vector>

#include "batchtex/direction.h"
#include "batchtex/image.h"

namespace batchtex {

enum class EnvLayout { LatLong, Cube };

/// An environment map: one pyramid (lat-long, any width x height) or six (cube faces
/// +x, -x, +y, -y, +z, -z, square and all the same size), each with the map's channels
/// (1 to 4; radiance is channels 0..2, a 1- or 2-channel map is grey).
class EnvMap {
public:
    EnvMap() = default;
    /// Throws Error for an empty image.
    static EnvMap from_latlong(const Image& img);
    /// Throws Error unless the six faces are square, of one size and one channel count.
    static EnvMap from_cube(const std::array<Image, 6>& faces);

    EnvLayout layout() const noexcept { return layout_; }
    int nfaces() const noexcept { return int(faces_.size()); }
    const MipPyramid& face(int f) const noexcept { return faces_[f]; }
    int nchannels() const noexcept { return faces_.empty() ? 0 : faces_[0].nchannels(); }
    /// Level-0 size of one face (the lat-long image, or one cube face).
    int width() const noexcept { return faces_.empty() ? 0 : faces_[0].width(); }
    int height() const noexcept { return faces_.empty() ? 0 : faces_[0].height(); }

private:
    EnvLayout layout_ = EnvLayout::LatLong;
    std::vector<MipPyramid> faces_;
};

const char* env_layout_name(EnvLayout l) noexcept;

}  // namespace batchtex
