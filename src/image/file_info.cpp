// read_texture_info: a texture file's levels, texel format and layout, from its headers.
#include <OpenImageIO/imageio.h>

#include "batchtex/image.h"

#include "image/file_check.h"

namespace batchtex {

TextureFileInfo read_texture_info(const std::string& filename) {
    detail::check_file_headers(filename);
    auto in = OIIO::ImageInput::open(filename);
    if (!in) throw Error("cannot read '" + filename + "': " + OIIO::geterror());
    TextureFileInfo info;
    info.format_name = in->format_name();
    const OIIO::ImageSpec& spec = in->spec();
    info.nchannels = spec.nchannels;
    info.format = spec.format.c_str();
    info.tiled = spec.tile_width > 0;
    info.tile_width = spec.tile_width;
    info.tile_height = spec.tile_height;
    info.color_space = spec.get_string_attribute("oiio:ColorSpace");
    info.texture_format = spec.get_string_attribute("textureformat");
    // Levels past a few dozen would not be a valid chain; stop there rather than loop.
    for (int m = 0; m < 64 && in->seek_subimage(0, m); ++m)
        info.levels.push_back({in->spec().width, in->spec().height});
    return info;
}

}  // namespace batchtex
