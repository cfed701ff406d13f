// Scene files: JSON (nlohmann-json), validated key by key.
//
// Schema (every key optional unless marked; unknown keys are errors; // and /* */
// comments are allowed). Lengths are world units, angles degrees, +y up.
//
//   name             string                      (default: the file name without .json)
//   image            { width: 640, height: 400 }
//   camera           { position: [0, 1, 0],
//                      look_at: [x, y, z]  -- or --  pitch_deg: 20 (down), yaw_deg: 0,
//                      vfov_deg: 60 }              (screen_quad ignores the camera)
//   geometry         { type: REQUIRED one of
//                        "infinite_plane"  the plane y = 0; s along x, t along z
//                        "tilted_plane"    point: [x, y, z], normal: [x, y, z]
//                          both planes: period (world units per repeat) or
//                          magnification: 4 (texel size in pixels at the bottom centre),
//                          texture_rotation_deg: 0
//                        "sphere"          center: [0, 1, 4], radius: 1, repeats: [4, 2]
//                        "screen_quad"     texels_per_pixel: 1, center: [0.5, 0.5] (s, t
//                                          at the image centre), texture_rotation_deg: 0 }
//   texture          { type: REQUIRED one of
//                        "checker"     size: 1024, checks: 32, line_width: 2
//                        "zone_plate"  size: 1024, max_frequency: 0.5 (cycles/texel at
//                                      the middle of each edge)
//                        "noise"       size: 512, band: [4, 64] (cycles per side),
//                                      waves: 48, seed: 1
//                        "white_noise" size: 512, seed: 1 (each texel's R, G, B
//                                      uniform in [0, 1), independent)
//                        "file"        path: REQUIRED (relative to the scene file),
//                                      linearize_srgb: true }
//   texture_options  { wrap: "periodic" | swrap: ..., twrap: ... }
//                      (black | clamp | periodic | mirror)
//   background       [r, g, b] or [r, g, b, a]  (default: the texture's mean)
//   normal_map       { type: "bumps" (size: 512, seed: 1) | "file" (path, flip_y: false),
//                      roughness: 0.05, f0: 0.9, light_direction: [0, 0.25, 1] (toward
//                      the light, y > 0), irradiance: 0.25 }
//                      LEAN shading; only on an infinite_plane seen by a pitch
//                      camera at [0, h, 0]
//   environment      { type: "sky" (width: 512, sun: 1000, sun_size_deg: 2) | "file"
//                      (path: a lat-long or cube map), samples: 16, intensity: 1 }
//                      image-based lighting
//   shading          { type: "threshold" (level: 0.5) | "power" (exponent: 32) }
//                      a nonlinear function of every texture channel: rows shade the
//                      filtered texture (stochastic rows: each draw), the truth shades
//                      every subsample
//   truth            { samples: 512, seed: 1 }
//   timing           { repeat: 5 }   timing runs per row; the median is reported
//   runs             [ "point", "ewa", "auto:ewa",
//                      { filter: REQUIRED, norm: "auto", anisotropic: 16, lod_bias: 0,
//                        mipmap: true, isa: "auto", threads: 1,
//                        stochastic: K (stochastic filtering, K draws per pixel) }, ... ]
//                      (default: every filter, then auto:ewa)
//
// Errors read "FILE:LINE: KEY: what is wrong" with KEY a path such as runs[2].filter.
// Syntax errors come from nlohmann's parser with its byte offset turned into a line and
// column; semantic errors find their line in an index of every key path in the text.
#include "report/scene_file.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <sys/stat.h>

