// EnvDistribution's tables (internal: for the library, its tests and benchmarks).
#pragma once

#include <cstdint>
#include <vector>

#include "batchtex/env_sampling.h"

#include "base/env_tables.h"

namespace batchtex {

struct EnvDistribution::Impl {
    EnvBuildStats stats;
    std::vector<uint32_t> alias;  // kAliasStride words per pixel
    std::vector<float> pdf;
    std::vector<double> prob, solid_angle;
    std::vector<float> rows, radiance;
    std::vector<double> row_cdf, col_cdf;
    std::vector<uint32_t> row_thr, col_thr, col_last;  // the cdfs for the kernels (env_tables.h)
    detail::EnvTables t;                               // views of the above
};

}  // namespace batchtex
