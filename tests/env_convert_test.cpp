// Environment layout conversions: the disc mappings, round trips between layouts with
// their error and power bounds, seam continuity of the results, and the envconvert command.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <doctest/doctest.h>

#include "batchtex/batchtex.h"

#include "env_test_util.h"

using namespace batchtex;
using namespace batchtex::test;

namespace {

using ToDisc = void (*)(double, double, double, double&, double&);
using FromDisc = bool (*)(double, double, double*);

struct DiscMapping {
    const char* name;
    EnvFormat fmt;
    ToDisc to;
    FromDisc from;
};

const DiscMapping kDiscs[] = {
    {"mirrorball", EnvFormat::MirrorBall, direction_to_mirrorball<double>,
     mirrorball_to_direction<double>},
    {"spheremap", EnvFormat::SphereMap, direction_to_spheremap<double>,
     spheremap_to_direction<double>},
    {"angular", EnvFormat::Angular, direction_to_angular<double>, angular_to_direction<double>},
};

EnvImage smooth_latlong(int w, int h) {
    EnvImage e;
    e.format = EnvFormat::LatLong;
    e.map = latlong_of(w, h, smooth_env);
    return e;
}

double power_change(const EnvImage& a, const EnvImage& b) {
    double worst = 0;
    for (int c = 0; c < a.nchannels(); ++c)
        worst = std::max(worst, std::fabs(b.power(c) / a.power(c) - 1));
    return worst;
}

}  // namespace

TEST_CASE("env convert: disc mappings round trip direction -> image -> direction") {
    Rng rng(41);
    for (const DiscMapping& m : kDiscs) {
        CAPTURE(std::string(m.name));
        for (int i = 0; i < 20000; ++i) {
            double d[3], e[3], u, v;
            random_direction(rng, d);
            if (d[2] < -0.999) continue;  // the rim: a single direction (the blind spot)
            m.to(d[0] * 3, d[1] * 3, d[2] * 3, u, v);  // any length
            REQUIRE(m.from(u, v, e));
            for (int k = 0; k < 3; ++k) CHECK(e[k] == doctest::Approx(d[k]).epsilon(1e-9).scale(1));
            // and image -> direction -> image, inside the disc
            const double x = rng.uniform(-1, 1), y = rng.uniform(-1, 1);
            if (x * x + y * y > 0.998) continue;
            const double u0 = (x + 1) / 2, v0 = (1 - y) / 2;
            REQUIRE(m.from(u0, v0, e));
            CHECK(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] == doctest::Approx(1).epsilon(1e-12));
            m.to(e[0], e[1], e[2], u, v);
            CHECK(u == doctest::Approx(u0).epsilon(1e-9).scale(1));
            CHECK(v == doctest::Approx(v0).epsilon(1e-9).scale(1));
        }
        double d[3];
        CHECK(!m.from(0.99, 0.99, d));  // outside the disc: no direction
        // Landmarks: centre +z, right +x, top +y, the rim -z.
        REQUIRE(m.from(0.5, 0.5, d));
        CHECK(d[2] == doctest::Approx(1));
        REQUIRE(m.from(0.8, 0.5, d));
        CHECK(d[0] > 0);
        CHECK(std::fabs(d[1]) < 1e-12);
        REQUIRE(m.from(0.5, 0.2, d));
        CHECK(d[1] > 0);
        REQUIRE(m.from(1.0, 0.5, d));
        CHECK(d[2] == doctest::Approx(-1));
        double u, v;
        m.to(0, 0, -1, u, v);  // -z: a documented rim point
        CHECK(u == 1.0);
        CHECK(v == 0.5);
    }
    // The two derivations of the mirror ball (a reflected view ray, OpenGL's formula)
    // are one mapping.
    for (int i = 0; i < 5000; ++i) {
        double d[3], a[3], b[3], u1, v1, u2, v2;
        random_direction(rng, d);
        direction_to_mirrorball(d[0], d[1], d[2], u1, v1);
        direction_to_spheremap(d[0], d[1], d[2], u2, v2);
        CHECK(u1 == doctest::Approx(u2).epsilon(1e-12).scale(1));
        CHECK(v1 == doctest::Approx(v2).epsilon(1e-12).scale(1));
        const double u = rng.uniform(), v = rng.uniform();
        const bool ina = mirrorball_to_direction(u, v, a), inb = spheremap_to_direction(u, v, b);
        CHECK(ina == inb);
        if (ina)
            for (int k = 0; k < 3; ++k)
                CHECK(a[k] == doctest::Approx(b[k]).epsilon(1e-12).scale(1));
    }
    // The angular map's radius is the angle from +z over pi.
    double d[3];
    REQUIRE(angular_to_direction(0.75, 0.5, d));  // r = 0.5: the horizon, +x
    CHECK(d[0] == doctest::Approx(1));
    REQUIRE(mirrorball_to_direction(0.5 + 0.5 * std::sqrt(0.5), 0.5, d));  // r = sin(45 deg)
    CHECK(d[0] == doctest::Approx(1));
}

