// Fuzz target: arbitrary bytes as an image file into load_image and load_texture.
// Byte 0: extension (low 3 bits), linearize_srgb (bit 3), use_file_mips (bit 4); the rest is
// the file, written to a scratch file in the temp directory (the loader takes a path).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "batchtex/batchtex.h"

#include "fuzz_targets.h"

namespace batchtex::fuzz {

namespace {

constexpr size_t kCap = size_t(1) << 20;  // LoadOptions::max_bytes for every fuzzed load

const char* const kExtensions[8] = {".png", ".exr", ".tx", ".hdr", ".tif", ".jpg", ".tga", ".bmp"};

std::string check_error(const Error& e, const std::string& path) {
    const std::string m = e.what();
    if (m.find(path) == std::string::npos) return "Error does not name the file: " + m;
    return {};
}

std::string check_image(const Image& img, const LoadOptions& opt) {
    if (img.width < 1 || img.height < 1 || img.nchannels < 1 || img.nchannels > 4)
        return "bad image shape " + std::to_string(img.width) + "x" + std::to_string(img.height) +
               "x" + std::to_string(img.nchannels);
    if (img.texels.size() != size_t(img.width) * img.height * img.nchannels)
        return "texel count mismatch";
    if (img.texels.size() * sizeof(float) > opt.max_bytes) return "image over max_bytes";
    return {};
}

}  // namespace

std::string image_input(const uint8_t* data, size_t size) {
    if (size == 0) return {};
    const uint8_t sel = data[0];
    const std::string path =
        (std::filesystem::temp_directory_path() /
         ("batchtex_fuzz_" + std::to_string(::getpid()) + kExtensions[sel & 7]))
            .string();
    {
        std::ofstream f(path, std::ios::binary | std::ios::trunc);
        f.write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
        if (!f) return {};  // no room for the scratch file: not the loader's fault
    }
    LoadOptions opt;
    opt.max_bytes = kCap;
    opt.linearize_srgb = sel & 8;
    opt.use_file_mips = sel & 16;
    std::string bad;
    try {
        bad = check_image(load_image(path, opt), opt);
    } catch (const Error& e) {
        bad = check_error(e, path);
    } catch (const std::exception& e) {
        bad = std::string("load_image threw a non-batchtex exception: ") + e.what();
    }
    if (bad.empty()) {
        try {
            const MipPyramid tex = load_texture(path, opt);
            bad = check_image(Image(tex.level(0)), opt);
            if (bad.empty() &&
                tex.bytes() > opt.max_bytes + MipPyramid::kTailPadding * sizeof(float))
                bad = "pyramid of " + std::to_string(tex.bytes()) + " bytes over max_bytes";
        } catch (const Error& e) {
            bad = check_error(e, path);
        } catch (const std::exception& e) {
            bad = std::string("load_texture threw a non-batchtex exception: ") + e.what();
        }
    }
    std::remove(path.c_str());
    return bad;
}

}  // namespace batchtex::fuzz