namespace batchtex {

namespace {

using nlohmann::json;

// The line of every value (for object members: of its key) by path, e.g. "runs[2].filter".
// The text is valid JSON (nlohmann parsed it), comments aside.
std::map<std::string, int> index_lines(const std::string& text) {
    struct Frame {
        bool obj;
        std::string key;
        int idx;
        bool expect_key;
    };
    std::map<std::string, int> lines;
    std::vector<Frame> st;
    auto path = [&] {
        std::string p;
        for (const Frame& f : st) {
            if (f.obj)
                p += (p.empty() ? "" : ".") + f.key;
            else
                p += "[" + std::to_string(f.idx) + "]";
        }
        return p;
    };
    int line = 1;
    const size_t n = text.size();
    auto skip_string = [&](size_t i) {  // i at the opening quote; returns past the closing one
        for (++i; i < n && text[i] != '"'; ++i)
            if (text[i] == '\\') ++i;
        return i + 1;
    };
    for (size_t i = 0; i < n;) {
        const char c = text[i];
        if (c == '\n') {
            ++line, ++i;
            continue;
        }
        if (c == ' ' || c == '\t' || c == '\r' || c == ':') {
            ++i;
            continue;
        }
        if (c == '/' && i + 1 < n && text[i + 1] == '/') {
            while (i < n && text[i] != '\n') ++i;
            continue;
        }
        if (c == '/' && i + 1 < n && text[i + 1] == '*') {
            for (i += 2; i + 1 < n && !(text[i] == '*' && text[i + 1] == '/'); ++i)
                if (text[i] == '\n') ++line;
            i += 2;
            continue;
        }
        if (c == ',') {
            if (!st.empty()) {
                if (st.back().obj)
                    st.back().expect_key = true;
                else
                    ++st.back().idx;
            }
            ++i;
            continue;
        }
        if (c == '}' || c == ']') {
            if (!st.empty()) st.pop_back();
            ++i;
            continue;
        }
        if (!st.empty() && st.back().obj && st.back().expect_key && c == '"') {
            const size_t e = skip_string(i);
            // Best effort: this scanner only maps keys to lines, and where it reads a key
            // that the JSON parser reads otherwise (e.g. a quote inside a comment), the raw
            // text will do (a json::exception here escaped parse_scene: scene fuzz target).
            try {
                st.back().key = json::parse(text.substr(i, e - i)).get<std::string>();
            } catch (const json::exception&) {
                st.back().key = text.substr(i, e - i);
            }
            st.back().expect_key = false;
            lines.emplace(path(), line);
            i = e;
            continue;
        }
        // A value starts here.
        if (!st.empty() && !st.back().obj) lines.emplace(path(), line);
        if (c == '{') {
            st.push_back({true, "", 0, true});
            ++i;
        } else if (c == '[') {
            st.push_back({false, "", 0, false});
            ++i;
        } else if (c == '"') {
            i = skip_string(i);
        } else {
            // A bare value (number, literal or junk) up to a delimiter. strchr finds the
            // terminating NUL too, so a NUL byte is not a delimiter; and a value always
            // advances (a lone '/' is not a comment): both looped forever (scene fuzz target).
            const size_t start = i;
            while (i < n && (text[i] == '\0' || !std::strchr(",}] \t\r\n/", text[i]))) ++i;
            if (i == start) ++i;
        }
    }
    return lines;
}

std::string type_of(const json& j) {
    if (j.is_string()) return "string " + j.dump();
    if (j.is_boolean()) return "boolean " + j.dump();
    if (j.is_number()) return "number " + j.dump();
    if (j.is_array()) return "an array";
    if (j.is_object()) return "an object";
    return "null";
}

struct Ctx {
    std::string file;
    std::map<std::string, int> lines;

    [[noreturn]] void fail(const std::string& path, const std::string& msg) const {
        // The line of the path, else of its nearest parent that has one.
        std::string p = path;
        int line = 0;
        while (true) {
            auto it = lines.find(p);
            if (it != lines.end()) {
                line = it->second;
                break;
            }
            const size_t cut = p.find_last_of(".[");
            if (cut == std::string::npos || cut == 0) break;
            p = p.substr(0, cut);
        }
        throw Error(file + (line ? ":" + std::to_string(line) : std::string()) + ": " +
                    (path.empty() ? std::string("scene") : path) + ": " + msg);
    }
};

// One JSON object being read: every key asked for is known; finish() rejects the rest.
class Obj {
  public:
    Obj(const Ctx& ctx, const json& j, std::string path)
        : ctx_(ctx), j_(j), path_(std::move(path)) {
        if (!j.is_object()) ctx_.fail(path_, "expected an object, got " + type_of(j));
    }
    std::string sub(const std::string& key) const {
        return path_.empty() ? key : path_ + "." + key;
    }
    bool has(const std::string& key) {
        known_.insert(key);
        return j_.contains(key);
    }
    const json& at(const std::string& key) {
        known_.insert(key);
        return j_.at(key);
    }
    [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
        ctx_.fail(key.empty() ? path_ : sub(key), msg);
    }

