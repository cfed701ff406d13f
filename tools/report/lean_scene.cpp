// The LEAN scene: naive filtered normals vs LEAN vs a supersampled truth on the ground plane.
#include "report/lean_scene.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>

#include "base/parallel.h"
#include "base/timer.h"
#include "reference/lean.h"
#include "reference/reference.h"
#include "report/metrics.h"
#include "report/pixel_filter.h"

namespace batchtex {

namespace {

constexpr double kPi2 = 6.283185307179586;

// Unit normals after the build's clamps (NaN -> flat, nz >= kLeanMinNz), 3 channels.
Image clean_normals(const Image& n) {
    Image out(n.width, n.height, 3);
    for (int y = 0; y < n.height; ++y)
        for (int x = 0; x < n.width; ++x) {
            const float* t = n.texel(x, y);
            const float z =
                n.nchannels >= 3 ? t[2] : std::sqrt(std::max(0.0f, 1 - t[0] * t[0] - t[1] * t[1]));
            float lobe[5];
            lean_lobe_of_normal(t[0], t[1], z, 0.0f, lobe);
            const float inv = 1.0f / std::sqrt(lobe[0] * lobe[0] + lobe[1] * lobe[1] + 1.0f);
            float* o = out.texel(x, y);
            o[0] = lobe[0] * inv, o[1] = lobe[1] * inv, o[2] = inv;
        }
    return out;
}

// View direction (tangent frame, toward the camera) at a point of the plane given by its
// unreduced (s, t).
void view_dir(const GroundPlane& g, double s, double t, double v[3]) {
    const double x = -s * g.period(), y = -t * g.period(), z = g.params().camera_height;
    const double inv = 1 / std::sqrt(x * x + y * y + z * z);
    v[0] = x * inv, v[1] = y * inv, v[2] = z * inv;
}

Image grey(const Image& one) {
    Image out(one.width, one.height, 3);
    for (size_t i = 0; i < one.texels.size(); ++i)
        for (int c = 0; c < 3; ++c) out.texels[3 * i + c] = one.texels[i];
    return out;
}

Image abs_diff(const Image& a, const Image& b) {
    Image d = a;
    for (size_t i = 0; i < d.texels.size(); ++i) d.texels[i] = std::abs(a.texels[i] - b.texels[i]);
    return d;
}

}  // namespace

Image procedural_bump_normals(int size, uint64_t seed) {
    if (size < 16)
        throw Error("procedural_bump_normals: size must be >= 16 (got " + std::to_string(size) +
                    ")");
    struct Wave {
        double fx, fy, slope, phase;  // integer cycles per texture; slope amplitude
    };
    std::vector<Wave> waves;
    SplitMix64 rng{seed};
    // Ridges along s (their crests run along t): the anisotropic part.
    waves.push_back({double(size / 12), double(size / 128), 0.35, 0.3});
    waves.push_back({double(size / 20), -double(size / 256), 0.2, 1.7});
    // Random waves, wavelengths 8 to 32 texels.
    for (int k = 0; k < 8; ++k) {
        const double wl = 8 * std::pow(4.0, rng.uniform());
        const double a = kPi2 * rng.uniform();
        waves.push_back({std::round(size / wl * std::cos(a)), std::round(size / wl * std::sin(a)),
                         0.15, kPi2 * rng.uniform()});
    }
    Image img(size, size, 3);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            // Height h = sum A sin(2 pi (fx x + fy y) / size + phase) at the texel centre;
            // slope amplitude A 2 pi |f| / size = w.slope. Normal ~ (-dh/dx, -dh/dy, 1).
            double gx = 0, gy = 0;
            for (const Wave& w : waves) {
                const double f = std::hypot(w.fx, w.fy);
                if (f == 0) continue;
                const double ph = kPi2 * (w.fx * (x + 0.5) + w.fy * (y + 0.5)) / size + w.phase;
                const double c = w.slope * std::cos(ph) / f;
                gx += c * w.fx, gy += c * w.fy;
            }
            const double inv = 1 / std::sqrt(gx * gx + gy * gy + 1);
            float* o = img.texel(x, y);
            o[0] = float(-gx * inv), o[1] = float(-gy * inv), o[2] = float(inv);
        }
    return img;
}

