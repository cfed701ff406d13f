// Bracketed exposures: loading their integer codes, checking a stack, merging it into a
// linear radiance image through a recovered (or linear) response.
#include "batchtex/hdr_merge.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <OpenImageIO/imageio.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace batchtex {

namespace {

std::string oiio_error(const std::string& e0) {
    std::string e = e0;
    while (!e.empty() && (e.back() == '\n' || e.back() == ' ')) e.pop_back();
    return e.empty() ? "unknown error" : e;
}

std::string fmt_g(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
}

}  // namespace

Exposure load_exposure(const std::string& filename) {
    auto fail = [&](const std::string& why) -> Error {
        return Error("cannot load exposure '" + filename + "': " + why);
    };
    // Codes as stored: OIIO would otherwise premultiply colour by alpha (PNG, TIFF).
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(filename, &config);
    if (!in) throw fail(oiio_error(OIIO::geterror()));
    const OIIO::ImageSpec spec = in->spec();
    if (spec.width < 1 || spec.height < 1 || spec.nchannels < 1) throw fail("empty image");
    if (spec.depth > 1) throw fail("volume images are not supported");
    if (double(spec.width) * spec.height * spec.nchannels > double(1u << 30))
        throw fail("image too large (" + std::to_string(spec.width) + "x" +
                   std::to_string(spec.height) + ")");
    const OIIO::TypeDesc fmt = spec.format;
    int bits = 0;
    if (fmt == OIIO::TypeDesc::UINT8)
        bits = 8;
    else if (fmt == OIIO::TypeDesc::UINT16)
        bits = 16;
    else
        throw fail(std::string("it holds ") + fmt.c_str() +
                   " data; merging needs the camera's unsigned 8- or 16-bit integer codes "
                   "(an image that is already floating point has no codes to recover a "
                   "response from)");
    std::vector<uint16_t> all(size_t(spec.width) * spec.height * spec.nchannels);
    bool ok;
    if (bits == 8) {
        std::vector<uint8_t> b8(all.size());
        ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, b8.data());
        std::copy(b8.begin(), b8.end(), all.begin());
    } else {
        ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT16, all.data());
    }
    if (!ok) throw fail("reading failed: " + oiio_error(in->geterror()));

    Exposure e;
    e.width = spec.width;
    e.height = spec.height;
    e.bits = bits;
    e.name = filename;
    // Colour channels only: the alpha channel (if any) is not a measurement of light.
    std::vector<int> keep;
    for (int c = 0; c < spec.nchannels && keep.size() < 4; ++c)
        if (c != spec.alpha_channel) keep.push_back(c);
    if (keep.empty()) throw fail("it has only an alpha channel");
    e.nchannels = int(keep.size());
    e.codes.resize(size_t(e.width) * e.height * e.nchannels);
    for (size_t p = 0, n = size_t(e.width) * e.height; p < n; ++p)
        for (int c = 0; c < e.nchannels; ++c)
            e.codes[p * e.nchannels + c] = all[p * spec.nchannels + keep[c]];
    const float t = spec.get_float_attribute("ExposureTime", 0.0f);
    e.time = std::isfinite(t) && t > 0 ? double(t) : 0.0;
    const float fn = spec.get_float_attribute("FNumber", 0.0f);
    e.fnumber = std::isfinite(fn) && fn > 0 ? double(fn) : 0.0;
    const int iso = spec.get_int_attribute("Exif:ISOSpeedRatings", 0);
    e.iso = iso > 0 ? double(iso) : 0.0;
    return e;
}

void write_exposure(const std::string& filename, const Exposure& e) {
    auto out = OIIO::ImageOutput::create(filename);
    if (!out) throw Error("cannot write '" + filename + "': " + oiio_error(OIIO::geterror()));
    const OIIO::TypeDesc fmt = e.bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
    OIIO::ImageSpec spec(e.width, e.height, e.nchannels, fmt);
    if (e.time > 0) spec.attribute("ExposureTime", float(e.time));
    spec.attribute("oiio:UnassociatedAlpha", 1);  // the codes as given, never divided by alpha
    bool ok = out->open(filename, spec);
    if (ok && e.bits == 16) {
        ok = out->write_image(OIIO::TypeDesc::UINT16, e.codes.data());
    } else if (ok) {
        std::vector<uint8_t> b8(e.codes.size());
        for (size_t i = 0; i < b8.size(); ++i) b8[i] = uint8_t(std::min<uint16_t>(e.codes[i], 255));
        ok = out->write_image(OIIO::TypeDesc::UINT8, b8.data());
    }
    if (!ok || !out->close())
        throw Error("cannot write '" + filename + "': " + oiio_error(out->geterror()));
}

