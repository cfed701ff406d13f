// Image files through OpenImageIO: loading (with the file's own mip levels), writing.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include <OpenImageIO/imageio.h>

#include "batchtex/image.h"

#include "image/file_check.h"
#include "image/image_write.h"
#include "image/texture_input.h"

namespace batchtex {

namespace {

// Texel coordinates are clamped to [-2, 3] repeats before they become ints, so a level up
// to 2^24 texels wide keeps every index far inside int32.
constexpr int kMaxDimension = 1 << 24;

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

[[noreturn]] void fail(const std::string& filename, const std::string& why) {
    throw Error("cannot load '" + filename + "': " + why);
}

bool is_srgb(const OIIO::ImageSpec& spec) {
    if (spec.format != OIIO::TypeDesc::UINT8 && spec.format != OIIO::TypeDesc::UINT16) return false;
    const std::string cs = lower(spec.get_string_attribute("oiio:ColorSpace"));
    if (cs.empty()) return spec.format == OIIO::TypeDesc::UINT8;
    return cs == "srgb" || cs == "srgb_texture" || cs.find("srgb") == 0;
}

using OpenedInput = detail::TextureInput;
using detail::OpenFor;

// The in-memory format of a texture: the file's own (8-bit, 16-bit, half) when kept, with
// 8-bit sRGB as opt.srgb8_format; float for every other type.
void choose_format(OpenedInput& r, const LoadOptions& opt) {
    const OIIO::TypeDesc t = r.spec.format;
    if (!opt.keep_format) return;
    if (t == OIIO::TypeDesc::UINT8) {
        if (!r.srgb) {
            r.format = TexelFormat::UInt8, r.read_raw = true;
        } else if (opt.srgb8_format == TexelFormat::UInt8) {
            r.format = TexelFormat::UInt8, r.read_raw = true;
            for (int c = 0; c < r.nchannels; ++c)
                if (c != r.spec.alpha_channel) r.srgb_channels |= 1u << c;
        } else {
            r.format = opt.srgb8_format;  // decoded to float on read, stored in this format
        }
    } else if (t == OIIO::TypeDesc::UINT16) {
        if (!r.srgb) r.format = TexelFormat::UInt16, r.read_raw = true;
    } else if (t == OIIO::TypeDesc::HALF) {
        r.format = TexelFormat::Half, r.read_raw = true;
    }
}

OIIO::TypeDesc oiio_type(TexelFormat f) {
    switch (f) {
        case TexelFormat::Half:
            return OIIO::TypeDesc::HALF;
        case TexelFormat::UInt16:
            return OIIO::TypeDesc::UINT16;
        case TexelFormat::UInt8:
            return OIIO::TypeDesc::UINT8;
        default:
            return OIIO::TypeDesc::FLOAT;
    }
}

std::string size_str(int w, int h) {
    return std::to_string(w) + "x" + std::to_string(h);
}

// Texel bytes (es bytes a value) of a w x h image and of the whole chain from w x h down
// to 1x1 (the MipPyramid's storage, padded and rounded up to whole floats), in double so
// that no declared size can overflow.
double image_bytes(int w, int h, int nc, size_t es = sizeof(float)) {
    return double(w) * h * nc * double(es);
}
double chain_bytes(int w, int h, int nc, size_t es) {
    double b = 0;
    for (;; w = std::max(1, w / 2), h = std::max(1, h / 2)) {
        b += double(w) * h * nc;
        if (w == 1 && h == 1) break;
    }
    return std::ceil((b + MipPyramid::kTailPadding) * double(es) / 4) * 4;
}

// Everything the loader will allocate is known from the headers: check it all against
// the cap before any texel is read. pyramid: load_texture, which holds the levels it reads
// and the pyramid it builds from them at once.
OpenedInput open_input(const std::string& filename, const LoadOptions& opt, OpenFor purpose) {
    const bool pyramid = purpose != OpenFor::Image;
    OpenedInput r;
    detail::check_file_headers(filename);
    r.in = detail::open_image_input(filename);
    if (!r.in) fail(filename, detail::oiio_error(nullptr));
    r.spec = r.in->spec();
    const OIIO::ImageSpec& s = r.spec;
    if (s.width < 1 || s.height < 1 || s.nchannels < 1)
        fail(filename, "empty image (" + size_str(s.width, s.height) + ", " +
                           std::to_string(s.nchannels) + " channels)");
    if (s.depth > 1) fail(filename, "volume textures are not supported");
    if (s.width > kMaxDimension || s.height > kMaxDimension)
        fail(filename, "size " + size_str(s.width, s.height) + " exceeds the limit of " +
                           std::to_string(kMaxDimension) + " per axis");
    r.nchannels = std::min(s.nchannels, 4);
    auto over_cap = [&](double bytes, const std::string& what) {
        if (bytes > double(opt.max_bytes))
            fail(filename, what + " needs " + std::to_string(size_t(bytes)) +
                               " bytes, over the loader's cap of " + std::to_string(opt.max_bytes) +
                               " bytes (LoadOptions::max_bytes)");
    };
    // OIIO decodes a scanline or a tile at a time in the file's own format and channels.
    const double chunk = s.tile_width > 0 ? double(s.tile_width) * std::max(1, s.tile_height) *
                                                std::max(1, s.tile_depth) * s.pixel_bytes(true)
                                          : double(s.width) * s.pixel_bytes(true);
    over_cap(chunk, "a " + std::string(s.tile_width > 0 ? "tile" : "scanline") + " of " +
                        std::to_string(s.nchannels) + " channels");
    r.srgb = opt.linearize_srgb && is_srgb(s);
    if (pyramid) choose_format(r, opt);
    const size_t read_es = r.read_raw ? texel_format_size(r.format) : sizeof(float);
    double bytes = image_bytes(s.width, s.height, r.nchannels, read_es);
    if (pyramid) {
        // The file's own mip levels must be the chain's sizes (checked here, before any is
        // allocated); they are read, then copied into the pyramid.
        if (opt.use_file_mips) {
            int w = s.width, h = s.height;
            for (int m = 1; r.in->seek_subimage(0, m); ++m) {
                w = std::max(1, w / 2), h = std::max(1, h / 2);
                const OIIO::ImageSpec& ls = r.in->spec();
                if (ls.width != w || ls.height != h)
                    fail(filename, "mip level " + std::to_string(m) + " is " +
                                       size_str(ls.width, ls.height) + ", expected " +
                                       size_str(w, h) + " (each level halves, rounding down)");
                if (ls.nchannels < r.nchannels)
                    fail(filename, "mip level " + std::to_string(m) + " has " +
                                       std::to_string(ls.nchannels) + " channels, level 0 has " +
                                       std::to_string(s.nchannels));
                bytes += image_bytes(w, h, r.nchannels, read_es);
                r.nlevels = m + 1;
                if (w == 1 && h == 1) break;
            }
        }
        bytes += chain_bytes(s.width, s.height, r.nchannels, texel_format_size(r.format));
        // Levels past the file's are built in float (a level and the next at once).
        if (r.format != TexelFormat::Float)
            bytes += 2 * image_bytes(s.width, s.height, r.nchannels);
    }
    // The tile cache holds tiles under its own cap, never the whole texture at once.
    if (purpose == OpenFor::Tiles) return r;
    over_cap(bytes, pyramid ? std::string("the texture (levels as read, plus the pyramid, as ") +
                                  texel_format_name(r.format) + ")"
                            : std::string("the image (as float texels)"));
    return r;
}

Image read_level(OpenedInput& f, const std::string& filename, int miplevel) {
    if (!f.in->seek_subimage(0, miplevel))
        fail(filename, "cannot seek to mip level " + std::to_string(miplevel) + ": " +
                           detail::oiio_error(f.in.get()));
    const OIIO::ImageSpec& s = f.in->spec();
    Image img(s.width, s.height, f.nchannels);
    if (!f.in->read_image(0, miplevel, 0, f.nchannels, OIIO::TypeDesc::FLOAT, img.texels.data()))
        fail(filename, "reading mip level " + std::to_string(miplevel) +
                           " failed: " + detail::oiio_error(f.in.get()));
    detail::decode_read_floats(f, s.alpha_channel, img.texels.data(), img.texels.size());
    return img;
}

// A level in the file's own format, kept bit for bit.
MipPyramid::RawLevel read_raw_level(OpenedInput& f, const std::string& filename, int miplevel) {
    if (!f.in->seek_subimage(0, miplevel))
        fail(filename, "cannot seek to mip level " + std::to_string(miplevel) + ": " +
                           detail::oiio_error(f.in.get()));
    const OIIO::ImageSpec& s = f.in->spec();
    MipPyramid::RawLevel lv;
    lv.width = s.width, lv.height = s.height, lv.nchannels = f.nchannels;
    lv.bytes.resize(size_t(s.width) * s.height * f.nchannels * texel_format_size(f.format));
    if (!f.in->read_image(0, miplevel, 0, f.nchannels, oiio_type(f.format), lv.bytes.data()))
        fail(filename, "reading mip level " + std::to_string(miplevel) +
                           " failed: " + detail::oiio_error(f.in.get()));
    return lv;
}

}  // namespace

namespace detail {

std::unique_ptr<OIIO::ImageInput> open_image_input(const std::string& filename) {
    // Straight (unassociated) alpha as stored: OIIO would premultiply 8-bit PNG colour by
    // alpha before the sRGB decode, which is wrong in both orders.
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    return OIIO::ImageInput::open(filename, &config);
}

std::string oiio_error(OIIO::ImageInput* in) {
    std::string e = in ? in->geterror() : OIIO::geterror();
    while (!e.empty() && (e.back() == '\n' || e.back() == ' ')) e.pop_back();
    return e.empty() ? "unknown error" : e;
}

OIIO::TypeDesc TextureInput::read_type() const {
    return read_raw ? oiio_type(format) : OIIO::TypeDesc::FLOAT;
}

TextureInput open_texture_input(const std::string& filename, const LoadOptions& opt, OpenFor what) {
    return open_input(filename, opt, what);
}

void decode_read_floats(const TextureInput& f, int alpha, float* v, size_t n) {
    if (!f.srgb) return;
    for (size_t i = 0; i < n; ++i)
        if (int(i % f.nchannels) != alpha) v[i] = srgb_to_linear(v[i]);
}

void store_read_values(const TextureInput& f, int alpha, const void* read, size_t n, uint8_t* dst,
                       float* scratch) {
    if (f.read_raw) {
        std::memcpy(dst, read, n * texel_format_size(f.format));
        return;
    }
    std::memcpy(scratch, read, n * sizeof(float));
    decode_read_floats(f, alpha, scratch, n);
    // load_texture stores decoded levels with no sRGB-encoded channel (from_levels).
    store_texel_values(f.format, 0, f.nchannels, scratch, n, dst);
}

}  // namespace detail

Image load_image(const std::string& filename, const LoadOptions& opt) {
    OpenedInput f = open_input(filename, opt, OpenFor::Image);
    return read_level(f, filename, 0);
}

MipPyramid load_texture(const std::string& filename, const LoadOptions& opt) {
    OpenedInput f = open_input(filename, opt, OpenFor::Texture);
    if (f.read_raw) {
        std::vector<MipPyramid::RawLevel> levels;
        for (int m = 0; m < f.nlevels; ++m) levels.push_back(read_raw_level(f, filename, m));
        try {
            return MipPyramid::from_raw_levels(levels, f.format, f.srgb_channels);
        } catch (const Error& e) {
            fail(filename, e.what());
        } catch (const std::bad_alloc&) {
            fail(filename, "out of memory building the pyramid");
        }
    }
    std::vector<Image> levels;
    levels.push_back(read_level(f, filename, 0));
    for (int m = 1; m < f.nlevels; ++m) levels.push_back(read_level(f, filename, m));
    try {
        return MipPyramid::from_levels(levels, f.format);
    } catch (const Error& e) {
        fail(filename, e.what());
    } catch (const std::bad_alloc&) {
        fail(filename, "out of memory building the pyramid");
    }
}

void write_image(const std::string& filename, const Image& img,
                 const std::vector<std::string>& channel_names) {
    detail::write_image_with_texture_format(filename, img, channel_names, nullptr);
}

namespace detail {

void write_image_with_texture_format(const std::string& filename, const Image& img,
                                     const std::vector<std::string>& channel_names,
                                     const char* exr_texture_format) {
    auto out = OIIO::ImageOutput::create(filename);
    if (!out) throw Error("cannot write '" + filename + "': " + OIIO::geterror());
    const std::string fmt = out->format_name();
    if (exr_texture_format && fmt != "openexr")
        throw Error("cannot write '" + filename + "' with OpenEXR's textureformat '" +
                    exr_texture_format + "': the name gives a " + fmt +
                    " file, not OpenEXR (.exr)");
    const bool eight_bit = !(fmt == "openexr" || fmt == "hdr" || fmt == "tiff");
    OIIO::ImageSpec spec(img.width, img.height, img.nchannels,
                         eight_bit ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
    if (!channel_names.empty()) spec.channelnames = channel_names;
    // (OIIO writes OpenEXR's `envmap` attribute from it.)
    if (exr_texture_format) spec.attribute("textureformat", exr_texture_format);
    if (img.nchannels == 4 || img.nchannels == 2) spec.alpha_channel = img.nchannels - 1;
    std::vector<float> buf;
    const float* data = img.texels.data();
    if (eight_bit) {
        buf = img.texels;
        for (size_t i = 0; i < buf.size(); ++i) {
            float v = buf[i];
            if (int(i % img.nchannels) != spec.alpha_channel) v = linear_to_srgb(std::max(v, 0.0f));
            buf[i] = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
        }
        spec.attribute("oiio:ColorSpace", "sRGB");
        spec.attribute("oiio:UnassociatedAlpha", 1);  // colour is straight, as given
        data = buf.data();
    }
    if (!out->open(filename, spec) || !out->write_image(OIIO::TypeDesc::FLOAT, data) ||
        !out->close())
        throw Error("cannot write '" + filename + "': " + out->geterror());
}

}  // namespace detail

}  // namespace batchtex
