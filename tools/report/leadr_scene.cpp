// The LEADR scene: naive, LEAN and LEADR shading of a displaced ground plane against a
// supersampled truth ray-traced on the height field.
#include "report/leadr_scene.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "batchtex/footprint.h"

#include "base/parallel.h"
#include "base/rng.h"
#include "base/timer.h"
#include "report/pixel_filter.h"

namespace batchtex {

namespace {

// The displaced surface z = k H(x, y) in texel units, H bilinear between texel centres
// (i + 0.5), periodic; with the maximum of each 8x8-texel block's bilinear patch, so a ray
// above a block's maximum crosses it in one step.
class HeightField {
  public:
    static constexpr int kBlock = 8;
    HeightField(const Image& heights, float scale) : w_(heights.width), h_(heights.height) {
        z_.resize(size_t(w_) * h_);
        for (size_t i = 0; i < z_.size(); ++i) {
            const double v = double(scale) * heights.texels[i * size_t(heights.nchannels)];
            z_[i] =
                std::isfinite(v) ? v : 0.0;  // no NaN in the geometry (the build zeroes its slopes)
        }
        // Displace about the mean height, so the flat plane z = 0 the camera is placed
        // against is the surface's mean plane whatever the map's offset.
        double mean = 0;
        for (double z : z_) mean += z;
        mean /= double(z_.size());
        for (double& z : z_) z -= mean;
        zmin_ = *std::min_element(z_.begin(), z_.end());
        zmax_ = *std::max_element(z_.begin(), z_.end());
        bw_ = (w_ + kBlock - 1) / kBlock, bh_ = (h_ + kBlock - 1) / kBlock;
        bmax_.assign(size_t(bw_) * bh_, -std::numeric_limits<double>::infinity());
        for (int by = 0; by < bh_; ++by)
            for (int bx = 0; bx < bw_; ++bx) {
                double m = -std::numeric_limits<double>::infinity();
                // The patch over [8 bx, 8 bx + 8) uses texel centres 8 bx - 1 .. 8 bx + 8.
                for (int y = by * kBlock - 1; y <= by * kBlock + kBlock; ++y)
                    for (int x = bx * kBlock - 1; x <= bx * kBlock + kBlock; ++x)
                        m = std::max(m, z_[size_t(wrap(y, h_)) * w_ + wrap(x, w_)]);
                bmax_[size_t(by) * bw_ + bx] = m;
            }
    }
    double zmin() const { return zmin_; }
    double zmax() const { return zmax_; }

    double at(double x, double y) const {
        const double u = x - 0.5, v = y - 0.5;
        const double fu = std::floor(u), fv = std::floor(v);
        const double a = u - fu, b = v - fv;
        const int64_t iu = int64_t(fu), iv = int64_t(fv);
        const size_t x0 = wrap(iu, w_), x1 = wrap(iu + 1, w_);
        const size_t y0 = size_t(wrap(iv, h_)) * w_, y1 = size_t(wrap(iv + 1, h_)) * w_;
        return (1 - b) * ((1 - a) * z_[y0 + x0] + a * z_[y0 + x1]) +
               b * ((1 - a) * z_[y1 + x0] + a * z_[y1 + x1]);
    }

