// batchtex hdrmerge: a bracketed exposure stack -> a linear HDR image.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sys/stat.h>

#include "batchtex/hdr_merge.h"

#include "cli.h"

namespace batchtex::cli {

namespace {

const char* kHelp =
    "usage: batchtex hdrmerge IMG1 IMG2 ... -o OUT.exr [options]\n"
    "       batchtex hdrmerge --demo -o DIR [--bits 16] [--linear]\n"
    "  Merges a bracket of 8- or 16-bit exposures (any format OIIO reads, codes read as\n"
    "  stored) into a linear HDR image. The camera response is recovered with Debevec &\n"
    "  Malik (1997), scaled so that g(middle code) = 0. The stack may be given in any\n"
    "  order: it is sorted by exposure time; equal times are an error.\n"
    "  -o FILE            output image (EXR keeps the float radiance)\n"
    "  --times T1,T2,...  exposure times in seconds (0.004 or 1/250), one per image in the\n"
    "                     order given; they override EXIF ExposureTime (default: EXIF)\n"
    "  --linear           the data is linear (RAW-like): no response recovery\n"
    "  --curve FILE.csv   write the response: code, then g = ln(relative exposure) per channel\n"
    "  --response FILE    merge with this response (a --curve file from another bracket of\n"
    "                     the same camera) instead of recovering one\n"
    "  --mask FILE        write the mask: 1 = saturated in every exposure, 2 = dark in every\n"
    "                     exposure, 4 = no trusted exposure between the two (bits OR-ed over\n"
    "                     the channels; 0 = measured)\n"
    "  --smoothness L     Debevec's lambda, normalised to the data (default 300)\n"
    "  --dark F           noise floor, a fraction of the largest code (default 0.05, or\n"
    "                     0.005 with --linear)\n"
    "  --saturation F     saturation level, a fraction of the largest code (default 0.99)\n"
    "  --demo             merge a built-in synthetic bracket (a sky with a sun 1e5 x the mean,\n"
    "                     7 exposures 2 stops apart through a known response with noise);\n"
    "                     writes DIR/exposure_K.tif, merged.exr, truth.exr, mask.exr,\n"
    "                     curve.csv and prints the error against the known answer\n"
    "  --bits B           demo exposures' bit depth, 8 or 16 (default 8)\n";

std::string time_text(double t) {
    char b[64];
    if (t < 1 && t > 0 && std::abs(1 / t - std::round(1 / t)) < 1e-3 * (1 / t))
        std::snprintf(b, sizeof b, "%.6g (1/%.0f)", t, 1 / t);
    else
        std::snprintf(b, sizeof b, "%.6g", t);
    return b;
}

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    size_t a = 0;
    while (true) {
        const size_t b = s.find(sep, a);
        out.push_back(s.substr(a, b == std::string::npos ? std::string::npos : b - a));
        if (b == std::string::npos) break;
        a = b + 1;
    }
    return out;
}

HdrMergeOptions merge_options(const Args& a) {
    HdrMergeOptions o;
    o.linear = a.has("linear");
    o.smoothness = a.get_double("smoothness", o.smoothness);
    o.dark_level = a.get_double("dark", o.dark_level);
    o.saturation_level = a.get_double("saturation", o.saturation_level);
    if (!(o.smoothness >= 0) || !std::isfinite(o.smoothness))
        throw Error("--smoothness: " + a.get("smoothness", "") + " is not a number >= 0");
    if (a.has("dark") && !(o.dark_level >= 0))
        throw Error("--dark: " + a.get("dark", "") + " is not a number >= 0");
    if (!(dark_level_of(o) < o.saturation_level && o.saturation_level <= 1))
        throw Error("--dark " + std::to_string(dark_level_of(o)) + " and --saturation " +
                    std::to_string(o.saturation_level) +
                    " must satisfy 0 <= dark < saturation <= 1");
    return o;
}

// ln-ln slope of the curve over the trusted codes: E ~ z^slope.
double power_slope(const ResponseCurve& c, int ch, const HdrMergeOptions& o) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
    for (int s = 0; s < 256; ++s) {
        const double z = std::max(1.0, std::round(c.max_code * (s + 0.5) / 256));
        if (exposure_weight(z, c.max_code, o) < 0.1) continue;
        const double x = std::log(z), y = c.eval(ch, z);
        sx += x, sy += y, sxx += x * x, sxy += x * y, n += 1;
    }
    const double d = n * sxx - sx * sx;
    return d > 0 ? (n * sxy - sx * sy) / d : 0;
}

