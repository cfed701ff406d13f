// HDR merge: simulated brackets with a known scene and response (make_synthetic_bracket:
// a sky with a sun 1e5 x the mean, 7 exposures 2 stops apart, a per-channel filmic-like
// curve, sensor noise, quantisation, fixed seed), exposure files, and every bad stack.
#include "batchtex/hdr_merge.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sys/wait.h>

#include <doctest/doctest.h>

#include "test_util.h"

using namespace batchtex;
using namespace batchtex::test;

namespace {

// The tolerances every simulated bracket must meet (8 or 16 bits, recovered response).
// Measured with the defaults: curve max 0.012 / rms 0.003 ln units, radiance median 0.71%,
// p99 4.0%, max 13% (8-bit); the radiance error is mostly the simulated sensor noise.
void check_accuracy(const HdrAccuracy& a) {
    INFO("curve max " << a.curve_max_error << " rms " << a.curve_rms_error << ", radiance median "
                      << a.radiance_median << " p99 " << a.radiance_p99 << " max "
                      << a.radiance_max);
    CHECK(a.curve_max_error < 0.03);
    CHECK(a.curve_rms_error < 0.006);
    CHECK(a.radiance_median < 0.015);
    CHECK(a.radiance_p99 < 0.06);
    CHECK(a.radiance_max < 0.2);
    CHECK(a.texels_compared > 50000);
}

// The mask and the documented values agree with the codes and with the true scene.
void check_classification(const SyntheticBracket& b, const HdrMergeResult& m,
                          const HdrMergeOptions& o) {
    const int max_code = b.max_code, nc = 3;
    const double lo = dark_level_of(o) * max_code, hi = o.saturation_level * max_code;
    const std::vector<const Exposure*> sorted = [&] {
        std::vector<const Exposure*> s;
        for (int i : m.order) s.push_back(&b.exposures[i]);
        return s;
    }();
    const double t_min = m.times.front(), t_max = m.times.back();
    size_t sat = 0, dark = 0, mismatches = 0, bad_values = 0, sun_missed = 0, false_sun = 0;
    const size_t npix = size_t(b.radiance.width) * b.radiance.height;
    for (size_t p = 0; p < npix; ++p) {
        int flags = 0;
        bool all_over = true, any_over = false;
        for (int c = 0; c < nc; ++c) {
            const size_t i = p * nc + c;
            bool trusted = false;
            for (const Exposure* e : sorted)
                trusted |= exposure_weight(e->codes[i], max_code, o) > 0;
            const float v = m.radiance.texels[i];
            if (!std::isfinite(v) || v < 0) ++bad_values;
            const double x_min = b.radiance.texels[i] * t_min;  // sensor exposure, 1 saturates
            all_over &= x_min >= 1.05;
            any_over |= x_min >= 0.9;
            if (trusted) continue;
            if (sorted.front()->codes[i] >= hi) {
                flags |= kHdrSaturated;
                // The documented value: the shortest exposure's saturation code.
                const double want = std::exp(m.curve.eval(c, hi)) / t_min;
                if (std::abs(v - want) > 1e-5 * want) ++bad_values;
            } else if (sorted.back()->codes[i] <= lo) {
                flags |= kHdrDark;
                if (v > std::exp(m.curve.eval(c, std::max(lo, 1.0))) / t_max * (1 + 1e-6))
                    ++bad_values;
            } else {
                flags |= kHdrGap;
            }
        }
        if (int(m.mask.texels[p]) != flags) ++mismatches;
        if (flags & kHdrSaturated) ++sat, false_sun += !any_over;
        if (flags & kHdrDark) ++dark;
        if (all_over && !(flags & kHdrSaturated)) ++sun_missed;
    }
    CHECK(mismatches == 0);
    CHECK(bad_values == 0);
    CHECK(m.saturated_pixels == sat);
    CHECK(m.dark_pixels == dark);
    // The sun (and only what the shortest exposure could not hold) is reported.
    CHECK(sat > 0);
    CHECK(sun_missed == 0);
    CHECK(false_sun == 0);
}

}  // namespace

