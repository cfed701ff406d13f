// batchtex leadr: naive filtered normals vs LEAN vs LEADR vs the ray-traced supersampled
// truth on a shiny displaced ground plane; images, leadr.csv with the error and time of
// each, and leadr_bands.csv with the error by distance and by view angle.
#include <cstdio>
#include <string>
#include <unistd.h>

#include "batchtex/batchtex.h"
#include "batchtex/leadr.h"

#include "cli.h"
#include "lobe_options.h"
#include "report/leadr_scene.h"

namespace batchtex::cli {

namespace {

const char* kLeadrHelp =
    "usage: batchtex leadr [HEIGHTMAP] -o DIR [options]\n"
    "  Renders a shiny ground plane displaced by a height map, under a directional light:\n"
    "  naive (the slope normals filtered, renormalised, shaded as one normal), lean (LEAN's\n"
    "  moments, V-cavity G), lean_smith (LEAN, Smith G), leadr (LEADR's moments and\n"
    "  Smith masking-shadowing), and the supersampled truth (each subsample ray-traced on\n"
    "  the height field, shaded at its hit, with a shadow ray). Writes DIR/leadr.csv\n"
    "  (method,ns_per_sample,rmse), DIR/leadr_bands.csv (split,lo,hi,pixels,method,rmse:\n"
    "  the error by footprint size in texels and by view angle in degrees) and\n"
    "  DIR/{naive,lean,lean_smith,leadr,truth}{,_error}.{exr,png}.\n"
    "  HEIGHTMAP: any OIIO image, channel 0 (8/16-bit files in [0, 1]), square; without it\n"
    "  a built-in procedural height field (sums of sines, wavelengths 8-32 texels).\n"
    "  -o DIR              output directory (required)\n"
    "  --height-scale K    height in texel widths per unit of the map (default 1)\n"
    "  --clamp             one-sided slopes at the map's border (default: periodic)\n"
    "  --env FILE          light by an environment map (any layout envconvert reads)\n"
    "                      instead of the light: methods naive and leadr only (filtered\n"
    "                      importance sampling of the lobe); the truth samples one facet\n"
    "                      per subsample with a shadow ray; radiance is the mean of R, G, B\n"
    "  --env-samples N     lobe samples per pixel under --env (default 16)\n"
    "  --filter NAME       trilinear|aniso|ewa|bilinear|point (default ewa), for every method\n"
    "  --auto-filter       route magnified requests to bilinear (TextureOpt::auto_filter)\n"
    "  --masking M         correlated|separable: LEADR's Smith G2 (default correlated)\n"
    "  --isa NAME          auto|scalar|sse4|avx2|avx512 (default auto)\n"
    "  --threads N         threads of the timed lookups and shading (default 1)\n"
    "  --truth-threads N   threads of the truth (default 0 = all cores)\n"
    "  --samples N         truth subsamples per pixel (default 256)\n"
    "  --seed S            truth jitter seed (default 1)\n"
    "  --truth-noise       render the truth again (seed + 1) and add its own noise as\n"
    "                      method truth_noise to both csv files (doubles the truth's time)\n"
    "  --repeat N          timing runs, median reported (default 3)\n"
    "  --roughness A       base Beckmann alpha (default 0.05)\n"
    "  --f0 F              Schlick reflectance at normal incidence (default 0.9)\n"
    "  --irradiance E      light irradiance (default 0.25)\n"
    "  --size N            procedural map size (default 512)\n"
    "  --width W --height H --magnification M   the ground plane (default 640 x 400, 4)\n"
    "  -q                  no progress bar, no table\n";

}  // namespace

int cmd_leadr(const std::vector<std::string>& argv) {
    Args args(argv, with_lobe_scene_options({"height-scale", "env", "env-samples"}),
              {"help", "h", "q", "clamp", "truth-noise", "auto-filter"});
    if (args.has("help") || args.has("h") || !args.has("o") || args.positional().size() > 1) {
        std::printf("%s", kLeadrHelp);
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    const bool quiet = args.has("q");
    const std::string dir = args.get("o", "");
    make_dir(dir);

    LeadrSceneParams p;
    lobe_scene_options(args, p);
    p.height_scale = float(args.get_double("height-scale", 1.0));
    p.wrap = args.has("clamp") ? HeightWrap::Clamp : HeightWrap::Periodic;
    p.opt.auto_filter = args.has("auto-filter");
    p.masking = parse_leadr_masking(args.get("masking", "correlated"));
    p.truth_noise = args.has("truth-noise");

    std::string source;
    Image heights;
    if (args.positional().empty()) {
        const int size = args.get_int("size", 512);
        heights = procedural_height_map(size);
        source = "procedural height map " + std::to_string(size) + "x" + std::to_string(size);
    } else {
        source = args.positional()[0];
        heights = load_height_map(source);
    }
    EnvMap env;
    if (args.has("env")) {
        env = load_envmap(args.get("env", ""));
        p.env = &env;
        p.env_samples = args.get_int("env-samples", 16);
    }
    const LeadrSceneResult r = render_leadr_scene(heights, p);

    for (size_t m = 0; m < r.methods.size(); ++m) {
        for (const char* ext : {".exr", ".png"}) {
            write_image(dir + "/" + r.methods[m] + ext, r.images[m]);
            write_image(dir + "/" + r.methods[m] + "_error" + ext, r.errors[m]);
        }
    }
    write_image(dir + "/truth.exr", r.truth);
    write_image(dir + "/truth.png", r.truth);

    const std::string csv_name = dir + "/leadr.csv", bands_name = dir + "/leadr_bands.csv";
    std::FILE* csv = std::fopen(csv_name.c_str(), "w");
    if (!csv) throw Error("cannot write '" + csv_name + "'");
    std::fprintf(csv, "method,ns_per_sample,rmse\n");
    for (size_t m = 0; m < r.methods.size(); ++m)
        std::fprintf(csv, "%s,%.3f,%.6g\n", r.methods[m].c_str(), r.ns[m], r.rmse[m]);
    if (r.truth_noise >= 0) std::fprintf(csv, "truth_noise,0,%.6g\n", r.truth_noise);
    std::fclose(csv);
    std::FILE* bands = std::fopen(bands_name.c_str(), "w");
    if (!bands) throw Error("cannot write '" + bands_name + "'");
    std::fprintf(bands, "split,lo,hi,pixels,method,rmse,mean\n");
    for (const LeadrBand& b : r.bands) {
        const double hi = b.hi > 90 && b.split == "view_angle" ? 90.0 : b.hi;
        for (size_t m = 0; m < r.methods.size(); ++m)
            std::fprintf(bands, "%s,%g,%g,%zu,%s,%.6g,%.6g\n", b.split.c_str(), b.lo, hi, b.pixels,
                         r.methods[m].c_str(), b.rmse[m], b.mean[m]);
        // The truth's row: rmse is its own noise (empty unless measured).
        if (b.truth_noise >= 0)
            std::fprintf(bands, "%s,%g,%g,%zu,truth,%.6g,%.6g\n", b.split.c_str(), b.lo, hi,
                         b.pixels, b.truth_noise, b.truth_mean);
        else
            std::fprintf(bands, "%s,%g,%g,%zu,truth,,%.6g\n", b.split.c_str(), b.lo, hi, b.pixels,
                         b.truth_mean);
    }
    std::fclose(bands);
    if (!quiet) {
        std::printf(
            "%s, height scale %g, on the ground plane %dx%d, %zu shaded pixels, filter %s, %s,\n"
            "%d thread(s); truth %d subsamples per pixel (mean radiance %.4g); alpha %.3g,\n"
            "f0 %.3g, LEADR masking %s\n",
            source.c_str(), double(p.height_scale), p.plane.width, p.plane.height, r.pixels,
            filter_name(p.opt.filter),
            isa_name(p.config.isa == Isa::Auto ? active_isa() : p.config.isa), p.config.threads,
            p.samples, r.mean_truth, double(p.base_roughness), double(p.f0),
            leadr_masking_name(p.masking));
        std::printf("%-11s %12s %10s\n", "method", "ns/sample", "rmse");
        for (size_t m = 0; m < r.methods.size(); ++m)
            std::printf("%-11s %12.2f %10.5f\n", r.methods[m].c_str(), r.ns[m], r.rmse[m]);
        if (r.truth_noise >= 0)
            std::printf("%-11s %12s %10.5f\n", "truth_noise", "", r.truth_noise);
        std::printf("\n%-10s %9s %8s", "split", "band", "pixels");
        for (const std::string& m : r.methods) std::printf(" %10s", m.c_str());
        if (r.truth_noise >= 0) std::printf(" %11s", "truth_noise");
        std::printf("\n");
        for (const LeadrBand& b : r.bands) {
            char band[32];
            std::snprintf(band, sizeof band, "%g-%g", b.lo,
                          b.hi > 90 && b.split == "view_angle" ? 90.0 : b.hi);
            std::printf("%-10s %9s %8zu", b.split.c_str(), band, b.pixels);
            for (double e : b.rmse) std::printf(" %10.5f", e);
            if (b.truth_noise >= 0) std::printf(" %11.5f", b.truth_noise);
            std::printf("\n%-10s %9s %8s", "", "mean", "");
            for (double e : b.mean) std::printf(" %10.5f", e);
            std::printf(" %11.5f (truth)\n", b.truth_mean);
        }
        std::printf("wrote %s, %s and images in %s\n", csv_name.c_str(), bands_name.c_str(),
                    dir.c_str());
    }
    return 0;
}

}  // namespace batchtex::cli
