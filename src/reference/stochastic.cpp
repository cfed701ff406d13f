// Stochastic texture filtering (Fajardo et al., "Stochastic Texture Filtering", 2023;
// Pharr et al., "Filtering After Shading With Stochastic Texture Filtering", 2024): one
// draw reads one texel, chosen with probability equal to its weight in the exact filter,
// so the mean of the draws is the filter and a shading function applied to each draw
// before averaging converges to the filtered shading.
// One uniform u in [0, 1) makes every decision of a draw, remapped after each
// (stf::coin), in this order:
// - bilinear: a coin of probability fu (the fractional texel coordinate along s) picks
//   column x0 + 1 over x0, then a coin of fv the row; the texel's weight is the product.
// - trilinear: a coin of the level blend f picks the upper level, then bilinear there.
// - aniso: a coin of the level blend picks the lower or the upper level's probe line, a
//   probe of it is drawn from the CDF of its weights (aniso_probe_cdf, a binary search in
//   the kernels), then bilinear at the probe on that level.
// - ewa: a coin of the level blend, then a texel of that level drawn through its weights
//   with a running sum: the cut ellipse's row sums (pass 1), the row whose running sum
//   first exceeds u * total, then the texel in that row whose running sum first exceeds
//   the rest. The weights are ewa's exp(-q/2) - e^-cutoff over the same cut ellipse,
//   normalised by their sum (so the truncation and the edge offset are kept), computed in
//   float with stf::exp_neg where ewa uses double and std::exp (relative difference below
//   1e-6).
// Black wrap: a drawn texel outside the texture is 0, as its weight adds 0 in the filter.
// The footprint decisions (level, blend, probe count and span, ellipse) repeat those of
// reference::aniso and reference::ewa line for line, through base/footprint_math.h: a
// change there must be made here too (the tests compare the draws with the exact filters).
#include "reference/stochastic.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "batchtex/footprint.h"

#include "base/footprint_math.h"
#include "base/stochastic_math.h"