TEST_CASE("hdrmerge recovers an 8-bit bracket's response and radiance") {
    const SyntheticBracket b = make_synthetic_bracket();
    const HdrMergeOptions o;
    const HdrMergeResult m = merge_exposures(b.exposures, o);
    CHECK_FALSE(m.curve.linear);
    CHECK(m.curve.knots == 256);
    CHECK(m.curve.eval(0, 128) == doctest::Approx(0.0));  // the documented scale
    check_accuracy(evaluate_synthetic_merge(b, m, o));
    check_classification(b, m, o);
    // Monotone over the trusted codes, as a camera response is.
    for (int c = 0; c < 3; ++c)
        for (int z = 4; z < 252; ++z) CHECK(m.curve.eval(c, z + 1) > m.curve.eval(c, z));
}

TEST_CASE("hdrmerge recovers a 16-bit bracket's response and radiance") {
    SyntheticBracketOptions so;
    so.bits = 16;
    const SyntheticBracket b = make_synthetic_bracket(so);
    const HdrMergeOptions o;
    const HdrMergeResult m = merge_exposures(b.exposures, o);
    CHECK(m.curve.max_code == 65535);
    check_accuracy(evaluate_synthetic_merge(b, m, o));
    check_classification(b, m, o);
}

TEST_CASE("hdrmerge recovered response costs little over the true one") {
    const SyntheticBracket b = make_synthetic_bracket();
    const HdrMergeOptions o;
    const HdrMergeResult m = merge_exposures(b.exposures, o);
    const HdrMergeResult mt = merge_exposures(b.exposures, b.true_curve(), o);
    const HdrAccuracy a = evaluate_synthetic_merge(b, m, o),
                      at = evaluate_synthetic_merge(b, mt, o);
    INFO("recovered median " << a.radiance_median << " p99 " << a.radiance_p99 << ", true median "
                             << at.radiance_median << " p99 " << at.radiance_p99);
    // Measured: 0.706% vs 0.687% median, 3.98% vs 3.91% p99.
    CHECK(at.curve_max_error < 1e-9);
    CHECK(a.radiance_median < at.radiance_median + 0.002);
    CHECK(a.radiance_p99 < at.radiance_p99 + 0.005);
    CHECK(m.mask.texels == mt.mask.texels);
}

TEST_CASE("hdrmerge smoothness means the same at every knot count") {
    // The smoothness term penalises the curvature g'' per unit of the code range, so one
    // --smoothness fits the same curve whatever the knot spacing (the second difference of
    // the knots alone scales as 1 / K^2, its square as K^-4). 8-bit bracket, default options.
    // Measured max |g - g_true|: 0.0130, 0.0115, 0.0114 (0.44, 0.0115, 0.069 with the
    // prior unscaled).
    const SyntheticBracket b = make_synthetic_bracket();
    for (int knots : {64, 256, 1024}) {
        HdrMergeOptions o;
        o.knots = knots;
        const HdrMergeResult m = merge_exposures(b.exposures, o);
        REQUIRE(m.curve.knots == knots);
        const HdrAccuracy a = evaluate_synthetic_merge(b, m, o);
        INFO(knots << " knots: curve max " << a.curve_max_error << " rms " << a.curve_rms_error
                   << ", radiance median " << a.radiance_median << " p99 " << a.radiance_p99);
        CHECK(a.curve_max_error < 0.02);
        CHECK(a.curve_rms_error < 0.005);
        CHECK(a.radiance_median < 0.01);
        CHECK(a.radiance_p99 < 0.05);
    }
}

TEST_CASE("hdrmerge response CSV round trip and reuse") {
    SyntheticBracketOptions so;
    so.width = 96;
    so.height = 48;
    for (int bits : {8, 16}) {
        so.bits = bits;
        const SyntheticBracket b = make_synthetic_bracket(so);
        const HdrMergeResult m = merge_exposures(b.exposures);
        const std::string csv = test::tmp_path("hdr_curve_" + std::to_string(bits) + ".csv");
        write_response_csv(csv, m.curve);
        const ResponseCurve back = read_response_csv(csv);
        CHECK(back.knots == m.curve.knots);
        CHECK(back.max_code == m.curve.max_code);
        CHECK(back.nchannels == 3);
        const HdrMergeResult m2 = merge_exposures(b.exposures, back);
        size_t off = 0;
        for (size_t i = 0; i < m.radiance.texels.size(); ++i)
            off += std::abs(m2.radiance.texels[i] - m.radiance.texels[i]) >
                   1e-5f * m.radiance.texels[i];
        CHECK(off == 0);
        CHECK(m2.mask.texels == m.mask.texels);
    }
    // A curve for another code range or channel count does not fit.
    so.bits = 8;
    const SyntheticBracket b8 = make_synthetic_bracket(so);
    so.bits = 16;
    const SyntheticBracket b16 = make_synthetic_bracket(so);
    CHECK(contains(error_of([&] { merge_exposures(b16.exposures, b8.true_curve()); }),
                   "does not fit"));
    // Broken files name the file and line.
    const std::string bad = test::tmp_path("hdr_bad_curve.csv");
    {
        std::ofstream f(bad);
        f << "code,g_0\n0,-inf\n1,abc\n";
    }
    const std::string e = error_of([&] { read_response_csv(bad); });
    CHECK(contains(e, bad));
    CHECK(contains(e, "line 3"));
    CHECK(contains(error_of([&] { read_response_csv(test::tmp_path("hdr_no_curve.csv")); }),
                   "hdr_no_curve.csv"));
}

