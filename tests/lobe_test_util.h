// Helpers shared by the LEAN and LEADR tests: a hemisphere quadrature grid and lobe arrays.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "batchtex/lean.h"

namespace batchtex::test {

constexpr double kPiD = 3.14159265358979323846;

/// A midpoint grid over the hemisphere in (theta, phi): directions and their solid-angle
/// weights sin(theta) dtheta dphi.
struct HemiGrid {
    std::vector<float> x, y, z;
    std::vector<double> w;
    HemiGrid(int nt, int np) {
        for (int i = 0; i < nt; ++i)
            for (int j = 0; j < np; ++j) {
                const double th = (i + 0.5) * (kPiD / 2) / nt, ph = (j + 0.5) * 2 * kPiD / np;
                x.push_back(float(std::sin(th) * std::cos(ph)));
                y.push_back(float(std::sin(th) * std::sin(ph)));
                z.push_back(float(std::cos(th)));
                w.push_back(std::sin(th) * (kPiD / 2 / nt) * (2 * kPiD / np));
            }
    }
    size_t size() const { return x.size(); }
    DirectionsView view() const { return {x.data(), y.data(), z.data(), x.size()}; }
    /// Sum of w * f * g(direction k).
    template <class G>
    double integrate(const std::vector<float>& f, G&& g) const {
        double sum = 0;
        for (size_t k = 0; k < f.size(); ++k) sum += w[k] * f[k] * g(k);
        return sum;
    }
};

/// n copies of one lobe (bx, by, sxx, syy, sxy).
inline LeanLobes repeated_lobe(const float (&li)[5], size_t n) {
    LeanLobes lobes;
    lobes.resize(n);
    for (int c = 0; c < 5; ++c) std::fill(lobes.channel(c), lobes.channel(c) + n, li[c]);
    return lobes;
}

}  // namespace batchtex::test