void print_report(const std::vector<Exposure>& stack, const std::vector<std::string>& from,
                  const HdrMergeResult& r, const HdrMergeOptions& o) {
    const Exposure& e0 = stack[0];
    std::printf("hdrmerge: %zu exposures, %dx%d, %d channel(s), %d-bit\n", stack.size(), e0.width,
                e0.height, e0.nchannels, e0.bits);
    std::printf("  %-36s %-22s %s\n", "exposure (by time)", "time (s)", "from");
    for (int i : r.order)
        std::printf("  %-36s %-22s %s\n", stack[i].name.c_str(), time_text(stack[i].time).c_str(),
                    from[i].c_str());
    // The merge takes the time as the only exposure control (a bracket varies the shutter).
    for (const Exposure& e : stack) {
        if (e.fnumber > 0 && e0.fnumber > 0 && std::abs(e.fnumber - e0.fnumber) > 0.01 * e0.fnumber)
            std::printf(
                "  WARNING: '%s' was shot at f/%g but '%s' at f/%g: the merge assumes only "
                "the exposure time changes\n",
                e.name.c_str(), e.fnumber, e0.name.c_str(), e0.fnumber);
        if (e.iso > 0 && e0.iso > 0 && e.iso != e0.iso)
            std::printf(
                "  WARNING: '%s' was shot at ISO %g but '%s' at ISO %g: the merge assumes "
                "only the exposure time changes\n",
                e.name.c_str(), e.iso, e0.name.c_str(), e0.iso);
    }
    uint16_t top = 0;
    for (const Exposure& e : stack)
        for (uint16_t z : e.codes) top = std::max(top, z);
    if (e0.bits == 16 && top < 16384)
        std::printf(
            "  WARNING: the largest code in the stack is %d of 65535: if the data is 10-, "
            "12- or 14-bit in a 16-bit file, --dark and --saturation are fractions of "
            "65535 and must be set for it\n",
            int(top));
    const ResponseCurve& c = r.curve;
    const double lo = dark_level_of(o) * c.max_code, hi = o.saturation_level * c.max_code;
    if (c.linear) {
        std::printf("response: linear (--linear), g(z) = ln(z / %.0f)\n", c.mid_code());
    } else {
        if (c.samples == 0)
            std::printf("response: given (--response), %d knots\n", c.knots);
        else
            std::printf(
                "response: Debevec & Malik 1997, %d knots, %zu sample locations per channel, "
                "smoothness %g; scale g(%.0f) = 0\n",
                c.knots, c.samples, o.smoothness, c.mid_code());
        const double q[4] = {0.0625, 0.25, 0.75, 0.9375};
        std::printf("  %-8s", "channel");
        for (double f : q) {
            char label[32];
            std::snprintf(label, sizeof label, "g(%.0f)", std::round(f * c.max_code));
            std::printf("  %9s", label);
        }
        std::printf("  %-10s %s\n", "ln-ln slope", "rms residual (ln)");
        for (int ch = 0; ch < c.nchannels; ++ch) {
            std::printf("  %-8d", ch);
            for (double f : q) std::printf("  %+9.4f", c.eval(ch, std::round(f * c.max_code)));
            std::printf("  %-11.3f %.4f\n", power_slope(c, ch, o), c.rms_residual[ch]);
        }
        // A camera response rises with the code; a fit that does not is not trustworthy.
        for (int ch = 0; ch < c.nchannels; ++ch) {
            int bad = 0;
            for (int s = 0; s < 255; ++s) {
                const double z0 = lo + (hi - lo) * s / 255.0, z1 = lo + (hi - lo) * (s + 1) / 255.0;
                bad += c.eval(ch, z1) <= c.eval(ch, z0);
            }
            if (bad)
                std::printf(
                    "  WARNING: channel %d's curve falls in %d of 255 steps of the trusted "
                    "codes: try a larger --smoothness or more exposures\n",
                    ch, bad);
        }
    }
    const double npix = double(e0.width) * e0.height;
    std::printf("trusted codes: (%.2f, %.2f), hat weight peaking at %.2f\n", lo, hi,
                0.5 * (lo + hi));
    std::printf(
        "saturated in every exposure: %zu pixel(s) (%.3f%%), given exp(g(%.2f)) / %s s "
        "(a lower bound)\n",
        r.saturated_pixels, 100.0 * r.saturated_pixels / npix, hi,
        time_text(r.times.front()).c_str());
    std::printf(
        "dark in every exposure: %zu pixel(s) (%.3f%%), given a ramp below "
        "exp(g(%.2f)) / %s s\n",
        r.dark_pixels, 100.0 * r.dark_pixels / npix, lo, time_text(r.times.back()).c_str());
    std::printf("no trusted exposure (dark in one, saturated in the next): %zu pixel(s)\n",
                r.gap_pixels);
}

