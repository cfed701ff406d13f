// EnvMap: construction, filtered lookup by direction, layout conversion, power.
#include "batchtex/envmap.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

#include "base/isa_check.h"
#include "base/parallel.h"
#include "env/env_footprint.h"
#include "env/env_parallel.h"
#include "kernels/kernels.h"
#include "kernels/texture_args.h"
#include "reference/reference.h"

namespace batchtex {

// The padded cube faces of lookup(), built once on first use; and for bilinear and
// trilinear lookups the six back to back in one buffer (face f's values f * values() on),
// sampled in one layered call instead of grouped by face, built on first such lookup.
struct EnvMap::Padded {
    std::once_flag once;
    std::vector<MipPyramid> faces;
    std::once_flag stack_once;
    std::vector<float> stack;
};

EnvMap EnvMap::from_latlong(const Image& img) {
    if (img.width < 1 || img.height < 1 || img.nchannels < 1)
        throw Error("lat-long environment map: empty image");
    EnvMap m;
    m.layout_ = EnvLayout::LatLong;
    m.faces_.emplace_back(img);
    m.padded_ = std::make_shared<Padded>();
    return m;
}

EnvMap EnvMap::from_cube(const std::array<Image, 6>& faces) {
    static const char* kFace[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
    const int n = faces[0].width, nc = faces[0].nchannels;
    for (int f = 0; f < 6; ++f) {
        const Image& im = faces[f];
        if (im.width < 1 || im.width != im.height)
            throw Error(std::string("cube map face ") + kFace[f] + " is " +
                        std::to_string(im.width) + "x" + std::to_string(im.height) +
                        ": faces must be square and not empty");
        if (im.width != n || im.nchannels != nc)
            throw Error(std::string("cube map face ") + kFace[f] + " is " +
                        std::to_string(im.width) + "x" + std::to_string(im.height) + " with " +
                        std::to_string(im.nchannels) + " channels; face +x is " +
                        std::to_string(n) + "x" + std::to_string(n) + " with " +
                        std::to_string(nc));
    }
    EnvMap m;
    m.layout_ = EnvLayout::Cube;
    for (const Image& im : faces) m.faces_.emplace_back(im);
    m.padded_ = std::make_shared<Padded>();
    return m;
}

const char* env_layout_name(EnvLayout l) noexcept {
    return l == EnvLayout::Cube ? "cube" : "latlong";
}

int EnvMap::cube_border() const noexcept {
    return layout_ == EnvLayout::Cube ? std::max(2, (width() + 7) / 8) : 0;
}

namespace {

// Bilinear on level 0 of one face at face coordinates (s, t), clamped to the face.
void face_bilinear(const ImageView& im, double s, double t, float* out) {
    const int n = im.width, nc = im.nchannels;
    const double x = std::clamp(s * n - 0.5, 0.0, double(n - 1));
    const double y = std::clamp(t * n - 0.5, 0.0, double(n - 1));
    const int x0 = std::min(int(x), n - 1), y0 = std::min(int(y), n - 1);
    const int x1 = std::min(x0 + 1, n - 1), y1 = std::min(y0 + 1, n - 1);
    const double fx = x - x0, fy = y - y0;
    for (int c = 0; c < nc; ++c) {
        const double a = im.texel(x0, y0)[c] * (1 - fx) + im.texel(x1, y0)[c] * fx;
        const double b = im.texel(x0, y1)[c] * (1 - fx) + im.texel(x1, y1)[c] * fx;
        out[c] = float(a * (1 - fy) + b * fy);
    }
}

// The six padded faces back to back as one texture of the kernels: the first face's levels,
// face f's values f * layer_values values on.
struct LayerStack {
    const MipPyramid* first = nullptr;
    const void* data = nullptr;
    size_t layer_values = 0;
};

// Whether a layered call runs these options: bilinear or trilinear without auto_filter
// (which routes through the planner), on a SIMD ISA with kernels for the faces' format,
// the stack's offsets within the kernels' 31 bits.
bool layered_supported(const LayerStack& st, const TextureOpt& opt, Isa isa) {
    if (opt.filter != Filter::Bilinear && opt.filter != Filter::Trilinear) return false;
    if (opt.auto_filter || st.first->nlevels() > detail::kMaxLevels) return false;
    if (6 * st.layer_values >= (size_t(1) << 31)) return false;
    return isa != Isa::Scalar && detail::texture_kernels_for(isa, st.first->format()) != nullptr;
}

// sample() of req with request i on face layer[i] of the stack, in one pass (channel c of
// request i to result[c * stride + i]): the kernels
// move every level base of a request by its layer, so each result is the bits sample() on
// that face gives it.
void sample_layered(const LayerStack& st, const TextureOpt& opt, const SampleRequests& req,
                    const int32_t* layer, int nchannels, float* result, size_t stride,
                    const SampleConfig& config, Isa isa) {
    detail::KernelArgs a;
    detail::set_texture_args(a, *st.first);
    detail::set_option_args(a, opt, reference::max_anisotropy(opt));
    a.data = st.data;
    a.layer = layer;
    a.layer_values = int32_t(st.layer_values);
    a.hw_gather = config.hw_gather;
    a.nchannels_out = nchannels;
    detail::set_request_args(a, req, result, stride);
    const detail::KernelTable* table = detail::texture_kernels_for(isa, st.first->format());
    // (Chunks of 4096: a lookup's chunk of 8192 still spreads over two threads.)
    base::parallel_chunks(req.n, 4096, config.threads, [&](size_t b, size_t e) {
        const detail::RequestRange r{b, e};
        table->run[int(opt.filter)](a, &r, 1);
    });
}

// Scratch of lookup_layered_chunk, kept across a lookup's chunks.
struct LayeredScratch {
    std::vector<int32_t> layer, sec_layer, sec_at;
    std::vector<float> sec_c, sec_res;
};

// One chunk of m requests of a layered cube lookup. Slot 0 of every request (its primary
// face) through one sample_layered call in request order, then the blended slots `sec`
// (k m + i, k = 1, 2) through another. A request without slots (an invalid direction) gets
// the fill; a blended one the sum of its slots' weighted results in face order from 0, and
// an unblended one its primary's result (weight 1): what the grouped path adds up.
void lookup_layered_chunk(const LayerStack& stack, const TextureOpt& opt,
                          const detail::CubeSlots& slots, size_t m, const std::vector<size_t>& sec,
                          int nchannels, float* result, size_t stride, const SampleConfig& config,
                          Isa isa, LayeredScratch& sc) {
    constexpr int kNone = detail::EnvKernels::kNoFace;
    const int32_t* face = slots.face;
    sc.layer.resize(m);
    // Invalid requests' slot 0 holds a stand-in face: NaN s instead, which the kernels answer
    // with the fill on every channel. (Branch-free: the loop vectorises.)
    float* const* c = slots.c;
    for (size_t i = 0; i < m; ++i) {
        const bool none = face[i] == kNone;
        sc.layer[i] = none ? 0 : face[i];
        c[0][i] = none ? NAN : c[0][i];
        c[1][i] = none ? NAN : c[1][i];
        for (int q = 2; q < 6; ++q) c[q][i] = none ? 0.0f : c[q][i];
    }
    sample_layered(stack, opt, {c[0], c[1], c[2], c[3], c[4], c[5], m}, sc.layer.data(), nchannels,
                   result, stride, config, isa);
    // A channel past the map's holds the fill; the grouped path adds it to 0 (a fill of -0
    // becomes +0 there, so here too).
    for (int ch = stack.first->nchannels(); ch < nchannels; ++ch)
        for (size_t i = 0; i < m; ++i)
            if (face[i] != kNone) result[size_t(ch) * stride + i] += 0.0f;
    const size_t ns = sec.size();
    if (ns == 0) return;
    sc.sec_layer.resize(ns);
    sc.sec_c.resize(6 * ns);
    sc.sec_res.resize(size_t(nchannels) * ns);
    sc.sec_at.assign(2 * m, -1);
    for (size_t e = 0; e < ns; ++e) {
        const size_t j = sec[e];
        sc.sec_layer[e] = face[j];
        for (int q = 0; q < 6; ++q) sc.sec_c[q * ns + e] = c[q][j];
        sc.sec_at[j - m] = int32_t(e);  // slot 1 of request i at i, slot 2 at m + i
    }
    const float* sc6 = sc.sec_c.data();
    sample_layered(stack, opt,
                   {sc6, sc6 + ns, sc6 + 2 * ns, sc6 + 3 * ns, sc6 + 4 * ns, sc6 + 5 * ns, ns},
                   sc.sec_layer.data(), nchannels, sc.sec_res.data(), ns, config, isa);
    for (size_t e = 0; e < ns; ++e) {
        const size_t j = sec[e], i = j < 2 * m ? j - m : j - 2 * m;
        // Each blended request once: at its slot-1 entry, or at its slot 2 without a slot 1.
        if (j >= 2 * m && sc.sec_at[i] >= 0) continue;
        struct Term {
            int face;
            float w;
            const float* r;  // channel 0 of its result; channel ch at r[ch * rs]
            size_t rs;
        } t[3];
        int nt = 0;
        t[nt++] = {face[i], slots.w[i], result + i, stride};  // read before written below
        for (int k = 0; k < 2; ++k)
            if (const int32_t at = sc.sec_at[size_t(k) * m + i]; at >= 0)
                t[nt++] = {face[(k + 1) * m + i], slots.w[(k + 1) * m + i], sc.sec_res.data() + at,
                           ns};
        for (int q = 1; q < nt; ++q)  // into face order (at most three)
            for (int p = q; p > 0 && t[p].face < t[p - 1].face; --p) std::swap(t[p], t[p - 1]);
        for (int ch = 0; ch < nchannels; ++ch) {
            float acc = 0.0f;
            for (int q = 0; q < nt; ++q) acc += t[q].w * t[q].r[size_t(ch) * t[q].rs];
            result[size_t(ch) * stride + i] = acc;
        }
    }
}

}  // namespace

const MipPyramid& EnvMap::padded_face(int f) const {
    if (!padded_ || f < 0 || f >= nfaces())
        throw Error("EnvMap::padded_face: no face " + std::to_string(f) + " in this map");
    std::call_once(padded_->once, [this] {
        if (layout_ != EnvLayout::Cube) return;
        const int n = width(), nc = nchannels(), b = cube_border(), p = n + 2 * b;
        for (int f2 = 0; f2 < 6; ++f2) {
            const ImageView src = faces_[f2].level(0);
            Image img(p, p, nc);
            for (int j = 0; j < p; ++j)
                for (int i = 0; i < p; ++i) {
                    const int fi = i - b, fj = j - b;
                    if (fi >= 0 && fi < n && fj >= 0 && fj < n) {
                        std::copy_n(src.texel(fi, fj), nc, img.texel(i, j));
                        continue;
                    }
                    // The face's plane extended past its edge: the direction through this
                    // texel centre, looked up on the face it really lands on.
                    double d[3], s, t;
                    cube_to_direction(f2, (fi + 0.5) / n, (fj + 0.5) / n, d);
                    const int g = direction_to_cube(d[0], d[1], d[2], s, t);
                    face_bilinear(faces_[g].level(0), s, t, img.texel(i, j));
                }
            padded_->faces.emplace_back(img);
        }
    });
    return layout_ == EnvLayout::Cube ? padded_->faces[f] : faces_[f];
}

void EnvMap::lookup(const TextureOpt& opt_in, const EnvRequests& req, int nchannels, float* result,
                    const SampleConfig& config) const {
    if (faces_.empty()) throw Error("EnvMap::lookup: empty environment map");
    if (req.n == 0) return;
    if (!req.dir[0] || !req.dir[1] || !req.dir[2])
        throw Error("EnvMap::lookup: direction arrays missing");
    const size_t n = req.n;
    TextureOpt opt = opt_in;
    // The mapping runs on the ISA sample() then filters with (one dispatch per call): the
    // kernels' float mapping, or the scalar reference (env_footprint.h) on Scalar.
    const Isa isa = base::checked_isa(config.isa, "EnvMap::lookup: ");
    const detail::EnvKernels* kern = detail::env_kernels_for(isa);
    auto fetch = [&](size_t i, double d[3], double dx[3], double dy[3]) {
        for (int k = 0; k < 3; ++k) {
            d[k] = req.dir[k][i];
            dx[k] = req.ddx[k] ? req.ddx[k][i] : 0.0;
            dy[k] = req.ddy[k] ? req.ddy[k][i] : 0.0;
        }
        return valid_direction(d[0], d[1], d[2]);
    };
    // Both layouts run in chunks of kLookupChunk requests, so that the coordinates the
    // mapping writes are still in cache when sample() reads them (a lookup is otherwise
    // bound by memory traffic; requests are independent: chunking changes no result).
    constexpr size_t kLookupChunk = 8192;
    const size_t cn = std::min(n, kLookupChunk);
    auto chunk_requests = [&](size_t c0, size_t m) {
        EnvRequests rq;
        for (int k = 0; k < 3; ++k) {
            rq.dir[k] = req.dir[k] + c0;
            rq.ddx[k] = req.ddx[k] ? req.ddx[k] + c0 : nullptr;
            rq.ddy[k] = req.ddy[k] ? req.ddy[k] + c0 : nullptr;
        }
        rq.n = m;
        return rq;
    };
    if (layout_ == EnvLayout::LatLong) {
        opt.swrap = Wrap::Periodic;
        opt.twrap = Wrap::Clamp;
        const bool iso = opt.filter != Filter::Aniso && opt.filter != Filter::EWA;
        // Uninitialised: every entry is written before sample() reads it.
        std::unique_ptr<float[]> q(new float[6 * cn]);
        std::unique_ptr<float[]> part(new float[n > cn ? size_t(nchannels) * cn : 1]);
        for (size_t c0 = 0; c0 < n; c0 += cn) {
            const size_t m = std::min(cn, n - c0);
            const EnvRequests rq = chunk_requests(c0, m);
            float* const coords[6] = {q.get(),         q.get() + m,     q.get() + 2 * m,
                                      q.get() + 3 * m, q.get() + 4 * m, q.get() + 5 * m};
            env::parallel_chunks(m, config, [&](size_t b, size_t e) {
                if (kern) return kern->latlong_coords(rq, iso, coords, b, e);
                for (size_t i = b; i < e; ++i) {
                    double d[3], dx[3], dy[3];
                    // NaN s: sample() gives the fill.
                    const env::MapCoord c = fetch(c0 + i, d, dx, dy)
                                                ? env::latlong_footprint(d, dx, dy, iso)
                                                : env::MapCoord{NAN, NAN, 0, 0, 0, 0};
                    const double v[6] = {c.s, c.t, c.dsdx, c.dtdx, c.dsdy, c.dtdy};
                    for (int k = 0; k < 6; ++k) coords[k][i] = float(v[k]);
                }
            });
            const SampleRequests r{coords[0], coords[1], coords[2], coords[3],
                                   coords[4], coords[5], m};
            sample(faces_[0], opt, r, nchannels, n > cn ? part.get() : result, config);
            if (n > cn)
                for (int ch = 0; ch < nchannels; ++ch)
                    std::copy_n(part.get() + ch * m, m, result + ch * n + c0);
        }
        return;
    }
    // Cube: each request becomes up to three weighted face lookups (cube_blend_faces:
    // one away from edges), grouped by face, each group through its padded face, and the
    // weighted results summed in face order (deterministic), chunk by chunk.
    opt.swrap = opt.twrap = Wrap::Clamp;
    const int fn = width(), b = cube_border();
    const double scale = double(fn) / (fn + 2 * b), off = double(b) / (fn + 2 * b);
    constexpr int kNone = detail::EnvKernels::kNoFace;
    // (Uninitialised: the kernels write every face and the used slots' values; the scalar
    // path marks every slot first.)
    std::unique_ptr<int32_t[]> slot_face(new int32_t[3 * cn]);
    std::unique_ptr<float[]> slot_w(new float[3 * cn]), sq(new float[6 * 3 * cn]);
    std::vector<size_t> secondary;
    std::vector<float> tmp;
    // Bilinear and trilinear on the kernels: the primary slots in one layered call on the
    // stacked faces, in request order, and the few blended slots in another (no grouping
    // by face, no scatter of the primaries). The other filters group by face.
    LayerStack stack{&padded_face(0), nullptr, padded_face(0).values()};
    const bool layered = kern && layered_supported(stack, opt, isa);
    // The checks of sample() on every path, also for a batch of invalid directions only (on
    // an empty batch it runs nothing else).
    sample(*stack.first, opt, SampleRequests{}, nchannels, nullptr, config);
    if (layered) {
        std::call_once(padded_->stack_once, [&] {
            const size_t v = stack.layer_values;
            padded_->stack.resize(6 * v);
            for (int f = 0; f < 6; ++f)
                std::copy_n(padded_face(f).data(), v, padded_->stack.data() + f * v);
        });
        stack.data = padded_->stack.data();
    }
    // The grouped path's face order, footprints in that order and scatter targets.
    const size_t gn = layered ? 0 : 3 * cn;
    std::unique_ptr<float[]> cq(new float[6 * gn]);
    std::vector<size_t> order(gn);
    std::unique_ptr<uint32_t[]> dst(new uint32_t[gn]);
    std::unique_ptr<float[]> dst_w(new float[gn]);
    LayeredScratch layered_scratch;
    for (size_t c0 = 0; c0 < n; c0 += cn) {
        const size_t m = std::min(cn, n - c0);
        const EnvRequests rq = chunk_requests(c0, m);
        // Pass 1: each request's faces, normalised weights and footprints on the padded
        // faces (3 slots per request, slot k of request i at k m + i).
        if (!kern) std::fill_n(slot_face.get(), 3 * m, kNone);
        detail::CubeSlots slots{slot_face.get(), slot_w.get(), {}, m};
        for (int c = 0; c < 6; ++c) slots.c[c] = sq.get() + c * 3 * m;
        env::parallel_chunks(m, config, [&](size_t b0, size_t e) {
            if (kern) return kern->cube_slots(rq, float(scale), float(off), slots, b0, e);
            for (size_t i = b0; i < e; ++i) {
                double d[3], dx[3], dy[3];
                if (!fetch(c0 + i, d, dx, dy)) continue;
                int faces[3];
                double w[3];
                const int count = env::cube_blend_faces(d, dx, dy, faces, w);
                const double sum = w[0] + (count > 1 ? w[1] : 0) + (count > 2 ? w[2] : 0);
                for (int k = 0; k < count; ++k) {
                    const size_t slot = size_t(k) * m + i;
                    slot_face[slot] = faces[k];
                    slot_w[slot] = count == 1 ? 1.0f : float(w[k] / sum);
                    env::MapCoord c;
                    env::cube_footprint_on(faces[k], d, dx, dy, c);
                    const double v[6] = {c.s * scale + off, c.t * scale + off, c.dsdx * scale,
                                         c.dtdx * scale,    c.dsdy * scale,    c.dtdy * scale};
                    for (int c2 = 0; c2 < 6; ++c2) slots.c[c2][slot] = float(v[c2]);
                }
            }
        });
        // The slots in use: every valid request's primary (slot 0), and the few blended
        // ones of slots 1 and 2 (found eight at a time: most groups hold none).
        std::vector<size_t>& sec = secondary;
        sec.clear();
        for (size_t k = m; k < 3 * m; k += 8) {
            const size_t e = std::min(k + 8, 3 * m);
            // (Eight at once in one branch-free test: the loop vectorises.)
            uint32_t used = 0;
            if (e == k + 8)
                for (size_t j = 0; j < 8; ++j) used |= uint32_t(slot_face[k + j] ^ kNone);
            else
                for (size_t j = k; j < e; ++j) used |= uint32_t(slot_face[j] ^ kNone);
            if (used)
                for (size_t j = k; j < e; ++j)
                    if (slot_face[j] != kNone) sec.push_back(j);
        }
        if (layered) {
            lookup_layered_chunk(stack, opt, slots, m, sec, nchannels, result + c0, n, config, isa,
                                 layered_scratch);
            continue;
        }
        // Face counts in four interleaved histograms (one counter's chain of increments was
        // the loop's bound).
        size_t hist[4][7] = {};
        for (size_t k = 0; k < m; ++k) ++hist[k & 3][slot_face[k]];
        for (size_t k : sec) ++hist[0][slot_face[k]];
        std::array<size_t, 7> start{};
        for (int f = 0; f < 7; ++f) start[f] = hist[0][f] + hist[1][f] + hist[2][f] + hist[3][f];
        const size_t nslots = m + sec.size() - start[kNone];
        size_t acc = 0;
        for (int f = 0; f < 7; ++f) {
            const size_t c = start[f];
            start[f] = acc;
            acc += c;
        }
        // Within a face, the primaries of the four histograms' streams (k mod 4) one after
        // the other, then the blended slots: four independent chains of positions (any
        // fixed order will do).
        size_t pos[4][7];
        for (int f = 0; f < 7; ++f) {
            size_t p = start[f];
            for (int h = 0; h < 4; ++h) pos[h][f] = p, p += hist[h][f];
        }
        for (size_t k = 0; k < m; ++k)
            if (slot_face[k] != kNone) order[pos[k & 3][slot_face[k]]++] = k;
        for (size_t k : sec) order[pos[0][slot_face[k]]++] = k;
        // Pass 2: the footprints in face order, and where each slot's result goes (its
        // request in the chunk) with its weight.
        float* cs = cq.get();
        for (size_t k = 0; k < nslots; ++k) {
            const size_t o = order[k];
            for (int c = 0; c < 6; ++c) cs[c * nslots + k] = slots.c[c][o];
            dst[k] = uint32_t(o < m ? o : o < 2 * m ? o - m : o - 2 * m);
            dst_w[k] = slot_w[o];
        }
        for (int ch = 0; ch < nchannels; ++ch) {
            float* res = result + ch * n + c0;
            for (size_t i = 0; i < m; ++i) res[i] = slot_face[i] != kNone ? 0.0f : opt.fill;
        }
        for (int f = 0; f < 6; ++f) {
            const size_t b0 = start[f], fm = start[f + 1] - b0;
            if (fm == 0) continue;
            tmp.resize(size_t(nchannels) * fm);
            const SampleRequests r{cs + b0,
                                   cs + nslots + b0,
                                   cs + 2 * nslots + b0,
                                   cs + 3 * nslots + b0,
                                   cs + 4 * nslots + b0,
                                   cs + 5 * nslots + b0,
                                   fm};
            sample(padded_face(f), opt, r, nchannels, tmp.data(), config);
            const uint32_t* to = dst.get() + b0;
            const float* w = dst_w.get() + b0;
            for (int ch = 0; ch < nchannels; ++ch) {
                float* res = result + ch * n + c0;
                const float* from = tmp.data() + ch * fm;
                for (size_t k = 0; k < fm; ++k) res[to[k]] += w[k] * from[k];  // w = 1 alone
            }
        }
    }
}

namespace {

// The result of a batch turned back into an interleaved image.

void to_interleaved(const std::vector<float>& planar, size_t offset, size_t n, int nc, Image& img) {
    for (size_t i = 0; i < size_t(img.width) * img.height; ++i)
        for (int c = 0; c < nc; ++c) img.texels[i * nc + c] = planar[c * n + offset + i];
}

}  // namespace

EnvMap EnvMap::to_cube(int n, const TextureOpt& opt, const SampleConfig& config) const {
    if (n < 1) throw Error("cube face size must be >= 1, got " + std::to_string(n));
    const size_t per = size_t(n) * n;
    EnvRequestArrays batch(6 * per);
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                // cube_to_direction is linear in (s, t): a texel step is an exact difference.
                double d[3], d1[3], d2[3], dx[3], dy[3];
                const double s = (i + 0.5) / n, t = (j + 0.5) / n;
                cube_to_direction(f, s, t, d);
                cube_to_direction(f, s + 1.0 / n, t, d1);
                cube_to_direction(f, s, t + 1.0 / n, d2);
                for (int k = 0; k < 3; ++k) {
                    dx[k] = d1[k] - d[k];
                    dy[k] = d2[k] - d[k];
                }
                batch.set(f * per + size_t(j) * n + i, d, dx, dy);
            }
    const int nc = nchannels();
    std::vector<float> out(size_t(nc) * 6 * per);
    lookup(opt, batch.view(), nc, out.data(), config);
    std::array<Image, 6> faces;
    for (int f = 0; f < 6; ++f) {
        faces[f] = Image(n, n, nc);
        to_interleaved(out, f * per, 6 * per, nc, faces[f]);
    }
    return from_cube(faces);
}

EnvMap EnvMap::to_latlong(int w, int h, const TextureOpt& opt, const SampleConfig& config) const {
    if (w < 1 || h < 1)
        throw Error("lat-long size must be at least 1x1, got " + std::to_string(w) + "x" +
                    std::to_string(h));
    const size_t npix = size_t(w) * h;
    EnvRequestArrays batch(npix);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            // d = (sin th sin ph, cos th, -sin th cos ph), th = pi t, ph = 2 pi s: the
            // exact derivatives times one texel (1/w in s, 1/h in t).
            const double s = (i + 0.5) / w, t = (j + 0.5) / h;
            const double th = kPi * t, ph = 2 * kPi * s;
            const double st = std::sin(th), ct = std::cos(th), sp = std::sin(ph), cp = std::cos(ph);
            const double d[3] = {st * sp, ct, -st * cp};
            const double ks = 2 * kPi / w, kt = kPi / h;
            const double dx[3] = {st * cp * ks, 0, st * sp * ks};
            const double dy[3] = {ct * sp * kt, -st * kt, -ct * cp * kt};
            batch.set(size_t(j) * w + i, d, dx, dy);
        }
    const int nc = nchannels();
    std::vector<float> out(size_t(nc) * npix);
    lookup(opt, batch.view(), nc, out.data(), config);
    Image img(w, h, nc);
    to_interleaved(out, 0, npix, nc, img);
    return from_latlong(img);
}

double EnvMap::power(int c) const {
    double sum = 0;
    if (faces_.empty() || c < 0 || c >= nchannels()) return 0;
    for (int f = 0; f < nfaces(); ++f) {
        const ImageView im = faces_[f].level(0);
        for (int j = 0; j < im.height; ++j)
            for (int i = 0; i < im.width; ++i) {
                const double omega = layout_ == EnvLayout::Cube
                                         ? cube_texel_solid_angle(i, j, im.width)
                                         : latlong_pixel_solid_angle(j, im.width, im.height);
                sum += double(im.texel(i, j)[c]) * omega;
            }
    }
    return sum;
}

}  // namespace batchtex