TEST_CASE("hdrmerge with a linear response skips the recovery") {
    SyntheticBracketOptions so;
    so.bits = 16;
    so.linear = true;
    const SyntheticBracket b = make_synthetic_bracket(so);
    HdrMergeOptions o;
    o.linear = true;
    const HdrMergeResult m = merge_exposures(b.exposures, o);
    CHECK(m.curve.linear);
    CHECK(m.curve.samples == 0);
    const HdrAccuracy a = evaluate_synthetic_merge(b, m, o);
    // Measured: median 0.39%, p99 3.6%, max 9.5% (sensor noise only: the response is exact;
    // the worst texels are the darkest ground, 0.8% of full scale in the longest exposure).
    CHECK(a.radiance_median < 0.008);
    CHECK(a.radiance_p99 < 0.06);
    CHECK(a.radiance_max < 0.15);
    check_classification(b, m, o);
}

TEST_CASE("hdrmerge reports pixels dark in every exposure") {
    SyntheticBracketOptions so;
    so.read_noise = 1e-5;  // a clean sensor: the near-black slot stays under the floor
    so.shot_noise = 1e-6;
    so.dark_slot = true;
    const SyntheticBracket b = make_synthetic_bracket(so);
    const HdrMergeOptions o;
    const HdrMergeResult m = merge_exposures(b.exposures, o);
    check_classification(b, m, o);
    size_t slot = 0, outside = 0;
    const size_t npix = size_t(b.radiance.width) * b.radiance.height;
    for (size_t p = 0; p < npix; ++p) {
        const bool in_slot = b.radiance.texels[p * 3] < 1e-6f;
        slot += in_slot;
        if ((int(m.mask.texels[p]) & kHdrDark) && !in_slot) ++outside;
    }
    CHECK(slot > 0);
    CHECK(outside == 0);
    CHECK(m.dark_pixels * 4 >= slot);
}

TEST_CASE("hdrmerge sorts the stack by time: order does not matter") {
    SyntheticBracketOptions so;
    so.width = 96;
    so.height = 48;
    so.count = 5;
    const SyntheticBracket b = make_synthetic_bracket(so);
    std::vector<Exposure> shuffled = {b.exposures[3], b.exposures[0], b.exposures[4],
                                      b.exposures[1], b.exposures[2]};
    const HdrMergeResult m1 = merge_exposures(b.exposures), m2 = merge_exposures(shuffled);
    CHECK(m2.order == std::vector<int>{1, 3, 4, 0, 2});
    CHECK(m1.times == m2.times);
    CHECK(m1.radiance.texels == m2.radiance.texels);
    CHECK(m1.mask.texels == m2.mask.texels);
}

