// batchtex envsample [MAP] -n N -o SAMPLES.exr   (and --estimate, --png)
// batchtex envpdf MAP DIRECTIONS.exr -o PDF.exr   (and --mis-compensation, as envsample)
#include <algorithm>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"

#include "base/rng.h"
#include "cli.h"

namespace batchtex::cli {

namespace {

constexpr const char* kBuiltinSky = "builtin:sky";

// The one place a map is loaded (a file loader for cube crosses and strips can replace it):
// "builtin:sky" (or nothing) is the procedural sky, anything else a lat-long image file.
// Any layout load_envmap reads (--from, else from the name and aspect ratio), or the sky.
EnvMap load_env_map(const std::string& spec, const Args& a) {
    if (spec.empty() || spec == kBuiltinSky) return EnvMap::from_latlong(builtin_sky(1024, 512));
    return load_envmap(spec, parse_env_format(a.get("from", "auto")));
}

EnvSampleConfig env_config(const Args& a) {
    EnvSampleConfig c;
    c.method = parse_env_method(a.get("method", "alias"));
    c.threads = a.get_int("threads", 0);
    c.isa = parse_isa(a.get("isa", "auto"));
    return c;
}

uint64_t get_seed(const Args& a) {
    const std::string v = a.get("seed", "1");
    size_t pos = 0;
    uint64_t s = 0;
    try {
        s = std::stoull(v, &pos);
    } catch (const std::exception&) {
        pos = 0;
    }
    if (pos != v.size() || v.empty())
        throw Error("--seed: '" + v + "' is not a non-negative integer");
    return s;
}

size_t get_count(const Args& a) {
    const double n = a.get_double("n", 0);
    if (!(n >= 1) || n > 1e10 || n != std::floor(n))
        throw Error("-n: '" + a.get("n", "") + "' is not a sample count (1 .. 1e10)");
    return size_t(n);
}

struct Uniforms {
    std::vector<uint32_t> u[4];
    Uniforms(size_t n, uint64_t seed) {
        SplitMix64 rng{seed};
        for (auto& v : u) v.resize(n);
        for (size_t i = 0; i < n; ++i)
            for (auto& v : u) v[i] = uint32_t(rng.next() >> 32);
    }
    EnvSampleInput input() const {
        return {u[0].data(), u[1].data(), u[2].data(), u[3].data(), u[0].size()};
    }
};

struct SampleArrays {
    std::vector<float> dx, dy, dz, pdf, r, g, b;
    std::vector<uint32_t> pixel;
    explicit SampleArrays(size_t n) : dx(n), dy(n), dz(n), pdf(n), r(n), g(n), b(n), pixel(n) {}
    EnvSampleOutput output() {
        return {dx.data(), dy.data(), dz.data(), pdf.data(),
                r.data(),  g.data(),  b.data(),  pixel.data()};
    }
};

double luminance(float r, float g, float b) {
    return 0.2126 * r + 0.7152 * g + 0.0722 * b;
}

// Level-0 luminance of the map's pixel k (distribution index order), sanitised as the
// distribution does (NaN and negative -> 0).
double pixel_luminance(const EnvMap& map, uint32_t k) {
    const int w = map.width();
    const int row = int(k / uint32_t(w)), col = int(k % uint32_t(w));
    const int face = map.layout() == EnvLayout::Cube ? row / w : 0;
    const float* p =
        map.face(face).level(0).texel(col, map.layout() == EnvLayout::Cube ? row % w : row);
    const int nc = map.nchannels();
    const double y = nc >= 3 ? luminance(p[0], p[1], p[2]) : p[0];
    return y > 0 ? std::min(y, double(FLT_MAX)) : 0.0;
}

// A PNG of the map (tone-mapped, at most 1024 wide) with the first samples as red dots.
void write_sample_plot(const std::string& file, const EnvMap& map, const SampleArrays& s,
                       size_t count) {
    if (map.layout() != EnvLayout::LatLong) throw Error("--png: only lat-long maps are plotted");
    const ImageView v = map.face(0).level(0);
    const int w = std::min(v.width, 1024),
              h = std::max(1, int(std::lround(double(v.height) * w / v.width)));
    Image img(w, h, 3);
    std::vector<double> lum(size_t(w) * h);
    std::vector<double> sorted;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float* p = v.texel(std::min(v.width - 1, x * v.width / w),
                                     std::min(v.height - 1, y * v.height / h));
            float* o = img.texel(x, y);
            for (int c = 0; c < 3; ++c) o[c] = p[v.nchannels >= 3 ? c : 0];
            lum[size_t(y) * w + x] = std::max(0.0, luminance(o[0], o[1], o[2]));
        }
    sorted = lum;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = std::max(1e-6, sorted[sorted.size() / 2]);
    for (size_t i = 0; i < lum.size(); ++i) {  // Reinhard on the exposure-normalised value
        float* o = img.texels.data() + 3 * i;
        for (int c = 0; c < 3; ++c) {
            const double x = std::isfinite(o[c]) ? std::max(0.0, double(o[c])) * 0.4 / median : 1e9;
            o[c] = float(x / (1 + x));
        }
    }
    for (size_t i = 0; i < std::min(count, s.dx.size()); ++i) {
        double ss, tt;
        direction_to_latlong<double>(s.dx[i], s.dy[i], s.dz[i], ss, tt);
        const int x = std::min(w - 1, int(ss * w)), y = std::min(h - 1, int(tt * h));
        float* o = img.texel(x, y);
        o[0] = 1, o[1] = 0, o[2] = 0;
    }
    write_image(file, img);
    std::printf("wrote %s (%zu samples over the map)\n", file.c_str(),
                std::min(count, s.dx.size()));
}

// Irradiance (of luminance) at a few normals by uniform sphere, cosine and env importance
// sampling, against the exact sum over pixels: relative RMSE against time.
void estimate(const EnvMap& map, const EnvDistribution& dist, const EnvSampleConfig& config,
              uint64_t seed) {
    if (dist.stats().black) throw Error("--estimate: the map is black");
    const double integral = dist.stats().integral;
    const double normals[4][3] = {{0, 1, 0}, {1, 0, 0}, {0, 0, 1}, {0, -1, 0}};
    // Reference: sum_i Y_i max(0, n . w_i) solid_angle_i over pixel centres... refined by
    // 4 x 4 points per pixel so the cosine's variation inside a pixel is integrated too.
    double ref[4] = {0, 0, 0, 0};
    for (uint32_t k = 0; k < dist.size(); ++k) {
        const double y = pixel_luminance(map, k);
        if (y == 0) continue;
        const double da = dist.pixel_solid_angle(k) / 16;
        for (int q = 0; q < 16; ++q) {
            double d[3];
            dist.pixel_direction(k, (q % 4 + 0.5) / 4, (q / 4 + 0.5) / 4, d);
            for (int m = 0; m < 4; ++m) {
                const double c = normals[m][0] * d[0] + normals[m][1] * d[1] + normals[m][2] * d[2];
                if (c > 0) ref[m] += y * c * da;
            }
        }
    }
    std::printf(
        "estimator experiment: irradiance E(n) = integral of Y(w) max(0, n.w) dw at 4 normals\n");
    std::printf(
        "  reference (4x4 points per pixel): E(+y) %.6g  E(+x) %.6g  E(+z) %.6g  E(-y) %.6g\n",
        ref[0], ref[1], ref[2], ref[3]);
    std::printf(
        "  relative RMSE over 256 independent estimates per normal, and time per estimate\n");
    std::printf("  %-8s %8s %14s %14s\n", "method", "samples", "rel. RMSE", "us/estimate");
    const int trials = 256;
    const char* names[3] = {"uniform", "cosine", "env-IS"};
    for (int method = 0; method < 3; ++method)
        for (size_t spp = 1; spp <= 4096; spp *= 4) {
            const size_t n = spp * size_t(trials);
            double sq = 0, secs = 0;
            for (int m = 0; m < 4; ++m) {
                const Uniforms u(n, seed + 977 * uint64_t(m) + 7919 * uint64_t(method) + spp);
                SampleArrays s(n);
                std::vector<double> f(n);
                const auto t0 = std::chrono::steady_clock::now();
                if (method == 2) {
                    dist.sample(u.input(), s.output(), config);
                    for (size_t i = 0; i < n; ++i) {
                        const double c = normals[m][0] * s.dx[i] + normals[m][1] * s.dy[i] +
                                         normals[m][2] * s.dz[i];
                        f[i] = s.pdf[i] > 0 && c > 0
                                   ? luminance(s.r[i], s.g[i], s.b[i]) * c / s.pdf[i]
                                   : 0;
                    }
                } else {
                    // Directions, then Y(w) = pdf(w) * integral (the env pdf is Y / integral).
                    std::vector<double> weight(n);
                    for (size_t i = 0; i < n; ++i) {
                        const double a = u.u[0][i] * 0x1.0p-32, b = u.u[1][i] * 0x1.0p-32;
                        const double phi = 2 * kPi * b;
                        double d[3], pdf;
                        if (method == 0) {
                            const double z = 1 - 2 * a, r = std::sqrt(std::max(0.0, 1 - z * z));
                            d[0] = r * std::cos(phi), d[1] = r * std::sin(phi), d[2] = z;
                            pdf = 1 / (4 * kPi);
                        } else {  // cosine about the normal: a frame from n
                            const double r = std::sqrt(a), z = std::sqrt(std::max(0.0, 1 - a));
                            const double* nn = normals[m];
                            const double t1[3] = {std::fabs(nn[0]) > 0.5 ? 0.0 : 1.0,
                                                  std::fabs(nn[0]) > 0.5 ? 1.0 : 0.0, 0};
                            double bx[3] = {nn[1] * t1[2] - nn[2] * t1[1],
                                            nn[2] * t1[0] - nn[0] * t1[2],
                                            nn[0] * t1[1] - nn[1] * t1[0]};
                            const double bl =
                                std::sqrt(bx[0] * bx[0] + bx[1] * bx[1] + bx[2] * bx[2]);
                            for (double& q : bx) q /= bl;
                            const double by[3] = {nn[1] * bx[2] - nn[2] * bx[1],
                                                  nn[2] * bx[0] - nn[0] * bx[2],
                                                  nn[0] * bx[1] - nn[1] * bx[0]};
                            for (int q = 0; q < 3; ++q)
                                d[q] = r * std::cos(phi) * bx[q] + r * std::sin(phi) * by[q] +
                                       z * nn[q];
                            pdf = z / kPi;
                        }
                        s.dx[i] = float(d[0]), s.dy[i] = float(d[1]), s.dz[i] = float(d[2]);
                        const double c =
                            normals[m][0] * d[0] + normals[m][1] * d[1] + normals[m][2] * d[2];
                        weight[i] = c > 0 && pdf > 0 ? c / pdf : 0;
                    }
                    dist.pdf(s.dx.data(), s.dy.data(), s.dz.data(), n, s.pdf.data(), config);
                    for (size_t i = 0; i < n; ++i) f[i] = double(s.pdf[i]) * integral * weight[i];
                }
                for (int t = 0; t < trials; ++t) {
                    double e = 0;
                    for (size_t i = 0; i < spp; ++i) e += f[size_t(t) * spp + i];
                    e /= double(spp);
                    sq += (e - ref[m]) * (e - ref[m]) / (ref[m] * ref[m]);
                }
                secs +=
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            }
            std::printf("  %-8s %8zu %14.4g %14.3f\n", names[method], spp,
                        std::sqrt(sq / (4.0 * trials)), secs * 1e6 / (4.0 * trials));
        }
}

}  // namespace

