// batchtex report: the OpenImageIO 2.4 TextureSystem adapter (see oiio_texture.h).
#include "report/oiio_texture.h"

#include <algorithm>
#include <mutex>
#include <sstream>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imagecache.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>

// AddressSanitizer's build flag: GCC defines __SANITIZE_ADDRESS__, clang 14 only answers
// __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define BATCHTEX_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BATCHTEX_UNDER_ASAN 1
#endif
#endif
#ifndef BATCHTEX_UNDER_ASAN
#define BATCHTEX_UNDER_ASAN 0
#endif

namespace batchtex::bench {

namespace {

std::string trimmed(std::string e) {
    while (!e.empty() && (e.back() == '\n' || e.back() == ' ')) e.pop_back();
    return e.empty() ? "unknown error" : e;
}

OIIO::TextureOpt::Wrap oiio_wrap(Wrap w) {
    switch (w) {
        case Wrap::Black:
            return OIIO::TextureOpt::WrapBlack;
        case Wrap::Clamp:
            return OIIO::TextureOpt::WrapClamp;
        case Wrap::Periodic:
            return OIIO::TextureOpt::WrapPeriodic;
        case Wrap::Mirror:
            return OIIO::TextureOpt::WrapMirror;
    }
    throw Error("unknown wrap mode " + std::to_string(int(w)));
}

// The options a mode sets, uniform over a batch.
struct ModeOptions {
    OIIO::TextureOpt::MipMode mip;
    OIIO::TextureOpt::InterpMode interp;
    int anisotropic;
};

ModeOptions mode_options(OiioMode mode) {
    using T = OIIO::TextureOpt;
    switch (mode) {
        case OiioMode::ClosestNoMip:
            return {T::MipModeNoMIP, T::InterpClosest, 16};
        case OiioMode::BilinearNoMip:
            return {T::MipModeNoMIP, T::InterpBilinear, 16};
        case OiioMode::BilinearOneLevel:
            return {T::MipModeOneLevel, T::InterpBilinear, 16};
        case OiioMode::BicubicOneLevel:
            return {T::MipModeOneLevel, T::InterpBicubic, 16};
        case OiioMode::Trilinear:
            return {T::MipModeTrilinear, T::InterpBilinear, 16};
        case OiioMode::Aniso:
            return {T::MipModeAniso, T::InterpBilinear, 16};
        case OiioMode::OiioDefault: {
            const T d;  // OIIO's own defaults
            return {d.mipmode, d.interpmode, d.anisotropic};
        }
    }
    throw Error("unknown OIIO mode " + std::to_string(int(mode)));
}

void check_request(const SampleRequests& req, int nchannels, const float* result) {
    if (nchannels < 1) throw Error("nchannels must be >= 1, got " + std::to_string(nchannels));
    if (req.n && (!req.s || !req.t || !req.dsdx || !req.dtdx || !req.dsdy || !req.dtdy || !result))
        throw Error("null request or result array");
}

}  // namespace

const char* oiio_mode_name(OiioMode mode) noexcept {
    switch (mode) {
        case OiioMode::ClosestNoMip:
            return "closest_nomip";
        case OiioMode::BilinearNoMip:
            return "bilinear_nomip";
        case OiioMode::BilinearOneLevel:
            return "bilinear_onelevel";
        case OiioMode::BicubicOneLevel:
            return "bicubic_onelevel";
        case OiioMode::Trilinear:
            return "trilinear";
        case OiioMode::Aniso:
            return "aniso16";
        case OiioMode::OiioDefault:
            return "oiio_default";
    }
    return "?";
}

namespace {
// OIIO 2.4.7's TextureSystem::destroy deletes the implementation through the
// interface's sized delete (184 bytes allocated, 1 freed), which AddressSanitizer
// aborts on. Under ASan a system is closed and parked, still reachable, instead.
void release_texture_system(OIIO::TextureSystem* t) {
#if BATCHTEX_UNDER_ASAN
    t->invalidate_all(true);
    t->imagecache()->close_all();
    // Never destroyed, so LeakSanitizer's check at exit still finds them reachable.
    static std::mutex m;
    static auto* parked = new std::vector<OIIO::TextureSystem*>;
    std::lock_guard<std::mutex> lock(m);
    parked->push_back(t);
#else
    OIIO::TextureSystem::destroy(t);
#endif
}

// A private TextureSystem with one Perthread and the wraps that override the files'.
struct SystemState {
    OIIO::TextureSystem* ts = nullptr;
    OIIO::TextureSystem::Perthread* perthread = nullptr;
    OIIO::TextureOpt::Wrap swrap = OIIO::TextureOpt::WrapDefault;
    OIIO::TextureOpt::Wrap twrap = OIIO::TextureOpt::WrapDefault;

