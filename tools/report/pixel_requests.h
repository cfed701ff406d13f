// Requests at every pixel centre of a mapping with exact derivatives (GroundPlane and the
// scene-file geometries).
#pragma once

#include <cmath>
#include <limits>

#include "batchtex/requests.h"
#include "batchtex/types.h"

namespace batchtex::scene {

/// s and t are reduced in double for periodic and mirror wraps, so the float keeps its
/// precision far from the origin; pixels that miss get NaN s, t and hit = 0.
template <class Mapping>
RequestArrays pixel_requests(const Mapping& m, Wrap swrap, Wrap twrap) {
    auto reduce = [](double v, Wrap w) {
        if (w == Wrap::Periodic) return v - std::floor(v);
        if (w == Wrap::Mirror) return v - 2.0 * std::floor(0.5 * v);
        return v;
    };
    RequestArrays r;
    r.width = m.width();
    r.height = m.height();
    const size_t n = size_t(r.width) * r.height;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    r.s.assign(n, nan);
    r.t.assign(n, nan);
    r.dsdx.assign(n, 0);
    r.dtdx.assign(n, 0);
    r.dsdy.assign(n, 0);
    r.dtdy.assign(n, 0);
    r.hit.assign(n, 0);
    for (int y = 0; y < r.height; ++y)
        for (int x = 0; x < r.width; ++x) {
            const size_t i = size_t(y) * r.width + x;
            double s, t, d[4];
            if (!m.map(x + 0.5, y + 0.5, s, t) || !m.derivatives(x + 0.5, y + 0.5, d)) continue;
            r.s[i] = float(reduce(s, swrap));
            r.t[i] = float(reduce(t, twrap));
            r.dsdx[i] = float(d[0]);
            r.dtdx[i] = float(d[1]);
            r.dsdy[i] = float(d[2]);
            r.dtdy[i] = float(d[3]);
            r.hit[i] = 1;
        }
    return r;
}

}  // namespace batchtex::scene
