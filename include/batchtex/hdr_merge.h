// batchtex: HDR images from bracketed exposures (Debevec & Malik 1997).
//
// A stack of 8- or 16-bit exposures of a static scene, each with its exposure time, is
// merged into one linear radiance image. The camera's response is recovered from the stack
// itself (the g(z) least squares of Debevec & Malik, with its smoothness term and hat
// weighting), or taken as linear for RAW-like inputs. See README "HDR from brackets".
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "batchtex/export.h"
#include "batchtex/image.h"
#include "batchtex/types.h"

namespace batchtex {

/// One exposure of a bracket: the integer codes exactly as stored (no sRGB decode, no
/// rescaling), colour channels only (an alpha channel is dropped).
struct BATCHTEX_API Exposure {
    int width = 0;
    int height = 0;
    int nchannels = 0;            ///< colour channels, 1..4
    int bits = 8;                 ///< 8 or 16
    std::vector<uint16_t> codes;  ///< interleaved, row 0 at the top
    double time = 0;              ///< exposure time in seconds; 0 = unknown
    double fnumber = 0;           ///< EXIF FNumber, 0 = unknown (not used by the merge)
    double iso = 0;               ///< EXIF ISOSpeedRatings, 0 = unknown (not used either)
    std::string name;             ///< file name (or a label), used in messages

    int max_code() const noexcept { return bits == 16 ? 65535 : 255; }
    uint16_t code(int x, int y, int c) const {
        return codes[(size_t(y) * width + x) * nchannels + c];
    }
};

/// Loads one exposure with its codes as stored: the file must hold unsigned 8- or 16-bit
/// integers (float, half or 32-bit data is an Error). time is EXIF ExposureTime (OIIO's
/// "ExposureTime" attribute) when the file has one, else 0. Throws Error naming the file.
BATCHTEX_API Exposure load_exposure(const std::string& filename);

/// Writes an exposure's codes as they are (8- or 16-bit; PNG, TIFF, ...), with its time as
/// the "ExposureTime" attribute when time > 0 (formats that carry EXIF keep it).
BATCHTEX_API void write_exposure(const std::string& filename, const Exposure& e);

/// Parses one exposure time: "0.004", "1/250" or "4" (seconds). Throws Error naming it.
BATCHTEX_API double parse_exposure_time(const std::string& text);

struct BATCHTEX_API HdrMergeOptions {
    /// The response is known to be linear (RAW-like data): code z at time t means radiance
    /// z / (mid_code * t), mid_code as in ResponseCurve; no recovery.
    bool linear = false;
    /// Debevec's lambda, normalised so that it does not depend on the number of samples
    /// or of knots: the smoothness term's total weight is smoothness x the data term's
    /// total weight, spread over the knots (so 1 weighs one knot's curvature like one
    /// knot's data), with the curvature measured as the second difference over 1/255 of
    /// the code range (the default 256 knots' spacing) whatever `knots` is.
    /// Brackets in equal steps leave g free up to a wave of the step's period (Debevec's
    /// equations only link codes a step apart): the smoothness term is what fixes it, so
    /// the default is strong.
    double smoothness = 300.0;
    /// Knots of the tabulated curve: 256 (one per code of an 8-bit image). 16-bit codes
    /// fall between knots and are fitted and evaluated by linear interpolation.
    int knots = 256;
    /// Codes at or below dark_level x max_code are under the noise floor, codes at or
    /// above saturation_level x max_code saturated: both get weight 0. After a camera's
    /// tone curve the noise of the lowest codes is many codes wide (the curve is steepest
    /// there), hence a floor at 5% of full scale (code 12.75 of 255) for a recovered
    /// response: with 1% the synthetic bracket's largest response error is 0.19 ln units
    /// (at the low codes), with 5% 0.0115. Linear data has no tone curve to stretch its noise:
    /// 0.5%. A negative value means that choice (see dark_level_of).
    double dark_level = -1;
    double saturation_level = 0.99;
    /// Pixel locations taken per (exposure, knot) bin for the fit; 0 = default (2).
    int samples_per_bin = 0;
};

/// The dark level in use: opt.dark_level, or if negative 0.05 (recovered response) or
/// 0.005 (linear).
inline double dark_level_of(const HdrMergeOptions& opt) noexcept {
    return opt.dark_level >= 0 ? opt.dark_level : (opt.linear ? 0.005 : 0.05);
}

/// The trust weight of a code: a hat rising from 0 at the noise floor to 1 half way to
/// saturation and back to 0 at saturation (0 outside).
BATCHTEX_API double exposure_weight(double code, int max_code, const HdrMergeOptions& opt) noexcept;

/// A camera response: g(z) = ln(relative exposure) per channel, tabulated at knots
/// spread evenly over [0, max_code], linearly interpolated between them.
/// Scale: g = 0 at the middle knot (code 128 of 255, 32896 of 65535) in every channel, so
/// a pixel that shows the middle code in an exposure of t seconds has radiance 1/t.
struct BATCHTEX_API ResponseCurve {
    int nchannels = 0;
    int knots = 0;
    int max_code = 255;
    bool linear = false;
    std::vector<double> g;             ///< [channel * knots + knot]; unused when linear
    size_t samples = 0;                ///< pixel locations in the fit
    std::vector<double> rms_residual;  ///< per channel, weighted, in ln units

