// Samples a constant texture through the installed batchtex; exit status 0 iff every
// channel of the result is the constant.
#include <batchtex/batchtex.h>
#include <cstdio>
#include <vector>

int main() {
    const float value[4] = {0.25f, 0.5f, 0.75f, 1.0f};
    batchtex::Image img(4, 4, 4);
    for (size_t i = 0; i < img.texels.size(); ++i) img.texels[i] = value[i % 4];
    const batchtex::MipPyramid tex(img);

    const float s = 0.3f, t = 0.6f, dsdx = 0.01f, dtdx = 0.0f, dsdy = 0.0f, dtdy = 0.01f;
    const batchtex::SampleRequests req{&s, &t, &dsdx, &dtdx, &dsdy, &dtdy, 1};
    batchtex::TextureOpt opt;  // trilinear, periodic
    std::vector<float> result(4, -1.0f);
    batchtex::sample(tex, opt, req, 4, result.data(), batchtex::SampleConfig{1});

    int bad = 0;
    for (int c = 0; c < 4; ++c)
        if (result[c] != value[c]) {
            std::fprintf(stderr, "channel %d: got %.9g, expected %.9g\n", c, result[c], value[c]);
            ++bad;
        }
    std::printf("batchtex %s consumer: %s\n", BATCHTEX_VERSION_STRING, bad ? "FAILED" : "ok");
    return bad ? 1 : 0;
}
