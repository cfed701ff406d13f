// Sampling a batch over a TextureSet: group the requests by texture (and UDIM tile) with a
// counting sort, gather each group's requests, run it as sample() runs one texture,
// scatter the results back to the caller's order.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "batchtex/texture_set.h"

#include "base/parallel.h"
#include "image/cached_texture.h"
#include "sample_cached.h"
#include "sample_range.h"

namespace batchtex {

namespace {

// UDIM tiles per texture: 1001 + u + 10 v with u in [0, 10), v in [0, 100).
constexpr int kTilesPerUdim = 1000;
// Requests one task gathers or scatters (random reads or writes over the caller's arrays:
// a few ns a request, so only large groups are split).
constexpr size_t kCopyChunk = 16384;
// Requests one task groups by handle (the parallel grouping of large batches).
constexpr size_t kGroupChunk = 16384;

// A group: one texture or one tile of a UDIM texture, or requests that get fill.
struct Group {
    enum Kind { Sample, BadHandle, MissingTile, FailedTile } kind;
    const MipPyramid* tex;                    // Sample only: the texture in memory, or
    TextureOpt opt;                           // with the texture's wrap modes and fill
    bool udim;                                // s, t are taken within the tile
    detail::CachedTexture* cached = nullptr;  // ... the texture read through the cache
    size_t count = 0, start = 0;
};

// A maximal run of consecutive requests in one group: it ends before request `end`.
struct Run {
    size_t end;
    uint32_t group;
};

// The first index in [b, n) whose handle is not h (n if none): eight handles a step, as
// four 64-bit words, while they all match (a scan of a long run costs about 1.5
// instructions a request, not 3.5 as eight 32-bit compares did).
size_t run_end(const TextureHandle* handles, size_t b, size_t n, TextureHandle h) {
    static_assert(sizeof(TextureHandle) == 4, "two handles a word");
    const uint64_t hh = uint64_t(h) << 32 | h;
    for (; b + 8 <= n; b += 8) {
        uint64_t w[4];
        std::memcpy(w, handles + b, sizeof(w));
        if (((w[0] ^ hh) | (w[1] ^ hh) | (w[2] ^ hh) | (w[3] ^ hh)) != 0) break;
    }
    while (b < n && handles[b] == h) ++b;
    return b;
}

// Buffers kept per thread between calls: allocating (and the kernel zeroing) fresh pages
// for every batch cost more than the grouping itself.

struct SetScratch {
    std::vector<Run> runs;
    // Pieces of the runs sampled in place: requests pieces[k] of group piece_group[k].
    std::vector<detail::RequestRange> pieces;
    std::vector<uint32_t> piece_group;
    std::vector<uint32_t> order;
    std::vector<size_t> next;
    std::vector<float> in[6], out, out_ds, out_dt;
};

// Both entry points: ds, dt are the derivatives' outputs or null (both or neither).
SetSampleReport sample_set(const TextureSet& set, const TextureOpt& opt, const SampleRequests& req,
                           const TextureHandle* handles, TextureHandle handle, int nchannels,
                           float* result, float* ds, float* dt, const SampleConfig& config) {
    SetSampleReport report;
    if (nchannels < 1) throw Error("sample: nchannels must be at least 1");
    if ((ds == nullptr) != (dt == nullptr))
        throw Error("sample: dresultds and dresultdt must both be given or both be null");
    if (req.n == 0) return report;
    if (!req.s || !req.t || !req.dsdx || !req.dtdx || !req.dsdy || !req.dtdy || !result)
        throw Error("sample: a request or result array is null");
    const size_t ntex = set.size();
    auto texture_opt = [&](TextureHandle h) {
        TextureOpt o = opt;
        const TextureParams& p = set.params(h);
        o.swrap = p.swrap, o.twrap = p.twrap, o.fill = p.fill;
        return o;
    };

    const size_t cap = set.cache() ? set.cache()->max_bytes() : 0;
    auto run_cached = [&](detail::CachedTexture& tex, const TextureOpt& o, const SampleRequests& r,
                          float* out, float* out_ds, float* out_dt) {
        detail::CachedSampleReport c =
            detail::sample_cached(tex, o, r, nchannels, out, out_ds, out_dt, config, cap);
        report.failed_tile += c.failed;
        for (std::string& e : c.errors)
            if (std::find(report.errors.begin(), report.errors.end(), e) == report.errors.end())
                report.errors.push_back(std::move(e));
    };

    // One plain texture for the whole batch: no grouping at all.
    if (!handles && handle < ntex && !set.is_udim(handle)) {
        if (detail::CachedTexture* c = set.cached(handle))
            run_cached(*c, texture_opt(handle), req, result, ds, dt);
        else
            sample(set.texture(handle), texture_opt(handle), req, nchannels, result, ds, dt,
                   config);
        report.groups = 1;
        return report;
    }

    // Group 0 holds bad handles (the call's fill); the others are made as they are met.
    std::vector<Group> groups{{Group::BadHandle, nullptr, opt, false}};
    // texture -> group: a plain texture's own (made when first met), kUdim for a UDIM
    // texture (its group depends on the tile), 0 = none yet.
    constexpr uint32_t kUdim = ~uint32_t(0);
    std::vector<uint32_t> plain(ntex, 0), missing(ntex, 0);
    for (TextureHandle h = 0; h < ntex; ++h)
        if (set.is_udim(h)) plain[h] = kUdim;
    std::vector<std::vector<uint32_t>> tiles(ntex);
    bool any_cached = false;
    auto add_group = [&](Group::Kind kind, const MipPyramid* tex, TextureHandle h, bool udim,
                         detail::CachedTexture* cached = nullptr) {
        groups.push_back({kind, tex, texture_opt(h), udim, cached});
        any_cached = any_cached || cached;
        return uint32_t(groups.size() - 1);
    };
    auto missing_group = [&](TextureHandle h) {
        if (!missing[h]) missing[h] = add_group(Group::MissingTile, nullptr, h, true);
        return missing[h];
    };
    // The group of one request on a UDIM texture (its tile decides).
    auto udim_group = [&](TextureHandle h, size_t i) {
        const int tile = udim_tile(req.s[i], req.t[i]);
        if (!tile) return missing_group(h);  // outside the tiles (or not finite)
        std::vector<uint32_t>& m = tiles[h];
        if (m.empty()) m.assign(kTilesPerUdim, 0);
        uint32_t& slot = m[size_t(tile - 1001)];
        if (!slot && set.cache()) {
            // Read through the cache: a file that fails is reported when its tiles are.
            detail::CachedTexture* c = set.cached(h, tile);
            slot = c ? add_group(Group::Sample, nullptr, h, true, c) : missing_group(h);
        }
        if (!slot) {
            std::string error;
            const MipPyramid* t = set.tile(h, tile, &error);
            if (t) {
                slot = add_group(Group::Sample, t, h, true);
            } else if (error.empty()) {
                slot = missing_group(h);  // no file for this tile
            } else {
                // The tile's file is gone or broken.
                slot = add_group(Group::FailedTile, nullptr, h, true);
                report.errors.push_back(error);
            }
        }
        return slot;
    };
    // One pass over the handles, a run of equal handles at a time: a plain texture's run is
    // one group without looking at its requests (the scan is a compare per request), a
    // UDIM texture's requests are grouped one by one. `runs` are the maximal runs of one
    // group, as (end, group), in order.
    // Taken out of the thread's cache for the call, so that a nested call on this thread
    // (a TBB worker stealing a caller's task while it waits inside sample()) gets its own.
    thread_local SetScratch cache;
    SetScratch sc = std::move(cache);
    std::vector<Run>& runs = sc.runs;
    runs.clear();
    bool any_udim = false;
    auto add_run = [&](size_t end, uint32_t g) {
        if (!runs.empty() && runs.back().group == g)
            runs.back().end = end;
        else
            runs.push_back({end, g});
    };
    // Coherent batches (screen regions per texture): long runs of one plain texture run in
    // place, with no copy. Gathering and scattering cost about a bilinear lookup per
    // request; a run in place costs about that per kMinRun requests (its grouping, and in
    // the kernels its own prefetch and left-over lanes).
    constexpr size_t kMinRun = 64;
    std::vector<uint32_t>& order = sc.order;
    bool udim_textures = false;
    for (uint32_t p : plain) udim_textures = udim_textures || p == kUdim;

    // A large batch of handles on plain textures only, with several threads: grouped in
    // parallel, a counting sort by handle in chunks (each chunk's counts, then each chunk
    // writes its requests' places), to the groups and the order the scan below gives: groups
    // made in the order their first request comes, the requests of a group in the caller's
    // order. Not when the batch would run in place (the scan's runs are wanted then) or the
    // set is large against the batch (the counts are per texture and chunk).
    auto group_by_handle = [&]() {
        const size_t n = req.n, nchunks = (n + kGroupChunk - 1) / kGroupChunk;
        const size_t slots = ntex + 1;  // slot ntex: the bad handles
        if (nchunks < 2 || nchunks * slots > n / 4) return false;
        auto slot_of = [&](size_t i) { return handles[i] < ntex ? size_t(handles[i]) : ntex; };
        std::vector<uint32_t> counts(nchunks * slots, 0), first(nchunks * slots, 0);
        std::vector<size_t> chunk_runs(nchunks, 0);
        base::parallel_chunks(n, kGroupChunk, config.threads, [&](size_t b, size_t e) {
            const size_t c = b / kGroupChunk;
            uint32_t* count = counts.data() + c * slots;
            uint32_t* at = first.data() + c * slots;
            size_t nruns = 0;
            for (size_t i = b; i < e; ++i) {
                const size_t k = slot_of(i);
                if (count[k]++ == 0) at[k] = uint32_t(i);
                nruns += i == 0 || k != slot_of(i - 1);
            }
            chunk_runs[c] = nruns;
        });
        size_t nruns = 0;
        for (size_t r : chunk_runs) nruns += r;
        // The textures met, by their first request.
        std::vector<std::pair<uint32_t, size_t>> met;
        std::vector<uint8_t> seen(slots, 0);
        bool cached = false;
        for (size_t c = 0; c < nchunks; ++c)
            for (size_t k = 0; k < ntex; ++k)
                if (counts[c * slots + k] && !seen[k]) {
                    seen[k] = 1;
                    met.push_back({first[c * slots + k], k});
                    cached = cached || set.cached(TextureHandle(k));
                }
        if (!cached && nruns * kMinRun <= n) return false;
        std::sort(met.begin(), met.end());
        std::vector<uint32_t> group_of(slots, 0);  // the bad handles' is group 0
        for (const auto& m : met) {
            const TextureHandle h = TextureHandle(m.second);
            detail::CachedTexture* c = set.cached(h);
            group_of[m.second] = c ? add_group(Group::Sample, nullptr, h, false, c)
                                   : add_group(Group::Sample, &set.texture(h), h, false);
        }
        for (size_t c = 0; c < nchunks; ++c)
            for (size_t k = 0; k < slots; ++k) groups[group_of[k]].count += counts[c * slots + k];
        size_t at = 0;
        for (Group& g : groups) g.start = at, at += g.count;
        // Where each chunk's first request of each texture goes (counts become places).
        std::vector<size_t> next(groups.size());
        for (size_t g = 0; g < groups.size(); ++g) next[g] = groups[g].start;
        std::vector<size_t> place(nchunks * slots);
        for (size_t c = 0; c < nchunks; ++c)
            for (size_t k = 0; k < slots; ++k) {
                place[c * slots + k] = next[group_of[k]];
                next[group_of[k]] += counts[c * slots + k];
            }
        order.resize(n);
        base::parallel_chunks(n, kGroupChunk, config.threads, [&](size_t b, size_t e) {
            size_t* to = place.data() + b / kGroupChunk * slots;
            for (size_t i = b; i < e; ++i) order[to[slot_of(i)]++] = uint32_t(i);
        });
        return true;
    };
    const bool grouped = handles && !udim_textures && config.threads != 1 && group_by_handle();

    for (size_t b = 0; !grouped && b < req.n;) {
        const TextureHandle h = handles ? handles[b] : handle;
        size_t e = req.n;
        if (handles) e = run_end(handles, b + 1, req.n, h);
        if (h >= ntex) {
            add_run(e, 0);
        } else if (plain[h] != kUdim) {
            if (!plain[h]) {
                detail::CachedTexture* c = set.cached(h);
                plain[h] = c ? add_group(Group::Sample, nullptr, h, false, c)
                             : add_group(Group::Sample, &set.texture(h), h, false);
            }
            add_run(e, plain[h]);
        } else {
            any_udim = true;
            for (size_t i = b; i < e; ++i) add_run(i + 1, udim_group(h, i));
        }
        b = e;
    }
    if (!grouped) {
        size_t b = 0;
        for (const Run& r : runs) groups[r.group].count += r.end - b, b = r.end;
    }

    auto count_fill = [&](const Group& g, size_t count) {
        (g.kind == Group::BadHandle     ? report.bad_handle
         : g.kind == Group::MissingTile ? report.missing_tile
                                        : report.failed_tile) += count;
    };
    // Fill on every channel: the call's fill for a bad handle, the texture's otherwise.
    auto write_fill = [&](const Group& g, const uint32_t* idx, size_t first, size_t count) {
        for (int c = 0; c < nchannels; ++c)
            for (size_t k = 0; k < count; ++k) {
                const size_t at = size_t(c) * req.n + (idx ? idx[k] : first + k);
                result[at] = g.opt.fill;
                if (ds) ds[at] = dt[at] = 0.0f;
            }
    };
    auto fill = [&](const Group& g, const uint32_t* idx, size_t first, size_t count) {
        count_fill(g, count);
        write_fill(g, idx, first, count);
    };
    const bool in_place = !grouped && !any_udim && !any_cached && runs.size() * kMinRun <= req.n;
    if (in_place) {
        // One sampler per texture, made once: its checks and tables are not per run. They
        // run single-threaded: the call's threads take pieces of the runs (below).
        SampleConfig one_thread = config;
        one_thread.threads = 1;
        std::vector<std::unique_ptr<detail::RangeSampler>> samplers(groups.size());
        for (size_t k = 0; k < groups.size(); ++k)
            if (groups[k].kind == Group::Sample && groups[k].count) {
                samplers[k] = std::make_unique<detail::RangeSampler>(*groups[k].tex, groups[k].opt,
                                                                     nchannels, one_thread);
                ++report.groups;
            }
        for (size_t k = 0, b = 0; k < runs.size(); b = runs[k++].end)
            if (!samplers[runs[k].group]) count_fill(groups[runs[k].group], runs[k].end - b);
        // The runs a texture at a time (each run is a range of the caller's arrays, so any
        // order gives the same results), cut into pieces of at most kPiece requests, the
        // pieces in tasks of about kPiece requests over the call's threads. A task's pieces
        // of one texture are one kernel call: the blocks and requests a short run leaves
        // over run with the next run's, and a texture's screen region is read row after
        // row, as one texture's batch is.
        constexpr size_t kPiece = 4096;
        // A counting sort of the runs by group (stable: a texture's rows stay in order).
        std::vector<uint32_t>& by_group = sc.order;
        std::vector<size_t>& next = sc.next;
        by_group.resize(runs.size());
        next.assign(groups.size() + 1, 0);
        for (const Run& r : runs) ++next[r.group + 1];
        for (size_t g = 1; g < next.size(); ++g) next[g] += next[g - 1];
        for (size_t k = 0; k < runs.size(); ++k) by_group[next[runs[k].group]++] = uint32_t(k);
        std::vector<detail::RequestRange>& pieces = sc.pieces;
        std::vector<uint32_t>& piece_group = sc.piece_group;
        pieces.clear(), piece_group.clear();
        for (const uint32_t k : by_group) {
            const size_t b = k == 0 ? 0 : runs[k - 1].end, e = runs[k].end;
            for (size_t p = b; p < e; p += kPiece) {
                pieces.push_back({p, std::min(e, p + kPiece)});
                piece_group.push_back(runs[k].group);
            }
        }
        const size_t per_task = std::max<size_t>(1, kPiece * pieces.size() / req.n);
        base::parallel_chunks(pieces.size(), per_task, config.threads, [&](size_t b, size_t e) {
            for (size_t q = b; q < e;) {
                const uint32_t g = piece_group[q];
                size_t q_end = q + 1;
                while (q_end < e && piece_group[q_end] == g) ++q_end;
                if (samplers[g])
                    samplers[g]->run_ranges(req, pieces.data() + q, q_end - q, result, req.n, ds,
                                            dt);
                else
                    for (size_t p = q; p < q_end; ++p)
                        write_fill(groups[g], nullptr, pieces[p].begin,
                                   pieces[p].end - pieces[p].begin);
                q = q_end;
            }
        });
        cache = std::move(sc);
        return report;
    }

    // Counting sort by group: order[k] is the caller's index of the k-th sorted request.
    if (!grouped) {
        size_t at = 0;
        for (Group& g : groups) g.start = at, at += g.count;
        std::vector<size_t>& next = sc.next;
        next.resize(groups.size());
        for (size_t g = 0; g < groups.size(); ++g) next[g] = groups[g].start;
        order.resize(req.n);
        size_t b = 0;
        for (const Run& r : runs)
            for (size_t& slot = next[r.group]; b < r.end; ++b) order[slot++] = uint32_t(b);
    }

    // The files of the cached textures not yet open are opened together (each reads its
    // header and directories); a failure is remembered and reported by its group's call.
    if (any_cached && config.threads != 1) {
        std::vector<detail::CachedTexture*> closed;
        for (const Group& g : groups)
            if (g.count && g.cached && !g.cached->is_open()) closed.push_back(g.cached);
        base::parallel_tasks(closed.size(), config.threads, [&](size_t k) {
            try {
                closed[k]->open();
            } catch (const std::exception&) {
                // sample_cached reports it
            }
        });
    }

    std::vector<float>(&in)[6] = sc.in;
    std::vector<float>& out = sc.out;
    const float* src[6] = {req.s, req.t, req.dsdx, req.dtdx, req.dsdy, req.dtdy};
    for (const Group& g : groups) {
        if (!g.count) continue;
        const uint32_t* idx = order.data() + g.start;
        if (g.kind != Group::Sample) {
            fill(g, idx, 0, g.count);
            continue;
        }
        ++report.groups;
        for (int k = 0; k < 6; ++k) in[k].resize(g.count);
        base::parallel_chunks(g.count, kCopyChunk, config.threads, [&](size_t b, size_t e) {
            for (int k = 0; k < 6; ++k)
                for (size_t j = b; j < e; ++j) in[k][j] = src[k][idx[j]];
            if (g.udim)  // the tile's own coordinates (exact: s - floor(s) loses no bits)
                for (size_t j = b; j < e; ++j) {
                    in[0][j] -= std::floor(in[0][j]);
                    in[1][j] -= std::floor(in[1][j]);
                }
        });
        out.resize(size_t(nchannels) * g.count);
        if (ds) sc.out_ds.resize(out.size()), sc.out_dt.resize(out.size());
        const SampleRequests sub{in[0].data(), in[1].data(), in[2].data(), in[3].data(),
                                 in[4].data(), in[5].data(), g.count};
        if (g.cached)
            run_cached(*g.cached, g.opt, sub, out.data(), ds ? sc.out_ds.data() : nullptr,
                       ds ? sc.out_dt.data() : nullptr);
        else
            sample(*g.tex, g.opt, sub, nchannels, out.data(), ds ? sc.out_ds.data() : nullptr,
                   ds ? sc.out_dt.data() : nullptr, config);
        auto scatter = [&](float* to, const std::vector<float>& from_all, size_t b, size_t e) {
            for (int c = 0; c < nchannels; ++c) {
                float* dst = to + size_t(c) * req.n;
                const float* from = from_all.data() + size_t(c) * g.count;
                for (size_t j = b; j < e; ++j) dst[idx[j]] = from[j];
            }
        };
        base::parallel_chunks(g.count, kCopyChunk, config.threads, [&](size_t b, size_t e) {
            scatter(result, out, b, e);
            // UDIM's tile coordinates are s - floor(s): slope 1, the derivatives as they are.
            if (ds) scatter(ds, sc.out_ds, b, e), scatter(dt, sc.out_dt, b, e);
        });
    }
    cache = std::move(sc);
    return report;
}

}  // namespace

SetSampleReport sample(const TextureSet& set, const TextureOpt& opt, const SampleRequests& req,
                       const TextureHandle* handles, TextureHandle handle, int nchannels,
                       float* result, const SampleConfig& config) {
    return sample_set(set, opt, req, handles, handle, nchannels, result, nullptr, nullptr, config);
}

SetSampleReport sample(const TextureSet& set, const TextureOpt& opt, const SampleRequests& req,
                       const TextureHandle* handles, TextureHandle handle, int nchannels,
                       float* result, float* dresultds, float* dresultdt,
                       const SampleConfig& config) {
    return sample_set(set, opt, req, handles, handle, nchannels, result, dresultds, dresultdt,
                      config);
}

}  // namespace batchtex