    SystemState() = default;
    SystemState(const SystemState&) = delete;
    SystemState& operator=(const SystemState&) = delete;
    ~SystemState() {
        if (perthread) ts->destroy_thread_info(perthread);
        if (ts) release_texture_system(ts);
    }
    [[noreturn]] void fail(const std::string& what) const {
        throw Error("OIIO TextureSystem: " + what + ": " + trimmed(ts ? ts->geterror() : ""));
    }
    // The per-point options of a mode, with the wraps.
    OIIO::TextureOpt options(OiioMode mode) const {
        const ModeOptions mo = mode_options(mode);
        OIIO::TextureOpt opt;
        opt.swrap = swrap;
        opt.twrap = twrap;
        opt.mipmode = mo.mip;
        opt.interpmode = mo.interp;
        opt.anisotropic = mo.anisotropic;
        opt.conservative_filter = true;  // OIIO's default, stated
        return opt;
    }
};
}  // namespace

struct OiioTexture::Impl : SystemState {
    OIIO::TextureSystem::TextureHandle* handle = nullptr;
};

OiioTexture::OiioTexture(const std::string& tx_file, Wrap swrap, Wrap twrap)
    : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.swrap = oiio_wrap(swrap);
    m.twrap = oiio_wrap(twrap);

    // The file's size over all its levels, in its own data format (the cache keeps tiles
    // in it), so the cache can hold the whole file and the timing never evicts.
    double bytes = 0;
    {
        auto in = OIIO::ImageInput::open(tx_file);
        if (!in) throw Error("cannot open texture '" + tx_file + "': " + trimmed(OIIO::geterror()));
        for (int l = 0; in->seek_subimage(0, l); ++l) {
            bytes += double(in->spec().image_bytes());
            nlevels_ = l + 1;
        }
        if (nlevels_ == 1) bytes *= 4.0 / 3.0;  // automip adds the levels
    }

    m.ts = OIIO::TextureSystem::create(/*shared=*/false);
    if (!m.ts) throw Error("cannot create an OIIO TextureSystem: " + trimmed(OIIO::geterror()));
    // Twice the file plus slack: tiles at the edge of a level are padded to full tiles.
    m.ts->attribute("max_memory_MB", float(std::max(256.0, 2.0 * bytes / (1 << 20) + 64.0)));
    m.ts->attribute("autotile", 64);  // only affects untiled files
    m.ts->attribute("automip", 1);    // only affects unmipped files
    m.ts->attribute("flip_t", 0);     // the default: t = 0 is the top scanline, as ours
    m.perthread = m.ts->create_thread_info();
    if (!m.perthread) m.fail("cannot create per-thread info");
    m.handle = m.ts->get_texture_handle(OIIO::ustring(tx_file), m.perthread);
    if (!m.handle || !m.ts->good(m.handle)) m.fail("cannot open '" + tx_file + "'");
    const OIIO::ImageSpec* spec = m.ts->imagespec(m.handle, m.perthread, 0);
    if (!spec) m.fail("no image spec for '" + tx_file + "'");
    nchannels_ = spec->nchannels;
    width_ = spec->width;
    height_ = spec->height;
}

OiioTexture::~OiioTexture() = default;

std::string OiioTexture::stats(int level) const {
    return impl_->ts->getstats(level);
}

