// Two directions perpendicular to a direction, for building differentials around it.
#pragma once

#include <cmath>

namespace batchtex::base {

/// a: a unit vector perpendicular to d (d need not be unit; in the xy plane unless d is
/// near the z axis); b = d x a, perpendicular to both, of length |d|.
inline void tangent_frame(const double d[3], double a[3], double b[3]) {
    a[0] = -d[1], a[1] = d[0], a[2] = 0;
    if (std::fabs(d[2]) > 0.9) a[0] = 0, a[1] = -d[2], a[2] = d[1];
    const double al = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    for (int k = 0; k < 3; ++k) a[k] /= al;
    b[0] = d[1] * a[2] - d[2] * a[1];
    b[1] = d[2] * a[0] - d[0] * a[2];
    b[2] = d[0] * a[1] - d[1] * a[0];
}

}  // namespace batchtex::base
