// The direction convention (direction.h): round trips, the face table, the tie rule and
// the solid angles.
#include "batchtex/direction.h"

#include <cmath>

#include <doctest/doctest.h>

#include "batchtex/envmap.h"

#include "test_util.h"

using namespace batchtex;

TEST_CASE("direction: lat-long landmarks of the convention") {
    double d[3];
    latlong_to_direction(0.5, 0.5, d);  // image centre: +z
    CHECK(d[2] == doctest::Approx(1));
    latlong_to_direction(0.25, 0.5, d);  // +x
    CHECK(d[0] == doctest::Approx(1));
    latlong_to_direction(0.75, 0.5, d);  // -x
    CHECK(d[0] == doctest::Approx(-1));
    latlong_to_direction(0.0, 0.5, d);  // the seam: -z
    CHECK(d[2] == doctest::Approx(-1));
    latlong_to_direction(0.3, 0.0, d);  // top row: +y
    CHECK(d[1] == doctest::Approx(1));
}

TEST_CASE("direction: lat-long round trip") {
    test::Rng rng(7);
    for (int i = 0; i < 10000; ++i) {
        const double s = rng.uniform(), t = rng.uniform(1e-6, 1 - 1e-6);
        double d[3], s2, t2;
        latlong_to_direction(s, t, d);
        direction_to_latlong(d[0], d[1], d[2], s2, t2);
        CHECK(s2 >= 0);
        CHECK(s2 < 1);
        // Azimuth is undefined at the poles, so compare directions near them.
        const double ds = std::fabs(s2 - s);
        CHECK(std::min(ds, 1 - ds) * std::sin(kPi * t) < 1e-12);
        CHECK(t2 == doctest::Approx(t).epsilon(1e-12));
    }
    float s, t;
    direction_to_latlong(-1e-30f, 0.0f, -1.0f, s, t);  // just left of the seam
    CHECK(s >= 0.0f);
    CHECK(s < 1.0f);
}

TEST_CASE("direction: cube face table and round trip") {
    // Each face's centre is its axis.
    const double axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (int f = 0; f < 6; ++f) {
        double d[3];
        cube_to_direction(f, 0.5, 0.5, d);
        for (int k = 0; k < 3; ++k) CHECK(d[k] == axes[f][k]);
        double s, t;
        CHECK(direction_to_cube(axes[f][0], axes[f][1], axes[f][2], s, t) == f);
        CHECK(s == 0.5);
        CHECK(t == 0.5);
    }
    // +z face: s grows with x, t grows with -y (t = 0 at the top), as GL specifies.
    double d[3];
    cube_to_direction(4, 1.0, 0.0, d);
    CHECK(d[0] == 1);
    CHECK(d[1] == 1);
    test::Rng rng(3);
    for (int i = 0; i < 10000; ++i) {
        const int f = int(rng.uniform() * 6);
        const double s = rng.uniform(0.001, 0.999), t = rng.uniform(0.001, 0.999);
        cube_to_direction(f, s, t, d);
        double s2, t2;
        CHECK(direction_to_cube(d[0] * 3, d[1] * 3, d[2] * 3, s2, t2) == f);
        CHECK(s2 == doctest::Approx(s).epsilon(1e-12));
        CHECK(t2 == doctest::Approx(t).epsilon(1e-12));
    }
}

TEST_CASE("direction: cube ties go z over y over x, zero components count as positive") {
    CHECK(cube_face(1.0, 1.0, 1.0) == 4);
    CHECK(cube_face(-1.0, -1.0, -1.0) == 5);
    CHECK(cube_face(1.0, -1.0, 0.5) == 3);
    CHECK(cube_face(-1.0, 1.0, 0.0) == 2);
    CHECK(cube_face(-1.0, 0.5, 0.0) == 1);
    CHECK(cube_face(0.0, 0.0, -0.0) == 4);
    CHECK(cube_face(0.0f, -0.0f, 0.0f) == 4);
    // An exact edge maps to a face coordinate of exactly 0 or 1 on the winning face.
    double s, t;
    CHECK(direction_to_cube(1.0, 1.0, 0.0, s, t) == 2);
    CHECK(s == 1.0);
    CHECK(t == 0.5);
}

TEST_CASE("direction: cross layout neighbours meet across cube edges") {
    // Right edge of +z meets the left edge of +x; top edge of +z meets the bottom of +y;
    // right edge of +x meets the left edge of -z; right edge of -z meets the left of -x.
    const struct {
        int a;
        double sa, ta;
        int b;
        double sb, tb;
    } edges[] = {{4, 1, 0.3, 0, 0, 0.3}, {4, 0.3, 0, 2, 0.3, 1}, {0, 1, 0.3, 5, 0, 0.3},
                 {5, 1, 0.3, 1, 0, 0.3}, {1, 1, 0.3, 4, 0, 0.3}, {4, 0.3, 1, 3, 0.3, 0}};
    for (const auto& e : edges) {
        double da[3], db[3];
        cube_to_direction(e.a, e.sa, e.ta, da);
        cube_to_direction(e.b, e.sb, e.tb, db);
        for (int k = 0; k < 3; ++k) CHECK(da[k] == doctest::Approx(db[k]));
    }
}

TEST_CASE("direction: pixel solid angles sum to 4 pi") {
    for (auto [w, h] : {std::pair{1, 1}, {3, 2}, {7, 1}, {1, 9}, {2048, 1024}}) {
        double sum = 0;
        for (int y = 0; y < h; ++y) sum += w * latlong_pixel_solid_angle(y, w, h);
        CHECK(sum == doctest::Approx(4 * kPi).epsilon(1e-12));
    }
    for (int n : {1, 2, 5, 64}) {
        double sum = 0;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const double a = cube_texel_solid_angle(i, j, n);
                CHECK(a > 0);
                sum += a;
            }
        CHECK(6 * sum == doctest::Approx(4 * kPi).epsilon(1e-12));
    }
}

TEST_CASE("envmap: construction checks the faces") {
    std::array<Image, 6> faces;
    for (auto& f : faces) f = Image(4, 4, 3);
    CHECK(EnvMap::from_cube(faces).nfaces() == 6);
    faces[3] = Image(4, 2, 3);
    CHECK_THROWS_WITH_AS(EnvMap::from_cube(faces), doctest::Contains("face -y is 4x2"), Error);
    faces[3] = Image(8, 8, 3);
    CHECK_THROWS_AS(EnvMap::from_cube(faces), Error);
    CHECK_THROWS_AS(EnvMap::from_latlong(Image()), Error);
    CHECK(EnvMap::from_latlong(Image(8, 4, 3)).layout() == EnvLayout::LatLong);
}
