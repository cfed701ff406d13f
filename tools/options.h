// Texture options on the command line, shared by the subcommands.
#pragma once

#include <string>
#include <vector>

#include "batchtex/sampler.h"
#include "batchtex/types.h"

#include "cli.h"

namespace batchtex::cli {

inline const char* kTextureOptionsHelp =
    "  --filter NAME    point|bilinear|bicubic|trilinear|aniso|ewa (default trilinear), or\n"
    "                   auto (= auto:ewa) or auto:NAME: each request takes the cheapest filter\n"
    "                   that meets NAME's quality (magnified requests: bilinear)\n"
    "  --wrap MODE      black|clamp|periodic|mirror for both axes (default periodic),\n"
    "                   or --swrap / --twrap per axis\n"
    "  --norm NAME      level-of-detail norm auto|max_abs|rms|det|svd (default auto: svd\n"
    "                   for point and bicubic, rms for bilinear and trilinear)\n"
    "  --lodbias B      added to the level of detail (default 0)\n"
    "  --anisotropic A  max anisotropy, 1..64 (default 16)\n"
    "  --nomip          point, bilinear, bicubic use level 0 only\n"
    "  --isa NAME       auto|scalar|sse4|avx2|avx512 (default auto: the best this CPU has,\n"
    "                   or BATCHTEX_ISA if lower)\n"
    "  --gather         fetch texels with hardware gathers instead of loads\n"
    "  --plan MODE      auto|on|off: sort requests by footprint cost first (default auto:\n"
    "                   where it pays)\n";

inline std::vector<std::string> with_texture_options(std::vector<std::string> v) {
    for (const char* o :
         {"filter", "wrap", "swrap", "twrap", "norm", "lodbias", "anisotropic", "isa", "plan"})
        v.push_back(o);
    return v;
}

inline TextureOpt texture_options(const Args& a) {
    TextureOpt o;
    std::string filter = a.get("filter", "trilinear");
    if (filter == "auto") filter = "auto:ewa";
    if (filter.rfind("auto:", 0) == 0) {
        o.auto_filter = true;
        filter = filter.substr(5);
    }
    o.filter = parse_filter(filter);
    o.swrap = o.twrap = parse_wrap(a.get("wrap", "periodic"));
    if (a.has("swrap")) o.swrap = parse_wrap(a.get("swrap", ""));
    if (a.has("twrap")) o.twrap = parse_wrap(a.get("twrap", ""));
    o.norm = parse_norm(a.get("norm", "auto"));
    o.lod_bias = float(a.get_double("lodbias", 0.0));
    o.anisotropic = float(a.get_double("anisotropic", 16.0));
    o.mipmap = !a.has("nomip");
    return o;
}

/// Flags that go with the texture options.
inline std::vector<std::string> with_texture_flags(std::vector<std::string> v) {
    for (const char* o : {"nomip", "gather"}) v.push_back(o);
    return v;
}

inline SampleConfig sample_config(const Args& a, int default_threads) {
    SampleConfig c;
    c.threads = a.get_int("threads", default_threads);
    c.isa = parse_isa(a.get("isa", "auto"));
    c.hw_gather = a.has("gather");
    const std::string plan = a.get("plan", "auto");
    if (plan == "on")
        c.plan = SampleConfig::Plan::On;
    else if (plan == "off")
        c.plan = SampleConfig::Plan::Off;
    else if (plan != "auto")
        throw Error("--plan: '" + plan + "' is not auto, on or off");
    return c;
}

}  // namespace batchtex::cli
