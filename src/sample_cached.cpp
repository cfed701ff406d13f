// The out-of-core path (sample_cached.h).
#include "sample_cached.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "base/parallel.h"
#include "image/cached_texture.h"
#include "plan/batch_order.h"
#include "sample_range.h"
#include "tile_footprint.h"

namespace batchtex::detail {

namespace {

// Requests whose tiles one task computes (the footprint decisions cost ~100 ns a request).
constexpr size_t kTileChunk = 16384;
// Requests one task gathers or scatters (a few ns a request).
constexpr size_t kCopyChunk = 16384;

// Each request's tiles, flat: request i's are tiles[begin[i] .. begin[i + 1]).
struct RequestTiles {
    std::vector<uint64_t> key;
    std::vector<size_t> begin;
    std::vector<uint32_t> tiles;
};

void compute_tiles(const MipPyramid& view, const TiledLevels& levels, const TextureOpt& opt,
                   const SampleRequests& req, int threads, RequestTiles& rt) {
    const size_t n = req.n;
    rt.key.resize(n);
    rt.begin.resize(n + 1);
    const size_t nchunks = (n + kTileChunk - 1) / kTileChunk;
    std::vector<std::vector<uint32_t>> chunk_tiles(nchunks);
    base::parallel_chunks(n, kTileChunk, threads, [&](size_t b, size_t e) {
        std::vector<uint32_t>& out = chunk_tiles[b / kTileChunk];
        for (size_t i = b; i < e; ++i) {
            rt.begin[i] = out.size();  // within the chunk for now
            rt.key[i] = request_tiles(view, levels, opt, req.s[i], req.t[i], req.dsdx[i],
                                      req.dtdx[i], req.dsdy[i], req.dtdy[i], out);
        }
    });
    size_t total = 0;
    for (const auto& c : chunk_tiles) total += c.size();
    rt.tiles.resize(total);
    size_t at = 0;
    for (size_t c = 0; c < nchunks; ++c) {
        const size_t b = c * kTileChunk, e = std::min(n, b + kTileChunk);
        for (size_t i = b; i < e; ++i) rt.begin[i] += at;
        if (!chunk_tiles[c].empty())
            std::memcpy(rt.tiles.data() + at, chunk_tiles[c].data(),
                        chunk_tiles[c].size() * sizeof(uint32_t));
        at += chunk_tiles[c].size();
    }
    rt.begin[n] = total;
}

// Sorts v ascending: chunks sorted in parallel, then merged pairwise, each level's merges in
// parallel (oneTBB's parallel_sort partitions the whole range on one thread first). The
// elements are distinct (the index is in each), so the order is the one order there is.
template <class T>
void sort_chunked(std::vector<T>& v, int threads) {
    constexpr size_t kSortChunk = 8192;
    const size_t n = v.size();
    if (threads == 1 || n <= kSortChunk) {
        std::sort(v.begin(), v.end());
        return;
    }
    base::parallel_chunks(n, kSortChunk, threads,
                          [&](size_t b, size_t e) { std::sort(v.begin() + b, v.begin() + e); });
    std::vector<T> to(n);
    for (size_t width = kSortChunk; width < n; width *= 2) {
        const size_t pairs = (n + 2 * width - 1) / (2 * width);
        base::parallel_tasks(pairs, threads, [&](size_t k) {
            const size_t b = k * 2 * width, m = std::min(n, b + width), e = std::min(n, m + width);
            std::merge(v.begin() + b, v.begin() + m, v.begin() + m, v.begin() + e, to.begin() + b);
        });
        v.swap(to);
    }
}

void fill_request(const TextureOpt& opt, int nchannels, size_t stride, size_t i, float* out,
                  float* ds, float* dt) {
    for (int c = 0; c < nchannels; ++c) {
        out[size_t(c) * stride + i] = opt.fill;
        if (ds) ds[size_t(c) * stride + i] = dt[size_t(c) * stride + i] = 0.0f;
    }
}

// Tiles acquired (pinned) for as long as it lives: released however the scope ends, so
// that an exception (bad options, out of memory) leaves nothing pinned.
class PinnedTiles {
  public:
    PinnedTiles(CachedTexture& tex, const std::vector<uint32_t>& tiles, AcquireResult& result)
        : tex_(tex), tiles_(tiles) {
        tex_.acquire(tiles_.data(), tiles_.size(), result);
    }
    ~PinnedTiles() { tex_.release(tiles_.data(), tiles_.size()); }
    PinnedTiles(const PinnedTiles&) = delete;
    PinnedTiles& operator=(const PinnedTiles&) = delete;

