// Helpers shared by the tests: textures, random requests, one-request sampling.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include <doctest/doctest.h>

#include "batchtex/batchtex.h"

#include "base/rng.h"
#include "doctest_strings.h"
#include "kernel_tolerance.h"

namespace batchtex::test {

/// True in the opt-in full-size run (ctest -L full sets BATCHTEX_TEST_FULL=1): statistical
/// tests then repeat with more seeds or samples.
inline bool full_size() {
    const char* v = std::getenv("BATCHTEX_TEST_FULL");
    return v && std::string(v) == "1";
}

/// Deterministic generator for fixed-seed test inputs.
struct Rng : SplitMix64 {
    explicit Rng(uint64_t seed) : SplitMix64{seed} {}
    using SplitMix64::uniform;
    double uniform(double a, double b) { return a + (b - a) * uniform(); }
    /// log-uniform in [a, b], a > 0
    double log_uniform(double a, double b) { return a * std::exp(std::log(b / a) * uniform()); }
};

/// The four derivatives of one request.
struct Footprint4 {
    float dsdx, dtdx, dsdy, dtdy;
};

/// Requests as owned SoA arrays, built one at a time.
/// A texel format to store a test pyramid in, with its sRGB channels (bit c: channel c).
struct FormatCase {
    TexelFormat format;
    unsigned srgb;
    const char* name;
};

struct Requests {
    std::vector<float> s, t, dsdx, dtdx, dsdy, dtdy;
    void add(float s_, float t_, float a, float b, float c, float d) {
        s.push_back(s_), t.push_back(t_), dsdx.push_back(a), dtdx.push_back(b), dsdy.push_back(c),
            dtdy.push_back(d);
    }
    /// An isotropic footprint of d along both axes.
    void add(float s_, float t_, float d) { add(s_, t_, d, 0, 0, d); }
    void add(float s_, float t_, const Footprint4& f) {
        add(s_, t_, f.dsdx, f.dtdx, f.dsdy, f.dtdy);
    }
    size_t size() const { return s.size(); }
    void resize(size_t n) {
        for (auto* v : {&s, &t, &dsdx, &dtdx, &dsdy, &dtdy}) v->resize(n);
    }
    /// Derivative k: dsdx, dtdx, dsdy, dtdy.
    std::vector<float>& d(int k) {
        std::vector<float>* v[4] = {&dsdx, &dtdx, &dsdy, &dtdy};
        return *v[k];
    }
    const std::vector<float>& d(int k) const { return const_cast<Requests*>(this)->d(k); }
    SampleRequests view() const {
        return {s.data(), t.data(), dsdx.data(), dtdx.data(), dsdy.data(), dtdy.data(), s.size()};
    }
};

/// One thread on one ISA: what the ISA-comparing tests run.
inline SampleConfig config_for(Isa isa) {
    SampleConfig c;
    c.threads = 1;
    c.isa = isa;
    return c;
}

/// A random footprint: log-uniform major axis in [smin, smax] (s, t units), anisotropy
/// log-uniform in [1, max_aniso], random orientation, x and y randomly swapped (so the
/// determinant takes both signs).
inline Footprint4 random_footprint(Rng& rng, double smin, double smax, double max_aniso) {
    const double major = rng.log_uniform(smin, smax);
    const double minor = major / rng.log_uniform(1.0, max_aniso);
    const double a = rng.uniform(0, 6.283185307);
    const double c = std::cos(a), s = std::sin(a);
    Footprint4 f{float(major * c), float(major * s), float(-minor * s), float(minor * c)};
    if (rng.uniform() < 0.5) f = {f.dsdy, f.dtdy, f.dsdx, f.dtdx};
    return f;
}

/// An image of uniform random texels in [0, 1).
inline Image random_image(int w, int h, int nc, uint64_t seed) {
    Image img(w, h, nc);
    Rng rng(seed);
    for (float& v : img.texels) v = float(rng.uniform());
    return img;
}

inline Image constant_image(int w, int h, int nc, const float* value) {
    Image img(w, h, nc);
    for (size_t i = 0; i < img.texels.size(); ++i) img.texels[i] = value[i % nc];
    return img;
}

/// One request through the batch API (what users call), nc = texture channels.
inline std::vector<float> sample1(const MipPyramid& tex, const TextureOpt& opt, float s, float t,
                                  float dsdx, float dtdx, float dsdy, float dtdy) {
    std::vector<float> out(tex.nchannels());
    SampleRequests r{&s, &t, &dsdx, &dtdx, &dsdy, &dtdy, 1};
    sample(tex, opt, r, tex.nchannels(), out.data(), SampleConfig{1, active_isa()});
    return out;
}

/// A scratch file name unique to this process: ctest runs the suite several times at once.
inline std::string tmp_path(const std::string& name) {
    return std::string(BATCHTEX_TEST_TMP) + "/" + std::to_string(::getpid()) + "_" + name;
}

/// The message of the batchtex::Error fn throws ("" and a failed check if it throws
/// nothing or something else).
template <class Fn>
std::string error_of(Fn&& fn) {
    try {
        fn();
    } catch (const Error& e) {
        return e.what();
    } catch (const std::exception& e) {
        FAIL_CHECK("not a batchtex::Error: " << e.what());
        return {};
    }
    FAIL_CHECK("no exception");
    return {};
}

inline bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

inline std::string read_text(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// Runs a shell command; its exit code (-1 if it did not exit normally).
inline int run(const std::string& cmd) {
    const int status = std::system(cmd.c_str());
    if (status == -1 || !WIFEXITED(status)) return -1;
    return WEXITSTATUS(status);
}

/// A path quoted for the shell.
inline std::string q(const std::string& s) {
    return "'" + s + "'";
}

}  // namespace batchtex::test
