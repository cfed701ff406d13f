#include "report/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace batchtex {

ErrorStats compare_images(const Image& img, const Image& ref, int channels,
                          const unsigned char* mask) {
    if (img.width != ref.width || img.height != ref.height)
        throw Error("compare_images: sizes differ (" + std::to_string(img.width) + "x" +
                    std::to_string(img.height) + " vs " + std::to_string(ref.width) + "x" +
                    std::to_string(ref.height) + ")");
    channels = std::min({channels, img.nchannels, ref.nchannels});
    ErrorStats st;
    double sum2 = 0;
    const size_t n = size_t(img.width) * img.height;
    for (size_t i = 0; i < n; ++i) {
        if (mask && !mask[i]) continue;
        ++st.pixels;
        for (int c = 0; c < channels; ++c) {
            const double d =
                double(img.texels[i * img.nchannels + c]) - ref.texels[i * ref.nchannels + c];
            const double a =
                std::isfinite(d) ? std::abs(d) : std::numeric_limits<double>::infinity();
            sum2 += a * a;
            st.max_abs = std::max(st.max_abs, a);
        }
    }
    if (st.pixels && channels > 0) st.rmse = std::sqrt(sum2 / (double(st.pixels) * channels));
    st.psnr = st.rmse > 0 ? -20.0 * std::log10(st.rmse) : std::numeric_limits<double>::infinity();
    return st;
}

}  // namespace batchtex