    double knot_code(int k) const noexcept { return double(k) * max_code / (knots - 1); }
    int mid_knot() const noexcept { return knots / 2; }
    double mid_code() const noexcept { return knot_code(mid_knot()); }
    /// ln relative exposure of a code (linear: ln(code / mid_code), -inf at 0).
    double eval(int c, double code) const noexcept;
};

/// Recovers the response from a stack sorted by increasing time (times > 0), per channel:
/// Debevec & Malik's least squares over sample pixel locations chosen deterministically
/// (up to samples_per_bin per exposure and knot, spread over the image), solved in double
/// (the ln E unknowns eliminated exactly, Cholesky on the knots). Throws Error if the stack
/// cannot determine a curve.
BATCHTEX_API ResponseCurve recover_response(const std::vector<const Exposure*>& sorted,
                                            const HdrMergeOptions& opt);

/// Writes a curve as CSV: "code,g_0,g_1,..." one row per knot (g in ln units; a linear
/// curve as 256 rows, -inf at code 0).
BATCHTEX_API void write_response_csv(const std::string& filename, const ResponseCurve& curve);

/// Reads a curve written by write_response_csv: knots = rows (evenly spaced codes from 0),
/// max_code = the last row's code (255 or 65535). Throws Error naming the file and line.
BATCHTEX_API ResponseCurve read_response_csv(const std::string& filename);

/// Mask bits (OR-ed over a pixel's channels).
constexpr int kHdrSaturated = 1;  ///< saturated in every exposure (the sun)
constexpr int kHdrDark = 2;       ///< under the noise floor in every exposure
constexpr int kHdrGap = 4;        ///< no trusted exposure between a dark and a saturated one

struct BATCHTEX_API HdrMergeResult {
    Image radiance;  ///< linear, the stack's colour channels
    Image mask;      ///< one channel: the kHdr* bits of each pixel (0 = measured)
    ResponseCurve curve;
    std::vector<int> order;     ///< stack indices by increasing time
    std::vector<double> times;  ///< the times in that order
    size_t saturated_pixels = 0, dark_pixels = 0, gap_pixels = 0;
};

/// Merges a stack (any order; it is sorted by time). Every exposure needs the same size,
/// channel count and bit depth, and a time > 0; times must differ by more than 0.1%.
/// Each pixel's ln E is the weighted mean of g(z) - ln t over the exposures that trust it.
/// A pixel with no trusted exposure gets a documented value and a mask bit:
///   saturated: exp(g(saturation code)) / t_shortest, a lower bound;
///   dark: (z / dark code) x exp(g(dark code)) / t_longest, z the longest exposure's code;
///   gap: the geometric mean of the two bounds its exposures give.
BATCHTEX_API HdrMergeResult merge_exposures(const std::vector<Exposure>& stack,
                                            const HdrMergeOptions& opt = {});

/// The same with a known response (recovered once from another bracket of the camera, or
/// read with read_response_csv) instead of recovering one; it must have the stack's
/// channel count and code range. opt.linear only selects the default dark level.
BATCHTEX_API HdrMergeResult merge_exposures(const std::vector<Exposure>& stack,
                                            const ResponseCurve& curve,
                                            const HdrMergeOptions& opt = {});

// A synthetic bracket with a known answer, for the tests and `batchtex hdrmerge --demo`.

struct BATCHTEX_API SyntheticBracketOptions {
    int width = 192;
    int height = 96;
    int bits = 8;
    int count = 7;  ///< exposures, times 2^(stops*k) x base_time
    double stops = 2.0;
    double base_time = 1.0 / 512;
    double sun = 1e5;          ///< the sun's radiance over the scene's mean
    double read_noise = 1e-4;  ///< sensor noise (fraction of full well), before the response
    double shot_noise = 1e-5;  ///< variance per unit signal
    bool linear = false;       ///< linear response instead of the filmic-like curve
    /// A near-black slot in the ground (1e-7). With read_noise well under the dark level it
    /// stays under the noise floor in every exposure; with more noise its noise codes rise
    /// above the floor and are (rightly) taken as measurements of noise.
    bool dark_slot = false;
    uint64_t seed = 1;
};

struct BATCHTEX_API SyntheticBracket {
    Image radiance;  ///< the true scene, 3 channels
    std::vector<Exposure> exposures;
    bool linear = false;
    int max_code = 255;
    /// The response used: normalised code in [0, 1] of sensor exposure x (1 saturates).
    static double response(int c, double x, bool linear) noexcept;
    /// Its inverse on [0, 1].
    static double inverse_response(int c, double v, bool linear) noexcept;
    /// The true response tabulated at `knots` knots (0: 256 for 8-bit, 4096 for 16-bit),
    /// g = 0 at its own middle knot: merging with it shows how much of the radiance error
    /// is the sensor noise rather than the recovered response.
    ResponseCurve true_curve(int knots = 0) const;
};

/// A sky (gradient, clouds, a dark ground, optionally a near-black slot) with a sun disc sun x the
/// mean and its glow, photographed through a per-channel filmic-like response with sensor
/// noise and quantisation (fixed seed).
BATCHTEX_API SyntheticBracket make_synthetic_bracket(const SyntheticBracketOptions& opt = {});

/// How well a merge recovered a synthetic bracket.
struct BATCHTEX_API HdrAccuracy {
    double curve_max_error = 0;  ///< max |g - g_true| (ln units) over the trusted codes
    double curve_rms_error = 0;
    double curve_code_lo = 0, curve_code_hi = 0;  ///< the trusted codes compared
    double radiance_median = 0;  ///< relative error over texels some exposure trusted
    double radiance_p99 = 0;
    double radiance_max = 0;
    size_t texels_compared = 0;
    size_t texels_untrusted = 0;  ///< texels no exposure trusted
};

/// Compares a merge with the truth. g_true(z) = ln x(z) - ln x(mid code), and radiance is
/// compared after the same scale (true radiance / x(mid code)). The curve is compared over
/// codes whose weight is at least 0.1.
BATCHTEX_API HdrAccuracy evaluate_synthetic_merge(const SyntheticBracket& truth,
                                                  const HdrMergeResult& merged,
                                                  const HdrMergeOptions& opt = {});

}  // namespace batchtex
