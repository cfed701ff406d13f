// write_image with an OpenEXR texture-format tag, for the environment layouts that OpenEXR
// marks in the file (its cube map's `envmap` attribute).
#pragma once

#include <string>
#include <vector>

#include "batchtex/image.h"

namespace batchtex::detail {

/// write_image, and with exr_texture_format (e.g. "CubeFace Environment", OIIO's name of
/// OpenEXR's `envmap` cube) that attribute too; then the file must be OpenEXR (Error
/// naming the file otherwise).
void write_image_with_texture_format(const std::string& filename, const Image& img,
                                     const std::vector<std::string>& channel_names,
                                     const char* exr_texture_format);

}  // namespace batchtex::detail
