// batchtex: environment maps (lighting from infinity), lat-long or cube, in the direction
// convention of direction.h.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "batchtex/direction.h"
#include "batchtex/export.h"
#include "batchtex/image.h"
#include "batchtex/sampler.h"
#include "batchtex/types.h"

namespace batchtex {

enum class EnvLayout { LatLong, Cube };

/// A batch of lookups by direction, as structure-of-arrays spans (OIIO's environment(R,
/// dRdx, dRdy)). Directions need not be unit length; the differentials are those of the
/// same (unnormalised) vectors per pixel step in x and in y. Null differential arrays
/// count as zero (a magnified lookup: bilinear on level 0).
struct BATCHTEX_API EnvRequests {
    const float* dir[3] = {};  ///< x, y, z of each direction
    const float* ddx[3] = {};  ///< dD/dx
    const float* ddy[3] = {};  ///< dD/dy
    size_t n = 0;
};

/// Direction requests that own their arrays (as RequestArrays does for textures): dir,
/// ddx, ddy in planes 0..2, 3..5, 6..8.
struct BATCHTEX_API EnvRequestArrays {
    std::vector<float> v[9];
    EnvRequestArrays() = default;
    explicit EnvRequestArrays(size_t n) {
        for (auto& a : v) a.resize(n);
    }
    size_t size() const noexcept { return v[0].size(); }
    void set(size_t i, const double d[3], const double dx[3], const double dy[3]) noexcept {
        for (int k = 0; k < 3; ++k) {
            v[k][i] = float(d[k]);
            v[3 + k][i] = float(dx[k]);
            v[6 + k][i] = float(dy[k]);
        }
    }
    void add(const double d[3], const double dx[3], const double dy[3]) {
        for (int k = 0; k < 3; ++k) {
            v[k].push_back(float(d[k]));
            v[3 + k].push_back(float(dx[k]));
            v[6 + k].push_back(float(dy[k]));
        }
    }
    EnvRequests view() const noexcept {
        EnvRequests r;
        for (int k = 0; k < 3; ++k) {
            r.dir[k] = v[k].data();
            r.ddx[k] = v[3 + k].data();
            r.ddy[k] = v[6 + k].data();
        }
        r.n = size();
        return r;
    }
};

/// An environment map: one pyramid (lat-long, any width x height) or six (cube faces
/// +x, -x, +y, -y, +z, -z, square and all the same size), each with the map's channels
/// (1 to 4; radiance is channels 0..2, a 1- or 2-channel map is grey).
class BATCHTEX_API EnvMap {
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

    /// Filtered lookup by direction: result is float[nchannels][req.n] as sample() gives.
    /// Each direction and its differentials become a footprint on the map through the exact
    /// Jacobian of the mapping, which then goes through sample() with opt's filter (opt's
    /// wrap modes are ignored: the layout sets them).
    /// - lat-long: s periodic, t clamped (a footprint over a pole sees the top or bottom
    ///   row repeated, which for a smooth map is the pole's value). ds/dD grows as
    ///   1/sin(theta) toward the poles; |dsdx|, |dsdy| are clamped to 0.5 (half the map:
    ///   a footprint that wide covers every azimuth anyway), and a direction on the pole
    ///   axis itself gets dsdx = 0.5 where its differential is not zero. That is for aniso
    ///   and ewa, which follow the stretched footprint. The isotropic filters (point,
    ///   bilinear, bicubic, trilinear) get the s-derivatives times sin(theta) instead: their
    ///   level of detail then follows the footprint's size on the sphere (as at the
    ///   equator) rather than blurring the polar rows by the 1/sin(theta) stretch; rows near
    ///   a pole are nearly one direction, so the lesser filtering in s there costs little.
    /// - cube: the direction's face (direction.h's tie rule) is looked up on a padded copy
    ///   of that face whose border (cube_border() texels, 1/8 of the face, at least 2) is
    ///   the neighbouring faces reprojected onto the face's plane (bilinear in the
    ///   neighbour), so the filters cross cube edges and corners with the neighbours'
    ///   texels. Near an edge, within a margin that grows with the footprint (2x its radius
    ///   in |d_axis|/|d| units, at most 0.25), the lookup is also done on the neighbouring
    ///   face(s), each on its own plane, and the results blended with smooth weights that
    ///   are equal on the edge: the result is continuous across edges and corners for any
    ///   footprint, including those wider than the padding (whose levels are clamped at
    ///   the padded border). The padded faces are built on the first lookup (thread-safe)
    ///   and share nothing with face(f).
    /// - an invalid direction (NaN, Inf, zero) gives opt.fill in every channel.
    void lookup(const TextureOpt& opt, const EnvRequests& req, int nchannels, float* result,
                const SampleConfig& config = {}) const;

    /// Resampled copies in the other layout: each output texel's direction and its
    /// differentials (one output texel step) go through lookup() with opt (ewa or aniso
    /// recommended; the footprint is the output texel's). Throws Error for a size < 1.
    EnvMap to_cube(int n, const TextureOpt& opt, const SampleConfig& config = {}) const;
    EnvMap to_latlong(int width, int height, const TextureOpt& opt,
                      const SampleConfig& config = {}) const;

    /// Level-0 image of face f (or the lat-long image), without the pyramid.
    Image face_image(int f) const { return Image(faces_[f].level(0)); }
    /// Border of the padded cube faces that lookup() filters, in level-0 texels.
    int cube_border() const noexcept;
    /// The padded face f that cube lookups use (size n + 2 cube_border()); built on demand.
    const MipPyramid& padded_face(int f) const;
    /// Total power of channel c: sum of texel x its exact solid angle (double).
    double power(int c) const;

  private:
    struct Padded;
    EnvLayout layout_ = EnvLayout::LatLong;
    std::vector<MipPyramid> faces_;
    std::shared_ptr<Padded> padded_;
};

BATCHTEX_API const char* env_layout_name(EnvLayout l) noexcept;

}  // namespace batchtex
