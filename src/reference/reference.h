// Scalar reference filters: plain, one request at a time, obviously right. The SIMD
// kernels are tested against these. Built with -ffp-contract=off.
#pragma once

#include "batchtex/footprint.h"
#include "batchtex/image.h"
#include "batchtex/types.h"

#include "base/filter_limits.h"
#include "base/footprint_math.h"

namespace batchtex::reference {

// The limits the kernels share (base/filter_limits.h).
using base::kEwaCutoff;
using base::kEwaMaxAxis;
using base::kEwaMaxAxisTop;
using base::kFarCoord;
using base::kMaxAnisotropy;

struct Request {
    float s, t, dsdx, dtdx, dsdy, dtdy;
};

/// Reduces a coordinate for its wrap mode before it is scaled to texels: periodic to
/// [0, 1], mirror to [0, 1] by reflection (exact in float), clamp and black to
/// [-kFarCoord, 1 + kFarCoord].
float reduce_coord(float s, Wrap w) noexcept;
/// Reduces a request's s, t and reflects its Jacobian with them (fpm::reduce_request):
/// what aniso and ewa, whose footprints have a direction, start from.
void reduce_request(float& s, float& t, Jacobian& j, const TextureOpt& opt) noexcept;
/// The lower level and the blend toward the next for a footprint, from the pyramid's
/// real level sizes (fpm::split_real_level); lod_at(j, ks, kt) is the footprint's level of
/// detail for a Jacobian j in nominal texels, its s and t axes scaled by ks and kt from
/// level-0 texels (1, 1 for j itself).
template <class LodAt>
void split_real_level(const MipPyramid& tex, const Jacobian& j, LodAt&& lod_at, int& level,
                      float& frac) noexcept;
/// Texel index i wrapped into [0, n), or -1 when it lies outside under black wrap.
int wrap_index(int i, int n, Wrap w) noexcept;
/// max anisotropy from the option, in [1, kMaxAnisotropy] (NaN gives 1).
float max_anisotropy(const TextureOpt& opt) noexcept;

/// The slope of reduce_coord at s: +-1 (mirror's reflection), 0 where clamp and black
/// clamp s at +-kFarCoord (fpm::coord_slope). A result's derivative in the reduced
/// coordinate times this is its derivative in s.
float coord_slope(float s, Wrap w) noexcept;

/// Accumulates w * texel(x, y) of a level into acc[0..nc) (black wrap outside adds
/// nothing). A zero weight adds nothing even for a NaN texel.
void add_texel(const ImageView& lv, int x, int y, const TextureOpt& opt, float w,
               float* acc) noexcept;

/// Bilinear lookup on one level (s, t not yet reduced). out[0..nc). With ds and dt (both
/// or neither), also the result's derivatives in s and t (per unit s, t) to ds[0..nc),
/// dt[0..nc).
void bilinear_at(const MipPyramid& tex, int level, float s, float t, const TextureOpt& opt,
                 float* out, float* ds = nullptr, float* dt = nullptr) noexcept;
/// Trilinear lookup: bilinear on `level`, blended by frac toward the next level.
void trilinear_at(const MipPyramid& tex, int level, float frac, float s, float t,
                  const TextureOpt& opt, float* out, float* ds = nullptr,
                  float* dt = nullptr) noexcept;
/// The level point, bilinear and bicubic use: the nearest to the level of detail.
int nearest_level(const MipPyramid& tex, const TextureOpt& opt, const Request& r) noexcept;

/// Aniso's footprint decisions for a request (shared with its stochastic draw): the
/// reduced centre, the level-0 ellipse, the lower level and the blend toward the next, the
/// two levels' probe counts and the line's spread sd in level-0 texels.
struct AnisoSetup {
    float s, t;
    float major, minor, du, dv;  ///< the ellipse (fpm::Ellipse's fields)
    int level;
    float frac, lower, upper, sd;
};
AnisoSetup aniso_setup(const MipPyramid& tex, const TextureOpt& opt, const Request& r) noexcept;

/// Trilinear's level and blend for a request (shared with its stochastic draw).
void trilinear_level(const MipPyramid& tex, const TextureOpt& opt, const Request& r, int& level,
                     float& frac) noexcept;

/// EWA's footprint decisions (shared with its stochastic draw): the reduced centre, the
/// ellipse with its minor axis capped by the anisotropy limit, the lower level and blend.
struct EwaSetup {
    float s, t, major, minor, du, dv;
    int level;
    float frac;
};
EwaSetup ewa_setup(const MipPyramid& tex, const TextureOpt& opt, const Request& r) noexcept;

// The filters. out has tex.nchannels() floats; the request's s, t are finite. With ds and
// dt (both or neither), also the result's derivatives in s and t, tex.nchannels() floats
// each: of the filter with its footprint decisions (level, blend, probe counts, ellipse)
// held, as they depend on the Jacobian only.
void point(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out,
           float* ds = nullptr, float* dt = nullptr) noexcept;
void bilinear(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out,
              float* ds = nullptr, float* dt = nullptr) noexcept;
void bicubic(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out,
             float* ds = nullptr, float* dt = nullptr) noexcept;
void trilinear(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out,
               float* ds = nullptr, float* dt = nullptr) noexcept;
void aniso(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out,
           float* ds = nullptr, float* dt = nullptr) noexcept;
void ewa(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out,
         float* ds = nullptr, float* dt = nullptr) noexcept;

template <class LodAt>
void split_real_level(const MipPyramid& tex, const Jacobian& j, LodAt&& lod_at, int& level,
                      float& frac) noexcept {
    const int w = tex.width(), h = tex.height();
    float l;
    fpm::split_real_level(
        lod_at(j, 1.0f, 1.0f), tex.nlevels(),
        [&](float L) {
            const float kx = fpm::level_scale(w, int(L), tex.nlevels()),
                        ky = fpm::level_scale(h, int(L), tex.nlevels());
            return lod_at(Jacobian{j.ux * kx, j.vx * ky, j.uy * kx, j.vy * ky}, kx, ky);
        },
        l, frac);
    level = int(l);
}

}  // namespace batchtex::reference
