// Request files: six named float channels, one request per pixel.
#include <algorithm>

#include <OpenImageIO/imageio.h>

#include "batchtex/requests.h"

#include "image/file_check.h"

namespace batchtex {

size_t RequestArrays::hit_count() const {
    return size_t(std::count(hit.begin(), hit.end(), 1));
}

RequestArrays read_request_file(const std::string& filename) {
    detail::check_file_headers(filename);
    auto in = OIIO::ImageInput::open(filename);
    if (!in) throw Error("cannot read requests '" + filename + "': " + OIIO::geterror());
    const OIIO::ImageSpec spec = in->spec();
    int chan[6];
    for (int k = 0; k < 6; ++k) {
        auto it =
            std::find(spec.channelnames.begin(), spec.channelnames.end(), kRequestChannels[k]);
        if (it == spec.channelnames.end())
            throw Error("cannot read requests '" + filename + "': no channel named '" +
                        kRequestChannels[k] +
                        "' (a request file needs s, t, dsdx, dtdx, dsdy, dtdy)");
        chan[k] = int(it - spec.channelnames.begin());
        if (std::find(it + 1, spec.channelnames.end(), kRequestChannels[k]) !=
            spec.channelnames.end())
            throw Error("cannot read requests '" + filename + "': two channels are named '" +
                        kRequestChannels[k] + "'");
        // Coordinates and derivatives quantised to 8 or 16 bits would be silently wrong.
        const OIIO::TypeDesc type = spec.channelformat(chan[k]);
        if (type != OIIO::TypeDesc::FLOAT && type != OIIO::TypeDesc::HALF &&
            type != OIIO::TypeDesc::DOUBLE)
            throw Error("cannot read requests '" + filename + "': channel '" + kRequestChannels[k] +
                        "' holds " + type.c_str() + " values, expected float (or half)");
    }
    const double bytes = double(spec.width) * spec.height * spec.nchannels * sizeof(float);
    if (spec.width < 1 || spec.height < 1 || bytes > double(size_t(8) << 30))
        throw Error("cannot read requests '" + filename + "': bad size " +
                    std::to_string(spec.width) + "x" + std::to_string(spec.height));
    std::vector<float> all(size_t(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, all.data()))
        throw Error("cannot read requests '" + filename + "': " + in->geterror());
    RequestArrays r;
    r.width = spec.width;
    r.height = spec.height;
    const size_t n = size_t(spec.width) * spec.height;
    std::vector<float>* dst[6] = {&r.s, &r.t, &r.dsdx, &r.dtdx, &r.dsdy, &r.dtdy};
    for (int k = 0; k < 6; ++k) {
        dst[k]->resize(n);
        for (size_t i = 0; i < n; ++i) (*dst[k])[i] = all[i * spec.nchannels + chan[k]];
    }
    r.hit.assign(n, 1);
    return r;
}

void write_request_file(const std::string& filename, const RequestArrays& req) {
    const size_t n = size_t(req.width) * req.height;
    if (req.size() != n) throw Error("write_request_file: requests are not a full grid");
    auto out = OIIO::ImageOutput::create(filename);
    if (!out) throw Error("cannot write '" + filename + "': " + OIIO::geterror());
    OIIO::ImageSpec spec(req.width, req.height, 6, OIIO::TypeDesc::FLOAT);
    spec.channelnames.assign(std::begin(kRequestChannels), std::end(kRequestChannels));
    std::vector<float> all(n * 6);
    const std::vector<float>* src[6] = {&req.s, &req.t, &req.dsdx, &req.dtdx, &req.dsdy, &req.dtdy};
    for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < 6; ++k) all[i * 6 + k] = (*src[k])[i];
    if (!out->open(filename, spec) || !out->write_image(OIIO::TypeDesc::FLOAT, all.data()) ||
        !out->close())
        throw Error("cannot write '" + filename + "': " + out->geterror());
}

}  // namespace batchtex
