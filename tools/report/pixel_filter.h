// The truth's pixel filter, shared by every supersampled reference (textures, LEAN shading):
// a Gaussian of sigma pixels cut at radius, integrated over stratified subsamples mapped
// onto the disc (Shirley-Chiu), one SplitMix64 stream per pixel so results do not depend
// on threads or row order.
#pragma once

#include <cmath>
#include <cstdint>

#include "base/rng.h"

namespace batchtex::reference {

/// Shirley-Chiu concentric map of [0,1)^2 onto the unit disc (keeps stratification).
void concentric_disc(double u, double v, double& x, double& y) noexcept;

/// A strata grid nx * ny = samples, nx the largest divisor <= sqrt(samples).
struct Strata {
    int nx, ny;
    explicit Strata(int samples) noexcept : nx(int(std::sqrt(double(samples)))), ny(0) {
        while (nx > 1 && samples % nx != 0) --nx;
        ny = samples / nx;
    }
};

/// Calls fn(dx, dy, weight) for each subsample of pixel (x, y) of a w-wide image (offsets
/// from the pixel centre, in pixels) and returns the sum of the weights.
template <class Fn>
double for_each_subsample(const Strata& st, uint64_t seed, int x, int y, int w, double sigma,
                          double radius, Fn&& fn) {
    SplitMix64 rng{seed * 0x632be59bd9b4e019ull + uint64_t(y) * w + x};
    double wsum = 0;
    for (int j = 0; j < st.ny; ++j)
        for (int i = 0; i < st.nx; ++i) {
            double dx, dy;
            concentric_disc((i + rng.uniform()) / st.nx, (j + rng.uniform()) / st.ny, dx, dy);
            dx *= radius;
            dy *= radius;
            const double wt = std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma));
            fn(dx, dy, wt);
            wsum += wt;
        }
    return wsum;
}

/// A progress bar on stderr for `done` of `total` rows (every 8 rows and at the end).
void print_row_progress(const char* label, int done, int total) noexcept;

}  // namespace batchtex::reference
