// The batch entry point: validates, splits into chunks over oneTBB, runs each request
// through the filter, writes float[nchannels][n].
#include "batchtex/sampler.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "base/footprint_math.h"
#include "base/isa_check.h"
#include "base/parallel.h"
#include "base/stochastic_math.h"
#include "kernels/kernels.h"
#include "kernels/texture_args.h"
#include "plan/batch_order.h"
#include "plan/planner.h"
#include "reference/reference.h"
#include "reference/stochastic.h"
#include "sample_range.h"

namespace batchtex {

namespace {

constexpr size_t kChunk = 4096;

void check_options(const TextureOpt& opt) {
    if (!std::isfinite(opt.lod_bias))
        throw Error("TextureOpt: lod_bias must be finite (got " + std::to_string(opt.lod_bias) +
                    ")");
    if (!(opt.anisotropic >= 1.0f && opt.anisotropic <= reference::kMaxAnisotropy))
        throw Error("TextureOpt: anisotropic must be in [1, 64] (got " +
                    std::to_string(opt.anisotropic) + ")");
}

// Whether any of p[0 .. n - 1] is Inf or NaN (all exponent bits set); branch-free, so
// that the compiler vectorises it.
bool any_non_finite(const float* p, size_t n) {
    uint32_t hit = 0;
    for (size_t i = 0; i < n; ++i) {
        uint32_t bits;
        std::memcpy(&bits, p + i, sizeof bits);
        hit |= uint32_t((bits & 0x7f800000u) == 0x7f800000u);
    }
    return hit != 0;
}

using FilterFn = void (*)(const MipPyramid&, const TextureOpt&, const reference::Request&, float*,
                          float*, float*) noexcept;

FilterFn reference_filter(Filter f) {
    switch (f) {
        case Filter::Point:
            return &reference::point;
        case Filter::Bilinear:
            return &reference::bilinear;
        case Filter::Bicubic:
            return &reference::bicubic;
        case Filter::Trilinear:
            return &reference::trilinear;
        case Filter::Aniso:
            return &reference::aniso;
        case Filter::EWA:
            return &reference::ewa;
    }
    return &reference::bilinear;
}

// ds, dt: the derivatives too (both or neither); 0 for a request without a position.
void run_one(FilterFn fn, const MipPyramid& tex, const TextureOpt& opt, const reference::Request& r,
             float* out, float* ds = nullptr, float* dt = nullptr) noexcept {
    if (!std::isfinite(r.s) || !std::isfinite(r.t)) {
        for (int c = 0; c < tex.nchannels(); ++c) out[c] = opt.fill;
        if (ds)
            for (int c = 0; c < tex.nchannels(); ++c) ds[c] = dt[c] = 0.0f;
        return;
    }
    fn(tex, opt, r, out, ds, dt);
}

}  // namespace

void sample_reference(const MipPyramid& tex, const TextureOpt& opt, float s, float t, float dsdx,
                      float dtdx, float dsdy, float dtdy, float* out) noexcept {
    TextureOpt o = opt;
    if (!std::isfinite(o.lod_bias)) o.lod_bias = 0.0f;
    run_one(reference_filter(o.filter), tex, o, {s, t, dsdx, dtdx, dsdy, dtdy}, out);
}

void sample_reference(const MipPyramid& tex, const TextureOpt& opt, float s, float t, float dsdx,
                      float dtdx, float dsdy, float dtdy, float* out, float* dout_ds,
                      float* dout_dt) noexcept {
    TextureOpt o = opt;
    if (!std::isfinite(o.lod_bias)) o.lod_bias = 0.0f;
    float ds[4], dt[4];
    run_one(reference_filter(o.filter), tex, o, {s, t, dsdx, dtdx, dsdy, dtdy}, out, ds, dt);
    for (int c = 0; c < tex.nchannels(); ++c) {
        if (dout_ds) dout_ds[c] = ds[c];
        if (dout_dt) dout_dt[c] = dt[c];
    }
}

Isa resolved_isa(const MipPyramid& tex, const SampleConfig& config) {
    const Isa isa = base::checked_isa(config.isa);
    // Kernels address texels with 32-bit value offsets.
    if (tex.values() >= (size_t(1) << 31) || tex.nlevels() > detail::kMaxLevels) return Isa::Scalar;
    return isa;
}

namespace {

// Runs requests [begin, end) of `in` through one filter with options `o`, writing
// out[c * stride + i] (and the derivatives to ds, dt likewise where they are not null):
// the kernels of one ISA, or the scalar reference.
class Runner {
  public:
    Runner(const MipPyramid& tex, const SampleConfig& config, Isa isa, int nchannels)
        : tex_(tex),
          table_(detail::texture_kernels_for(isa, tex.format())),
          classify_(detail::classify_kernel_for(isa)),
          nchannels_(nchannels) {
        detail::set_texture_args(args_, tex);
        args_.hw_gather = config.hw_gather;
        args_.nchannels_out = nchannels;
    }

