// builtin_sky: a procedural environment for the commands and benchmarks.
#include <algorithm>
#include <cmath>
#include <vector>

#include "batchtex/env_sampling.h"

namespace batchtex {

Image builtin_sky(int width, int height) {
    if (width < 1 || height < 1) throw Error("builtin_sky: size must be at least 1x1");
    Image img(width, height, 3);
    // The sun's direction: elevation 30 degrees, azimuth at s = 0.3 (direction.h).
    const double sun_s = 0.3, sun_t = (90.0 - 30.0) / 180.0;
    double sun[3];
    latlong_to_direction(sun_s, sun_t, sun);
    const double cos_radius = std::cos(0.5 * kPi / 180);
    const int sun_x = std::min(width - 1, int(sun_s * width)),
              sun_y = std::min(height - 1, int(sun_t * height));
    std::vector<char> in_sun(size_t(width) * height, 0);
    double sum = 0;
    size_t count = 0;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            double d[3];
            latlong_to_direction((x + 0.5) / width, (y + 0.5) / height, d);
            float* p = img.texel(x, y);
            if (d[1] >= 0) {  // sky: deeper blue towards the zenith
                const double h = 1 - d[1];
                p[0] = float(0.25 + 0.55 * h), p[1] = float(0.45 + 0.4 * h),
                p[2] = float(0.9 + 0.1 * h);
            } else {  // ground
                p[0] = 0.16f, p[1] = 0.14f, p[2] = 0.12f;
            }
            const bool s = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2] >= cos_radius ||
                           (x == sun_x && y == sun_y);
            in_sun[size_t(y) * width + x] = s;
            if (!s) sum += 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2], ++count;
        }
    const float sun_value = float(1e5 * (count ? sum / double(count) : 1.0));
    for (size_t k = 0; k < in_sun.size(); ++k)
        if (in_sun[k]) {
            float* p = img.texels.data() + 3 * k;
            p[0] = sun_value * 1.0f, p[1] = sun_value * 0.96f, p[2] = sun_value * 0.88f;
        }
    return img;
}

}  // namespace batchtex
