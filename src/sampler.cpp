// The batch entry point: validates, splits into chunks over oneTBB, runs each request
// through the filter, writes float[nchannels][n].
#include "batchtex/sampler.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <string>

#include "reference/reference.h"

namespace batchtex {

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

void sample(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
            int nchannels, float* result, int threads) {
    check_options(opt);
    if (tex.nlevels() == 0) throw Error("sample: empty texture");
    if (nchannels < 1) throw Error("sample: nchannels must be at least 1");
    if (req.n == 0) return;
    if (!req.s || !req.t || !req.dsdx || !req.dtdx || !req.dsdy || !req.dtdy || !result)
        throw Error("sample: a request or result array is null");
    const FilterFn fn = reference_filter(opt.filter);
    const int tex_nc = tex.nchannels();
    auto body = [&](const tbb::blocked_range<size_t>& range) {
        float texel[4];
        for (size_t i = range.begin(); i != range.end(); ++i) {
            run_one(fn, tex, opt,
                    {req.s[i], req.t[i], req.dsdx[i], req.dtdx[i], req.dsdy[i], req.dtdy[i]},
                    texel);
            for (int c = 0; c < nchannels; ++c)
                result[size_t(c) * req.n + i] = c < tex_nc ? texel[c] : opt.fill;
        }
    };
    const tbb::blocked_range<size_t> all(0, req.n, kChunk);
    if (threads == 1 || req.n <= kChunk) {
        body(all);
    } else if (threads <= 0) {
        tbb::parallel_for(all, body);
    } else {
        tbb::task_arena arena(threads);
        arena.execute([&] { tbb::parallel_for(all, body); });
    }
}

}  // namespace batchtex
