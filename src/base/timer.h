// Timing for the report and the command: seconds on the wall clock or on the calling
// thread's CPU clock, and the median of repeated runs.
#pragma once

#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

namespace batchtex::base {

// Seconds on a monotonic wall clock (differences only).
inline double wall_seconds() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

// The calling thread's CPU time: for work that runs on this thread only, it does not count
// the time other processes of a shared machine hold the core.
inline double thread_cpu_seconds() {
    timespec ts;
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// The median of `t` (the mean of the middle two for an even count); t must not be empty.
inline double median(std::vector<double> t) {
    std::sort(t.begin(), t.end());
    const size_t m = t.size() / 2;
    return t.size() % 2 ? t[m] : 0.5 * (t[m - 1] + t[m]);
}

// Median seconds of fn() over max(1, repeat) runs: by the calling thread's CPU time when
// thread_cpu (work on this thread only), by wall time otherwise.
template <class Fn>
double median_seconds(int repeat, bool thread_cpu, Fn&& fn) {
    std::vector<double> t;
    for (int i = 0; i < std::max(1, repeat); ++i) {
        const double t0 = thread_cpu ? thread_cpu_seconds() : wall_seconds();
        fn();
        t.push_back((thread_cpu ? thread_cpu_seconds() : wall_seconds()) - t0);
    }
    return median(std::move(t));
}

}  // namespace batchtex::base
