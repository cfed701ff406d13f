// batchtex lean: naive filtered normals vs LEAN vs the supersampled truth on a shiny,
// bumpy ground plane; images, and lean.csv with the error and time of each.
#include <cstdio>
#include <string>
#include <unistd.h>

#include "batchtex/batchtex.h"
#include "batchtex/lean.h"

#include "cli.h"
#include "lobe_options.h"
#include "report/lean_scene.h"

namespace batchtex::cli {

namespace {

const char* kLeanHelp =
    "usage: batchtex lean [NORMALMAP] -o DIR [options]\n"
    "  Renders a shiny bumpy ground plane under a directional light three ways: (a) naive\n"
    "  (the normal map filtered, renormalised, shaded with the base roughness), (b) LEAN\n"
    "  (the moment maps filtered, shaded with the lobe they give), (c) the supersampled\n"
    "  truth (each subsample shaded with the base-level normal). Prints and writes\n"
    "  DIR/lean.csv (method, ns_per_sample, rmse; rmse against the truth over the plane's\n"
    "  pixels, linear radiance) and DIR/{naive,lean,truth,naive_error,lean_error}.{exr,png}.\n"
    "  NORMALMAP: any OIIO image (8/16-bit: [0,1] -> [-1,1], no sRGB decode; float: as is);\n"
    "  without it a built-in procedural bump map (sums of sines, wavelengths 8-32 texels).\n"
    "  -o DIR              output directory (required)\n"
    "  --filter NAME       trilinear|aniso|ewa|bilinear|point (default ewa), for both methods\n"
    "  --isa NAME          auto|scalar|sse4|avx2|avx512 (default auto)\n"
    "  --threads N         threads of the timed lookups and shading (default 1)\n"
    "  --truth-threads N   threads of the truth (default 0 = all cores)\n"
    "  --samples N         truth subsamples per pixel (default 256)\n"
    "  --seed S            truth jitter seed (default 1)\n"
    "  --repeat N          timing runs, median reported (default 3)\n"
    "  --roughness A       base Beckmann alpha (default 0.05)\n"
    "  --f0 F              Schlick reflectance at normal incidence (default 0.9)\n"
    "  --masking M         vcavity|smith: the BRDF's G (default vcavity: lobe-independent,\n"
    "                      so f is linear in the NDF as LEAN's filtering assumes)\n"
    "  --irradiance E      light irradiance (default 0.25)\n"
    "  --size N            procedural map size (default 512)\n"
    "  --encoding E        auto|unorm|signed (default auto)\n"
    "  --flip-y            negate the map's y (OpenGL-style green up)\n"
    "  --width W --height H --magnification M   the ground plane (default 640 x 400, 4)\n"
    "  -q                  no progress bar\n";

NormalEncoding parse_encoding(const std::string& e) {
    if (e == "auto") return NormalEncoding::Auto;
    if (e == "unorm") return NormalEncoding::Unorm;
    if (e == "signed") return NormalEncoding::Signed;
    throw Error("--encoding: '" + e + "' is not auto, unorm or signed");
}

}  // namespace

int cmd_lean(const std::vector<std::string>& argv) {
    Args args(argv, with_lobe_scene_options({"encoding"}), {"help", "h", "q", "flip-y"});
    if (args.has("help") || args.has("h") || !args.has("o") || args.positional().size() > 1) {
        std::printf("%s", kLeanHelp);
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    const bool quiet = args.has("q");
    const std::string dir = args.get("o", "");
    make_dir(dir);

    LeanSceneParams p;
    lobe_scene_options(args, p);
    p.masking = parse_lean_masking(args.get("masking", "vcavity"));

    std::string source;
    Image normals;
    if (args.positional().empty()) {
        const int size = args.get_int("size", 512);
        normals = procedural_bump_normals(size);
        source = "procedural bump map " + std::to_string(size) + "x" + std::to_string(size);
    } else {
        source = args.positional()[0];
        normals = load_normal_map(source, parse_encoding(args.get("encoding", "auto")),
                                  args.has("flip-y"));
    }
    const LeanSceneResult r = render_lean_scene(normals, p);

    const std::pair<const char*, const Image*> images[] = {{"naive", &r.naive},
                                                           {"lean", &r.lean},
                                                           {"truth", &r.truth},
                                                           {"naive_error", &r.naive_error},
                                                           {"lean_error", &r.lean_error}};
    for (const auto& [name, img] : images) {
        write_image(dir + "/" + name + ".exr", *img);
        write_image(dir + "/" + name + ".png", *img);
    }
    const std::string csv_name = dir + "/lean.csv";
    std::FILE* csv = std::fopen(csv_name.c_str(), "w");
    if (!csv) throw Error("cannot write '" + csv_name + "'");
    std::fprintf(csv, "method,ns_per_sample,rmse\n");
    std::fprintf(csv, "naive,%.3f,%.6g\n", r.naive_ns, r.naive_rmse);
    std::fprintf(csv, "lean,%.3f,%.6g\n", r.lean_ns, r.lean_rmse);
    std::fclose(csv);
    if (!quiet) {
        std::printf(
            "%s on the ground plane %dx%d, %zu shaded pixels, filter %s, %s, %d thread(s);\n"
            "truth %d subsamples per pixel; alpha %.3g, f0 %.3g, masking %s\n",
            source.c_str(), p.plane.width, p.plane.height, r.pixels, filter_name(p.opt.filter),
            isa_name(p.config.isa == Isa::Auto ? active_isa() : p.config.isa), p.config.threads,
            p.samples, double(p.base_roughness), double(p.f0), lean_masking_name(p.masking));
        std::printf("%-8s %14s %12s\n", "method", "ns/sample", "rmse");
        std::printf("%-8s %14.2f %12.6f\n", "naive", r.naive_ns, r.naive_rmse);
        std::printf("%-8s %14.2f %12.6f\n", "lean", r.lean_ns, r.lean_rmse);
        std::printf("wrote %s and images in %s\n", csv_name.c_str(), dir.c_str());
    }
    return 0;
}

}  // namespace batchtex::cli
