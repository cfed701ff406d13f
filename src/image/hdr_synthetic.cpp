// A synthetic bracket with a known answer (scene, response, noise), and the comparison of a
// merge with it: what the tests and `batchtex hdrmerge --demo` measure.
#include <algorithm>
#include <cmath>

#include "batchtex/hdr_merge.h"

#include "base/rng.h"

namespace batchtex {

namespace {

// Per-channel gamma of the filmic-like curve: the channels differ, so a fit that mixed
// them up would show.
constexpr double kGamma[4] = {2.2, 2.0, 2.4, 2.2};
// Shoulder of the curve: v = ((1 + k) x / (x + k))^(1 / gamma), v(1) = 1.
constexpr double kShoulder = 1.0;

double gaussian(SplitMix64& rng) {
    const double u1 = 1.0 - rng.uniform(), u2 = rng.uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace

double SyntheticBracket::response(int c, double x, bool linear) noexcept {
    x = std::clamp(x, 0.0, 1.0);
    if (linear) return x;
    return std::pow((1 + kShoulder) * x / (x + kShoulder), 1.0 / kGamma[c & 3]);
}

double SyntheticBracket::inverse_response(int c, double v, bool linear) noexcept {
    v = std::clamp(v, 0.0, 1.0);
    if (linear) return v;
    const double y = std::pow(v, kGamma[c & 3]);
    return kShoulder * y / (1 + kShoulder - y);
}

ResponseCurve SyntheticBracket::true_curve(int knots) const {
    ResponseCurve c;
    c.nchannels = radiance.nchannels;
    c.knots = knots > 0 ? knots : (max_code == 255 ? 256 : 4096);
    c.max_code = max_code;
    c.linear = linear;
    c.rms_residual.assign(c.nchannels, 0.0);
    if (linear) return c;
    c.g.resize(size_t(c.nchannels) * c.knots);
    for (int ch = 0; ch < c.nchannels; ++ch) {
        const double g_mid = std::log(inverse_response(ch, c.mid_code() / max_code, false));
        for (int k = 0; k < c.knots; ++k) {
            // Code 0 is -inf; its value only matters below the noise floor.
            const double z = std::max(c.knot_code(k), 0.25);
            c.g[size_t(ch) * c.knots + k] =
                std::log(inverse_response(ch, z / max_code, false)) - g_mid;
        }
    }
    return c;
}

SyntheticBracket make_synthetic_bracket(const SyntheticBracketOptions& opt) {
    if (opt.width < 8 || opt.height < 8 || opt.count < 2 || (opt.bits != 8 && opt.bits != 16))
        throw Error("synthetic bracket: bad options (size >= 8x8, count >= 2, bits 8 or 16)");
    const int W = opt.width, H = opt.height;
    SyntheticBracket r;
    r.linear = opt.linear;
    r.max_code = opt.bits == 16 ? 65535 : 255;
    r.radiance = Image(W, H, 3);
    const int horizon = H * 3 / 5;
    const double sun_x = 0.7 * W, sun_y = 0.25 * H, sun_r = std::max(1.5, 0.02 * H);
    // The scene without the sun.
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            float* t = r.radiance.texel(x, y);
            const double u = (x + 0.5) / W, v = (y + 0.5) / H;
            if (y < horizon) {
                const double up = 1.0 - double(y) / horizon;  // 1 at the zenith
                const double cloud =
                    std::max(0.0, std::sin(9 * u + 3 * std::sin(7 * v)) * std::sin(5 * v + 2 * u));
                const double base = 0.6 + 1.4 * (1 - up);
                const double sky[3] = {0.35, 0.55, 1.0};
                for (int c = 0; c < 3; ++c) t[c] = float(base * (sky[c] + 1.5 * cloud * cloud));
            } else {
                const double down = double(y - horizon) / (H - horizon);  // 0 at the horizon
                const double tex = 0.6 + 0.4 * std::sin(40 * u) * std::sin(25 * v);
                const double shade = 0.05 * std::pow(0.1, down) * tex;
                const double soil[3] = {1.2, 1.0, 0.7};
                for (int c = 0; c < 3; ++c) t[c] = float(shade * soil[c]);
                // A near-black slot (a cave mouth): under every exposure's noise floor.
                if (opt.dark_slot && u > 0.1 && u < 0.16 && down > 0.5 && down < 0.8)
                    for (int c = 0; c < 3; ++c) t[c] = 1e-7f;
            }
        }
    double mean = 0;
    for (float v : r.radiance.texels) mean += v;
    mean /= double(r.radiance.texels.size());
    // The sun (opt.sun x the mean) and its glow in the sky, which the short exposures resolve.
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const double d = std::hypot(x + 0.5 - sun_x, y + 0.5 - sun_y);
            float* t = r.radiance.texel(x, y);
            for (int c = 0; c < 3; ++c) {
                if (d <= sun_r)
                    t[c] = float(opt.sun * mean * (c == 2 ? 0.9 : 1.0));
                else if (y < horizon)
                    t[c] += float(mean * (2000.0 * std::exp(-(d - sun_r) / 2.5) +
                                          30.0 / (1 + (d / 8) * (d / 8))));
            }
        }

