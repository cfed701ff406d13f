// Environment maps: filtered lookup by direction (footprints, constant and smooth maps,
// seams and poles, lat-long against cube), and the cube layouts on disk.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <thread>

#include <doctest/doctest.h>

#include "batchtex/batchtex.h"

#include "env/env_footprint.h"
#include "env_test_util.h"
#include "kernels/kernels.h"

using namespace batchtex;
using namespace batchtex::test;

namespace {

double angle_between(const double a[3], const double b[3]) {
    const double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const double cr[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                          a[0] * b[1] - a[1] * b[0]};
    return std::atan2(std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]), dot);
}

// The largest difference between 4-neighbour texels inside any face (or the lat-long
// image, without the seam), over every channel.
double max_inner_step(const EnvMap& m) {
    double mx = 0;
    for (int f = 0; f < m.nfaces(); ++f) {
        const ImageView im = m.face(f).level(0);
        for (int j = 0; j < im.height; ++j)
            for (int i = 0; i < im.width; ++i)
                for (int c = 0; c < im.nchannels; ++c) {
                    if (i + 1 < im.width)
                        mx = std::max(mx,
                                      double(std::fabs(im.texel(i + 1, j)[c] - im.texel(i, j)[c])));
                    if (j + 1 < im.height)
                        mx = std::max(mx,
                                      double(std::fabs(im.texel(i, j + 1)[c] - im.texel(i, j)[c])));
                }
    }
    return mx;
}

}  // namespace

TEST_CASE("env map: footprint Jacobians match finite differences of the mappings") {
    Rng rng(11);
    int checked_ll = 0, checked_cube = 0;
    for (int it = 0; it < 4000; ++it) {
        double d[3], dx[3], dy[3];
        random_direction(rng, d);
        const double scale = rng.log_uniform(0.1, 10);
        for (double& c : d) c *= scale;  // need not be unit length
        for (int k = 0; k < 3; ++k) {
            dx[k] = rng.uniform(-1, 1) * 1e-2 * scale;
            dy[k] = rng.uniform(-1, 1) * 1e-2 * scale;
        }
        const double h = 1e-5;
        auto fd = [&](const double* w, auto map, double& ds, double& dt) {
            double p[3], m[3], sp = 0, tp = 0, sm = 0, tm = 0;
            for (int k = 0; k < 3; ++k) p[k] = d[k] + h * w[k], m[k] = d[k] - h * w[k];
            map(p, sp, tp);
            map(m, sm, tm);
            ds = (sp - sm) / (2 * h);
            dt = (tp - tm) / (2 * h);
        };
        const env::MapCoord c = env::latlong_footprint(d, dx, dy);
        if (c.s > 0.01 && c.s < 0.99 && c.t > 0.02 && c.t < 0.98) {
            auto ll = [](const double* p, double& s, double& t) {
                direction_to_latlong(p[0], p[1], p[2], s, t);
            };
            double ds, dt;
            fd(dx, ll, ds, dt);
            CHECK(c.dsdx == doctest::Approx(ds).epsilon(1e-5).scale(1e-3));
            CHECK(c.dtdx == doctest::Approx(dt).epsilon(1e-5).scale(1e-3));
            fd(dy, ll, ds, dt);
            CHECK(c.dsdy == doctest::Approx(ds).epsilon(1e-5).scale(1e-3));
            CHECK(c.dtdy == doctest::Approx(dt).epsilon(1e-5).scale(1e-3));
            ++checked_ll;
        }
        env::MapCoord q;
        const int face = env::cube_footprint(d, dx, dy, q);
        if (q.s > 0.01 && q.s < 0.99 && q.t > 0.01 && q.t < 0.99) {
            auto cube = [face](const double* p, double& s, double& t) {
                CHECK(direction_to_cube(p[0], p[1], p[2], s, t) == face);
            };
            double ds, dt;
            fd(dx, cube, ds, dt);
            CHECK(q.dsdx == doctest::Approx(ds).epsilon(1e-5).scale(1e-3));
            CHECK(q.dtdx == doctest::Approx(dt).epsilon(1e-5).scale(1e-3));
            fd(dy, cube, ds, dt);
            CHECK(q.dsdy == doctest::Approx(ds).epsilon(1e-5).scale(1e-3));
            CHECK(q.dtdy == doctest::Approx(dt).epsilon(1e-5).scale(1e-3));
            ++checked_cube;
        }
    }
    CHECK(checked_ll > 3000);
    CHECK(checked_cube > 3000);
    // The pole: every azimuth, |ds| clamped.
    const double pole[3] = {0, 2, 0}, dx[3] = {0.01, 0, 0}, dy[3] = {0, 0, 0.01};
    const env::MapCoord c = env::latlong_footprint(pole, dx, dy);
    CHECK(c.dsdx == env::kMaxLatlongDs);
    CHECK(c.dtdx == doctest::Approx(0.01 / (2 * kPi)));
    const double near_pole[3] = {1e-6, 1, 0};
    const env::MapCoord c2 = env::latlong_footprint(near_pole, dx, dy);
    CHECK(std::fabs(c2.dsdy) <= env::kMaxLatlongDs);
    CHECK(std::isfinite(c2.dtdx));
}

