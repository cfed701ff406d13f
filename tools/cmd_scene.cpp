// The ground-plane subcommands: render, truth, requests (report: cmd_report.cpp).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sys/stat.h>
#include <unistd.h>

#include "batchtex/batchtex.h"

#include "cli.h"
#include "options.h"
#include "report/scene.h"
#include "report/truth.h"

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
    return (dot == std::string::npos || (slash != std::string::npos && dot < slash))
               ? f
               : f.substr(0, dot);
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

}  // namespace

int cmd_render(const std::vector<std::string>& argv) {
    Args args(argv, with_scene_options(with_texture_options({"o", "threads"})),
              with_texture_flags({"help", "h"}));
    if (args.has("help") || args.has("h") || !args.has("o")) {
        std::printf(
            "usage: batchtex render -o FILE.exr [options]  (also writes FILE.png)\n%s%s"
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
        std::printf(
            "usage: batchtex truth -o FILE.exr [options]  (also writes FILE.png)\n%s"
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
        std::printf(
            "usage: batchtex requests -o REQUESTS.exr [options]\n"
            "  writes the ground plane's per-pixel requests (s, t, dsdx, dtdx, dsdy,\n"
            "  dtdy; pixels above the horizon get s = t = NaN)\n%s",
            kSceneOptionsHelp);
        return args.has("o") ? 0 : 1;
    }
    write_request_file(args.get("o", ""), scene_from(args).requests());
    return 0;
}

}  // namespace batchtex::cli