    // First lam in [lam0, lam1] where o + lam d goes below the surface (d's horizontal
    // part in texels per lam); false if none (checked every `step` texels horizontally).
    bool trace(const double o[3], const double d[3], double lam0, double lam1, double& hit) const {
        const double dxy = std::hypot(d[0], d[1]);
        const double dl = kStep / std::max(dxy, std::abs(d[2]));
        auto f = [&](double lam) {
            return (o[2] + lam * d[2]) - at(o[0] + lam * d[0], o[1] + lam * d[1]);
        };
        double lam = lam0;
        double fl = f(lam);
        if (!(fl > 0)) {
            hit = lam;
            return true;
        }
        while (lam < lam1) {
            const double px = o[0] + lam * d[0], py = o[1] + lam * d[1];
            const double cx = std::floor(px / kBlock), cy = std::floor(py / kBlock);
            // Where the ray leaves this block (horizontally).
            double exit = lam1;
            if (d[0] > 0) exit = std::min(exit, ((cx + 1) * kBlock - o[0]) / d[0]);
            if (d[0] < 0) exit = std::min(exit, (cx * kBlock - o[0]) / d[0]);
            if (d[1] > 0) exit = std::min(exit, ((cy + 1) * kBlock - o[1]) / d[1]);
            if (d[1] < 0) exit = std::min(exit, (cy * kBlock - o[1]) / d[1]);
            exit = std::max(exit, lam);
            const double bm = bmax_[size_t(wrap(int64_t(cy), bh_)) * bw_ + wrap(int64_t(cx), bw_)];
            const double zlow = std::min(o[2] + lam * d[2], o[2] + exit * d[2]);
            if (zlow > bm) {  // above the whole block: skip it
                lam = exit + 1e-9 * std::max(1.0, std::abs(exit));
                if (lam >= lam1) return false;
                fl = f(lam);
                continue;
            }
            const double end = std::min(exit + dl * 1e-6, lam1);
            while (lam < end) {
                const double next = std::min(lam + dl, lam1);
                const double fn = f(next);
                if (!(fn > 0)) {
                    double a = lam, b = next;  // f(a) > 0 >= f(b)
                    for (int k = 0; k < 14; ++k) {
                        const double m = 0.5 * (a + b);
                        (f(m) > 0 ? a : b) = m;
                    }
                    hit = b;
                    return true;
                }
                lam = next, fl = fn;
            }
            if (lam >= lam1) return false;
        }
        return false;
    }

  private:
    static constexpr double kStep = 0.25;  // texels between checks along the ray
    static int wrap(int64_t i, int n) {
        const int64_t r = i % n;
        return int(r < 0 ? r + n : r);
    }
    int w_, h_, bw_ = 0, bh_ = 0;
    std::vector<double> z_, bmax_;
    double zmin_ = 0, zmax_ = 0;
};

// The camera, the height field and the light in texel units (origin below the camera).
struct Tracer {
    const HeightField& field;
    double size, cam_z;  // texels per repeat; camera height in texels
    double light[3];

