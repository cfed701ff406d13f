// A textured sphere: latitude-longitude coordinates, the nearer intersection.
#include <cmath>

#include "report/geometry.h"

namespace batchtex::scene {

namespace {

class Sphere : public CameraGeometry<Sphere> {
  public:
    explicit Sphere(const SceneDesc& sc)
        : CameraGeometry<Sphere>(sc.width, sc.height),
          cam_(Camera::from(sc.camera, sc.width, sc.height)) {
        const GeometryDesc& g = sc.geometry;
        if (!(g.radius > 0)) throw Error("geometry.radius: must be > 0");
        center_ = vec(g.center);
        radius_ = g.radius;
        rep_s_ = g.repeats[0];
        rep_t_ = g.repeats[1];
        const Vec3<double> oc = cam_.pos - center_;
        if (dot(oc, oc) <= radius_ * radius_) throw Error("camera.position: inside the sphere");
    }

    template <class T>
    bool eval(const T& x, const T& y, T& s, T& t, T& dist) const {
        T n[3];
        return hit(x, y, s, t, dist, n);
    }
    bool normal_at(double x, double y, double n[3]) const {
        double s, t, dist;
        return hit(x, y, s, t, dist, n);
    }
    const Camera* camera() const { return &cam_; }

  private:
    template <class T>
    bool hit(const T& x, const T& y, T& s, T& t, T& dist, T n[3]) const {
        const Vec3<T> d = cam_.dir(x, y);
        const Vec3<double> oc = cam_.pos - center_;
        const T a = dot(d, d);
        const T b = dot(d, oc);
        const double c = dot(oc, oc) - radius_ * radius_;
        const T disc = b * b - a * c;
        if (!(value(disc) > 0)) return false;
        const T lambda = (-b - sqrt(disc)) / a;
        if (!(value(lambda) > 0)) return false;
        const double inv_r = 1.0 / radius_;
        const T nx = (oc.x + lambda * d.x) * inv_r, ny = (oc.y + lambda * d.y) * inv_r,
                nz = (oc.z + lambda * d.z) * inv_r;
        // Polar angle from +y, azimuth from -z toward +x (the lat-long convention).
        const T theta = atan2(sqrt(nx * nx + nz * nz), ny);
        const T phi = atan2(nx, -nz);
        s = phi * (rep_s_ / (2 * kPi));
        t = theta * (rep_t_ / kPi);
        dist = lambda * sqrt(a);
        n[0] = nx, n[1] = ny, n[2] = nz;
        return true;
    }

    Camera cam_;
    Vec3<double> center_;
    double radius_ = 1, rep_s_ = 1, rep_t_ = 1;
};

}  // namespace

std::unique_ptr<GeometryMapping> make_sphere(const SceneDesc& scene) {
    return std::make_unique<Sphere>(scene);
}

}  // namespace batchtex::scene