TEST_CASE("env map: constant map gives the constant for every filter and layout" *
          doctest::test_suite("isa")) {
    const float value[3] = {0.25f, 0.5f, 2.0f};
    const EnvMap maps[] = {
        EnvMap::from_latlong(constant_image(64, 32, 3, value)),
        EnvMap::from_latlong(constant_image(7, 1, 3, value)),
        EnvMap::from_cube({constant_image(16, 16, 3, value), constant_image(16, 16, 3, value),
                           constant_image(16, 16, 3, value), constant_image(16, 16, 3, value),
                           constant_image(16, 16, 3, value), constant_image(16, 16, 3, value)}),
        EnvMap::from_cube(
            cube_faces_of(1, [&](const double*, float* v) { std::copy_n(value, 3, v); }))};
    Rng rng(5);
    DirBatch b;
    for (int i = 0; i < 600; ++i) {
        double d[3];
        random_direction(rng, d);
        if (i < 20) d[0] = 0, d[1] = i % 2 ? 1 : -1, d[2] = 0;                 // the poles
        if (i >= 20 && i < 40) d[0] = 1e-7 * (i - 30), d[1] = 0.3, d[2] = -1;  // the seam
        if (i >= 40 && i < 60) d[0] = 1, d[1] = 1, d[2] = (i - 50) * 0.1;      // cube edges
        b.add_random(rng, d, rng.log_uniform(1e-4, 0.8), 20);
    }
    for (const EnvMap& m : maps)
        for (Filter f : kEnvFilters) {
            CAPTURE(std::string(env_layout_name(m.layout())));
            CAPTURE(m.width());
            CAPTURE(std::string(filter_name(f)));
            const std::vector<float> out = env_lookup(m, opt_of(f), b);
            const size_t n = b.size();
            for (int c = 0; c < 3; ++c)
                for (size_t i = 0; i < n; ++i) {
                    CAPTURE(i);
                    REQUIRE(out[c * n + i] == doctest::Approx(value[c]).epsilon(1e-5));
                }
        }
}

TEST_CASE("env map: invalid directions give the fill value" * doctest::test_suite("isa")) {
    const EnvMap maps[] = {latlong_of(32, 16, smooth_env), cube_of(8, smooth_env)};
    DirBatch b;
    const double zero[3] = {0, 0, 0}, nan3[3] = {NAN, 0, 1}, inf3[3] = {0, INFINITY, 0},
                 ok[3] = {0, 0, 1}, dnan[3] = {NAN, NAN, NAN};
    b.add(zero, zero, zero);
    b.add(nan3, zero, zero);
    b.add(inf3, zero, zero);
    b.add(ok, dnan, zero);  // NaN differential: counts as 0 (sample()'s rule)
    for (const EnvMap& m : maps)
        for (Filter f : kEnvFilters) {  // cube bilinear and trilinear: the layered call
            INFO(env_layout_name(m.layout()) << " " << filter_name(f));
            TextureOpt o = opt_of(f);
            o.fill = -7;
            const std::vector<float> out = env_lookup(m, o, b, 4);
            for (int c = 0; c < 4; ++c)
                for (int i = 0; i < 3; ++i) CHECK(out[c * 4 + i] == -7.0f);
            float expect[3];
            smooth_env(ok, expect);
            for (int c = 0; c < 3; ++c)
                CHECK(out[c * 4 + 3] == doctest::Approx(expect[c]).epsilon(0.02));
            CHECK(out[3 * 4 + 3] == -7.0f);  // a channel past the map's
            DirBatch empty;
            CHECK(env_lookup(m, o, empty).empty());
            // Bad options are sample()'s errors on every path, also in a batch of invalid
            // directions only.
            TextureOpt bad = o;
            bad.lod_bias = NAN;
            DirBatch invalid;
            invalid.add(zero, zero, zero);
            std::vector<float> r4(4 * b.size());
            CHECK_THROWS_WITH_AS(m.lookup(bad, b.requests(), 4, r4.data()),
                                 doctest::Contains("lod_bias"), Error);
            CHECK_THROWS_WITH_AS(m.lookup(bad, invalid.requests(), 4, r4.data()),
                                 doctest::Contains("lod_bias"), Error);
        }
    EnvRequests missing;
    missing.n = 1;
    float r[3];
    const TextureOpt o = opt_of(Filter::EWA);
    CHECK_THROWS_AS(maps[0].lookup(o, missing, 3, r), Error);
    CHECK_THROWS_AS(EnvMap().lookup(o, missing, 3, r), Error);
}

TEST_CASE("env map: lookups of a map made from a function of direction match it" *
          doctest::test_suite("isa")) {
    const EnvMap maps[] = {latlong_of(256, 128, smooth_env), cube_of(64, smooth_env)};
    Rng rng(17);
    DirBatch b;
    for (int i = 0; i < 2000; ++i) {
        double d[3];
        random_direction(rng, d);
        // Footprints up to about a texel: the filters' blur stays below the tolerance.
        b.add_random(rng, d, rng.log_uniform(1e-4, 0.02), 4);
    }
    for (const EnvMap& m : maps)
        for (Filter f : kEnvFilters) {
            CAPTURE(std::string(env_layout_name(m.layout())));
            CAPTURE(std::string(filter_name(f)));
            const std::vector<float> out = env_lookup(m, opt_of(f), b);
            const size_t n = b.size();
            double worst = 0;
            for (size_t i = 0; i < n; ++i) {
                double d[3] = {b.v[0][i], b.v[1][i], b.v[2][i]};
                float expect[3];
                smooth_env(d, expect);
                for (int c = 0; c < 3; ++c)
                    worst = std::max(worst, double(std::fabs(out[c * n + i] - expect[c])));
            }
            // Values are 0.2..2.3 and a texel step up to ~0.05; measured worst about 1.2e-3.
            CHECK(worst < 0.005);
        }
}

