// LEADR moment maps: slopes from a height map, the two pyramids, lookup, and the dispatch
// of the masking and BRDF kernels (one ISA per call).
#include <algorithm>
#include <cmath>
#include <string>

#include "batchtex/leadr.h"

#include "base/isa_check.h"
#include "kernels/kernels.h"
#include "lean/moment_lookup.h"
#include "reference/leadr.h"

namespace batchtex {

namespace {

const detail::LeanKernelTable* lean_table(Isa isa) {
    return detail::lean_kernels_for(base::checked_isa(isa));
}

// The slope -k dH along one axis at index i of n samples (stride apart in h), as the
// header defines it; bad is set when a non-finite height took part.
double axis_slope(const float* h, int i, int n, size_t stride, HeightWrap wrap, double k,
                  bool& bad) {
    if (n < 2) return 0.0;
    int a, b;
    double span;
    if (wrap == HeightWrap::Periodic) {
        a = i == 0 ? n - 1 : i - 1;
        b = i == n - 1 ? 0 : i + 1;
        span = 2.0;
    } else {
        a = std::max(i - 1, 0);
        b = std::min(i + 1, n - 1);
        span = double(b - a);
    }
    const double ha = h[size_t(a) * stride], hb = h[size_t(b) * stride];
    if (!std::isfinite(ha) || !std::isfinite(hb)) {
        bad = true;
        return 0.0;
    }
    return -k * (hb - ha) / span;
}

}  // namespace

void LeadrMap::set_base_roughness(float alpha) {
    if (!(alpha >= 0.0f) || !std::isfinite(alpha))
        throw Error("LEADR: base_roughness must be a finite alpha >= 0 (got " +
                    std::to_string(alpha) + ")");
    alpha_ = std::max(alpha, kLeanMinRoughness);
    s0_ = 0.5f * alpha_ * alpha_;
}

LeadrMap LeadrMap::from_heights(const Image& heights, const LeadrOptions& opt) {
    if (heights.width < 1 || heights.height < 1 || heights.nchannels < 1)
        throw Error("LEADR: empty height map");
    if (!std::isfinite(opt.height_scale))
        throw Error("LEADR: height_scale must be finite (got " + std::to_string(opt.height_scale) +
                    ")");
    LeadrMap m;
    m.set_base_roughness(opt.base_roughness);
    m.scale_ = opt.height_scale;
    const int w = heights.width, h = heights.height;
    const size_t nc = size_t(heights.nchannels);
    const float* base = heights.texels.data();
    Image mom(w, h, 4), cross(w, h, 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            bool bad = false;
            const float* row = base + size_t(y) * w * nc;
            const float* col = base + size_t(x) * nc;
            double bx = axis_slope(row, x, w, nc, opt.wrap, opt.height_scale, bad);
            double by = axis_slope(col, y, h, size_t(w) * nc, opt.wrap, opt.height_scale, bad);
            if (bad) ++m.invalid_;
            const double len = std::hypot(bx, by);
            if (len > kLeadrMaxSlope) {
                bx *= kLeadrMaxSlope / len, by *= kLeadrMaxSlope / len;
                ++m.clamped_;
            }
            const float fx = float(bx), fy = float(by);
            float* o = mom.texel(x, y);
            o[0] = fx, o[1] = fy, o[2] = fx * fx, o[3] = fy * fy;
            cross.texel(x, y)[0] = fx * fy;
        }
    m.moments_ = MipPyramid(mom);
    m.cross_ = MipPyramid(cross);
    return m;
}

Image load_height_map(const std::string& filename) {
    LoadOptions lo;
    lo.linearize_srgb = false;  // heights are data, never colour
    lo.use_file_mips = false;
    const Image raw = load_image(filename, lo);
    Image out(raw.width, raw.height, 1);
    for (size_t i = 0; i < out.texels.size(); ++i)
        out.texels[i] = raw.texels[i * size_t(raw.nchannels)];
    return out;
}

LeadrMap LeadrMap::load(const std::string& filename, const LeadrOptions& opt) {
    const Image h = load_height_map(filename);
    try {
        return from_heights(h, opt);
    } catch (const Error& e) {
        throw Error("cannot load '" + filename + "' as a height map: " + e.what());
    }
}

Image LeadrMap::slope_normals() const {
    if (moments_.nlevels() == 0) return Image();
    const ImageView m = moments_.level(0);
    Image out(m.width, m.height, 3);
    for (int y = 0; y < m.height; ++y)
        for (int x = 0; x < m.width; ++x) {
            const float* t = m.texel(x, y);
            const float inv = 1.0f / std::sqrt(1.0f + t[0] * t[0] + t[1] * t[1]);
            float* o = out.texel(x, y);
            o[0] = t[0] * inv, o[1] = t[1] * inv, o[2] = inv;
        }
    return out;
}

void LeadrMap::lookup(const TextureOpt& opt, const SampleRequests& req, LeanLobes& out,
                      const SampleConfig& config) const {
    detail::lookup_moment_lobes(moments_, cross_, s0_, "LEADR", opt, req, out, config);
}

const char* leadr_masking_name(LeadrMasking m) noexcept {
    return m == LeadrMasking::Separable ? "separable" : "correlated";
}

LeadrMasking parse_leadr_masking(const std::string& name) {
    if (name == "correlated") return LeadrMasking::HeightCorrelated;
    if (name == "separable") return LeadrMasking::Separable;
    throw Error("unknown LEADR masking '" + name + "' (expected correlated or separable)");
}

namespace {

void check_inputs(const LeanLobesView& b, const DirectionsView& l, const DirectionsView& v,
                  const float* out, const char* what) {
    if (b.n && (!b.bx || !b.by || !b.sxx || !b.syy || !b.sxy))
        throw Error(std::string(what) + ": a lobe array is null");
    for (const auto& [d, name] : {std::pair{&l, "l"}, std::pair{&v, "v"}}) {
        if (d->n != b.n)
            throw Error(std::string(what) + ": " + name + " has " + std::to_string(d->n) +
                        " directions for " + std::to_string(b.n) + " lobes");
        if (b.n && (!d->x || !d->y || !d->z))
            throw Error(std::string(what) + ": " + name + " array is null");
    }
    if (b.n && !out) throw Error(std::string(what) + ": output is null");
}

detail::LeanKernelArgs kernel_args(const LeanLobesView& b, const DirectionsView& l,
                                   const DirectionsView& v, float* out) {
    detail::LeanKernelArgs k;
    k.bx = b.bx, k.by = b.by, k.sxx = b.sxx, k.syy = b.syy, k.sxy = b.sxy;
    k.ax = l.x, k.ay = l.y, k.az = l.z;
    k.vx = v.x, k.vy = v.y, k.vz = v.z;
    k.out = out;
    k.n = b.n;
    return k;
}

void brdf_or_radiance(const LeanLobesView& b, const DirectionsView& l, const DirectionsView& v,
                      const LeadrBrdf& brdf, float* f, Isa isa, bool radiance, const char* what) {
    check_inputs(b, l, v, f, what);
    if (!(brdf.f0 >= 0.0f && brdf.f0 <= 1.0f))
        throw Error(std::string(what) + ": f0 must be in [0, 1] (got " + std::to_string(brdf.f0) +
                    ")");
    const bool hc = brdf.masking == LeadrMasking::HeightCorrelated;
    if (const auto* t = lean_table(isa)) {
        detail::LeanKernelArgs k = kernel_args(b, l, v, f);
        k.f0 = brdf.f0;
        k.height_correlated = hc;
        k.radiance = radiance;
        t->leadr_brdf(k);
        return;
    }
    for (size_t i = 0; i < b.n; ++i) {
        const reference::LeanLobe lobe{b.bx[i], b.by[i], b.sxx[i], b.syy[i], b.sxy[i]};
        const float lv[3] = {l.x[i], l.y[i], l.z[i]}, vv[3] = {v.x[i], v.y[i], v.z[i]};
        f[i] = reference::leadr_brdf(lobe, lv, vv, brdf.f0, hc, radiance);
    }
}

}  // namespace

void leadr_masking(const LeanLobesView& b, const DirectionsView& l, const DirectionsView& v,
                   LeadrMasking masking, float* g, Isa isa) {
    check_inputs(b, l, v, g, "leadr_masking");
    const bool hc = masking == LeadrMasking::HeightCorrelated;
    if (const auto* t = lean_table(isa)) {
        detail::LeanKernelArgs k = kernel_args(b, l, v, g);
        k.height_correlated = hc;
        t->leadr_masking(k);
        return;
    }
    for (size_t i = 0; i < b.n; ++i) {
        const reference::LeanLobe lobe{b.bx[i], b.by[i], b.sxx[i], b.syy[i], b.sxy[i]};
        const float lv[3] = {l.x[i], l.y[i], l.z[i]}, vv[3] = {v.x[i], v.y[i], v.z[i]};
        g[i] = reference::leadr_masking(lobe, lv, vv, hc);
    }
}

void leadr_brdf(const LeanLobesView& b, const DirectionsView& l, const DirectionsView& v,
                const LeadrBrdf& brdf, float* f, Isa isa) {
    brdf_or_radiance(b, l, v, brdf, f, isa, false, "leadr_brdf");
}

void leadr_radiance(const LeanLobesView& b, const DirectionsView& l, const DirectionsView& v,
                    const LeadrBrdf& brdf, float* r, Isa isa) {
    brdf_or_radiance(b, l, v, brdf, r, isa, true, "leadr_radiance");
}

}  // namespace batchtex