    double number(const std::string& key, double def, double lo, double hi) {
        if (!has(key)) return def;
        const json& v = j_.at(key);
        if (!v.is_number()) fail(key, "expected a number, got " + type_of(v));
        const double x = v.get<double>();
        if (!(x >= lo && x <= hi))
            fail(key, v.dump() + " is out of range [" + fmt(lo) + ", " + fmt(hi) + "]");
        return x;
    }
    int integer(const std::string& key, int def, int lo, int hi) {
        if (!has(key)) return def;
        const json& v = j_.at(key);
        if (!v.is_number_integer()) fail(key, "expected an integer, got " + type_of(v));
        const int64_t x = v.get<int64_t>();
        if (x < lo || x > hi)
            fail(key, v.dump() + " is out of range [" + std::to_string(lo) + ", " +
                          std::to_string(hi) + "]");
        return int(x);
    }
    bool boolean(const std::string& key, bool def) {
        if (!has(key)) return def;
        const json& v = j_.at(key);
        if (!v.is_boolean()) fail(key, "expected true or false, got " + type_of(v));
        return v.get<bool>();
    }
    std::string string(const std::string& key, const std::string& def) {
        if (!has(key)) return def;
        const json& v = j_.at(key);
        if (!v.is_string()) fail(key, "expected a string, got " + type_of(v));
        return v.get<std::string>();
    }
    std::string required_string(const std::string& key) {
        if (!has(key)) fail("", "missing required key '" + key + "'");
        return string(key, "");
    }
    template <size_t N>
    std::array<double, N> vec(const std::string& key, std::array<double, N> def) {
        if (!has(key)) return def;
        const json& v = j_.at(key);
        if (!v.is_array() || v.size() != N)
            fail(key, "expected an array of " + std::to_string(N) + " numbers, got " + type_of(v));
        std::array<double, N> r;
        for (size_t i = 0; i < N; ++i) {
            if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
                ctx_.fail(sub(key) + "[" + std::to_string(i) + "]",
                          "expected a finite number, got " + type_of(v[i]));
            r[i] = v[i].get<double>();
        }
        return r;
    }
    // Names the choice and lists the allowed ones.
    template <class F>
    auto choice(const std::string& key, const std::string& def, const char* allowed, F&& parse) {
        const std::string v = string(key, def);
        try {
            return parse(v);
        } catch (const Error&) {
            fail(key, "'" + v + "' is not one of " + allowed);
        }
    }
    void finish(const std::string& what = "") const {
        for (auto it = j_.begin(); it != j_.end(); ++it)
            if (!known_.count(it.key())) {
                std::string list;
                for (const std::string& k : known_) list += (list.empty() ? "" : ", ") + k;
                fail(it.key(), "unknown key" + (what.empty() ? std::string() : " for " + what) +
                                   " (known: " + list + ")");
            }
    }