TEST_CASE("env map: no seam at cube edges and corners, at the lat-long seam, at the poles" *
          doctest::test_suite("isa")) {
    const EnvMap cube = cube_of(32, smooth_env);
    const EnvMap ll = latlong_of(128, 64, smooth_env);
    const double step_cube = max_inner_step(cube), step_ll = max_inner_step(ll);
    Rng rng(23);
    // Footprints up to 0.1 rad (2 texels of the 32^2 cube, within the padding's reach), and
    // 0.1 to 0.6 rad (up to 12 texels: past the padding at the levels such footprints use,
    // where the blend of faces keeps the result continuous).
    const struct { double lo, hi; } ranges[] = {{1e-4, 0.1}, {0.1, 0.6}};
    for (const auto& range : ranges) {
        // Pairs of directions 1e-5 rad apart on either side of a cube edge, corner or the
        // seam.
        DirBatch cb, lb;
        for (int i = 0; i < 400; ++i) {
            double d[3];
            const int axis = i % 3, other = (axis + 1) % 3, third = (axis + 2) % 3;
            d[axis] = rng.uniform() < 0.5 ? 1 : -1;
            d[other] = rng.uniform() < 0.5 ? 1 : -1;
            d[third] = i % 10 == 0 ? d[other] : rng.uniform(-1, 1);  // every 10th: a corner
            double e1[3] = {d[0], d[1], d[2]}, e2[3] = {d[0], d[1], d[2]};
            e1[axis] *= 1 + 1e-5;
            e2[other] *= 1 + 1e-5;
            const double size = rng.log_uniform(range.lo, range.hi);
            Rng r1 = rng, r2 = rng;
            cb.add_random(r1, e1, size, 4);
            cb.add_random(r2, e2, size, 4);
            rng.uniform();
            // Lat-long seam (-z side, s = 0 / 1) at a random height.
            const double y = rng.uniform(-0.95, 0.95), r = std::sqrt(1 - y * y);
            const double l1[3] = {1e-5 * r, y, -r}, l2[3] = {-1e-5 * r, y, -r};
            Rng r3 = rng, r4 = rng;
            lb.add_random(r3, l1, size, 4);
            lb.add_random(r4, l2, size, 4);
            rng.uniform();
        }
        for (Filter f : kEnvFilters) {
            CAPTURE(std::string(filter_name(f)));
            CAPTURE(range.hi);
            double jump_cube = 0, jump_ll = 0;
            const std::vector<float> oc = env_lookup(cube, opt_of(f), cb);
            const std::vector<float> ol = env_lookup(ll, opt_of(f), lb);
            const size_t nc = cb.size(), nl = lb.size();
            for (size_t i = 0; i < nc; i += 2)
                for (int c = 0; c < 3; ++c) {
                    jump_cube =
                        std::max(jump_cube, double(std::fabs(oc[c * nc + i] - oc[c * nc + i + 1])));
                    jump_ll =
                        std::max(jump_ll, double(std::fabs(ol[c * nl + i] - ol[c * nl + i + 1])));
                }
            MESSAGE(std::string(filter_name(f))
                    << ", footprints " << range.lo << ".." << range.hi << " rad: cube edge jump "
                    << jump_cube << " (inner texel step " << step_cube << "), lat-long seam jump "
                    << jump_ll);
            // Measured ~7e-6 (the 1e-5 rad offset and float rounding) for every footprint;
            // the padding alone (before the blend) jumped by 0.05 steps for the small
            // footprints and by 1.3 to 3 steps for the large ones.
            CHECK(jump_cube < 1e-3 * step_cube);
            CHECK(jump_ll < 1e-3 * step_ll);
        }
    }
    // Around the pole every azimuth gives about the pole's value.
    for (double sign : {1.0, -1.0}) {
        DirBatch pb;
        for (int i = 0; i < 64; ++i) {
            const double a = 2 * kPi * i / 64, e = 1e-3;
            const double d[3] = {e * std::cos(a), sign, e * std::sin(a)};
            pb.add_random(rng, d, 0.02, 2);
        }
        const double pole[3] = {0, sign, 0};
        float expect[3];
        smooth_env(pole, expect);
        for (Filter f : kEnvFilters) {
            const std::vector<float> out = env_lookup(ll, opt_of(f), pb);
            CAPTURE(std::string(filter_name(f)));
            CAPTURE(sign);
            for (int c = 0; c < 3; ++c)
                for (size_t i = 0; i < pb.size(); ++i)
                    CHECK(out[c * pb.size() + i] == doctest::Approx(expect[c]).epsilon(0.02));
        }
    }
}

TEST_CASE("env map: lat-long and cube lookups of the same environment agree" *
          doctest::test_suite("isa")) {
    const EnvMap ll = latlong_of(256, 128, smooth_env);
    const EnvMap cube = cube_of(64, smooth_env);
    Rng rng(29);
    DirBatch b;
    for (int i = 0; i < 2000; ++i) {
        double d[3];
        random_direction(rng, d);
        b.add_random(rng, d, rng.log_uniform(1e-3, 0.2), 8);
    }
    for (Filter f : kEnvFilters) {
        CAPTURE(std::string(filter_name(f)));
        const std::vector<float> a = env_lookup(ll, opt_of(f), b),
                                 c = env_lookup(cube, opt_of(f), b);
        double se = 0, worst = 0;
        for (size_t i = 0; i < a.size(); ++i) {
            se += double(a[i] - c[i]) * (a[i] - c[i]);
            worst = std::max(worst, double(std::fabs(a[i] - c[i])));
        }
        const double rmse = std::sqrt(se / a.size());
        MESSAGE(std::string(filter_name(f))
                << ": lat-long vs cube RMSE " << rmse << ", max " << worst);
        CHECK(rmse < 0.01);
        // The isotropic filters blur the footprint's major axis in map space, which is
        // not the same region on the sphere for the two layouts (RMSE stays small).
        CHECK(worst < (f == Filter::Aniso || f == Filter::EWA ? 0.04 : 0.06));
    }
}

TEST_CASE("env map: cube lookups blend faces only near edges, equally on an edge") {
    int faces[3];
    double w[3];
    const double zero[3] = {0, 0, 0}, small[3] = {0, 1e-3, 0}, big[3] = {0, 0.2, 0};
    const double centre[3] = {0.1, 0.2, 1}, edge[3] = {1, 0.3, 1}, corner[3] = {-1, 1, 1};
    CHECK(env::cube_blend_faces(centre, big, big, faces, w) == 1);
    CHECK(faces[0] == 4);
    CHECK(env::cube_blend_faces(edge, zero, zero, faces, w) == 1);  // no footprint
    REQUIRE(env::cube_blend_faces(edge, small, zero, faces, w) == 2);
    CHECK(faces[0] == 4);  // the tie rule's face first
    CHECK(faces[1] == 0);
    CHECK(w[1] == w[0]);
    REQUIRE(env::cube_blend_faces(corner, big, big, faces, w) == 3);
    CHECK(faces[1] == 1);
    CHECK(faces[2] == 2);
    CHECK(w[1] == 1.0);
    // Just inside +z, beyond the blend margin of a small footprint: +z alone.
    const double inside[3] = {0.99, 0.3, 1};
    CHECK(env::cube_blend_faces(inside, small, small, faces, w) == 1);
    const double nan3[3] = {NAN, 0, 0};
    CHECK(env::cube_blend_faces(edge, nan3, small, faces, w) == 1);
}

