// The built-in geometries of scene files: each is written once as a template on the scalar
// type, so map() (double) and derivatives() (Dual2: exact forward-mode derivatives) are
// the same code.
#pragma once

#include <cmath>
#include <memory>

#include "batchtex/direction.h"

#include "report/dual.h"
#include "report/scene_file.h"

namespace batchtex::scene {

/// A pinhole camera: the ray direction through image point (x, y) (pixels, (0, 0) the
/// top-left corner) is fwd + px right + py up, linear in x and y.
struct Camera {
    Vec3<double> pos, fwd, right, up;
    double tan_half = 0, aspect = 1;
    int width = 1, height = 1;

    /// Throws Error naming the bad camera key.
    static Camera from(const CameraDesc& c, int width, int height);

    template <class T>
    Vec3<T> dir(const T& x, const T& y) const {
        const T px = (x * (2.0 / width) - 1.0) * (tan_half * aspect);
        const T py = (1.0 - y * (2.0 / height)) * tan_half;
        return {fwd.x + px * right.x + py * up.x, fwd.y + px * right.y + py * up.y,
                fwd.z + px * right.z + py * up.z};
    }
};

/// map(), derivatives() and distance() of a geometry G that has
///     template <class T> bool eval(const T& x, const T& y, T& s, T& t, T& dist) const.
template <class G>
class CameraGeometry : public GeometryMapping {
  public:
    using GeometryMapping::GeometryMapping;
    bool map(double x, double y, double& s, double& t) const override {
        double dist;
        return self().eval(x, y, s, t, dist) && std::isfinite(s) && std::isfinite(t);
    }
    bool derivatives(double x, double y, double d[4]) const override {
        const Dual2 dx{x, 1, 0}, dy{y, 0, 1};
        Dual2 s, t, dist;
        if (!self().eval(dx, dy, s, t, dist)) return false;
        d[0] = s.dx;
        d[1] = t.dx;
        d[2] = s.dy;
        d[3] = t.dy;
        return std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2]) &&
               std::isfinite(d[3]);
    }
    bool distance(double x, double y, double& dist) const override {
        double s, t;
        return self().eval(x, y, s, t, dist);
    }
    bool normal(double x, double y, double n[3]) const override {
        return self().normal_at(x, y, n);
    }
    bool ray(double x, double y, double dir[3], double ddx[3], double ddy[3]) const override {
        const Camera* cam = self().camera();
        if (!cam) return false;
        const Vec3<double> d = cam->dir(x, y);
        const double kx = 2.0 / cam->width * cam->tan_half * cam->aspect;
        const double ky = -2.0 / cam->height * cam->tan_half;
        const double v[3][3] = {{d.x, d.y, d.z},
                                {kx * cam->right.x, kx * cam->right.y, kx * cam->right.z},
                                {ky * cam->up.x, ky * cam->up.y, ky * cam->up.z}};
        for (int k = 0; k < 3; ++k) dir[k] = v[0][k], ddx[k] = v[1][k], ddy[k] = v[2][k];
        return true;
    }

  private:
    const G& self() const { return static_cast<const G&>(*this); }
};

std::unique_ptr<GeometryMapping> make_plane(const SceneDesc& scene, int tex_w, int tex_h);
std::unique_ptr<GeometryMapping> make_sphere(const SceneDesc& scene);
std::unique_ptr<GeometryMapping> make_screen_quad(const SceneDesc& scene, int tex_w, int tex_h);

inline Vec3<double> normalized(Vec3<double> v) {
    const double l = std::sqrt(dot(v, v));
    return {v.x / l, v.y / l, v.z / l};
}
inline Vec3<double> cross(const Vec3<double>& a, const Vec3<double>& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline Vec3<double> vec(const std::array<double, 3>& a) {
    return {a[0], a[1], a[2]};
}

}  // namespace batchtex::scene