TEST_CASE("hdrmerge exposure files keep their codes and EXIF ExposureTime") {
    SyntheticBracketOptions so;
    so.width = 40;
    so.height = 24;
    so.count = 2;
    for (int bits : {8, 16}) {
        so.bits = bits;
        const SyntheticBracket b = make_synthetic_bracket(so);
        for (const char* ext : {".tif", ".png"}) {
            const std::string f = test::tmp_path("hdr_exif_" + std::to_string(bits) + ext);
            write_exposure(f, b.exposures[1]);
            const Exposure e = load_exposure(f);
            CAPTURE(f);
            CHECK(e.bits == bits);
            CHECK(e.nchannels == 3);
            CHECK(e.codes == b.exposures[1].codes);
            if (std::string(ext) == ".tif")  // TIFF carries EXIF; OIIO's PNG writer may not
                CHECK(e.time == doctest::Approx(b.exposures[1].time).epsilon(1e-6));
            // Without a time, the file has none.
            Exposure untimed = b.exposures[1];
            untimed.time = 0;
            write_exposure(f, untimed);
            CHECK(load_exposure(f).time == 0);
        }
    }
    // An alpha channel is not a measurement of light: dropped, the colour codes kept.
    {
        Exposure rgba;
        rgba.width = 5, rgba.height = 3, rgba.nchannels = 4, rgba.bits = 8, rgba.time = 0.5;
        for (int i = 0; i < 5 * 3 * 4; ++i) rgba.codes.push_back(uint16_t((i * 37) % 256));
        const std::string f = test::tmp_path("hdr_rgba.png");
        write_exposure(f, rgba);
        const Exposure e = load_exposure(f);
        REQUIRE(e.nchannels == 3);
        bool same = true;
        for (int p = 0; p < 15; ++p)
            for (int c = 0; c < 3; ++c) same &= e.codes[p * 3 + c] == rgba.codes[p * 4 + c];
        CHECK(same);
    }
    // JPEG: lossy codes, but the time survives. (OIIO 2.4.7's JPEG writer stores times
    // under 1 s as x/0, which read back as inf: that is taken as no time, hence 2 s here.)
    so.bits = 8;
    SyntheticBracket b = make_synthetic_bracket(so);
    const std::string jpg = test::tmp_path("hdr_exif.jpg");
    b.exposures[0].time = 2.0;
    write_exposure(jpg, b.exposures[0]);
    CHECK(load_exposure(jpg).time == doctest::Approx(2.0).epsilon(1e-6));
}

TEST_CASE("hdrmerge bad stacks give an Error naming the file and value") {
    SyntheticBracketOptions so;
    so.width = 32;
    so.height = 16;
    so.count = 3;
    const SyntheticBracket b = make_synthetic_bracket(so);
    std::vector<Exposure> s = b.exposures;
    s[0].name = "a.tif", s[1].name = "b.tif", s[2].name = "c.tif";

    CHECK(contains(error_of([&] { merge_exposures({s[0]}); }), "at least 2"));
    CHECK(contains(error_of([&] { merge_exposures({s[0]}); }), "a.tif"));
    CHECK(contains(error_of([&] { merge_exposures({}); }), "at least 2"));
    {
        std::vector<Exposure> t = s;
        t[1].width = 16;
        t[1].codes.resize(size_t(16) * 16 * 3);
        const std::string e = error_of([&] { merge_exposures(t); });
        CHECK(contains(e, "b.tif"));
        CHECK(contains(e, "16x16"));
        CHECK(contains(e, "32x16"));
    }
    {
        std::vector<Exposure> t = s;
        t[2].nchannels = 1;
        t[2].codes.resize(size_t(32) * 16);
        const std::string e = error_of([&] { merge_exposures(t); });
        CHECK(contains(e, "c.tif"));
        CHECK(contains(e, "1 colour channels"));
    }
    {
        std::vector<Exposure> t = s;
        t[1].bits = 16;
        CHECK(contains(error_of([&] { merge_exposures(t); }), "16-bit"));
    }
    {
        std::vector<Exposure> t = s;
        t[1].time = 0;
        const std::string e = error_of([&] { merge_exposures(t); });
        CHECK(contains(e, "b.tif"));
        CHECK(contains(e, "--times"));
    }
    for (double bad : {-0.5, std::nan(""), HUGE_VAL}) {
        std::vector<Exposure> t = s;
        t[2].time = bad;
        const std::string e = error_of([&] { merge_exposures(t); });
        CAPTURE(bad);
        CHECK(contains(e, "c.tif"));
        CHECK(contains(e, "positive"));
    }
    {
        std::vector<Exposure> t = s;
        t[2].time = t[0].time;  // a file given twice, or a wrong time
        const std::string e = error_of([&] { merge_exposures(t); });
        CHECK(contains(e, "a.tif"));
        CHECK(contains(e, "c.tif"));
        CHECK(contains(e, "same exposure time"));
    }
    {
        // Float data has no codes.
        const std::string exr = test::tmp_path("hdr_float.exr");
        write_image(exr, b.radiance);
        const std::string e = error_of([&] { load_exposure(exr); });
        CHECK(contains(e, exr));
        CHECK(contains(e, "float"));
        CHECK(contains(error_of([&] { load_exposure(test::tmp_path("hdr_missing.tif")); }),
                       "hdr_missing.tif"));
    }
    {
        // A flat stack (one code everywhere) cannot determine a response.
        std::vector<Exposure> t = s;
        for (Exposure& e : t) std::fill(e.codes.begin(), e.codes.end(), uint16_t(100));
        CHECK(contains(error_of([&] { merge_exposures(t); }), "channel 0"));
    }
    CHECK(parse_exposure_time("1/250") == doctest::Approx(0.004));
    CHECK(parse_exposure_time("2.5") == 2.5);
    CHECK(contains(error_of([&] { parse_exposure_time("fast"); }), "'fast'"));
    CHECK(contains(error_of([&] { parse_exposure_time("1/0"); }), "'1/0'"));
    CHECK(contains(error_of([&] { parse_exposure_time("1/"); }), "'1/'"));
}

