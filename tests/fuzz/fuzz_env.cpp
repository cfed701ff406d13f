// Fuzz target: environment-map sampling. Bytes -> a small lat-long or cube map (texels from
// bytes, or raw floats: NaN, Inf and negative pixels included) and up to 64 samples' four
// uniform words (any bits), through EnvDistribution::sample and pdf on the scalar path and
// every ISA, with both methods.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "batchtex/env_sampling.h"

#include "fuzz_targets.h"

namespace batchtex::fuzz {

namespace {

class Reader {
  public:
    Reader(const uint8_t* d, size_t n) : d_(d), n_(n) {}
    uint8_t byte() { return pos_ < n_ ? d_[pos_++] : 0; }
    uint32_t word() {
        return uint32_t(byte()) | uint32_t(byte()) << 8 | uint32_t(byte()) << 16 |
               uint32_t(byte()) << 24;
    }
    float raw_float() {
        const uint32_t w = word();
        float f;
        std::memcpy(&f, &w, 4);
        return f;
    }
    size_t left() const { return n_ - pos_; }

  private:
    const uint8_t* d_;
    size_t n_, pos_ = 0;
};

}  // namespace

std::string env_input(const uint8_t* data, size_t size) {
    Reader in(data, size);
    const uint8_t mode = in.byte();
    const bool cube = mode & 1, raw = mode & 2;
    const int nc = 1 + in.byte() % 4;
    auto fill = [&](Image& img) {
        for (float& v : img.texels) v = raw ? in.raw_float() : in.byte() / 64.0f;
    };
    EnvMap map;
    try {
        if (cube) {
            const int n = 1 + in.byte() % 8;
            std::array<Image, 6> faces;
            for (Image& f : faces) {
                f = Image(n, n, nc);
                fill(f);
            }
            map = EnvMap::from_cube(faces);
        } else {
            Image img(1 + in.byte() % 24, 1 + in.byte() % 12, nc);
            fill(img);
            map = EnvMap::from_latlong(img);
        }
    } catch (const Error&) {
        return {};  // a map the EnvMap refuses (documented as an Error)
    }
    std::unique_ptr<EnvDistribution> dist;
    try {
        dist = std::make_unique<EnvDistribution>(map);
    } catch (const Error& e) {
        return std::string("EnvDistribution refused a valid map: ") + e.what();
    }
    const size_t n = std::min<size_t>(64, in.left() / 16);
    std::vector<uint32_t> u[4];
    for (auto& v : u) v.resize(n);
    for (size_t i = 0; i < n; ++i)
        for (auto& v : u) v[i] = in.word();
    const EnvSampleInput input{u[0].data(), u[1].data(), u[2].data(), u[3].data(), n};
    for (EnvSampleMethod method : {EnvSampleMethod::Alias, EnvSampleMethod::Cdf}) {
        std::vector<uint32_t> ref_pixel;
        std::vector<float> ref_pdf, ref_d[3];
        for (Isa isa : supported_isas()) {
            std::vector<float> dx(n), dy(n), dz(n), pdf(n), r(n), g(n), b(n), back(n);
            std::vector<uint32_t> pixel(n);
            const EnvSampleConfig cfg{method, 1, isa};
            dist->sample(input,
                         {dx.data(), dy.data(), dz.data(), pdf.data(), r.data(), g.data(), b.data(),
                          pixel.data()},
                         cfg);
            dist->pdf(dx.data(), dy.data(), dz.data(), n, back.data(), cfg);
            for (size_t i = 0; i < n; ++i) {
                const std::string where = std::string(isa_name(isa)) + " " +
                                          env_method_name(method) + " sample " + std::to_string(i) +
                                          ": ";
                if (pixel[i] >= dist->size()) return where + "pixel out of range";
                const double len = std::sqrt(double(dx[i]) * dx[i] + double(dy[i]) * dy[i] +
                                             double(dz[i]) * dz[i]);
                if (!(std::abs(len - 1.0) <= 1e-5)) return where + "direction not unit length";
                if (!(pdf[i] > 0.0f) || !std::isfinite(pdf[i]))
                    return where + "pdf not positive and finite";
                if (pdf[i] != dist->pixel_pdf(pixel[i])) return where + "pdf is not the pixel's";
                if (dist->pixel_probability(pixel[i]) <= 0.0)
                    return where + "sampled a pixel of weight 0";
                if (back[i] != pdf[i])
                    return where + "pdf() of the sampled direction differs from sample()'s";
                if (!ref_pixel.empty() && (pixel[i] != ref_pixel[i] || pdf[i] != ref_pdf[i]))
                    return where + "pixel or pdf differs from the scalar path";
                // The stated bound (env_sampling.h): the SIMD direction within 2e-6 of the
                // reference's, component-wise.
                if (!ref_pixel.empty() &&
                    !(std::max({std::abs(dx[i] - ref_d[0][i]), std::abs(dy[i] - ref_d[1][i]),
                                std::abs(dz[i] - ref_d[2][i])}) <= 2e-6f))
                    return where + "direction more than 2e-6 from the scalar path's";
            }
            if (isa == Isa::Scalar)
                ref_pixel = pixel, ref_pdf = pdf, ref_d[0] = dx, ref_d[1] = dy, ref_d[2] = dz;
        }
    }
    return {};
}

}  // namespace batchtex::fuzz
