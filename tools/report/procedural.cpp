// Procedural textures of scene files (zone plate, band-limited and white noise) and the texture
// a scene asks for.
#include <algorithm>
#include <cmath>
#include <vector>

#include "batchtex/direction.h"

#include "base/rng.h"
#include "report/scene_file.h"

namespace batchtex {

Image zone_plate_texture(int size, double max_frequency) {
    if (size < 2) throw Error("zone_plate_texture: size must be >= 2");
    if (!(max_frequency > 0)) throw Error("zone_plate_texture: max_frequency must be > 0");
    // phase pi k r^2 / size has local frequency k r / size cycles/texel: k / 2 at r = size/2.
    const double k = 2.0 * max_frequency;
    Image img(size, size, 4);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const double dx = x + 0.5 - 0.5 * size, dy = y + 0.5 - 0.5 * size;
            const float v = float(0.5 + 0.5 * std::cos(kPi * k * (dx * dx + dy * dy) / size));
            float* p = img.texel(x, y);
            p[0] = p[1] = p[2] = v;
            p[3] = 1.0f;
        }
    return img;
}

Image noise_texture(int size, double band_lo, double band_hi, int waves, uint64_t seed) {
    if (size < 2) throw Error("noise_texture: size must be >= 2");
    if (!(band_lo >= 0 && band_hi >= band_lo && band_hi <= 0.5 * size))
        throw Error("noise_texture: band must satisfy 0 <= lo <= hi <= size / 2 (Nyquist)");
    if (waves < 1) throw Error("noise_texture: waves must be >= 1");
    // Integer frequency vectors (fx, fy) tile the texture; cos of an integer phase index
    // comes from one table, so the sum is exact and cheap.
    std::vector<double> table(size);
    for (int i = 0; i < size; ++i) table[i] = std::cos(2 * kPi * i / size);
    SplitMix64 rng{seed * 0x9e3779b97f4a7c15ull + 7};
    Image img(size, size, 4);
    std::vector<double> acc(size_t(size) * size);
    for (int c = 0; c < 3; ++c) {
        std::fill(acc.begin(), acc.end(), 0.0);
        for (int w = 0; w < waves; ++w) {
            int fx, fy;
            double len;
            do {  // uniform in the annulus, rejection-sampled
                fx = int(std::floor((2 * rng.uniform() - 1) * (band_hi + 1)));
                fy = int(std::floor((2 * rng.uniform() - 1) * (band_hi + 1)));
                len = std::hypot(double(fx), double(fy));
            } while (len < band_lo || len > band_hi || (fx == 0 && fy == 0));
            const int phase = int(rng.uniform() * size) % size;
            const int mx = ((fx % size) + size) % size, my = ((fy % size) + size) % size;
            for (int y = 0; y < size; ++y) {
                int idx = (int((int64_t(my) * y) % size) + phase) % size;
                double* row = acc.data() + size_t(y) * size;
                for (int x = 0; x < size; ++x) {
                    row[x] += table[idx];
                    idx += mx;
                    if (idx >= size) idx -= size;
                }
            }
        }
        // A sum of n unit cosines with random phases has standard deviation sqrt(n / 2):
        // scale so 3.3 sigma spans [0, 1].
        const double k = 0.15 / std::sqrt(0.5 * waves);
        for (size_t i = 0; i < acc.size(); ++i) img.texels[i * 4 + c] = float(0.5 + k * acc[i]);
    }
    for (size_t i = 0; i < acc.size(); ++i) img.texels[i * 4 + 3] = 1.0f;
    return img;
}

Image white_noise_texture(int size, uint64_t seed) {
    if (size < 2) throw Error("white_noise_texture: size must be >= 2");
    SplitMix64 rng{seed * 0x9e3779b97f4a7c15ull + 11};
    Image img(size, size, 4);
    for (size_t i = 0; i < img.texels.size(); i += 4) {
        for (int c = 0; c < 3; ++c) img.texels[i + c] = float(rng.uniform());
        img.texels[i + 3] = 1.0f;
    }
    return img;
}

Image sky_environment(int width, double sun, double sun_size_deg) {
    if (width < 2) throw Error("sky_environment: width must be >= 2");
    if (!(sun >= 0) || !(sun_size_deg > 0 && sun_size_deg < 180))
        throw Error("sky_environment: sun must be >= 0 and sun_size_deg in (0, 180)");
    const int height = std::max(1, width / 2);
    // The sun behind the camera's left shoulder (scenes look along +z), so the lit side faces it.
    const double sl = std::sqrt(0.45 * 0.45 + 0.55 * 0.55 + 0.7 * 0.7);
    const double sd[3] = {-0.45 / sl, 0.55 / sl, -0.7 / sl};
    const double cos_sun = std::cos(0.5 * sun_size_deg * kPi / 180);
    Image img(width, height, 3);
    for (int j = 0; j < height; ++j)
        for (int i = 0; i < width; ++i) {
            double d[3];
            latlong_to_direction((i + 0.5) / width, (j + 0.5) / height, d);
            float* p = img.texel(i, j);
            if (d[1] >= 0) {  // sky: pale at the horizon, deeper blue at the zenith
                const double k = std::sqrt(d[1]);
                p[0] = float(0.55 - 0.35 * k);
                p[1] = float(0.65 - 0.25 * k);
                p[2] = float(0.85 - 0.05 * k);
            } else {  // ground: a brown field with a soft pattern
                const double g = 0.18 + 0.06 * std::sin(14 * d[0]) * std::sin(14 * d[2]);
                p[0] = float(g * 1.1);
                p[1] = float(g * 0.9);
                p[2] = float(g * 0.6);
            }
            if (d[0] * sd[0] + d[1] * sd[1] + d[2] * sd[2] > cos_sun) {
                // About sun x the sky's mean radiance (the sky averages about 0.45).
                p[0] += float(0.45 * sun);
                p[1] += float(0.43 * sun);
                p[2] += float(0.38 * sun);
            }
        }
    return img;
}

Image procedural_texture(const TextureDesc& t) {
    switch (t.type) {
        case TextureType::Checker:
            return checkerboard_texture(t.size, t.checks, t.line_width);
        case TextureType::ZonePlate:
            return zone_plate_texture(t.size, t.max_frequency);
        case TextureType::Noise:
            return noise_texture(t.size, t.band[0], t.band[1], t.waves, t.seed);
        case TextureType::WhiteNoise:
            return white_noise_texture(t.size, t.seed);
        case TextureType::File:
            break;
    }
    throw Error("procedural_texture: texture type '" + std::string(texture_type_name(t.type)) +
                "' is not procedural");
}

MipPyramid make_texture(const SceneDesc& scene) {
    const TextureDesc& t = scene.texture;
    if (t.type != TextureType::File) return MipPyramid(procedural_texture(t));
    LoadOptions lo;
    lo.linearize_srgb = t.linearize_srgb;
    return load_texture(t.path, lo);
}

}  // namespace batchtex
