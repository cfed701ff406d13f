// KernelArgs from a pyramid and options (baseline code).
#include "kernels/texture_args.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "base/footprint_math.h"

namespace batchtex::detail {

void set_texture_args(KernelArgs& a, const MipPyramid& tex) {
    a.data = tex.raw();
    a.format = tex.format();
    a.srgb_channels = tex.srgb_channels();
    a.srgb_table = srgb8_to_linear_table();
    a.nlevels = tex.nlevels();
    a.nchannels = tex.nchannels();
    a.width0 = float(tex.width());
    a.height0 = float(tex.height());
    a.tiled = tex.layout() == TexelLayout::Tiled;
    for (int l = 0; l < tex.nlevels(); ++l) {
        a.level_offset[l] = int32_t(tex.level_offset(l));
        a.level_tiles_x[l] = tex.tiles_x(l);
    }
    // The kernels look the scales up at levels below nlevels only; the rest stay 1.
    a.real_levels = false;  // some level of either axis not its nominal size
    a.first_scaled_level = kMaxLevels;
    for (int l = 0; l < kMaxLevels; ++l) {
        const bool used = l < tex.nlevels();
        const float ks = used ? fpm::level_scale(tex.width(), l, tex.nlevels()) : 1.0f,
                    kt = used ? fpm::level_scale(tex.height(), l, tex.nlevels()) : 1.0f;
        std::memcpy(&a.level_scale_s[l], &ks, 4);
        std::memcpy(&a.level_scale_t[l], &kt, 4);
        if (ks != 1.0f || kt != 1.0f) {
            a.real_levels = true;
            a.first_scaled_level = std::min(a.first_scaled_level, l);
        }
    }
}

void set_option_args(KernelArgs& a, const TextureOpt& o, float max_aniso) {
    a.filter = o.filter;
    a.norm = resolved_norm(o.filter, o.norm);
    a.swrap = o.swrap;
    a.twrap = o.twrap;
    a.mipmap = o.mipmap;
    a.lod_bias = o.lod_bias;
    a.exp2_bias = std::exp2(o.lod_bias);
    a.max_aniso = max_aniso;
    a.fill = o.fill;
}

void set_request_args(KernelArgs& a, const SampleRequests& req, float* result, size_t stride) {
    a.s = req.s, a.t = req.t, a.dsdx = req.dsdx, a.dtdx = req.dtdx, a.dsdy = req.dsdy,
    a.dtdy = req.dtdy;
    a.result = result;
    a.n = stride;
}

}  // namespace batchtex::detail
