// Tiles a request reads (see tile_footprint.h).
#include "tile_footprint.h"

#include <algorithm>
#include <cmath>

#include "batchtex/footprint.h"

#include "base/footprint_math.h"
#include "reference/reference.h"

namespace batchtex::detail {

namespace {

// A level-of-detail split within this of a level boundary may fall on the other side in
// the kernels (their footprint sums may round differently): the neighbouring level is
// taken too.
constexpr float kLevelMargin = 1e-3f;

// The low 16 bits of x spread to the even bits of the result (Morton order of tiles).
uint32_t spread16(uint32_t x) {
    x &= 0xffff;
    x = (x | (x << 8)) & 0x00ff00ff;
    x = (x | (x << 4)) & 0x0f0f0f0f;
    x = (x | (x << 2)) & 0x33333333;
    return (x | (x << 1)) & 0x55555555;
}

// Wrapped index of x on an axis of n texels; -1 outside under black. Periodic and mirror
// as reference::wrap_index, in 64 bits (an unwrapped range may pass 2^31 texels).
int64_t wrap64(int64_t x, int64_t n, Wrap w) {
    switch (w) {
        case Wrap::Periodic: {
            const int64_t m = x % n;
            return m < 0 ? m + n : m;
        }
        case Wrap::Mirror: {
            int64_t m = x % (2 * n);
            if (m < 0) m += 2 * n;
            return m < n ? m : 2 * n - 1 - m;
        }
        case Wrap::Clamp:
            return std::clamp<int64_t>(x, 0, n - 1);
        case Wrap::Black:
            return x < 0 || x >= n ? -1 : x;
    }
    return -1;
}

// The tile indices along one axis (n texels) that cover unwrapped texels [x0, x1], sorted
// and each once, to out (at most 64 entries are kept: a range that wide is every tile).
void axis_tiles(int64_t x0, int64_t x1, int64_t n, Wrap w, std::vector<int>& out) {
    out.clear();
    const int64_t ntiles = (n + kTileSize - 1) >> kTileShift;
    const int64_t period = w == Wrap::Mirror ? 2 * n : n;
    if ((w == Wrap::Periodic || w == Wrap::Mirror) && x1 - x0 + 1 >= period) {
        for (int k = 0; k < ntiles; ++k) out.push_back(k);
        return;
    }
    if (w == Wrap::Clamp || w == Wrap::Black) {
        // Clamp reads the edge texels for indices past it; black reads nothing there.
        int64_t a = x0, b = x1;
        if (w == Wrap::Black) {
            a = std::max<int64_t>(a, 0), b = std::min<int64_t>(b, n - 1);
            if (a > b) return;
        } else {
            a = std::clamp<int64_t>(a, 0, n - 1), b = std::clamp<int64_t>(b, 0, n - 1);
        }
        for (int64_t k = a >> kTileShift; k <= b >> kTileShift; ++k) out.push_back(int(k));
        return;
    }
    // Periodic or mirror, shorter than a period. Inside the level (the common case) the
    // tiles are the range's own; else walk it a tile at a time (the wrapped index runs up,
    // or down in mirror's reflected half, within a tile).
    if (x0 >= 0 && x1 < n) {
        for (int64_t k = x0 >> kTileShift; k <= x1 >> kTileShift; ++k) out.push_back(int(k));
        return;
    }
    for (int64_t x = x0; x <= x1;) {
        const int64_t i = wrap64(x, n, w);
        out.push_back(int(i >> kTileShift));
        int64_t m = x % period;
        if (m < 0) m += period;
        const bool down = w == Wrap::Mirror && m >= n;
        const int64_t step = down ? (i & (kTileSize - 1)) + 1
                                  : std::min<int64_t>(kTileSize - (i & (kTileSize - 1)), n - i);
        x += step;
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
}

struct Collector {
    const TiledLevels& levels;
    const TextureOpt& opt;
    std::vector<uint32_t>& tiles;
    std::vector<int>&cols, &rows;  // scratch, kept per thread between requests

    // Texels floor(u - ru) .. ceil(u + ru) by floor(v - rv) .. ceil(v + rv) of level l
    // (texel centres at integer + 0.5: u = s * width - 0.5), with `pad` more each side.
    void add(int l, double u, double v, double ru, double rv, int pad) {
        if (l < 0 || l >= levels.nlevels()) return;
        const int64_t x0 = int64_t(std::floor(u - ru)) - pad, x1 = int64_t(std::ceil(u + ru)) + pad;
        const int64_t y0 = int64_t(std::floor(v - rv)) - pad, y1 = int64_t(std::ceil(v + rv)) + pad;
        axis_tiles(x0, x1, levels.width(l), opt.swrap, cols);
        axis_tiles(y0, y1, levels.height(l), opt.twrap, rows);
        for (int ty : rows)
            for (int tx : cols) tiles.push_back(uint32_t(levels.tile_index(l, tx, ty)));
    }
    // Texel coordinates of reduced s, t on level l.
    double u(int l, float s) const { return double(s) * levels.width(l) - 0.5; }
    double v(int l, float t) const { return double(t) * levels.height(l) - 0.5; }
};

// The levels a blending filter reads for (level, frac): level, the next where it blends
// (or might, in a kernel's rounding), and a neighbour on either side near a boundary.
template <class AddLevel>
void blended_levels(int level, float frac, bool may_blend, AddLevel&& add_level) {
    add_level(level);
    if (frac > 0.0f || may_blend) add_level(level + 1);
    if (frac < kLevelMargin) add_level(level - 1);
    if (frac > 1.0f - kLevelMargin) add_level(level + 2);
}

}  // namespace

uint64_t request_tiles(const MipPyramid& geometry, const TiledLevels& levels, const TextureOpt& opt,
                       float s, float t, float dsdx, float dtdx, float dsdy, float dtdy,
                       std::vector<uint32_t>& tiles) {
    if (!std::isfinite(s) || !std::isfinite(t)) return ~uint64_t(0);
    const size_t first = tiles.size();
    const reference::Request r{s, t, dsdx, dtdx, dsdy, dtdy};
    thread_local std::vector<int> cols, rows;
    Collector c{levels, opt, tiles, cols, rows};
    const int nlevels = levels.nlevels();
    const Jacobian j0 = texel_jacobian(dsdx, dtdx, dsdy, dtdy, levels.width(0), levels.height(0));
    // A footprint whose major axis is this small is magnified at level 0 for every
    // filter: no next level. The Frobenius norm bounds the major axis from above.
    const float frobenius =
        std::sqrt(j0.ux * j0.ux + j0.vx * j0.vx + j0.uy * j0.uy + j0.vy * j0.vy);
    const bool may_blend = frobenius * std::exp2(opt.lod_bias) >= 0.5f;
    const float rs = reference::reduce_coord(s, opt.swrap),
                rt = reference::reduce_coord(t, opt.twrap);
    int key_level = 0;
    float key_s = rs, key_t = rt;

    // Auto routing sends magnified requests to bilinear on level 0.
    if (opt.auto_filter) c.add(0, c.u(0, rs), c.v(0, rt), 0.0, 0.0, 0);

    switch (opt.filter) {
        case Filter::Point:
        case Filter::Bilinear:
        case Filter::Bicubic: {
            // Bilinear reads floor(u) and floor(u) + 1 (weight 0 when u is an integer), bicubic
            // one more each side; point floor(u + 1/2).
            const int pad = opt.filter == Filter::Bicubic ? 1 : 0;
            int level = 0;
            if (opt.mipmap) {
                // reference::nearest_level's decision, its level of detail kept.
                const float lod =
                    level_of_detail(j0, resolved_norm(opt.filter, opt.norm), opt.lod_bias);
                level = int(fpm::nearest_level(lod, nlevels));
                const float f = lod - std::floor(lod);
                if (std::abs(f - 0.5f) < kLevelMargin) {
                    const int other = lod - float(level) > 0.0f ? level + 1 : level - 1;
                    if (other >= 0 && other < nlevels)
                        c.add(other, c.u(other, rs), c.v(other, rt), 0.0, 0.0, pad);
                }
            }
            key_level = level;
            c.add(level, c.u(level, rs), c.v(level, rt), 0.0, 0.0, pad);
            break;
        }
        case Filter::Trilinear: {
            int level = 0;
            float frac = 0.0f;
            if (opt.mipmap) reference::trilinear_level(geometry, opt, r, level, frac);
            key_level = level;
            blended_levels(level, frac, opt.mipmap && may_blend, [&](int l) {
                if (l >= 0 && l < nlevels) c.add(l, c.u(l, rs), c.v(l, rt), 0.0, 0.0, 0);
            });
            break;
        }
        case Filter::Aniso: {
            const reference::AnisoSetup a = reference::aniso_setup(geometry, opt, r);
            key_level = a.level, key_s = a.s, key_t = a.t;
            // The probe line: centre +- length / 2 along (du, dv) in level-0 texels, its
            // length sd / std of the probes' positions, at most sd / kAnisoLineStd.
            const double half = 0.5 * double(a.sd) / double(fpm::kAnisoLineStd) * 1.001;
            const double hu = std::abs(double(a.du)) * half, hv = std::abs(double(a.dv)) * half;
            blended_levels(a.level, a.frac, may_blend, [&](int l) {
                if (l < 0 || l >= nlevels) return;
                const double kx = double(levels.width(l)) / levels.width(0),
                             ky = double(levels.height(l)) / levels.height(0);
                c.add(l, c.u(l, a.s), c.v(l, a.t), hu * kx, hv * ky, 0);
            });
            break;
        }
        case Filter::EWA: {
            const reference::EwaSetup a = reference::ewa_setup(geometry, opt, r);
            key_level = a.level, key_s = a.s, key_t = a.t;
            blended_levels(a.level, a.frac, may_blend, [&](int l) {
                if (l < 0 || l >= nlevels) return;
                // The ellipse's extent on level l, as reference::ewa_level bounds its rows
                // and columns: sqrt(2 kEwaCutoff) standard deviations of its covariance.
                const double scale = std::ldexp(1.0, -l);
                const double cap = l == nlevels - 1 ? base::kEwaMaxAxisTop : base::kEwaMaxAxis;
                const double a1 = std::min(double(a.major) * scale, cap),
                             a2 = std::min(double(a.minor) * scale, cap);
                const double l1 = 0.25 * a1 * a1, l2 = 0.25 * a2 * a2;
                const double rx = double(levels.width(l)) / levels.width(0) / scale,
                             ry = double(levels.height(l)) / levels.height(0) / scale;
                const double du = a.du, dv = a.dv;
                double suu = rx * rx * (l1 * du * du + l2 * dv * dv) + 0.25;
                double svv = ry * ry * (l1 * dv * dv + l2 * du * du) + 0.25;
                const double vmax = 0.25 * base::kEwaMaxAxisTop * base::kEwaMaxAxisTop + 0.25;
                if (rx > 1.0) suu = std::min(suu, vmax);
                if (ry > 1.0) svv = std::min(svv, vmax);
                const double qmax = 2.0 * base::kEwaCutoff;
                c.add(l, c.u(l, a.s), c.v(l, a.t), std::sqrt(qmax * suu), std::sqrt(qmax * svv), 0);
            });
            break;
        }
    }
    // Each tile once: the levels added are distinct, and each level's tiles are, except
    // where auto routing added level 0 as well.
    if (opt.auto_filter) {
        std::sort(tiles.begin() + first, tiles.end());
        tiles.erase(std::unique(tiles.begin() + first, tiles.end()), tiles.end());
    }

    // The key: the centre's Morton order on a 65536^2 grid of the texture, then the level.
    // Sorted by position first, a pass is a region of the texture with every level's tiles
    // there: the next level a blending request reads is the lower level of its neighbours,
    // read in the same pass instead of once more in a later one.
    auto grid = [](float v) {
        const double x = std::clamp(double(v), 0.0, 1.0) * 65536.0;
        return uint32_t(std::min(x, 65535.0));
    };
    const uint64_t cell = spread16(grid(key_s)) | spread16(grid(key_t)) << 1;
    return cell << 8 | uint64_t(std::clamp(key_level, 0, nlevels - 1));
}

}  // namespace batchtex::detail
