// One sample() call over the ground plane (640 x 400 on a 2048^2 RGBA float checker, as
// the benchmark's ground2048), or with `random` over the benchmark's 1M random requests on
// its checker (random2048), in run_call, for instruction counts: on a shared machine
// timings move by 1.5x between runs, callgrind's counts not at all. `tiled` (or
// `random+tiled`) samples the texture's tiled layout (MipPyramid::tiled()) instead.
//   valgrind --tool=callgrind --callgrind-out-file=/dev/null --toggle-collect='run_call*'
//       build/bench/batchtex_ground_once ewa avx2
// (one command line) prints the request count; instructions per request are callgrind's
// "Collected" over it.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"

#include "workloads.h"

using namespace batchtex;

// Not inlined, so that callgrind can count exactly the call.
__attribute__((noinline)) void run_call(const MipPyramid& tex, const TextureOpt& opt,
                                        const SampleRequests& req, float* out, Isa isa) {
    SampleConfig config;
    config.threads = 1;
    config.isa = isa;
    sample(tex, opt, req, 4, out, config);
}

int main(int argc, char** argv) {
    const std::string which = argc > 4 ? argv[4] : "";
    const bool random = which == "random" || which == "random+tiled";
    const bool tiled = which == "tiled" || which == "random+tiled";
    if (argc < 2 || argc > 5 || (argc == 5 && !random && !tiled)) {
        std::fprintf(stderr,
                     "usage: batchtex_ground_once FILTER [ISA] [TEXTURE_SIZE] "
                     "[random|tiled|random+tiled]\n");
        return 2;
    }
    try {
        TextureOpt opt;
        opt.filter = parse_filter(argv[1]);
        const Isa isa = argc > 2 ? parse_isa(argv[2]) : Isa::Auto;
        const int size = argc > 3 ? std::atoi(argv[3]) : 2048;
        // The workload's texture and requests (the ground plane is built only for its own).
        std::unique_ptr<MipPyramid> tex;
        RequestArrays r;
        if (random) {
            tex = std::make_unique<MipPyramid>(bench::random_texture(size));
            r = bench::random_requests(bench::kRandomRequests, bench::kRandomSeed);
        } else {
            const GroundPlane plane(bench::ground_plane_params(size));
            tex = std::make_unique<MipPyramid>(plane.texture());
            r = compact_hits(plane.requests());
        }
        if (tiled) tex = std::make_unique<MipPyramid>(tex->tiled());
        const SampleRequests req = r.view();
        std::vector<float> out(4 * req.n);
        run_call(*tex, opt, req, out.data(), isa);
        std::printf("%zu requests\n", req.n);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "batchtex_ground_once: %s\n", e.what());
        return 1;
    }
}