int cmd_envsample(const std::vector<std::string>& argv) {
    Args args(argv, {"n", "seed", "method", "threads", "isa", "o", "png", "repeat", "from"},
              {"help", "h", "estimate", "mis-compensation"});
    const bool help = args.has("help") || args.has("h");
    if (help || args.positional().size() > 1 ||
        (!args.has("estimate") && (!args.has("o") || !args.has("n")))) {
        std::printf(
            "usage: batchtex envsample [MAP] -n N -o SAMPLES.exr [options]\n"
            "  MAP              an environment map OIIO reads (EXR, HDR, ...): lat-long, a cube\n"
            "                   (six files with %% in the name, a cross or a strip), or a disc\n"
            "                   layout (resampled to lat-long); or builtin:sky (the default: a\n"
            "                   1024x512 procedural sky with a sun 1e5 x the mean)\n"
            "  --from LAYOUT    the map's layout, as for envconvert (default: from the name and\n"
            "                   the aspect ratio)\n"
            "  -n N             samples, one per output pixel (1024 wide, ceil(N / 1024) high;\n"
            "                   pixels past N have pdf 0)\n"
            "  -o SAMPLES.exr   float channels dx, dy, dz, pdf (solid angle), r, g, b\n"
            "  --seed S         seed of the uniforms (default 1)\n"
            "  --method M       alias|cdf (default alias)\n"
            "  --threads T      0 = all cores (default)\n"
            "  --isa NAME       auto|scalar|sse4|avx2|avx512 (default auto; cdf and cube maps run\n"
            "                   the scalar path)\n"
            "  --repeat R       time R runs, report the median (default 1)\n"
            "  --mis-compensation  sample max(Y - mean, 0) (Karlik et al. 2019): for MIS with a\n"
            "                   BSDF technique only; pdf 0 where Y <= the map's mean\n"
            "  --png FILE.png   the map with the first 20000 samples drawn over it (red)\n"
            "  --estimate       irradiance at 4 normals by uniform, cosine and env importance\n"
            "                   sampling: relative RMSE vs the exact sum, and time\n"
            "prints 'ns/sample: X' for the sampling call alone.\n");
        return help ? 0 : 1;
    }
    const std::string map_spec = args.positional().empty() ? kBuiltinSky : args.positional()[0];
    const EnvSampleConfig config = env_config(args);
    const uint64_t seed = get_seed(args);
    const int repeat = args.get_int("repeat", 1);
    if (repeat < 1) throw Error("--repeat must be >= 1");

    const EnvMap map = load_env_map(map_spec, args);
    const auto tb = std::chrono::steady_clock::now();
    const EnvDistribution dist(map, EnvDistributionOptions{args.has("mis-compensation")});
    const double build =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - tb).count();
    const EnvBuildStats& st = dist.stats();
    std::printf("map: %s  %s %dx%d x%d channels  build: %.1f ms\n", map_spec.c_str(),
                env_layout_name(map.layout()), map.width(), map.height(), map.nchannels(),
                build * 1e3);
    std::printf("pixels: %zu  weight 0: %zu (NaN %zu, negative %zu)  +Inf clamped: %zu%s\n",
                st.pixels, st.zero, st.nan, st.negative, st.inf,
                st.black ? "  BLACK: uniform over the sphere" : "");

    if (args.has("n") || args.has("o")) {
        const size_t n = get_count(args);
        const Uniforms u(n, seed);
        SampleArrays s(n);
        // A warm-up call first: the thread pool starts on the first parallel call.
        EnvSampleInput warm = u.input();
        warm.n = std::min<size_t>(n, 65536);
        dist.sample(warm, s.output(), config);
        const double secs =
            median_seconds(repeat, [&] { dist.sample(u.input(), s.output(), config); });
        if (args.has("o")) {
            const int w = int(std::min<size_t>(n, 1024)), h = int((n + w - 1) / w);
            Image out(w, h, 7);
            for (size_t i = 0; i < n; ++i) {
                float* p = out.texels.data() + 7 * i;
                p[0] = s.dx[i], p[1] = s.dy[i], p[2] = s.dz[i], p[3] = s.pdf[i];
                p[4] = s.r[i], p[5] = s.g[i], p[6] = s.b[i];
            }
            write_image(args.get("o", ""), out, {"dx", "dy", "dz", "pdf", "r", "g", "b"});
        }
        if (args.has("png")) write_sample_plot(args.get("png", ""), map, s, 20000);
        std::printf("samples: %zu  method: %s  threads: %d\n", n, env_method_name(config.method),
                    config.threads);
        std::printf("ns/sample: %.3f\n", secs * 1e9 / double(n));
    }
    if (st.compensated) std::printf("MIS-compensated distribution (pdf 0 where Y <= the mean)\n");
    if (args.has("estimate")) {
        if (st.compensated)
            throw Error("--estimate: needs the plain distribution (no --mis-compensation)");
        estimate(map, dist, config, seed);
    }
    return 0;
}

