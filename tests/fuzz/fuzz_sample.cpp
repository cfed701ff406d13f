// Fuzz target: arbitrary textures, options and request arrays into sample() (with and
// without the result's derivatives) and sample_stochastic() on every path.
//
// Input layout (every field optional: missing bytes read as 0):
//   w, h (1..33), nc (1..4), texel mode (0 bytes / 255 in [0, 1]; 1 signed bytes, in
//   [-128, 127]; 2 raw floats, any bits), then the texels;
//   filter, norm, swrap, twrap, flags (mipmap, auto_filter, locality, hw_gather, request
//   mode), plan, output channels (1..6); lod_bias, anisotropic, fill as raw floats;
//   then requests: 6 floats each (raw bits, or int16 / 4096 in the scaled request mode).
#include <cmath>
#include <cstring>
#include <sstream>
#include <vector>

#include "batchtex/batchtex.h"

#include "../kernel_tolerance.h"
#include "fuzz_targets.h"

namespace batchtex::fuzz {

namespace {

class Reader {
  public:
    Reader(const uint8_t* d, size_t n) : d_(d), n_(n) {}
    uint8_t byte() { return pos_ < n_ ? d_[pos_++] : 0; }
    float raw_float() {
        uint8_t b[4] = {byte(), byte(), byte(), byte()};
        float f;
        std::memcpy(&f, b, 4);
        return f;
    }
    float scaled_float() {
        const int16_t v = int16_t(uint16_t(byte()) | uint16_t(byte()) << 8);
        return float(v) / 4096.0f;
    }
    size_t left() const { return n_ - pos_; }

