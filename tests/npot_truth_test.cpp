// Trilinear, aniso and ewa on textures whose levels are not powers of two (255^2, 257^2,
// 300x37, 1x300), against the supersampled Gaussian truth of the report harness.
#include <cmath>
#include <vector>

#include <doctest/doctest.h>

#include "batchtex/batchtex.h"

#include "report/truth.h"
#include "test_util.h"

using namespace batchtex;

namespace {

// An image whose pixels all map by one Jacobian J (level-0 texels per pixel step) around a
// centre: the truth then sees exactly the footprint the requests describe.
class AffineScene : public SceneMapping {
  public:
    AffineScene(int size, double s0, double t0, const double j[4], int w0, int h0)
        : n_(size), s0_(s0), t0_(t0), w0_(w0), h0_(h0) {
        for (int k = 0; k < 4; ++k) j_[k] = j[k];
    }
    int width() const override { return n_; }
    int height() const override { return n_; }
    bool map(double x, double y, double& s, double& t) const override {
        const double dx = x - 0.5 * n_, dy = y - 0.5 * n_;
        s = s0_ + (j_[0] * dx + j_[2] * dy) / w0_;
        t = t0_ + (j_[1] * dx + j_[3] * dy) / h0_;
        return true;
    }
    const std::vector<float>& background() const override { return bg_; }

  private:
    int n_;
    double s0_, t0_, j_[4];
    int w0_, h0_;
    std::vector<float> bg_{0.0f};
};

// A seamless periodic texture: 0.5 plus eight waves of integer frequencies up to `fmax`
// cycles along each axis (at most a quarter of its texels).
Image wave_texture(int w, int h, double fmax, uint64_t seed) {
    test::Rng rng(seed);
    struct Wave {
        double fx, fy, phase, amp;
    };
    std::vector<Wave> waves;
    for (int k = 0; k < 8; ++k)
        waves.push_back({std::floor(rng.uniform(0, std::min(fmax, w / 4.0) + 1)),
                         std::floor(rng.uniform(0, std::min(fmax, h / 4.0) + 1)),
                         rng.uniform(0, 6.283185307), 0.06});
    Image img(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double v = 0.5;
            for (const Wave& a : waves)
                v += a.amp * std::cos(6.283185307 * (a.fx * (x + 0.5) / w + a.fy * (y + 0.5) / h) +
                                      a.phase);
            img.texel(x, y)[0] = float(v);
        }
    return img;
}

}  // namespace

TEST_CASE(
    "filters: on non-power-of-two pyramids trilinear, aniso and ewa stay close to the truth") {
    // Footprints of 30 to 200 level-0 texels, isotropic and 3:1 at random angles, over
    // waves of 0 to 3 cycles per texture: the coarse levels, where floor-halving makes
    // texels up to 2x the nominal 2^l (255 -> 127 -> ... -> 3 -> 1: texels of 85 and 255
    // level-0 texels where 2^l says 64 and 128). RMSE over every footprint:
    //              real sizes (now)          nominal 2^l (before)
    //   255^2      0.0257  0.0116  0.0207    0.0305  0.0161  0.0243   (trilinear aniso ewa)
    //   257^2      0.0205  0.0108  0.0148    0.0206  0.0109  0.0149
    //   300x37     0.0052  0.0051  0.0050    0.0051  0.0051  0.0051
    //   1x300      0.0205  0.0112  0.0132    0.0186  0.0082  0.0153
    // The 255^2 bounds lie between the two (the nominal choice fails them); elsewhere the
    // two choices differ by less than the noise of this set (257 and 300 are within 1.17x
    // of the nominal sizes), or the nominal one does better (1x300: the footprint's extent
    // along the one-texel axis drives both choices), and the bounds are the measured RMSE
    // plus 10%: a regression guard.
    struct Case {
        int w, h;
        double bound[3];  // trilinear, aniso, ewa
    };
    const Case cases[] = {{255, 255, {0.0280, 0.0139, 0.0225}},
                          {257, 257, {0.0226, 0.0120, 0.0164}},
                          {300, 37, {0.0057, 0.0057, 0.0056}},
                          {1, 300, {0.0226, 0.0124, 0.0146}}};
    const Filter filters[3] = {Filter::Trilinear, Filter::Aniso, Filter::EWA};
    const int pixels = 12;
    for (const Case& c : cases) {
        CAPTURE(c.w);
        CAPTURE(c.h);
        const MipPyramid tex(wave_texture(c.w, c.h, 3, uint64_t(c.w) * 31 + c.h));
        test::Rng rng(uint64_t(c.w) + 7 * c.h);
        std::vector<Isa> isas = supported_isas();
        std::vector<double> err(3 * isas.size(), 0.0);
        size_t count = 0;
        for (double major : {30.0, 50.0, 70.0, 100.0, 140.0, 200.0})
            for (double ecc : {1.0, 3.0}) {
                const double a = rng.uniform(0, 6.283185307), co = std::cos(a), si = std::sin(a);
                const double j[4] = {major * co, major * si, -major / ecc * si, major / ecc * co};
                const double s0 = rng.uniform(), t0 = rng.uniform();
                const AffineScene scene(pixels, s0, t0, j, c.w, c.h);
                TruthOptions topt;
                topt.samples = 256;
                const Image truth = render_truth(scene, tex, topt);
                std::vector<float> s, t, d[4];
                for (int y = 0; y < pixels; ++y)
                    for (int x = 0; x < pixels; ++x) {
                        double ss, tt;
                        scene.map(x + 0.5, y + 0.5, ss, tt);
                        s.push_back(float(ss)), t.push_back(float(tt));
                        d[0].push_back(float(j[0] / c.w)), d[1].push_back(float(j[1] / c.h));
                        d[2].push_back(float(j[2] / c.w)), d[3].push_back(float(j[3] / c.h));
                    }
                const SampleRequests req{s.data(),    t.data(),    d[0].data(), d[1].data(),
                                         d[2].data(), d[3].data(), s.size()};
                std::vector<float> out(s.size());
                for (size_t k = 0; k < isas.size(); ++k)
                    for (int f = 0; f < 3; ++f) {
                        TextureOpt opt;
                        opt.filter = filters[f];
                        sample(tex, opt, req, 1, out.data(), SampleConfig{1, isas[k]});
                        for (size_t i = 0; i < s.size(); ++i) {
                            const double e =
                                double(out[i]) - truth.texel(int(i) % pixels, int(i) / pixels)[0];
                            err[3 * k + size_t(f)] += e * e;
                        }
                    }
                count += s.size();
            }
        for (size_t k = 0; k < isas.size(); ++k)
            for (int f = 0; f < 3; ++f) {
                const std::string iname = isa_name(isas[k]), fname = filter_name(filters[f]);
                INFO(iname << " " << fname);
                const double rmse = std::sqrt(err[3 * k + size_t(f)] / double(count));
                CAPTURE(rmse);
                CHECK(rmse < c.bound[f]);
            }
    }
}
