// batchtex: environment-map files in every layout, and resampling between layouts.
//
// Layouts (names as on the command line), all in direction.h's convention:
//   latlong     equirectangular, any size (2:1 usual)
//   cube        six square files: a filename pattern whose '%' is replaced by
//               px, nx, py, ny, pz, nz (faces +x, -x, +y, -y, +z, -z)
//   hcross      4:3 horizontal cross: -x +z +x -z across the middle row, +y above +z and
//               -y below it, every face upright (as direction.h's face table unfolds)
//   vcross      3:4 vertical cross: +y on top, -x +z +x in the second row, -y below +z,
//               and -z below -y turned 180 degrees (so its edge meets -y's)
//   hstrip      6:1, faces +x -x +y -y +z -z left to right, upright
//   vstrip      1:6, the same order top to bottom
//   exrcube     OpenEXR's cube map (the file's `envmap` attribute, which loading detects):
//               1:6, faces +x -x +y -y +z -z top to bottom, each as seen from inside the
//               cube (so mirrored against direction.h's faces: +-x and +-z left-right,
//               +-y top-bottom), and sampled edge to edge: n pixels a face put their
//               centres at the face's edges, n - 1 texel steps apart (ImfEnvmap.h). It is
//               read as a cube of n - 1 texels a face, each the mean of the 2 x 2 file
//               pixels around its centre, and written with n + 1 samples a face, each a
//               bilinear lookup at its direction (so a round trip blurs).
//   mirrorball, spheremap, angular   the disc layouts of env_layouts.h (square images)
// Cross cells that hold no face are written black and ignored on reading.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "batchtex/envmap.h"
#include "batchtex/export.h"
#include "batchtex/image.h"

namespace batchtex {

enum class EnvFormat {
    Auto,
    LatLong,
    CubeFiles,
    HCross,
    VCross,
    HStrip,
    VStrip,
    MirrorBall,
    SphereMap,
    Angular,
    ExrCube
};

BATCHTEX_API const char* env_format_name(EnvFormat f) noexcept;
/// Throws Error naming the value and the accepted names.
BATCHTEX_API EnvFormat parse_env_format(std::string_view name);
BATCHTEX_API bool is_cube_format(EnvFormat f) noexcept;
BATCHTEX_API bool is_disc_format(EnvFormat f) noexcept;

/// An environment in any layout: an EnvMap (lat-long or cube) or a disc image.
struct BATCHTEX_API EnvImage {
    EnvFormat format = EnvFormat::LatLong;  ///< LatLong, a cube format, or a disc format
    EnvMap map;                             ///< lat-long and cube formats
    MipPyramid disc;                        ///< disc formats (square)

    bool is_disc() const noexcept { return is_disc_format(format); }
    int nchannels() const noexcept { return is_disc() ? disc.nchannels() : map.nchannels(); }
    /// Filtered lookup by direction, as EnvMap::lookup. Disc layouts: the footprint comes
    /// from central differences (in double, a 1e-4 rad step) of the exact direction ->
    /// image mapping; the image is clamped at its border, and texels outside the disc
    /// (black in a photograph's crop, or whatever it holds) enter footprints at the rim.
    void lookup(const TextureOpt& opt, const EnvRequests& req, int nchannels, float* result,
                const SampleConfig& config = {}) const;
    /// Sum of radiance x exact solid angle of channel c (disc pixels: the solid angle of
    /// the part of the pixel inside the disc, integrated on a 16 x 16 grid per pixel).
    double power(int c) const;
};

/// The layout an image's size implies: 2:1 and any size not listed -> latlong, 4:3 ->
/// hcross, 3:4 -> vcross, 6:1 -> hstrip, 1:6 -> vstrip; square is ambiguous (a disc
/// layout or a square lat-long) and throws Error asking for the layout, naming the file.
BATCHTEX_API EnvFormat detect_env_format(int width, int height, const std::string& filename);

/// Loads an environment in `fmt` (Auto: a filename with '%' is CubeFiles, an OpenEXR file
/// marked as a cube map ExrCube, else from the aspect ratio; a file of another format
/// marked as a cube-face environment is an Error, since its face layout is not
/// OpenEXR's). Throws Error naming the file and the problem (unreadable, a size that does
/// not fit the layout, mismatched cube faces).
BATCHTEX_API EnvImage load_env(const std::string& filename, EnvFormat fmt = EnvFormat::Auto,
                               const LoadOptions& opt = {});
/// As load_env for lat-long and cube layouts. A disc layout is resampled to a lat-long
/// map of 2N x N (N the disc's size) with ewa.
BATCHTEX_API EnvMap load_envmap(const std::string& filename, EnvFormat fmt = EnvFormat::Auto,
                                const LoadOptions& opt = {});

/// Writes in `fmt` (Auto: env.format). A cube map can be written in every cube format,
/// a lat-long map only as latlong, a disc image only in its own format: use convert_env
/// first to change layout. CubeFiles needs a '%' in the filename.
BATCHTEX_API void write_env(const std::string& filename, const EnvImage& env,
                            EnvFormat fmt = EnvFormat::Auto);

/// A cube map packed into one image of a cross or strip layout, and back (Error naming
/// `filename` when the image's size does not fit). ExrCube resamples (see the layouts
/// above): unpacking needs faces of 2 pixels or more.
BATCHTEX_API Image pack_cube(const EnvMap& cube, EnvFormat fmt);
BATCHTEX_API std::array<Image, 6> unpack_cube(const Image& img, EnvFormat fmt,
                                              const std::string& filename);

/// The default output size of a conversion: cube face n = W / 4 from lat-long W, 2N / 4
/// from a disc N; lat-long W = 4n from a cube n, 2N from a disc N (height W / 2); disc
/// N = H from a lat-long H, 2n from a cube n.
BATCHTEX_API int default_env_size(const EnvImage& in, EnvFormat to);

/// Resamples `in` to layout `to` (size: lat-long width; cube face; disc diameter; <= 0:
/// default_env_size; latlong_height <= 0: width / 2). Every output texel's direction and
/// its differentials (central differences of the exact output mapping, one output texel
/// step) go through in.lookup() with opt. Disc pixels outside the disc are 0, except a
/// ring of 3 pixels past the rim, which holds the rim's value (so partial rim pixels and
/// footprints reaching past the rim see the rim's radiance, not black).
BATCHTEX_API EnvImage convert_env(const EnvImage& in, EnvFormat to, int size, const TextureOpt& opt,
                                  const SampleConfig& config = {}, int latlong_height = 0);

/// Differences between two environments of the same layout and size.
struct BATCHTEX_API EnvDifference {
    double rmse = 0;      ///< solid-angle-weighted RMS difference over all channels
    double mean = 0;      ///< solid-angle-weighted mean of `a` over all channels
    double rel_rmse = 0;  ///< rmse / mean
    double max_abs = 0;   ///< largest texel difference counted
};
/// Counts only texels whose centre direction is within max_angle (radians) of +z, e.g.
/// to leave out the blind spot of a mirror ball round trip.
BATCHTEX_API EnvDifference compare_env(const EnvImage& a, const EnvImage& b,
                                       double max_angle = kPi);

}  // namespace batchtex