LeanSceneResult render_lean_scene(const Image& normals, const LeanSceneParams& p) {
    if (normals.width < 1 || normals.height < 1) throw Error("lean scene: empty normal map");
    if (p.samples < 1) throw Error("lean scene: samples must be >= 1");
    if (p.repeat < 1) throw Error("lean scene: repeat must be >= 1");
    GroundPlane::Params gp = p.plane;
    gp.texture_size = normals.width;
    const GroundPlane scene(gp);
    LeanOptions lo;
    lo.base_roughness = p.base_roughness;
    lo.encoding = NormalEncoding::Signed;
    const LeanMap map = LeanMap::from_normals(normals, lo);
    const float s0 = map.base_variance();
    const MipPyramid npyr(clean_normals(normals));

    double l[3] = {p.light_dir[0], p.light_dir[2], p.light_dir[1]};  // world -> tangent
    const double ll = std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    if (!(ll > 0) || !(l[2] > 0)) throw Error("lean scene: the light must be above the plane");
    for (double& c : l) c /= ll;
    const float lzE = float(l[2]) * p.irradiance;

    const RequestArrays hits = compact_hits(scene.requests());
    const size_t n = hits.size();
    std::vector<float> lx(n, float(l[0])), ly(n, float(l[1])), lz(n, float(l[2]));
    std::vector<float> vx(n), vy(n), vz(n);
    for (size_t i = 0; i < n; ++i) {
        const size_t px = hits.pixel[i];
        double s, t, v[3];
        scene.map(double(px % size_t(gp.width)) + 0.5, double(px / size_t(gp.width)) + 0.5, s, t);
        view_dir(scene, s, t, v);
        vx[i] = float(v[0]), vy[i] = float(v[1]), vz[i] = float(v[2]);
    }
    const SampleRequests req = hits.view();
    const int threads = p.config.threads;

    LeanSceneResult r;
    r.pixels = n;
    std::vector<float> f(n), nbuf(3 * n);
    LeanLobes lobes;
    auto shade = [&] {
        base::parallel_chunks(n, 4096, threads, [&](size_t b, size_t e) {
            const LeanLobesView sub{lobes.channel(0) + b, lobes.channel(1) + b,
                                    lobes.channel(2) + b, lobes.channel(3) + b,
                                    lobes.channel(4) + b, e - b};
            lean_brdf(sub, {lx.data() + b, ly.data() + b, lz.data() + b, e - b},
                      {vx.data() + b, vy.data() + b, vz.data() + b, e - b},
                      LeanBrdf{p.f0, p.masking}, f.data() + b, p.config.isa);
        });
    };
    auto to_image = [&] {
        std::vector<float> rad(n);
        for (size_t i = 0; i < n; ++i) rad[i] = f[i] * lzE;
        return grey(compose_image(hits, rad.data(), 1, {0.0f}));
    };

    // (a) naive: filtered normals, renormalised, the base lobe.
    r.naive_ns = base::median_seconds(p.repeat, threads == 1,
                                      [&] {
                                          sample(npyr, p.opt, req, 3, nbuf.data(), p.config);
                                          lean_lobes_from_normals({nbuf.data(), nbuf.data() + n,
                                                                   nbuf.data() + 2 * n, n},
                                                                  s0, lobes, p.config.isa);
                                          shade();
                                      }) *
                 1e9 / double(std::max<size_t>(n, 1));
    r.naive = to_image();

    // (b) LEAN.
    r.lean_ns = base::median_seconds(p.repeat, threads == 1,
                                     [&] {
                                         map.lookup(p.opt, req, lobes, p.config);
                                         shade();
                                     }) *
                1e9 / double(std::max<size_t>(n, 1));
    r.lean = to_image();

    // (c) truth: each subsample shaded with the base-level normal at the exact mapping.
    const int w = gp.width, h = gp.height;
    Image truth(w, h, 1);
    const reference::Strata strata(p.samples);
    constexpr double kSigma = 0.5, kRadius = 1.5;
    TextureOpt topt;
    topt.swrap = topt.twrap = Wrap::Periodic;
    const float lf[3] = {float(l[0]), float(l[1]), float(l[2])};
    const bool vcavity = p.masking == LeanMasking::VCavity;
    std::atomic<int> rows_done{0};
    auto rows = [&](size_t y0, size_t y1) {
        for (int y = int(y0); y != int(y1); ++y) {
            for (int x = 0; x < w; ++x) {
                double acc = 0;
                const double wsum = reference::for_each_subsample(
                    strata, p.seed, x, y, w, kSigma, kRadius, [&](double dx, double dy, double wt) {
                        double s, t;
                        if (!scene.map(x + 0.5 + dx, y + 0.5 + dy, s, t)) return;
                        float nn[3], lobe[5];
                        reference::bilinear_at(npyr, 0, float(s - std::floor(s)),
                                               float(t - std::floor(t)), topt, nn);
                        lean_lobe_of_normal(nn[0], nn[1], nn[2], s0, lobe);
                        double v[3];
                        view_dir(scene, s, t, v);
                        const float vf[3] = {float(v[0]), float(v[1]), float(v[2])};
                        const reference::LeanLobe b{lobe[0], lobe[1], lobe[2], lobe[3], lobe[4]};
                        acc += wt * double(reference::lean_brdf(b, lf, vf, p.f0, vcavity)) * lzE;
                    });
                truth.texel(x, y)[0] = float(acc / wsum);
            }
            const int done = ++rows_done;
            if (p.progress) reference::print_row_progress("lean truth", done, h);
        }
    };
    base::parallel_chunks(size_t(h), 1, p.truth_threads, rows);  // one row per chunk
    r.truth = grey(truth);

    std::vector<unsigned char> mask(size_t(w) * h, 0);
    for (size_t i = 0; i < n; ++i) mask[hits.pixel[i]] = 1;
    r.naive_rmse = compare_images(r.naive, r.truth, 1, mask.data()).rmse;
    r.lean_rmse = compare_images(r.lean, r.truth, 1, mask.data()).rmse;
    r.naive_error = abs_diff(r.naive, r.truth);
    r.lean_error = abs_diff(r.lean, r.truth);
    return r;
}

}  // namespace batchtex
