// A texture file opened the way load_texture opens it, and load_texture's conversion from
// the values OIIO reads to a pyramid's storage, shared by load_texture and the tile cache
// (so a cached tile holds exactly the bytes load_texture would).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include <OpenImageIO/imageio.h>

#include "batchtex/image.h"

#include "image/texel_store.h"

namespace batchtex::detail {

struct TextureInput {
    std::unique_ptr<OIIO::ImageInput> in;
    OIIO::ImageSpec spec;
    int nchannels = 0;
    int nlevels = 1;  ///< file mip levels that will be read
    bool srgb = false;
    /// load_texture: the pyramid's format, and whether the levels are read in it (the
    /// file's own values, kept bit for bit) rather than as decoded float.
    TexelFormat format = TexelFormat::Float;
    bool read_raw = false;
    unsigned srgb_channels = 0;  ///< with read_raw: the channels kept sRGB-encoded
    /// The type OIIO is asked to read values in: format's with read_raw, else float.
    OIIO::TypeDesc read_type() const;
};

/// What the file is opened for: load_image (one level as float), load_texture (the pyramid,
/// every byte checked against LoadOptions::max_bytes), or the tile cache (the pyramid's
/// format and the file's mip chain, only one scanline or tile checked against the cap).
enum class OpenFor { Image, Texture, Tiles };

/// Opens the file and checks its headers. Throws Error naming the file.
TextureInput open_texture_input(const std::string& filename, const LoadOptions& opt, OpenFor what);
/// Opens one more ImageInput on the file as open_texture_input does (straight alpha), or
/// null; the reason is then in OIIO::geterror().
std::unique_ptr<OIIO::ImageInput> open_image_input(const std::string& filename);
/// An ImageInput's (or OIIO's global) error message, trimmed, never empty.
std::string oiio_error(OIIO::ImageInput* in);

/// load_texture's decode of values read as float: sRGB to linear on every channel but
/// `alpha` when the texture is sRGB (n values, texels of f.nchannels).
void decode_read_floats(const TextureInput& f, int alpha, float* v, size_t n);
/// n values as read (in f.read_type()) to the texture's storage (f.format) at dst: raw
/// values copied, float ones decoded (decode_read_floats) and stored rounded to nearest
/// (store_texel_values). `scratch` holds n floats.
void store_read_values(const TextureInput& f, int alpha, const void* read, size_t n, uint8_t* dst,
                       float* scratch);

}  // namespace batchtex::detail
