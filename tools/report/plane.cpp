// Planes: the infinite ground plane y = 0 and a tilted plane through any point, with the
// texture turned in the plane.
#include <cmath>

#include "batchtex/footprint.h"

#include "report/geometry.h"

namespace batchtex::scene {

namespace {

class Plane : public CameraGeometry<Plane> {
  public:
    Plane(const SceneDesc& sc, int tex_w, int tex_h)
        : CameraGeometry<Plane>(sc.width, sc.height),
          cam_(Camera::from(sc.camera, sc.width, sc.height)) {
        const GeometryDesc& g = sc.geometry;
        const bool ground = g.type == GeometryType::InfinitePlane;
        origin_ = ground ? Vec3<double>{0, 0, 0} : vec(g.point);
        const Vec3<double> n = ground ? Vec3<double>{0, 1, 0} : vec(g.normal);
        if (!(dot(n, n) > 0)) throw Error("geometry.normal: must not be zero");
        normal_ = normalized(n);
        // s along world x projected into the plane (z when the plane faces x), t = s x n.
        Vec3<double> a = Vec3<double>{1, 0, 0} - normal_.x * normal_;
        if (dot(a, a) < 1e-12) a = Vec3<double>{0, 0, 1} - normal_.z * normal_;
        a = normalized(a);
        const Vec3<double> b = cross(a, normal_);
        const double r = g.texture_rotation_deg * kPi / 180.0;
        axis_s_ = std::cos(r) * a + std::sin(r) * b;
        axis_t_ = (-std::sin(r)) * a + std::cos(r) * b;
        inv_period_ = 1.0;
        if (g.period > 0) {
            inv_period_ = 1.0 / g.period;
        } else {
            // One texel spans `magnification` pixels at the bottom centre.
            double d[4];
            if (!derivatives(0.5 * width_, height_ - 0.5, d))
                throw Error(
                    "geometry.magnification: the bottom-centre pixel does not see the plane; "
                    "give geometry.period instead");
            const Jacobian j =
                texel_jacobian(float(d[0]), float(d[1]), float(d[2]), float(d[3]), tex_w, tex_h);
            inv_period_ = 1.0 / (double(footprint_ellipse(j).major) * g.magnification);
        }
    }

    template <class T>
    bool eval(const T& x, const T& y, T& s, T& t, T& dist) const {
        const Vec3<T> d = cam_.dir(x, y);
        const T dn = dot(d, normal_);
        const double on = dot(origin_ - cam_.pos, normal_);
        if (!(std::abs(value(dn)) > 0)) return false;
        const T lambda = T(on) / dn;
        if (!(value(lambda) > 0)) return false;
        const Vec3<double> po = cam_.pos - origin_;
        const Vec3<T> rel{po.x + lambda * d.x, po.y + lambda * d.y, po.z + lambda * d.z};
        s = dot(rel, axis_s_) * inv_period_;
        t = dot(rel, axis_t_) * inv_period_;
        dist = lambda * sqrt(dot(d, d));
        return true;
    }

    bool normal_at(double x, double y, double n[3]) const {
        double s, t, dist;
        if (!eval(x, y, s, t, dist)) return false;
        // The side the camera is on.
        const double k = dot(cam_.pos - origin_, normal_) >= 0 ? 1.0 : -1.0;
        n[0] = k * normal_.x, n[1] = k * normal_.y, n[2] = k * normal_.z;
        return true;
    }
    const Camera* camera() const { return &cam_; }

  private:
    Camera cam_;
    Vec3<double> origin_, normal_, axis_s_, axis_t_;
    double inv_period_ = 1.0;
};

}  // namespace

std::unique_ptr<GeometryMapping> make_plane(const SceneDesc& scene, int tex_w, int tex_h) {
    return std::make_unique<Plane>(scene, tex_w, tex_h);
}

}  // namespace batchtex::scene
