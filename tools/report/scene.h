// batchtex: scenes that turn image pixels into texture requests, with the exact mapping
// the supersampled truth needs.
#pragma once

#include <string>
#include <vector>

#include "batchtex/image.h"
#include "batchtex/requests.h"
#include "batchtex/types.h"

namespace batchtex {

/// Only the requests whose pixel hit the geometry, with `pixel` set.
RequestArrays compact_hits(const RequestArrays& all);

/// An image from results of compacted requests (float[nc][hits.s.size()]): each hit pixel
/// gets its result, every other pixel the background.
Image compose_image(const RequestArrays& hits, const float* result, int nchannels,
                    const std::vector<float>& background);

/// An image-to-texture mapping: what a scene must tell the truth renderer.
class SceneMapping {
  public:
    virtual ~SceneMapping() = default;
    virtual int width() const = 0;
    virtual int height() const = 0;
    /// (s, t) at a point of the image plane, in pixels ((0, 0) is the top-left corner,
    /// pixel centres at i + 0.5), exactly (no linearisation). false if the point misses.
    virtual bool map(double x, double y, double& s, double& t) const = 0;
    /// Colour of points that miss (nchannels floats).
    virtual const std::vector<float>& background() const = 0;
};

/// The infinite ground plane of the lecture notes: a pinhole camera above a plane y = 0,
/// pitched down toward the horizon, the plane textured with a repeating procedural
/// checkerboard with thin grid lines. One image holds magnification (bottom rows),
/// isotropic minification and extreme anisotropy (toward the horizon).
/// The texture runs along world x (s) and z, away from the camera (t).
class GroundPlane : public SceneMapping {
  public:
    struct Params {
        int width = 640, height = 400;
        double camera_height = 1.0;
        double pitch_deg = 20.0;  ///< down from horizontal
        double vfov_deg = 60.0;   ///< vertical field of view
        int texture_size = 1024;  ///< texels per side of the procedural texture
        int checks = 32;          ///< checks per texture side
        int line_width = 2;       ///< grid line width in texels
        /// At the bottom-centre pixel one texel spans this many pixels (4: 4x magnified).
        double magnification = 4.0;
    };
    GroundPlane() : GroundPlane(Params{}) {}
    explicit GroundPlane(const Params& p);

    const Params& params() const { return p_; }
    int width() const override { return p_.width; }
    int height() const override { return p_.height; }
    bool map(double x, double y, double& s, double& t) const override;
    const std::vector<float>& background() const override { return background_; }

    /// Analytic derivatives (dsdx, dtdx, dsdy, dtdy) at an image point; false if it misses.
    bool derivatives(double x, double y, double d[4]) const;
    /// Requests at every pixel centre; s and t reduced to [0, 1) (in double, so the float
    /// keeps full precision near the horizon: the texture is periodic).
    RequestArrays requests() const;
    /// The procedural texture: RGBA float, texture_size^2.
    const Image& texture() const { return texture_; }
    /// World units per texture repeat.
    double period() const { return period_; }
    /// A string naming every parameter, for cache keys.
    std::string key() const;

  private:
    bool ray(double x, double y, double dir[3]) const;
    Params p_;
    double period_ = 1.0;
    Image texture_;
    std::vector<float> background_;
};

/// Checkerboard with grid lines, RGBA float (alpha 1), size x size texels, periodic.
Image checkerboard_texture(int size, int checks, int line_width);

}  // namespace batchtex
