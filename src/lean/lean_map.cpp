// LEAN moment maps: decoding normals, building the two pyramids, quantised copies, lookup,
// and the dispatch of the lobe/NDF/BRDF kernels (one ISA per call).
#include <algorithm>
#include <cmath>
#include <string>

#include <OpenImageIO/imageio.h>

#include "batchtex/lean.h"

#include "base/isa_check.h"
#include "kernels/kernels.h"
#include "lean/moment_lookup.h"
#include "reference/lean.h"

namespace batchtex {

namespace {

const detail::LeanKernelTable* lean_table(Isa isa) {
    return detail::lean_kernels_for(base::checked_isa(isa));
}

float checked_alpha(float alpha) {
    if (!(alpha >= 0.0f) || !std::isfinite(alpha))
        throw Error("LEAN: base_roughness must be a finite alpha >= 0 (got " +
                    std::to_string(alpha) + ")");
    return std::max(alpha, kLeanMinRoughness);
}

// The unit normal of a decoded texel after the documented clamps; false if it was invalid
// (replaced by (0, 0, 1)). clamped is set when nz was raised to kLeanMinNz.
bool clean_normal(float x, float y, float z, float n[3], bool& clamped) {
    clamped = false;
    const double len = std::sqrt(double(x) * x + double(y) * y + double(z) * z);
    if (!std::isfinite(len) || !(len > 0)) {
        n[0] = 0, n[1] = 0, n[2] = 1;
        return false;
    }
    double nx = x / len, ny = y / len, nz = z / len;
    if (!(nz >= kLeanMinNz)) {
        // Keep the azimuth, put the normal at the grazing limit.
        const double sxy = std::sqrt(1.0 - double(kLeanMinNz) * kLeanMinNz);
        const double r = std::hypot(nx, ny);
        if (r > 0)
            nx *= sxy / r, ny *= sxy / r;
        else
            nx = sxy, ny = 0;  // (0, 0, -1): no azimuth, tilt along +x
        nz = kLeanMinNz;
        clamped = true;
    }
    n[0] = float(nx), n[1] = float(ny), n[2] = float(nz);
    return true;
}

// Rounds v / scale to a `bits`-bit grid: signed (snorm, [-1, 1]) or unorm ([0, 1]).
float quantise(float v, float scale, int bits, bool is_signed) {
    const double q = is_signed ? double((1 << (bits - 1)) - 1) : double((1u << bits) - 1);
    double x = double(v) / scale;
    x = std::clamp(x, is_signed ? -1.0 : 0.0, 1.0);
    return float(std::nearbyint(x * q) / q * scale);
}

}  // namespace

Image decode_normals(const Image& raw, NormalEncoding encoding, bool flip_y) {
    Image out = raw;
    if (encoding == NormalEncoding::Unorm)
        for (float& v : out.texels) v = 2.0f * v - 1.0f;
    if (flip_y && raw.nchannels >= 2)
        for (size_t i = 1; i < out.texels.size(); i += size_t(raw.nchannels))
            out.texels[i] = -out.texels[i];
    return out;
}

void LeanMap::set_base_roughness(float alpha) {
    alpha_ = checked_alpha(alpha);
    s0_ = 0.5f * alpha_ * alpha_;
}

LeanMap LeanMap::from_normals(const Image& normals, const LeanOptions& opt) {
    if (normals.nchannels < 2)
        throw Error("LEAN: a normal map needs 2 to 4 channels (got " +
                    std::to_string(normals.nchannels) + ")");
    if (normals.width < 1 || normals.height < 1) throw Error("LEAN: empty normal map");
    LeanMap m;
    m.set_base_roughness(opt.base_roughness);
    const Image dec = opt.encoding == NormalEncoding::Unorm
                          ? decode_normals(normals, opt.encoding, opt.flip_y)
                          : decode_normals(normals, NormalEncoding::Signed, opt.flip_y);
    const int w = dec.width, h = dec.height, nc = dec.nchannels;
    Image mom(w, h, 4), cross(w, h, 1);
    float max_b = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float* t = dec.texel(x, y);
            const float z =
                nc >= 3 ? t[2] : std::sqrt(std::max(0.0f, 1.0f - t[0] * t[0] - t[1] * t[1]));
            float n[3];
            bool clamped;
            if (!clean_normal(t[0], t[1], z, n, clamped)) ++m.invalid_;
            if (clamped) ++m.clamped_;
            const float bx = n[0] / n[2], by = n[1] / n[2];
            float* o = mom.texel(x, y);
            o[0] = bx, o[1] = by, o[2] = bx * bx, o[3] = by * by;
            cross.texel(x, y)[0] = bx * by;
            max_b = std::max({max_b, std::abs(bx), std::abs(by)});
        }
    m.scale_ = 1.0f;
    while (m.scale_ < max_b) m.scale_ *= 2.0f;
    m.moments_ = MipPyramid(mom);
    m.cross_ = MipPyramid(cross);
    return m;
}