TEST_CASE("env convert: a constant disc image holds 4 pi times its value") {
    const float value[3] = {1, 2, 3};
    for (const DiscMapping& m : kDiscs)
        for (int n : {7, 64}) {
            EnvImage e;
            e.format = m.fmt;
            e.disc = MipPyramid(constant_image(n, n, 3, value));
            for (int c = 0; c < 3; ++c)
                CHECK(e.power(c) ==
                      doctest::Approx(4 * kPi * value[c]).epsilon(n == 7 ? 2e-3 : 1e-4));
        }
}

TEST_CASE("env convert: lat-long -> X -> lat-long round trips within the stated bounds" *
          doctest::test_suite("isa")) {
    // A smooth environment, 128 x 64, through each layout at its default size and back,
    // with the default filter (ewa). Error: solid-angle-weighted relative RMSE over the
    // sphere and, for the disc layouts, without the 30-degree cone around -z that their
    // rims squeeze (the mirror ball's blind spot); power: worst channel's relative change
    // of sum(radiance x exact solid angle), one way (in vs X) and round trip.
    const EnvImage ll = smooth_latlong(128, 64);
    TextureOpt o = opt_of(Filter::EWA);
    const struct {
        EnvFormat fmt;
        double rel_all, rel_front, power;
    } cases[] = {
        // measured (g++ 12 Release): hcross 0.0014 / 0.0014 / 5e-5, mirror ball and
        // sphere map 0.0067 / 0.0029 / 6.5e-4, angular 0.0050 / 0.0044 / 6.2e-4
        {EnvFormat::HCross, 0.003, 0.003, 5e-4},
        {EnvFormat::MirrorBall, 0.015, 0.006, 0.003},
        {EnvFormat::SphereMap, 0.015, 0.006, 0.003},
        {EnvFormat::Angular, 0.01, 0.008, 0.002},
    };
    for (const auto& c : cases) {
        CAPTURE(std::string(env_format_name(c.fmt)));
        const EnvImage x = convert_env(ll, c.fmt, 0, o);
        const EnvImage back = convert_env(x, EnvFormat::LatLong, 128, o);
        const EnvDifference all = compare_env(ll, back);
        const EnvDifference front = compare_env(ll, back, kPi * 150 / 180);
        const double p1 = power_change(ll, x), p2 = power_change(ll, back);
        MESSAGE(std::string(env_format_name(c.fmt))
                << ": rel RMSE " << all.rel_rmse << " (without -z cone " << front.rel_rmse
                << "), max " << all.max_abs << ", power change one way " << p1 << ", round trip "
                << p2);
        CHECK(all.rel_rmse < c.rel_all);
        CHECK(front.rel_rmse < c.rel_front);
        CHECK(p1 < c.power);
        CHECK(p2 < c.power);
    }
    // Every cube packing is the same cube: each round trip gives the same result.
    const EnvImage a = convert_env(ll, EnvFormat::VStrip, 0, o);
    const EnvImage b = convert_env(ll, EnvFormat::HCross, 0, o);
    for (int f = 0; f < 6; ++f) CHECK(a.map.face_image(f).texels == b.map.face_image(f).texels);
}

