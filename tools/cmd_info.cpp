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
    // What the kernels read: the texel format as held, and which channels decode from sRGB.
    std::string decode;
    if (tex.srgb_channels() != 0) {
        decode = " (channels";
        for (int c = 0; c < tex.nchannels(); ++c)
            if (tex.srgb_channels() >> c & 1u) decode += " " + std::to_string(c);
        decode += " sRGB-encoded, decoded to linear light in the kernels)";
    } else if (lo.linearize_srgb && (fi.format == "uint8" || fi.format == "uint16") &&
               tex.format() != TexelFormat::UInt8 && tex.format() != TexelFormat::UInt16) {
        decode = " (8/16-bit sRGB data decoded to linear light on load)";
    }
    std::printf("texel format in memory: %s, %d channel%s%s\n", texel_format_name(tex.format()),
                tex.nchannels(), tex.nchannels() == 1 ? "" : "s", decode.c_str());
    const size_t value_bytes = texel_format_size(tex.format());
    for (int l = 0; l < tex.nlevels(); ++l)
        std::printf("level %d: %d x %d, %zu bytes%s\n", l, tex.width(l), tex.height(l),
                    size_t(tex.width(l)) * tex.height(l) * tex.nchannels() * value_bytes,
                    l < int(fi.levels.size()) && fi.levels[l].width == tex.width(l) &&
                            fi.levels[l].height == tex.height(l)
                        ? "  (from the file)"
                        : "");
    std::printf("bytes: %zu\n", tex.bytes());
}

}  // namespace

int cmd_info(const std::vector<std::string>& argv) {
    Args args(argv, {"srgb8"}, {"help", "h", "raw", "float"});
    if (args.has("help") || args.has("h") || args.positional().size() != 1) {
        std::printf(
            "usage: batchtex info TEXTURE [--raw] [--float]\n"
            "  TEXTURE   any image OIIO reads; a name with <UDIM> lists every tile found\n"
            "  --raw     as batchtex sample --raw (no sRGB decoding)\n"
            "  --float   hold the texels as float (default: the file's 8-bit, 16-bit or half)\n"
            "  --srgb8 F how 8-bit sRGB data is held: half (default), uint16, uint8 (the\n"
            "            sRGB codes, decoded in the kernels) or float\n"
            "Prints the file's format, channels and mip levels, then the texel format held\n"
            "in memory, each level's size and bytes, and a line 'bytes: N' with the texel\n"
            "storage as loaded (per tile for UDIM).\n");
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    LoadOptions lo;
    lo.linearize_srgb = !args.has("raw");
    lo.keep_format = !args.has("float");
    if (args.has("srgb8")) lo.srgb8_format = parse_texel_format(args.get("srgb8", ""));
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
