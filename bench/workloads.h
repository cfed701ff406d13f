// Benchmark workloads: a texture, its .tx twin for OIIO, and a request set.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"

#include "report/scene.h"

namespace batchtex::bench {

struct Workload {
    std::string name;
    std::shared_ptr<const MipPyramid> tex;
    std::string tx_path;  ///< the same base image as a maketx-style .tx (for OIIO)
    RequestArrays req;    ///< compact: only requests that hit something
    // Ground-plane workloads only: what an image of the results is compared against.
    std::shared_ptr<const GroundPlane> scene;
    std::shared_ptr<const Image> truth;
    RequestArrays pixels;  ///< the full grid (for the hit mask)
};

/// The benchmark's ground plane on a texture_size^2 checker: the default scene's look.
inline GroundPlane::Params ground_plane_params(int texture_size) {
    GroundPlane::Params p;
    p.texture_size = texture_size;
    p.checks = 32 * texture_size / 1024;
    p.line_width = 2 * texture_size / 1024;
    return p;
}

/// The ground plane (640 x 400) on a texture_size^2 RGBA float checkerboard, with its
/// truth (512 subsamples, cached in dir).
Workload ground_plane_workload(int texture_size, const std::string& dir);

/// n random requests: s, t uniform in [0, 1); the major axis log-uniform in [1e-4, 1e-1]
/// (s, t units), anisotropy log-uniform in [1, 64], random orientation.
RequestArrays random_requests(size_t n, uint64_t seed);

/// The random workloads' request count and seed.
constexpr size_t kRandomRequests = 1000000;
constexpr uint64_t kRandomSeed = 12345;

/// The random workloads' texture: a size^2 RGBA float checkerboard.
Image random_texture(int size);

/// random_requests(n, kRandomSeed) on random_texture(texture_size).
Workload random_workload(int texture_size, size_t n, const std::string& dir);

/// A benchmark's own options: takes "--dir DIR" (the workload files' folder, made if
/// missing; default /tmp/batchtex-bench) and each "NAME VALUE" of `valued` out of argv,
/// and gives the rest (for benchmark::Initialize) in rest; values[k] is valued[k]'s value
/// or "" when not given.
std::string take_bench_args(int argc, char** argv, std::vector<char*>& rest,
                            const std::vector<std::string>& valued = {},
                            std::vector<std::string>* values = nullptr);

/// RMSE of results (float[4][n] of a ground-plane workload) against its truth, RGB.
double ground_plane_rmse(const Workload& w, const float* result);

}  // namespace batchtex::bench
