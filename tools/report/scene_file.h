// batchtex: scene files. A scene is what the accuracy-vs-time report renders: a camera, an
// image size, one geometry from a built-in set, a texture, the lookup options, optionally
// a normal map (LEAN) and an environment (IBL), and the filter settings to compare.
// The schema is documented at the top of tools/report/scene_file.cpp and in README.md.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "batchtex/image.h"
#include "batchtex/isa.h"
#include "batchtex/requests.h"
#include "batchtex/types.h"

#include "report/scene.h"

namespace batchtex {

/// A pinhole camera. The view direction comes from look_at, or else from pitch (down from
/// horizontal) and yaw (turning from +z toward +x). World +y is up.
struct CameraDesc {
    std::array<double, 3> position{0.0, 1.0, 0.0};
    std::optional<std::array<double, 3>> look_at;
    double pitch_deg = 20.0;
    double yaw_deg = 0.0;
    double vfov_deg = 60.0;
};

enum class GeometryType { InfinitePlane, TiltedPlane, Sphere, ScreenQuad };

struct GeometryDesc {
    GeometryType type = GeometryType::InfinitePlane;
    // Planes: the plane through `point` with `normal` (infinite_plane: y = 0, normal +y).
    // The texture's s axis is the world x axis projected into the plane (z if the plane
    // is perpendicular to x), t = s x normal, both turned by texture_rotation_deg.
    std::array<double, 3> point{0.0, 0.0, 0.0};
    std::array<double, 3> normal{0.0, 1.0, 0.0};
    double texture_rotation_deg = 0.0;
    /// World units per texture repeat; 0 = calibrated from `magnification`.
    double period = 0.0;
    /// With period 0: one texel spans this many pixels at the bottom-centre pixel.
    double magnification = 4.0;
    // Sphere: centre and radius; s runs `repeats[0]` times around (azimuth from -z toward
    // +x), t `repeats[1]` times from the north (+y) pole to the south pole.
    std::array<double, 3> center{0.0, 1.0, 4.0};
    double radius = 1.0;
    std::array<double, 2> repeats{4.0, 2.0};
    // Screen quad: covers the image; texels of level 0 per pixel step, and the texture
    // point (s, t) at the image centre.
    double texels_per_pixel = 1.0;
    std::array<double, 2> quad_center{0.5, 0.5};
};

enum class TextureType { Checker, ZonePlate, Noise, WhiteNoise, File };

struct TextureDesc {
    TextureType type = TextureType::Checker;
    int size = 1024;  ///< procedural: texels per side
    // checker
    int checks = 32;
    int line_width = 2;
    // zone plate: 0.5 + 0.5 cos(pi k r^2 / size), r in texels from the centre; the local
    // frequency reaches max_frequency cycles/texel at the middle of each edge.
    double max_frequency = 0.5;
    // noise: sum of `waves` cosines per channel with integer frequency vectors of length in
    // [band[0], band[1]] cycles per texture side (so it tiles), random phases.
    std::array<double, 2> band{4.0, 64.0};
    int waves = 48;
    uint64_t seed = 1;  ///< noise and white_noise
    // white_noise: every texel's R, G, B independent and uniform in [0, 1) (power up to the
    // texel Nyquist limit, where probe spacing and level choice show their aliasing).
    // file (resolved against the scene file's folder)
    std::string path;
    bool linearize_srgb = true;
};

/// LEAN shading: the bumps filter into roughness. The LEAN scene is the ground
/// plane (geometry infinite_plane, camera given by height and pitch) under a directional
/// light; its rows are each run's filter with naive filtered normals and with LEAN.
struct NormalMapDesc {
    std::string type = "bumps";  ///< "bumps" (procedural height field) or "file"
    std::string path;            ///< file: a normal map (Unorm integer or Signed float)
    bool flip_y = false;         ///< file: green points up (OpenGL style)
    int size = 512;              ///< bumps: texels per side
    uint64_t seed = 1;           ///< bumps
    double roughness = 0.05;     ///< Beckmann base roughness alpha
    double f0 = 0.9;             ///< Schlick reflectance at normal incidence
    std::array<double, 3> light_direction{0.0, 0.25, 1.0};  ///< world, toward the light
    double irradiance = 0.25;
};

/// Image-based lighting: the environment is the background (filtered lookups
/// by direction) and lights the geometry through importance sampling.
struct EnvironmentDesc {
    std::string type = "sky";  ///< "sky" (procedural: gradient, ground, sun) or "file"
    std::string path;          ///< file: a lat-long or cube map
    int width = 512;           ///< sky: lat-long width (height = width / 2)
    double sun = 1e3;          ///< sky: sun radiance over the sky's mean
    double sun_size_deg = 2;   ///< sky: sun diameter
    int samples = 16;          ///< importance-sampled light samples per pixel
    double intensity = 1.0;
};

/// A nonlinear shading function of the texture, applied to every channel: the shaded scene
/// compares shading the filtered texture with stochastic filtering, shading each draw,
/// against the supersampled truth of the shaded texture.
struct ShadingDesc {
    enum class Type { Threshold, Power } type = Type::Threshold;
    double level = 0.5;      ///< threshold: v > level gives 1, else 0
    double exponent = 32.0;  ///< power: max(v, 0)^exponent
    float operator()(float v) const;
    const char* name() const noexcept;  ///< "threshold" or "power"
};

/// One row of the report: a filter and its settings.
struct RunSpec {
    TextureOpt opt;  ///< filter, auto routing, norm, lod bias, anisotropic (wrap from the scene)
    Isa isa = Isa::Auto;
    int threads = 1;
    /// Stochastic filtering with this many draws per pixel (K spp); 0 = the exact filter.
    int stochastic = 0;
    /// The texture held in another texel format for this row, its levels rounded from the
    /// scene's: "half", "uint16", "uint8" (linear), "uint8srgb" (sRGB codes, decoded in the
    /// kernels) or "float"; empty: the texture as loaded.
    std::string storage;
    /// "ewa", "auto:ewa", ..., with the settings that differ from the defaults, e.g.
    /// "aniso a=4" or "trilinear norm=svd t=2".
    std::string label() const;
    /// Every setting: "norm=rms aniso=16 bias=0 isa=auto threads=1".
    std::string settings() const;
};

struct SceneDesc {
    std::string name = "groundplane";
    std::string file;  ///< the file it came from ("" for the built-in)
    int width = 640, height = 400;
    CameraDesc camera;
    GeometryDesc geometry;
    TextureDesc texture;
    Wrap swrap = Wrap::Periodic, twrap = Wrap::Periodic;
    /// Colour where the geometry is missed; empty = the texture's mean.
    std::vector<float> background;
    std::optional<NormalMapDesc> normal_map;
    std::optional<EnvironmentDesc> environment;
    std::optional<ShadingDesc> shading;
    int truth_samples = 512;
    uint64_t truth_seed = 1;
    int repeat = 5;  ///< timing runs per row (median)
    std::vector<RunSpec> runs;

