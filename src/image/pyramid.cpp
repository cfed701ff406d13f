// Mip pyramid building: exact area-average reduction, any size.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <sys/mman.h>

#include "batchtex/image.h"

#include "image/texel_store.h"

namespace batchtex {

namespace {

// Weights of a 1-D reduction n -> m = n/2: output i covers [i*r, (i+1)*r), r = n/m, and
// takes input j with weight overlap(j) / r.
struct Taps {
    int first;
    int count;
    double w[3];
};

Taps reduction_taps(int i, int n, int m) {
    Taps taps{};
    const double r = double(n) / m;
    const double lo = i * r, hi = (i + 1) * r;
    taps.first = int(std::floor(lo));
    int last = std::min(n - 1, int(std::ceil(hi)) - 1);
    taps.count = last - taps.first + 1;
    for (int k = 0; k < taps.count; ++k) {
        const double a = std::max(lo, double(taps.first + k));
        const double b = std::min(hi, double(taps.first + k + 1));
        taps.w[k] = (b - a) / r;
    }
    return taps;
}

// Reduces one axis; the other is kept.
Image reduce_x(const ImageView& in) {
    if (in.width == 1) return Image(in);
    const int m = in.width / 2, nc = in.nchannels;
    Image out(m, in.height, nc);
    for (int i = 0; i < m; ++i) {
        const Taps taps = reduction_taps(i, in.width, m);
        for (int y = 0; y < in.height; ++y)
            for (int c = 0; c < nc; ++c) {
                double sum = 0;
                for (int k = 0; k < taps.count; ++k)
                    sum += taps.w[k] * in.texel(taps.first + k, y)[c];
                out.texel(i, y)[c] = float(sum);
            }
    }
    return out;
}

Image reduce_y(const ImageView& in) {
    if (in.height == 1) return Image(in);
    const int m = in.height / 2, nc = in.nchannels;
    Image out(in.width, m, nc);
    for (int i = 0; i < m; ++i) {
        const Taps taps = reduction_taps(i, in.height, m);
        for (int x = 0; x < in.width; ++x)
            for (int c = 0; c < nc; ++c) {
                double sum = 0;
                for (int k = 0; k < taps.count; ++k)
                    sum += taps.w[k] * in.texel(x, taps.first + k)[c];
                out.texel(x, i)[c] = float(sum);
            }
    }
    return out;
}

}  // namespace

Image build_next_level(const ImageView& in) {
    // The reductions read row-major float texels.
    if (in.tiled() || in.format != TexelFormat::Float) return build_next_level(Image(in));
    return reduce_y(reduce_x(in).view());
}

namespace detail {

void store_texel_values(TexelFormat format, unsigned srgb_channels, int nchannels, const float* v,
                        size_t n, uint8_t* dst) {
    switch (format) {
        case TexelFormat::Float:
            std::memcpy(dst, v, n * sizeof(float));
            return;
        case TexelFormat::Half:
            for (size_t i = 0; i < n; ++i) {
                const uint16_t h = float_to_half(v[i]);
                std::memcpy(dst + 2 * i, &h, 2);
            }
            return;
        case TexelFormat::UInt16:
            for (size_t i = 0; i < n; ++i) {
                const uint16_t q = float_to_unorm16(v[i]);
                std::memcpy(dst + 2 * i, &q, 2);
            }
            return;
        case TexelFormat::UInt8: {
            const unsigned nc = unsigned(nchannels);
            for (size_t i = 0; i < n; ++i)
                dst[i] = (srgb_channels >> (i % nc) & 1u) ? linear_to_srgb8(v[i])
                                                          : float_to_unorm8(v[i]);
            return;
        }
    }
}

}  // namespace detail

namespace {
void check_base(int w, int h, int nc) {
    if (w < 1 || h < 1 || nc < 1 || nc > 4)
        throw Error("MipPyramid: base image must be at least 1x1 with 1 to 4 channels (got " +
                    std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(nc) + ")");
}
// Level l of a chain given as w x h x nc where ew x eh x enc belongs.
void check_level(int l, int w, int h, int nc, int ew, int eh, int enc) {
    if (w != ew || h != eh || nc != enc)
        throw Error("MipPyramid: level " + std::to_string(l) + " is " + std::to_string(w) + "x" +
                    std::to_string(h) + "x" + std::to_string(nc) + ", expected " +
                    std::to_string(ew) + "x" + std::to_string(eh) + "x" + std::to_string(enc) +
                    " (each level halves, rounding down)");
}
}  // namespace

namespace {

// v as n zeros. Storage of 4 MiB or more is first advised to be backed by transparent huge
// pages, before anything touches it: random texel reads over a large pyramid otherwise miss
// the TLB on most texels (a page walk each, dearer still under a hypervisor). Where THP is
// off the advice does nothing.
void assign_zeros(std::vector<float>& v, size_t n) {
    constexpr uintptr_t kHuge = uintptr_t(2) << 20;
    std::vector<float>().swap(v);
    v.reserve(n);
    if (n * sizeof(float) >= (size_t(4) << 20)) {
        const uintptr_t b = (uintptr_t(v.data()) + kHuge - 1) & ~(kHuge - 1);
        const uintptr_t e = uintptr_t(v.data() + n) & ~(kHuge - 1);
        if (e > b) ::madvise(reinterpret_cast<void*>(b), e - b, MADV_HUGEPAGE);
    }
    v.resize(n, 0.0f);
}

}  // namespace

void MipPyramid::allocate(int width, int height, int nchannels, TexelFormat format) {
    nchannels_ = nchannels;
    format_ = format;
    size_t offset = 0;
    for (int w = width, h = height;; w = std::max(1, w / 2), h = std::max(1, h / 2)) {
        levels_.push_back({w, h, offset, 0});
        offset += size_t(w) * h * nchannels;
        if (w == 1 && h == 1) break;
    }
    values_ = offset + kTailPadding;
    // Float-aligned storage of any format, rounded up to whole floats (zeros).
    const size_t bytes = values_ * texel_format_size(format);
    assign_zeros(data_, (bytes + sizeof(float) - 1) / sizeof(float));
}

void MipPyramid::store_level(int l, const Image& img) {
    detail::store_texel_values(format_, srgb_channels_, nchannels_, img.texels.data(),
                               img.texels.size(),
                               raw_mut() + levels_[l].offset * texel_format_size(format_));
}

MipPyramid::MipPyramid(const Image& base) : MipPyramid(base, TexelFormat::Float) {}

MipPyramid::MipPyramid(const Image& base, TexelFormat format, unsigned srgb_channels) {
    check_base(base.width, base.height, base.nchannels);
    allocate(base.width, base.height, base.nchannels, format);
    srgb_channels_ = format == TexelFormat::UInt8 ? srgb_channels & 0xFu : 0u;
    store_level(0, base);
    if (format == TexelFormat::Float) {
        for (int l = 1; l < nlevels(); ++l) store_level(l, build_next_level(level(l - 1)));
        return;
    }
    // Every upper level from the float level below it, not from its rounded copy.
    Image below = base;
    for (int l = 1; l < nlevels(); ++l) {
        Image next = build_next_level(below.view());
        store_level(l, next);
        below = std::move(next);
    }
}

MipPyramid MipPyramid::from_levels(const std::vector<Image>& levels) {
    if (levels.empty()) throw Error("MipPyramid: no levels");
    const Image& base = levels[0];
    check_base(base.width, base.height, base.nchannels);
    MipPyramid p;
    p.allocate(base.width, base.height, base.nchannels, TexelFormat::Float);
    for (int l = 0; l < p.nlevels(); ++l) {
        float* dst = p.data_.data() + p.levels_[l].offset;
        if (size_t(l) < levels.size()) {
            const Image& lv = levels[l];
            check_level(l, lv.width, lv.height, lv.nchannels, p.width(l), p.height(l),
                        base.nchannels);
            std::copy(lv.texels.begin(), lv.texels.end(), dst);
        } else {
            // Complete a chain that stops before 1x1.
            const Image next = build_next_level(p.level(l - 1));
            std::copy(next.texels.begin(), next.texels.end(), dst);
        }
    }
    // Levels past 1x1 in the input are ignored.
    return p;
}

MipPyramid MipPyramid::from_levels(const std::vector<Image>& levels, TexelFormat format,
                                   unsigned srgb_channels) {
    if (format == TexelFormat::Float) return from_levels(levels);
    if (levels.empty()) throw Error("MipPyramid: no levels");
    const Image& base = levels[0];
    check_base(base.width, base.height, base.nchannels);
    MipPyramid p;
    p.allocate(base.width, base.height, base.nchannels, format);
    p.srgb_channels_ = format == TexelFormat::UInt8 ? srgb_channels & 0xFu : 0u;
    Image below;
    for (int l = 0; l < p.nlevels(); ++l) {
        if (size_t(l) < levels.size()) {
            const Image& lv = levels[l];
            check_level(l, lv.width, lv.height, lv.nchannels, p.width(l), p.height(l),
                        base.nchannels);
            p.store_level(l, lv);
            if (size_t(l) + 1 == levels.size()) below = lv;
        } else {
            Image next = build_next_level(below.view());
            p.store_level(l, next);
            below = std::move(next);
        }
    }
    return p;
}

MipPyramid MipPyramid::from_raw_levels(const std::vector<RawLevel>& levels, TexelFormat format,
                                       unsigned srgb_channels) {
    if (levels.empty()) throw Error("MipPyramid: no levels");
    const RawLevel& base = levels[0];
    check_base(base.width, base.height, base.nchannels);
    MipPyramid p;
    p.allocate(base.width, base.height, base.nchannels, format);
    p.srgb_channels_ = format == TexelFormat::UInt8 ? srgb_channels & 0xFu : 0u;
    const size_t es = texel_format_size(format);
    Image below;  // the float level below the next built one
    for (int l = 0; l < p.nlevels(); ++l) {
        if (size_t(l) < levels.size()) {
            const RawLevel& lv = levels[l];
            check_level(l, lv.width, lv.height, lv.nchannels, p.width(l), p.height(l),
                        base.nchannels);
            const size_t n = size_t(lv.width) * lv.height * lv.nchannels * es;
            if (lv.bytes.size() != n)
                throw Error("MipPyramid: level " + std::to_string(l) + " has " +
                            std::to_string(lv.bytes.size()) + " bytes, expected " +
                            std::to_string(n));
            std::memcpy(p.raw_mut() + p.levels_[l].offset * es, lv.bytes.data(), n);
            if (size_t(l) + 1 == levels.size() && l + 1 < p.nlevels()) below = Image(p.level(l));
        } else {
            Image next = build_next_level(below.view());
            p.store_level(l, next);
            below = std::move(next);
        }
    }
    return p;
}

MipPyramid MipPyramid::tiled() const {
    if (layout_ == TexelLayout::Tiled || levels_.empty()) return *this;
    const TiledLevels t(width(), height(), nchannels_);
    MipPyramid p;
    p.nchannels_ = nchannels_;
    p.format_ = format_;
    p.srgb_channels_ = srgb_channels_;
    p.layout_ = TexelLayout::Tiled;
    for (int l = 0; l < t.nlevels(); ++l)
        p.levels_.push_back({t.width(l), t.height(l), t.offset(l), t.tiles_x(l)});
    p.values_ = t.values() + kTailPadding;
    const size_t es = texel_format_size(format_);
    assign_zeros(p.data_, (p.values_ * es + sizeof(float) - 1) / sizeof(float));
    // Row by row, one tile's span of a row at a time (the edge tiles' padding stays zero).
    for (int l = 0; l < nlevels(); ++l) {
        const int w = width(l), h = height(l), tx = t.tiles_x(l);
        const uint8_t* src = raw() + levels_[l].offset * es;
        uint8_t* dst = p.raw_mut() + t.offset(l) * es;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; x += kTileSize) {
                const size_t n = size_t(std::min(kTileSize, w - x)) * size_t(nchannels_) * es;
                std::memcpy(dst + tiled_index(tx, x, y, nchannels_) * es,
                            src + (size_t(y) * w + x) * size_t(nchannels_) * es, n);
            }
    }
    return p;
}