TEST_CASE("env convert: X -> lat-long -> X round trips" * doctest::test_suite("isa")) {
    TextureOpt o = opt_of(Filter::EWA);
    EnvImage cube;
    cube.format = EnvFormat::HCross;
    cube.map = cube_of(32, smooth_env);
    const EnvImage c2 =
        convert_env(convert_env(cube, EnvFormat::LatLong, 0, o), EnvFormat::HCross, 32, o);
    const EnvDifference dc = compare_env(cube, c2);
    MESSAGE("cube -> lat-long -> cube: rel RMSE " << dc.rel_rmse << ", power "
                                                  << power_change(cube, c2));
    CHECK(dc.rel_rmse < 0.003);            // measured 0.0014
    CHECK(power_change(cube, c2) < 5e-4);  // measured 4e-5
    for (const DiscMapping& m : kDiscs) {
        CAPTURE(std::string(m.name));
        const EnvImage disc = convert_env(smooth_latlong(256, 128), m.fmt, 64, o);
        const EnvImage d2 = convert_env(convert_env(disc, EnvFormat::LatLong, 0, o), m.fmt, 64, o);
        const EnvDifference dd = compare_env(disc, d2, kPi * 150 / 180);
        MESSAGE(std::string(m.name)
                << " -> lat-long -> " << std::string(m.name) << ": rel RMSE (without -z cone) "
                << dd.rel_rmse << ", power " << power_change(disc, d2));
        CHECK(dd.rel_rmse < 0.008);             // measured 0.0030 (mirror ball), 0.0043 (angular)
        CHECK(power_change(disc, d2) < 0.003);  // measured 0.0012, 0.0006
    }
}

TEST_CASE("env convert: no seam at cube edges or the lat-long seam after conversion" *
          doctest::test_suite("isa")) {
    TextureOpt o = opt_of(Filter::EWA);
    const EnvImage cube = convert_env(smooth_latlong(128, 64), EnvFormat::HCross, 32, o);
    const int n = 32;
    double inner = 0, across = 0;
    for (int f = 0; f < 6; ++f) {
        const Image im = cube.map.face_image(f);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i)
                for (int k = 0; k < 4; ++k) {
                    const int di = k == 0 ? 1 : k == 1 ? -1 : 0, dj = k == 2 ? 1 : k == 3 ? -1 : 0;
                    const int i2 = i + di, j2 = j + dj;
                    const float* a = im.texel(i, j);
                    if (i2 >= 0 && i2 < n && j2 >= 0 && j2 < n) {
                        for (int c = 0; c < 3; ++c)
                            inner = std::max(inner, double(std::fabs(a[c] - im.texel(i2, j2)[c])));
                        continue;
                    }
                    // The neighbour across the edge: one texel past it on the face's plane.
                    double d[3], s, t;
                    cube_to_direction(f, (i2 + 0.5) / n, (j2 + 0.5) / n, d);
                    const int g = direction_to_cube(d[0], d[1], d[2], s, t);
                    CHECK(g != f);
                    const int gi = std::min(n - 1, int(s * n)), gj = std::min(n - 1, int(t * n));
                    const float* b = cube.map.face(g).level(0).texel(gi, gj);
                    for (int c = 0; c < 3; ++c)
                        across = std::max(across, double(std::fabs(a[c] - b[c])));
                }
    }
    MESSAGE("cube: largest step across an edge " << across << ", inside a face " << inner);
    CHECK(across <= inner);
    EnvImage src;
    src.format = EnvFormat::HCross;
    src.map = cube_of(32, smooth_env);
    const EnvImage ll = convert_env(src, EnvFormat::LatLong, 128, o);
    const Image im = ll.map.face_image(0);
    double seam = 0, inner_ll = 0;
    for (int j = 0; j < im.height; ++j)
        for (int c = 0; c < 3; ++c) {
            seam =
                std::max(seam, double(std::fabs(im.texel(0, j)[c] - im.texel(im.width - 1, j)[c])));
            for (int i = 0; i + 1 < im.width; ++i)
                inner_ll = std::max(inner_ll,
                                    double(std::fabs(im.texel(i, j)[c] - im.texel(i + 1, j)[c])));
        }
    MESSAGE("lat-long: step across the seam " << seam << ", inside " << inner_ll);
    CHECK(seam <= inner_ll);
}