    // The hit of the ray through the flat-plane point (s, t) (unreduced); false if none.
    bool primary(double s, double t, double p[3]) const {
        const double o[3] = {0, 0, cam_z}, d[3] = {s * size, t * size, -cam_z};
        const double lam0 = std::max(0.0, (cam_z - field.zmax()) / cam_z);
        const double lam1 = (cam_z - field.zmin()) / cam_z + 1e-9;
        double lam;
        if (!field.trace(o, d, lam0, lam1, lam)) return false;
        for (int k = 0; k < 3; ++k) p[k] = o[k] + lam * d[k];
        return true;
    }
    // Whether the light (or unit direction dir) reaches the surface point p.
    bool lit(const double p[3]) const { return lit(p, light); }
    bool lit(const double p[3], const double dir[3]) const {
        if (!(dir[2] > 0)) return false;
        const double start = 0.05;  // texels along l, off the surface
        const double lam1 = std::max(start, (field.zmax() - p[2]) / dir[2]) + 1e-9;
        double lam;
        return !field.trace(p, dir, start, lam1, lam);
    }
    // Unit vector from p toward the camera.
    void view(const double p[3], double v[3]) const {
        v[0] = -p[0], v[1] = -p[1], v[2] = cam_z - p[2];
        const double inv = 1 / std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        for (int k = 0; k < 3; ++k) v[k] *= inv;
    }
};

// Level-0 slopes (channels 0, 1 of the moment map), bilinear between texel centres,
// periodic: the shading normal of the truth.
void slope_at(const ImageView& m, double x, double y, float b[2]) {
    const double u = x - 0.5, v = y - 0.5;
    const double fu = std::floor(u), fv = std::floor(v);
    const double a = u - fu, c = v - fv;
    auto wrapi = [](int64_t i, int n) {
        const int64_t r = i % n;
        return int(r < 0 ? r + n : r);
    };
    const int x0 = wrapi(int64_t(fu), m.width), x1 = wrapi(int64_t(fu) + 1, m.width);
    const int y0 = wrapi(int64_t(fv), m.height), y1 = wrapi(int64_t(fv) + 1, m.height);
    for (int k = 0; k < 2; ++k)
        b[k] = float((1 - c) * ((1 - a) * m.texel(x0, y0)[k] + a * m.texel(x1, y0)[k]) +
                     c * ((1 - a) * m.texel(x0, y1)[k] + a * m.texel(x1, y1)[k]));
}

Image grey(const std::vector<float>& one, int w, int h) {
    Image out(w, h, 3);
    for (size_t i = 0; i < one.size(); ++i)
        for (int c = 0; c < 3; ++c) out.texels[3 * i + c] = one[i];
    return out;
}

}  // namespace

Image procedural_height_map(int size, uint64_t seed) {
    if (size < 16)
        throw Error("procedural_height_map: size must be >= 16 (got " + std::to_string(size) + ")");
    struct Wave {
        double fx, fy, slope, phase;  // integer cycles per texture; slope amplitude
    };
    std::vector<Wave> waves;
    SplitMix64 rng{seed};
    waves.push_back({double(size / 12), double(size / 128), 0.3, 0.3});  // ridges along s
    waves.push_back({double(size / 20), -double(size / 256), 0.15, 1.7});
    // Many random waves, wavelengths 8 to 32 texels: their slopes sum to a nearly Gaussian
    // distribution, the family LEAN's and LEADR's lobe describes.
    for (int k = 0; k < 48; ++k) {
        const double wl = 8 * std::pow(4.0, rng.uniform());
        const double a = 2 * kPi * rng.uniform();
        waves.push_back({std::round(size / wl * std::cos(a)), std::round(size / wl * std::sin(a)),
                         0.07, 2 * kPi * rng.uniform()});
    }
    Image img(size, size, 1);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            // h = sum A sin(phase), A = slope size / (2 pi |f|): slope amplitude w.slope.
            double hgt = 0;
            for (const Wave& w : waves) {
                const double f = std::hypot(w.fx, w.fy);
                if (f == 0) continue;
                const double ph = 2 * kPi * (w.fx * (x + 0.5) + w.fy * (y + 0.5)) / size + w.phase;
                hgt += w.slope * size / (2 * kPi * f) * std::sin(ph);
            }
            img.texel(x, y)[0] = float(hgt);
        }
    return img;
}