    void run(const TextureOpt& o, const SampleRequests& in, size_t begin, size_t end, float* out,
             size_t stride, float* ds = nullptr, float* dt = nullptr) const {
        const detail::RequestRange r{begin, end};
        run_ranges(o, in, &r, 1, out, stride, ds, dt);
    }

    /// The requests in ranges[0 .. nranges - 1] (in one kernel call).
    void run_ranges(const TextureOpt& o, const SampleRequests& in,
                    const detail::RequestRange* ranges, size_t nranges, float* out, size_t stride,
                    float* ds = nullptr, float* dt = nullptr) const {
        if (table_) {
            detail::KernelArgs a = kernel_args(o, in, out, stride);
            if (ds) {
                a.dresultds = ds, a.dresultdt = dt;
                table_->run_derivs[int(o.filter)](a, ranges, nranges);
            } else {
                table_->run[int(o.filter)](a, ranges, nranges);
            }
            if (o.filter == Filter::Bicubic || o.filter == Filter::Aniso || o.filter == Filter::EWA)
                for (size_t k = 0; k < nranges; ++k)
                    redo_non_finite(o, in, ranges[k].begin, ranges[k].end, out, stride, ds, dt);
            return;
        }
        const FilterFn fn = reference_filter(o.filter);
        const int tex_nc = tex_.nchannels();
        float texel[4], texel_ds[4], texel_dt[4];
        for (size_t k = 0; k < nranges; ++k)
            for (size_t i = ranges[k].begin; i != ranges[k].end; ++i) {
                run_one(fn, tex_, o,
                        {in.s[i], in.t[i], in.dsdx[i], in.dtdx[i], in.dsdy[i], in.dtdy[i]}, texel,
                        ds ? texel_ds : nullptr, ds ? texel_dt : nullptr);
                for (int c = 0; c < nchannels_; ++c)
                    out[size_t(c) * stride + i] = c < tex_nc ? texel[c] : o.fill;
                if (ds)
                    for (int c = 0; c < nchannels_; ++c) {
                        ds[size_t(c) * stride + i] = c < tex_nc ? texel_ds[c] : 0.0f;
                        dt[size_t(c) * stride + i] = c < tex_nc ? texel_dt[c] : 0.0f;
                    }
            }
    }

