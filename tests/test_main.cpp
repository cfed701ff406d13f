// doctest's main, plus the skip rule of the per-ISA runs (tests/CMakeLists.txt).
#define DOCTEST_CONFIG_IMPLEMENT
#include <cstdio>
#include <cstdlib>

#include <doctest/doctest.h>

#include "batchtex/isa.h"
#include "batchtex/types.h"

#include "doctest_strings.h"

int main(int argc, char** argv) {
    // A per-ISA run forced to the CPU's best ISA (or above it) would repeat the default
    // run bit for bit: 77 tells ctest it was skipped.
    const char* forced = std::getenv("BATCHTEX_ISA");
    if (forced && std::getenv("BATCHTEX_TEST_SKIP_BEST")) {
        try {
            const batchtex::Isa isa = batchtex::parse_isa(forced);
            if (isa == batchtex::Isa::Auto || int(isa) >= int(batchtex::detected_isa())) {
                std::printf(
                    "skipped: BATCHTEX_ISA=%s is not below this CPU's best ISA (%s), "
                    "which the default run covers\n",
                    forced, batchtex::isa_name(batchtex::detected_isa()));
                return 77;
            }
        } catch (const batchtex::Error& e) {
            std::fprintf(stderr, "%s\n", e.what());
            return 2;
        }
    }
    return doctest::Context(argc, argv).run();
}
