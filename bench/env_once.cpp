// One environment call for instruction counts (see ground_once.cpp), in run_call:
//   lookup FILTER ISA latlong|cube|texture: EnvMap::lookup over the env_lookup benchmarks'
//     65536 directions, or sample() over the same lookups as lat-long texture requests;
//   sample ISA WIDTH: EnvDistribution::sample (alias, direction and pdf) of 2^20 samples on
//     the env benchmarks' map of that size (1024: the sky at 1024x512; -296: a cube of 296).
//   valgrind --tool=callgrind --callgrind-out-file=/dev/null --toggle-collect='run_call*'
//       build/bench/batchtex_env_once lookup bilinear avx2 cube
// (one command line) prints the call's count; instructions per lookup or sample are
// callgrind's "Collected" over it.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"

#include "env_workloads.h"

using namespace batchtex;

namespace {

enum class Source { LatLong, Cube, Texture };

int usage() {
    std::fprintf(stderr,
                 "usage: batchtex_env_once lookup FILTER ISA latlong|cube|texture\n"
                 "       batchtex_env_once sample ISA WIDTH\n");
    return 2;
}

}  // namespace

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

__attribute__((noinline)) void run_call(const EnvDistribution& d, const EnvSampleInput& in,
                                        const EnvSampleOutput& out, Isa isa) {
    d.sample(in, out, EnvSampleConfig{EnvSampleMethod::Alias, 1, isa});
}

int main(int argc, char** argv) {
    const std::string what = argc > 1 ? argv[1] : "";
    try {
        if (what == "lookup" && argc == 5) {
            const std::string src_name = argv[4];
            if (src_name != "latlong" && src_name != "cube" && src_name != "texture")
                return usage();
            const Filter f = parse_filter(argv[2]);
            const Isa isa = parse_isa(argv[3]);
            const Source src = src_name == "cube"      ? Source::Cube
                               : src_name == "latlong" ? Source::LatLong
                                                       : Source::Texture;
            const bench::EnvWorkload& w = bench::env_lookup_workload();
            std::vector<float> out(3 * w.kN);
            run_call(w, src, f, out.data(), isa);
            std::printf("%zu lookups\n", w.kN);
            return 0;
        }
        if (what == "sample" && argc == 4) {
            const Isa isa = parse_isa(argv[2]);
            const int width = std::atoi(argv[3]);
            if (width == 0) return usage();
            constexpr size_t kN = size_t(1) << 20;
            const EnvDistribution d(bench::env_bench_map(width));
            std::vector<uint32_t> u[4];
            bench::env_bench_words(width, kN, u);
            std::vector<float> dx(kN), dy(kN), dz(kN), pdf(kN);
            run_call(d, {u[0].data(), u[1].data(), u[2].data(), u[3].data(), kN},
                     {dx.data(), dy.data(), dz.data(), pdf.data()}, isa);
            std::printf("%zu samples\n", kN);
            return 0;
        }
        return usage();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "batchtex_env_once: %s\n", e.what());
        return 1;
    }
}
