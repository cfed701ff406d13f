// batchtex: running a scene for the accuracy-vs-time report. A PreparedScene builds only
// what its SceneDesc calls for, and a SceneRecord says what was built and how long each
// stage took (load, pyramid, requests, truth, planning, sampling, shading).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "report/metrics.h"
#include "report/scene_file.h"

namespace batchtex {

struct StageTime {
    std::string name;
    double seconds = 0;
    std::string detail;  ///< what the stage did, e.g. "procedural checker 1024x1024"
};

/// What a scene run computed, in order, and the flags a test checks.
struct SceneRecord {
    std::vector<StageTime> stages;
    bool moment_maps_built = false;  ///< LEAN moment maps (only with a normal map)
    bool env_distribution_built =
        false;                      ///< env importance distribution (only with an environment)
    bool truth_rendered = false;    ///< the truth was rendered (a cache miss)
    bool truth_cached = false;      ///< the truth came from the cache
    std::vector<std::string> rows;  ///< every row sampled, "engine label"

    /// Adds seconds to the stage (created at the end on first use); detail replaces the old.
    void add(const std::string& stage, double seconds, const std::string& detail = "");
    /// Seconds of a stage, 0 if it never ran.
    double seconds(const std::string& stage) const;
    bool has(const std::string& stage) const;
};

/// Footprint classes of a request, from its ellipse in level-0 texels: magnified (major
/// semi-axis <= 1 texel), anisotropic (major > kAnisotropicRatio minor), else isotropic
/// (minified, at most 4:1: where one trilinear lookup is within 2x of the footprint).
constexpr float kAnisotropicRatio = 4.0f;
constexpr int kNumClasses = 3;
constexpr const char* kClassNames[kNumClasses] = {"magnified", "isotropic", "anisotropic"};
/// Distance bands: the textured pixels split in thirds by distance from the camera.
constexpr int kNumBands = 3;
constexpr const char* kBandNames[kNumBands] = {"near", "mid", "far"};

class PreparedScene {
  public:
    /// Builds the texture (generated or loaded), its pyramid, the geometry, the requests
    /// and their classes; a normal map's moment maps and an environment's distribution
    /// only when the scene has them. Records each stage in rec.
    PreparedScene(const SceneDesc& desc, SceneRecord& rec);
    ~PreparedScene();
    PreparedScene(PreparedScene&&) noexcept;