MipPyramid MipPyramid::tiled_view(int width, int height, int nchannels, TexelFormat format,
                                  unsigned srgb_channels, const uint8_t* storage,
                                  std::shared_ptr<const void> owner) {
    check_base(width, height, nchannels);
    if (unsigned(format) >= unsigned(kTexelFormats))
        throw Error("MipPyramid::tiled_view: unknown texel format " +
                    std::to_string(unsigned(format)));
    const size_t es = texel_format_size(format);
    if (!storage) throw Error("MipPyramid::tiled_view: null storage");
    if (reinterpret_cast<uintptr_t>(storage) % es != 0)
        throw Error("MipPyramid::tiled_view: storage not aligned to its " +
                    std::string(texel_format_name(format)) + " values (" + std::to_string(es) +
                    " bytes)");
    const TiledLevels t(width, height, nchannels);
    MipPyramid p;
    p.nchannels_ = nchannels;
    p.format_ = format;
    p.srgb_channels_ = format == TexelFormat::UInt8 ? srgb_channels & 0xFu : 0u;
    p.layout_ = TexelLayout::Tiled;
    for (int l = 0; l < t.nlevels(); ++l)
        p.levels_.push_back({t.width(l), t.height(l), t.offset(l), t.tiles_x(l)});
    p.values_ = t.values() + kTailPadding;
    p.view_ = storage;
    p.owner_ = std::move(owner);
    return p;
}

std::vector<double> MipPyramid::mean() const {
    std::vector<double> m(nchannels(), 0.0);
    if (levels_.empty()) return m;
    const ImageView b = level(0);
    for (int y = 0; y < b.height; ++y)
        for (int x = 0; x < b.width; ++x) {
            const size_t i = b.index(x, y);
            for (int c = 0; c < b.nchannels; ++c) m[c] += b.value(i + c);
        }
    for (double& v : m) v /= double(b.width) * b.height;
    return m;
}

}  // namespace batchtex
