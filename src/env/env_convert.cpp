// Resampling between environment layouts, disc lookups, power and comparison.
#include "batchtex/env_convert.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include "batchtex/env_layouts.h"

#include "env/env_parallel.h"

namespace batchtex {

namespace {

bool disc_to_direction(EnvFormat f, double u, double v, double d[3]) {
    switch (f) {
        case EnvFormat::MirrorBall:
            return mirrorball_to_direction(u, v, d);
        case EnvFormat::SphereMap:
            return spheremap_to_direction(u, v, d);
        default:
            return angular_to_direction(u, v, d);
    }
}

void direction_to_disc(EnvFormat f, const double d[3], double& u, double& v) {
    switch (f) {
        case EnvFormat::MirrorBall:
            direction_to_mirrorball(d[0], d[1], d[2], u, v);
            break;
        case EnvFormat::SphereMap:
            direction_to_spheremap(d[0], d[1], d[2], u, v);
            break;
        default:
            direction_to_angular(d[0], d[1], d[2], u, v);
            break;
    }
}

// Solid angle per unit disc area (x, y units) at radius r.
double disc_density(EnvFormat f, double r) {
    if (f != EnvFormat::Angular) return 4;  // mirror ball / sphere map: equal-area
    return r > 1e-8 ? kPi * std::sin(kPi * r) / r : kPi * kPi;
}

// Solid angle of pixel (i, j) of an N x N disc image: the part inside the disc, by the
// midpoint rule on a k x k grid (16 x 16 on the rim, 4 x 4 inside, where it is smooth).
double disc_pixel_solid_angle(EnvFormat f, int i, int j, int n) {
    const double h = 2.0 / n;  // pixel size in disc units
    const double x0 = -1 + i * h, y0 = 1 - (j + 1) * h;
    auto r_at = [](double x, double y) { return std::sqrt(x * x + y * y); };
    double rmin = 2, rmax = 0;
    for (int c = 0; c < 4; ++c) {
        const double r = r_at(x0 + (c & 1) * h, y0 + (c >> 1) * h);
        rmin = std::min(rmin, r);
        rmax = std::max(rmax, r);
    }
    const bool straddles_axis = (x0 < 0 && x0 + h > 0) || (y0 < 0 && y0 + h > 0);
    if (straddles_axis) rmin = 0;
    if (rmin >= 1) return 0;
    const int k = rmax > 1 ? 16 : 4;
    double sum = 0;
    for (int b = 0; b < k; ++b)
        for (int a = 0; a < k; ++a) {
            const double r = r_at(x0 + (a + 0.5) * h / k, y0 + (b + 0.5) * h / k);
            if (r <= 1) sum += disc_density(f, r);
        }
    return sum * h * h / (k * k);
}

// Every texel of an environment: face, column, row, its values, solid angle and centre
// direction (false when the centre holds no direction).
struct Texel {
    int face, i, j;
    const float* value;
    double omega;
    double d[3];
    bool has_dir;
};

void for_each_texel(const EnvImage& env, const std::function<void(const Texel&)>& fn) {
    if (env.is_disc()) {
        // The texels are read in place, as row-major float (what load_env builds).
        if (env.disc.layout() != TexelLayout::Linear || env.disc.format() != TexelFormat::Float)
            throw Error(std::string("EnvImage: the ") + env_format_name(env.format) +
                        " disc image must be a linear float pyramid (got " +
                        (env.disc.layout() == TexelLayout::Tiled ? "tiled " : "linear ") +
                        texel_format_name(env.disc.format()) + ")");
        const ImageView im = env.disc.level(0);
        for (int j = 0; j < im.height; ++j)
            for (int i = 0; i < im.width; ++i) {
                Texel t{0,
                        i,
                        j,
                        im.texel(i, j),
                        disc_pixel_solid_angle(env.format, i, j, im.width),
                        {0, 0, 0},
                        false};
                t.has_dir =
                    disc_to_direction(env.format, (i + 0.5) / im.width, (j + 0.5) / im.height, t.d);
                fn(t);
            }
        return;
    }
    const bool cube = env.map.layout() == EnvLayout::Cube;
    for (int f = 0; f < env.map.nfaces(); ++f) {
        const ImageView im = env.map.face(f).level(0);
        for (int j = 0; j < im.height; ++j)
            for (int i = 0; i < im.width; ++i) {
                Texel t{f, i, j, im.texel(i, j), 0, {0, 0, 0}, true};
                const double s = (i + 0.5) / im.width, tt = (j + 0.5) / im.height;
                if (cube) {
                    t.omega = cube_texel_solid_angle(i, j, im.width);
                    cube_to_direction(f, s, tt, t.d);
                } else {
                    t.omega = latlong_pixel_solid_angle(j, im.width, im.height);
                    latlong_to_direction(s, tt, t.d);
                }
                fn(t);
            }
    }
}

// The direction through output position (u, v) (texel units / size) of a layout.
bool layout_direction(EnvFormat f, int face, double u, double v, double d[3]) {
    if (f == EnvFormat::LatLong) {
        latlong_to_direction(u, v, d);
        return true;
    }
    if (is_cube_format(f)) {
        cube_to_direction(face, u, v, d);
        return true;
    }
    return disc_to_direction(f, u, v, d);
}

}  // namespace

void EnvImage::lookup(const TextureOpt& opt_in, const EnvRequests& req, int nc, float* result,
                      const SampleConfig& config) const {
    if (!is_disc()) {
        map.lookup(opt_in, req, nc, result, config);
        return;
    }
    if (req.n == 0) return;
    if (!req.dir[0] || !req.dir[1] || !req.dir[2])
        throw Error("EnvImage::lookup: direction arrays missing");
    TextureOpt opt = opt_in;
    opt.swrap = opt.twrap = Wrap::Clamp;
    const size_t n = req.n;
    std::vector<float> q(6 * n);
    float* c[6];
    for (int k = 0; k < 6; ++k) c[k] = q.data() + k * n;
    env::parallel_chunks(n, config, [&](size_t b0, size_t e0) {
        for (size_t i = b0; i < e0; ++i) {
            double d[3], dx[3], dy[3];
            for (int k = 0; k < 3; ++k) {
                d[k] = req.dir[k][i];
                dx[k] = req.ddx[k] ? req.ddx[k][i] : 0.0;
                dy[k] = req.ddy[k] ? req.ddy[k][i] : 0.0;
            }
            if (!valid_direction(d[0], d[1], d[2])) {
                c[0][i] = c[1][i] = NAN;
                c[2][i] = c[3][i] = c[4][i] = c[5][i] = 0;
                continue;
            }
            double u, v;
            direction_to_disc(format, d, u, v);
            c[0][i] = float(u);
            c[1][i] = float(v);
            const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            // Central differences of the exact mapping along each differential, at a step of
            // about 1e-4 radians.
            auto diff = [&](const double* w, float& du, float& dv) {
                const double wl = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
                du = dv = 0;
                if (!(wl > 0) || !std::isfinite(wl)) return;
                const double e = 1e-4 * len / wl;
                double p[3], m[3], up, vp, um, vm;
                for (int k = 0; k < 3; ++k) {
                    p[k] = d[k] + e * w[k];
                    m[k] = d[k] - e * w[k];
                }
                direction_to_disc(format, p, up, vp);
                direction_to_disc(format, m, um, vm);
                du = float((up - um) / (2 * e));
                dv = float((vp - vm) / (2 * e));
            };
            diff(dx, c[2][i], c[3][i]);
            diff(dy, c[4][i], c[5][i]);
        }
    });
    SampleRequests r{c[0], c[1], c[2], c[3], c[4], c[5], n};
    sample(disc, opt, r, nc, result, config);
}

double EnvImage::power(int c) const {
    if (!is_disc()) return map.power(c);
    double sum = 0;
    if (c < 0 || c >= nchannels()) return 0;
    for_each_texel(*this, [&](const Texel& t) { sum += t.omega * t.value[c]; });
    return sum;
}

int default_env_size(const EnvImage& in, EnvFormat to) {
    int w, h;  // the input as a lat-long size equivalent
    if (in.is_disc()) {
        w = 2 * in.disc.width();
        h = in.disc.width();
    } else if (in.map.layout() == EnvLayout::Cube) {
        w = 4 * in.map.width();
        h = 2 * in.map.width();
    } else {
        w = in.map.width();
        h = in.map.height();
    }
    if (to == EnvFormat::LatLong) return w;
    if (is_cube_format(to)) return std::max(1, w / 4);
    return std::max(1, h);
}

EnvImage convert_env(const EnvImage& in, EnvFormat to, int size, const TextureOpt& opt,
                     const SampleConfig& config, int latlong_height) {
    if (to == EnvFormat::Auto) throw Error("convert_env: give the output layout");
    if (size <= 0) size = default_env_size(in, to);
    int nfaces = 1, w = size, h = size;
    if (to == EnvFormat::LatLong) h = latlong_height > 0 ? latlong_height : std::max(1, size / 2);
    if (is_cube_format(to)) nfaces = 6;
    const size_t per = size_t(w) * h, npix = per * nfaces;
    std::vector<float> v[9];
    for (auto& a : v) a.resize(npix);
    const double eps = 1e-3;  // central-difference step, in output texels
    for (int f = 0; f < nfaces; ++f)
        for (int j = 0; j < h; ++j)
            for (int i = 0; i < w; ++i) {
                const size_t k = f * per + size_t(j) * w + i;
                const double u = (i + 0.5) / w, vv = (j + 0.5) / h;
                double d[3], a[3], b[3], dd[2][3];
                if (!layout_direction(to, f, u, vv, d)) {
                    // Outside the disc. A ring of 3 pixels past the rim takes the rim's
                    // value (the direction at the same azimuth on the rim, no footprint),
                    // so that rim pixels only partly inside the disc, and footprints that
                    // reach past the rim, see the rim's radiance instead of black. The
                    // rest is invalid: filled with 0.
                    const double x = 2 * u - 1, y = 1 - 2 * vv, r = std::sqrt(x * x + y * y);
                    const bool ring = r < 1 + 3.0 * 2 / w;
                    for (int m = 0; m < 9; ++m) v[m][k] = 0;
                    if (ring) {
                        const double kr = (1 - 1e-12) / r;
                        if (layout_direction(to, f, (x * kr + 1) / 2, (1 - y * kr) / 2, d))
                            for (int m = 0; m < 3; ++m) v[m][k] = float(d[m]);
                    }
                    continue;
                }
                for (int axis = 0; axis < 2; ++axis) {
                    const double du = axis == 0 ? eps / w : 0, dv = axis == 1 ? eps / h : 0;
                    bool pa = layout_direction(to, f, u + du, vv + dv, a);
                    bool pb = layout_direction(to, f, u - du, vv - dv, b);
                    double scale = 1 / (2 * eps);
                    if (!pa) std::copy_n(d, 3, a), scale = 1 / eps;  // one-sided at a rim
                    if (!pb) std::copy_n(d, 3, b), scale = pa ? 1 / eps : 0;
                    for (int m = 0; m < 3; ++m) dd[axis][m] = (a[m] - b[m]) * scale;
                }
                for (int m = 0; m < 3; ++m) {
                    v[m][k] = float(d[m]);
                    v[3 + m][k] = float(dd[0][m]);
                    v[6 + m][k] = float(dd[1][m]);
                }
            }
    EnvRequests r;
    for (int m = 0; m < 3; ++m) {
        r.dir[m] = v[m].data();
        r.ddx[m] = v[3 + m].data();
        r.ddy[m] = v[6 + m].data();
    }
    r.n = npix;
    const int nc = in.nchannels();
    TextureOpt o = opt;
    o.fill = 0;
    std::vector<float> out(size_t(nc) * npix);
    in.lookup(o, r, nc, out.data(), config);
    std::vector<Image> imgs(nfaces, Image(w, h, nc));
    for (int f = 0; f < nfaces; ++f)
        for (size_t p = 0; p < per; ++p)
            for (int c = 0; c < nc; ++c) imgs[f].texels[p * nc + c] = out[c * npix + f * per + p];
    EnvImage res;
    res.format = to;
    if (to == EnvFormat::LatLong) {
        res.map = EnvMap::from_latlong(imgs[0]);
    } else if (nfaces == 6) {
        std::array<Image, 6> faces;
        for (int f = 0; f < 6; ++f) faces[f] = std::move(imgs[f]);
        res.map = EnvMap::from_cube(faces);
    } else {
        res.disc = MipPyramid(imgs[0]);
    }
    return res;
}

EnvDifference compare_env(const EnvImage& a, const EnvImage& b, double max_angle) {
    const bool same =
        a.is_disc() == b.is_disc() && a.nchannels() == b.nchannels() &&
        (a.is_disc() ? a.format == b.format && a.disc.width() == b.disc.width()
                     : a.map.layout() == b.map.layout() && a.map.width() == b.map.width() &&
                           a.map.height() == b.map.height());
    if (!same) throw Error("compare_env: the two environments differ in layout or size");
    // b's texels in the same order as a's.
    std::vector<const float*> bv;
    for_each_texel(b, [&](const Texel& t) { bv.push_back(t.value); });
    const int nc = a.nchannels();
    const double cos_max = std::cos(max_angle);
    double se = 0, sa = 0, sw = 0, mx = 0;
    size_t k = 0;
    for_each_texel(a, [&](const Texel& t) {
        const float* q = bv[k++];
        if (!t.has_dir || t.omega <= 0) return;
        const double len = std::sqrt(t.d[0] * t.d[0] + t.d[1] * t.d[1] + t.d[2] * t.d[2]);
        if (max_angle < kPi && t.d[2] / len < cos_max) return;
        for (int c = 0; c < nc; ++c) {
            const double e = double(t.value[c]) - q[c];
            se += t.omega * e * e;
            sa += t.omega * t.value[c];
            mx = std::max(mx, std::fabs(e));
        }
        sw += t.omega * nc;
    });
    EnvDifference r;
    if (sw > 0) {
        r.rmse = std::sqrt(se / sw);
        r.mean = sa / sw;
        r.rel_rmse = r.mean != 0 ? r.rmse / std::fabs(r.mean) : 0;
    }
    r.max_abs = mx;
    return r;
}

}  // namespace batchtex