TEST_CASE("env map: padded cube faces hold the face and its reprojected neighbours") {
    const EnvMap cube = cube_of(16, smooth_env);
    const int b = cube.cube_border();
    CHECK(b == 2);
    for (int f = 0; f < 6; ++f) {
        const ImageView p = cube.padded_face(f).level(0), face = cube.face(f).level(0);
        REQUIRE(p.width == 16 + 2 * b);
        for (int j = 0; j < p.height; ++j)
            for (int i = 0; i < p.width; ++i) {
                const bool inside = i >= b && i < 16 + b && j >= b && j < 16 + b;
                double d[3];
                cube_to_direction(f, (i - b + 0.5) / 16, (j - b + 0.5) / 16, d);
                float expect[3];
                smooth_env(d, expect);
                for (int c = 0; c < 3; ++c) {
                    if (inside)
                        CHECK(p.texel(i, j)[c] == face.texel(i - b, j - b)[c]);
                    else
                        CHECK(p.texel(i, j)[c] == doctest::Approx(expect[c]).epsilon(0.03));
                }
            }
    }
}

TEST_CASE("env map: conversions inside the library keep a smooth environment" *
          doctest::test_suite("isa")) {
    const EnvMap ll = latlong_of(128, 64, smooth_env);
    const TextureOpt o = opt_of(Filter::EWA);
    const EnvMap cube = ll.to_cube(32, o);
    CHECK(cube.layout() == EnvLayout::Cube);
    CHECK(cube.width() == 32);
    const EnvMap back = cube.to_latlong(128, 64, o);
    const EnvMap direct = cube_of(32, smooth_env);
    double worst = 0, worst_back = 0;
    for (int f = 0; f < 6; ++f) {
        const Image a = cube.face_image(f), b = direct.face_image(f);
        for (size_t i = 0; i < a.texels.size(); ++i)
            worst = std::max(worst, double(std::fabs(a.texels[i] - b.texels[i])));
    }
    const Image a = back.face_image(0), b = ll.face_image(0);
    for (size_t i = 0; i < a.texels.size(); ++i)
        worst_back = std::max(worst_back, double(std::fabs(a.texels[i] - b.texels[i])));
    MESSAGE("lat-long -> cube max error " << worst << ", -> lat-long " << worst_back);
    CHECK(worst < 0.05);
    CHECK(worst_back < 0.08);
    for (int c = 0; c < 3; ++c) {
        CHECK(cube.power(c) == doctest::Approx(ll.power(c)).epsilon(0.005));
        CHECK(back.power(c) == doctest::Approx(ll.power(c)).epsilon(0.005));
    }
    CHECK_THROWS_AS(ll.to_cube(0, o), Error);
    CHECK_THROWS_AS(ll.to_latlong(4, 0, o), Error);
}

// ---------------------------------------------------------------------------------------
// Files

TEST_CASE("env io: every cube layout writes and loads back the same faces") {
    // Distinct random faces (4 channels), so a swapped, flipped or rotated face shows.
    const std::array<Image, 6> faces = random_faces(8, 4, 100);
    EnvImage env;
    env.format = EnvFormat::HCross;
    env.map = EnvMap::from_cube(faces);
    const struct {
        EnvFormat fmt;
        const char* name;
        int w, h;
    } forms[] = {{EnvFormat::CubeFiles, "cube_%.exr", 8, 8},
                 {EnvFormat::HCross, "hcross.exr", 32, 24},
                 {EnvFormat::VCross, "vcross.exr", 24, 32},
                 {EnvFormat::HStrip, "hstrip.exr", 48, 8},
                 {EnvFormat::VStrip, "vstrip.exr", 8, 48}};
    for (const auto& form : forms) {
        CAPTURE(form.name);
        const std::string path = tmp_path(form.name);
        write_env(path, env, form.fmt);
        if (form.fmt != EnvFormat::CubeFiles) {
            const Image packed = load_image(path);
            CHECK(packed.width == form.w);
            CHECK(packed.height == form.h);
        }
        for (EnvFormat given : {EnvFormat::Auto, form.fmt}) {
            const EnvImage back = load_env(path, given);
            CHECK(back.format == form.fmt);
            REQUIRE(back.map.layout() == EnvLayout::Cube);
            for (int f = 0; f < 6; ++f) CHECK(back.map.face_image(f).texels == faces[f].texels);
            CHECK(load_envmap(path, given).width() == 8);
        }
    }
    // pack / unpack agree without files too, and the empty cells are black.
    const Image cross = pack_cube(env.map, EnvFormat::HCross);
    CHECK(cross.texel(0, 0)[0] == 0.0f);
    CHECK(cross.texel(31, 23)[3] == 0.0f);
    const std::array<Image, 6> un = unpack_cube(cross, EnvFormat::HCross, "x");
    for (int f = 0; f < 6; ++f) CHECK(un[f].texels == faces[f].texels);
}

TEST_CASE("env io: cross layouts put cube-edge neighbours next to each other") {
    // Every pair of adjacent pixels of a cross that both hold a face must be about one
    // texel apart on the sphere (a swapped or wrongly turned face puts far directions
    // side by side).
    const int n = 8;
    for (EnvFormat fmt : {EnvFormat::HCross, EnvFormat::VCross}) {
        CAPTURE(env_format_name(fmt));
        std::array<Image, 6> faces;
        for (int f = 0; f < 6; ++f) {
            faces[f] = Image(n, n, 4);
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    double d[3];
                    cube_to_direction(f, (i + 0.5) / n, (j + 0.5) / n, d);
                    float* t = faces[f].texel(i, j);
                    t[0] = float(d[0]), t[1] = float(d[1]), t[2] = float(d[2]), t[3] = 1;
                }
        }
        const Image img = pack_cube(EnvMap::from_cube(faces), fmt);
        int pairs = 0;
        for (int j = 0; j < img.height; ++j)
            for (int i = 0; i < img.width; ++i)
                for (int k = 0; k < 2; ++k) {
                    const int i2 = i + (k == 0), j2 = j + (k == 1);
                    if (i2 >= img.width || j2 >= img.height) continue;
                    const float* a = img.texel(i, j);
                    const float* b = img.texel(i2, j2);
                    if (a[3] == 0 || b[3] == 0) continue;
                    const double da[3] = {a[0], a[1], a[2]}, db[3] = {b[0], b[1], b[2]};
                    CHECK(angle_between(da, db) < 1.6 * (kPi / 2) / n);
                    ++pairs;
                }
        CHECK(pairs == 6 * 2 * n * (n - 1) + 5 * n);  // inside the faces + the 5 cross edges
    }
}

