// LEADR under an environment map: filtered importance sampling of the lobe, with the
// BRDF kernels and the environment's filtered lookup doing the batched work.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "batchtex/leadr.h"

#include "base/parallel.h"
#include "base/rng.h"

namespace batchtex {

namespace {

constexpr double kTwoPi = 6.283185307179586;

// Requests per batch of work: samples x this many directions go through the kernels at once.
constexpr size_t kChunk = 512;

}  // namespace

void leadr_env_radiance(const LeanLobesView& b, const DirectionsView& v, const EnvMap& env,
                        const LeadrEnvOptions& o, float* rgb, const SampleConfig& config) {
    const size_t n = b.n;
    if (o.samples < 1)
        throw Error("leadr_env_radiance: samples must be >= 1 (got " + std::to_string(o.samples) +
                    ")");
    if (env.nfaces() == 0) throw Error("leadr_env_radiance: empty environment map");
    if (v.n != n)
        throw Error("leadr_env_radiance: v has " + std::to_string(v.n) + " directions for " +
                    std::to_string(n) + " lobes");
    if (n && (!b.bx || !b.by || !b.sxx || !b.syy || !b.sxy || !v.x || !v.y || !v.z || !rgb))
        throw Error("leadr_env_radiance: an array is null");
    if (!(o.brdf.f0 >= 0.0f && o.brdf.f0 <= 1.0f))
        throw Error("leadr_env_radiance: f0 must be in [0, 1] (got " + std::to_string(o.brdf.f0) +
                    ")");
    if (n == 0) return;
    const size_t ns = size_t(o.samples);
    // Jittered strata nx x ny = ns over the Box-Muller square (nx the largest divisor of ns
    // at most sqrt(ns)): radius and angle of the Gaussian draws are stratified.
    size_t nx = size_t(std::sqrt(double(ns)));
    while (nx > 1 && ns % nx != 0) --nx;
    const size_t ny = ns / nx;
    const int nc = std::min(env.nchannels(), 3);
    SampleConfig inner = config;
    inner.threads = 1;  // the chunks below are the parallel work

    base::parallel_chunks(n, kChunk, config.threads, [&](size_t i0, size_t i1) {
        const size_t m = (i1 - i0) * ns;
        // Per sample: its lobe, l and v (tangent), the pdf, then the world direction and
        // its differentials for the lookup.
        LeanLobes lobes;
        lobes.resize(m);
        std::vector<float> dirs[6], pdf(m), r(m), envreq[9], look(size_t(env.nchannels()) * m);
        for (auto& d : dirs) d.resize(m);
        for (auto& d : envreq) d.resize(m);
        for (size_t i = i0; i < i1; ++i) {
            SplitMix64 rng{o.seed * 0x9e3779b97f4a7c15ull + i};
            const double bx = b.bx[i], by = b.by[i], sxx = b.sxx[i], syy = b.syy[i], sxy = b.sxy[i];
            const double l11 = std::sqrt(std::max(sxx, 0.0));
            const double l21 = l11 > 0 ? sxy / l11 : 0.0;
            const double l22 = std::sqrt(std::max(syy - l21 * l21, 0.0));
            const double det = std::max(sxx * syy - sxy * sxy, 1e-30);
            double vx = v.x[i], vy = v.y[i], vz = v.z[i];
            const double vl = std::sqrt(vx * vx + vy * vy + vz * vz);
            const bool valid = std::isfinite(vl) && vl > 0;
            if (valid) vx /= vl, vy /= vl, vz /= vl;
            for (size_t k = 0; k < ns; ++k) {
                const size_t j = (i - i0) * ns + k;
                // Box-Muller on a jittered stratum: two standard normals.
                const double u1 = 1.0 - (double(k % nx) + rng.uniform()) / double(nx);
                const double u2 = (double(k / nx) + rng.uniform()) / double(ny);
                const double rad = std::sqrt(-2.0 * std::log(u1));
                const double z1 = rad * std::cos(kTwoPi * u2), z2 = rad * std::sin(kTwoPi * u2);
                const double ex = l11 * z1, ey = l21 * z1 + l22 * z2;
                const double x = bx + ex, y = by + ey;  // the facet's slope (LEAN's sign)
                const double q = (ex * ex * syy - 2 * ex * ey * sxy + ey * ey * sxx) / det;
                const double p22 = std::exp(-0.5 * q) / (kTwoPi * std::sqrt(det));
                const double mz = 1 / std::sqrt(1 + x * x + y * y), mx = x * mz, my = y * mz;
                const double vm = vx * mx + vy * my + vz * mz;
                const double lx = 2 * vm * mx - vx, ly = 2 * vm * my - vy, lz = 2 * vm * mz - vz;
                // p(l) = D(m) mz / (4 |v.m|), D(m) mz = p22 / mz^3.
                const double pl = p22 / (mz * mz * mz) / (4 * std::max(std::abs(vm), 1e-12));
                float* lobe[5] = {lobes.channel(0), lobes.channel(1), lobes.channel(2),
                                  lobes.channel(3), lobes.channel(4)};
                lobe[0][j] = b.bx[i], lobe[1][j] = b.by[i], lobe[2][j] = b.sxx[i];
                lobe[3][j] = b.syy[i], lobe[4][j] = b.sxy[i];
                const bool ok = valid && vm > 0 && std::isfinite(pl) && pl > 0;
                dirs[0][j] = float(lx), dirs[1][j] = float(ly), dirs[2][j] = ok ? float(lz) : 0.0f;
                dirs[3][j] = float(vx), dirs[4][j] = float(vy), dirs[5][j] = float(vz);
                // (Clamped before the float conversion: an extreme lobe's pdf can pass FLT_MAX.)
                pdf[j] = ok ? float(std::min(pl, 1e38)) : 0.0f;
                // World direction and a footprint of solid angle 1 / (N p) around it.
                double w[3], t1[3], t2[3];
                for (int c = 0; c < 3; ++c)
                    w[c] = lx * o.frame[0][c] + ly * o.frame[1][c] + lz * o.frame[2][c];
                const double wl = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
                const double a[3] = {std::abs(w[0]) < 0.9 * wl ? 1.0 : 0.0,
                                     std::abs(w[0]) < 0.9 * wl ? 0.0 : 1.0, 0.0};
                t1[0] = w[1] * a[2] - w[2] * a[1], t1[1] = w[2] * a[0] - w[0] * a[2];
                t1[2] = w[0] * a[1] - w[1] * a[0];
                t2[0] = w[1] * t1[2] - w[2] * t1[1], t2[1] = w[2] * t1[0] - w[0] * t1[2];
                t2[2] = w[0] * t1[1] - w[1] * t1[0];
                const double len = ok ? std::min(std::sqrt(1 / (double(ns) * pl)), 1e30) : 0.0;
                const double n1 = std::sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
                const double n2 = std::sqrt(t2[0] * t2[0] + t2[1] * t2[1] + t2[2] * t2[2]);
                for (int c = 0; c < 3; ++c) {
                    envreq[c][j] = float(ok ? w[c] / wl : (c == 1 ? 1.0 : 0.0));
                    envreq[3 + c][j] = float(n1 > 0 ? t1[c] / n1 * len : 0.0);
                    envreq[6 + c][j] = float(n2 > 0 ? t2[c] / n2 * len : 0.0);
                }
            }
        }
        leadr_radiance(lobes.view(), {dirs[0].data(), dirs[1].data(), dirs[2].data(), m},
                       {dirs[3].data(), dirs[4].data(), dirs[5].data(), m}, o.brdf, r.data(),
                       config.isa);
        EnvRequests req;
        for (int c = 0; c < 3; ++c) {
            req.dir[c] = envreq[c].data();
            req.ddx[c] = envreq[3 + c].data();
            req.ddy[c] = envreq[6 + c].data();
        }
        req.n = m;
        env.lookup(o.env_opt, req, env.nchannels(), look.data(), inner);
        for (size_t i = i0; i < i1; ++i) {
            double acc[3] = {0, 0, 0};
            for (size_t k = 0; k < ns; ++k) {
                const size_t j = (i - i0) * ns + k;
                if (!(pdf[j] > 0) || !(r[j] > 0)) continue;
                const double wgt = double(r[j]) / pdf[j];
                for (int c = 0; c < 3; ++c)
                    acc[c] += wgt * look[size_t(std::min(c, nc - 1)) * m + j];
            }
            for (int c = 0; c < 3; ++c) rgb[size_t(c) * n + i] = float(acc[c] / double(ns));
        }
    });
}

}  // namespace batchtex
