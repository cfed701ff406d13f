// The IBL rows of a scene with an environment: the environment is the
// background, looked up by direction with each run's filter, and lights the geometry
// (Lambertian, albedo from the texture with the same filter) through importance-sampled
// irradiance, through env_sampling.h (EnvDistribution) and EnvMap::lookup.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sys/stat.h>

#include "batchtex/direction.h"
#include "batchtex/env_sampling.h"
#include "batchtex/envmap.h"
#include "batchtex/sampler.h"

#include "base/rng.h"
#include "base/timer.h"
#include "report/scene_run.h"
#include "report/truth.h"

namespace batchtex {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The background as a mapping for the truth renderer: image point -> lat-long (s, t) of
// the camera ray, where the ray misses the geometry (a hit is a "miss" here: background 0).
class EnvBackground : public SceneMapping {
  public:
    EnvBackground(const GeometryMapping& geo) : geo_(geo), bg_(4, 0.0f) {}
    int width() const override { return geo_.width(); }
    int height() const override { return geo_.height(); }
    bool map(double x, double y, double& s, double& t) const override {
        double u, v, d[3], dx[3], dy[3];
        if (geo_.map(x, y, u, v) || !geo_.ray(x, y, d, dx, dy)) return false;
        direction_to_latlong(d[0], d[1], d[2], s, t);
        return true;
    }
    const std::vector<float>& background() const override { return bg_; }

  private:
    const GeometryMapping& geo_;
    std::vector<float> bg_;
};

// Irradiance at normal n from `count` importance samples of the environment.
void irradiance(const EnvDistribution& dist, const std::vector<std::array<double, 3>>& normals,
                int count, uint64_t seed, double intensity, std::vector<float>& e) {
    const size_t n = normals.size();
    e.assign(3 * n, 0.0f);
    const size_t batch = 4096;
    std::vector<uint32_t> u[4];
    std::vector<float> dx, dy, dz, pdf, r, g, b;
    std::vector<double> acc(3 * n, 0.0);
    for (size_t p0 = 0; p0 < n; p0 += batch / size_t(count) + 1) {
        const size_t p1 = std::min(n, p0 + batch / size_t(count) + 1);
        const size_t m = (p1 - p0) * size_t(count);
        for (auto& v : u) v.resize(m);
        for (auto* v : {&dx, &dy, &dz, &pdf, &r, &g, &b}) v->resize(m);
        for (size_t p = p0; p < p1; ++p) {
            SplitMix64 rng{seed * 0x9e3779b97f4a7c15ull + p};  // a stream per pixel
            for (int k = 0; k < count; ++k) {
                const size_t i = (p - p0) * size_t(count) + size_t(k);
                for (auto& v : u) v[i] = uint32_t(rng.next() >> 32);
            }
        }
        EnvSampleOutput out;
        out.dx = dx.data(), out.dy = dy.data(), out.dz = dz.data(), out.pdf = pdf.data();
        out.r = r.data(), out.g = g.data(), out.b = b.data();
        dist.sample({u[0].data(), u[1].data(), u[2].data(), u[3].data(), m}, out);
        for (size_t p = p0; p < p1; ++p)
            for (int k = 0; k < count; ++k) {
                const size_t i = (p - p0) * size_t(count) + size_t(k);
                const std::array<double, 3>& nn = normals[p];
                const double c = nn[0] * dx[i] + nn[1] * dy[i] + nn[2] * dz[i];
                if (!(c > 0) || !(pdf[i] > 0)) continue;
                const double w = c / pdf[i];
                acc[3 * p] += w * r[i], acc[3 * p + 1] += w * g[i], acc[3 * p + 2] += w * b[i];
            }
    }
    for (size_t i = 0; i < 3 * n; ++i) e[i] = float(intensity * acc[i] / count);
}

}  // namespace

