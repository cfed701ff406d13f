// The kernels' stated tolerance against the scalar reference: one copy for the tests and
// the fuzz targets (which cannot include doctest).
#pragma once

#include "batchtex/types.h"

namespace batchtex::test {

/// The kernels' stated tolerance against the scalar reference, relative to 1 + |ref|.
inline float kernel_tolerance(Filter f) {
    switch (f) {
        case Filter::Point:
            return 0.0f;
        case Filter::EWA:
            return 2e-5f;
        default:
            return 4e-6f;
    }
}

}  // namespace batchtex::test