void write_outputs(const Args& a, const HdrMergeResult& r, const std::string& out) {
    write_image(out, r.radiance);
    std::printf("wrote %s\n", out.c_str());
    if (a.has("curve")) {
        write_response_csv(a.get("curve", ""), r.curve);
        std::printf("wrote %s\n", a.get("curve", "").c_str());
    }
    if (a.has("mask")) {
        write_image(a.get("mask", ""), r.mask, {"Y"});
        std::printf("wrote %s\n", a.get("mask", "").c_str());
    }
}

int run_demo(const Args& a, HdrMergeOptions o) {
    const std::string dir = a.get("o", "");
    if (::mkdir(dir.c_str(), 0755) != 0) {
        struct stat st;
        if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
            throw Error("cannot create directory '" + dir + "'");
    }
    SyntheticBracketOptions so;
    so.bits = a.get_int("bits", 8);
    if (so.bits != 8 && so.bits != 16)
        throw Error("--bits: " + a.get("bits", "") + " is not 8 or 16");
    so.linear = o.linear;
    const SyntheticBracket truth = make_synthetic_bracket(so);
    // Through files, as a user's photographs would come: codes and EXIF ExposureTime.
    std::vector<Exposure> stack;
    std::vector<std::string> from;
    for (size_t k = 0; k < truth.exposures.size(); ++k) {
        const std::string f = dir + "/exposure_" + std::to_string(k) + ".tif";
        write_exposure(f, truth.exposures[k]);
        stack.push_back(load_exposure(f));
        if (stack.back().codes != truth.exposures[k].codes)
            throw Error("demo: '" + f + "' did not read back its codes");
        from.push_back(stack.back().time > 0 ? "EXIF" : "missing");
    }
    const HdrMergeResult r = merge_exposures(stack, o);
    print_report(stack, from, r, o);
    const HdrAccuracy acc = evaluate_synthetic_merge(truth, r, o);
    Image scaled = truth.radiance;
    for (size_t i = 0; i < scaled.texels.size(); ++i) {
        const int c = int(i % scaled.nchannels);
        scaled.texels[i] /= float(SyntheticBracket::inverse_response(
            c, r.curve.mid_code() / truth.max_code, truth.linear));
    }
    write_image(dir + "/truth.exr", scaled);
    write_image(dir + "/merged.exr", r.radiance);
    write_image(dir + "/mask.exr", r.mask, {"Y"});
    write_response_csv(dir + "/curve.csv", r.curve);
    std::printf("accuracy against the known scene and response (%s, %d-bit, seed %llu):\n",
                truth.linear ? "linear" : "filmic-like per-channel gamma 2.2/2.0/2.4", so.bits,
                static_cast<unsigned long long>(so.seed));
    if (!r.curve.linear)
        std::printf(
            "  response: max |g - g_true| %.4f, rms %.4f (ln units) over codes %.0f..%.0f\n",
            acc.curve_max_error, acc.curve_rms_error, std::ceil(acc.curve_code_lo),
            std::floor(acc.curve_code_hi));
    std::printf(
        "  radiance: relative error median %.3f%%, p99 %.3f%%, max %.3f%% over %zu texels "
        "some exposure trusted (%zu texels none did)\n",
        100 * acc.radiance_median, 100 * acc.radiance_p99, 100 * acc.radiance_max,
        acc.texels_compared, acc.texels_untrusted);
    // The same stack merged through the true response: the error left is the sensor noise.
    const HdrMergeResult rt = merge_exposures(stack, truth.true_curve(), o);
    const HdrAccuracy at = evaluate_synthetic_merge(truth, rt, o);
    std::printf(
        "  radiance with the true response instead: median %.3f%%, p99 %.3f%%, max %.3f%% "
        "(the sensor noise's share)\n",
        100 * at.radiance_median, 100 * at.radiance_p99, 100 * at.radiance_max);
    std::printf(
        "wrote %s/{exposure_0..%zu.tif, merged.exr, truth.exr (same scale), mask.exr, "
        "curve.csv}\n",
        dir.c_str(), truth.exposures.size() - 1);
    return 0;
}

}  // namespace