    /// The kernels sum weighted texels in float, the reference in double: finite texels
    /// near FLT_MAX can overflow a kernel's sum (up to hundreds of weights for ewa, 32
    /// probes for aniso, 16 taps with negative lobes for bicubic) where the reference's
    /// stays in range. A request whose kernel result is not finite is redone by the
    /// reference, so every path gives the reference's result there (Inf and NaN texels
    /// included). Bilinear, trilinear and point weights are convex, so they cannot overflow.
    /// With derivatives, a request where any of result, ds and dt is not finite is redone,
    /// but its result is replaced only where the result itself was not finite: asking for
    /// the derivatives never changes a result's bits (ds and dt of texels near FLT_MAX
    /// overflow where the result does not).
    void redo_non_finite(const TextureOpt& o, const SampleRequests& in, size_t begin, size_t end,
                         float* out, size_t stride, float* ds, float* dt) const {
        const int nc = std::min(nchannels_, tex_.nchannels());
        // Almost always every result is finite: one vectorised scan per channel finds out
        // (a check per request and channel cost aniso 9% of its instructions).
        bool any = false;
        for (int c = 0; c < nc && !any; ++c) {
            const size_t k = size_t(c) * stride + begin, m = end - begin;
            any = any_non_finite(out + k, m) ||
                  (ds && (any_non_finite(ds + k, m) || any_non_finite(dt + k, m)));
        }
        if (!any) return;
        const FilterFn fn = reference_filter(o.filter);
        float texel[4], texel_ds[4], texel_dt[4];
        for (size_t i = begin; i != end; ++i) {
            bool finite = true, derivs_finite = true;
            for (int c = 0; c < nc; ++c) {
                const size_t k = size_t(c) * stride + i;
                finite = finite && std::isfinite(out[k]);
                if (ds)
                    derivs_finite = derivs_finite && std::isfinite(ds[k]) && std::isfinite(dt[k]);
            }
            if (finite && derivs_finite) continue;
            run_one(fn, tex_, o, {in.s[i], in.t[i], in.dsdx[i], in.dtdx[i], in.dsdy[i], in.dtdy[i]},
                    texel, ds ? texel_ds : nullptr, ds ? texel_dt : nullptr);
            for (int c = 0; c < nc; ++c) {
                const size_t k = size_t(c) * stride + i;
                if (!finite) out[k] = texel[c];
                if (ds) ds[k] = texel_ds[c], dt[k] = texel_dt[c];
            }
        }
    }

    /// Stochastic filtering of requests [begin, end) (in the caller's order: a request's
    /// draws depend on its index i); out[c * stride + i], stride = in.n.
    void run_stochastic(const TextureOpt& o, const SampleRequests& in, const StochasticOpt& st,
                        size_t begin, size_t end, float* out, size_t stride) const {
        if (table_) {
            detail::KernelArgs a = kernel_args(o, in, out, stride);
            a.draws = st.draws;
            a.seed = st.seed;
            a.uniforms = st.u;
            a.probe_cdf = reference::aniso_probe_cdf();
            table_->stochastic[int(o.filter)](a, begin, end);
            return;
        }
        const int tex_nc = tex_.nchannels();
        float texel[4], acc[4];
        for (size_t i = begin; i != end; ++i) {
            const reference::Request r{in.s[i],    in.t[i],    in.dsdx[i],
                                       in.dtdx[i], in.dsdy[i], in.dtdy[i]};
            if (!std::isfinite(r.s) || !std::isfinite(r.t)) {
                for (int c = 0; c < tex_nc; ++c) acc[c] = o.fill;
            } else if (o.filter == Filter::Point) {
                reference::point(tex_, o, r, acc);
            } else {
                // The mean as the sum of each draw times 1/K: no overflow for finite texels.
                const float inv = 1.0f / float(st.draws);
                for (int c = 0; c < tex_nc; ++c) acc[c] = 0.0f;
                for (int k = 0; k < st.draws; ++k) {
                    const float u = st.u ? stf::sanitize_uniform(st.u[size_t(k) * stride + i])
                                         : reference::hashed_uniform(st.seed, i, uint32_t(k));
                    reference::stochastic_draw(tex_, o, r, u, texel);
                    for (int c = 0; c < tex_nc; ++c) acc[c] = acc[c] + texel[c] * inv;
                }
            }
            for (int c = 0; c < nchannels_; ++c)
                out[size_t(c) * stride + i] = c < tex_nc ? acc[c] : o.fill;
        }
    }

    /// SIMD width of the kernels (1 for the reference).
    int lanes() const { return table_ ? table_->lanes : 1; }

