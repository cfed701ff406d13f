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
Image reduce_x(const Image& in) {
    if (in.width == 1) return in;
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

Image reduce_y(const Image& in) {
    if (in.height == 1) return in;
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

Image build_next_level(const Image& in) { return reduce_y(reduce_x(in)); }

MipPyramid::MipPyramid(Image base) {
    if (base.width < 1 || base.height < 1 || base.nchannels < 1 || base.nchannels > 4)
        throw Error("MipPyramid: base image must be at least 1x1 with 1 to 4 channels (got " +
                    std::to_string(base.width) + "x" + std::to_string(base.height) + "x" +
                    std::to_string(base.nchannels) + ")");
    levels_.push_back(std::move(base));
    while (levels_.back().width > 1 || levels_.back().height > 1)
        levels_.push_back(build_next_level(levels_.back()));
}

MipPyramid MipPyramid::from_levels(std::vector<Image> levels) {
    if (levels.empty()) throw Error("MipPyramid: no levels");
    MipPyramid p;
    for (size_t l = 0; l < levels.size(); ++l) {
        Image& lv = levels[l];
        if (l == 0) {
            if (lv.width < 1 || lv.height < 1 || lv.nchannels < 1 || lv.nchannels > 4)
                throw Error("MipPyramid: level 0 must be at least 1x1 with 1 to 4 channels");
        } else {
            const Image& prev = p.levels_.back();
            const int ew = std::max(1, prev.width / 2), eh = std::max(1, prev.height / 2);
            if (prev.width == 1 && prev.height == 1) break;  // extra levels past 1x1
            if (lv.width != ew || lv.height != eh || lv.nchannels != prev.nchannels)
                throw Error("MipPyramid: level " + std::to_string(l) + " is " +
                            std::to_string(lv.width) + "x" + std::to_string(lv.height) +
                            ", expected " + std::to_string(ew) + "x" + std::to_string(eh) +
                            " (each level halves, rounding down)");
        }
        p.levels_.push_back(std::move(lv));
    }
    // Complete a chain that stops before 1x1.
    while (p.levels_.back().width > 1 || p.levels_.back().height > 1)
        p.levels_.push_back(build_next_level(p.levels_.back()));
    return p;
}

std::vector<double> MipPyramid::mean() const {
    std::vector<double> m(nchannels(), 0.0);
    if (levels_.empty()) return m;
    const Image& b = levels_[0];
    for (size_t i = 0; i < b.texels.size(); ++i) m[i % b.nchannels] += b.texels[i];
    for (double& v : m) v /= double(b.width) * b.height;
    return m;
}

size_t MipPyramid::bytes() const noexcept {
    size_t n = 0;
    for (const Image& l : levels_) n += l.texels.size() * sizeof(float);
    return n;
}

}  // namespace batchtex
