// The truth's pixel filter: the disc map and the progress bar.
#include "report/pixel_filter.h"

#include <cstdio>

namespace batchtex::reference {

void concentric_disc(double u, double v, double& x, double& y) noexcept {
    constexpr double kPi = 3.14159265358979323846;
    const double a = 2 * u - 1, b = 2 * v - 1;
    if (a == 0 && b == 0) {
        x = y = 0;
        return;
    }
    double r, phi;
    if (std::abs(a) > std::abs(b)) {
        r = a;
        phi = (kPi / 4) * (b / a);
    } else {
        r = b;
        phi = (kPi / 2) - (kPi / 4) * (a / b);
    }
    x = r * std::cos(phi);
    y = r * std::sin(phi);
}

void print_row_progress(const char* label, int done, int total) noexcept {
    if (done % 8 != 0 && done != total) return;
    const int bar = 40 * done / total;
    std::fprintf(stderr, "\r%s: [%.*s%*s] %3d%%", label, bar,
                 "########################################", 40 - bar, "", 100 * done / total);
    if (done == total) std::fputc('\n', stderr);
}

}  // namespace batchtex::reference
