// The supersampled Gaussian truth.
#include "report/truth.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>

#include "base/parallel.h"
#include "reference/reference.h"
#include "report/pixel_filter.h"

namespace batchtex {

std::string truth_key(const std::string& scene_key, const TruthOptions& opt) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "-truth-n%d-sg%g-r%g-seed%llu-%s-%s", opt.samples, opt.sigma,
                  opt.radius, static_cast<unsigned long long>(opt.seed), wrap_name(opt.swrap),
                  wrap_name(opt.twrap));
    return scene_key + buf;
}

Image render_truth(const SceneMapping& scene, const MipPyramid& tex, const TruthOptions& opt) {
    return render_truth(scene, tex, opt, {});
}

Image render_truth(const SceneMapping& scene, const MipPyramid& tex, const TruthOptions& opt,
                   const std::function<float(float)>& shade) {
    if (opt.samples < 1) throw Error("truth: samples must be >= 1");
    if (!(opt.sigma > 0) || !(opt.radius > 0)) throw Error("truth: sigma and radius must be > 0");
    const int w = scene.width(), h = scene.height(), nc = tex.nchannels();
    const std::vector<float>& bg = scene.background();
    Image out(w, h, nc);
    const reference::Strata strata(opt.samples);
    TextureOpt topt;
    topt.swrap = opt.swrap;
    topt.twrap = opt.twrap;
    std::atomic<int> rows_done{0};

    auto render_rows = [&](size_t y0, size_t y1) {
        for (int y = int(y0); y != int(y1); ++y) {
            for (int x = 0; x < w; ++x) {
                double acc[4] = {0, 0, 0, 0};
                const double wsum = reference::for_each_subsample(
                    strata, opt.seed, x, y, w, opt.sigma, opt.radius,
                    [&](double dx, double dy, double wt) {
                        double s, t;
                        float v[4];
                        if (scene.map(x + 0.5 + dx, y + 0.5 + dy, s, t)) {
                            // Reduce in double so the float lookup keeps its precision.
                            if (opt.swrap == Wrap::Periodic) s -= std::floor(s);
                            if (opt.twrap == Wrap::Periodic) t -= std::floor(t);
                            reference::bilinear_at(tex, 0, float(s), float(t), topt, v);
                            if (shade)
                                for (int c = 0; c < nc; ++c) v[c] = shade(v[c]);
                        } else {
                            for (int c = 0; c < nc; ++c) v[c] = c < int(bg.size()) ? bg[c] : 0.0f;
                        }
                        for (int c = 0; c < nc; ++c) acc[c] += wt * v[c];
                    });
                for (int c = 0; c < nc; ++c) out.texel(x, y)[c] = float(acc[c] / wsum);
            }
            const int done = ++rows_done;
            if (opt.progress) reference::print_row_progress("truth", done, h);
        }
    };
    base::parallel_chunks(size_t(h), 1, opt.threads, render_rows);  // one row per chunk
    return out;
}

}  // namespace batchtex
