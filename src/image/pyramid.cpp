// Mip pyramid building: exact area-average reduction, any size.
#include <algorithm>
#include <cmath>
#include <string>

#include "batchtex/image.h"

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
    return reduce_y(reduce_x(in).view());
}

namespace {
void check_base(int w, int h, int nc) {
    if (w < 1 || h < 1 || nc < 1 || nc > 4)
        throw Error("MipPyramid: base image must be at least 1x1 with 1 to 4 channels (got " +
                    std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(nc) + ")");
}
}  // namespace

void MipPyramid::allocate(int width, int height, int nchannels) {
    nchannels_ = nchannels;
    size_t offset = 0;
    for (int w = width, h = height;; w = std::max(1, w / 2), h = std::max(1, h / 2)) {
        levels_.push_back({w, h, offset});
        offset += size_t(w) * h * nchannels;
        if (w == 1 && h == 1) break;
    }
    data_.assign(offset + kTailPadding, 0.0f);
}

MipPyramid::MipPyramid(const Image& base) {
    check_base(base.width, base.height, base.nchannels);
    allocate(base.width, base.height, base.nchannels);
    std::copy(base.texels.begin(), base.texels.end(), data_.begin());
    for (int l = 1; l < nlevels(); ++l) {
        const Image next = build_next_level(level(l - 1));
        std::copy(next.texels.begin(), next.texels.end(), data_.begin() + levels_[l].offset);
    }
}

MipPyramid MipPyramid::from_levels(const std::vector<Image>& levels) {
    if (levels.empty()) throw Error("MipPyramid: no levels");
    const Image& base = levels[0];
    check_base(base.width, base.height, base.nchannels);
    MipPyramid p;
    p.allocate(base.width, base.height, base.nchannels);
    for (int l = 0; l < p.nlevels(); ++l) {
        float* dst = p.data_.data() + p.levels_[l].offset;
        if (size_t(l) < levels.size()) {
            const Image& lv = levels[l];
            if (lv.width != p.width(l) || lv.height != p.height(l) ||
                lv.nchannels != base.nchannels)
                throw Error("MipPyramid: level " + std::to_string(l) + " is " +
                            std::to_string(lv.width) + "x" + std::to_string(lv.height) + "x" +
                            std::to_string(lv.nchannels) + ", expected " +
                            std::to_string(p.width(l)) + "x" + std::to_string(p.height(l)) + "x" +
                            std::to_string(base.nchannels) + " (each level halves, rounding down)");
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

std::vector<double> MipPyramid::mean() const {
    std::vector<double> m(nchannels(), 0.0);
    if (levels_.empty()) return m;
    const ImageView b = level(0);
    for (size_t i = 0; i < b.size(); ++i) m[i % b.nchannels] += b.data[i];
    for (double& v : m) v /= double(b.width) * b.height;
    return m;
}

}  // namespace batchtex