    SplitMix64 rng{opt.seed * 0x9e3779b97f4a7c15ull + 12345};
    const int max_code = r.max_code;
    for (int k = 0; k < opt.count; ++k) {
        Exposure e;
        e.width = W;
        e.height = H;
        e.nchannels = 3;
        e.bits = opt.bits;
        e.time = opt.base_time * std::exp2(opt.stops * k);
        e.name = "synthetic-" + std::to_string(k);
        e.codes.resize(r.radiance.texels.size());
        for (size_t i = 0; i < e.codes.size(); ++i) {
            const double x = r.radiance.texels[i] * e.time;
            const double sigma = std::sqrt(opt.read_noise * opt.read_noise + opt.shot_noise * x);
            const double xn = x + sigma * gaussian(rng);
            const double v = SyntheticBracket::response(int(i % 3), xn, opt.linear);
            e.codes[i] = uint16_t(std::clamp(std::lround(v * max_code), 0L, long(max_code)));
        }
        r.exposures.push_back(std::move(e));
    }
    return r;
}

HdrAccuracy evaluate_synthetic_merge(const SyntheticBracket& truth, const HdrMergeResult& m,
                                     const HdrMergeOptions& opt) {
    HdrAccuracy a;
    const int max_code = truth.max_code, nc = m.radiance.nchannels;
    if (m.radiance.width != truth.radiance.width || m.radiance.height != truth.radiance.height ||
        nc != truth.radiance.nchannels)
        throw Error("evaluate_synthetic_merge: the merge does not match the truth's shape");
    const double mid = m.curve.mid_code();
    // The curve over the codes the merge trusts (weight >= 0.1), sampled at 1024 codes.
    const double lo = dark_level_of(opt) * max_code, hi = opt.saturation_level * max_code;
    const double hm = 0.5 * (lo + hi);
    a.curve_code_lo = lo + 0.1 * (hm - lo);
    a.curve_code_hi = hi - 0.1 * (hi - hm);
    double se = 0;
    size_t n = 0;
    for (int c = 0; c < nc; ++c) {
        const double g_mid =
            std::log(SyntheticBracket::inverse_response(c, mid / max_code, truth.linear));
        for (int s = 0; s < 1024; ++s) {
            const double z =
                std::round(a.curve_code_lo + (a.curve_code_hi - a.curve_code_lo) * s / 1023);
            const double gt =
                std::log(SyntheticBracket::inverse_response(c, z / max_code, truth.linear)) - g_mid;
            const double err = std::abs(m.curve.eval(c, z) - gt);
            a.curve_max_error = std::max(a.curve_max_error, err);
            se += err * err;
            ++n;
        }
    }
    a.curve_rms_error = std::sqrt(se / double(n));
    // Radiance wherever some exposure trusted the texel.
    std::vector<double> rel;
    for (size_t i = 0; i < m.radiance.texels.size(); ++i) {
        bool trusted = false;
        for (const Exposure& e : truth.exposures)
            trusted |= exposure_weight(e.codes[i], max_code, opt) > 0;
        if (!trusted) {
            ++a.texels_untrusted;
            continue;
        }
        const int c = int(i % nc);
        const double scale = SyntheticBracket::inverse_response(c, mid / max_code, truth.linear);
        const double t = truth.radiance.texels[i];
        rel.push_back(std::abs(m.radiance.texels[i] * scale - t) / t);
    }
    a.texels_compared = rel.size();
    if (!rel.empty()) {
        std::sort(rel.begin(), rel.end());
        a.radiance_median = rel[rel.size() / 2];
        a.radiance_p99 = rel[std::min(rel.size() - 1, size_t(0.99 * double(rel.size())))];
        a.radiance_max = rel.back();
    }
    return a;
}

}  // namespace batchtex
