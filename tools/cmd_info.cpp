// batchtex info TEXTURE: what a texture file holds and what it takes in memory.
#include <cstdio>

#include "batchtex/batchtex.h"

#include "cli.h"

namespace batchtex::cli {

namespace {

void print_file(const std::string& filename, const LoadOptions& lo) {
    const TextureFileInfo fi = read_texture_info(filename);
    std::printf("file: %s (%s)\n", filename.c_str(), fi.format_name.c_str());
    std::printf("in the file: %d channels of %s, %zu mip level%s", fi.nchannels, fi.format.c_str(),
                fi.levels.size(), fi.levels.size() == 1 ? "" : "s");
    if (fi.tiled) std::printf(", tiles %dx%d", fi.tile_width, fi.tile_height);
    if (!fi.color_space.empty()) std::printf(", color space %s", fi.color_space.c_str());
    std::printf("\n");
    const MipPyramid tex = load_texture(filename, lo);
    std::printf("texel format: float, %d channel%s%s\n", tex.nchannels(),
                tex.nchannels() == 1 ? "" : "s",
                lo.linearize_srgb ? " (8/16-bit sRGB data decoded to linear light)" : "");
    for (int l = 0; l < tex.nlevels(); ++l)
        std::printf("level %d: %d x %d%s\n", l, tex.width(l), tex.height(l),
                    l < int(fi.levels.size()) && fi.levels[l].width == tex.width(l) &&
                            fi.levels[l].height == tex.height(l)
                        ? "  (from the file)"
                        : "");
    std::printf("bytes: %zu\n", tex.bytes());
}

}  // namespace

int cmd_info(const std::vector<std::string>& argv) {
    Args args(argv, {}, {"help", "h", "raw"});
    if (args.has("help") || args.has("h") || args.positional().size() != 1) {
        std::printf(
            "usage: batchtex info TEXTURE [--raw]\n"
            "  TEXTURE   any image OIIO reads; a name with <UDIM> lists every tile found\n"
            "  --raw     as batchtex sample --raw (no sRGB decoding)\n"
            "Prints the file's format, channels and mip levels, then each level held in\n"
            "memory and a line 'bytes: N' with the texel storage (per tile for UDIM).\n");
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    LoadOptions lo;
    lo.linearize_srgb = !args.has("raw");
    const std::string& f = args.positional()[0];
    if (!is_udim_pattern(f)) {
        print_file(f, lo);
        return 0;
    }
    TextureSet set;
    set.add_file(f, lo);  // finds the tiles (Error if there is none)
    int tiles = 0;
    for (int tile = 1001; tile <= 1999; ++tile) {
        std::string error;
        if (!set.tile(0, tile, &error)) {
            if (!error.empty()) std::printf("tile %d: %s\n", tile, error.c_str());
            continue;
        }
        std::printf("tile %d\n", tile);
        print_file(udim_name(f, tile), lo);
        ++tiles;
    }
    std::printf("tiles: %d  bytes: %zu\n", tiles, set.bytes());
    return 0;
}

}  // namespace batchtex::cli
