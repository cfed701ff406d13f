// Scene geometries: the camera, the factory and the request grid they share.
#include "report/geometry.h"

#include <cmath>
#include <limits>

#include "report/pixel_requests.h"

namespace batchtex {

namespace scene {

Camera Camera::from(const CameraDesc& c, int width, int height) {
    Camera cam;
    cam.width = width;
    cam.height = height;
    cam.pos = vec(c.position);
    if (!(c.vfov_deg > 0 && c.vfov_deg < 179))
        throw Error("camera.vfov_deg: " + std::to_string(c.vfov_deg) + " is not in (0, 179)");
    cam.tan_half = std::tan(0.5 * c.vfov_deg * kPi / 180.0);
    cam.aspect = double(width) / height;
    if (c.look_at) {
        const Vec3<double> d = vec(*c.look_at) - cam.pos;
        if (!(dot(d, d) > 0)) throw Error("camera.look_at: the same point as camera.position");
        cam.fwd = normalized(d);
    } else {
        const double p = c.pitch_deg * kPi / 180.0, y = c.yaw_deg * kPi / 180.0;
        cam.fwd = {std::sin(y) * std::cos(p), -std::sin(p), std::cos(y) * std::cos(p)};
    }
    const Vec3<double> r = cross({0.0, 1.0, 0.0}, cam.fwd);
    if (!(dot(r, r) > 1e-12))
        throw Error("camera: looks straight up or down (no horizon to orient the image by)");
    cam.right = normalized(r);
    cam.up = cross(cam.fwd, cam.right);
    return cam;
}

}  // namespace scene

RequestArrays GeometryMapping::requests(Wrap swrap, Wrap twrap) const {
    return scene::pixel_requests(*this, swrap, twrap);
}

std::unique_ptr<GeometryMapping> make_geometry(const SceneDesc& scene, int tex_w, int tex_h) {
    switch (scene.geometry.type) {
        case GeometryType::InfinitePlane:
        case GeometryType::TiltedPlane:
            return scene::make_plane(scene, tex_w, tex_h);
        case GeometryType::Sphere:
            return scene::make_sphere(scene);
        case GeometryType::ScreenQuad:
            return scene::make_screen_quad(scene, tex_w, tex_h);
    }
    throw Error("unknown geometry type");
}

}  // namespace batchtex