LeadrSceneResult render_leadr_scene(const Image& heights, const LeadrSceneParams& p) {
    if (heights.width < 1 || heights.height < 1) throw Error("leadr scene: empty height map");
    if (heights.width != heights.height)
        throw Error("leadr scene: the height map must be square (got " +
                    std::to_string(heights.width) + "x" + std::to_string(heights.height) + ")");
    if (p.samples < 1) throw Error("leadr scene: samples must be >= 1");
    if (p.repeat < 1) throw Error("leadr scene: repeat must be >= 1");
    GroundPlane::Params gp = p.plane;
    gp.texture_size = heights.width;
    const GroundPlane scene(gp);
    const int size = heights.width;

    LeadrOptions lo;
    lo.height_scale = p.height_scale;
    lo.base_roughness = p.base_roughness;
    lo.wrap = p.wrap;
    const LeadrMap leadr = LeadrMap::from_heights(heights, lo);
    const Image normals = leadr.slope_normals();
    LeanOptions lno;
    lno.base_roughness = p.base_roughness;
    lno.encoding = NormalEncoding::Signed;
    const LeanMap lean = LeanMap::from_normals(normals, lno);
    const MipPyramid npyr(normals);
    const float s0 = leadr.base_variance();
    const ImageView slopes = leadr.moments().level(0);

    double l[3] = {p.light_dir[0], p.light_dir[2], p.light_dir[1]};  // world -> tangent
    const double ll = std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    if (!(ll > 0) || !(l[2] > 0)) throw Error("leadr scene: the light must be above the plane");
    for (double& c : l) c /= ll;
    const HeightField field(heights, p.height_scale);
    const Tracer tracer{
        field, double(size), gp.camera_height * size / scene.period(), {l[0], l[1], l[2]}};
    if (!(tracer.cam_z > field.zmax()))
        throw Error("leadr scene: the camera (" + std::to_string(tracer.cam_z) +
                    " texels above the mean plane) is inside the height field (up to " +
                    std::to_string(field.zmax()) + " texels): lower the height scale");

    // Pixel centres: the displaced hit (s, t reduced in double), the flat derivatives.
    const RequestArrays flat = compact_hits(scene.requests());
    RequestArrays hits;
    hits.width = flat.width, hits.height = flat.height;
    std::vector<float> vx, vy, vz;
    std::vector<double> major;
    for (size_t i = 0; i < flat.size(); ++i) {
        const size_t px = flat.pixel[i];
        double s, t, hp[3], v[3];
        scene.map(double(px % size_t(gp.width)) + 0.5, double(px / size_t(gp.width)) + 0.5, s, t);
        if (!tracer.primary(s, t, hp)) continue;
        tracer.view(hp, v);
        const double hs = hp[0] / size, ht = hp[1] / size;
        hits.s.push_back(float(hs - std::floor(hs)));
        hits.t.push_back(float(ht - std::floor(ht)));
        hits.dsdx.push_back(flat.dsdx[i]), hits.dtdx.push_back(flat.dtdx[i]);
        hits.dsdy.push_back(flat.dsdy[i]), hits.dtdy.push_back(flat.dtdy[i]);
        hits.hit.push_back(1);
        hits.pixel.push_back(px);
        vx.push_back(float(v[0])), vy.push_back(float(v[1])), vz.push_back(float(v[2]));
        const Jacobian j =
            texel_jacobian(flat.dsdx[i], flat.dtdx[i], flat.dsdy[i], flat.dtdy[i], size, size);
        major.push_back(footprint_ellipse(j).major);
    }
    const size_t n = hits.size();
    std::vector<float> lx(n, float(l[0])), ly(n, float(l[1])), lz(n, float(l[2]));
    const SampleRequests req = hits.view();
    const int threads = p.config.threads;
    const float E = p.irradiance;

    LeadrSceneResult r;
    r.pixels = n;
    const bool env_lit = p.env != nullptr;
    if (env_lit && (p.env->nfaces() == 0 || p.env_samples < 1))
        throw Error("leadr scene: the environment is empty or env_samples < 1");
    r.methods = env_lit ? std::vector<std::string>{"naive", "leadr"}
                        : std::vector<std::string>{"naive", "lean", "lean_smith", "leadr"};
    std::vector<std::vector<float>> rad(r.methods.size(), std::vector<float>(n));
    std::vector<float> nbuf(3 * n);
    LeanLobes lobes;
    // Shades `lobes` into out, chunk by chunk on the config's threads.
    auto shade = [&](int method, std::vector<float>& out) {
        base::parallel_chunks(n, 4096, threads, [&](size_t b, size_t e) {
            const LeanLobesView sub{lobes.channel(0) + b, lobes.channel(1) + b,
                                    lobes.channel(2) + b, lobes.channel(3) + b,
                                    lobes.channel(4) + b, e - b};
            const DirectionsView L{lx.data() + b, ly.data() + b, lz.data() + b, e - b};
            const DirectionsView V{vx.data() + b, vy.data() + b, vz.data() + b, e - b};
            float* o = out.data() + b;
            if (env_lit) {  // the environment through filtered importance sampling, grey
                LeadrEnvOptions eo;
                eo.brdf = LeadrBrdf{p.f0, p.masking};
                eo.samples = p.env_samples;
                eo.seed = p.seed + b;
                std::vector<float> rgb(3 * (e - b));
                SampleConfig c1 = p.config;
                c1.threads = 1;
                leadr_env_radiance(sub, V, *p.env, eo, rgb.data(), c1);
                for (size_t i = 0; i < e - b; ++i)
                    o[i] = (rgb[i] + rgb[(e - b) + i] + rgb[2 * (e - b) + i]) / 3.0f;
            } else if (method == 1 || method == 2) {
                const LeanBrdf lb{p.f0, method == 1 ? LeanMasking::VCavity : LeanMasking::Smith};
                lean_brdf(sub, L, V, lb, o, p.config.isa);
                for (size_t i = 0; i < e - b; ++i) o[i] *= E * lz[b + i];
            } else {
                leadr_radiance(sub, L, V, LeadrBrdf{p.f0, p.masking}, o, p.config.isa);
                for (size_t i = 0; i < e - b; ++i) o[i] *= E;
            }
        });
    };
    auto timed = [&](auto&& fn) {
        return base::median_seconds(p.repeat, threads == 1, fn) * 1e9 /
               double(std::max<size_t>(n, 1));
    };
    r.ns.push_back(timed([&] {
        sample(npyr, p.opt, req, 3, nbuf.data(), p.config);
        lean_lobes_from_normals({nbuf.data(), nbuf.data() + n, nbuf.data() + 2 * n, n}, s0, lobes,
                                p.config.isa);
        shade(0, rad[0]);
    }));
    if (!env_lit) {
        r.ns.push_back(timed([&] {
            lean.lookup(p.opt, req, lobes, p.config);
            shade(1, rad[1]);
        }));
        r.ns.push_back(timed([&] {
            lean.lookup(p.opt, req, lobes, p.config);
            shade(2, rad[2]);
        }));
    }
    r.ns.push_back(timed([&] {
        leadr.lookup(p.opt, req, lobes, p.config);
        shade(3, rad.back());
    }));

    // The truth: every subsample traced, shaded at its hit, shadow-tested.
    const int w = gp.width, h = gp.height;
    const reference::Strata strata(p.samples);
    constexpr double kSigma = 0.5, kRadius = 1.5;
    const LeadrBrdf tb{p.f0, p.masking};
    auto render_truth = [&](uint64_t seed) {
        std::vector<float> truth(size_t(w) * h, 0.0f);
        std::atomic<int> rows_done{0};
        auto rows = [&](size_t y0, size_t y1) {
            const size_t ns = size_t(strata.nx) * strata.ny;
            LeanLobes sl;
            sl.resize(ns);
            std::vector<float> dir(3 * ns), wt(ns), out(ns);
            std::vector<float> L0(ns, float(l[0])), L1(ns, float(l[1])), L2(ns, float(l[2]));
            std::vector<float> pdf(ns), wd(3 * ns),
                env_rgb(size_t(env_lit ? p.env->nchannels() : 1) * ns);
            TextureOpt env_opt;
            env_opt.filter = Filter::Bilinear;  // the environment itself, unfiltered
            SampleConfig scalar1;
            scalar1.threads = 1;
            scalar1.isa = Isa::Scalar;
            for (int y = int(y0); y != int(y1); ++y) {
                for (int x = 0; x < w; ++x) {
                    size_t k = 0;
                    SplitMix64 lobe_rng{seed * 0x2545f4914f6cdd1dull + uint64_t(y) * w + x};
                    const double wsum = reference::for_each_subsample(
                        strata, seed, x, y, w, kSigma, kRadius,
                        [&](double dx, double dy, double ww) {
                            double s, t, hp[3], v[3];
                            if (!scene.map(x + 0.5 + dx, y + 0.5 + dy, s, t)) return;
                            // (Two uniforms per subsample whether it hits or not, so the
                            // stream does not depend on which subsamples hit.)
                            const double u1 = 1.0 - lobe_rng.uniform(), u2 = lobe_rng.uniform();
                            if (!tracer.primary(s, t, hp)) return;
                            if (!env_lit && !tracer.lit(hp)) return;
                            float b[2];
                            slope_at(slopes, hp[0], hp[1], b);
                            tracer.view(hp, v);
                            if (env_lit) {
                                // One facet of the base lobe N(B, s0 I) reflects v into
                                // l, pdf p(l) = D(m) mz / (4 v.m); shadowed by the field.
                                const double gr = std::sqrt(-2.0 * std::log(u1));
                                const double sd = std::sqrt(double(s0));
                                const double ex = sd * gr * std::cos(2 * kPi * u2);
                                const double ey = sd * gr * std::sin(2 * kPi * u2);
                                const double mx0 = b[0] + ex, my0 = b[1] + ey;
                                const double mz = 1 / std::sqrt(1 + mx0 * mx0 + my0 * my0);
                                const double m[3] = {mx0 * mz, my0 * mz, mz};
                                const double vm = v[0] * m[0] + v[1] * m[1] + v[2] * m[2];
                                double ld[3];
                                for (int c = 0; c < 3; ++c) ld[c] = 2 * vm * m[c] - v[c];
                                if (!(vm > 0) || !tracer.lit(hp, ld)) return;
                                const double p22 =
                                    std::exp(-0.5 * (ex * ex + ey * ey) / double(s0)) /
                                    (2 * kPi * double(s0));
                                pdf[k] = float(p22 / (mz * mz * mz) / (4 * vm));
                                L0[k] = float(ld[0]), L1[k] = float(ld[1]), L2[k] = float(ld[2]);
                                // Tangent (x, y, z) -> world (X, Z, Y), as LeadrEnvOptions.
                                wd[k] = float(ld[0]), wd[ns + k] = float(ld[2]);
                                wd[2 * ns + k] = float(ld[1]);
                            }
                            sl.channel(0)[k] = b[0], sl.channel(1)[k] = b[1];
                            sl.channel(2)[k] = s0, sl.channel(3)[k] = s0, sl.channel(4)[k] = 0;
                            for (int c = 0; c < 3; ++c) dir[c * ns + k] = float(v[c]);
                            wt[k] = float(ww);
                            ++k;
                        });
                    double acc = 0;
                    if (k) {
                        const LeanLobesView view{sl.channel(0), sl.channel(1), sl.channel(2),
                                                 sl.channel(3), sl.channel(4), k};
                        leadr_radiance(view, {L0.data(), L1.data(), L2.data(), k},
                                       {dir.data(), dir.data() + ns, dir.data() + 2 * ns, k}, tb,
                                       out.data(), Isa::Scalar);
                        if (env_lit) {
                            EnvRequests er;
                            for (int c = 0; c < 3; ++c) er.dir[c] = wd.data() + c * ns;
                            er.n = k;
                            const int nc = p.env->nchannels();
                            p.env->lookup(env_opt, er, nc, env_rgb.data(), scalar1);
                            for (size_t i = 0; i < k; ++i) {
                                double g = 0;
                                for (int c = 0; c < 3; ++c)
                                    g += env_rgb[size_t(std::min(c, nc - 1)) * k + i];
                                acc += double(wt[i]) * out[i] / pdf[i] * (g / 3);
                            }
                        } else {
                            for (size_t i = 0; i < k; ++i) acc += double(wt[i]) * out[i];
                        }
                    }
                    truth[size_t(y) * w + x] = float(acc / wsum * (env_lit ? 1.0f : E));
                }
                const int done = ++rows_done;
                if (p.progress) reference::print_row_progress("leadr truth", done, h);
            }
        };
        base::parallel_chunks(size_t(h), 1, p.truth_threads, rows);  // one row per chunk
        return truth;
    };
    const std::vector<float> truth = render_truth(p.seed);
    // A second truth with the next seed: the RMSE between the two, over sqrt 2, is the
    // noise each carries (it adds in quadrature to every method's RMSE).
    std::vector<float> truth2;
    if (p.truth_noise) truth2 = render_truth(p.seed + 1);
    r.truth = grey(truth, w, h);

    double tsum = 0;
    for (size_t i = 0; i < n; ++i) tsum += truth[hits.pixel[i]];
    r.mean_truth = n ? tsum / double(n) : 0;
    if (!truth2.empty()) {
        double sn = 0;
        for (size_t i = 0; i < n; ++i)
            sn += 0.5 * std::pow(double(truth[hits.pixel[i]]) - truth2[hits.pixel[i]], 2);
        r.truth_noise = n ? std::sqrt(sn / double(n)) : 0.0;
    }
    for (size_t m = 0; m < r.methods.size(); ++m) {
        std::vector<float> img(size_t(w) * h, 0.0f), err(size_t(w) * h, 0.0f);
        double se = 0;
        for (size_t i = 0; i < n; ++i) {
            const size_t px = hits.pixel[i];
            img[px] = rad[m][i];
            const double d = double(rad[m][i]) - truth[px];
            err[px] = float(std::abs(d));
            se += d * d;
        }
        // Pixels whose centre misses the displaced surface are 0 in every image.
        r.rmse.push_back(n ? std::sqrt(se / double(n)) : 0.0);
        r.images.push_back(grey(img, w, h));
        r.errors.push_back(grey(err, w, h));
    }

    // The error split: by footprint size (texels per pixel) and by view angle.
    auto add_bands = [&](const char* split, const std::vector<double>& edges,
                         const std::vector<double>& key) {
        for (size_t b = 0; b + 1 < edges.size(); ++b) {
            LeadrBand band;
            band.split = split, band.lo = edges[b], band.hi = edges[b + 1];
            std::vector<double> se(r.methods.size(), 0.0), sum(r.methods.size(), 0.0);
            double sn = 0, st = 0;
            for (size_t i = 0; i < n; ++i) {
                if (!(key[i] >= band.lo && key[i] < band.hi)) continue;
                ++band.pixels;
                const float tv = truth[hits.pixel[i]];
                if (!truth2.empty()) sn += 0.5 * std::pow(double(tv) - truth2[hits.pixel[i]], 2);
                st += tv;
                for (size_t m = 0; m < se.size(); ++m) {
                    const double d = double(rad[m][i]) - tv;
                    se[m] += d * d;
                    sum[m] += rad[m][i];
                }
            }
            const double np = double(std::max<size_t>(band.pixels, 1));
            for (size_t m = 0; m < se.size(); ++m) {
                band.rmse.push_back(std::sqrt(se[m] / np));
                band.mean.push_back(sum[m] / np);
            }
            band.truth_mean = st / np;
            band.truth_noise =
                truth2.empty() || !band.pixels ? -1.0 : std::sqrt(sn / double(band.pixels));
            r.bands.push_back(band);
        }
    };
    const double inf = std::numeric_limits<double>::infinity();
    add_bands("distance", {0, 1, 4, 16, 64, inf}, major);
    std::vector<double> angle(n);
    for (size_t i = 0; i < n; ++i)
        angle[i] = std::acos(std::clamp(double(vz[i]), -1.0, 1.0)) * 180 / kPi;
    add_bands("view_angle", {0, 60, 70, 80, 85, 90.0001}, angle);
    return r;
}

}  // namespace batchtex
