// The read-only tables of an EnvDistribution as the reference and the kernels see them:
// plain pointers and sizes (no xsimd, no std containers).
#pragma once

#include <cstddef>
#include <cstdint>

namespace batchtex::detail {

struct EnvTables {
    bool cube = false;
    /// Pixels, and the grid they form: a lat-long map is height rows of width; a cube is
    /// 6 n rows of n (face-major: row = face * n + face row), so index = row * width + col.
    uint32_t n = 0;
    uint32_t width = 0;
    uint32_t height = 0;
    /// Alias table: kAliasStride words per entry i: the threshold, the alias, and the pdf
    /// bits of i and of the alias, so one sample touches one 16-byte entry (one cache line)
    /// where a separate pdf table would cost a second random access.
    static constexpr int kAliasStride = 4;
    const uint32_t* alias = nullptr;
    /// pdf in solid angle per pixel (0 exactly for a pixel of weight 0).
    const float* pdf = nullptr;
    /// Lat-long rows, 4 floats each (ea, eb, 0, 0: one 16-byte load per lane), with
    /// e = ea + eb * w the distance from the nearer pole in cos(theta): cos(theta) =
    /// sgn (1 - e), sgn = +1 for rows with 2 row + 1 <= height (north, and the equator row
    /// of an odd height) else -1. North rows: ea = e(top edge), w = v; south rows:
    /// ea = e(bottom edge), w = 1 - v. Both ea and eb are >= 0, so e never comes from a
    /// cancellation (e0 - e0 v at the south pole lost the relative precision that the
    /// pole's tiny sin(theta) = sqrt(e (2 - e)) needs without a fused multiply-add).
    const float* rows = nullptr;
    double dphi = 0;  ///< 2 pi / width
    /// Lat-long guard band: the in-pixel uniforms su, sv are clamped (in float, the same
    /// in the reference and every kernel) to [lo_u, hi_u] x [lo_v, hi_v], a margin larger
    /// than what the float warp of the kernels plus the float lookup of pdf() can err
    /// (bound in env_distribution.cpp). A point is then never within rounding of its
    /// pixel's edge, so every lookup (double reference, each ISA's vector trig) finds the
    /// pixel, and the reference and the kernels never disagree about moving a point. Cube
    /// maps have one too, for the face axes (a texel's own su, sv in its solid-angle warp).
    float lo_u = 0.0f, hi_u = 1.0f, lo_v = 0.0f, hi_v = 1.0f;
    /// Kernels: points with su in [edge_u, 1 - edge_u] and sv in [edge_v, 1 - edge_v]
    /// (edge >= the guard margin, at least 2^-10) skip the lookup check; the others still
    /// run it, as a safety net that the guard band keeps from firing.
    float edge_u = 0.5f, edge_v = 0.5f;
    /// CDF method: the marginal over rows (height + 1 doubles, 0 .. 1 exactly) and the
    /// conditional of each row (width + 1 doubles per row, 0 .. 1 exactly; a row of zero
    /// weight is never chosen).
    const double* row_cdf = nullptr;
    const double* col_cdf = nullptr;
    /// The same cdfs for the kernels' integer search: with C_j = ceil(cdf[j] 2^32) (exact),
    /// the reference's bin for the word u is #{j in 1..bins-1 : C_j <= u}. Each cdf is
    /// stored as P = the power of two >= bins words, word j - 1 = min(C_j, 2^32 - 1) for
    /// j < bins and 2^32 - 1 from bins on (word P - 1 unused), so a branchless search of
    /// log2 P steps counts the same bins for every u below 2^32 - 1. For u = 2^32 - 1 the
    /// saturated words count too: the bin is then cdf_last, the last bin whose C_j < 2^32
    /// (the reference's first bin with cdf[j + 1] > 1 - 2^-32). Marginal: row_thr (row_p
    /// words), row_last; conditional of row r: col_thr + r col_p (col_p words), col_last[r].
    const uint32_t* row_thr = nullptr;
    const uint32_t* col_thr = nullptr;
    const uint32_t* col_last = nullptr;
    uint32_t row_p = 1, col_p = 1, row_last = 0;
    /// Cube faces of kCubeSeriesMin texels or more: the kernels' texel warp is a
    /// third-order series (base/cube_series.h) whose truncation error is below 1e-8 in
    /// face-plane units (8e-9 at 32 texels, falling as n^-5; 2.6e-7 at 16), under the float
    /// rounding; smaller faces run the kernels' float Newton.
    static constexpr uint32_t kCubeSeriesMin = 32;
    /// Level-0 radiance per pixel in index order: 3 floats (r, g, b), or 1 for a grey map;
    /// 3 floats of padding after the last, so 4 floats can be loaded at any pixel.
    const float* radiance = nullptr;
    int rad_channels = 3;
};

}  // namespace batchtex::detail
