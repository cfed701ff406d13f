// The hard-input table: one row per hard input, each with its one documented result and a
// bound on its cost. It is the test data (tests/hard_input_test.cpp runs every row on every
// filter, wrap mode, ISA and the scalar path), the doc (tests/hard_inputs.md is generated
// from it, and a test fails when the page is out of date) and the benchmark's workload
// (bench/bench_sample.cpp, hard/ cases, one per row). Header-only, no test framework.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"

#include "base/rng.h"

namespace batchtex::hard {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kDenorm = 1e-40f;  // a subnormal float
constexpr float kFill = -1.0f;     // TextureOpt::fill in every row: no texel is negative

/// The textures the rows run on (make_texture builds them).
enum class Tex {
    Random,    ///< 64x48 RGB, uniform random texels in [0, 1)
    Odd,       ///< 75x37 grey: levels 75x37 37x18 18x9 9x4 4x2 2x1 1x1
    One,       ///< 1x1, 2 channels (0.2, 0.9)
    Column,    ///< 1x23 grey (1 wide, N tall)
    Row,       ///< 17x1 grey (N wide, 1 tall)
    Wide,      ///< 4096x1 grey: 12 levels whose height is already 1 (a 1-D lookup table)
    NaNTexel,  ///< Random with texel (40, 30) NaN in every channel
    InfTexel,  ///< Random with texel (40, 30) +Inf in every channel
};

inline const char* tex_name(Tex t) {
    switch (t) {
        case Tex::Random:
            return "64x48 RGB";
        case Tex::Odd:
            return "75x37";
        case Tex::One:
            return "1x1";
        case Tex::Column:
            return "1x23";
        case Tex::Row:
            return "17x1";
        case Tex::Wide:
            return "4096x1";
        case Tex::NaNTexel:
            return "64x48, NaN texel";
        case Tex::InfTexel:
            return "64x48, +Inf texel";
    }
    return "?";
}

inline Image random_texels(int w, int h, int nc, uint64_t seed) {
    Image img(w, h, nc);
    SplitMix64 rng{seed};
    for (float& v : img.texels) v = float(rng.uniform());
    return img;
}

constexpr int kBadX = 40, kBadY = 30;  // the NaN / Inf texel

inline MipPyramid make_texture(Tex t) {
    switch (t) {
        case Tex::Random:
            return MipPyramid(random_texels(64, 48, 3, 1));
        case Tex::Odd:
            return MipPyramid(random_texels(75, 37, 1, 10));
        case Tex::One: {
            Image img(1, 1, 2);
            img.texels = {0.2f, 0.9f};
            return MipPyramid(img);
        }
        case Tex::Column:
            return MipPyramid(random_texels(1, 23, 1, 8));
        case Tex::Row:
            return MipPyramid(random_texels(17, 1, 1, 7));
        case Tex::Wide:
            return MipPyramid(random_texels(4096, 1, 1, 11));
        case Tex::NaNTexel:
        case Tex::InfTexel: {
            Image img = random_texels(64, 48, 3, 1);
            for (int c = 0; c < 3; ++c)
                img.texel(kBadX, kBadY)[c] = t == Tex::NaNTexel ? kNaN : kInf;
            return MipPyramid(img);
        }
    }
    return {};
}

struct Req {
    float s, t, dsdx, dtdx, dsdy, dtdy;
};

/// What a row must give, checked on the scalar reference and on every ISA.
enum class Expect {
    Fill,       ///< every channel is TextureOpt::fill
    Zero,       ///< every channel is 0 (black wrap: nothing under the footprint)
    Same,       ///< the result of `like` on the same texture and path (SIMD tolerance)
    SameClean,  ///< the result of the same request on the Random texture (no bad texel)
    Mean,       ///< the texture's mean, per channel (relative 1e-5)
    Texel,      ///< the texel under (s, t) on `level` (1e-6)
    InRange,    ///< finite, within the texture's [min, max] (bicubic: 0.3 of the range wider)
    InRange0,   ///< finite, within [min(0, texture min), texture max] (black wrap lets 0 in)
    NaN,        ///< every channel NaN
    Inf,        ///< every channel +Inf
};

struct Outcome {
    Expect kind;
    Req like{};     ///< for Same
    int level = 0;  ///< for Texel
};

struct Row {
    const char* name;   ///< id in the test and the benchmark (hard/NAME/...)
    const char* input;  ///< the doc's description of the input
    Tex tex;
    Req r;
    Outcome (*expect)(Filter, Wrap);
    const char* result;  ///< the doc's statement of the expected result
    float cost_bound;  ///< ns/sample relative to the `normal` row, any filter, scalar and best ISA
};

/// A footprint of exactly 2^level texels per axis on a w x h level 0: derivatives d with
/// float(d * w) == 2^level, so the level of detail is exactly `level` on every norm.
inline float exact_derivative(int level, int n) {
    const float want = std::ldexp(1.0f, level);
    float d = want / float(n);
    for (int i = 0; i < 8 && d * float(n) != want; ++i)
        d = std::nextafter(d, d * float(n) < want ? kInf : 0.0f);
    return d;
}

// Rows whose request depends on the texture's size (texel centres on a level, exact
// footprints) mark it with this dsdx (no real row uses it) and the level in dtdx; resolve()
// fills them in.
constexpr float kTexelCentre = -7777.0f;

/// Texel (x, y)'s centre on `level` with a footprint of exactly one texel of that level,
/// at its real size: 2^level level-0 texels where the level has its nominal size, else
/// n0 / n_level (levels are chosen by their real sizes; every row's level has more than one
/// texel along an axis, or is level 0).
inline Req texel_centre(const MipPyramid& tex, int level, int x, int y) {
    const ImageView lv = tex.level(level);
    auto one_texel = [&](int n0, int n) {
        return std::ldexp(double(n), level) == n0 ? exact_derivative(level, n0) : 1.0f / float(n);
    };
    return {(x + 0.5f) / float(lv.width),
            (y + 0.5f) / float(lv.height),
            one_texel(tex.width(), lv.width),
            0.0f,
            0.0f,
            one_texel(tex.height(), lv.height)};
}

/// The request a row runs: the row's own, except texel-centre rows, which are stored as
/// {x, y, kTexelCentre, level, 0, 0} (the last texel of the level when x, y < 0).
inline Req resolve(const Req& r, const MipPyramid& tex) {
    if (r.dsdx != kTexelCentre) return r;
    const int level = int(r.dtdx);
    const ImageView lv = tex.level(level);
    const int x = r.s < 0 ? lv.width - 1 : int(r.s), y = r.t < 0 ? lv.height - 1 : int(r.t);
    return texel_centre(tex, level, x, y);
}

constexpr Req kNormal{0.3f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f};  // ~2 texels, 1.6:1

// Expectations as captureless lambdas: each row states one rule, which may depend on the
// filter (ewa's reconstruction blur never reproduces a texel) and the wrap mode (black
// has nothing past the border).
#define BATCHTEX_EXPECT(...)          \
    [](Filter f, Wrap w) -> Outcome { \
        (void)f;                      \
        (void)w;                      \
        __VA_ARGS__;                  \
    }

inline Outcome mean_or_black(Wrap w) {
    return {w == Wrap::Black ? Expect::InRange0 : Expect::Mean};
}
/// The texel under a texel-centre request with a one-texel footprint, except for the
/// filters that blur it as the truth does: ewa (in range) and aniso (in range; with black
/// wrap, in [0, max]: its blend toward the next level sees past the edge).
inline Outcome texel_or_blur(Filter f, Wrap w, int level) {
    if (f == Filter::EWA) return {Expect::InRange};
    if (f == Filter::Aniso) return {w == Wrap::Black ? Expect::InRange0 : Expect::InRange};
    return {Expect::Texel, {}, level};
}
/// A coordinate far outside [0, 1]: periodic and mirror reduce it exactly (to `reduced`),
/// clamp clamps it to [-2, 3] (`clamped`), black sees nothing.
inline Outcome far_coord(Wrap w, const Req& reduced, const Req& clamped) {
    switch (w) {
        case Wrap::Black:
            return {Expect::Zero};
        case Wrap::Clamp:
            return {Expect::Same, clamped};
        default:
            return {Expect::Same, reduced};
    }
}

constexpr float K = kMaxDerivative;
constexpr float X = kTexelCentre;

// clang-format off
inline const std::vector<Row>& rows() {
    static const std::vector<Row> table = {
    {"normal", "a normal request: s, t = 0.3, 0.6, J = (0.03, 0.01; -0.01, 0.04), ~2 texels, 1.6:1",
     Tex::Random, kNormal, BATCHTEX_EXPECT(return {Expect::InRange}), "finite, in the texture's range", 1.5f},
    // s and t
    {"s_nan", "s NaN", Tex::Random, {kNaN, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Fill}), "fill", 2.0f},
    {"t_nan", "t NaN", Tex::Random, {0.3f, kNaN, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Fill}), "fill", 2.0f},
    {"s_inf", "s +Inf", Tex::Random, {kInf, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Fill}), "fill", 2.0f},
    {"s_neg_inf", "s -Inf", Tex::Random, {-kInf, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Fill}), "fill", 2.0f},
    {"t_inf", "t +Inf", Tex::Random, {0.3f, kInf, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Fill}), "fill", 2.0f},
    {"t_neg_inf", "t -Inf", Tex::Random, {0.3f, -kInf, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Fill}), "fill", 2.0f},
    {"s_denormal", "s = 1e-40 (subnormal)", Tex::Random, {kDenorm, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f}}), "the same as s = 0", 2.0f},
    {"t_denormal", "t = -1e-40 (subnormal)", Tex::Random, {0.3f, -kDenorm, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return f == Filter::Point && w == Wrap::Black ? Outcome{Expect::Zero}
                           : Outcome{Expect::Same, {0.3f, 0.0f, 0.03f, 0.01f, -0.01f, 0.04f}}),
     "the same as t = 0 (point with black: 0, t < 0 is the empty row above)", 2.0f},
    // The four derivatives: NaN counts as 0, +-Inf as +-kMaxDerivative, a subnormal as 0.
    {"dsdx_nan", "dsdx NaN", Tex::Random, {0.3f, 0.6f, kNaN, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0.0f, 0.01f, -0.01f, 0.04f}}), "the same as dsdx = 0", 3.5f},
    {"dtdx_nan", "dtdx NaN", Tex::Random, {0.3f, 0.6f, 0.03f, kNaN, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0.03f, 0.0f, -0.01f, 0.04f}}), "the same as dtdx = 0", 3.0f},
    {"dsdy_nan", "dsdy NaN", Tex::Random, {0.3f, 0.6f, 0.03f, 0.01f, kNaN, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0.03f, 0.01f, 0.0f, 0.04f}}), "the same as dsdy = 0", 3.0f},
    {"dtdy_nan", "dtdy NaN", Tex::Random, {0.3f, 0.6f, 0.03f, 0.01f, -0.01f, kNaN},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0.03f, 0.01f, -0.01f, 0.0f}}), "the same as dtdy = 0", 3.5f},
    {"dsdx_inf", "dsdx +Inf", Tex::Random, {0.3f, 0.6f, kInf, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, K, 0.01f, -0.01f, 0.04f}}), "the same as dsdx = 1e4 (kMaxDerivative)", 9.5f},
    {"dtdx_neg_inf", "dtdx -Inf", Tex::Random, {0.3f, 0.6f, 0.03f, -kInf, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0.03f, -K, -0.01f, 0.04f}}), "the same as dtdx = -1e4", 9.5f},
    {"dsdy_neg_inf", "dsdy -Inf", Tex::Random, {0.3f, 0.6f, 0.03f, 0.01f, -kInf, 0.04f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0.03f, 0.01f, -K, 0.04f}}), "the same as dsdy = -1e4", 9.5f},
    {"dtdy_inf", "dtdy +Inf", Tex::Random, {0.3f, 0.6f, 0.03f, 0.01f, -0.01f, kInf},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0.03f, 0.01f, -0.01f, K}}), "the same as dtdy = 1e4", 10.0f},
    {"dsdx_denormal", "dsdx = 1e-40, the rest 0", Tex::Random, {0.3f, 0.6f, kDenorm, 0, 0, 0},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0, 0, 0, 0}}), "the same as a zero Jacobian", 2.5f},
    {"dtdx_denormal", "dtdx = -1e-40, the rest 0", Tex::Random, {0.3f, 0.6f, 0, -kDenorm, 0, 0},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0, 0, 0, 0}}), "the same as a zero Jacobian", 2.5f},
    {"dsdy_denormal", "dsdy = 1e-40, the rest 0", Tex::Random, {0.3f, 0.6f, 0, 0, kDenorm, 0},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0, 0, 0, 0}}), "the same as a zero Jacobian", 2.5f},
    {"dtdy_denormal", "dtdy = 1e-40, the rest 0", Tex::Random, {0.3f, 0.6f, 0, 0, 0, kDenorm},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0, 0, 0, 0}}), "the same as a zero Jacobian", 2.5f},
    // Jacobians
    {"jacobian_zero", "zero Jacobian", Tex::Random, {0.3f, 0.6f, 0, 0, 0, 0},
     BATCHTEX_EXPECT(return {Expect::InRange}), "finite, in range (magnification: bilinear on level 0; ewa a 0.5-texel Gaussian)", 1.5f},
    {"rank1_axis", "rank 1, axis-aligned: (0.05, 0; 0, 0)", Tex::Random, {0.3f, 0.6f, 0.05f, 0, 0, 0},
     BATCHTEX_EXPECT(return {Expect::InRange}), "finite, in range", 4.5f},
    {"rank1_diag", "rank 1, diagonal: (0.02, 0.02; 0.04, 0.04)", Tex::Random, {0.3f, 0.6f, 0.02f, 0.02f, 0.04f, 0.04f},
     BATCHTEX_EXPECT(return {Expect::InRange}), "finite, in range", 5.0f},
    {"negdet_axis", "negative determinant, axis-aligned: (0.03, 0; 0, -0.05)", Tex::Random, {0.3f, 0.6f, 0.03f, 0, 0, -0.05f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0.03f, 0, 0, 0.05f}}), "the same as its mirror image (dtdy = +0.05)", 2.0f},
    {"negdet_diag", "negative determinant, diagonal: x and y of the normal request swapped", Tex::Random,
     {0.3f, 0.6f, -0.01f, 0.04f, 0.03f, 0.01f},
     BATCHTEX_EXPECT(return {Expect::Same, kNormal}), "the same as the normal request (the ellipse is sign-free)", 2.0f},
    {"ecc_1e6_axis", "eccentricity 1e6, axis-aligned: (0.1, 0; 0, 1e-7)", Tex::Random, {0.3f, 0.6f, 0.1f, 0, 0, 1e-7f},
     BATCHTEX_EXPECT(return {Expect::InRange}), "finite, in range (eccentricity capped at `anisotropic`)", 8.0f},
    {"ecc_1e6_diag", "eccentricity 1e6, diagonal: (0.07, 0.07; -7e-8, 7e-8)", Tex::Random, {0.3f, 0.6f, 0.07f, 0.07f, -7e-8f, 7e-8f},
     BATCHTEX_EXPECT(return {Expect::InRange}), "finite, in range (eccentricity capped at `anisotropic`)", 7.0f},
    // Footprint sizes
    {"footprint_1e-30", "footprint 1e-30: (1e-30, 0; 0, 1e-30)", Tex::Random, {0.3f, 0.6f, 1e-30f, 0, 0, 1e-30f},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0, 0, 0, 0}}), "the same as a zero Jacobian", 2.0f},
    {"footprint_1e30", "footprint 1e30: (1e30, 0; 0, 1e30)", Tex::Random, {0.3f, 0.6f, 1e30f, 0, 0, 1e30f},
     BATCHTEX_EXPECT(return mean_or_black(w)), "the texture's mean (black: finite, in [0, max])", 11.0f},
    {"footprint_1e30_thin", "footprint 1e30 x 1e-30 (diagonal)", Tex::Random, {0.3f, 0.6f, 1e30f, 1e30f, -1e-30f, 1e-30f},
     BATCHTEX_EXPECT(return mean_or_black(w)), "the texture's mean (black: finite, in [0, max])", 12.0f},
    {"derivs_all_inf", "every derivative +-Inf", Tex::Random, {0.3f, 0.6f, kInf, -kInf, kInf, kInf},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, K, -K, K, K}}), "the same as +-1e4 (so the mean, for every wrap but black)", 9.5f},
    {"derivs_all_nan", "every derivative NaN", Tex::Random, {0.3f, 0.6f, kNaN, kNaN, kNaN, kNaN},
     BATCHTEX_EXPECT(return {Expect::Same, {0.3f, 0.6f, 0, 0, 0, 0}}), "the same as a zero Jacobian", 2.0f},
    // Coordinates far outside [0, 1]
    {"s_1e7", "s = 1e7", Tex::Random, {1e7f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return far_coord(w, {0.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f}, {3.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f})),
     "periodic, mirror: as s = 0; clamp: as s = 3; black: 0", 2.0f},
    {"s_neg_1e7", "s = -1e7", Tex::Random, {-1e7f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return far_coord(w, {0.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f}, {-2.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f})),
     "periodic, mirror: as s = 0; clamp: as s = -2; black: 0", 2.0f},
    {"s_3e9", "s = 3e9", Tex::Random, {3e9f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return far_coord(w, {0.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f}, {3.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f})),
     "periodic, mirror: as s = 0; clamp: as s = 3; black: 0", 2.0f},
    {"s_neg_3e9", "s = -3e9", Tex::Random, {-3e9f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return far_coord(w, {0.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f}, {-2.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f})),
     "periodic, mirror: as s = 0; clamp: as s = -2; black: 0", 2.0f},
    {"s_1e30", "s = 1e30", Tex::Random, {1e30f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return far_coord(w, {0.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f}, {3.0f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f})),
     "periodic, mirror: as s = 0; clamp: as s = 3; black: 0", 2.0f},
    {"t_1e7", "t = 1e7", Tex::Random, {0.3f, 1e7f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return far_coord(w, {0.3f, 0.0f, 0.03f, 0.01f, -0.01f, 0.04f}, {0.3f, 3.0f, 0.03f, 0.01f, -0.01f, 0.04f})),
     "periodic, mirror: as t = 0; clamp: as t = 3; black: 0", 2.0f},
    {"t_neg_3e9", "t = -3e9", Tex::Random, {0.3f, -3e9f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return far_coord(w, {0.3f, 0.0f, 0.03f, 0.01f, -0.01f, 0.04f}, {0.3f, -2.0f, 0.03f, 0.01f, -0.01f, 0.04f})),
     "periodic, mirror: as t = 0; clamp: as t = -2; black: 0", 2.0f},
    {"st_1e7_both", "s = -1e7, t = 3e9", Tex::Random, {-1e7f, 3e9f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return far_coord(w, {0.0f, 0.0f, 0.03f, 0.01f, -0.01f, 0.04f}, {-2.0f, 3.0f, 0.03f, 0.01f, -0.01f, 0.04f})),
     "periodic, mirror: as s, t = 0; clamp: as (-2, 3); black: 0", 2.0f},
    // Texel centres, level boundaries, odd-sized levels
    {"texel_centre", "texel (13, 29)'s centre on level 0, footprint exactly 1 texel", Tex::Random, {13, 29, X, 0, 0, 0},
     BATCHTEX_EXPECT(return texel_or_blur(f, w, 0)), "that texel (ewa, aniso: finite, in range; aniso with black: in [0, max])", 2.0f},
    {"texel_centre_level2", "texel (5, 7)'s centre on level 2, footprint exactly 4 texels (lod 2: a level boundary)",
     Tex::Random, {5, 7, X, 2, 0, 0},
     BATCHTEX_EXPECT(return texel_or_blur(f, w, 2)), "that texel of level 2 (ewa, aniso: finite, in range; aniso with black: in [0, max])", 2.0f},
    {"lod_rounding_boundary", "footprint 2^1.5 texels (point, bilinear, bicubic round lod here)", Tex::Random,
     {0.3f, 0.6f, 0.04419417f, 0, 0, 0.05892557f},
     BATCHTEX_EXPECT(return {Expect::InRange}), "finite, in range, the same level on every path", 2.0f},
    {"lod_top", "footprint exactly 64 texels, the texture's width: lod 6 = the 1x1 level", Tex::Random,
     {0.3f, 0.6f, 1.0f, 0, 0, 1.3333334f},
     BATCHTEX_EXPECT(return mean_or_black(w)), "the texture's mean (black: finite, in [0, max])", 2.0f},
    {"lod_past_top", "footprint 4x the texture: lod past the last level", Tex::Random, {0.3f, 0.6f, 4.0f, 0, 0, 4.0f},
     BATCHTEX_EXPECT(return mean_or_black(w)), "the texture's mean (black: finite, in [0, max])", 3.5f},
    {"odd_last_texel_l0", "the last texel (74, 36) of the odd 75x37 level 0", Tex::Odd, {-1, -1, X, 0, 0, 0},
     BATCHTEX_EXPECT(return texel_or_blur(f, w, 0)), "that texel (ewa, aniso: finite, in range; aniso with black: in [0, max])", 2.5f},
    {"odd_last_texel_l1", "the last texel (36, 17) of level 1 (37x18)", Tex::Odd, {-1, -1, X, 1, 0, 0},
     BATCHTEX_EXPECT(return texel_or_blur(f, w, 1)), "that texel of level 1 (ewa, aniso: finite, in range; aniso with black: in [0, max])", 2.5f},
    {"odd_last_texel_l3", "the last texel (8, 3) of level 3 (9x4)", Tex::Odd, {-1, -1, X, 3, 0, 0},
     BATCHTEX_EXPECT(return texel_or_blur(f, w, 3)), "that texel of level 3 (ewa, aniso: finite, in range; aniso with black: in [0, max])", 2.5f},
    {"odd_edge_s1", "s = 1, t = 1 exactly on the odd texture", Tex::Odd, {1.0f, 1.0f, 0.01f, 0, 0, 0.02f},
     BATCHTEX_EXPECT(return {w == Wrap::Black ? Expect::InRange0 : Expect::InRange}), "finite, in range (black: in [0, max])", 2.5f},
    // Degenerate textures
    {"one_normal", "a normal request", Tex::One, kNormal,
     BATCHTEX_EXPECT(return {w == Wrap::Black ? Expect::InRange0 : Expect::Mean}), "the texel (black: in [0, texel])", 2.0f},
    {"one_far", "s = 1e7, t = -3e9, footprint 1e30", Tex::One, {1e7f, -3e9f, 1e30f, 0, 0, 1e30f},
     BATCHTEX_EXPECT(return {w == Wrap::Black ? Expect::InRange0 : Expect::Mean}),
     "the texel (black: in [0, texel], the capped ewa Gaussian still reaches it)", 3.5f},
    {"one_ecc", "eccentricity 1e6, diagonal", Tex::One, {0.3f, 0.6f, 0.07f, 0.07f, -7e-8f, 7e-8f},
     BATCHTEX_EXPECT(return {w == Wrap::Black ? Expect::InRange0 : Expect::Mean}), "the texel (black: in [0, texel])", 2.0f},
    {"column_normal", "a normal request", Tex::Column, kNormal,
     BATCHTEX_EXPECT(return {w == Wrap::Black ? Expect::InRange0 : Expect::InRange}), "finite, in range (black: in [0, max])", 3.5f},
    {"column_s_shift", "s moved by 0.37 (across the axis of size 1)", Tex::Column, {0.67f, 0.6f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return w == Wrap::Black ? Outcome{Expect::InRange0}
                           : f == Filter::EWA ? Outcome{Expect::InRange} : Outcome{Expect::Same, kNormal}),
     "the same as the normal request (black: in [0, max]; ewa: in range, its cut Gaussian is not separable)", 3.5f},
    {"column_huge", "footprint 1e30", Tex::Column, {0.3f, 0.6f, 1e30f, 0, 0, 1e30f},
     BATCHTEX_EXPECT(return mean_or_black(w)), "the texture's mean (black: in [0, max])", 9.5f},
    {"column_last_texel", "the last texel (0, 22)", Tex::Column, {-1, -1, X, 0, 0, 0},
     BATCHTEX_EXPECT(return f != Filter::EWA && f != Filter::Aniso ? Outcome{Expect::Texel}
                           : w == Wrap::Black ? Outcome{Expect::InRange0} : Outcome{Expect::InRange}),
     "that texel (ewa, aniso: in range; with black, in [0, max])", 2.5f},
    {"row_normal", "a normal request", Tex::Row, kNormal,
     BATCHTEX_EXPECT(return {w == Wrap::Black ? Expect::InRange0 : Expect::InRange}), "finite, in range (black: in [0, max])", 3.0f},
    {"row_t_shift", "t moved by 0.37 (across the axis of size 1)", Tex::Row, {0.3f, 0.97f, 0.03f, 0.01f, -0.01f, 0.04f},
     BATCHTEX_EXPECT(return w == Wrap::Black ? Outcome{Expect::InRange0}
                           : f == Filter::EWA ? Outcome{Expect::InRange} : Outcome{Expect::Same, kNormal}),
     "the same as the normal request (black: in [0, max]; ewa: in range)", 3.0f},
    {"row_ecc", "eccentricity 1e6 along the row", Tex::Row, {0.3f, 0.6f, 0.1f, 0, 0, 1e-7f},
     BATCHTEX_EXPECT(return {w == Wrap::Black ? Expect::InRange0 : Expect::InRange}), "finite, in range (black: in [0, max])", 3.5f},
    {"wide_huge", "footprint 1e30", Tex::Wide, {0.3f, 0.6f, 1e30f, 0, 0, 1e30f},
     BATCHTEX_EXPECT(return mean_or_black(w)),
     "the texture's mean (black: in [0, max]); ewa caps the extent along the 1-texel axis as on the 1x1 level", 9.0f},
    {"wide_thin", "footprint 0.5 along s, 1e-3 along t", Tex::Wide, {0.3f, 0.6f, 0.5f, 0, 0, 1e-3f},
     BATCHTEX_EXPECT(return {w == Wrap::Black ? Expect::InRange0 : Expect::InRange}), "finite, in range (black: in [0, max])", 14.0f},
    // Textures holding NaN or Inf texels
    {"nan_texel_far", "a normal request far from the NaN texel", Tex::NaNTexel, kNormal,
     BATCHTEX_EXPECT(return {Expect::SameClean}), "the same as on the texture without it", 2.0f},
    {"nan_texel_on", "the NaN texel's centre, footprint 1 texel", Tex::NaNTexel, {kBadX, kBadY, X, 0, 0, 0},
     BATCHTEX_EXPECT(return {Expect::NaN}), "NaN (it has weight)", 41.0f},
    {"nan_texel_next", "the centre of the NaN texel's neighbour (41, 30), footprint 1 texel", Tex::NaNTexel,
     {kBadX + 1, kBadY, X, 0, 0, 0},
     BATCHTEX_EXPECT(return f == Filter::EWA || f == Filter::Aniso ? Outcome{Expect::NaN} : Outcome{Expect::SameClean}),
     "the same as without it: its weight is 0 (ewa: NaN, its 0.5-texel Gaussian reaches it; aniso: NaN, the level-1 texel it blends in holds it)", 45.5f},
    {"nan_texel_huge", "footprint 1e30 on it", Tex::NaNTexel, {0.3f, 0.6f, 1e30f, 0, 0, 1e30f},
     BATCHTEX_EXPECT(return f == Filter::Aniso && w == Wrap::Black ? Outcome{Expect::Zero} : Outcome{Expect::NaN}),
     "NaN, the mean is NaN (aniso with black: 0, its probes all land outside the texture)", 297.0f},
    {"nan_texel_past_span", "texel (36, 30)'s centre, footprint 1 texel: ewa's span ends at x = 38, short of the NaN",
     Tex::NaNTexel, {kBadX - 4, kBadY, X, 0, 0, 0},
     BATCHTEX_EXPECT(return {Expect::SameClean}), "the same as without it (in a block with wider lanes too)", 2.0f},
    {"inf_texel_far", "a normal request far from the +Inf texel", Tex::InfTexel, kNormal,
     BATCHTEX_EXPECT(return {Expect::SameClean}), "the same as on the texture without it", 2.0f},
    {"inf_texel_on", "the +Inf texel's centre, footprint 1 texel", Tex::InfTexel, {kBadX, kBadY, X, 0, 0, 0},
     BATCHTEX_EXPECT(return {Expect::Inf}), "+Inf", 44.5f},
    {"inf_texel_next", "the centre of the +Inf texel's neighbour (41, 30), footprint 1 texel", Tex::InfTexel,
     {kBadX + 1, kBadY, X, 0, 0, 0},
     BATCHTEX_EXPECT(return f == Filter::EWA || f == Filter::Aniso ? Outcome{Expect::Inf} : Outcome{Expect::SameClean}),
     "the same as without it: its weight is 0, never 0 x Inf (ewa, aniso: +Inf, as for NaN)", 45.0f},
    };
    return table;
}
// clang-format on

#undef BATCHTEX_EXPECT

}  // namespace batchtex::hard
