// read_named_channels: channels found by name in any file OIIO reads.
#include <algorithm>

#include <OpenImageIO/imageio.h>

#include "batchtex/env_sampling.h"

namespace batchtex {

ChannelArrays read_named_channels(const std::string& filename,
                                  const std::vector<std::string>& names) {
    auto in = OIIO::ImageInput::open(filename);
    if (!in) throw Error("cannot read '" + filename + "': " + OIIO::geterror());
    const OIIO::ImageSpec spec = in->spec();
    std::vector<int> chan;
    for (const std::string& name : names) {
        auto it = std::find(spec.channelnames.begin(), spec.channelnames.end(), name);
        if (it == spec.channelnames.end())
            throw Error("cannot read '" + filename + "': no channel named '" + name + "'");
        chan.push_back(int(it - spec.channelnames.begin()));
    }
    const double bytes = double(spec.width) * spec.height * spec.nchannels * sizeof(float);
    if (spec.width < 1 || spec.height < 1 || bytes > double(size_t(8) << 30))
        throw Error("cannot read '" + filename + "': bad size " + std::to_string(spec.width) + "x" +
                    std::to_string(spec.height));
    std::vector<float> all(size_t(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, all.data()))
        throw Error("cannot read '" + filename + "': " + in->geterror());
    ChannelArrays r;
    r.width = spec.width;
    r.height = spec.height;
    const size_t n = size_t(spec.width) * spec.height;
    for (int c : chan) {
        std::vector<float> v(n);
        for (size_t i = 0; i < n; ++i) v[i] = all[i * spec.nchannels + c];
        r.channels.push_back(std::move(v));
    }
    return r;
}

}  // namespace batchtex
