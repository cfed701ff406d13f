// batchtex: enums, options and request spans shared by every part of the library.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include "batchtex/export.h"

namespace batchtex {

/// Every error the library reports (bad file, bad option, bad request shape).
/// The message names what is wrong: the file, the key, the value.
class BATCHTEX_API Error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

/// Wrap modes, per axis, with OIIO's names.
enum class Wrap { Black, Clamp, Periodic, Mirror };

/// Filters. point and bilinear and bicubic look up one level (the nearest to the
/// footprint's level of detail, or level 0 with mipmap = false); trilinear blends two
/// levels; aniso probes along the ellipse's major axis; ewa is the elliptical Gaussian.
enum class Filter { Point, Bilinear, Bicubic, Trilinear, Aniso, EWA };

/// Footprint size used for the level of detail (the four norms of the lecture notes).
/// All are scaled so that a Jacobian k*I gives size k:
///   max_abs: max |entry|;  rms: sqrt((|Jx|^2 + |Jy|^2) / 2);
///   det: sqrt(|det J|);    svd: the largest singular value.
/// Auto (the default) is each filter's own: svd for point and bicubic, rms for bilinear
/// and trilinear (resolved_norm; measured across scenes in docs/filters.md).
enum class LevelNorm { MaxAbs, Rms, Det, Svd, Auto };

/// Options of a lookup (OIIO's TextureOpt, trimmed to what batchtex filters use).
struct BATCHTEX_API TextureOpt {
    Filter filter = Filter::Trilinear;
    LevelNorm norm = LevelNorm::Auto;  ///< for point, bilinear, bicubic, trilinear
    float lod_bias = 0.0f;             ///< added to log2(footprint size)
    float anisotropic = 16.0f;         ///< max anisotropy (aniso probes, ewa eccentricity)
    Wrap swrap = Wrap::Periodic;
    Wrap twrap = Wrap::Periodic;
    bool mipmap = true;  ///< false: point, bilinear and bicubic always use level 0
    float fill = 0.0f;   ///< value of channels past the texture's, and of invalid requests
    /// "auto": route each request to the cheapest filter that meets `filter`'s quality.
    /// With lod_bias <= 0, a request whose footprint's major semi-axis (the largest
    /// singular value of its Jacobian in level-0 texels, whatever `norm` is) is at most 1
    /// texel under trilinear, or at most 0.5 texel (magnified 2x or more) under ewa, takes
    /// bilinear on level 0: the same result for trilinear, and for ewa bilinear instead of
    /// EWA's 0.5-texel reconstruction Gaussian. Requests with a larger footprint, every
    /// request of point, bilinear, bicubic and aniso (which blurs magnified footprints as
    /// the truth does), and every request when lod_bias > 0 run `filter` unchanged.
    bool auto_filter = false;
};

/// A batch of requests as structure-of-arrays spans (OIIO/OSL names). s, t are in
/// [0,1] per texture repeat, t = 0 at the top scanline; derivatives are per pixel step.
struct BATCHTEX_API SampleRequests {
    const float* s = nullptr;
    const float* t = nullptr;
    const float* dsdx = nullptr;
    const float* dtdx = nullptr;
    const float* dsdy = nullptr;
    const float* dtdy = nullptr;
    size_t n = 0;
};

// Names, as used on the command line and in files. parse_* throw Error naming the value.
BATCHTEX_API const char* wrap_name(Wrap w) noexcept;
BATCHTEX_API const char* filter_name(Filter f) noexcept;
BATCHTEX_API const char* norm_name(LevelNorm n) noexcept;
BATCHTEX_API Wrap parse_wrap(std::string_view name);  ///< also accepts pbrt's "repeat"
BATCHTEX_API Filter parse_filter(std::string_view name);
BATCHTEX_API LevelNorm parse_norm(std::string_view name);  ///< also "auto"

/// The norm a filter uses for `norm`: `norm` itself, or for Auto the filter's default
/// (svd for point and bicubic, rms for every other filter).
BATCHTEX_API LevelNorm resolved_norm(Filter f, LevelNorm norm) noexcept;

constexpr Filter kAllFilters[] = {Filter::Point,     Filter::Bilinear, Filter::Bicubic,
                                  Filter::Trilinear, Filter::Aniso,    Filter::EWA};
constexpr Wrap kAllWraps[] = {Wrap::Black, Wrap::Clamp, Wrap::Periodic, Wrap::Mirror};
constexpr LevelNorm kAllNorms[] = {LevelNorm::MaxAbs, LevelNorm::Rms, LevelNorm::Det,
                                   LevelNorm::Svd};

}  // namespace batchtex