int cmd_envpdf(const std::vector<std::string>& argv) {
    Args args(argv, {"o", "threads", "isa", "from", "method"}, {"help", "h", "mis-compensation"});
    const bool help = args.has("help") || args.has("h");
    if (help || args.positional().size() != 2 || !args.has("o")) {
        std::printf(
            "usage: batchtex envpdf MAP DIRECTIONS.exr -o PDF.exr [options]\n"
            "  MAP              an environment map, or builtin:sky (as for envsample; --from)\n"
            "  DIRECTIONS.exr   float channels dx, dy, dz (found by name; need not be unit)\n"
            "  -o PDF.exr       channel pdf: the solid-angle pdf of envsample with the same MAP,\n"
            "                   --from and --mis-compensation at each direction (0 for invalid\n"
            "                   directions and pixels of weight 0)\n"
            "  --mis-compensation  the pdf of envsample --mis-compensation (0 where Y <= the\n"
            "                   map's mean)\n"
            "  --method M       alias|cdf: accepted so that envsample's options can be passed\n"
            "                   as they are (both methods have the same pdf)\n"
            "  --threads T      0 = all cores (default)\n"
            "  --isa NAME       auto|scalar|sse4|avx2|avx512 (default auto)\n");
        return help ? 0 : 1;
    }
    const EnvSampleConfig config = env_config(args);
    // The directions first: a bad file is reported before the map is built.
    const ChannelArrays dirs = read_named_channels(args.positional()[1], {"dx", "dy", "dz"});
    const EnvMap map = load_env_map(args.positional()[0], args);
    const EnvDistribution dist(map, EnvDistributionOptions{args.has("mis-compensation")});
    if (dist.stats().compensated)
        std::printf("MIS-compensated distribution (pdf 0 where Y <= the mean)\n");
    const size_t n = size_t(dirs.width) * dirs.height;
    Image out(dirs.width, dirs.height, 1);
    const auto t0 = std::chrono::steady_clock::now();
    dist.pdf(dirs.channels[0].data(), dirs.channels[1].data(), dirs.channels[2].data(), n,
             out.texels.data(), config);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    write_image(args.get("o", ""), out, {"pdf"});
    std::printf("directions: %zu  ns/direction: %.3f\n", n,
                secs * 1e9 / double(std::max<size_t>(n, 1)));
    return 0;
}

}  // namespace batchtex::cli
