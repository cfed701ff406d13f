// The ground-plane subcommands: render, truth, report, requests.
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "batchtex/batchtex.h"
#include "cli.h"
#include "options.h"

namespace batchtex::cli {

namespace {

const char* kSceneOptionsHelp =
    "  --width W --height H   image size (default 640 x 400)\n"
    "  --texsize N            procedural texture size (default 1024)\n"
    "  --magnification M      texel size in pixels at the bottom centre (default 4)\n";

std::vector<std::string> with_scene_options(std::vector<std::string> v) {
    for (const char* o : {"width", "height", "texsize", "magnification"}) v.push_back(o);
    return v;
}

GroundPlane scene_from(const Args& a) {
    GroundPlane::Params p;
    p.width = a.get_int("width", p.width);
    p.height = a.get_int("height", p.height);
    p.texture_size = a.get_int("texsize", p.texture_size);
    p.magnification = a.get_double("magnification", p.magnification);
    return GroundPlane(p);
}

TruthOptions truth_options(const Args& a) {
    TruthOptions t;
    t.samples = a.get_int("samples", t.samples);
    t.seed = uint64_t(a.get_int("seed", int(t.seed)));
    t.threads = a.get_int("threads", 0);
    t.progress = !a.has("q") && ::isatty(2);
    return t;
}

std::string stem(const std::string& f) {
    const size_t dot = f.rfind('.');
    const size_t slash = f.rfind('/');
    return (dot == std::string::npos || (slash != std::string::npos && dot < slash)) ? f
                                                                                     : f.substr(0, dot);
}

uint64_t fnv1a(const std::string& s) {
    uint64_t h = 1469598103934665603ull;
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    return h;
}

bool file_exists(const std::string& f) {
    struct stat st;
    return ::stat(f.c_str(), &st) == 0;
}

void make_dir(const std::string& d) {
    if (::mkdir(d.c_str(), 0755) != 0 && !file_exists(d))
        throw Error("cannot create directory '" + d + "'");
}

// Renders the scene's hit pixels with a filter; returns the image and the sampling time.
Image render_with(const GroundPlane& scene, const MipPyramid& tex, const RequestArrays& hits,
                  const TextureOpt& opt, const SampleConfig& config, int repeat, double* seconds) {
    const int nc = tex.nchannels();
    std::vector<float> result(size_t(nc) * hits.size());
    const double t =
        median_seconds(repeat, [&] { sample(tex, opt, hits.view(), nc, result.data(), config); });
    if (seconds) *seconds = t;
    return compose_image(hits, result.data(), nc, scene.background());
}

// The truth for a scene, cached in dir under a name that hashes every parameter.
Image cached_truth(const GroundPlane& scene, const MipPyramid& tex, const TruthOptions& topt,
                   const std::string& dir, bool quiet) {
    char name[64];
    std::snprintf(name, sizeof name, "/truth-%016llx.exr",
                  static_cast<unsigned long long>(fnv1a(truth_key(scene.key(), topt))));
    const std::string file = dir + name;
    if (file_exists(file)) {
        try {
            Image img = load_image(file, LoadOptions{false, false});
            if (img.width == scene.width() && img.height == scene.height() &&
                img.nchannels == tex.nchannels()) {
                if (!quiet) std::fprintf(stderr, "truth: cached %s\n", file.c_str());
                return img;
            }
        } catch (const Error&) {
            // A broken cache file is rebuilt below.
        }
    }
    Image truth = render_truth(scene, tex, topt);
    write_image(file, truth);
    return truth;
}

}  // namespace

int cmd_render(const std::vector<std::string>& argv) {
    Args args(argv, with_scene_options(with_texture_options({"o", "threads"})),
              with_texture_flags({"help", "h"}));
    if (args.has("help") || args.has("h") || !args.has("o")) {
        std::printf("usage: batchtex render -o FILE.exr [options]  (also writes FILE.png)\n%s%s"
                    "  --threads N      0 = all cores (default)\n",
                    kTextureOptionsHelp, kSceneOptionsHelp);
        return args.has("o") ? 0 : 1;
    }
    const GroundPlane scene = scene_from(args);
    const MipPyramid tex(scene.texture());
    const RequestArrays hits = compact_hits(scene.requests());
    double secs = 0;
    const Image img =
        render_with(scene, tex, hits, texture_options(args), sample_config(args, 0), 1, &secs);
    const std::string out = args.get("o", "");
    write_image(out, img);
    write_image(stem(out) + ".png", img);
    std::printf("ns/sample: %.2f\n", secs * 1e9 / double(hits.size()));
    return 0;
}

int cmd_truth(const std::vector<std::string>& argv) {
    Args args(argv, with_scene_options({"o", "threads", "samples", "seed"}), {"help", "h", "q"});
    if (args.has("help") || args.has("h") || !args.has("o")) {
        std::printf("usage: batchtex truth -o FILE.exr [options]  (also writes FILE.png)\n%s"
                    "  --samples N      subsamples per pixel (default 512)\n"
                    "  --seed S         jitter seed (default 1)\n"
                    "  --threads N      0 = all cores (default)\n"
                    "  -q               no progress bar\n",
                    kSceneOptionsHelp);
        return args.has("o") ? 0 : 1;
    }
    const GroundPlane scene = scene_from(args);
    const MipPyramid tex(scene.texture());
    const Image truth = render_truth(scene, tex, truth_options(args));
    const std::string out = args.get("o", "");
    write_image(out, truth);
    write_image(stem(out) + ".png", truth);
    return 0;
}

int cmd_requests(const std::vector<std::string>& argv) {
    Args args(argv, with_scene_options({"o"}), {"help", "h"});
    if (args.has("help") || args.has("h") || !args.has("o")) {
        std::printf("usage: batchtex requests -o REQUESTS.exr [options]\n"
                    "  writes the ground plane's per-pixel requests (s, t, dsdx, dtdx, dsdy,\n"
                    "  dtdy; pixels above the horizon get s = t = NaN)\n%s",
                    kSceneOptionsHelp);
        return args.has("o") ? 0 : 1;
    }
    write_request_file(args.get("o", ""), scene_from(args).requests());
    return 0;
}

int cmd_report(const std::vector<std::string>& argv) {
    Args args(argv,
              with_scene_options(with_texture_options({"o", "threads", "samples", "seed", "repeat"})),
              with_texture_flags({"help", "h", "q"}));
    if (args.has("help") || args.has("h")) {
        std::printf(
            "usage: batchtex report [-o DIR] [options]\n"
            "  Renders the built-in ground plane with every filter, compares each with the\n"
            "  supersampled Gaussian truth and prints filter, ns/sample, RMSE, PSNR and max\n"
            "  error. Writes DIR/<filter>.exr and .png, DIR/truth.png, DIR/report.csv.\n"
            "  -o DIR           output directory (default batchtex-report)\n"
            "  --repeat N       timing runs per filter, median reported (default 5)\n"
            "  --threads N      sampling threads for the timing (default 1)\n"
            "  --samples N      truth subsamples per pixel (default 512)\n"
            "  --seed S         truth jitter seed (default 1)\n"
            "  -q               quiet: no progress\n%s%s",
            kTextureOptionsHelp, kSceneOptionsHelp);
        return 0;
    }
    const bool quiet = args.has("q");
    const std::string dir = args.get("o", "batchtex-report");
    const SampleConfig config = sample_config(args, 1);
    const int repeat = args.get_int("repeat", 5);
    if (repeat < 1) throw Error("--repeat must be >= 1");
    make_dir(dir);

    const GroundPlane scene = scene_from(args);
    const MipPyramid tex(scene.texture());
    const RequestArrays all = scene.requests();
    const RequestArrays hits = compact_hits(all);
    TruthOptions topt = truth_options(args);
    topt.threads = 0;  // the truth always uses every core
    topt.progress = !quiet && ::isatty(2);
    const Image truth = cached_truth(scene, tex, topt, dir, quiet);
    write_image(dir + "/truth.png", truth);

    TextureOpt base = texture_options(args);
    std::FILE* csv = std::fopen((dir + "/report.csv").c_str(), "w");
    if (!csv) throw Error("cannot write '" + dir + "/report.csv'");
    std::fprintf(csv, "scene,filter,settings,ns_per_sample,rmse,psnr,max_abs,engine\n");
    std::printf("ground plane %dx%d, %zu textured pixels, texture %dx%d RGBA float, %d levels\n",
                scene.width(), scene.height(), hits.size(), tex.width(), tex.height(),
                tex.nlevels());
    std::printf("truth: %d subsamples/pixel, Gaussian sigma %.2f px, radius %.2f px\n", topt.samples,
                topt.sigma, topt.radius);
    std::printf("timing: median of %d runs, %d thread(s), path: %s\n\n", repeat, config.threads,
                code_path(tex, config).c_str());
    std::printf("%-10s %12s %10s %8s %9s\n", "filter", "ns/sample", "RMSE", "PSNR", "max err");
    // Every filter, then auto (ewa's quality, each request the cheapest filter that meets it).
    std::vector<TextureOpt> runs;
    for (Filter f : kAllFilters) {
        TextureOpt opt = base;
        opt.filter = f;
        opt.auto_filter = false;
        runs.push_back(opt);
    }
    TextureOpt auto_opt = base;
    auto_opt.filter = Filter::EWA;
    auto_opt.auto_filter = true;
    runs.push_back(auto_opt);
    for (const TextureOpt& opt : runs) {
        const std::string name = opt.auto_filter ? std::string("auto:") + filter_name(opt.filter)
                                                 : std::string(filter_name(opt.filter));
        double secs = 0;
        const Image img = render_with(scene, tex, hits, opt, config, repeat, &secs);
        const ErrorStats e = compare_images(img, truth, 3, all.hit.data());
        const double ns = secs * 1e9 / double(hits.size());
        std::printf("%-10s %12.1f %10.5f %8.2f %9.4f\n", name.c_str(), ns, e.rmse, e.psnr, e.max_abs);
        std::fflush(stdout);
        char settings[96];
        std::snprintf(settings, sizeof settings, "norm=%s aniso=%g wrap=%s isa=%s threads=%d",
                      norm_name(opt.norm), opt.anisotropic, wrap_name(opt.swrap),
                      isa_name(resolved_isa(tex, config)), config.threads);
        std::fprintf(csv, "groundplane,%s,%s,%.3f,%.6f,%.3f,%.6f,batchtex\n", name.c_str(), settings,
                     ns, e.rmse, e.psnr, e.max_abs);
        const std::string file = opt.auto_filter ? "auto" : name;
        write_image(dir + "/" + file + ".exr", img);
        write_image(dir + "/" + file + ".png", img);
    }
    std::fclose(csv);
    if (!quiet) std::printf("\nwrote %s/{truth,<filter>}.png, <filter>.exr, report.csv\n", dir.c_str());
    return 0;
}

}  // namespace batchtex::cli