namespace batchtex::reference {

static_assert(stf::kMaxProbes == 2 * int(kMaxAnisotropy),
              "the probe CDF table covers every probe count (fpm::aniso_max_probes)");

const float* aniso_probe_cdf() noexcept {
    static const std::vector<float> table = [] {
        std::vector<float> t(stf::kProbeCdfSize);
        for (int n = 1; n <= stf::kMaxProbes; ++n) {
            float* cdf = t.data() + stf::probe_cdf_offset(n);
            double sum = 0;
            for (int i = 0; i < n; ++i) {
                const float x = (float(i) + 0.5f) / float(n) - 0.5f;
                sum += std::exp(-fpm::kAnisoWeightExp * x * x);
                cdf[i] = float(sum);
            }
            for (int i = 0; i < n; ++i) cdf[i] = float(double(cdf[i]) / sum);
            cdf[n - 1] = 1.0f;
        }
        return t;
    }();
    return table.data();
}

float hashed_uniform(uint64_t seed, uint64_t index, uint32_t draw) noexcept {
    const uint32_t key = stf::stream_key(seed, draw, uint32_t(index >> 32));
    const uint32_t h = stf::counter_hash(uint32_t(index), key);
    return float(h >> 8) * 0x1p-24f;
}

namespace {

// Texel (x, y) of a level under the wrap modes; 0 outside a black edge.
void texel_or_zero(const ImageView& lv, int x, int y, const TextureOpt& opt, float* out) {
    for (int c = 0; c < lv.nchannels; ++c) out[c] = 0.0f;
    add_texel(lv, x, y, opt, 1.0f, out);
}

void bilinear_draw(const MipPyramid& tex, int level, float s, float t, const TextureOpt& opt,
                   float& u, float* out) {
    const ImageView lv = tex.level(level);
    const float x = reduce_coord(s, opt.swrap) * lv.width - 0.5f;
    const float y = reduce_coord(t, opt.twrap) * lv.height - 0.5f;
    const float x0 = std::floor(x), y0 = std::floor(y);
    const int xi = int(x0) + (stf::coin(u, x - x0) ? 1 : 0);
    const int yi = int(y0) + (stf::coin(u, y - y0) ? 1 : 0);
    texel_or_zero(lv, xi, yi, opt, out);
}

void trilinear_draw(const MipPyramid& tex, int level, float frac, float s, float t,
                    const TextureOpt& opt, float& u, float* out) {
    const bool up = stf::coin(u, frac);
    bilinear_draw(tex, up ? std::min(level + 1, tex.nlevels() - 1) : level, s, t, opt, u, out);
}

void trilinear(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float u,
               float* out) {
    int level;
    float frac;
    trilinear_level(tex, opt, r, level, frac);
    trilinear_draw(tex, level, frac, r.s, r.t, opt, u, out);
}

// The footprint decisions are reference::aniso's: a coin of its level blend picks the
// lower level's line or the upper one's, a probe of that line is drawn by its weight, then
// a bilinear texel of that probe.
void aniso(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float u, float* out) {
    const AnisoSetup a = aniso_setup(tex, opt, r);
    // The exact filter blends the two lines only below the top level.
    const bool up = stf::coin(u, a.level + 1 < tex.nlevels() ? a.frac : 0.0f);
    const int n = int(up ? a.upper : a.lower);
    // The probe whose CDF interval holds u (cdf[n - 1] = 1 > u).
    const float* cdf = aniso_probe_cdf() + stf::probe_cdf_offset(n);
    int i = 0;
    while (u >= cdf[i]) ++i;
    u = stf::remap_interval(u, i > 0 ? cdf[i - 1] : 0.0f, cdf[i]);
    const float x = (float(i) + 0.5f) / float(n) - 0.5f;
    const float length = a.sd * fpm::aniso_line_table().row[n].inv_std;
    const float line_s = a.du * length / float(tex.width()),
                line_t = a.dv * length / float(tex.height());
    bilinear_draw(tex, up ? a.level + 1 : a.level, a.s + x * line_s, a.t + x * line_t, opt, u, out);
}

// One texel of EWA's cut ellipse on a level, drawn through its weights (see the top).
void ewa_level_draw(const MipPyramid& tex, int level, float s, float t, float major, float minor,
                    float du, float dv, const TextureOpt& opt, float u, float* out) {
    const ImageView lv = tex.level(level);
    const float scale = std::ldexp(1.0f, -level);
    const float cap = level == tex.nlevels() - 1 ? float(kEwaMaxAxisTop) : float(kEwaMaxAxis);
    const float w = float(lv.width), h = float(lv.height);
    const float rx = w / float(tex.width()) / scale, ry = h / float(tex.height()) / scale;
    const float vmax = float(0.25 * kEwaMaxAxisTop * kEwaMaxAxisTop + 0.25);
    const stf::EwaConic<float> c = stf::ewa_conic(scale, cap, rx, ry, major, minor, du, dv, vmax);
    const float qmax = float(2.0 * kEwaCutoff), edge = float(std::exp(-kEwaCutoff));
    const float uc = s * w - 0.5f, vc = t * h - 0.5f;
    const float ext_v = std::sqrt(qmax * c.svv);
    const float y0 = std::ceil(vc - ext_v), y1 = std::floor(vc + ext_v);
    const int rows = int(std::min(y1 - y0 + 1.0f, float(stf::kEwaMaxRows)));

    // Pass 1: the row sums and the total, row by row, left to right.
    float rowsum[stf::kEwaMaxRows];
    float total = 0.0f;
    for (int r = 0; r < rows; ++r) {
        const float dy = (y0 + float(r)) - vc;
        float x0, x1;
        const bool active = stf::ewa_row_span(c, uc, dy, qmax, x0, x1);
        const float b2dy = 2.0f * c.ib * dy, cyy = c.ic * dy * dy;
        float sum = 0.0f;
        if (active)
            for (int k = 0; x0 + float(k) <= x1; ++k)
                sum += stf::ewa_weight(c, (x0 + float(k)) - uc, b2dy, cyy, edge);
        rowsum[r] = sum;
        total += sum;
    }
    // Pass 2: the row whose running sum first exceeds u * total (rounding can leave none:
    // then the last row with weight, and its last texel with weight).
    const float target = u * total;
    int row = -1, last_row = 0;
    float before = 0.0f, run = 0.0f;
    for (int r = 0; r < rows; ++r) {
        const float next = run + rowsum[r];
        if (row < 0 && next > target) row = r, before = run;
        if (rowsum[r] > 0.0f) last_row = r;
        run = next;
    }
    const float rest = row < 0 ? INFINITY : target - before;
    if (row < 0) row = last_row;
    const float yr = y0 + float(row), dy = yr - vc;
    float x0, x1;
    stf::ewa_row_span(c, uc, dy, qmax, x0, x1);
    const float b2dy = 2.0f * c.ib * dy, cyy = c.ic * dy * dy;
    float xs = x0, last = x0, run2 = 0.0f;
    bool found = false;
    for (int k = 0; x0 + float(k) <= x1; ++k) {
        const float x = x0 + float(k);
        const float wt = stf::ewa_weight(c, x - uc, b2dy, cyy, edge);
        run2 += wt;
        if (!found && run2 > rest) xs = x, found = true;
        if (wt > 0.0f) last = x;
    }
    if (!found) xs = last;
    texel_or_zero(lv, int(xs), int(yr), opt, out);
}

// The footprint decisions are reference::ewa's.
void ewa(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float u, float* out) {
    const EwaSetup e = ewa_setup(tex, opt, r);
    const bool up = stf::coin(u, e.frac);
    const int level = up ? std::min(e.level + 1, tex.nlevels() - 1) : e.level;
    ewa_level_draw(tex, level, e.s, e.t, e.major, e.minor, e.du, e.dv, opt, u, out);
}

}  // namespace

void stochastic_draw(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float u,
                     float* out) noexcept {
    switch (opt.filter) {
        case Filter::Point:
            point(tex, opt, r, out);
            return;
        case Filter::Bilinear:
            bilinear_draw(tex, nearest_level(tex, opt, r), r.s, r.t, opt, u, out);
            return;
        case Filter::Trilinear:
            trilinear(tex, opt, r, u, out);
            return;
        case Filter::Aniso:
            aniso(tex, opt, r, u, out);
            return;
        case Filter::EWA:
            ewa(tex, opt, r, u, out);
            return;
        case Filter::Bicubic:  // negative weights: refused by sample_stochastic
            break;
    }
    for (int c = 0; c < tex.nchannels(); ++c) out[c] = opt.fill;
}

}  // namespace batchtex::reference
