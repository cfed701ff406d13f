// Image files through OpenImageIO: loading (with the file's own mip levels), writing.
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "batchtex/image.h"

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

std::string oiio_error(const OIIO::ImageInput* in) {
    std::string e = in ? in->geterror() : OIIO::geterror();
    while (!e.empty() && (e.back() == '\n' || e.back() == ' ')) e.pop_back();
    return e.empty() ? "unknown error" : e;
}

bool is_srgb(const OIIO::ImageSpec& spec) {
    if (spec.format != OIIO::TypeDesc::UINT8 && spec.format != OIIO::TypeDesc::UINT16)
        return false;
    const std::string cs = lower(spec.get_string_attribute("oiio:ColorSpace"));
    if (cs.empty()) return spec.format == OIIO::TypeDesc::UINT8;
    return cs == "srgb" || cs == "srgb_texture" || cs.find("srgb") == 0;
}

struct OpenedInput {
    std::unique_ptr<OIIO::ImageInput> in;
    OIIO::ImageSpec spec;
    int nchannels = 0;
    bool srgb = false;
};

OpenedInput open_input(const std::string& filename, const LoadOptions& opt, bool pyramid) {
    OpenedInput r;
    // Straight (unassociated) alpha as stored: OIIO would premultiply 8-bit PNG colour by
    // alpha before the sRGB decode, which is wrong in both orders.
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    r.in = OIIO::ImageInput::open(filename, &config);
    if (!r.in) fail(filename, oiio_error(nullptr));
    r.spec = r.in->spec();
    const OIIO::ImageSpec& s = r.spec;
    if (s.width < 1 || s.height < 1 || s.nchannels < 1)
        fail(filename, "empty image (" + std::to_string(s.width) + "x" +
                           std::to_string(s.height) + ", " + std::to_string(s.nchannels) +
                           " channels)");
    if (s.depth > 1) fail(filename, "volume textures are not supported");
    if (s.width > kMaxDimension || s.height > kMaxDimension)
        fail(filename, "size " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                           " exceeds the limit of " + std::to_string(kMaxDimension) + " per axis");
    r.nchannels = std::min(s.nchannels, 4);
    // A pyramid adds a third to the base level; check before allocating anything.
    const double bytes =
        double(s.width) * s.height * r.nchannels * sizeof(float) * (pyramid ? 4.0 / 3.0 : 1.0);
    if (bytes > double(opt.max_bytes))
        fail(filename, "it needs " + std::to_string(size_t(bytes)) +
                           " bytes as float texels, over the loader's cap of " +
                           std::to_string(opt.max_bytes) + " bytes (LoadOptions::max_bytes)");
    r.srgb = opt.linearize_srgb && is_srgb(s);
    return r;
}

Image read_level(OpenedInput& f, const std::string& filename, int miplevel) {
    if (!f.in->seek_subimage(0, miplevel))
        fail(filename, "cannot seek to mip level " + std::to_string(miplevel) + ": " +
                           oiio_error(f.in.get()));
    const OIIO::ImageSpec& s = f.in->spec();
    Image img(s.width, s.height, f.nchannels);
    if (!f.in->read_image(0, miplevel, 0, f.nchannels, OIIO::TypeDesc::FLOAT,
                          img.texels.data()))
        fail(filename, "reading mip level " + std::to_string(miplevel) + " failed: " +
                           oiio_error(f.in.get()));
    if (f.srgb) {
        const int alpha = s.alpha_channel;
        for (size_t i = 0; i < img.texels.size(); ++i)
            if (int(i % f.nchannels) != alpha) img.texels[i] = srgb_to_linear(img.texels[i]);
    }
    return img;
}

}  // namespace

Image load_image(const std::string& filename, const LoadOptions& opt) {
    OpenedInput f = open_input(filename, opt, false);
    return read_level(f, filename, 0);
}

MipPyramid load_texture(const std::string& filename, const LoadOptions& opt) {
    OpenedInput f = open_input(filename, opt, true);
    std::vector<Image> levels;
    levels.push_back(read_level(f, filename, 0));
    if (opt.use_file_mips)
        for (int m = 1; f.in->seek_subimage(0, m); ++m) levels.push_back(read_level(f, filename, m));
    try {
        return MipPyramid::from_levels(levels);
    } catch (const Error& e) {
        fail(filename, e.what());
    }
}

void write_image(const std::string& filename, const Image& img,
                 const std::vector<std::string>& channel_names) {
    auto out = OIIO::ImageOutput::create(filename);
    if (!out) throw Error("cannot write '" + filename + "': " + OIIO::geterror());
    const std::string fmt = out->format_name();
    const bool eight_bit = !(fmt == "openexr" || fmt == "hdr" || fmt == "tiff");
    OIIO::ImageSpec spec(img.width, img.height, img.nchannels,
                         eight_bit ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
    if (!channel_names.empty()) spec.channelnames = channel_names;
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

}  // namespace batchtex
