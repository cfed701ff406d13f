// Header sanity checks run before a file reaches OpenImageIO (see file_check.cpp).
#pragma once

#include <string>

namespace batchtex::detail {

/// Throws Error naming the file when a PNG chunk or an OpenEXR header attribute declares
/// more bytes than the file holds: libpng and OpenEXR allocate a declared length before
/// reading it, so a few hundred bytes could make them allocate gigabytes. Other files, and
/// files it cannot open, pass (OIIO reports those).
void check_file_headers(const std::string& filename);

}  // namespace batchtex::detail
