// One EnvMap::lookup call over the env_lookup benchmarks' 65536 directions (lat-long or
// cube), or sample() over the same lookups as lat-long texture requests, in run_call, for
// instruction counts (see ground_once.cpp):
//   valgrind --tool=callgrind --callgrind-out-file=/dev/null --toggle-collect='run_call*'
//       build/bench/batchtex_env_lookup_once bilinear avx2 cube
// (one command line) prints the lookup count; instructions per lookup are callgrind's
// "Collected" over it.
#include <cstdio>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"

#include "env_lookup_workload.h"

using namespace batchtex;

enum class Source { LatLong, Cube, Texture };

// Not inlined, so that callgrind can count exactly the call.
__attribute__((noinline)) void run_call(const bench::EnvWorkload& w, Source src, Filter f,
                                        float* out, Isa isa) {
    SampleConfig config;
    config.threads = 1;
    config.isa = isa;
    TextureOpt opt;
    opt.filter = f;
    if (src == Source::Texture)
        sample(w.ll.face(0), bench::env_texture_opt(f), w.texture_requests(f), 3, out, config);
    else
        (src == Source::Cube ? w.cube : w.ll).lookup(opt, w.req(), 3, out, config);
}

int main(int argc, char** argv) {
    const std::string src_name = argc == 4 ? argv[3] : "";
    if (src_name != "latlong" && src_name != "cube" && src_name != "texture") {
        std::fprintf(stderr, "usage: batchtex_env_lookup_once FILTER ISA latlong|cube|texture\n");
        return 2;
    }
    try {
        const Filter f = parse_filter(argv[1]);
        const Isa isa = parse_isa(argv[2]);
        const Source src = src_name == "cube"      ? Source::Cube
                           : src_name == "latlong" ? Source::LatLong
                                                   : Source::Texture;
        const bench::EnvWorkload& w = bench::env_lookup_workload();
        std::vector<float> out(3 * w.kN);
        run_call(w, src, f, out.data(), isa);
        std::printf("%zu lookups\n", w.kN);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "batchtex_env_lookup_once: %s\n", e.what());
        return 1;
    }
}
