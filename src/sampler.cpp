// The batch entry point: validates, splits into chunks over oneTBB, runs each request
// through the filter, writes float[nchannels][n].
#include "batchtex/sampler.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <functional>
#include <string>

#include "kernels/kernel_args.h"
#include "reference/reference.h"

namespace batchtex {

namespace detail {
const KernelTable* kernel_table_for(Isa isa) noexcept;  // dispatch.cpp
}

namespace {

constexpr size_t kChunk = 4096;

void check_options(const TextureOpt& opt) {
    if (!std::isfinite(opt.lod_bias))
        throw Error("TextureOpt: lod_bias must be finite (got " + std::to_string(opt.lod_bias) + ")");
    if (!(opt.anisotropic >= 1.0f && opt.anisotropic <= reference::kMaxAnisotropy))
        throw Error("TextureOpt: anisotropic must be in [1, 64] (got " +
                    std::to_string(opt.anisotropic) + ")");
}

using FilterFn = void (*)(const MipPyramid&, const TextureOpt&, const reference::Request&,
                          float*) noexcept;

FilterFn reference_filter(Filter f) {
    switch (f) {
        case Filter::Point: return &reference::point;
        case Filter::Bilinear: return &reference::bilinear;
        case Filter::Bicubic: return &reference::bicubic;
        case Filter::Trilinear: return &reference::trilinear;
        case Filter::Aniso: return &reference::aniso;
        case Filter::EWA: return &reference::ewa;
    }
    return &reference::bilinear;
}

void run_one(FilterFn fn, const MipPyramid& tex, const TextureOpt& opt,
             const reference::Request& r, float* out) noexcept {
    if (!std::isfinite(r.s) || !std::isfinite(r.t)) {
        for (int c = 0; c < tex.nchannels(); ++c) out[c] = opt.fill;
        return;
    }
    fn(tex, opt, r, out);
}

}  // namespace

void sample_reference(const MipPyramid& tex, const TextureOpt& opt, float s, float t, float dsdx,
                      float dtdx, float dsdy, float dtdy, float* out) noexcept {
    TextureOpt o = opt;
    if (!std::isfinite(o.lod_bias)) o.lod_bias = 0.0f;
    run_one(reference_filter(o.filter), tex, o, {s, t, dsdx, dtdx, dsdy, dtdy}, out);
}

Isa resolved_isa(const MipPyramid& tex, const SampleConfig& config) {
    const Isa isa = config.isa == Isa::Auto ? active_isa() : config.isa;
    if (int(isa) > int(detected_isa()))
        throw Error(std::string("ISA ") + isa_name(isa) + " is not supported by this CPU (best: " +
                    isa_name(detected_isa()) + ")");
    // Kernels address texels with 32-bit float offsets.
    if (tex.bytes() / sizeof(float) >= (size_t(1) << 31) || tex.nlevels() > detail::kMaxLevels)
        return Isa::Scalar;
    return isa;
}

void sample(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
            int nchannels, float* result, const SampleConfig& config) {
    check_options(opt);
    if (tex.nlevels() == 0) throw Error("sample: empty texture");
    if (nchannels < 1) throw Error("sample: nchannels must be at least 1");
    const Isa isa = resolved_isa(tex, config);
    if (req.n == 0) return;
    if (!req.s || !req.t || !req.dsdx || !req.dtdx || !req.dsdy || !req.dtdy || !result)
        throw Error("sample: a request or result array is null");

    // One dispatch per call: a function over a range of requests.
    std::function<void(size_t, size_t)> run_range;
    detail::KernelArgs args;
    if (const detail::KernelTable* table = detail::kernel_table_for(isa)) {
        args.data = tex.data();
        args.nlevels = tex.nlevels();
        args.nchannels = tex.nchannels();
        args.width0 = float(tex.width());
        args.height0 = float(tex.height());
        for (int l = 0; l < tex.nlevels(); ++l) args.level_offset[l] = int32_t(tex.level_offset(l));
        args.filter = opt.filter;
        args.norm = opt.norm;
        args.swrap = opt.swrap;
        args.twrap = opt.twrap;
        args.mipmap = opt.mipmap;
        args.hw_gather = config.hw_gather;
        args.lod_bias = opt.lod_bias;
        args.exp2_bias = std::exp2(opt.lod_bias);
        args.max_aniso = reference::max_anisotropy(opt);
        args.fill = opt.fill;
        args.s = req.s, args.t = req.t, args.dsdx = req.dsdx, args.dtdx = req.dtdx;
        args.dsdy = req.dsdy, args.dtdy = req.dtdy;
        args.result = result;
        args.n = req.n;
        args.nchannels_out = nchannels;
        const detail::KernelFn fn = table->run[int(opt.filter)];
        run_range = [fn, &args](size_t b, size_t e) { fn(args, b, e); };
    } else {
        const FilterFn fn = reference_filter(opt.filter);
        const int tex_nc = tex.nchannels();
        run_range = [&, fn, tex_nc](size_t b, size_t e) {
            float texel[4];
            for (size_t i = b; i != e; ++i) {
                run_one(fn, tex, opt,
                        {req.s[i], req.t[i], req.dsdx[i], req.dtdx[i], req.dsdy[i], req.dtdy[i]},
                        texel);
                for (int c = 0; c < nchannels; ++c)
                    result[size_t(c) * req.n + i] = c < tex_nc ? texel[c] : opt.fill;
            }
        };
    }
    // Fixed chunks of kChunk requests (a multiple of every SIMD width): only the last one
    // has a tail, whatever the thread count.
    const size_t nchunks = (req.n + kChunk - 1) / kChunk;
    auto body = [&](const tbb::blocked_range<size_t>& r) {
        for (size_t k = r.begin(); k != r.end(); ++k)
            run_range(k * kChunk, std::min(req.n, (k + 1) * kChunk));
    };
    const tbb::blocked_range<size_t> all(0, nchunks, 1);
    if (config.threads == 1 || nchunks == 1) {
        run_range(0, req.n);
    } else if (config.threads <= 0) {
        tbb::parallel_for(all, body);
    } else {
        tbb::task_arena arena(config.threads);
        arena.execute([&] { tbb::parallel_for(all, body); });
    }
}

}  // namespace batchtex
