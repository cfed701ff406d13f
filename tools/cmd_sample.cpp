// batchtex sample TEXTURE REQUESTS.exr -o RESULT.exr [--stochastic K --seed S]
#include <cstdio>
#include <string>

#include "batchtex/batchtex.h"

#include "cli.h"
#include "options.h"

namespace batchtex::cli {

int cmd_sample(const std::vector<std::string>& argv) {
    Args args(argv, with_texture_options({"o", "threads", "repeat", "stochastic", "seed"}),
              with_texture_flags({"help", "h", "v", "raw"}));
    if (args.has("help") || args.has("h") || args.positional().size() != 2 || !args.has("o")) {
        std::printf(
            "usage: batchtex sample TEXTURE REQUESTS.exr -o RESULT.exr [options]\n"
            "  TEXTURE          any image OIIO reads (a .tx or mipmapped EXR keeps its levels)\n"
            "  REQUESTS.exr     float channels s, t, dsdx, dtdx, dsdy, dtdy (any order)\n"
            "  -o RESULT.exr    the texture's channels at each request, same size\n"
            "%s"
            "  --threads N      0 = all cores (default)\n"
            "  --repeat N       time N runs, report the median (default 1)\n"
            "  --stochastic K   stochastic filtering: each result is the mean of K draws, each\n"
            "                   one texel drawn with its weight in the filter (bilinear,\n"
            "                   trilinear, aniso, ewa; K = 1 gives single draws)\n"
            "  --seed S         the draws' seed (default 0): the same S, the same draws\n"
            "  --raw            keep 8-bit sRGB texels as they are (no linearisation)\n"
            "  -v               verbose\n",
            kTextureOptionsHelp);
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    const bool verbose = args.has("v");
    const std::string& tex_file = args.positional()[0];
    const std::string& req_file = args.positional()[1];
    const TextureOpt opt = texture_options(args);
    const SampleConfig config = sample_config(args, 0);
    const int repeat = args.get_int("repeat", 1);
    if (repeat < 1) throw Error("--repeat must be >= 1");
    const bool stochastic = args.has("stochastic");
    StochasticOpt st;
    if (stochastic) {
        st.draws = args.get_int("stochastic", 1);
        if (st.draws < 1) throw Error("--stochastic: K must be >= 1");
    }
    if (args.has("seed")) {
        if (!stochastic) throw Error("--seed: only with --stochastic K");
        const std::string v = args.get("seed", "");
        size_t pos = 0;
        try {
            if (!v.empty() && v[0] != '-') st.seed = std::stoull(v, &pos);
        } catch (...) {
            pos = 0;
        }
        if (pos != v.size() || v.empty())
            throw Error("--seed: '" + v + "' is not a non-negative integer");
    }

    LoadOptions lo;
    lo.linearize_srgb = !args.has("raw");
    if (verbose) std::printf("Reading %s\n", tex_file.c_str());
    const MipPyramid tex = load_texture(tex_file, lo);
    if (verbose) std::printf("Reading %s\n", req_file.c_str());
    const RequestArrays req = read_request_file(req_file);

    const int nc = tex.nchannels();
    std::vector<float> result(size_t(nc) * req.size());
    const double secs = median_seconds(repeat, [&] {
        if (stochastic)
            sample_stochastic(tex, opt, req.view(), nc, result.data(), st, config);
        else
            sample(tex, opt, req.view(), nc, result.data(), config);
    });

    Image out(req.width, req.height, nc);
    for (size_t i = 0; i < req.size(); ++i)
        for (int c = 0; c < nc; ++c) out.texels[i * nc + c] = result[c * req.size() + i];
    if (verbose) std::printf("Writing %s\n", args.get("o", "").c_str());
    write_image(args.get("o", ""), out);
    std::printf("requests: %zu  filter: %s  threads: %d  path: %s\n", req.size(),
                filter_name(opt.filter), config.threads, code_path(tex, config).c_str());
    if (stochastic)
        std::printf("stochastic: %d draws per request, seed %llu\n", st.draws,
                    static_cast<unsigned long long>(st.seed));
    std::printf("ns/sample: %.2f\n", secs * 1e9 / double(std::max<size_t>(1, req.size())));
    return 0;
}

}  // namespace batchtex::cli
