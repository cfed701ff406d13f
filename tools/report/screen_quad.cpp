// A screen-aligned quad (zone-plate tests): texture coordinates affine in the pixel
// position, a uniform scale and turn; every pixel hits, all at distance 1.
#include <cmath>

#include "report/geometry.h"

namespace batchtex::scene {

namespace {

class ScreenQuad : public CameraGeometry<ScreenQuad> {
  public:
    ScreenQuad(const SceneDesc& sc, int tex_w, int tex_h)
        : CameraGeometry<ScreenQuad>(sc.width, sc.height) {
        const GeometryDesc& g = sc.geometry;
        if (!(g.texels_per_pixel > 0)) throw Error("geometry.texels_per_pixel: must be > 0");
        const double r = g.texture_rotation_deg * kPi / 180.0;
        // (s, t) = centre + k R (x - W/2, y - H/2), k in texture units per pixel.
        ks_ = g.texels_per_pixel / tex_w;
        kt_ = g.texels_per_pixel / tex_h;
        c_ = std::cos(r);
        sn_ = std::sin(r);
        s0_ = g.quad_center[0];
        t0_ = g.quad_center[1];
    }

    template <class T>
    bool eval(const T& x, const T& y, T& s, T& t, T& dist) const {
        const T u = x - 0.5 * width_, v = y - 0.5 * height_;
        s = (u * c_ - v * sn_) * ks_ + s0_;
        t = (u * sn_ + v * c_) * kt_ + t0_;
        dist = T(1.0);
        return true;
    }

    bool normal_at(double, double, double*) const { return false; }
    const Camera* camera() const { return nullptr; }

  private:
    double ks_ = 1, kt_ = 1, c_ = 1, sn_ = 0, s0_ = 0.5, t0_ = 0.5;
};

}  // namespace

std::unique_ptr<GeometryMapping> make_screen_quad(const SceneDesc& scene, int tex_w, int tex_h) {
    return std::make_unique<ScreenQuad>(scene, tex_w, tex_h);
}

}  // namespace batchtex::scene
