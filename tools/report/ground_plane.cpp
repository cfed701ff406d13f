// The ground-plane scene: exact mapping, analytic derivatives, procedural texture.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "batchtex/footprint.h"

#include "report/pixel_requests.h"
#include "report/scene.h"

namespace batchtex {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

RequestArrays compact_hits(const RequestArrays& all) {
    RequestArrays r;
    r.width = all.width;
    r.height = all.height;
    for (size_t i = 0; i < all.s.size(); ++i) {
        if (!all.hit[i]) continue;
        r.s.push_back(all.s[i]);
        r.t.push_back(all.t[i]);
        r.dsdx.push_back(all.dsdx[i]);
        r.dtdx.push_back(all.dtdx[i]);
        r.dsdy.push_back(all.dsdy[i]);
        r.dtdy.push_back(all.dtdy[i]);
        r.hit.push_back(1);
        r.pixel.push_back(all.pixel.empty() ? i : all.pixel[i]);
    }
    return r;
}

Image compose_image(const RequestArrays& hits, const float* result, int nchannels,
                    const std::vector<float>& background) {
    Image img(hits.width, hits.height, nchannels);
    const size_t npix = size_t(hits.width) * hits.height;
    for (size_t p = 0; p < npix; ++p)
        for (int c = 0; c < nchannels; ++c)
            img.texels[p * nchannels + c] = c < int(background.size()) ? background[c] : 0.0f;
    const size_t n = hits.s.size();
    for (size_t i = 0; i < n; ++i) {
        const size_t p = hits.pixel.empty() ? i : hits.pixel[i];
        for (int c = 0; c < nchannels; ++c) img.texels[p * nchannels + c] = result[c * n + i];
    }
    return img;
}

Image checkerboard_texture(int size, int checks, int line_width) {
    if (size < 1 || checks < 1 || line_width < 0)
        throw Error("checkerboard_texture: size and checks must be >= 1, line_width >= 0");
    const float light[4] = {0.85f, 0.80f, 0.65f, 1.0f};
    const float dark[4] = {0.08f, 0.12f, 0.25f, 1.0f};
    const float line[4] = {0.60f, 0.05f, 0.04f, 1.0f};
    Image img(size, size, 4);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const int cx = int(int64_t(x) * checks / size), cy = int(int64_t(y) * checks / size);
            // Distance in texels to the check's first row/column: lines sit on check edges.
            const int ex = x - int((int64_t(cx) * size + checks - 1) / checks);
            const int ey = y - int((int64_t(cy) * size + checks - 1) / checks);
            const float* c = (ex < line_width || ey < line_width) ? line
                             : ((cx + cy) % 2 == 0)               ? light
                                                                  : dark;
            std::copy(c, c + 4, img.texel(x, y));
        }
    return img;
}

GroundPlane::GroundPlane(const Params& p) : p_(p) {
    if (p.width < 1 || p.height < 1) throw Error("GroundPlane: image size must be >= 1x1");
    if (!(p.camera_height > 0) || !(p.vfov_deg > 0 && p.vfov_deg < 179) ||
        !(p.pitch_deg > -89 && p.pitch_deg < 89) || !(p.magnification > 0))
        throw Error(
            "GroundPlane: camera_height and magnification must be > 0, vfov in "
            "(0, 179), pitch in (-89, 89) degrees");
    texture_ = checkerboard_texture(p.texture_size, p.checks, p.line_width);
    // Points that miss the plane see the texture's mean: the limit every filter reaches at
    // the horizon, so the horizon has no edge to alias.
    background_.assign(4, 0.0f);
    std::vector<double> sum(4, 0.0);
    for (size_t i = 0; i < texture_.texels.size(); ++i) sum[i % 4] += texture_.texels[i];
    for (int c = 0; c < 4; ++c)
        background_[c] = float(sum[c] / (double(p.texture_size) * p.texture_size));
    // Calibrate the period: one texel spans `magnification` pixels at the bottom centre.
    period_ = 1.0;
    double d[4];
    if (!derivatives(0.5 * p.width, p.height - 0.5, d))
        throw Error("GroundPlane: the bottom of the image does not see the plane (pitch too low)");
    const Jacobian j = texel_jacobian(float(d[0]), float(d[1]), float(d[2]), float(d[3]),
                                      p.texture_size, p.texture_size);
    period_ = footprint_ellipse(j).major * p.magnification;
}

bool GroundPlane::ray(double x, double y, double dir[3]) const {
    const double tanh = std::tan(0.5 * p_.vfov_deg * kPi / 180.0);
    const double aspect = double(p_.width) / p_.height;
    const double px = (2.0 * x / p_.width - 1.0) * tanh * aspect;
    const double py = (1.0 - 2.0 * y / p_.height) * tanh;
    const double pitch = p_.pitch_deg * kPi / 180.0;
    // forward (0, -sin, cos), up (0, cos, sin), right (1, 0, 0)
    dir[0] = px;
    dir[1] = -std::sin(pitch) + py * std::cos(pitch);
    dir[2] = std::cos(pitch) + py * std::sin(pitch);
    return dir[1] < 0;
}

bool GroundPlane::map(double x, double y, double& s, double& t) const {
    double dir[3];
    if (!ray(x, y, dir)) return false;
    const double lambda = p_.camera_height / -dir[1];
    s = lambda * dir[0] / period_;
    t = lambda * dir[2] / period_;
    return std::isfinite(s) && std::isfinite(t);
}

bool GroundPlane::derivatives(double x, double y, double d[4]) const {
    double dir[3];
    if (!ray(x, y, dir)) return false;
    const double tanh = std::tan(0.5 * p_.vfov_deg * kPi / 180.0);
    const double aspect = double(p_.width) / p_.height;
    const double pitch = p_.pitch_deg * kPi / 180.0;
    // d(dir)/dx and d(dir)/dy: the image plane is linear in x and y.
    const double ddx[3] = {2.0 / p_.width * tanh * aspect, 0.0, 0.0};
    const double ky = -2.0 / p_.height * tanh;
    const double ddy[3] = {0.0, ky * std::cos(pitch), ky * std::sin(pitch)};
    // P = C + h dir / q with q = -dir.y: dP = h (ddir q - dir dq) / q^2, dq = -ddir.y.
    const double q = -dir[1], h = p_.camera_height;
    auto dP = [&](const double dd[3], int axis) {
        const double dq = -dd[1];
        return h * (dd[axis] * q - dir[axis] * dq) / (q * q) / period_;
    };
    d[0] = dP(ddx, 0);  // dsdx
    d[1] = dP(ddx, 2);  // dtdx
    d[2] = dP(ddy, 0);  // dsdy
    d[3] = dP(ddy, 2);  // dtdy
    return true;
}

RequestArrays GroundPlane::requests() const {
    return scene::pixel_requests(*this, Wrap::Periodic, Wrap::Periodic);
}

std::string GroundPlane::key() const {
    char buf[256];
    std::snprintf(buf, sizeof buf, "groundplane-%dx%d-h%g-p%g-f%g-tex%d-c%d-l%d-m%g", p_.width,
                  p_.height, p_.camera_height, p_.pitch_deg, p_.vfov_deg, p_.texture_size,
                  p_.checks, p_.line_width, p_.magnification);
    return buf;
}

}  // namespace batchtex
