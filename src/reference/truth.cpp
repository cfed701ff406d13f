// The supersampled Gaussian truth.
#include "batchtex/truth.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>

#include "reference/reference.h"
#include "reference/rng.h"

namespace batchtex {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Shirley-Chiu concentric map of [0,1)^2 onto the unit disc (keeps stratification).
void concentric_disc(double u, double v, double& x, double& y) {
    const double a = 2 * u - 1, b = 2 * v - 1;
    if (a == 0 && b == 0) {
        x = y = 0;
        return;
    }
    double r, phi;
    if (std::abs(a) > std::abs(b)) {
        r = a;
        phi = (kPi / 4) * (b / a);
    } else {
        r = b;
        phi = (kPi / 2) - (kPi / 4) * (a / b);
    }
    x = r * std::cos(phi);
    y = r * std::sin(phi);
}

// Strata grid nx * ny = samples with nx the largest divisor <= sqrt(samples).
void strata(int samples, int& nx, int& ny) {
    nx = int(std::sqrt(double(samples)));
    while (nx > 1 && samples % nx != 0) --nx;
    ny = samples / nx;
}

}  // namespace

std::string truth_key(const std::string& scene_key, const TruthOptions& opt) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "-truth-n%d-sg%g-r%g-seed%llu-%s-%s", opt.samples, opt.sigma,
                  opt.radius, static_cast<unsigned long long>(opt.seed), wrap_name(opt.swrap),
                  wrap_name(opt.twrap));
    return scene_key + buf;
}

Image render_truth(const SceneMapping& scene, const MipPyramid& tex, const TruthOptions& opt) {
    if (opt.samples < 1) throw Error("truth: samples must be >= 1");
    if (!(opt.sigma > 0) || !(opt.radius > 0)) throw Error("truth: sigma and radius must be > 0");
    const int w = scene.width(), h = scene.height(), nc = tex.nchannels();
    const std::vector<float>& bg = scene.background();
    Image out(w, h, nc);
    int nx, ny;
    strata(opt.samples, nx, ny);
    TextureOpt topt;
    topt.swrap = opt.swrap;
    topt.twrap = opt.twrap;
    std::atomic<int> rows_done{0};

    auto render_rows = [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y != rows.end(); ++y) {
            for (int x = 0; x < w; ++x) {
                SplitMix64 rng{opt.seed * 0x632be59bd9b4e019ull + uint64_t(y) * w + x};  // a stream per pixel
                double acc[4] = {0, 0, 0, 0}, wsum = 0;
                for (int j = 0; j < ny; ++j)
                    for (int i = 0; i < nx; ++i) {
                        double dx, dy;
                        concentric_disc((i + rng.uniform()) / nx, (j + rng.uniform()) / ny, dx, dy);
                        dx *= opt.radius;
                        dy *= opt.radius;
                        const double wt = std::exp(-(dx * dx + dy * dy) / (2 * opt.sigma * opt.sigma));
                        double s, t;
                        float v[4];
                        if (scene.map(x + 0.5 + dx, y + 0.5 + dy, s, t)) {
                            // Reduce in double so the float lookup keeps its precision.
                            if (opt.swrap == Wrap::Periodic) s -= std::floor(s);
                            if (opt.twrap == Wrap::Periodic) t -= std::floor(t);
                            reference::bilinear_at(tex, 0, float(s), float(t), topt, v);
                        } else {
                            for (int c = 0; c < nc; ++c) v[c] = c < int(bg.size()) ? bg[c] : 0.0f;
                        }
                        for (int c = 0; c < nc; ++c) acc[c] += wt * v[c];
                        wsum += wt;
                    }
                for (int c = 0; c < nc; ++c) out.texel(x, y)[c] = float(acc[c] / wsum);
            }
            const int done = ++rows_done;
            if (opt.progress && (done % 8 == 0 || done == h)) {
                const int bar = 40 * done / h;
                std::fprintf(stderr, "\rtruth: [%.*s%*s] %3d%%", bar,
                             "########################################", 40 - bar, "",
                             100 * done / h);
                if (done == h) std::fputc('\n', stderr);
            }
        }
    };
    const tbb::blocked_range<int> all(0, h, 1);
    if (opt.threads == 1) {
        render_rows(all);
    } else if (opt.threads <= 0) {
        tbb::parallel_for(all, render_rows);
    } else {
        tbb::task_arena arena(opt.threads);
        arena.execute([&] { tbb::parallel_for(all, render_rows); });
    }
    return out;
}

}  // namespace batchtex
