#include "workloads.h"

#include <cmath>
#include <cstdio>
#include <sys/stat.h>

#include "base/rng.h"
#include "report/metrics.h"
#include "report/oiio_texture.h"
#include "report/truth.h"

namespace batchtex::bench {

namespace {

bool exists(const std::string& f) {
    struct stat st;
    return ::stat(f.c_str(), &st) == 0;
}

std::string tx_for(const Image& img, const std::string& dir, const std::string& stem) {
    const std::string path = dir + "/" + stem + ".tx";
    if (!exists(path)) write_tx(img, path, Wrap::Periodic, Wrap::Periodic);
    return path;
}

}  // namespace

Workload ground_plane_workload(int texture_size, const std::string& dir) {
    Workload w;
    auto scene = std::make_shared<GroundPlane>(ground_plane_params(texture_size));
    w.name = "ground" + std::to_string(texture_size);
    w.tex = std::make_shared<MipPyramid>(scene->texture());
    w.tx_path = tx_for(scene->texture(), dir, "checker" + std::to_string(texture_size));
    w.pixels = scene->requests();
    w.req = compact_hits(w.pixels);
    TruthOptions topt;
    char name[64];
    uint64_t h = 1469598103934665603ull;
    for (unsigned char c : truth_key(scene->key(), topt)) h = (h ^ c) * 1099511628211ull;
    std::snprintf(name, sizeof name, "/truth-%016llx.exr", static_cast<unsigned long long>(h));
    const std::string truth_file = dir + name;
    if (exists(truth_file)) {
        w.truth = std::make_shared<Image>(load_image(truth_file, LoadOptions{false, false}));
    } else {
        std::fprintf(stderr, "bench: rendering the %s truth once (cached in %s)\n", w.name.c_str(),
                     truth_file.c_str());
        w.truth = std::make_shared<Image>(render_truth(*scene, *w.tex, topt));
        write_image(truth_file, *w.truth);
    }
    w.scene = scene;
    return w;
}

RequestArrays random_requests(size_t n, uint64_t seed) {
    RequestArrays r;
    r.width = int(n);
    r.height = 1;
    for (auto* v : {&r.s, &r.t, &r.dsdx, &r.dtdx, &r.dsdy, &r.dtdy}) v->resize(n);
    r.hit.assign(n, 1);
    SplitMix64 rng{seed};
    for (size_t i = 0; i < n; ++i) {
        r.s[i] = float(rng.uniform());
        r.t[i] = float(rng.uniform());
        const double major = 1e-4 * std::pow(1e3, rng.uniform());
        const double minor = major / std::pow(64.0, rng.uniform());
        const double a = 6.283185307179586 * rng.uniform();
        r.dsdx[i] = float(major * std::cos(a));
        r.dtdx[i] = float(major * std::sin(a));
        r.dsdy[i] = float(-minor * std::sin(a));
        r.dtdy[i] = float(minor * std::cos(a));
    }
    return r;
}

Image random_texture(int size) {
    return checkerboard_texture(size, 32 * size / 1024 + 1, 2);
}

Workload random_workload(int texture_size, size_t n, const std::string& dir) {
    Workload w;
    w.name = "random" + std::to_string(texture_size);
    const Image img = random_texture(texture_size);
    w.tex = std::make_shared<MipPyramid>(img);
    w.tx_path = tx_for(img, dir, "random-checker" + std::to_string(texture_size));
    w.req = random_requests(n, kRandomSeed);
    return w;
}

std::string take_bench_args(int argc, char** argv, std::vector<char*>& rest,
                            const std::vector<std::string>& valued,
                            std::vector<std::string>* values) {
    std::string dir = "/tmp/batchtex-bench";
    if (values) values->assign(valued.size(), "");
    for (int i = 0; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--dir" && i + 1 < argc) {
            dir = argv[++i];
            continue;
        }
        bool taken = false;
        for (size_t k = 0; k < valued.size() && !taken; ++k)
            if (a == valued[k] && i + 1 < argc) {
                if (values) (*values)[k] = argv[i + 1];
                ++i;
                taken = true;
            }
        if (!taken) rest.push_back(argv[i]);
    }
    ::mkdir(dir.c_str(), 0755);
    return dir;
}

double ground_plane_rmse(const Workload& w, const float* result) {
    const Image img = compose_image(w.req, result, 4, w.scene->background());
    return compare_images(img, *w.truth, 3, w.pixels.hit.data()).rmse;
}

}  // namespace batchtex::bench
