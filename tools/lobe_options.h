// The options the LEAN and LEADR scene commands share (batchtex lean, batchtex leadr).
#pragma once

#include <string>
#include <unistd.h>
#include <vector>

#include "cli.h"
#include "report/lobe_scene.h"

namespace batchtex::cli {

/// v with the shared valued options added.
inline std::vector<std::string> with_lobe_scene_options(std::vector<std::string> v) {
    for (const char* o :
         {"o", "filter", "isa", "threads", "truth-threads", "samples", "seed", "repeat",
          "roughness", "f0", "irradiance", "masking", "size", "width", "height", "magnification"})
        v.push_back(o);
    return v;
}

/// The shared options into p (masking and size are each command's own).
inline void lobe_scene_options(const Args& args, LobeSceneParams& p) {
    p.opt.filter = parse_filter(args.get("filter", "ewa"));
    p.config.isa = parse_isa(args.get("isa", "auto"));
    p.config.threads = args.get_int("threads", 1);
    p.truth_threads = args.get_int("truth-threads", 0);
    p.samples = args.get_int("samples", 256);
    p.seed = uint64_t(args.get_int("seed", 1));
    p.repeat = args.get_int("repeat", 3);
    p.base_roughness = float(args.get_double("roughness", 0.05));
    p.f0 = float(args.get_double("f0", 0.9));
    if (!(p.f0 >= 0 && p.f0 <= 1)) throw Error("--f0 must be in [0, 1]");
    p.irradiance = float(args.get_double("irradiance", 0.25));
    p.plane.width = args.get_int("width", p.plane.width);
    p.plane.height = args.get_int("height", p.plane.height);
    p.plane.magnification = args.get_double("magnification", p.plane.magnification);
    p.progress = !args.has("q") && ::isatty(2);
}

}  // namespace batchtex::cli
