// libFuzzer entry for one target: -DBATCHTEX_FUZZ_ENTRY=sample_input (etc.). A broken
// invariant aborts, which libFuzzer reports as a crash and saves the input.
#include <cstdio>
#include <cstdlib>

#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string e = batchtex::fuzz::BATCHTEX_FUZZ_ENTRY(data, size);
    if (!e.empty()) {
        std::fprintf(stderr, "batchtex fuzz invariant broken: %s\n", e.c_str());
        std::abort();
    }
    return 0;
}