IblRows run_ibl_rows(const PreparedScene& sc, const std::string& cache_dir, bool progress,
                     SceneRecord& rec) {
    const SceneDesc& d = sc.desc();
    if (!d.environment) throw Error("run_ibl_rows: the scene has no environment");
    const EnvironmentDesc& ed = *d.environment;
    const GeometryMapping& geo = sc.mapping();
    auto t0 = Clock::now();
    Image img = ed.type == "file" ? load_image(ed.path)
                                  : sky_environment(ed.width, ed.sun, ed.sun_size_deg);
    if (ed.type == "file" && img.width != 2 * img.height)
        throw Error(d.file + ": environment.path: '" + ed.path + "' is " +
                    std::to_string(img.width) + "x" + std::to_string(img.height) +
                    "; the IBL scene takes a lat-long (2:1) map");
    const EnvMap env = EnvMap::from_latlong(img);
    rec.add("env load", since(t0),
            ed.type == "file"
                ? "file " + ed.path
                : "procedural sky " + std::to_string(img.width) + "x" + std::to_string(img.height));
    t0 = Clock::now();
    const EnvDistribution dist(env);
    rec.add("env distribution", since(t0),
            "alias table over " + std::to_string(dist.size()) + " pixels");
    rec.env_distribution_built = true;

    // Hit pixels: normals and irradiance (importance-sampled, and a reference with 32x the
    // samples for the truth). Missed pixels: the camera rays, for the background lookups.
    const RequestArrays& all = sc.all();
    const RequestArrays& hits = sc.hits();
    const int w = all.width;
    std::vector<std::array<double, 3>> normals(hits.size(), {0.0, 1.0, 0.0});
    for (size_t i = 0; i < hits.size(); ++i) {
        const double x = double(hits.pixel[i] % size_t(w)) + 0.5,
                     y = double(hits.pixel[i] / size_t(w)) + 0.5;
        geo.normal(x, y, normals[i].data());
    }
    t0 = Clock::now();
    std::vector<float> e, e_ref;
    irradiance(dist, normals, ed.samples, d.truth_seed, ed.intensity, e);
    rec.add("lighting", since(t0), std::to_string(ed.samples) + " importance samples per pixel");
    std::vector<size_t> miss;
    std::vector<float> rd[3], rdx[3], rdy[3];
    for (size_t p = 0; p < all.size(); ++p) {
        if (all.hit[p]) continue;
        double dir[3], dx[3], dy[3];
        if (!geo.ray(double(p % size_t(w)) + 0.5, double(p / size_t(w)) + 0.5, dir, dx, dy))
            continue;
        miss.push_back(p);
        for (int k = 0; k < 3; ++k)
            rd[k].push_back(float(dir[k])), rdx[k].push_back(float(dx[k])),
                rdy[k].push_back(float(dy[k]));
    }
    EnvRequests ereq;
    for (int k = 0; k < 3; ++k)
        ereq.dir[k] = rd[k].data(), ereq.ddx[k] = rdx[k].data(), ereq.ddy[k] = rdy[k].data();
    ereq.n = miss.size();

    // The truth: the albedo truth (background 0) lit by the reference irradiance at the
    // pixel centre, plus the background truth (the env through the same truth renderer).
    IblRows out;
    // The truth, cached under a hash of the scene's truth key and the environment's texels.
    t0 = Clock::now();
    std::string cache_file;
    if (!cache_dir.empty()) {
        uint64_t h = 1469598103934665603ull;
        const std::string key = sc.truth_key() + " ibl-truth-v1";
        for (unsigned char c : key) h = (h ^ c) * 1099511628211ull;
        for (float v : img.texels) {
            uint32_t b;
            std::memcpy(&b, &v, 4);
            for (int k = 0; k < 4; ++k) h = (h ^ ((b >> (8 * k)) & 0xff)) * 1099511628211ull;
        }
        char name[48];
        std::snprintf(name, sizeof name, "/ibl-truth-%016llx.exr",
                      static_cast<unsigned long long>(h));
        cache_file = cache_dir + name;
        struct stat st;
        if (::stat(cache_file.c_str(), &st) == 0) {
            try {
                Image c = load_image(cache_file, LoadOptions{false, false});
                if (c.width == all.width && c.height == all.height && c.nchannels == 3)
                    out.truth = std::move(c);
            } catch (const Error&) {
                // rendered again below
            }
        }
    }
    if (out.truth.width) {
        rec.truth_cached = true;
        rec.add("truth", since(t0), "from the cache " + cache_file);
    } else {
        irradiance(dist, normals, 32 * ed.samples, d.truth_seed + 1, ed.intensity, e_ref);
        TruthOptions topt;
        topt.samples = d.truth_samples;
        topt.seed = d.truth_seed;
        topt.swrap = d.swrap;
        topt.twrap = d.twrap;
        topt.progress = progress;
        auto albedo_geo = make_geometry(d, sc.texture().width(), sc.texture().height());
        albedo_geo->set_background(std::vector<float>(size_t(sc.texture().nchannels()), 0.0f));
        const Image albedo = render_truth(*albedo_geo, sc.texture(), topt);
        topt.swrap = Wrap::Periodic;
        topt.twrap = Wrap::Clamp;
        const EnvBackground bgmap(geo);
        const Image bg = render_truth(bgmap, env.face(0), topt);
        out.truth = Image(all.width, all.height, 3);
        for (size_t p = 0; p < all.size(); ++p)
            for (int c = 0; c < 3; ++c)
                out.truth.texels[3 * p + c] =
                    bg.texels[p * bg.nchannels + std::min(c, bg.nchannels - 1)];
        for (size_t i = 0; i < hits.size(); ++i) {
            const size_t p = hits.pixel[i];
            for (int c = 0; c < 3; ++c)
                out.truth.texels[3 * p + c] +=
                    albedo.texels[p * albedo.nchannels + std::min(c, albedo.nchannels - 1)] *
                    float(e_ref[3 * i + c] / kPi);
        }
        if (!cache_file.empty()) write_image(cache_file, out.truth);
        rec.truth_rendered = true;
        rec.add("truth", since(t0),
                "albedo and background truths (" + std::to_string(d.truth_samples) +
                    " subsamples/pixel), reference irradiance (" + std::to_string(32 * ed.samples) +
                    " samples/pixel)" + (cache_file.empty() ? "" : ", cached as " + cache_file));
    }

    const int nc = sc.texture().nchannels(), enc = env.nchannels();
    std::vector<float> albedo(size_t(nc) * hits.size()), bgres(size_t(enc) * miss.size());
    for (const RunSpec& run : d.runs) {
        const TextureOpt opt = sc.texture_opt(run);
        SampleConfig config;
        config.threads = run.threads;
        config.isa = run.isa;
        auto lookups = [&] {
            sample(sc.texture(), opt, hits.view(), nc, albedo.data(), config);
            env.lookup(opt, ereq, enc, bgres.data(), config);
        };
        const auto ts = Clock::now();
        lookups();  // warm-up
        std::vector<double> times;
        for (int r = 0; r < d.repeat; ++r) {
            // One-thread rows by the thread's CPU time, as run_row times them.
            const auto t1 = Clock::now();
            const double c0 = base::thread_cpu_seconds();
            lookups();
            const double c1 = base::thread_cpu_seconds();
            times.push_back(run.threads == 1 ? c1 - c0 : since(t1));
        }
        rec.add("sampling", since(ts),
                "per row: texture lookups at the hits and env lookups at the misses, 1 warm-up + " +
                    std::to_string(d.repeat) + " timed runs");
        const double med = base::median(times);
        t0 = Clock::now();
        RowResult row;
        row.engine = "batchtex";
        row.label = "ibl " + run.label();
        row.settings = run.settings() + " env_samples=" + std::to_string(ed.samples);
        row.ns_per_sample = med * 1e9 / double(hits.size() + miss.size());
        row.image = Image(all.width, all.height, 3);
        for (size_t j = 0; j < miss.size(); ++j)
            for (int c = 0; c < 3; ++c)
                row.image.texels[3 * miss[j] + c] =
                    bgres[size_t(std::min(c, enc - 1)) * miss.size() + j];
        for (size_t i = 0; i < hits.size(); ++i)
            for (int c = 0; c < 3; ++c)
                row.image.texels[3 * hits.pixel[i] + c] =
                    albedo[size_t(std::min(c, nc - 1)) * hits.size() + i] *
                    float(e[3 * i + c] / kPi);
        rec.add("shading", since(t0),
                "albedo x importance-sampled irradiance / pi, env background");
        // Scored over every pixel (sphere and background).
        row.error.all = compare_images(row.image, out.truth, 3);
        const ErrorBreakdown split = score(sc, row.image, out.truth);
        for (int k = 0; k < kNumClasses; ++k) row.error.by_class[k] = split.by_class[k];
        for (int k = 0; k < kNumBands; ++k) row.error.by_band[k] = split.by_band[k];
        rec.rows.push_back(row.engine + " " + row.label);
        out.rows.push_back(std::move(row));
    }
    return out;
}

}  // namespace batchtex