    const SceneDesc& desc() const noexcept;
    const MipPyramid& texture() const noexcept;
    const GeometryMapping& mapping() const noexcept;
    const RequestArrays& all() const noexcept;   ///< one per pixel (hit = 0 where missed)
    const RequestArrays& hits() const noexcept;  ///< the hit pixels only
    /// Per hit: footprint class and distance band.
    const std::vector<uint8_t>& footprint_class() const noexcept;
    const std::vector<uint8_t>& band() const noexcept;
    /// Largest distance in band b (world units).
    double band_limit(int b) const noexcept;
    /// The scene's key plus a hash of the texture's texels: what the truth depends on.
    std::string truth_key() const;
    /// A run's lookup options with the scene's wrap modes.
    TextureOpt texture_opt(const RunSpec& run) const;
    /// Channels compared against the truth (RGB, fewer for a 1- or 2-channel texture).
    int compared_channels() const noexcept;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The truth of a prepared scene: read from cache_dir/truth-HASH.exr when that exists
/// with the right size (HASH of truth_key()), else rendered and written there. An empty
/// cache_dir renders without caching.
Image scene_truth(const PreparedScene& sc, const std::string& cache_dir, bool progress,
                  SceneRecord& rec);
/// The cache file scene_truth uses.
std::string truth_cache_file(const PreparedScene& sc, const std::string& cache_dir);

struct ErrorBreakdown {
    ErrorStats all;
    ErrorStats by_class[kNumClasses];
    ErrorStats by_band[kNumBands];
};
/// img against the truth over the hit pixels, in total and per class and band.
ErrorBreakdown score(const PreparedScene& sc, const Image& img, const Image& truth);

struct RowResult {
    std::string engine;    ///< "batchtex" or "oiio"
    std::string label;     ///< e.g. "ewa", "aniso a=4", "aniso16"
    std::string settings;  ///< every setting
    double ns_per_sample = 0;
    ErrorBreakdown error;
    Image image;
    /// Stochastic rows: the variance of a pixel's estimate (mean over the textured pixels
    /// and compared channels of (a - b)^2 / 2 for two runs with different seeds); -1 for
    /// deterministic rows.
    double variance = -1;
    int stochastic = 0;  ///< K draws per pixel of a stochastic row, 0 for the others
    bool limit = false;  ///< a shaded scene's K -> infinity row (run_shaded_limit)
};

/// Writes float[nchannels][req.n] results of the texture for req.
using SampleFn = std::function<void(const SampleRequests& req, float* result)>;

/// One row: fn runs once untimed (warm-up), then `repeat` timed runs, the median taken;
/// its image (shaded) is scored against the truth. Records sampling and shading.
/// one_thread: fn runs on the calling thread only, so it is timed by the thread's CPU time
/// (robust to other load on a shared machine); otherwise by wall time.
RowResult run_row(const PreparedScene& sc, const Image& truth, const std::string& engine,
                  const std::string& label, const std::string& settings, const SampleFn& fn,
                  int repeat, bool progress, SceneRecord& rec, bool one_thread);

/// A batchtex row for a run; also records the planner's classification time (planning),
/// for runs the planner plans. A stochastic run (run.stochastic = K) averages K draws per
/// pixel and measures its variance; in a scene with shading every row's texture values are
/// shaded, a stochastic row's draw by draw before averaging (filtering after shading).
RowResult run_batchtex(const PreparedScene& sc, const Image& truth, const RunSpec& run, int repeat,
                       bool progress, SceneRecord& rec);

/// The limit of a stochastic run as K grows, in a scene with shading: the exact filter of
/// the run on the pyramid whose every level is the scene pyramid's texels shaded (a draw
/// returns a texel of the pyramid with its weight, so the mean of its shaded values tends
/// to this), shaded nothing more. Label "limit F" (F the run's filter and settings).
RowResult run_shaded_limit(const PreparedScene& sc, const Image& truth, const RunSpec& run,
                           int repeat, bool progress, SceneRecord& rec);

/// The rows of a scene with a normal map (LEAN): for each run, "naive FILTER"
/// (filtered normals, renormalised) and "lean FILTER" (LEAN moment maps), scored against a
/// supersampled truth of the shading, which `truth` holds. Builds the moment maps
/// (rec.moment_maps_built). Throws Error where the build has no LEAN.
struct LeanRows {
    std::vector<RowResult> rows;
    Image truth;
};
LeanRows run_lean_rows(const PreparedScene& sc, int repeat, bool progress, SceneRecord& rec);

/// The rows of a scene with an environment (IBL): for each run, "ibl FILTER": the
/// background is the environment looked up by camera ray with the run's filter, the
/// geometry is Lambertian with the texture (same filter) as albedo, lit by irradiance from
/// `environment.samples` importance samples per pixel. The truth (`truth`): the albedo
/// truth and the background truth of the supersampled renderer, the albedo lit by a
/// reference irradiance of 32x the samples at the pixel centre. Builds the environment's
/// distribution (rec.env_distribution_built). The truth is cached in cache_dir (as
/// scene_truth does, keyed also by the environment's texels; "" = no cache).
struct IblRows {
    std::vector<RowResult> rows;
    Image truth;
};
IblRows run_ibl_rows(const PreparedScene& sc, const std::string& cache_dir, bool progress,
                     SceneRecord& rec);

/// Indices of the rows of `engine` ("" = every row) on their Pareto front of (time,
/// RMSE): no other such row is at most as slow and at most as wrong and better in one.
/// Sorted by time.
std::vector<size_t> pareto_front(const std::vector<RowResult>& rows, const std::string& engine);

/// Rows of engine `of` that no row of engine `by` dominates (one that is faster and at
/// most as wrong in RMSE). Empty: `by`'s front dominates `of`'s.
std::vector<size_t> undominated_rows(const std::vector<RowResult>& rows, const std::string& by,
                                     const std::string& of);

}  // namespace batchtex