Image load_normal_map(const std::string& filename, NormalEncoding encoding, bool flip_y) {
    if (encoding == NormalEncoding::Auto) {
        auto in = OIIO::ImageInput::open(filename);
        if (!in) throw Error("cannot load '" + filename + "': " + OIIO::geterror());
        const OIIO::TypeDesc f = in->spec().format;
        encoding =
            (f == OIIO::TypeDesc::FLOAT || f == OIIO::TypeDesc::HALF || f == OIIO::TypeDesc::DOUBLE)
                ? NormalEncoding::Signed
                : NormalEncoding::Unorm;
    }
    LoadOptions lo;
    lo.linearize_srgb = false;  // normals are data, never colour
    lo.use_file_mips = false;
    const Image raw = load_image(filename, lo);
    if (raw.nchannels < 2)
        throw Error("cannot load '" + filename + "' as a normal map: it has " +
                    std::to_string(raw.nchannels) + " channel (2 to 4 needed)");
    return decode_normals(raw, encoding, flip_y);
}

LeanMap LeanMap::load(const std::string& filename, const LeanOptions& opt) {
    LeanOptions o = opt;
    o.encoding = NormalEncoding::Signed;
    o.flip_y = false;
    const Image n = load_normal_map(filename, opt.encoding, opt.flip_y);
    try {
        return from_normals(n, o);
    } catch (const Error& e) {
        throw Error("cannot load '" + filename + "' as a normal map: " + e.what());
    }
}

LeanMap LeanMap::quantised_copy(int bits) const {
    if (bits != 8 && bits != 16)
        throw Error("LEAN: quantised storage must be 8 or 16 bits (got " + std::to_string(bits) +
                    ")");
    auto round_levels = [&](const MipPyramid& p, bool moments) {
        std::vector<Image> levels;
        for (int l = 0; l < p.nlevels(); ++l) {
            Image img(p.level(l));
            const int nc = img.nchannels;
            for (size_t i = 0; i < img.texels.size(); ++i) {
                const int c = moments ? int(i % size_t(nc)) : 4;
                float& v = img.texels[i];
                if (c < 2)
                    v = quantise(v, scale_, bits, true);  // B
                else if (c < 4)
                    v = quantise(v, scale_ * scale_, bits, false);  // Mxx, Myy
                else
                    v = quantise(v, scale_ * scale_, bits, true);  // Mxy
            }
            levels.push_back(std::move(img));
        }
        return MipPyramid::from_levels(levels);
    };
    LeanMap q = *this;
    q.moments_ = round_levels(moments_, true);
    q.cross_ = round_levels(cross_, false);
    return q;
}

void LeanMap::lookup(const TextureOpt& opt, const SampleRequests& req, LeanLobes& out,
                     const SampleConfig& config) const {
    detail::lookup_moment_lobes(moments_, cross_, s0_, "LEAN", opt, req, out, config);
}

void lean_finish_lobes(LeanLobes& lobes, float s0, Isa isa) {
    if (lobes.data.size() < 5 * lobes.n)
        throw Error("lean_finish_lobes: lobe buffer smaller than 5 n");
    if (const auto* t = lean_table(isa)) {
        t->finish(lobes.data.data(), lobes.n, s0);
        return;
    }
    float* c[5];
    for (int k = 0; k < 5; ++k) c[k] = lobes.channel(k);
    for (size_t i = 0; i < lobes.n; ++i) {
        const reference::LeanLobe b =
            reference::lean_finish(c[0][i], c[1][i], c[2][i], c[3][i], c[4][i], s0);
        c[0][i] = b.bx, c[1][i] = b.by, c[2][i] = b.sxx, c[3][i] = b.syy, c[4][i] = b.sxy;
    }
}

void lean_lobe_of_normal(float nx, float ny, float nz, float s0, float out[5]) noexcept {
    float n[3];
    bool clamped;
    clean_normal(nx, ny, nz, n, clamped);
    const float bx = n[0] / n[2], by = n[1] / n[2];
    const reference::LeanLobe b = reference::lean_finish(bx, by, bx * bx, by * by, bx * by, s0);
    out[0] = b.bx, out[1] = b.by, out[2] = b.sxx, out[3] = b.syy, out[4] = b.sxy;
}

namespace {

void check_lobes(const LeanLobesView& lobes, const char* what) {
    if (lobes.n && (!lobes.bx || !lobes.by || !lobes.sxx || !lobes.syy || !lobes.sxy))
        throw Error(std::string(what) + ": a lobe array is null");
}
void check_dirs(const DirectionsView& d, size_t n, const char* what, const char* name) {
    if (d.n != n)
        throw Error(std::string(what) + ": " + name + " has " + std::to_string(d.n) +
                    " directions for " + std::to_string(n) + " lobes");
    if (n && (!d.x || !d.y || !d.z))
        throw Error(std::string(what) + ": " + name + " array is null");
}

reference::LeanLobe lobe_at(const LeanLobesView& b, size_t i) {
    return {b.bx[i], b.by[i], b.sxx[i], b.syy[i], b.sxy[i]};
}

detail::LeanKernelArgs kernel_args(const LeanLobesView& b, const DirectionsView& a, float* out) {
    detail::LeanKernelArgs k;
    k.bx = b.bx, k.by = b.by, k.sxx = b.sxx, k.syy = b.syy, k.sxy = b.sxy;
    k.ax = a.x, k.ay = a.y, k.az = a.z;
    k.out = out;
    k.n = b.n;
    return k;
}

}  // namespace