TEST_CASE("env io: bad files and sizes give errors naming the file and the problem") {
    const std::string missing = tmp_path("no_such_env.exr");
    CHECK_THROWS_WITH_AS(load_env(missing), doctest::Contains("no_such_env.exr"), Error);
    const std::string square = tmp_path("square_env.exr");
    write_image(square, random_image(16, 16, 3, 1));
    CHECK_THROWS_WITH_AS(load_env(square), doctest::Contains("square"), Error);
    CHECK(load_env(square, EnvFormat::LatLong).map.width() == 16);
    CHECK(load_env(square, EnvFormat::MirrorBall).disc.width() == 16);
    const std::string odd = tmp_path("odd_cross.exr");
    write_image(odd, random_image(33, 24, 3, 2));
    CHECK_THROWS_WITH_AS(load_env(odd, EnvFormat::HCross), doctest::Contains("33x24"), Error);
    CHECK_THROWS_WITH_AS(load_env(odd, EnvFormat::HCross), doctest::Contains("odd_cross.exr"),
                         Error);
    CHECK_THROWS_AS(load_env(odd, EnvFormat::Angular), Error);  // not square
    CHECK(load_env(odd).format == EnvFormat::LatLong);          // any other aspect: lat-long
    // Six files: one missing, one of another size.
    const std::array<Image, 6> faces = random_faces(4, 3, 10);
    EnvImage env;
    env.format = EnvFormat::CubeFiles;
    env.map = EnvMap::from_cube(faces);
    const std::string pattern = tmp_path("bad_%.exr");
    write_env(pattern, env);
    write_image(tmp_path("bad_ny.exr"), random_image(8, 8, 3, 3));
    CHECK_THROWS_WITH_AS(load_env(pattern), doctest::Contains("bad_ny.exr"), Error);
    std::remove(tmp_path("bad_pz.exr").c_str());
    write_image(tmp_path("bad_ny.exr"), random_image(4, 4, 3, 3));
    CHECK_THROWS_WITH_AS(load_env(pattern), doctest::Contains("bad_pz.exr"), Error);
    write_image(tmp_path("bad_pz.exr"), random_image(4, 2, 3, 3));
    CHECK_THROWS_WITH_AS(load_env(pattern), doctest::Contains("square"), Error);
    CHECK_THROWS_WITH_AS(load_env(tmp_path("nopattern.exr"), EnvFormat::CubeFiles),
                         doctest::Contains("'%'"), Error);
    // Writing a layout the map is not in, and unknown names.
    EnvImage ll;
    ll.map = EnvMap::from_latlong(random_image(8, 4, 3, 4));
    CHECK_THROWS_AS(write_env(tmp_path("x.exr"), ll, EnvFormat::HCross), Error);
    CHECK_THROWS_WITH_AS(parse_env_format("octahedral"), doctest::Contains("octahedral"), Error);
    CHECK(parse_env_format("vstrip") == EnvFormat::VStrip);
}

TEST_CASE("env map: huge, infinite and NaN differentials stay inside the map's range" *
          doctest::test_suite("isa")) {
    const EnvMap maps[] = {latlong_of(64, 32, smooth_env), cube_of(16, smooth_env)};
    Rng rng(31);
    DirBatch b;
    const double bad[] = {INFINITY, -INFINITY, NAN, 1e30, -1e30, 1e-30, 0};
    for (int i = 0; i < 300; ++i) {
        double d[3], dx[3], dy[3];
        random_direction(rng, d);
        if (i % 50 == 0) d[0] = 0, d[1] = 1, d[2] = 0;  // on the pole axis
        for (int k = 0; k < 3; ++k) {
            dx[k] = bad[size_t(rng.uniform() * 7)];
            dy[k] = rng.uniform() < 0.5 ? bad[size_t(rng.uniform() * 7)] : rng.uniform(-0.1, 0.1);
        }
        b.add(d, dx, dy);
    }
    for (const EnvMap& m : maps) {
        float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
        for (int f = 0; f < m.nfaces(); ++f) {
            const Image im = m.face_image(f);
            for (size_t i = 0; i < im.texels.size(); ++i) {
                lo[i % 3] = std::min(lo[i % 3], im.texels[i]);
                hi[i % 3] = std::max(hi[i % 3], im.texels[i]);
            }
        }
        for (Filter f : kEnvFilters) {
            CAPTURE(std::string(env_layout_name(m.layout())));
            CAPTURE(std::string(filter_name(f)));
            const std::vector<float> out = env_lookup(m, opt_of(f), b);
            for (int c = 0; c < 3; ++c)
                for (size_t i = 0; i < b.size(); ++i) {
                    const float v = out[c * b.size() + i];
                    REQUIRE(std::isfinite(v));
                    CHECK(v >= lo[c] - 1e-4f);
                    CHECK(v <= hi[c] + 1e-4f);
                }
        }
    }
}

TEST_CASE("env map: cube lookups from several threads at once build the padding once" *
          doctest::test_suite("isa")) {
    const EnvMap cube = cube_of(16, smooth_env);
    Rng rng(37);
    DirBatch b;
    b.add_random_directions(rng, 500, 0.05, 4);
    // Ewa and bilinear at once: the padded faces, and the stacked faces of the layered call.
    std::vector<float> out[4];
    std::vector<std::thread> threads;
    for (int k = 0; k < 4; ++k)
        threads.emplace_back([&cube, &b, &out, k] {
            out[k] = env_lookup(cube, opt_of(k % 2 ? Filter::Bilinear : Filter::EWA), b);
        });
    for (auto& t : threads) t.join();
    CHECK(out[2] == out[0]);
    CHECK(out[3] == out[1]);
    CHECK(out[1] == env_lookup(cube, opt_of(Filter::Bilinear), b));
    // A copy shares the (immutable) padded faces and gives the same results.
    const EnvMap copy = cube;
    CHECK(&copy.padded_face(3) == &cube.padded_face(3));
    CHECK(env_lookup(copy, opt_of(Filter::EWA), b) == out[0]);
    CHECK_THROWS_AS(EnvMap().padded_face(0), Error);
    CHECK_THROWS_AS(cube.padded_face(6), Error);
}

