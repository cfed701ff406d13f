// One texture-set call for instruction counts (see ground_once.cpp), in run_call:
//   batchtex_set_once FILTER ISA single|single_tiled|set_one|blocks64|blocks64_shared|random
// samples the texture-set benchmarks' workload once, as the benchmark of that name does:
//   valgrind --tool=callgrind --callgrind-out-file=/dev/null --toggle-collect='run_call*'
//       build-test/bench/batchtex_set_once bilinear avx2 blocks64_shared
// (one command line, with tools/hwy_timer_stub.cpp preloaded as its comment says);
// instructions per request are callgrind's "Collected" over the printed request count.
#include <cstdio>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"

#include "set_workload.h"

using namespace batchtex;

namespace {

int usage() {
    std::fprintf(stderr,
                 "usage: batchtex_set_once FILTER ISA "
                 "single|single_tiled|set_one|blocks64|blocks64_shared|random\n");
    return 2;
}

}  // namespace

// Not inlined, so that callgrind can count exactly the call.
__attribute__((noinline)) void run_call(const bench::SetWorkload& w, const std::string& which,
                                        Filter f, Isa isa, float* out) {
    SampleConfig config;
    config.threads = 1;
    config.isa = isa;
    TextureOpt opt;
    opt.filter = f;
    const bool shared = which == "single_tiled" || which == "blocks64_shared";
    const TextureSet& set = shared ? w.shared : w.set;
    if (which == "single" || which == "single_tiled") {
        sample(set.texture(0), opt, w.req.view(), 4, out, config);
        return;
    }
    const std::vector<TextureHandle>& h = which == "set_one"  ? w.one
                                          : which == "random" ? w.random
                                                              : w.blocks;
    sample(set, opt, w.req.view(), h.data(), 0, 4, out, config);
}

int main(int argc, char** argv) {
    if (argc != 4) return usage();
    const std::string which = argv[3];
    if (which != "single" && which != "single_tiled" && which != "set_one" && which != "blocks64" &&
        which != "blocks64_shared" && which != "random")
        return usage();
    try {
        const Filter f = parse_filter(argv[1]);
        const Isa isa = parse_isa(argv[2]);
        const bench::SetWorkload& w = bench::set_workload();
        std::vector<float> out(4 * w.req.size());
        run_call(w, which, f, isa, out.data());
        std::printf("%zu requests\n", w.req.size());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "batchtex_set_once: %s\n", e.what());
        return 1;
    }
    return 0;
}