  private:
    static std::string fmt(double v) {
        std::ostringstream o;
        o << v;
        return o.str();
    }
    const Ctx& ctx_;
    const json& j_;
    std::string path_;
    std::set<std::string> known_;
};

std::string folder_of(const std::string& file) {
    const size_t slash = file.rfind('/');
    return slash == std::string::npos ? std::string() : file.substr(0, slash + 1);
}

std::string resolve(const std::string& file, const std::string& path) {
    if (path.empty() || path[0] == '/') return path;
    return folder_of(file) + path;
}

bool exists(const std::string& f) {
    struct stat st;
    return ::stat(f.c_str(), &st) == 0;
}

void read_camera(Obj o, CameraDesc& c) {
    c.position = o.vec<3>("position", c.position);
    if (o.has("look_at")) {
        if (o.has("pitch_deg") || o.has("yaw_deg"))
            o.fail("look_at", "give either look_at or pitch_deg / yaw_deg, not both");
        c.look_at = o.vec<3>("look_at", {});
    }
    c.pitch_deg = o.number("pitch_deg", c.pitch_deg, -89.9, 89.9);
    c.yaw_deg = o.number("yaw_deg", c.yaw_deg, -360, 360);
    c.vfov_deg = o.number("vfov_deg", c.vfov_deg, 0.01, 179);
    o.finish();
}

void read_plane_scale(Obj& o, GeometryDesc& g) {
    if (o.has("period") && o.has("magnification"))
        o.fail("period", "give either period or magnification, not both");
    g.period = o.number("period", 0.0, 1e-9, 1e12);
    g.magnification = o.number("magnification", g.magnification, 1e-6, 1e6);
    g.texture_rotation_deg = o.number("texture_rotation_deg", 0.0, -360, 360);
}

void read_geometry(Obj o, GeometryDesc& g) {
    const std::string type = o.required_string("type");
    if (type == "infinite_plane") {
        g.type = GeometryType::InfinitePlane;
        read_plane_scale(o, g);
    } else if (type == "tilted_plane") {
        g.type = GeometryType::TiltedPlane;
        g.point = o.vec<3>("point", g.point);
        g.normal = o.vec<3>("normal", g.normal);
        if (g.normal[0] == 0 && g.normal[1] == 0 && g.normal[2] == 0)
            o.fail("normal", "must not be [0, 0, 0]");
        read_plane_scale(o, g);
    } else if (type == "sphere") {
        g.type = GeometryType::Sphere;
        g.center = o.vec<3>("center", g.center);
        g.radius = o.number("radius", g.radius, 1e-9, 1e12);
        g.repeats = o.vec<2>("repeats", g.repeats);
        if (!(g.repeats[0] > 0 && g.repeats[1] > 0)) o.fail("repeats", "both must be > 0");
    } else if (type == "screen_quad") {
        g.type = GeometryType::ScreenQuad;
        g.texels_per_pixel = o.number("texels_per_pixel", g.texels_per_pixel, 1e-6, 1e6);
        g.quad_center = o.vec<2>("center", g.quad_center);
        g.texture_rotation_deg = o.number("texture_rotation_deg", 0.0, -360, 360);
    } else {
        o.fail(
            "type",
            "'" + type + "' is not a geometry (infinite_plane, tilted_plane, sphere, screen_quad)");
    }
    o.finish("geometry type " + type);
}

void read_texture(Obj o, TextureDesc& t, const std::string& file) {
    const std::string type = o.required_string("type");
    if (type == "checker") {
        t.type = TextureType::Checker;
        t.size = o.integer("size", 1024, 2, 16384);
        t.checks = o.integer("checks", 32, 1, t.size);
        t.line_width = o.integer("line_width", 2, 0, t.size);
    } else if (type == "zone_plate") {
        t.type = TextureType::ZonePlate;
        t.size = o.integer("size", 1024, 2, 16384);
        t.max_frequency = o.number("max_frequency", 0.5, 1e-6, 1e3);
    } else if (type == "noise") {
        t.type = TextureType::Noise;
        t.size = o.integer("size", 512, 2, 16384);
        t.band = o.vec<2>("band", t.band);
        if (!(t.band[0] >= 0 && t.band[1] >= t.band[0] && t.band[1] >= 1 &&
              t.band[1] <= 0.5 * t.size))
            o.fail("band", "[" + std::to_string(t.band[0]) + ", " + std::to_string(t.band[1]) +
                               "] must satisfy 0 <= lo <= hi, 1 <= hi <= size / 2 = " +
                               std::to_string(t.size / 2));
        t.waves = o.integer("waves", 48, 1, 4096);
        t.seed = uint64_t(o.integer("seed", 1, 0, 1 << 30));
    } else if (type == "white_noise") {
        t.type = TextureType::WhiteNoise;
        t.size = o.integer("size", 512, 2, 16384);
        t.seed = uint64_t(o.integer("seed", 1, 0, 1 << 30));
    } else if (type == "file") {
        t.type = TextureType::File;
        const std::string p = o.required_string("path");
        t.path = resolve(file, p);
        if (!exists(t.path))
            o.fail("path", "'" + p + "': no such file (looked for " + t.path + ")");
        t.linearize_srgb = o.boolean("linearize_srgb", true);
    } else {
        o.fail(
            "type",
            "'" + type + "' is not a texture type (checker, zone_plate, noise, white_noise, file)");
    }
    o.finish("texture type " + type);
}

void read_normal_map(Obj o, NormalMapDesc& n, const std::string& file) {
    n.type = o.string("type", n.type);
    if (n.type == "file") {
        const std::string p = o.required_string("path");
        n.path = resolve(file, p);
        if (!exists(n.path))
            o.fail("path", "'" + p + "': no such file (looked for " + n.path + ")");
        n.flip_y = o.boolean("flip_y", n.flip_y);
    } else if (n.type == "bumps") {
        n.size = o.integer("size", n.size, 8, 16384);
        n.seed = uint64_t(o.integer("seed", 1, 0, 1 << 30));
    } else {
        o.fail("type", "'" + n.type + "' is not a normal-map type (bumps, file)");
    }
    n.roughness = o.number("roughness", n.roughness, 0, 10);
    n.f0 = o.number("f0", n.f0, 0, 1);
    n.light_direction = o.vec<3>("light_direction", n.light_direction);
    if (!(n.light_direction[1] > 0))
        o.fail("light_direction", "must point above the plane (y > 0)");
    n.irradiance = o.number("irradiance", n.irradiance, 0, 1e9);
    o.finish("normal_map type " + n.type);
}

void read_environment(Obj o, EnvironmentDesc& e, const std::string& file) {
    e.type = o.string("type", e.type);
    if (e.type == "file") {
        const std::string p = o.required_string("path");
        e.path = resolve(file, p);
        if (!exists(e.path))
            o.fail("path", "'" + p + "': no such file (looked for " + e.path + ")");
    } else if (e.type == "sky") {
        e.width = o.integer("width", e.width, 8, 16384);
        e.sun = o.number("sun", e.sun, 0, 1e9);
        e.sun_size_deg = o.number("sun_size_deg", e.sun_size_deg, 0.01, 179);
    } else {
        o.fail("type", "'" + e.type + "' is not an environment type (sky, file)");
    }
    e.samples = o.integer("samples", e.samples, 1, 65536);
    e.intensity = o.number("intensity", e.intensity, 0, 1e9);
    o.finish("environment type " + e.type);
}

RunSpec read_run(const Ctx& ctx, const json& j, const std::string& path) {
    RunSpec r;
    auto set_filter = [&](const std::string& name, const std::string& at) {
        std::string f = name == "auto" ? "auto:ewa" : name;
        if (f.rfind("auto:", 0) == 0) {
            r.opt.auto_filter = true;
            f = f.substr(5);
        }
        try {
            r.opt.filter = parse_filter(f);
        } catch (const Error&) {
            ctx.fail(at, "'" + name +
                             "' is not a filter (point, bilinear, bicubic, trilinear, aniso, ewa, "
                             "auto, auto:NAME)");
        }
    };
    if (j.is_string()) {
        set_filter(j.get<std::string>(), path);
        return r;
    }
    Obj o(ctx, j, path);
    if (!o.has("filter")) o.fail("", "missing required key 'filter'");
    set_filter(o.string("filter", ""), o.sub("filter"));
    r.opt.norm = o.choice("norm", "auto", "auto, max_abs, rms, det, svd",
                          [](const std::string& v) { return parse_norm(v); });
    r.opt.anisotropic = float(o.number("anisotropic", 16, 1, 64));
    r.opt.lod_bias = float(o.number("lod_bias", 0, -16, 16));
    r.opt.mipmap = o.boolean("mipmap", true);
    r.isa = o.choice("isa", "auto", "auto, scalar, sse4, avx2, avx512",
                     [](const std::string& v) { return parse_isa(v); });
    if (r.isa != Isa::Auto && int(r.isa) > int(detected_isa()))
        o.fail("isa", std::string("'") + isa_name(r.isa) +
                          "' is not supported by this CPU (best: " + isa_name(detected_isa()) +
                          ")");
    r.threads = o.integer("threads", 1, 0, 256);
    r.stochastic = o.integer("stochastic", 0, 1, 4096);
    r.storage =
        o.choice("storage", "", "float, half, uint16, uint8, uint8srgb", [](const std::string& v) {
            // The texel formats' names (parse_texel_format throws for others).
            if (!v.empty() && v != "uint8srgb") parse_texel_format(v);
            return v;
        });
    if (r.stochastic > 0 && (r.opt.filter == Filter::Bicubic || r.opt.auto_filter))
        o.fail("stochastic", std::string("no stochastic variant of ") +
                                 (r.opt.auto_filter ? "auto routing" : "bicubic") +
                                 " (point, bilinear, trilinear, aniso, ewa)");
    o.finish("a run");
    return r;
}

std::string stem_of(const std::string& file) {
    std::string b = file.substr(file.rfind('/') == std::string::npos ? 0 : file.rfind('/') + 1);
    const size_t dot = b.rfind('.');
    return dot == std::string::npos ? b : b.substr(0, dot);
}

std::string line_col(const std::string& text, size_t byte) {
    int line = 1, col = 1;
    for (size_t i = 0; i < byte && i < text.size(); ++i) {
        if (text[i] == '\n')
            ++line, col = 1;
        else
            ++col;
    }
    return std::to_string(line) + ":" + std::to_string(col);
}

}  // namespace

const char* geometry_name(GeometryType g) noexcept {
    switch (g) {
        case GeometryType::InfinitePlane:
            return "infinite_plane";
        case GeometryType::TiltedPlane:
            return "tilted_plane";
        case GeometryType::Sphere:
            return "sphere";
        case GeometryType::ScreenQuad:
            return "screen_quad";
    }
    return "?";
}

const char* texture_type_name(TextureType t) noexcept {
    switch (t) {
        case TextureType::Checker:
            return "checker";
        case TextureType::ZonePlate:
            return "zone_plate";
        case TextureType::Noise:
            return "noise";
        case TextureType::WhiteNoise:
            return "white_noise";
        case TextureType::File:
            return "file";
    }
    return "?";
}

float ShadingDesc::operator()(float v) const {
    if (type == Type::Power) return float(std::pow(std::max(double(v), 0.0), exponent));
    return v > float(level) ? 1.0f : 0.0f;
}

const char* ShadingDesc::name() const noexcept {
    return type == Type::Power ? "power" : "threshold";
}

std::string RunSpec::label() const {
    std::string l = std::string(opt.auto_filter ? "auto:" : "") + filter_name(opt.filter);
    if (stochastic > 0) l = "stochastic " + l;
    std::ostringstream o;
    if (opt.norm != LevelNorm::Auto) o << " norm=" << norm_name(opt.norm);
    if (opt.anisotropic != 16.0f) o << " a=" << opt.anisotropic;
    if (opt.lod_bias != 0.0f) o << " bias=" << opt.lod_bias;
    if (!opt.mipmap) o << " nomip";
    if (isa != Isa::Auto) o << " isa=" << isa_name(isa);
    if (threads != 1) o << " t=" << threads;
    if (!storage.empty()) o << " storage=" << storage;
    if (stochastic > 0) o << ", " << stochastic << " spp";
    return l + o.str();
}

std::string RunSpec::settings() const {
    std::ostringstream o;
    o << "norm=" << norm_name(opt.norm) << " aniso=" << opt.anisotropic << " bias=" << opt.lod_bias
      << " mipmap=" << (opt.mipmap ? 1 : 0) << " isa=" << isa_name(isa) << " threads=" << threads;
    if (stochastic > 0) o << " stochastic=" << stochastic;
    if (!storage.empty()) o << " storage=" << storage;
    return o.str();
}

std::vector<RunSpec> default_runs() {
    std::vector<RunSpec> runs;
    for (Filter f : kAllFilters) {
        RunSpec r;
        r.opt.filter = f;
        runs.push_back(r);
    }
    RunSpec a;
    a.opt.filter = Filter::EWA;
    a.opt.auto_filter = true;
    runs.push_back(a);
    // Trilinear on the texture held as half and as 8-bit sRGB codes.
    for (const char* storage : {"half", "uint8srgb"}) {
        RunSpec s;
        s.opt.filter = Filter::Trilinear;
        s.storage = storage;
        runs.push_back(s);
    }
    return runs;
}

std::string SceneDesc::key() const {
    json k;
    k["image"] = {width, height};
    const GeometryDesc& g = geometry;
    k["geometry"] = {geometry_name(g.type),
                     g.point,
                     g.normal,
                     g.texture_rotation_deg,
                     g.period,
                     g.magnification,
                     g.center,
                     g.radius,
                     g.repeats,
                     g.texels_per_pixel,
                     g.quad_center};
    if (g.type != GeometryType::ScreenQuad)
        k["camera"] = {camera.position, camera.look_at ? json(*camera.look_at) : json(nullptr),
                       camera.pitch_deg, camera.yaw_deg, camera.vfov_deg};
    const TextureDesc& t = texture;
    k["texture"] = {texture_type_name(t.type),
                    t.size,
                    t.checks,
                    t.line_width,
                    t.max_frequency,
                    t.band,
                    t.waves,
                    t.seed,
                    t.path,
                    t.linearize_srgb};
    k["wrap"] = {wrap_name(swrap), wrap_name(twrap)};
    k["background"] = background;
    if (normal_map)
        k["normal_map"] = {normal_map->type,      normal_map->path,
                           normal_map->flip_y,    normal_map->size,
                           normal_map->seed,      normal_map->roughness,
                           normal_map->f0,        normal_map->light_direction,
                           normal_map->irradiance};
    if (environment)
        k["environment"] = {environment->type,     environment->path,         environment->width,
                            environment->sun,      environment->sun_size_deg, environment->samples,
                            environment->intensity};
    if (shading) k["shading"] = {shading->name(), shading->level, shading->exponent};
    k["truth"] = {truth_samples, truth_seed};
    return k.dump();
}

SceneDesc parse_scene(const std::string& text, const std::string& file) {
    json root;
    try {
        root = json::parse(text, nullptr, true, /*ignore_comments=*/true);
    } catch (const json::parse_error& e) {
        std::string what = e.what();
        // "[json.exception.parse_error.101] parse error at line 3, column 5: syntax error ..."
        const size_t colon = what.find(": ");
        if (colon != std::string::npos) what = what.substr(colon + 2);
        throw Error(file + ":" + line_col(text, e.byte ? e.byte - 1 : 0) +
                    ": JSON syntax error: " + what);
    } catch (const json::exception& e) {
        // The parser's other errors, e.g. "[json.exception.out_of_range.406] number overflow
        // parsing '1E400'": no position, the message names the text.
        std::string what = e.what();
        const size_t bracket = what.find("] ");
        if (bracket != std::string::npos) what = what.substr(bracket + 2);
        throw Error(file + ": JSON error: " + what);
    }
    Ctx ctx{file, index_lines(text)};
    Obj o(ctx, root, "");
    SceneDesc sc;
    sc.file = file;
    sc.name = o.string("name", file.empty() ? "scene" : stem_of(file));
    if (o.has("image")) {
        Obj im(ctx, o.at("image"), "image");
        sc.width = im.integer("width", sc.width, 1, 16384);
        sc.height = im.integer("height", sc.height, 1, 16384);
        im.finish();
    }
    if (o.has("camera")) read_camera(Obj(ctx, o.at("camera"), "camera"), sc.camera);
    if (!o.has("geometry")) o.fail("", "missing required key 'geometry'");
    read_geometry(Obj(ctx, o.at("geometry"), "geometry"), sc.geometry);
    if (!o.has("texture")) o.fail("", "missing required key 'texture'");
    read_texture(Obj(ctx, o.at("texture"), "texture"), sc.texture, file);
    if (o.has("texture_options")) {
        Obj to(ctx, o.at("texture_options"), "texture_options");
        auto wrap = [&](const std::string& key, Wrap def) {
            return to.choice(key, wrap_name(def), "black, clamp, periodic, mirror",
                             [](const std::string& v) { return parse_wrap(v); });
        };
        if (to.has("wrap") && (to.has("swrap") || to.has("twrap")))
            to.fail("wrap", "give either wrap or swrap / twrap, not both");
        sc.swrap = sc.twrap = wrap("wrap", Wrap::Periodic);
        sc.swrap = wrap("swrap", sc.swrap);
        sc.twrap = wrap("twrap", sc.twrap);
        to.finish();
    }
    if (o.has("background")) {
        const json& b = o.at("background");
        if (!b.is_array() || (b.size() != 3 && b.size() != 4))
            o.fail("background", "expected [r, g, b] or [r, g, b, a], got " + type_of(b));
        for (size_t i = 0; i < b.size(); ++i) {
            if (!b[i].is_number())
                ctx.fail("background[" + std::to_string(i) + "]",
                         "expected a number, got " + type_of(b[i]));
            sc.background.push_back(b[i].get<float>());
        }
        if (sc.background.size() == 3) sc.background.push_back(1.0f);
    }
    if (o.has("normal_map")) {
        sc.normal_map.emplace();
        read_normal_map(Obj(ctx, o.at("normal_map"), "normal_map"), *sc.normal_map, file);
        const CameraDesc& c = sc.camera;
        if (sc.geometry.type != GeometryType::InfinitePlane || c.look_at || c.yaw_deg != 0 ||
            c.position[0] != 0 || c.position[2] != 0 || sc.geometry.period > 0)
            o.fail("normal_map",
                   "LEAN shading runs on the ground plane: geometry.type "
                   "infinite_plane scaled by magnification, camera at [0, h, 0] given by "
                   "pitch_deg (no look_at, yaw 0)");
    }
    if (o.has("environment")) {
        sc.environment.emplace();
        read_environment(Obj(ctx, o.at("environment"), "environment"), *sc.environment, file);
    }
    if (o.has("shading")) {
        sc.shading.emplace();
        Obj sh(ctx, o.at("shading"), "shading");
        ShadingDesc& d = *sc.shading;
        const std::string type = sh.string("type", d.name());
        if (type == "threshold") {
            d.level = sh.number("level", d.level, -1e9, 1e9);
        } else if (type == "power") {
            d.type = ShadingDesc::Type::Power;
            d.exponent = sh.number("exponent", d.exponent, 1e-3, 1e4);
        } else {
            sh.fail("type", "'" + type + "' is not a shading type (threshold, power)");
        }
        sh.finish("shading type " + type);
        if (sc.normal_map || sc.environment)
            o.fail("shading", "a shaded scene has no normal_map or environment (yet)");
    }
    if (o.has("truth")) {
        Obj tr(ctx, o.at("truth"), "truth");
        sc.truth_samples = tr.integer("samples", sc.truth_samples, 1, 65536);
        sc.truth_seed = uint64_t(tr.integer("seed", 1, 0, 1 << 30));
        tr.finish();
    }
    if (o.has("timing")) {
        Obj tm(ctx, o.at("timing"), "timing");
        sc.repeat = tm.integer("repeat", sc.repeat, 1, 1000);
        tm.finish();
    }
    if (o.has("runs")) {
        const json& runs = o.at("runs");
        if (!runs.is_array() || runs.empty())
            o.fail("runs",
                   "expected a non-empty array of filters or run objects, got " + type_of(runs));
        for (size_t i = 0; i < runs.size(); ++i) {
            const std::string p = "runs[" + std::to_string(i) + "]";
            if (!runs[i].is_string() && !runs[i].is_object())
                ctx.fail(p, "expected a filter name or an object, got " + type_of(runs[i]));
            sc.runs.push_back(read_run(ctx, runs[i], p));
        }
    } else {
        sc.runs = default_runs();
    }
    o.finish();
    if (double(sc.width) * sc.height > 64e6)
        o.fail("image", std::to_string(sc.width) + "x" + std::to_string(sc.height) +
                            " is more than 64 Mpixels");
    return sc;
}

SceneDesc load_scene(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error("cannot open scene file '" + path + "'");
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) throw Error("cannot read scene file '" + path + "'");
    return parse_scene(ss.str(), path);
}

SceneDesc builtin_scene() {
    // tools/scenes/ground_plane.json without its comments (a test checks they agree).
    static const char* const kGroundPlane = R"({
  "name": "groundplane",
  "image": {"width": 640, "height": 400},
  "camera": {"position": [0, 1, 0], "pitch_deg": 20, "vfov_deg": 60},
  "geometry": {"type": "infinite_plane", "magnification": 4},
  "texture": {"type": "checker", "size": 1024, "checks": 32, "line_width": 2},
  "texture_options": {"wrap": "periodic"},
  "truth": {"samples": 512, "seed": 1},
  "timing": {"repeat": 5},
  "runs": [
    "point", "bilinear", "bicubic", "trilinear", "aniso", "ewa", "auto:ewa",
    {"filter": "trilinear", "norm": "svd"},
    {"filter": "aniso", "anisotropic": 4},
    {"filter": "ewa", "anisotropic": 4},
    {"filter": "aniso", "isa": "sse4"},
    {"filter": "ewa", "threads": 2}
  ]
})";
    SceneDesc sc = parse_scene(kGroundPlane, "<built-in ground plane>");
    sc.file.clear();
    return sc;
}

}  // namespace batchtex