namespace {

// Hard direction requests for the mapping kernels: random unit directions, and random
// directions at scales from 1e-30 to 1e30, with footprints from 1e-8 to 1 radian, the poles and
// next to them, cube edges and corners (both signs, +-0), denormal, huge, zero, NaN and Inf
// directions, and zero, NaN, Inf and 1e30 differentials.
DirBatch hard_direction_requests() {
    DirBatch b;
    Rng rng(71);
    // 2048 of unit length first (whole blocks that need no scaling), then 3000 of any scale.
    for (int i = 0; i < 2048; ++i) {
        double d[3];
        random_direction(rng, d);
        b.add_random(rng, d, rng.log_uniform(1e-8, 1.0), 8);
    }
    for (int i = 0; i < 3000; ++i) {
        double d[3];
        random_direction(rng, d);
        const double scale = i % 3 == 0 ? rng.log_uniform(1e-30, 1e30) : 1.0;
        b.add_random(rng, d, rng.log_uniform(1e-8, 1.0), 8);
        for (int k = 0; k < 9; ++k) b.v[k].back() *= float(scale);
    }
    const float edge[] = {0.0f,   -0.0f,  1.0f,  -1.0f,   0.5f, 1e-7f,    -1e-7f,
                          1e-30f, 1e-45f, 1e30f, FLT_MAX, NAN,  INFINITY, 0.99999994f};
    const double bad[] = {0, 1e-3, -2e-2, NAN, INFINITY, -INFINITY, 1e30};
    size_t q = 0;
    for (float x : edge)
        for (float y : edge)
            for (float z : edge) {
                const double d[3] = {x, y, z};
                double dx[3], dy[3];
                for (int k = 0; k < 3; ++k)
                    dx[k] = bad[(q + k) % 7], dy[k] = bad[(q * 3 + 2 * k + 1) % 7] * 0.5;
                ++q;
                b.add(d, dx, dy);
            }
    return b;
}

// |a - b| <= tol, or both NaN, or both beyond 1e15 with one sign (a footprint of 1e15 map
// widths: the kernels clamp finite differentials at 2^60 |d|, the double reference does not);
// exactly equal where the differential is not finite.
bool close(double a, double b, double tol) {
    if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
    if (!std::isfinite(tol)) tol = 0;  // a NaN or Inf differential: the same value
    if (std::fabs(a) >= 1e15 || std::fabs(b) >= 1e15)
        return std::fabs(a) >= 1e15 && std::fabs(b) >= 1e15 && (a > 0) == (b > 0);
    return std::fabs(a - b) <= tol;
}

// |v| over the finite components (a derivative that is finite did not take the others).
double norm3(const double* v) {
    double s = 0;
    for (int k = 0; k < 3; ++k)
        if (std::isfinite(v[k])) s += v[k] * v[k];
    return std::sqrt(s);
}

// Request i as doubles, with the kernels' one documented simplification: the direction
// is scaled to a largest component in [1, 2) in float, where a component 2^126 or more
// below the largest rounds as a denormal (and one that would flush to 0 keeps the smallest
// denormal of its sign).
void fetch_flushed(const DirBatch& b, size_t i, double d[3], double dx[3], double dy[3]) {
    double mx = 0;
    for (int q = 0; q < 3; ++q) {
        d[q] = b.v[q][i], dx[q] = b.v[3 + q][i], dy[q] = b.v[6 + q][i];
        if (std::isfinite(d[q])) mx = std::max(mx, std::fabs(d[q]));
    }
    if (!(mx > 0) || !valid_direction(d[0], d[1], d[2])) return;
    const int ed = -std::ilogb(mx);
    for (int q = 0; q < 3; ++q) {
        double v = double(float(std::ldexp(d[q], ed)));
        if (v == 0 && d[q] != 0) v = std::copysign(0x1.0p-149, d[q]);
        d[q] = std::ldexp(v, -ed);
    }
}

}  // namespace