  private:
    const uint8_t* d_;
    size_t n_, pos_ = 0;
};

// ewa's kernel-vs-reference tolerance for footprints wider than the texture (see below).
constexpr float kEwaWrappedTolerance = 1e-3f;

bool same_bits(float a, float b) {
    return std::memcmp(&a, &b, 4) == 0 || (std::isnan(a) && std::isnan(b));
}

}  // namespace

std::string sample_input(const uint8_t* data, size_t size) {
    Reader in(data, size);
    const int w = 1 + in.byte() % 33, h = 1 + in.byte() % 33, nc = 1 + in.byte() % 4;
    const int texel_mode = in.byte() % 3;
    Image img(w, h, nc);
    for (float& v : img.texels) {
        if (texel_mode == 0)
            v = in.byte() / 255.0f;
        else if (texel_mode == 1)
            v = float(int8_t(in.byte()));
        else
            v = in.raw_float();
    }
    TextureOpt opt;
    opt.filter = kAllFilters[in.byte() % 6];
    opt.norm = kAllNorms[in.byte() % 4];
    opt.swrap = kAllWraps[in.byte() % 4];
    opt.twrap = kAllWraps[in.byte() % 4];
    const uint8_t flags = in.byte();
    opt.mipmap = !(flags & 1);
    opt.auto_filter = flags & 2;
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.locality = flags & 4;
    cfg.hw_gather = flags & 8;
    const bool scaled = !(flags & 16);
    cfg.plan = SampleConfig::Plan(in.byte() % 3);
    const int nout = 1 + in.byte() % 6;
    opt.lod_bias = in.raw_float();
    opt.anisotropic = in.raw_float();
    opt.fill = in.raw_float();
    // Common values more often than raw bits would give them.
    if (flags & 32) opt.lod_bias = float(int8_t(in.byte())) / 8.0f;
    if (flags & 64) opt.anisotropic = 1.0f + in.byte() % 64;
    if (flags & 128) opt.fill = -1.0f;

    const size_t n = std::min<size_t>(64, in.left() / (scaled ? 12 : 24));
    std::vector<float> req[6];
    for (auto& v : req) v.resize(n);
    for (size_t i = 0; i < n; ++i)
        for (auto& v : req) v[i] = scaled ? in.scaled_float() : in.raw_float();
    const SampleRequests r{req[0].data(),
                           req[1].data(),
                           req[2].data(),
                           req[3].data(),
                           req[4].data(),
                           req[5].data(),
                           n};

    const MipPyramid tex(img);
    const bool bad_options =
        !std::isfinite(opt.lod_bias) || !(opt.anisotropic >= 1.0f && opt.anisotropic <= 64.0f);
    float lo = INFINITY, hi = -INFINITY;
    bool finite_texels = true;
    for (float v : img.texels) {
        finite_texels = finite_texels && std::isfinite(v);
        lo = std::min(lo, v), hi = std::max(hi, v);
    }
    // Black wrap blends in zeros: 0 is in range whatever the texels' signs.
    if (opt.swrap == Wrap::Black || opt.twrap == Wrap::Black)
        lo = std::min(lo, 0.0f), hi = std::max(hi, 0.0f);
    const float range = hi - lo, scale = 1.0f + std::max(std::abs(lo), std::abs(hi));
    const float slack = (opt.filter == Filter::Bicubic ? 0.5f * range : 0.0f) + 1e-5f * scale;

    std::vector<float> ref;
    for (Isa isa : supported_isas()) {
        std::vector<float> out(size_t(nout) * n, 12345.0f);
        SampleConfig c = cfg;
        c.isa = isa;
        try {
            sample(tex, opt, r, nout, out.data(), c);
        } catch (const Error& e) {
            if (bad_options) return {};  // documented: bad options are an Error
            return std::string("sample threw on good options: ") + e.what();
        }
        if (bad_options) return "sample accepted bad options (lod_bias or anisotropic)";
        std::ostringstream why;
        for (size_t i = 0; i < n; ++i) {
            const bool no_position = !std::isfinite(req[0][i]) || !std::isfinite(req[1][i]);
            for (int ch = 0; ch < nout; ++ch) {
                const float v = out[size_t(ch) * n + i];
                why.str("");
                why << isa_name(isa) << " " << filter_name(opt.filter) << " request " << i
                    << " channel " << ch << " = " << v << ": ";
                if (no_position || ch >= nc) {
                    if (!same_bits(v, opt.fill)) return why.str() + "expected fill";
                    continue;
                }
                if (finite_texels && !(v >= lo - slack && v <= hi + slack))
                    return why.str() + "outside the texels' range or not finite";
                if (!ref.empty() && texel_mode != 2) {
                    const float b = ref[size_t(ch) * n + i];
                    // A footprint wider than the whole texture wraps around it: ewa then
                    // sums up to its axis caps' worth of texels (hundreds of thousands), in
                    // float in the kernels and in double in the reference.
                    float widest = 0.0f;
                    for (int k = 2; k < 6; ++k) widest = std::max(widest, std::abs(req[k][i]));
                    const bool wraps = !(widest <= 1.0f);
                    const float tol = opt.filter == Filter::EWA && wraps
                                          ? kEwaWrappedTolerance
                                          : test::kernel_tolerance(opt.filter);
                    const bool ok = std::isnan(b)
                                        ? std::isnan(v)
                                        : std::abs(double(v) - b) <= tol * scale * (1.0 + 1e-3);
                    if (!ok) {
                        why << "the scalar reference gives " << b;
                        return why.str();
                    }
                }
            }
        }
        if (isa == Isa::Scalar) ref = out;
        // With the derivatives: the same result bits, and derivative 0 without a position
        // and past the texture's channels.
        {
            std::vector<float> with(out.size()), ds(out.size(), 12345.0f), dt(ds);
            sample(tex, opt, r, nout, with.data(), ds.data(), dt.data(), c);
            for (size_t k = 0; k < out.size(); ++k)
                if (!same_bits(out[k], with[k])) {
                    std::ostringstream m;
                    m << "the derivatives changed a result on " << isa_name(isa) << ": "
                      << filter_name(opt.filter) << " request " << k % n << " channel " << k / n
                      << " = " << with[k] << " with them, " << out[k] << " without";
                    return m.str();
                }
            for (size_t i = 0; i < n; ++i) {
                const bool no_position = !std::isfinite(req[0][i]) || !std::isfinite(req[1][i]);
                for (int ch = 0; ch < nout; ++ch)
                    if ((no_position || ch >= nc) &&
                        (ds[size_t(ch) * n + i] != 0.0f || dt[size_t(ch) * n + i] != 0.0f))
                        return std::string(
                                   "a derivative is not 0 without a position or past "
                                   "the texture's channels on ") +
                               isa_name(isa);
            }
        }
        // The planner never changes a result: sorted and unsorted give the same bits.
        if (isa == supported_isas().back() && !opt.auto_filter) {
            std::vector<float> other(out.size());
            c.plan = cfg.plan == SampleConfig::Plan::Off ? SampleConfig::Plan::On
                                                         : SampleConfig::Plan::Off;
            sample(tex, opt, r, nout, other.data(), c);
            for (size_t k = 0; k < out.size(); ++k)
                if (!same_bits(out[k], other[k]))
                    return std::string("the plan changed a result on ") + isa_name(isa);
        }
    }
    // Stochastic filtering (no input bytes of its own: the draws and seed come from the
    // sizes): every ISA gives the reference's bits; with finite texels each result, a mean
    // of drawn texels (0 outside a black edge), lies in their range.
    if (opt.filter == Filter::Bicubic || opt.auto_filter) return {};
    StochasticOpt st;
    st.draws = 1 + int(n % 3);
    st.seed = uint64_t(w) * 131 + uint64_t(h);
    std::vector<float> sref;
    for (Isa isa : supported_isas()) {
        std::vector<float> out(size_t(nout) * n, 12345.0f);
        SampleConfig c = cfg;
        c.isa = isa;
        sample_stochastic(tex, opt, r, nout, out.data(), st, c);
        for (size_t i = 0; i < n; ++i) {
            const bool no_position = !std::isfinite(req[0][i]) || !std::isfinite(req[1][i]);
            for (int ch = 0; ch < nout; ++ch) {
                const float v = out[size_t(ch) * n + i];
                std::ostringstream why;
                why << "stochastic " << isa_name(isa) << " " << filter_name(opt.filter)
                    << " request " << i << " channel " << ch << " = " << v << ": ";
                if (no_position || ch >= nc) {
                    if (!same_bits(v, opt.fill)) return why.str() + "expected fill";
                    continue;
                }
                if (finite_texels && !(v >= lo - 1e-6f * scale && v <= hi + 1e-6f * scale))
                    return why.str() + "outside the texels' range or not finite";
                if (!sref.empty() && !same_bits(v, sref[size_t(ch) * n + i]))
                    return why.str() + "the scalar reference gives " +
                           std::to_string(sref[size_t(ch) * n + i]);
            }
        }
        if (isa == Isa::Scalar) sref = out;
    }
    return {};
}

}  // namespace batchtex::fuzz