    /// Every field that changes the truth, as one canonical string (a cache key).
    std::string key() const;
};

/// Parses and validates a scene. Throws Error "FILE:LINE: KEY: what is wrong" naming the
/// key path (e.g. runs[2].filter), the bad value and the line. `file` names the text in
/// messages and is where relative texture paths are resolved from.
SceneDesc parse_scene(const std::string& text, const std::string& file);
/// Reads and parses a scene file.
SceneDesc load_scene(const std::string& path);
/// The built-in ground plane of the lecture notes (tools/scenes/ground_plane.json is the
/// same scene).
SceneDesc builtin_scene();
/// The default rows: every filter with default settings, then auto:ewa, then trilinear on
/// the texture held as half and as 8-bit sRGB codes.
std::vector<RunSpec> default_runs();

const char* geometry_name(GeometryType g) noexcept;
const char* texture_type_name(TextureType t) noexcept;

/// A geometry seen through a camera: the exact image-to-texture mapping of SceneMapping
/// plus exact derivatives and the distance from the camera.
class GeometryMapping : public SceneMapping {
  public:
    int width() const override { return width_; }
    int height() const override { return height_; }
    const std::vector<float>& background() const override { return background_; }
    void set_background(std::vector<float> bg) { background_ = std::move(bg); }

    /// Exact derivatives (dsdx, dtdx, dsdy, dtdy) of map() at an image point; false if it
    /// misses.
    virtual bool derivatives(double x, double y, double d[4]) const = 0;
    /// Distance from the camera to the surface point (world units); false if it misses.
    virtual bool distance(double x, double y, double& dist) const = 0;
    /// Unit surface normal (world, facing the camera) at an image point; false if it
    /// misses or the geometry has none (the screen quad).
    virtual bool normal(double x, double y, double n[3]) const = 0;
    /// The camera ray direction (world, not normalised) through an image point and its
    /// derivatives per pixel step in x and y; false for the screen quad.
    virtual bool ray(double x, double y, double dir[3], double ddx[3], double ddy[3]) const = 0;

    /// Requests at every pixel centre; a periodic (mirror) axis reduced to [0, 1) ([0, 2))
    /// in double, so the float keeps its precision far from the origin.
    RequestArrays requests(Wrap swrap, Wrap twrap) const;

  protected:
    GeometryMapping(int w, int h) : width_(w), height_(h) {}
    int width_, height_;
    std::vector<float> background_;
};

/// The geometry of a scene; texture_size is level 0's width (for the magnification
/// calibration). Throws Error if the camera sees nothing to calibrate on.
std::unique_ptr<GeometryMapping> make_geometry(const SceneDesc& scene, int texture_width,
                                               int texture_height);

/// The scene's texture at level 0 (procedural), or its file's levels (file).
MipPyramid make_texture(const SceneDesc& scene);

/// A procedural texture's level 0 (Error for a file texture).
Image procedural_texture(const TextureDesc& t);
/// A procedural sun-and-sky lat-long environment (RGB, width x width/2): a blue gradient
/// above the horizon, a patterned ground below, a sun disc of sun_size_deg whose radiance
/// is about `sun` times the sky's mean.
Image sky_environment(int width, double sun, double sun_size_deg);
/// Procedural textures, RGBA float, size x size.
Image zone_plate_texture(int size, double max_frequency);
Image noise_texture(int size, double band_lo, double band_hi, int waves, uint64_t seed);
Image white_noise_texture(int size, uint64_t seed);

}  // namespace batchtex
