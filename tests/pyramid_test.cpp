#include <doctest/doctest.h>

#include "test_util.h"

using namespace batchtex;

namespace {
std::vector<double> image_mean(const Image& img) {
    std::vector<double> m(img.nchannels, 0.0);
    for (size_t i = 0; i < img.texels.size(); ++i) m[i % img.nchannels] += img.texels[i];
    for (double& v : m) v /= double(img.width) * img.height;
    return m;
}
}  // namespace

TEST_CASE("pyramid: levels keep their real sizes, rounding down, to 1x1") {
    const MipPyramid p(test::random_image(300, 200, 3, 1));
    const int expect[][2] = {{300, 200}, {150, 100}, {75, 50}, {37, 25}, {18, 12},
                             {9, 6},     {4, 3},     {2, 1},   {1, 1}};
    REQUIRE(p.nlevels() == 9);
    for (int l = 0; l < 9; ++l) {
        CHECK(p.width(l) == expect[l][0]);
        CHECK(p.height(l) == expect[l][1]);
    }
    const MipPyramid tall(test::random_image(1, 37, 1, 2));
    REQUIRE(tall.nlevels() == 6);  // 37 18 9 4 2 1
    CHECK(tall.width(5) == 1);
    CHECK(tall.height(5) == 1);
    CHECK(MipPyramid(test::random_image(1, 1, 4, 3)).nlevels() == 1);
}

TEST_CASE("pyramid: every level's mean equals the base mean (odd and even sizes)") {
    for (const auto& wh : {std::pair{300, 200}, {75, 37}, {257, 3}, {1, 99}, {64, 64}, {5, 7}}) {
        const int w = wh.first, h = wh.second;  // CAPTURE cannot take a structured binding
        CAPTURE(w);
        CAPTURE(h);
        const MipPyramid p(test::random_image(w, h, 4, uint64_t(w) * 1000 + h));
        const std::vector<double> base = image_mean(p.level(0));
        for (int l = 1; l < p.nlevels(); ++l) {
            const std::vector<double> m = image_mean(p.level(l));
            for (int c = 0; c < 4; ++c) CHECK(m[c] == doctest::Approx(base[c]).epsilon(1e-6));
        }
        const std::vector<double> pm = p.mean();
        for (int c = 0; c < 4; ++c) CHECK(pm[c] == doctest::Approx(base[c]).epsilon(1e-12));
    }
}

TEST_CASE("pyramid: even sizes are an exact 2x2 box, odd sizes weight by overlap") {
    Image img(4, 2, 1);
    img.texels = {1, 2, 3, 4, 5, 6, 7, 8};
    Image next = build_next_level(img);
    REQUIRE(next.width == 2);
    REQUIRE(next.height == 1);
    CHECK(next.texels[0] == doctest::Approx((1 + 2 + 5 + 6) / 4.0));
    CHECK(next.texels[1] == doctest::Approx((3 + 4 + 7 + 8) / 4.0));
    // 3 -> 1: the whole row; 5 -> 2: weights (1, 1, 0.5) / 2.5 and (0.5, 1, 1) / 2.5.
    Image row(5, 1, 1);
    row.texels = {10, 20, 30, 40, 50};
    next = build_next_level(row);
    REQUIRE(next.width == 2);
    CHECK(next.texels[0] == doctest::Approx((10 + 20 + 0.5 * 30) / 2.5));
    CHECK(next.texels[1] == doctest::Approx((0.5 * 30 + 40 + 50) / 2.5));
}

TEST_CASE("pyramid: from_levels keeps given levels, completes the chain, rejects bad sizes") {
    std::vector<Image> levels = {test::random_image(8, 4, 2, 1), test::random_image(4, 2, 2, 2)};
    const Image given1 = levels[1];
    const MipPyramid p = MipPyramid::from_levels(levels);
    REQUIRE(p.nlevels() == 4);  // 8x4 4x2 2x1 1x1
    CHECK(Image(p.level(1)).texels == given1.texels);
    CHECK(p.width(3) == 1);
    CHECK_THROWS_AS(
        MipPyramid::from_levels({test::random_image(8, 4, 1, 1), test::random_image(3, 2, 1, 2)}),
        Error);
    CHECK_THROWS_AS(
        MipPyramid::from_levels({test::random_image(8, 4, 1, 1), test::random_image(4, 2, 3, 2)}),
        Error);
    CHECK_THROWS_AS(MipPyramid(Image(0, 4, 1)), Error);
    CHECK_THROWS_AS(MipPyramid(Image(2, 2, 5)), Error);
}
