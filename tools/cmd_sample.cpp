// batchtex sample TEXTURE [TEXTURE ...] REQUESTS.exr -o RESULT.exr [--stochastic K --seed S]
//   [--derivs] [--cache-mb N]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "batchtex/batchtex.h"

#include "cli.h"
#include "options.h"

namespace batchtex::cli {

int cmd_sample(const std::vector<std::string>& argv) {
    Args args(argv,
              with_texture_options({"o", "threads", "repeat", "stochastic", "seed", "cache-mb"}),
              with_texture_flags({"help", "h", "v", "raw", "derivs"}));
    if (args.has("help") || args.has("h") || args.positional().size() < 2 || !args.has("o")) {
        std::printf(
            "usage: batchtex sample TEXTURE [TEXTURE ...] REQUESTS.exr -o RESULT.exr [options]\n"
            "  TEXTURE          any image OIIO reads (a .tx or mipmapped EXR keeps its levels);\n"
            "                   a name with <UDIM> (wood.<UDIM>.tx) is a UDIM asset, its tiles\n"
            "                   read when a request needs them\n"
            "  REQUESTS.exr     float channels s, t, dsdx, dtdx, dsdy, dtdy (any order), and\n"
            "                   optionally texture: each request's index into the TEXTURE list\n"
            "                   (without it every request takes the first)\n"
            "  -o RESULT.exr    the texture's channels at each request, same size\n"
            "%s"
            "                   (UDIM assets: clamp unless a wrap is given)\n"
            "  --threads N      0 = all cores (default)\n"
            "  --repeat N       time N runs, report the median (default 1)\n"
            "  --raw            keep 8-bit sRGB texels as they are (no linearisation)\n"
            "  --stochastic K   stochastic filtering (one texture): each result is the mean of\n"
            "                   K draws, each one texel drawn with its weight in the filter\n"
            "                   (bilinear, trilinear, aniso, ewa; K = 1 gives single draws)\n"
            "  --seed S         the draws' seed (default 0): the same S, the same draws\n"
            "  --derivs         also the result's derivatives in s and t: channels R.ds, R.dt,\n"
            "                   G.ds, ... (each texture channel's name with .ds and .dt) after\n"
            "                   the result's (not with --stochastic)\n"
            "  --cache-mb N     read the textures through a tile cache of N MiB: files are\n"
            "                   opened when first needed and their 64x64 tiles read on demand\n"
            "                   (.tx and tiled mipmapped EXR; other files are loaded whole);\n"
            "                   prints the tiles and bytes read and the cache's peak\n"
            "  -v               verbose\n"
            "Requests with a texture index out of range or not an integer, on a UDIM tile with\n"
            "no file, or on a tile that fails to read get the fill value and are counted.\n",
            kTextureOptionsHelp);
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    const bool verbose = args.has("v");
    const std::vector<std::string> tex_files(args.positional().begin(),
                                             args.positional().end() - 1);
    const std::string& req_file = args.positional().back();
    const TextureOpt opt = texture_options(args);
    const SampleConfig config = sample_config(args, 0);
    const int repeat = args.get_int("repeat", 1);
    if (repeat < 1) throw Error("--repeat must be >= 1");
    const bool stochastic = args.has("stochastic");
    StochasticOpt st;
    if (stochastic) {
        st.draws = args.get_int("stochastic", 1);
        if (st.draws < 1) throw Error("--stochastic: K must be >= 1");
        if (tex_files.size() != 1 || is_udim_pattern(tex_files[0]))
            throw Error("--stochastic: takes one texture (not several, not a <UDIM> asset)");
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
    const bool derivs = args.has("derivs");
    if (derivs && stochastic)
        throw Error("--derivs: not with --stochastic (stochastic filtering gives no derivatives)");
    const bool wrap_given = args.has("wrap") || args.has("swrap") || args.has("twrap");

    std::shared_ptr<TileCache> cache;
    if (args.has("cache-mb")) {
        if (stochastic) throw Error("--cache-mb: not with --stochastic");
        const int mb = args.get_int("cache-mb", 0);
        if (mb < 1) throw Error("--cache-mb: N must be at least 1 (MiB)");
        cache = std::make_shared<TileCache>(size_t(mb) << 20);
    }

    LoadOptions lo;
    lo.linearize_srgb = !args.has("raw");
    TextureSet set = cache ? TextureSet(cache) : TextureSet();
    for (const std::string& f : tex_files) {
        if (verbose) std::printf("Reading %s\n", f.c_str());
        TextureParams p{opt.swrap, opt.twrap, opt.fill};
        if (is_udim_pattern(f) && !wrap_given) p = TextureParams::udim_default();
        set.add_file(f, p, lo);
    }
    if (verbose) std::printf("Reading %s\n", req_file.c_str());
    const RequestArrays req = read_request_file(req_file);

    // Texture indices: integers in [0, number of textures); anything else is a bad handle.
    std::vector<TextureHandle> handles;
    if (!req.texture.empty()) {
        handles.resize(req.size());
        for (size_t i = 0; i < req.size(); ++i) {
            const float v = req.texture[i];
            handles[i] = v >= 0.0f && v < float(set.size()) && v == std::floor(v) ? TextureHandle(v)
                                                                                  : kNoTexture;
        }
    }
    // A UDIM tile's channels are known once it is read: sample 4, keep what the set has.
    // Cached textures: their headers now (a file that cannot be opened is an error here,
    // as it is when loaded whole).
    bool any_udim = false;
    for (TextureHandle h = 0; h < set.size(); ++h) {
        any_udim |= set.is_udim(h);
        if (cache && !set.is_udim(h)) set.open(h);
    }
    const int nc_call = any_udim ? 4 : set.nchannels();
    std::vector<float> result(size_t(nc_call) * req.size());
    std::vector<float> dresultds(derivs ? result.size() : 0), dresultdt(dresultds.size());
    SetSampleReport report;
    const double secs = median_seconds(repeat, [&] {
        if (stochastic)
            sample_stochastic(set.texture(0), opt, req.view(), nc_call, result.data(), st, config);
        else
            report = sample(set, opt, req.view(), handles.empty() ? nullptr : handles.data(), 0,
                            nc_call, result.data(), derivs ? dresultds.data() : nullptr,
                            derivs ? dresultdt.data() : nullptr, config);
    });
    const int nc = std::max(1, set.nchannels());

    // With --derivs: the result's channels, then each one's .ds and .dt.
    const int nc_out = derivs ? 3 * nc : nc;
    Image out(req.width, req.height, nc_out);
    for (size_t i = 0; i < req.size(); ++i)
        for (int c = 0; c < nc; ++c) {
            const size_t k = c * req.size() + i;
            out.texels[i * nc_out + c] = result[k];
            if (derivs) {
                out.texels[i * nc_out + nc + 2 * c] = dresultds[k];
                out.texels[i * nc_out + nc + 2 * c + 1] = dresultdt[k];
            }
        }
    std::vector<std::string> names;
    if (derivs) {
        // The names a plain result gets (OIIO's defaults), then the derivatives'.
        for (int c = 0; c < nc; ++c)
            names.push_back(nc == 1 ? std::string("Y")
                            : c < 4 ? std::string(1, "RGBA"[c])
                                    : "channel" + std::to_string(c));
        for (int c = 0; c < nc; ++c) {
            names.push_back(names[size_t(c)] + ".ds");
            names.push_back(names[size_t(c)] + ".dt");
        }
    }
    if (verbose) std::printf("Writing %s\n", args.get("o", "").c_str());
    write_image(args.get("o", ""), out, names);
    for (const std::string& e : report.errors) std::fprintf(stderr, "batchtex: %s\n", e.c_str());
    const std::string path =
        set.size() == 1 && !set.is_udim(0) && !cache
            ? code_path(set.texture(0), config)
            : std::string(isa_name(config.isa == Isa::Auto ? active_isa() : config.isa));
    std::printf("requests: %zu  textures: %zu  filter: %s  threads: %d  path: %s\n", req.size(),
                set.size(), filter_name(opt.filter), config.threads, path.c_str());
    if (stochastic)
        std::printf("stochastic: %d draws per request, seed %llu\n", st.draws,
                    static_cast<unsigned long long>(st.seed));
    if (report.filled())
        std::printf(
            "filled: %zu (texture index out of range: %zu, no tile: %zu, tile unreadable: "
            "%zu)\n",
            report.filled(), report.bad_handle, report.missing_tile, report.failed_tile);
    std::printf("ns/sample: %.2f\n", secs * 1e9 / double(std::max<size_t>(1, req.size())));
    if (cache) {
        const TileCacheStats cs = cache->stats();
        std::printf("tiles read: %llu\n", static_cast<unsigned long long>(cs.tiles_read));
        std::printf("bytes read: %llu\n", static_cast<unsigned long long>(cs.bytes_read));
        std::printf("peak cache bytes: %zu\n", cs.peak_bytes);
        if (cs.backing_textures)
            std::printf("held whole (not tiled in the file): %zu textures, %zu bytes\n",
                        cs.backing_textures, cs.backing_bytes);
    }
    return 0;
}

}  // namespace batchtex::cli