TEST_CASE("env map: the mapping kernels match the scalar mapping on hard directions") {
    // Stated tolerances (float against the double reference): s and t within 4e-7 (s modulo
    // 1 across the seam); a derivative within 4e-6 of its scale, |differential| / (2 pi rho)
    // (times sin theta for the isotropic filters) for ds and 2 |differential| / (pi |d|) for
    // dt and the cube's; cube weights within 2e-6 (a face whose weight is below that may be
    // in one and not the other: u ~ 0 at the blend margin's end), the cube's face coordinates
    // within 4e-7 and its faces identical. Ties: directions within a factor 2 of the pole
    // axis test (rho = 1e-9 |d|) are skipped.
    const DirBatch b = hard_direction_requests();
    const EnvRequests req = b.requests();
    const size_t n = req.n;
    const float scale = 0.8f, off = 0.1f;
    size_t checked = 0;
    for (Isa isa : supported_isas()) {
        const detail::EnvKernels* k = detail::env_kernels_for(isa);
        if (!k) continue;
        for (bool iso : {false, true}) {
            std::vector<float> c(6 * n);
            float* const out[6] = {&c[0], &c[n], &c[2 * n], &c[3 * n], &c[4 * n], &c[5 * n]};
            k->latlong_coords(req, iso, out, 0, n);
            size_t bad_st = 0, bad_d = 0;
            for (size_t i = 0; i < n; ++i) {
                double d[3], dx[3], dy[3];
                fetch_flushed(b, i, d, dx, dy);
                if (!valid_direction(d[0], d[1], d[2])) {
                    bad_st += !(std::isnan(out[0][i]) && std::isnan(out[1][i]));
                    continue;
                }
                const double len = norm3(d), rho = std::hypot(d[0], d[2]);
                if (rho > 0.5e-9 * len && rho < 2e-9 * len) continue;
                const env::MapCoord r = env::latlong_footprint(d, dx, dy, iso);
                // The kernels' s takes the direction as given (atan2 needs no scaling).
                const double given[3] = {b.v[0][i], b.v[1][i], b.v[2][i]};
                const env::MapCoord rs = env::latlong_footprint(given, dx, dy, iso);
                const double ds_s = std::fabs(double(out[0][i]) - rs.s);
                bad_st += !(std::min(ds_s, 1 - ds_s) <= 4e-7 && close(out[1][i], r.t, 4e-7));
                const double metric = iso ? rho / len : 1.0;
                const double js = rho > 2e-9 * len ? metric / (2 * kPi * rho) : 0.0,
                             jt = 2 / (kPi * len);
                const double want[4] = {r.dsdx, r.dtdx, r.dsdy, r.dtdy};
                for (int q = 0; q < 4; ++q) {
                    const double* v = q < 2 ? dx : dy;
                    const double tol = 4e-6 * norm3(v) * (q % 2 ? jt : js) + 1e-30;
                    bad_d += !close(out[2 + q][i], want[q], tol);
                }
                ++checked;
            }
            INFO(isa_name(isa) << (iso ? " isotropic" : "") << ": " << bad_st << " s/t and "
                               << bad_d << " derivatives off");
            CHECK(bad_st == 0);
            CHECK(bad_d == 0);
        }
        std::vector<int32_t> face(3 * n);
        std::vector<float> w(3 * n), c(18 * n);
        detail::CubeSlots slots{face.data(), w.data(), {}, n};
        for (int q = 0; q < 6; ++q) slots.c[q] = &c[q * 3 * n];
        k->cube_slots(req, scale, off, slots, 0, n);
        size_t bad_face = 0, bad_w = 0, bad_c = 0;
        for (size_t i = 0; i < n; ++i) {
            double d[3], dx[3], dy[3];
            fetch_flushed(b, i, d, dx, dy);
            if (!valid_direction(d[0], d[1], d[2])) {
                bad_face += face[i] != detail::EnvKernels::kNoFace;
                continue;
            }
            int rf[3];
            double rw[3];
            const int count = env::cube_blend_faces(d, dx, dy, rf, rw);
            const double sum = rw[0] + (count > 1 ? rw[1] : 0) + (count > 2 ? rw[2] : 0);
            bad_face += face[i] != rf[0];
            double ref_w[6] = {0, 0, 0, 0, 0, 0}, got_w[6] = {0, 0, 0, 0, 0, 0};
            for (int s = 0; s < count; ++s) ref_w[rf[s]] = count == 1 ? 1.0 : rw[s] / sum;
            for (int s = 0; s < 3; ++s) {
                const size_t slot = size_t(s) * n + i;
                if (face[slot] == detail::EnvKernels::kNoFace) continue;
                got_w[face[slot]] = w[slot];
                // The slot's footprint against the reference's on the same face.
                env::MapCoord r;
                env::cube_footprint_on(face[slot], d, dx, dy, r);
                const double want[6] = {r.s * scale + off, r.t * scale + off, r.dsdx * scale,
                                        r.dtdx * scale,    r.dsdy * scale,    r.dtdy * scale};
                const double jd = 2 / norm3(d) * scale * 4e-6;
                for (int q = 0; q < 6; ++q) {
                    const double tol = q < 2 ? 4e-7 : jd * norm3(q < 4 ? dx : dy) + 1e-30;
                    bad_c += !close(c[q * 3 * n + slot], want[q], tol);
                }
            }
            for (int f = 0; f < 6; ++f) bad_w += !(std::fabs(got_w[f] - ref_w[f]) <= 2e-6);
            ++checked;
        }
        INFO(isa_name(isa) << " cube: " << bad_face << " faces, " << bad_w << " weights, " << bad_c
                           << " footprints off");
        CHECK(bad_face == 0);
        CHECK(bad_w == 0);
        CHECK(bad_c == 0);
    }
    if (supported_isas().size() > 1) CHECK(checked > 5000);
}

TEST_CASE("env map: a batch of several chunks equals its requests looked up in small batches") {
    // A lookup runs in chunks of 8192 requests and puts each chunk's results at their place
    // in the batch (channel c of request i at c n + i): a 20,011-request batch (two whole
    // chunks and a part) gives, on every ISA and with 1 and 2 threads, the bits of the same
    // requests looked up 1,000 at a time.
    Rng rng(23);
    DirBatch b;
    b.add_random_directions(rng, 20011, 0.02, 4.0);
    const size_t n = b.size(), part = 1000;
    const EnvMap maps[] = {latlong_of(64, 32, smooth_env), cube_of(16, smooth_env)};
    for (const EnvMap& m : maps)
        for (Filter f : {Filter::Bilinear, Filter::EWA})
            for (Isa isa : supported_isas())
                for (int threads : {1, 2}) {
                    const SampleConfig config{threads, isa};
                    std::vector<float> whole(3 * n), parts(3 * n), tmp(3 * part);
                    m.lookup(opt_of(f), b.requests(), 3, whole.data(), config);
                    for (size_t c0 = 0; c0 < n; c0 += part) {
                        const size_t k = std::min(part, n - c0);
                        EnvRequests r = b.requests();
                        for (int a = 0; a < 3; ++a) r.dir[a] += c0, r.ddx[a] += c0, r.ddy[a] += c0;
                        r.n = k;
                        m.lookup(opt_of(f), r, 3, tmp.data(), config);
                        for (int c = 0; c < 3; ++c)
                            std::copy_n(tmp.data() + c * k, k, parts.data() + c * n + c0);
                    }
                    size_t off = 0;
                    for (size_t i = 0; i < whole.size(); ++i)
                        off += std::memcmp(&whole[i], &parts[i], sizeof(float)) != 0;
                    INFO(env_layout_name(m.layout())
                         << " " << filter_name(f) << " " << isa_name(isa) << " " << threads
                         << " threads: " << off << " differ");
                    CHECK(off == 0);
                }
}