TEST_CASE("env convert: envconvert command converts and reports the round trip") {
    const std::string in = tmp_path("envconv_in.exr"), out = tmp_path("envconv_%.exr"),
                      log = tmp_path("envconv.log");
    write_image(in, latlong_of(64, 32, smooth_env).face_image(0));
    auto q = [](const std::string& s) { return "'" + s + "'"; };
    const std::string cmd = q(BATCHTEX_CLI) + " envconvert " + q(in) + " -o " + q(out) +
                            " --to cube --size 16 --roundtrip > " + q(log) + " 2>&1";
    REQUIRE(std::system(cmd.c_str()) == 0);
    std::ifstream f(log);
    std::stringstream ss;
    ss << f.rdbuf();
    CHECK(ss.str().find("round trip") != std::string::npos);
    CHECK(ss.str().find("power") != std::string::npos);
    const EnvImage cube = load_env(out);
    CHECK(cube.map.layout() == EnvLayout::Cube);
    CHECK(cube.map.width() == 16);
}

TEST_CASE("env convert: disc lookups give a constant and match a function of direction" *
          doctest::test_suite("isa")) {
    Rng rng(43);
    DirBatch b;
    for (int i = 0; i < 1500; ++i) {
        double d[3];
        random_direction(rng, d);
        if (d[2] < -0.85) continue;  // leave out the rim region around -z
        b.add_random(rng, d, rng.log_uniform(1e-4, 0.01), 4);
    }
    const float value[3] = {0.5f, 1.5f, 3.0f};
    const int n = 256;
    for (const DiscMapping& m : kDiscs) {
        EnvImage cst, fn;
        cst.format = fn.format = m.fmt;
        cst.disc = MipPyramid(constant_image(n, n, 3, value));
        Image img(n, n, 3);
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                double d[3];
                if (m.from((i + 0.5) / n, (j + 0.5) / n, d)) smooth_env(d, img.texel(i, j));
            }
        fn.disc = MipPyramid(img);
        for (Filter f : kEnvFilters) {
            CAPTURE(std::string(m.name));
            CAPTURE(std::string(filter_name(f)));
            std::vector<float> a(3 * b.size()), c(3 * b.size());
            cst.lookup(opt_of(f), b.requests(), 3, a.data(), SampleConfig{1, active_isa()});
            fn.lookup(opt_of(f), b.requests(), 3, c.data(), SampleConfig{1, active_isa()});
            double worst = 0;
            for (size_t i = 0; i < b.size(); ++i) {
                const double d[3] = {b.v[0][i], b.v[1][i], b.v[2][i]};
                float expect[3];
                smooth_env(d, expect);
                for (int ch = 0; ch < 3; ++ch) {
                    CHECK(a[ch * b.size() + i] == doctest::Approx(value[ch]).epsilon(1e-5));
                    worst = std::max(worst, double(std::fabs(c[ch * b.size() + i] - expect[ch])));
                }
            }
            CHECK(worst < 0.005);  // measured 4e-4 to 1.2e-3
        }
    }
}
