// batchtex envview MAP -o VIEW.exr: a pinhole camera's view of an environment map, through
// the filtered lookup by direction (the camera's exact ray differentials as footprints).
#include <cmath>
#include <cstdio>
#include <sstream>

#include "batchtex/batchtex.h"

#include "cli.h"
#include "options.h"

namespace batchtex::cli {

namespace {

void parse_vec(const std::string& opt, const std::string& v, double out[3]) {
    std::stringstream ss(v);
    char c1 = 0, c2 = 0;
    if (!(ss >> out[0] >> c1 >> out[1] >> c2 >> out[2]) || c1 != ',' || c2 != ',' || !ss.eof())
        throw Error("--" + opt + ": '" + v + "' is not x,y,z");
    if (!valid_direction(out[0], out[1], out[2]))
        throw Error("--" + opt + ": '" + v + "' is not a direction");
}

void normalize(double v[3]) {
    const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int k = 0; k < 3; ++k) v[k] /= l;
}

void cross(const double a[3], const double b[3], double c[3]) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

}  // namespace

int cmd_envview(const std::vector<std::string>& argv) {
    Args args(argv,
              with_texture_options(
                  {"o", "from", "width", "height", "fov", "look", "up", "threads", "repeat"}),
              with_texture_flags({"help", "h", "raw"}));
    if (args.has("help") || args.has("h") || args.positional().size() != 1 || !args.has("o")) {
        std::printf(
            "usage: batchtex envview MAP -o VIEW.exr [options]\n"
            "  MAP              an environment in any layout (see batchtex envconvert --help)\n"
            "  --from LAYOUT    its layout (default auto)\n"
            "  --width W        image width (default 640), --height H (default 480)\n"
            "  --fov DEG        horizontal field of view, 1..179 (default 90)\n"
            "  --look x,y,z     view direction (default 0,0,1: the lat-long centre)\n"
            "  --up x,y,z       up vector (default 0,1,0)\n"
            "  --threads N      0 = all cores (default)\n"
            "  --repeat N       time N runs of the lookup, report the median (default 1)\n"
            "%s"
            "  (filter default here: ewa; each pixel's footprint is the camera's exact ray\n"
            "  differential)\n",
            kTextureOptionsHelp);
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    const int w = args.get_int("width", 640), h = args.get_int("height", 480);
    if (w < 1 || h < 1) throw Error("--width and --height must be >= 1");
    const double fov = args.get_double("fov", 90);
    if (!(fov >= 1 && fov <= 179))
        throw Error("--fov must be in [1, 179], got " + args.get("fov", ""));
    double fwd[3] = {0, 0, 1}, up[3] = {0, 1, 0}, right[3], cup[3];
    if (args.has("look")) parse_vec("look", args.get("look", ""), fwd);
    if (args.has("up")) parse_vec("up", args.get("up", ""), up);
    normalize(fwd);
    cross(up, fwd, right);  // right-handed, +y up: looking along +z, +x is to the left
    for (double& c : right) c = -c;
    if (!valid_direction(right[0], right[1], right[2])) throw Error("--up is parallel to --look");
    normalize(right);
    cross(right, fwd, cup);  // the camera's up, orthogonal to both
    TextureOpt opt = texture_options(args);
    if (!args.has("filter")) opt.filter = Filter::EWA;
    const SampleConfig config = sample_config(args, 0);
    const int repeat = args.get_int("repeat", 1);
    if (repeat < 1) throw Error("--repeat must be >= 1");
    LoadOptions lo;
    lo.linearize_srgb = !args.has("raw");
    const EnvImage env =
        load_env(args.positional()[0], parse_env_format(args.get("from", "auto")), lo);

    // Ray through pixel (i, j): fwd + a right + b up with a, b on the image plane at
    // distance 1; one pixel step is an exact, constant differential.
    const double tx = std::tan(fov * kPi / 360), ty = tx * h / w;
    const size_t n = size_t(w) * h;
    std::vector<float> v[9];
    for (auto& a : v) a.resize(n);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            const double a = (2 * (i + 0.5) / w - 1) * tx, b = (1 - 2 * (j + 0.5) / h) * ty;
            const size_t k = size_t(j) * w + i;
            for (int c = 0; c < 3; ++c) {
                v[c][k] = float(fwd[c] + a * right[c] + b * cup[c]);
                v[3 + c][k] = float(2 * tx / w * right[c]);
                v[6 + c][k] = float(-2 * ty / h * cup[c]);
            }
        }
    EnvRequests req;
    for (int c = 0; c < 3; ++c) {
        req.dir[c] = v[c].data();
        req.ddx[c] = v[3 + c].data();
        req.ddy[c] = v[6 + c].data();
    }
    req.n = n;
    const int nc = env.nchannels();
    std::vector<float> out(size_t(nc) * n);
    const double secs =
        median_seconds(repeat, [&] { env.lookup(opt, req, nc, out.data(), config); });
    Image img(w, h, nc);
    for (size_t k = 0; k < n; ++k)
        for (int c = 0; c < nc; ++c) img.texels[k * nc + c] = out[c * n + k];
    write_image(args.get("o", ""), img);
    std::printf("view: %dx%d, fov %.3g, layout %s, filter %s\n", w, h, fov,
                env_format_name(env.format), filter_name(opt.filter));
    std::printf("ns/lookup: %.2f\n", secs * 1e9 / double(n));
    return 0;
}

}  // namespace batchtex::cli