void OiioTexture::sample(OiioMode mode, const SampleRequests& req, int nchannels, float* result,
                         float* dresultds, float* dresultdt) const {
    check_request(req, nchannels, result);
    if ((dresultds == nullptr) != (dresultdt == nullptr))
        throw Error("dresultds and dresultdt must both be given or both be null");
    const Impl& m = *impl_;
    OIIO::TextureOpt opt = m.options(mode);  // texture() takes it by non-const reference

    // OIIO skips its own copy when the result is 4 aligned floats.
    alignas(16) float small[3][4];
    std::vector<float> big(nchannels > 4 ? 3 * size_t(nchannels) : 0);
    float* r = nchannels > 4 ? big.data() : small[0];
    float* rs = nchannels > 4 ? r + nchannels : small[1];
    float* rt = nchannels > 4 ? r + 2 * nchannels : small[2];
    const size_t n = req.n;
    bool ok = true;
    for (size_t i = 0; i < n; ++i) {
        ok &= m.ts->texture(m.handle, m.perthread, opt, req.s[i], req.t[i], req.dsdx[i],
                            req.dtdx[i], req.dsdy[i], req.dtdy[i], nchannels, r,
                            dresultds ? rs : nullptr, dresultds ? rt : nullptr);
        for (int c = 0; c < nchannels; ++c) result[size_t(c) * n + i] = r[c];
        if (dresultds)
            for (int c = 0; c < nchannels; ++c) {
                dresultds[size_t(c) * n + i] = rs[c];
                dresultdt[size_t(c) * n + i] = rt[c];
            }
    }
    if (!ok) m.fail("texture() failed");
}

void OiioTexture::sample_batched(OiioMode mode, const SampleRequests& req, int nchannels,
                                 float* result) const {
    check_request(req, nchannels, result);
    const Impl& m = *impl_;
    constexpr int W = OIIO::Tex::BatchWidth;
    const ModeOptions mo = mode_options(mode);
    OIIO::TextureOptBatch opt;
    // 2.4's constructor initialises only rnd: the per-lane arrays hold garbage otherwise.
    std::fill_n(opt.sblur, W, 0.0f);
    std::fill_n(opt.tblur, W, 0.0f);
    std::fill_n(opt.rblur, W, 0.0f);
    std::fill_n(opt.swidth, W, 1.0f);
    std::fill_n(opt.twidth, W, 1.0f);
    std::fill_n(opt.rwidth, W, 1.0f);
    opt.swrap = OIIO::Tex::Wrap(m.swrap);
    opt.twrap = OIIO::Tex::Wrap(m.twrap);
    opt.mipmode = OIIO::Tex::MipMode(mo.mip);
    opt.interpmode = OIIO::Tex::InterpMode(mo.interp);
    opt.anisotropic = mo.anisotropic;
    opt.conservative_filter = 1;

    alignas(64) float in[6][W];
    alignas(64) float out[4 * W];
    const float* src[6] = {req.s, req.t, req.dsdx, req.dtdx, req.dsdy, req.dtdy};
    const size_t n = req.n;
    bool ok = true;
    // 2.4's batched call gathers each lane's channels in a float[4]: more than 4 channels
    // would overrun it, so they go in groups of 4 (firstchannel).
    for (int c0 = 0; c0 < nchannels; c0 += 4) {
        const int nc = std::min(4, nchannels - c0);
        opt.firstchannel = c0;
        for (size_t i0 = 0; i0 < n; i0 += W) {
            const int lanes = int(std::min<size_t>(W, n - i0));
            for (int a = 0; a < 6; ++a) {
                std::copy_n(src[a] + i0, lanes, in[a]);
                std::fill(in[a] + lanes, in[a] + W, 0.0f);
            }
            const OIIO::Tex::RunMask mask =
                lanes == W ? OIIO::Tex::RunMaskOn : (OIIO::Tex::RunMask(1) << lanes) - 1;
            ok &= m.ts->texture(m.handle, m.perthread, opt, mask, in[0], in[1], in[2], in[3], in[4],
                                in[5], nc, out);
            for (int c = 0; c < nc; ++c)
                std::copy_n(out + c * W, lanes, result + size_t(c0 + c) * n + i0);
        }
    }
    if (!ok) m.fail("batched texture() failed");
}

struct OiioTextureSet::Impl : SystemState {
    std::vector<OIIO::TextureSystem::TextureHandle*> handles;
};

OiioTextureSet::OiioTextureSet(const std::vector<std::string>& tx_files, double max_memory_MB,
                               int max_open_files, Wrap swrap, Wrap twrap)
    : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.swrap = oiio_wrap(swrap);
    m.twrap = oiio_wrap(twrap);
    m.ts = OIIO::TextureSystem::create(/*shared=*/false);
    if (!m.ts) throw Error("cannot create an OIIO TextureSystem: " + trimmed(OIIO::geterror()));
    m.ts->attribute("max_memory_MB", float(max_memory_MB));
    m.ts->attribute("max_open_files", max_open_files);
    m.ts->attribute("autotile", 64);
    m.ts->attribute("automip", 1);
    m.ts->attribute("flip_t", 0);
    m.perthread = m.ts->create_thread_info();
    if (!m.perthread) m.fail("cannot create per-thread info");
    for (const std::string& f : tx_files) {
        OIIO::TextureSystem::TextureHandle* h =
            m.ts->get_texture_handle(OIIO::ustring(f), m.perthread);
        if (!h) m.fail("cannot open '" + f + "'");
        m.handles.push_back(h);
    }
}