int cmd_hdrmerge(const std::vector<std::string>& argv) {
    Args a(argv,
           {"o", "times", "curve", "response", "mask", "smoothness", "dark", "saturation", "bits"},
           {"help", "h", "linear", "demo"});
    if (a.has("help") || a.has("h") || !a.has("o")) {
        std::printf("%s", kHelp);
        return a.has("help") || a.has("h") ? 0 : 1;
    }
    const HdrMergeOptions o = merge_options(a);
    if (a.has("demo")) {
        if (!a.positional().empty())
            throw Error("--demo takes no images (got '" + a.positional()[0] + "')");
        return run_demo(a, o);
    }
    const std::vector<std::string>& files = a.positional();
    if (files.size() < 2)
        throw Error("hdrmerge needs at least 2 exposures, got " + std::to_string(files.size()) +
                    (files.empty() ? "" : " ('" + files[0] + "')"));
    std::vector<Exposure> stack;
    for (const std::string& f : files) stack.push_back(load_exposure(f));
    std::vector<std::string> from(stack.size());
    if (a.has("times")) {
        const std::vector<std::string> t = split(a.get("times", ""), ',');
        if (t.size() != stack.size())
            throw Error("--times gives " + std::to_string(t.size()) + " time(s) for " +
                        std::to_string(stack.size()) + " images");
        for (size_t i = 0; i < stack.size(); ++i) {
            const double v = parse_exposure_time(t[i]);
            if (!(v > 0))
                throw Error("--times: time '" + t[i] + "' for '" + files[i] + "' is not positive");
            from[i] = stack[i].time > 0 ? "--times (EXIF said " + time_text(stack[i].time) + ")"
                                        : "--times";
            stack[i].time = v;
        }
    } else {
        for (size_t i = 0; i < stack.size(); ++i) {
            if (stack[i].time == 0)
                throw Error("'" + files[i] +
                            "' has no usable EXIF ExposureTime: give every image's time "
                            "with --times T1,T2,...");
            from[i] = "EXIF";
        }
    }
    const HdrMergeResult r =
        a.has("response") ? merge_exposures(stack, read_response_csv(a.get("response", "")), o)
                          : merge_exposures(stack, o);
    print_report(stack, from, r, o);
    write_outputs(a, r, a.get("o", ""));
    return 0;
}

}  // namespace batchtex::cli
