// batchtex: the command-line tool.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "batchtex/version.h"

#include "cli.h"

namespace {

const char* kUsage = R"(batchtex %s: batch texture sampling with known error and cost

usage: batchtex COMMAND [options]

commands:
  report     [SCENE.json] render a scene (default: the built-in ground plane) with every
             filter and setting it asks for; print ns/sample and the error against the
             supersampled truth; write report.md, report.csv, a Pareto plot, heatmaps and
             index.html to -o DIR (--compare oiio adds OIIO TextureSystem's modes)
  render     render the ground plane with one filter: -o FILE.exr (and FILE.png)
  truth      render the supersampled Gaussian truth of the ground plane: -o FILE.exr
  sample     TEXTURE [TEXTURE ...] REQUESTS.exr -o RESULT.exr: run a request file through
             a filter (several textures or a <UDIM> asset: a texture channel picks each)
  info       TEXTURE: levels, texel format, channels and bytes in memory
  requests   write the ground plane's requests as a request file: -o REQUESTS.exr
  hdrmerge   IMG1 IMG2 ... -o OUT.exr: merge a bracket of exposures into a linear HDR
             image (Debevec & Malik response recovery); --demo -o DIR for a built-in one
  lean       [NORMALMAP] -o DIR: naive filtered normals vs LEAN vs truth on a shiny
             bumpy ground plane; images and DIR/lean.csv
  leadr      [HEIGHTMAP] -o DIR: naive vs LEAN vs LEADR vs a ray-traced truth on a shiny
             displaced ground plane; images, DIR/leadr.csv and DIR/leadr_bands.csv
  envconvert IN -o OUT --to LAYOUT: environment maps between lat-long, cube (six
             files, crosses, strips), mirror ball, sphere map and angular map
  envsky     -o SKY.exr: a synthetic HDR lat-long sky with a sun
  envview    MAP -o VIEW.exr: a pinhole camera's view of an environment map (filtered
             lookup by direction with the camera's ray differentials)
  envsample  [MAP] -n N -o SAMPLES.exr: importance-sample an environment map (dx, dy,
             dz, pdf, r, g, b); --estimate compares estimators of irradiance
  envpdf     MAP DIRECTIONS.exr -o PDF.exr: the sampling pdf at given directions

Run 'batchtex COMMAND --help' for a command's options.
)";

}  // namespace

int main(int argc, char** argv) {
    using namespace batchtex::cli;
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
        std::printf(kUsage, BATCHTEX_VERSION_STRING);
        return argc < 2 ? 1 : 0;
    }
    if (!std::strcmp(argv[1], "--version")) {
        std::printf("batchtex %s\n", BATCHTEX_VERSION_STRING);
        return 0;
    }
    const std::string cmd = argv[1];
    const std::vector<std::string> rest(argv + 2, argv + argc);
    try {
        if (cmd == "sample") return cmd_sample(rest);
        if (cmd == "info") return cmd_info(rest);
        if (cmd == "render") return cmd_render(rest);
        if (cmd == "truth") return cmd_truth(rest);
        if (cmd == "report") return cmd_report(rest);
        if (cmd == "requests") return cmd_requests(rest);
        if (cmd == "hdrmerge") return cmd_hdrmerge(rest);
        if (cmd == "lean") return cmd_lean(rest);
        if (cmd == "leadr") return cmd_leadr(rest);
        if (cmd == "envconvert") return cmd_envconvert(rest);
        if (cmd == "envsky") return cmd_envsky(rest);
        if (cmd == "envview") return cmd_envview(rest);
        if (cmd == "envsample") return cmd_envsample(rest);
        if (cmd == "envpdf") return cmd_envpdf(rest);
        std::fprintf(stderr, "batchtex ERROR: unknown command '%s' (try batchtex --help)\n",
                     cmd.c_str());
    } catch (const std::exception& e) {
        std::string line;
        for (int i = 0; i < argc; ++i) line += std::string(i ? " " : "") + argv[i];
        std::fprintf(stderr, "batchtex ERROR: %s\n  in: %s\n", e.what(), line.c_str());
    }
    return 1;
}
