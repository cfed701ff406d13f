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
    // The optional texture index: float or half holds integers exactly up to 2048.
    int tex_chan = -1;
    for (int c = 0; c < spec.nchannels; ++c)
        if (spec.channelnames[c] == "texture") {
            if (tex_chan >= 0)
                throw Error("cannot read requests '" + filename +
                            "': two channels are named 'texture'");
            tex_chan = c;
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
    if (tex_chan >= 0) {
        r.texture.resize(n);
        for (size_t i = 0; i < n; ++i) r.texture[i] = all[i * spec.nchannels + tex_chan];
    }
    r.hit.assign(n, 1);
    return r;
}

void write_request_file(const std::string& filename, const RequestArrays& req) {
    const size_t n = size_t(req.width) * req.height;
    if (req.size() != n) throw Error("write_request_file: requests are not a full grid");
    auto out = OIIO::ImageOutput::create(filename);
    if (!out) throw Error("cannot write '" + filename + "': " + OIIO::geterror());
    const bool with_texture = !req.texture.empty();
    if (with_texture && req.texture.size() != n)
        throw Error("write_request_file: the texture channel has " +
                    std::to_string(req.texture.size()) + " values for " + std::to_string(n) +
                    " requests");
    const int nc = with_texture ? 7 : 6;
    OIIO::ImageSpec spec(req.width, req.height, nc, OIIO::TypeDesc::FLOAT);
    spec.channelnames.assign(std::begin(kRequestChannels), std::end(kRequestChannels));
    if (with_texture) spec.channelnames.push_back("texture");
    std::vector<float> all(n * nc);
    const std::vector<float>* src[7] = {&req.s,    &req.t,    &req.dsdx,   &req.dtdx,
                                        &req.dsdy, &req.dtdy, &req.texture};
    for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < nc; ++k) all[i * nc + k] = (*src[k])[i];
    if (!out->open(filename, spec) || !out->write_image(OIIO::TypeDesc::FLOAT, all.data()) ||
        !out->close())
        throw Error("cannot write '" + filename + "': " + out->geterror());
}

}  // namespace batchtex
