// Stand-ins for libhwy's timer probes, which run at load time in every binary that links
// OpenImageIO (through libjxl) and use rdtscp, which valgrind cannot run. Preloaded, they
// let callgrind count a call's instructions:
//   g++ -shared -fPIC -O1 -o /tmp/libhwy_timer_stub.so tools/hwy_timer_stub.cpp
//   LD_PRELOAD=/tmp/libhwy_timer_stub.so valgrind --tool=callgrind ...
// Not part of the build: the counts never read these values.
#include <cstdint>

namespace hwy::platform {
uint64_t TimerResolution() {
    return 1e-9;
}
double InvariantTicksPerSecond() {
    return 1e9;
}
double Now() {
    return 0.0;
}
}  // namespace hwy::platform
