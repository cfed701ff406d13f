// sample() split in two: what is decided once per texture and options (checks, the ISA's
// kernel table, planning), and running ranges of a batch with a given result stride. The
// texture-set call uses it to run each run of requests that share a texture in place.
#pragma once

#include <cstddef>
#include <memory>

#include "batchtex/sampler.h"

#include "kernels/kernel_args.h"

namespace batchtex::detail {

class RangeSampler {
  public:
    /// Throws Error for bad options, an empty texture or nchannels < 1, as sample() does.
    RangeSampler(const MipPyramid& tex, const TextureOpt& opt, int nchannels,
                 const SampleConfig& config);
    ~RangeSampler();
    /// Requests [begin, end) of req; channel c of request i goes to result[c * stride + i].
    /// Each result is what sample() gives that request in any batch. ds, dt (both or
    /// neither, else an Error): the result's derivatives in s and t, in result's layout.
    void run(const SampleRequests& req, size_t begin, size_t end, float* result, size_t stride,
             float* ds = nullptr, float* dt = nullptr) const;
    /// The requests in ranges[0 .. nranges - 1], as run() gives them, on the calling thread:
    /// without planning, one kernel call for all the ranges (the blocks and requests that
    /// short ranges leave over run together, not as a padded block each).
    void run_ranges(const SampleRequests& req, const RequestRange* ranges, size_t nranges,
                    float* result, size_t stride, float* ds = nullptr, float* dt = nullptr) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace batchtex::detail
