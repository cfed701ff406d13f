// batchtex: owned request arrays, and request files (float EXR, one request per pixel).
#pragma once

#include <string>
#include <vector>

#include "batchtex/export.h"
#include "batchtex/types.h"

namespace batchtex {

/// Requests as owned SoA arrays laid out on a width x height grid (one per pixel,
/// row-major), or a compacted subset of one (then `pixel` holds each request's pixel).
/// hit[i] = 0 marks a pixel with no request (s = t = NaN there).
struct BATCHTEX_API RequestArrays {
    int width = 0, height = 0;
    std::vector<float> s, t, dsdx, dtdx, dsdy, dtdy;
    /// Each request's texture index (channel "texture" of a request file, as float);
    /// empty when the file has no such channel.
    std::vector<float> texture;
    std::vector<unsigned char> hit;
    std::vector<size_t> pixel;

    size_t size() const { return s.size(); }
    SampleRequests view() const {
        return {s.data(), t.data(), dsdx.data(), dtdx.data(), dsdy.data(), dtdy.data(), s.size()};
    }
    size_t hit_count() const;
};

/// The channel names of a request file.
constexpr const char* kRequestChannels[6] = {"s", "t", "dsdx", "dtdx", "dsdy", "dtdy"};

/// Reads a request file: any image OIIO reads with float channels named s, t, dsdx, dtdx,
/// dsdy, dtdy in any order, and optionally "texture" (other channels are ignored). Throws
/// Error naming the file and the missing channel. Every pixel is a request (hit = 1).
BATCHTEX_API RequestArrays read_request_file(const std::string& filename);

/// Writes requests (a full grid) as a float EXR with the six channels (and "texture" when
/// req.texture is not empty).
BATCHTEX_API void write_request_file(const std::string& filename, const RequestArrays& req);

}  // namespace batchtex
