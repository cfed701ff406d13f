#include "env_workloads.h"

#include <algorithm>
#include <cmath>

#include "base/rng.h"
#include "base/tangent_frame.h"

namespace batchtex::bench {

namespace {

// EnvMap::lookup's lat-long footprint of d with differentials a, b (off the pole axis).
void latlong_request(const double d[3], const double a[3], const double b[3], bool iso,
                     float out[6]) {
    double s, t;
    direction_to_latlong(d[0], d[1], d[2], s, t);
    const double rho2 = d[0] * d[0] + d[2] * d[2], rho = std::sqrt(rho2);
    const double len2 = rho2 + d[1] * d[1], metric = iso ? rho / std::sqrt(len2) : 1.0;
    auto ds = [&](const double* v) {
        return std::clamp(metric * (d[0] * v[2] - d[2] * v[0]) / (2 * kPi * rho2), -0.5, 0.5);
    };
    auto dt = [&](const double* v) {
        return (d[1] * (d[0] * v[0] + d[2] * v[2]) / rho - rho * v[1]) / (kPi * len2);
    };
    const double v[6] = {s, t, ds(a), dt(a), ds(b), dt(b)};
    for (int k = 0; k < 6; ++k) out[k] = float(v[k]);
}

}  // namespace

EnvMap env_bench_map(int width) {
    if (width > 0) return EnvMap::from_latlong(builtin_sky(width, width / 2));
    TextureOpt o;
    o.filter = Filter::Bilinear;
    return EnvMap::from_latlong(builtin_sky(-4 * width, -2 * width)).to_cube(-width, o);
}

void env_bench_words(int width, size_t n, std::vector<uint32_t> (&u)[4]) {
    SplitMix64 rng{uint64_t(width < 0 ? 7 * -width : width)};
    for (auto& v : u) {
        v.resize(n);
        for (uint32_t& w : v) w = uint32_t(rng.next() >> 32);
    }
}

const EnvWorkload& env_lookup_workload() {
    static const EnvWorkload w = [] {
        constexpr size_t kN = EnvWorkload::kN;
        EnvWorkload e;
        SplitMix64 rng{99};
        Image img(1024, 512, 3);
        for (float& t : img.texels) t = float(rng.uniform());
        e.ll = EnvMap::from_latlong(img);
        TextureOpt o;
        o.filter = Filter::Bilinear;
        e.cube = e.ll.to_cube(256, o);
        (void)e.cube.padded_face(0);  // build the padding outside the timing
        for (auto& a : e.st) a.resize(kN);
        for (auto& a : e.st_iso) a.resize(kN);
        // Random directions, each with a footprint of about one lat-long texel (random
        // orientation, anisotropy up to 4).
        for (size_t i = 0; i < kN; ++i) {
            const double z = 2 * rng.uniform() - 1, phi = 2 * kPi * rng.uniform();
            const double r = std::sqrt(1 - z * z);
            const double d[3] = {r * std::cos(phi), r * std::sin(phi), z};
            double a[3], b[3];
            base::tangent_frame(d, a, b);
            const double size = 2 * kPi / 1024, minor = size / (1 + 3 * rng.uniform());
            for (int k = 0; k < 3; ++k) {
                e.dirs.v[k][i] = float(d[k]);
                e.dirs.v[3 + k][i] = float(size * a[k]);
                e.dirs.v[6 + k][i] = float(minor * b[k]);
            }
            double dx[3], dy[3];
            for (int k = 0; k < 3; ++k) dx[k] = e.dirs.v[3 + k][i], dy[k] = e.dirs.v[6 + k][i];
            const double df[3] = {e.dirs.v[0][i], e.dirs.v[1][i], e.dirs.v[2][i]};
            float c[6], ci[6];
            latlong_request(df, dx, dy, false, c);
            latlong_request(df, dx, dy, true, ci);
            for (int k = 0; k < 6; ++k) e.st[k][i] = c[k], e.st_iso[k][i] = ci[k];
        }
        return e;
    }();
    return w;
}

SampleRequests EnvWorkload::texture_requests(Filter f) const {
    const bool iso = f != Filter::Aniso && f != Filter::EWA;
    const std::vector<float>* c = iso ? st_iso : st;
    return {c[0].data(), c[1].data(), c[2].data(), c[3].data(), c[4].data(), c[5].data(), kN};
}

TextureOpt env_texture_opt(Filter f) {
    TextureOpt opt;
    opt.filter = f;
    opt.swrap = Wrap::Periodic;
    opt.twrap = Wrap::Clamp;
    return opt;
}

}  // namespace batchtex::bench
