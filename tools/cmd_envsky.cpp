// batchtex envsky -o SKY.exr: a synthetic HDR lat-long sky to try the environment commands on.
#include <cmath>
#include <cstdio>

#include "batchtex/batchtex.h"

#include "cli.h"

namespace batchtex::cli {

int cmd_envsky(const std::vector<std::string>& argv) {
    Args args(argv, {"o", "size", "sun", "sun-size"}, {"help", "h"});
    if (args.has("help") || args.has("h") || !args.has("o") || !args.positional().empty()) {
        std::printf(
            "usage: batchtex envsky -o SKY.exr [--size W] [--sun RATIO] [--sun-size DEG]\n"
            "  a W x W/2 lat-long sky (default 1024): a gradient above the horizon, a\n"
            "  patterned ground below, and a sun disc of DEG degrees (default 2) at\n"
            "  direction (0.3, 0.6, 0.5) (normalised) whose radiance is RATIO (default 1e4)\n"
            "  times the sky's mean\n");
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    const int w = args.get_int("size", 1024), h = std::max(1, w / 2);
    if (w < 2) throw Error("--size must be >= 2");
    const double ratio = args.get_double("sun", 1e4), deg = args.get_double("sun-size", 2);
    if (!(ratio >= 0) || !(deg > 0 && deg < 180))
        throw Error("--sun must be >= 0 and --sun-size in (0, 180)");
    const double sl = std::sqrt(0.3 * 0.3 + 0.6 * 0.6 + 0.5 * 0.5);
    const double sun[3] = {0.3 / sl, 0.6 / sl, 0.5 / sl};
    const double cos_sun = std::cos(deg * kPi / 360);
    Image img(w, h, 3);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            double d[3];
            latlong_to_direction((i + 0.5) / w, (j + 0.5) / h, d);
            const double sky = d[1] > 0 ? 0.3 + 0.7 * d[1]
                                        : 0.15 + 0.05 * std::cos(20 * d[0]) * std::cos(20 * d[2]);
            const bool in_sun = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2] > cos_sun;
            const double s = in_sun ? ratio * 0.5 : 0;  // the sky's mean is about 0.5
            float* t = img.texel(i, j);
            t[0] = float(0.6 * sky + s);
            t[1] = float(0.8 * sky + 0.95 * s);
            t[2] = float(1.0 * sky + 0.85 * s);
        }
    write_image(args.get("o", ""), img);
    std::printf("wrote %s: %dx%d lat-long, sun %.3g x the sky, %.3g degrees\n",
                args.get("o", "").c_str(), w, h, ratio, deg);
    return 0;
}

}  // namespace batchtex::cli