  private:
    CachedTexture& tex_;
    const std::vector<uint32_t>& tiles_;
};

void add_errors(std::vector<std::string>& to, const std::vector<std::string>& from) {
    for (const std::string& e : from)
        if (std::find(to.begin(), to.end(), e) == to.end()) to.push_back(e);
}

}  // namespace

CachedSampleReport sample_cached(CachedTexture& tex, const TextureOpt& opt,
                                 const SampleRequests& req, int nchannels, float* result, float* ds,
                                 float* dt, const SampleConfig& config, size_t cap_bytes) {
    CachedSampleReport report;
    const size_t n = req.n;
    if (n == 0) return report;
    try {
        tex.open();
    } catch (const Error& e) {
        report.failed = n;
        report.errors.push_back(e.what());
        for (size_t i = 0; i < n; ++i) fill_request(opt, nchannels, n, i, result, ds, dt);
        return report;
    }
    const MipPyramid view =
        MipPyramid::tiled_view(tex.width(), tex.height(), tex.nchannels(), tex.format(),
                               tex.srgb_channels(), tex.storage(), nullptr);
    // A texture held whole (a scanline file, no mip chain) has every tile resident.
    if (tex.whole_backing()) {
        sample(view, opt, req, nchannels, result, ds, dt, config);
        return report;
    }
    const TiledLevels& levels = tex.levels();
    const size_t tile_bytes = tex.tile_bytes();

    // A texture of at most a quarter of the cap is made resident whole for the call (its
    // missing tiles read, in parallel, the first time): the batch then runs as sample()
    // runs it in memory, in the caller's order, with no per-request tile work, which on
    // coherent batches costs several times the filters. A tile that fails sends the call
    // to the per-request path below, which fills exactly the requests that read it.
    if (levels.tiles() * tile_bytes * 4 <= cap_bytes) {
        std::vector<uint32_t> all(levels.tiles());
        for (size_t k = 0; k < all.size(); ++k) all[k] = uint32_t(k);
        AcquireResult whole;
        {
            const PinnedTiles pinned(tex, all, whole);
            if (whole.ok()) sample(view, opt, req, nchannels, result, ds, dt, config);
        }
        if (whole.ok()) return report;
    }
    const RangeSampler sampler(view, opt, nchannels, config);

    RequestTiles rt;
    compute_tiles(view, levels, opt, req, config.threads, rt);
    // A coherent batch (screen order) shares tiles between neighbours already: its passes
    // run in the caller's order, in place. Any other is sorted by tile key (ties by index:
    // the order, and so each pass, is deterministic) and gathered, and its results
    // scattered back.
    const bool in_order = plan::batch_coherent(req, tex.width(), tex.height());
    std::vector<std::pair<uint64_t, uint32_t>> order;
    std::vector<float> in[6], out, out_ds, out_dt;
    SampleRequests run_req = req;
    float *run_out = result, *run_ds = ds, *run_dt = dt;
    if (!in_order) {
        order.resize(n);
        for (size_t i = 0; i < n; ++i) order[i] = {rt.key[i], uint32_t(i)};
        sort_chunked(order, config.threads);
        const float* src[6] = {req.s, req.t, req.dsdx, req.dtdx, req.dsdy, req.dtdy};
        for (int k = 0; k < 6; ++k) in[k].resize(n);
        base::parallel_chunks(n, kCopyChunk, config.threads, [&](size_t b, size_t e) {
            for (int k = 0; k < 6; ++k)
                for (size_t j = b; j < e; ++j) in[k][j] = src[k][order[j].second];
        });
        run_req = {
            in[0].data(), in[1].data(), in[2].data(), in[3].data(), in[4].data(), in[5].data(), n};
        out.resize(size_t(nchannels) * n);
        run_out = out.data();
        if (ds) {
            out_ds.resize(out.size()), out_dt.resize(out.size());
            run_ds = out_ds.data(), run_dt = out_dt.data();
        }
    }
    // The caller's index of the j-th request run.
    auto index = [&](size_t j) { return in_order ? j : size_t(order[j].second); };
    std::vector<uint8_t> failed(n, 0);

    // Passes: consecutive requests whose tiles together fit the cap (a request larger than
    // the cap is a pass of its own, which the cache serves over its cap).
    const size_t budget = std::max(cap_bytes, tile_bytes);
    std::vector<uint32_t> stamp(levels.tiles(), 0), pass_tiles;
    uint32_t pass = 1;
    size_t pass_begin = 0;
    AcquireResult acquired;
    // One pass: its tiles pinned while the kernels run it.
    auto run_pass = [&](size_t pass_end) {
        acquired.clear();
        const PinnedTiles pinned(tex, pass_tiles, acquired);
        if (!acquired.ok()) {
            add_errors(report.errors, acquired.errors);
            for (size_t j = pass_begin; j < pass_end; ++j) {
                const size_t i = index(j);
                for (size_t k = rt.begin[i]; k < rt.begin[i + 1]; ++k)
                    if (std::binary_search(acquired.failed.begin(), acquired.failed.end(),
                                           rt.tiles[k])) {
                        failed[j] = 1;
                        break;
                    }
            }
        }
        sampler.run(run_req, pass_begin, pass_end, run_out, n, run_ds, run_dt);
    };
    auto flush = [&](size_t pass_end) {
        if (pass_end == pass_begin) return;
        run_pass(pass_end);
        pass_tiles.clear();
        pass_begin = pass_end;
        ++pass;
    };
    for (size_t j = 0; j < n; ++j) {
        const size_t i = index(j);
        size_t fresh = 0;
        for (size_t k = rt.begin[i]; k < rt.begin[i + 1]; ++k) fresh += stamp[rt.tiles[k]] != pass;
        if (j > pass_begin && (pass_tiles.size() + fresh) * tile_bytes > budget) flush(j);
        for (size_t k = rt.begin[i]; k < rt.begin[i + 1]; ++k) {
            const uint32_t t = rt.tiles[k];
            if (stamp[t] != pass) stamp[t] = pass, pass_tiles.push_back(t);
        }
    }
    flush(n);

    for (size_t j = 0; j < n; ++j)
        if (failed[j]) {
            ++report.failed;
            fill_request(opt, nchannels, n, j, run_out, run_ds, run_dt);
        }
    if (in_order) return report;
    auto scatter = [&](float* to, const std::vector<float>& from, size_t b, size_t e) {
        for (int c = 0; c < nchannels; ++c) {
            float* dst = to + size_t(c) * n;
            const float* f = from.data() + size_t(c) * n;
            for (size_t j = b; j < e; ++j) dst[order[j].second] = f[j];
        }
    };
    base::parallel_chunks(n, kCopyChunk, config.threads, [&](size_t b, size_t e) {
        scatter(result, out, b, e);
        if (ds) scatter(ds, out_ds, b, e), scatter(dt, out_dt, b, e);
    });
    return report;
}

}  // namespace batchtex::detail
