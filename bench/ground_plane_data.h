// The default ground plane's texture and hit requests (640 x 400 on the 1024^2 RGBA float
// checkerboard), built once: the workload of the stochastic and derivative benchmarks.
#pragma once

#include "batchtex/batchtex.h"

#include "report/scene.h"

namespace batchtex::bench {

struct GroundPlaneData {
    MipPyramid tex;
    RequestArrays req;  ///< compact: hits only
};

inline const GroundPlaneData& ground_plane_data() {
    static const GroundPlaneData kData = [] {
        GroundPlaneData d;
        const GroundPlane plane;
        d.tex = MipPyramid(plane.texture());
        d.req = compact_hits(plane.requests());
        return d;
    }();
    return kData;
}

}  // namespace batchtex::bench
