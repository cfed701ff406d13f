// Texel-format benchmarks (bench_formats.cpp): registered and summarised by the main
// benchmark (bench_sample.cpp).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "batchtex/batchtex.h"

#include "workloads.h"

namespace batchtex::bench {

/// format/<workload>/<filter>/<format> on the ground plane and the 1M random requests
/// (2048^2), and format/<workload>/oiio_tx8/<mode> on an 8-bit .tx written into dir.
void register_format_benchmarks(const std::vector<Workload>& workloads, const std::string& dir,
                                Isa isa);
/// The memory table, the time and error tables, the ratios to OIIO; ns_of(name) is a
/// benchmark's ns/sample (0 if it did not run).
void print_format_summary(const std::function<double(const std::string&)>& ns_of, Isa isa);

}  // namespace batchtex::bench