void lean_lobes_from_normals(const DirectionsView& normals, float s0, LeanLobes& out, Isa isa) {
    check_dirs(normals, normals.n, "lean_lobes_from_normals", "normals");
    out.resize(normals.n);
    if (const auto* t = lean_table(isa)) {
        detail::LeanKernelArgs k;
        k.ax = normals.x, k.ay = normals.y, k.az = normals.z;
        k.f0 = s0;
        k.min_nz = kLeanMinNz;
        k.out = out.data.data();
        k.n = normals.n;
        t->from_normals(k);
        return;
    }
    for (size_t i = 0; i < normals.n; ++i) {
        const reference::LeanLobe b = reference::lean_lobe_from_normal(
            normals.x[i], normals.y[i], normals.z[i], s0, kLeanMinNz);
        out.channel(0)[i] = b.bx, out.channel(1)[i] = b.by, out.channel(2)[i] = b.sxx;
        out.channel(3)[i] = b.syy, out.channel(4)[i] = b.sxy;
    }
}

void lean_ndf(const LeanLobesView& lobes, const DirectionsView& h, float* d, Isa isa) {
    check_lobes(lobes, "lean_ndf");
    check_dirs(h, lobes.n, "lean_ndf", "h");
    if (lobes.n && !d) throw Error("lean_ndf: output is null");
    if (const auto* t = lean_table(isa)) {
        t->ndf(kernel_args(lobes, h, d));
        return;
    }
    for (size_t i = 0; i < lobes.n; ++i)
        d[i] = reference::lean_ndf(lobe_at(lobes, i), h.x[i], h.y[i], h.z[i]);
}

void lean_projected_area(const LeanLobesView& lobes, const DirectionsView& w, float* a, Isa isa) {
    check_lobes(lobes, "lean_projected_area");
    check_dirs(w, lobes.n, "lean_projected_area", "w");
    if (lobes.n && !a) throw Error("lean_projected_area: output is null");
    if (const auto* t = lean_table(isa)) {
        t->area(kernel_args(lobes, w, a));
        return;
    }
    for (size_t i = 0; i < lobes.n; ++i)
        a[i] = reference::lean_projected_area(lobe_at(lobes, i), w.x[i], w.y[i], w.z[i]);
}

const char* lean_masking_name(LeanMasking m) noexcept {
    return m == LeanMasking::VCavity ? "vcavity" : "smith";
}

LeanMasking parse_lean_masking(const std::string& name) {
    if (name == "smith") return LeanMasking::Smith;
    if (name == "vcavity") return LeanMasking::VCavity;
    throw Error("unknown LEAN masking '" + name + "' (expected smith or vcavity)");
}

void lean_brdf(const LeanLobesView& lobes, const DirectionsView& l, const DirectionsView& v,
               const LeanBrdf& brdf, float* f, Isa isa) {
    const float f0 = brdf.f0;
    const bool vcavity = brdf.masking == LeanMasking::VCavity;
    check_lobes(lobes, "lean_brdf");
    check_dirs(l, lobes.n, "lean_brdf", "l");
    check_dirs(v, lobes.n, "lean_brdf", "v");
    if (lobes.n && !f) throw Error("lean_brdf: output is null");
    if (!(f0 >= 0.0f && f0 <= 1.0f))
        throw Error("lean_brdf: f0 must be in [0, 1] (got " + std::to_string(f0) + ")");
    if (const auto* t = lean_table(isa)) {
        detail::LeanKernelArgs k = kernel_args(lobes, l, f);
        k.vx = v.x, k.vy = v.y, k.vz = v.z;
        k.f0 = f0;
        k.vcavity = vcavity;
        t->brdf(k);
        return;
    }
    for (size_t i = 0; i < lobes.n; ++i) {
        const float lv[3] = {l.x[i], l.y[i], l.z[i]}, vv[3] = {v.x[i], v.y[i], v.z[i]};
        f[i] = reference::lean_brdf(lobe_at(lobes, i), lv, vv, f0, vcavity);
    }
}

double lean_variance_error_bound(int bits, double sc, double max_slope) {
    if (bits < 2 || bits > 24) throw Error("lean_variance_error_bound: bits must be in [2, 24]");
    const double snorm = double((1 << (bits - 1)) - 1), unorm = double((1u << bits) - 1);
    const double eb = sc / (2 * snorm), em = sc * sc / (2 * unorm), emxy = sc * sc / (2 * snorm);
    const double var = em + 2 * max_slope * eb + eb * eb;
    const double cov = emxy + 2 * max_slope * eb + eb * eb;
    return std::max(var, cov);
}

double lean_max_specular_power(int bits, double sc) {
    return 1.0 / lean_variance_error_bound(bits, sc, sc);
}

}  // namespace batchtex