OiioTextureSet::~OiioTextureSet() = default;

void OiioTextureSet::sample(OiioMode mode, const SampleRequests& req, const uint32_t* handles,
                            int nchannels, float* result) const {
    check_request(req, nchannels, result);
    const Impl& m = *impl_;
    OIIO::TextureOpt opt = m.options(mode);  // texture() takes it by non-const reference
    alignas(16) float small[4];
    std::vector<float> big(nchannels > 4 ? size_t(nchannels) : 0);
    float* r = nchannels > 4 ? big.data() : small;
    const size_t n = req.n;
    bool ok = true;
    for (size_t i = 0; i < n; ++i) {
        if (handles[i] >= m.handles.size()) throw Error("OiioTextureSet: handle out of range");
        ok &= m.ts->texture(m.handles[handles[i]], m.perthread, opt, req.s[i], req.t[i],
                            req.dsdx[i], req.dtdx[i], req.dsdy[i], req.dtdy[i], nchannels, r);
        for (int c = 0; c < nchannels; ++c) result[size_t(c) * n + i] = r[c];
    }
    if (!ok) m.fail("texture() failed");
}

OiioTextureSet::Stats OiioTextureSet::stats() const {
    Stats s;
    OIIO::ImageCache* ic = impl_->ts->imagecache();
    int tiles = 0;  // an int in 2.4
    ic->getattribute("stat:tiles_created", OIIO::TypeDesc::INT, &tiles);
    s.tiles_read = tiles;
    ic->getattribute("stat:bytes_read", OIIO::TypeDesc::INT64, &s.bytes_read);
    ic->getattribute("stat:cache_memory_used", OIIO::TypeDesc::INT64, &s.cache_memory);
    return s;
}

std::string OiioTextureSet::stats_report(int level) const {
    return impl_->ts->getstats(level);
}

void write_tx(const Image& img, const std::string& path, Wrap swrap, Wrap twrap, bool eight_bit) {
    const auto fail = [&](const std::string& why) {
        throw Error("cannot write texture '" + path + "': " + why);
    };
    if (img.width < 1 || img.height < 1 || img.nchannels < 1)
        fail("empty image (" + std::to_string(img.width) + "x" + std::to_string(img.height) + ", " +
             std::to_string(img.nchannels) + " channels)");
    if (img.texels.size() != size_t(img.width) * img.height * img.nchannels)
        fail("texel array size does not match the image size");

    OIIO::ImageSpec spec(img.width, img.height, img.nchannels, OIIO::TypeDesc::FLOAT);
    if (eight_bit) spec.attribute("oiio:ColorSpace", "sRGB");
    OIIO::ImageBuf buf(spec, OIIO::InitializePixels::No);
    if (!buf.set_pixels(buf.roi(), OIIO::TypeDesc::FLOAT, img.texels.data()))
        fail(trimmed(buf.geterror()));

    // maketx's defaults, stated so a change of OIIO's defaults cannot skew the comparison.
    OIIO::ImageSpec config;
    config.format = eight_bit ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT;
    config.tile_width = 64;
    config.tile_height = 64;
    config.tile_depth = 1;
    config.attribute("compression", "zip");
    config.attribute("wrapmodes", std::string(wrap_name(swrap)) + "," + wrap_name(twrap));
    config.attribute("maketx:filtername", "box");
    config.attribute("maketx:resize", 0);
    config.attribute("maketx:nomipmap", 0);
    config.attribute("maketx:forcefloat", eight_bit ? 0 : 1);
    config.attribute("maketx:allow_pixel_shift", 0);
    std::ostringstream log;
    if (!OIIO::ImageBufAlgo::make_texture(OIIO::ImageBufAlgo::MakeTxTexture, buf, path, config,
                                          &log)) {
        std::string e = OIIO::geterror();
        if (e.empty()) e = log.str();
        fail(trimmed(e));
    }
}

}  // namespace batchtex::bench
