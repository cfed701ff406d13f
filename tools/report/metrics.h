// batchtex: error of an image against a reference (the truth).
#pragma once

#include "batchtex/image.h"

namespace batchtex {

struct ErrorStats {
    double rmse = 0;     ///< over the masked pixels and the compared channels
    double psnr = 0;     ///< 20 log10(peak / rmse), peak = 1 (inf when rmse = 0)
    double max_abs = 0;  ///< largest |difference| of any compared channel
    size_t pixels = 0;   ///< pixels compared
};

/// Compares the first `channels` channels of two images of the same size over the pixels
/// where mask[i] != 0 (all pixels if mask is null). A non-finite difference counts as
/// max_abs = inf. Throws Error if the images' sizes differ.
ErrorStats compare_images(const Image& img, const Image& ref, int channels,
                          const unsigned char* mask = nullptr);

}  // namespace batchtex
