// batchtex envconvert IN -o OUT --to LAYOUT: environment maps between layouts.
#include <cmath>
#include <cstdio>

#include "batchtex/batchtex.h"

#include "cli.h"
#include "options.h"

namespace batchtex::cli {

namespace {

std::string describe(const EnvImage& e) {
    std::string s = env_format_name(e.format);
    if (e.is_disc())
        return s + " " + std::to_string(e.disc.width()) + "x" + std::to_string(e.disc.width());
    if (e.map.layout() == EnvLayout::Cube) {
        const int n = e.map.width();
        s += ", faces " + std::to_string(n) + "x" + std::to_string(n);
        // (The file samples each face edge to edge: one more pixel across.)
        if (e.format == EnvFormat::ExrCube)
            s += " (" + std::to_string(n + 1) + " pixels in the file)";
        return s;
    }
    return s + " " + std::to_string(e.map.width()) + "x" + std::to_string(e.map.height());
}

void print_power(const char* what, const EnvImage& a, const EnvImage& b) {
    std::printf("%s power (sum of radiance x solid angle) per channel:", what);
    double worst = 0;
    for (int c = 0; c < a.nchannels(); ++c) {
        const double pa = a.power(c), pb = b.power(c);
        const double rel = pa != 0 ? pb / pa - 1 : 0;
        worst = std::max(worst, std::fabs(rel));
        std::printf(" %.6g -> %.6g (%+.4f%%)", pa, pb, 100 * rel);
    }
    std::printf("\n%s power change, worst channel: %.4f%%\n", what, 100 * worst);
}

}  // namespace

int cmd_envconvert(const std::vector<std::string>& argv) {
    Args args(argv, with_texture_options({"o", "from", "to", "size", "threads"}),
              with_texture_flags({"help", "h", "v", "roundtrip", "raw"}));
    if (args.has("help") || args.has("h") || args.positional().size() != 1 || !args.has("o") ||
        !args.has("to")) {
        std::printf(
            "usage: batchtex envconvert IN -o OUT --to LAYOUT [--from LAYOUT] [options]\n"
            "  layouts (direction convention of include/batchtex/direction.h):\n"
            "    latlong     equirectangular (any size, 2:1 usual)\n"
            "    cube        six files: a name with '%%', replaced by px nx py ny pz nz\n"
            "    hcross      4:3 horizontal cross    vcross  3:4 vertical cross (-z turned)\n"
            "    hstrip      6:1 strip +x -x +y -y +z -z    vstrip  1:6 strip\n"
            "    exrcube     OpenEXR's cube map (its envmap attribute): 1:6, faces seen from\n"
            "                inside, sampled edge to edge (read as n - 1 texels a face)\n"
            "    mirrorball  chrome ball seen from +z (orthographic), blind spot -z at the rim\n"
            "    spheremap   OpenGL sphere map (the same mapping as mirrorball)\n"
            "    angular     Debevec angular map: radius = angle from +z / pi\n"
            "  --from LAYOUT    default auto: '%%' in IN -> cube, an OpenEXR cube map ->\n"
            "                   exrcube, else from the aspect ratio\n"
            "                   (4:3 hcross, 3:4 vcross, 6:1 hstrip, 1:6 vstrip, square: give\n"
            "                   it, anything else latlong)\n"
            "  --size N         lat-long width (height N/2), cube face (exrcube: N + 1 pixels\n"
            "                   a face in the file), or disc diameter\n"
            "                   (default: about the input's resolution)\n"
            "  --roundtrip      convert OUT back to IN's layout and size and print the loss\n"
            "                   (solid-angle-weighted RMSE) and the power change\n"
            "  --threads N      0 = all cores (default)\n"
            "  --raw            keep 8-bit sRGB texels as they are (no linearisation)\n"
            "%s"
            "  (filter default here: ewa; the footprint of each output texel comes from the\n"
            "  exact mapping, not point sampling)\n",
            kTextureOptionsHelp);
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    const std::string& in_file = args.positional()[0];
    const std::string out_file = args.get("o", "");
    const EnvFormat from = parse_env_format(args.get("from", "auto"));
    const EnvFormat to = parse_env_format(args.get("to", ""));
    if (to == EnvFormat::Auto) throw Error("--to: give the output layout");
    if (to == EnvFormat::CubeFiles && out_file.find('%') == std::string::npos)
        throw Error("--to cube writes six files: -o needs a '%' (e.g. sky_%.exr), got '" +
                    out_file + "'");
    TextureOpt opt = texture_options(args);
    if (!args.has("filter")) opt.filter = Filter::EWA;
    const SampleConfig config = sample_config(args, 0);
    const int size = args.get_int("size", 0);
    if (args.has("size") && size < 1)
        throw Error("--size must be >= 1, got " + std::to_string(size));
    LoadOptions lo;
    lo.linearize_srgb = !args.has("raw");

    const EnvImage in = load_env(in_file, from, lo);
    std::printf("in:  %s, %d channels (%s)\n", describe(in).c_str(), in.nchannels(),
                in_file.c_str());
    const EnvImage out = convert_env(in, to, size, opt, config);
    write_env(out_file, out, to);
    std::printf("out: %s, filter %s (%s)\n", describe(out).c_str(), filter_name(opt.filter),
                out_file.c_str());
    print_power("conversion", in, out);
    if (args.has("roundtrip")) {
        int back_size, back_h = 0;
        if (in.is_disc())
            back_size = in.disc.width();
        else if (in.map.layout() == EnvLayout::Cube)
            back_size = in.map.width();
        else
            back_size = in.map.width(), back_h = in.map.height();
        const EnvImage back = convert_env(out, in.format, back_size, opt, config, back_h);
        const EnvDifference d = compare_env(in, back);
        std::printf(
            "round trip %s -> %s -> %s: RMSE %.6g (relative %.4f%% of the mean %.6g), max %.6g\n",
            env_format_name(in.format), env_format_name(to), env_format_name(in.format), d.rmse,
            100 * d.rel_rmse, d.mean, d.max_abs);
        if (in.is_disc() || out.is_disc()) {
            const EnvDifference f = compare_env(in, back, kPi * 150 / 180);
            std::printf(
                "round trip without the 30-degree cone around -z (disc rim): RMSE %.6g "
                "(relative %.4f%%)\n",
                f.rmse, 100 * f.rel_rmse);
        }
        print_power("round trip", in, back);
    }
    return 0;
}

}  // namespace batchtex::cli
