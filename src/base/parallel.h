// The one way the library spreads work over oneTBB: fixed chunks, so that which request
// lands in which chunk (and so every result) does not depend on the thread count.
#pragma once

#include <algorithm>
#include <cstddef>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace batchtex::base {

// Runs fn(begin, end) over [0, n) in chunks of `chunk` items: on the calling thread, in
// order, when threads == 1 or there is one chunk; on oneTBB's default arena when
// threads <= 0; on an arena of `threads` threads otherwise.
template <class Fn>
void parallel_chunks(size_t n, size_t chunk, int threads, Fn&& fn) {
    const size_t nchunks = (n + chunk - 1) / chunk;
    auto run = [&](size_t k) { fn(k * chunk, std::min(n, (k + 1) * chunk)); };
    if (threads == 1 || nchunks <= 1) {
        for (size_t k = 0; k < nchunks; ++k) run(k);
        return;
    }
    auto body = [&](const tbb::blocked_range<size_t>& r) {
        for (size_t k = r.begin(); k != r.end(); ++k) run(k);
    };
    const tbb::blocked_range<size_t> all(0, nchunks, 1);
    if (threads <= 0) {
        tbb::parallel_for(all, body);
    } else {
        tbb::task_arena arena(threads);
        arena.execute([&] { tbb::parallel_for(all, body); });
    }
}

// Runs fn(i) for each i in [0, n), one task each (for a few slow, independent items such as
// file reads): on the calling thread when threads == 1 or n <= 1, else as parallel_chunks
// does, isolated, so that a thread waiting here never picks up an unrelated outer task
// (which might wait on what this call is producing).
template <class Fn>
void parallel_tasks(size_t n, int threads, Fn&& fn) {
    if (threads == 1 || n <= 1) {
        for (size_t i = 0; i < n; ++i) fn(i);
        return;
    }
    auto body = [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) fn(i);
    };
    const tbb::blocked_range<size_t> all(0, n, 1);
    auto run = [&] { tbb::this_task_arena::isolate([&] { tbb::parallel_for(all, body); }); };
    if (threads <= 0) {
        run();
    } else {
        tbb::task_arena arena(threads);
        arena.execute(run);
    }
}

}  // namespace batchtex::base
