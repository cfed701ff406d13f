// The lookup LEAN and LEADR maps share: both hold first and second slope moments as a
// 4-channel pyramid (Bx, By, Mxx, Myy) and the cross moment Mxy as a 1-channel one, filtered
// alike and turned into lobes the same way.
#pragma once

#include <string>

#include "batchtex/lean.h"
#include "batchtex/sampler.h"

namespace batchtex::detail {

/// Both pyramids through opt's filter, then lean_finish_lobes with base variance s0.
/// Requests with no position get B = 0, M = 0: the flat base lobe. `what` names the map
/// in the error for an empty one.
inline void lookup_moment_lobes(const MipPyramid& moments, const MipPyramid& cross, float s0,
                                const char* what, const TextureOpt& opt, const SampleRequests& req,
                                LeanLobes& out, const SampleConfig& config) {
    if (moments.nlevels() == 0) throw Error(std::string(what) + ": lookup on an empty map");
    out.resize(req.n);
    if (req.n == 0) return;
    TextureOpt o = opt;
    o.fill = 0.0f;
    sample(moments, o, req, 4, out.channel(0), config);
    sample(cross, o, req, 1, out.channel(4), config);
    lean_finish_lobes(out, s0, config.isa);
}

}  // namespace batchtex::detail