double parse_exposure_time(const std::string& text) {
    auto num = [&](const std::string& s, double& v) {
        size_t pos = 0;
        try {
            v = std::stod(s, &pos);
        } catch (...) {
            return false;
        }
        return pos == s.size() && !s.empty();
    };
    double v = 0;
    const size_t slash = text.find('/');
    bool ok;
    if (slash == std::string::npos) {
        ok = num(text, v);
    } else {
        double a = 0, b = 0;
        ok = num(text.substr(0, slash), a) && num(text.substr(slash + 1), b) && b != 0;
        v = ok ? a / b : 0;
    }
    if (!ok || !std::isfinite(v))
        throw Error("exposure time '" + text + "' is not a number (seconds, e.g. 0.004 or 1/250)");
    return v;
}

namespace {

HdrMergeResult merge_impl(const std::vector<Exposure>& stack, const HdrMergeOptions& opt,
                          const ResponseCurve* known) {
    if (stack.size() < 2)
        throw Error("an HDR merge needs at least 2 exposures, got " + std::to_string(stack.size()) +
                    (stack.empty() ? "" : " ('" + stack[0].name + "')"));
    if (!(dark_level_of(opt) < opt.saturation_level && opt.saturation_level <= 1))
        throw Error("dark level " + fmt_g(dark_level_of(opt)) + " and saturation level " +
                    fmt_g(opt.saturation_level) + " must satisfy 0 <= dark < saturation <= 1");
    const Exposure& e0 = stack[0];
    for (const Exposure& e : stack) {
        if (e.bits != 8 && e.bits != 16)
            throw Error("exposure '" + e.name + "' has " + std::to_string(e.bits) +
                        " bits; only 8 and 16 are supported");
        if (e.codes.size() != size_t(e.width) * e.height * e.nchannels || e.nchannels < 1)
            throw Error("exposure '" + e.name + "' has inconsistent size and code count");
        if (e.width != e0.width || e.height != e0.height)
            throw Error("exposure '" + e.name + "' is " + std::to_string(e.width) + "x" +
                        std::to_string(e.height) + " but '" + e0.name + "' is " +
                        std::to_string(e0.width) + "x" + std::to_string(e0.height));
        if (e.nchannels != e0.nchannels)
            throw Error("exposure '" + e.name + "' has " + std::to_string(e.nchannels) +
                        " colour channels but '" + e0.name + "' has " +
                        std::to_string(e0.nchannels));
        if (e.bits != e0.bits)
            throw Error("exposure '" + e.name + "' is " + std::to_string(e.bits) + "-bit but '" +
                        e0.name + "' is " + std::to_string(e0.bits) + "-bit");
        if (e.time == 0)
            throw Error("exposure '" + e.name +
                        "' has no exposure time (no usable EXIF ExposureTime; give --times)");
        if (!(e.time > 0) || !std::isfinite(e.time))
            throw Error("exposure '" + e.name + "' has exposure time " + fmt_g(e.time) +
                        "; times must be positive");
    }
    // The stack in increasing time; two exposures of the same time are a mistake (a file
    // given twice, or wrong --times), not a bracket.
    HdrMergeResult r;
    r.order.resize(stack.size());
    std::iota(r.order.begin(), r.order.end(), 0);
    std::stable_sort(r.order.begin(), r.order.end(),
                     [&](int a, int b) { return stack[a].time < stack[b].time; });
    std::vector<const Exposure*> sorted;
    for (int i : r.order) {
        sorted.push_back(&stack[i]);
        r.times.push_back(stack[i].time);
    }
    for (size_t j = 1; j < sorted.size(); ++j)
        if (sorted[j]->time <= sorted[j - 1]->time * 1.001)
            throw Error("exposures '" + sorted[j - 1]->name + "' and '" + sorted[j]->name +
                        "' have the same exposure time (" + fmt_g(sorted[j - 1]->time) + " and " +
                        fmt_g(sorted[j]->time) + " s, within 0.1%)");

    if (known) {
        if (known->nchannels != e0.nchannels || known->max_code != e0.max_code() ||
            (!known->linear && int(known->g.size()) != known->knots * known->nchannels))
            throw Error("the response curve (" + std::to_string(known->nchannels) +
                        " channels, codes 0.." + std::to_string(known->max_code) +
                        ") does not fit the stack (" + std::to_string(e0.nchannels) +
                        " channels, codes 0.." + std::to_string(e0.max_code()) + ")");
        r.curve = *known;
    } else if (opt.linear) {
        r.curve.nchannels = e0.nchannels;
        r.curve.knots = opt.knots;
        r.curve.max_code = e0.max_code();
        r.curve.linear = true;
        r.curve.rms_residual.assign(e0.nchannels, 0.0);
    } else {
        r.curve = recover_response(sorted, opt);
    }

    // Per-code tables: weight, and g per channel.
    const int max_code = e0.max_code(), nc = e0.nchannels, J = int(sorted.size());
    std::vector<double> w(size_t(max_code) + 1);
    std::vector<double> g(size_t(max_code + 1) * nc);
    for (int z = 0; z <= max_code; ++z) {
        w[z] = exposure_weight(z, max_code, opt);
        for (int c = 0; c < nc; ++c) g[size_t(c) * (max_code + 1) + z] = r.curve.eval(c, z);
    }
    const double lo = dark_level_of(opt) * max_code, hi = opt.saturation_level * max_code;
    std::vector<double> lnt(J);
    for (int j = 0; j < J; ++j) lnt[j] = std::log(sorted[j]->time);
    std::vector<double> g_lo(nc), g_hi(nc);
    for (int c = 0; c < nc; ++c) {
        g_lo[c] = r.curve.eval(c, std::max(lo, 1.0));
        g_hi[c] = r.curve.eval(c, hi);
    }

    r.radiance = Image(e0.width, e0.height, nc);
    r.mask = Image(e0.width, e0.height, 1);
    // Every pixel on its own: rows in parallel give the same bits as one thread.
    auto merge_pixel = [&](size_t p) {
        int flags = 0;
        for (int c = 0; c < nc; ++c) {
            const size_t i = p * nc + c;
            const double* gc = g.data() + size_t(c) * (max_code + 1);
            double num = 0, den = 0;
            for (int j = 0; j < J; ++j) {
                const int z = sorted[j]->codes[i];
                if (w[z] > 0) num += w[z] * (gc[z] - lnt[j]), den += w[z];
            }
            double v;
            if (den > 0) {
                v = std::exp(num / den);
            } else if (sorted[0]->codes[i] >= hi) {
                // Brighter than the shortest exposure can hold: the value at its saturation
                // code, a lower bound.
                v = std::exp(g_hi[c] - lnt[0]);
                flags |= kHdrSaturated;
            } else if (sorted[J - 1]->codes[i] <= lo) {
                // Under the noise floor even in the longest exposure: a linear ramp from 0
                // to the floor's value, by the longest exposure's code.
                const double z = sorted[J - 1]->codes[i];
                v = lo > 0 ? (z / lo) * std::exp(g_lo[c] - lnt[J - 1]) : 0.0;
                flags |= kHdrDark;
            } else {
                // Dark in some, saturated in others, trusted in none: between the bounds.
                // (Both sets are non-empty: the shortest is dark, the longest saturated.)
                double lower = -HUGE_VAL, upper = HUGE_VAL;
                for (int j = 0; j < J; ++j) {
                    const int z = sorted[j]->codes[i];
                    if (z >= hi)
                        lower = std::max(lower, g_hi[c] - lnt[j]);
                    else
                        upper = std::min(upper, g_lo[c] - lnt[j]);
                }
                v = std::exp(0.5 * (lower + upper));
                flags |= kHdrGap;
            }
            r.radiance.texels[i] = float(std::min(v, 3.0e38));
        }
        r.mask.texels[p] = float(flags);
    };
    tbb::parallel_for(tbb::blocked_range<int>(0, e0.height),
                      [&](const tbb::blocked_range<int>& rows) {
                          for (int y = rows.begin(); y < rows.end(); ++y)
                              for (int x = 0; x < e0.width; ++x)
                                  merge_pixel(size_t(y) * e0.width + x);
                      });
    for (float f : r.mask.texels) {
        const int flags = int(f);
        if (flags & kHdrSaturated) ++r.saturated_pixels;
        if (flags & kHdrDark) ++r.dark_pixels;
        if (flags & kHdrGap) ++r.gap_pixels;
    }
    return r;
}

}  // namespace

HdrMergeResult merge_exposures(const std::vector<Exposure>& stack, const HdrMergeOptions& opt) {
    return merge_impl(stack, opt, nullptr);
}

HdrMergeResult merge_exposures(const std::vector<Exposure>& stack, const ResponseCurve& curve,
                               const HdrMergeOptions& opt) {
    return merge_impl(stack, opt, &curve);
}

}  // namespace batchtex