TEST_CASE("env map: lookups on every ISA match the scalar path on hard directions") {
    // The whole lookup (mapping, then the texture kernels) against the scalar reference of
    // both, on smooth maps: the mapping's float rounding moves a lookup by under 1e-6 texel
    // and its level of detail by under 1e-5, which on these maps changes no result by more
    // than 2e-4; invalid directions give the fill on every path, and NaN where the scalar
    // path gives NaN.
    const DirBatch b = hard_direction_requests();
    DirBatch no_diff;  // null differential arrays: bilinear on level 0
    for (int k = 0; k < 3; ++k) no_diff.v[k] = b.v[k];
    EnvRequests plain = no_diff.view();
    for (int k = 0; k < 3; ++k) plain.ddx[k] = plain.ddy[k] = nullptr;
    const EnvMap maps[] = {latlong_of(64, 32, smooth_env), cube_of(16, smooth_env)};
    for (const EnvMap& m : maps)
        for (Filter f : kEnvFilters)
            for (const EnvRequests& r : {b.requests(), plain}) {
                TextureOpt o = opt_of(f);
                o.fill = 0.25f;
                std::vector<float> ref(3 * r.n), out(3 * r.n);
                m.lookup(o, r, 3, ref.data(), SampleConfig{1, Isa::Scalar});
                for (Isa isa : supported_isas()) {
                    if (isa == Isa::Scalar) continue;
                    m.lookup(o, r, 3, out.data(), SampleConfig{1, isa});
                    size_t off = 0;
                    double worst = 0;
                    for (size_t i = 0; i < out.size(); ++i) {
                        const double e = std::fabs(double(out[i]) - ref[i]);
                        if (std::isnan(ref[i]) || std::isnan(out[i]))
                            off += !(std::isnan(ref[i]) && std::isnan(out[i]));
                        else
                            off += !(e <= 2e-4), worst = std::max(worst, e);
                    }
                    INFO(env_layout_name(m.layout())
                         << " " << filter_name(f) << " " << isa_name(isa)
                         << (r.ddx[0] ? "" : " (no differentials)") << ": worst " << worst << ", "
                         << off << " off");
                    CHECK(off == 0);
                }
            }
}

TEST_CASE("env map: cube lookups are their slots sampled face by face, summed in face order") {
    // The cube lookup runs bilinear and trilinear as one layered call over the stacked padded
    // faces (primary slots, then the blended ones) and the other filters grouped by face. Both
    // must give, on every SIMD ISA, each request's slots sampled on their own padded face and
    // summed in face order from zero, bit for bit, and the fill for invalid directions (a fill
    // of -0 on a channel past the map's: +0, as 0 + -0). White-noise faces of odd sizes, RGB
    // and RGBA (the paired fetches), fewer and more channels out than the map's, random
    // rotated footprints (many near edges and corners: blended), hard directions, two chunks
    // of the lookup, run on two threads (the expected on one).
    const EnvMap maps[] = {EnvMap::from_cube(random_faces(37, 3, 51)),
                           EnvMap::from_cube(random_faces(29, 4, 53))};
    Rng rng(52);
    DirBatch b = hard_direction_requests();
    b.add_random_directions(rng, 12000, 0.03, 6.0);
    const EnvRequests req = b.requests();
    const size_t n = req.n;
    for (const EnvMap& m : maps) {
        const int fn = m.width(), border = m.cube_border();
        const double scale = double(fn) / (fn + 2 * border),
                     off = double(border) / (fn + 2 * border);
        for (Isa isa : supported_isas()) {
            const detail::EnvKernels* k = detail::env_kernels_for(isa);
            if (!k) continue;
            std::vector<int32_t> face(3 * n);
            std::vector<float> w(3 * n), c(18 * n);
            detail::CubeSlots slots{face.data(), w.data(), {}, n};
            for (int q = 0; q < 6; ++q) slots.c[q] = &c[q * 3 * n];
            k->cube_slots(req, float(scale), float(off), slots, 0, n);
            size_t blended = 0;
            for (size_t j = n; j < 3 * n; ++j) blended += face[j] != detail::EnvKernels::kNoFace;
            CHECK(blended > 100);
            for (Filter f : kEnvFilters)
                for (int nc : {m.nchannels() - 1, m.nchannels() + 1}) {
                    INFO(isa_name(isa) << " " << filter_name(f) << " " << m.nchannels() << " -> "
                                       << nc << " channels");
                    TextureOpt opt = opt_of(f);
                    opt.fill = -0.0f;
                    TextureOpt face_opt = opt;
                    face_opt.swrap = face_opt.twrap = Wrap::Clamp;
                    const SampleConfig one{1, isa};
                    // Every slot of face g sampled alone on that padded face.
                    std::vector<float> slot_r(size_t(nc) * 3 * n, 0.0f);
                    for (int g = 0; g < 6; ++g) {
                        std::vector<size_t> at;
                        for (size_t j = 0; j < 3 * n; ++j)
                            if (face[j] == g) at.push_back(j);
                        std::vector<float> in[6], out(size_t(nc) * at.size());
                        for (int q = 0; q < 6; ++q)
                            for (size_t j : at) in[q].push_back(slots.c[q][j]);
                        sample(m.padded_face(g), face_opt,
                               {in[0].data(), in[1].data(), in[2].data(), in[3].data(),
                                in[4].data(), in[5].data(), at.size()},
                               nc, out.data(), one);
                        for (size_t e = 0; e < at.size(); ++e)
                            for (int ch = 0; ch < nc; ++ch)
                                slot_r[ch * 3 * n + at[e]] = out[ch * at.size() + e];
                    }
                    std::vector<float> got(size_t(nc) * n);
                    m.lookup(opt, req, nc, got.data(), SampleConfig{2, isa});
                    size_t differ = 0;
                    for (size_t i = 0; i < n; ++i)
                        for (int ch = 0; ch < nc; ++ch) {
                            float want = opt.fill;
                            if (face[i] != detail::EnvKernels::kNoFace) {
                                want = 0.0f;
                                for (int g = 0; g < 6; ++g)
                                    for (int s = 0; s < 3; ++s)
                                        if (face[s * n + i] == g)
                                            want += w[s * n + i] * slot_r[ch * 3 * n + s * n + i];
                            }
                            differ += std::memcmp(&got[ch * n + i], &want, sizeof(float)) != 0;
                        }
                    INFO(differ << " differ");
                    CHECK(differ == 0);
                }
        }
    }
}