    /// The planner's buckets of n requests from dsdx + i ... (plan::classify), in SIMD where
    /// the buckets are shapes alone (aniso and ewa without routing).
    void classify(const TextureOpt& o, const SampleRequests& in, size_t i, size_t n,
                  uint8_t* bucket) const {
        if (classify_ && !plan::routes(o) &&
            (o.filter == Filter::Aniso || o.filter == Filter::EWA)) {
            classify_(
                detail::classify_args(o, tex_.width(), tex_.height(), tex_.nlevels(), in.dsdx + i,
                                      in.dtdx + i, in.dsdy + i, in.dtdy + i, bucket),
                n);
            return;
        }
        plan::classify(o, tex_.width(), tex_.height(), tex_.nlevels(), in.dsdx + i, in.dtdx + i,
                       in.dsdy + i, in.dtdy + i, n, bucket);
    }

  private:
    detail::KernelArgs kernel_args(const TextureOpt& o, const SampleRequests& in, float* out,
                                   size_t stride) const {
        detail::KernelArgs a = args_;
        detail::set_option_args(a, o, reference::max_anisotropy(o));
        detail::set_request_args(a, in, out, stride);
        return a;
    }

    const MipPyramid& tex_;
    const detail::KernelTable* table_;
    const detail::ClassifyFn classify_;
    detail::KernelArgs args_;
    int nchannels_;
};

// Per-thread scratch of the planner: one chunk's sorted requests and results.
struct PlanScratch {
    std::vector<uint8_t> bucket;
    std::vector<uint32_t> order, scratch;
    std::vector<float> in[6];
    std::vector<float> out, out_ds, out_dt;
};

// The planner's probe: the buckets of the first kProbeBlocks blocks' requests of the
// ranges (across ranges, in order) to bucket; how many requests that is.
size_t classify_probe(const Runner& runner, const TextureOpt& opt, const SampleRequests& req,
                      const detail::RequestRange* ranges, size_t nranges, uint8_t* bucket) {
    const size_t probe = plan::kProbeBlocks * size_t(runner.lanes());
    size_t m = 0;
    for (size_t k = 0; k < nranges && m < probe; ++k) {
        const size_t n = std::min(probe - m, ranges[k].end - ranges[k].begin);
        runner.classify(opt, req, ranges[k].begin, n, bucket + m);
        m += n;
    }
    return m;
}

// Plans one chunk: classify, sort by bucket, run each bucket (bucket 0 = magnified under
// auto: bilinear on level 0), scatter back to the caller's order.
void run_planned(const Runner& runner, const TextureOpt& opt, const SampleRequests& req,
                 size_t begin, size_t end, float* result, size_t stride, int nchannels, bool force,
                 bool locality, float* ds, float* dt) {
    thread_local PlanScratch sc;
    const size_t m = end - begin;
    sc.bucket.resize(m);
    sc.order.resize(m);
    for (auto& v : sc.in) v.resize(m);
    sc.out.resize(size_t(nchannels) * m);
    if (ds) sc.out_ds.resize(size_t(nchannels) * m), sc.out_dt.resize(size_t(nchannels) * m);
    // Buckets [from, to) of the chunk.
    auto classify = [&](size_t from, size_t to) {
        runner.classify(opt, req, begin + from, to - from, sc.bucket.data() + from);
    };
    size_t classified = 0;
    // Without routing, sorting is only for divergent blocks: a probe of the first blocks
    // decides before the whole chunk is classified (classifying costs ~5 ns a request,
    // a quarter of an aniso lookup on coherent requests that would not be sorted).
    if (!opt.auto_filter && !force) {
        const detail::RequestRange whole{begin, end};
        const size_t probe = classify_probe(runner, opt, req, &whole, 1, sc.bucket.data());
        if (!plan::sort_pays(sc.bucket.data(), probe, runner.lanes())) {
            runner.run(opt, req, begin, end, result, stride, ds, dt);
            return;
        }
        classified = probe;
    }
    classify(classified, m);
    // Nothing to route and the blocks already similar: run in place (Plan::On sorts anyway).
    const bool routed =
        std::find(sc.bucket.begin(), sc.bucket.end(), uint8_t(0)) != sc.bucket.end();
    if (!routed && !force && !plan::sort_pays(sc.bucket.data(), m, runner.lanes())) {
        runner.run(opt, req, begin, end, result, stride, ds, dt);
        return;
    }
    uint32_t start[plan::kBuckets + 1];
    if (locality) {
        sc.scratch.resize(m);
        plan::sort_by_bucket_and_locality(sc.bucket.data(), req.s + begin, req.t + begin, m,
                                          sc.order.data(), sc.scratch.data(), start);
    } else {
        plan::sort_by_bucket(sc.bucket.data(), m, sc.order.data(), start);
    }
    const float* src[6] = {req.s, req.t, req.dsdx, req.dtdx, req.dsdy, req.dtdy};
    for (int k = 0; k < 6; ++k)
        for (size_t j = 0; j < m; ++j) sc.in[k][j] = src[k][begin + sc.order[j]];
    const SampleRequests sorted{sc.in[0].data(),
                                sc.in[1].data(),
                                sc.in[2].data(),
                                sc.in[3].data(),
                                sc.in[4].data(),
                                sc.in[5].data(),
                                m};
    TextureOpt magnified = opt;
    magnified.filter = Filter::Bilinear;
    magnified.mipmap = false;
    for (int b = 0; b < plan::kBuckets; ++b)
        if (start[b] < start[b + 1])
            runner.run(b == 0 ? magnified : opt, sorted, start[b], start[b + 1], sc.out.data(), m,
                       ds ? sc.out_ds.data() : nullptr, ds ? sc.out_dt.data() : nullptr);
    auto scatter = [&](float* to, const std::vector<float>& from_all) {
        for (int c = 0; c < nchannels; ++c) {
            float* dst = to + size_t(c) * stride + begin;
            const float* from = from_all.data() + size_t(c) * m;
            for (size_t j = 0; j < m; ++j) dst[sc.order[j]] = from[j];
        }
    };
    scatter(result, sc.out);
    if (ds) scatter(ds, sc.out_ds), scatter(dt, sc.out_dt);
}

// Whether ranges that would each be planned run in place instead, in one call: the probe
// run_planned makes of a range's first blocks, made once over the first blocks of all the
// ranges (a texture set's runs of 80 requests would otherwise each classify 64 of their
// requests, about 5 ns a request, a sixth of an aniso lookup). So one probe decides for a
// task's runs of one texture (about 4096 requests, as one chunk of sample()'s); where it
// says sorting pays, each range is planned on its own (and probed again). Plan::On and
// auto_filter plan every range.
bool ranges_run_in_place(const Runner& runner, const TextureOpt& opt, const SampleConfig& config,
                         const SampleRequests& req, const detail::RequestRange* ranges,
                         size_t nranges) {
    if (opt.auto_filter || config.plan == SampleConfig::Plan::On) return false;
    uint8_t bucket[plan::kProbeBlocks * 16];  // 16: the widest ISA's lanes
    assert(plan::kProbeBlocks * size_t(runner.lanes()) <= sizeof(bucket));
    const size_t m = classify_probe(runner, opt, req, ranges, nranges, bucket);
    return !plan::sort_pays(bucket, m, runner.lanes());
}

}  // namespace

struct detail::RangeSampler::Impl {
    Impl(const MipPyramid& t, const TextureOpt& o, int nc, const SampleConfig& c)
        : tex(t), opt(o), config(c), nchannels(nc), runner(t, c, resolved_isa(t, c), nc) {}
    const MipPyramid& tex;
    const TextureOpt opt;
    const SampleConfig config;
    const int nchannels;
    // One dispatch per call: the runner holds the ISA's table.
    const Runner runner;
    // auto routes per request, so it always plans.
    const bool planned = opt.auto_filter || config.plan == SampleConfig::Plan::On ||
                         (config.plan == SampleConfig::Plan::Auto && plan::plan_pays(opt));
    // Position order within a cost bucket paid only for ewa (bench "+locality").
    const bool locality =
        config.locality || (config.plan == SampleConfig::Plan::Auto && opt.filter == Filter::EWA);
};

detail::RangeSampler::RangeSampler(const MipPyramid& tex, const TextureOpt& opt, int nchannels,
                                   const SampleConfig& config) {
    check_options(opt);
    if (tex.nlevels() == 0) throw Error("sample: empty texture");
    if (nchannels < 1) throw Error("sample: nchannels must be at least 1");
    impl_ = std::make_unique<Impl>(tex, opt, nchannels, config);
}

detail::RangeSampler::~RangeSampler() = default;

void detail::RangeSampler::run(const SampleRequests& req, size_t begin, size_t end, float* result,
                               size_t stride, float* ds, float* dt) const {
    if ((ds == nullptr) != (dt == nullptr))
        throw Error("sample: dresultds and dresultdt must both be given or both be null");
    if (begin >= end) return;
    if (!req.s || !req.t || !req.dsdx || !req.dtdx || !req.dsdy || !req.dtdy || !result)
        throw Error("sample: a request or result array is null");
    const Impl& m = *impl_;
    auto run_range = [&](size_t b, size_t e) {
        if (m.planned)
            run_planned(m.runner, m.opt, req, begin + b, begin + e, result, stride, m.nchannels,
                        m.config.plan == SampleConfig::Plan::On, m.locality, ds, dt);
        else
            m.runner.run(m.opt, req, begin + b, begin + e, result, stride, ds, dt);
    };
    // Fixed chunks of kChunk requests (a multiple of every SIMD width): only the last one
    // has a tail, whatever the thread count.
    base::parallel_chunks(end - begin, kChunk, m.config.threads, run_range);
}

void detail::RangeSampler::run_ranges(const SampleRequests& req, const RequestRange* ranges,
                                      size_t nranges, float* result, size_t stride, float* ds,
                                      float* dt) const {
    if ((ds == nullptr) != (dt == nullptr))
        throw Error("sample: dresultds and dresultdt must both be given or both be null");
    if (!req.s || !req.t || !req.dsdx || !req.dtdx || !req.dsdy || !req.dtdy || !result)
        throw Error("sample: a request or result array is null");
    for (size_t k = 0; k < nranges; ++k)
        if (ranges[k].begin > ranges[k].end || ranges[k].end > req.n)
            throw Error("sample: request range " + std::to_string(ranges[k].begin) + ".." +
                        std::to_string(ranges[k].end) + " is not within the batch of " +
                        std::to_string(req.n));
    const Impl& m = *impl_;
    if (!m.planned || ranges_run_in_place(m.runner, m.opt, m.config, req, ranges, nranges)) {
        m.runner.run_ranges(m.opt, req, ranges, nranges, result, stride, ds, dt);
        return;
    }
    for (size_t k = 0; k < nranges; ++k)
        if (ranges[k].begin < ranges[k].end)
            run_planned(m.runner, m.opt, req, ranges[k].begin, ranges[k].end, result, stride,
                        m.nchannels, m.config.plan == SampleConfig::Plan::On, m.locality, ds, dt);
}

namespace {
struct BatchScratch {
    plan::SortedBatch sorted;
    std::vector<float> out;
};
}  // namespace

void sample(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req, int nchannels,
            float* result, const SampleConfig& config) {
    sample(tex, opt, req, nchannels, result, nullptr, nullptr, config);
}

void sample(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req, int nchannels,
            float* result, float* dresultds, float* dresultdt, const SampleConfig& config) {
    const detail::RangeSampler sampler(tex, opt, nchannels, config);
    using Plan = SampleConfig::Plan;
    const bool sorted = req.n > 1 && req.s && req.t && req.dsdx && req.dtdx && req.dsdy &&
                        req.dtdy && result && (dresultds == nullptr) == (dresultdt == nullptr) &&
                        (config.batch_sort == Plan::On ||
                         (config.batch_sort == Plan::Auto && plan::batch_sort_pays(tex, opt, req)));
    if (!sorted) {
        sampler.run(req, 0, req.n, result, req.n, dresultds, dresultdt);
        return;
    }
    // The whole batch in (level, position) order: sort (carrying the requests), run,
    // scatter the results back.
    const size_t n = req.n;
    // Taken out of the thread's cache for the call, so that a nested call on this thread
    // (a TBB worker stealing a caller's task while it waits in the chunks below) gets its own.
    thread_local BatchScratch cache;
    BatchScratch sc = std::move(cache);
    // The keys in SIMD where the call runs kernels (the same keys as plan::batch_keys).
    if (const detail::BatchKeyFn keys = detail::batch_keys_kernel_for(resolved_isa(tex, config))) {
        sc.sorted.keys.resize(n);
        detail::BatchKeyArgs a;
        a.width0 = float(tex.width()), a.height0 = float(tex.height());
        a.inv_aniso2 = plan::batch_key_inv_aniso2(opt);
        a.s = req.s, a.t = req.t, a.dsdx = req.dsdx, a.dtdx = req.dtdx, a.dsdy = req.dsdy;
        a.dtdy = req.dtdy, a.keys = sc.sorted.keys.data();
        keys(a, n);
        plan::sort_batch(req, sc.sorted);
    } else {
        plan::batch_order(tex, opt, req, sc.sorted);
    }
    const int outputs = dresultds ? 3 : 1;
    const size_t nvalues = size_t(nchannels) * n;
    sc.out.resize(size_t(outputs) * nvalues);
    float* out = sc.out.data();
    sampler.run(sc.sorted.view(), 0, n, out, n, dresultds ? out + nvalues : nullptr,
                dresultds ? out + 2 * nvalues : nullptr);
    // Plane k * nchannels + c of out is channel c of result, dresultds, dresultdt (k).
    float* const outputs_of[3] = {result, dresultds, dresultdt};
    std::vector<float*> to(size_t(outputs) * size_t(nchannels));
    for (size_t p = 0; p < to.size(); ++p)
        to[p] = outputs_of[p / size_t(nchannels)] + p % size_t(nchannels) * n;
    plan::scatter_back(sc.sorted, out, int(to.size()), to.data(), config.threads);
    cache = std::move(sc);
}

float stochastic_uniform(uint64_t seed, uint64_t index, uint32_t draw) noexcept {
    return reference::hashed_uniform(seed, index, draw);
}

void sample_stochastic_reference(const MipPyramid& tex, const TextureOpt& opt, float s, float t,
                                 float dsdx, float dtdx, float dsdy, float dtdy, float u,
                                 float* out) noexcept {
    TextureOpt o = opt;
    if (!std::isfinite(o.lod_bias)) o.lod_bias = 0.0f;
    if (!std::isfinite(s) || !std::isfinite(t) || o.filter == Filter::Bicubic) {
        for (int c = 0; c < tex.nchannels(); ++c) out[c] = o.fill;
        return;
    }
    reference::stochastic_draw(tex, o, {s, t, dsdx, dtdx, dsdy, dtdy}, stf::sanitize_uniform(u),
                               out);
}

void sample_stochastic(const MipPyramid& tex, const TextureOpt& opt, const SampleRequests& req,
                       int nchannels, float* result, const StochasticOpt& st,
                       const SampleConfig& config) {
    check_options(opt);
    if (opt.filter == Filter::Bicubic)
        throw Error(
            "sample_stochastic: filter bicubic has negative weights, no distribution to "
            "draw texels from (use point, bilinear, trilinear, aniso or ewa)");
    if (opt.auto_filter)
        throw Error(
            "sample_stochastic: auto filter routing is not supported (set auto_filter "
            "false)");
    if (st.draws < 1)
        throw Error("sample_stochastic: draws must be at least 1 (got " + std::to_string(st.draws) +
                    ")");
    if (tex.nlevels() == 0) throw Error("sample_stochastic: empty texture");
    if (nchannels < 1) throw Error("sample_stochastic: nchannels must be at least 1");
    const Isa isa = resolved_isa(tex, config);
    if (req.n == 0) return;
    if (!req.s || !req.t || !req.dsdx || !req.dtdx || !req.dsdy || !req.dtdy || !result)
        throw Error("sample_stochastic: a request or result array is null");
    const Runner runner(tex, config, isa, nchannels);
    base::parallel_chunks(req.n, kChunk, config.threads, [&](size_t b, size_t e) {
        runner.run_stochastic(opt, req, st, b, e, result, req.n);
    });
}

}  // namespace batchtex