TEST_CASE("hdrmerge command: --times, missing times and a wrong count of times") {
    namespace fs = std::filesystem;
    SyntheticBracketOptions so;
    so.width = 64;
    so.height = 32;
    so.count = 3;
    const SyntheticBracket b = make_synthetic_bracket(so);
    std::vector<std::string> files, untimed;
    for (int k = 0; k < 3; ++k) {
        files.push_back(test::tmp_path("hdr_cli_" + std::to_string(k) + ".tif"));
        write_exposure(files.back(), b.exposures[k]);
        Exposure e = b.exposures[k];
        e.time = 0;
        untimed.push_back(test::tmp_path("hdr_cli_untimed_" + std::to_string(k) + ".png"));
        write_exposure(untimed.back(), e);
    }
    const std::string out = test::tmp_path("hdr_cli.exr"), csv = test::tmp_path("hdr_cli.csv"),
                      mask = test::tmp_path("hdr_cli_mask.exr"),
                      so_path = test::tmp_path("hdr_cli.out"),
                      se_path = test::tmp_path("hdr_cli.err");
    auto cmd = [&](const std::vector<std::string>& in, const std::string& extra) {
        std::string c = q(BATCHTEX_CLI) + " hdrmerge";
        for (const std::string& f : in) c += " " + q(f);
        return c + " -o " + q(out) + " " + extra + " >" + q(so_path) + " 2>" + q(se_path);
    };
    // Three runs (each start of the command costs ~0.3 s of loading OIIO).
    // Missing times: an untimed file among EXIF-timed ones, no --times.
    {
        CHECK(run(cmd({files[0], untimed[1], files[2]}, "")) == 1);
        const std::string e = read_text(se_path);
        CHECK(contains(e, untimed[1]));
        CHECK(contains(e, "--times"));
    }
    // --times must give one time per image.
    {
        CHECK(run(cmd(untimed, "--times 1/512,1/128")) == 1);
        CHECK(contains(read_text(se_path), "--times gives 2 time(s) for 3 images"));
    }
    // --times (out of order, as the files are): sorted, merged, curve and mask written.
    {
        fs::remove(out);
        const std::string c =
            cmd({untimed[2], untimed[0], untimed[1]},
                "--times 1/32,1/512,1/128 --curve " + q(csv) + " --mask " + q(mask));
        REQUIRE_MESSAGE(run(c) == 0, c << "\n" << read_text(se_path));
        const std::string text = read_text(so_path);
        CHECK(contains(text, "--times"));
        CHECK(contains(text, "saturated in every exposure"));
        const Image merged = load_image(out, LoadOptions{false, false});
        CHECK(merged.width == 64);
        // The same as the library's merge of the same stack.
        const HdrMergeResult m =
            merge_exposures(std::vector<Exposure>(b.exposures.begin(), b.exposures.begin() + 3));
        size_t off = 0;
        for (size_t i = 0; i < merged.texels.size(); ++i)
            off += std::abs(merged.texels[i] - m.radiance.texels[i]) > 1e-6f * m.radiance.texels[i];
        CHECK(off == 0);
        const std::string curve = read_text(csv);
        CHECK(std::count(curve.begin(), curve.end(), '\n') == 257);
        CHECK(fs::exists(mask));
    }
}
