// Scene files: the parser on valid and invalid input, the shipped scenes, and the
// geometries' exact mappings against finite differences.
#include "report/scene_file.h"

#include <cmath>
#include <dirent.h>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "report/scene.h"
#include "test_util.h"

using namespace batchtex;

namespace {

std::string error_of(const std::string& text) {
    try {
        parse_scene(text, "x.json");
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

std::vector<std::string> shipped_scenes() {
    std::vector<std::string> files;
    DIR* d = ::opendir(BATCHTEX_SCENES_DIR);
    REQUIRE(d != nullptr);
    while (dirent* e = ::readdir(d)) {
        const std::string n = e->d_name;
        if (n.size() > 5 && n.substr(n.size() - 5) == ".json")
            files.push_back(std::string(BATCHTEX_SCENES_DIR) + "/" + n);
    }
    ::closedir(d);
    return files;
}

const char* kMinimal =
    R"({"geometry": {"type": "infinite_plane"}, "texture": {"type": "checker"}})";

}  // namespace

TEST_CASE("scene_file: a minimal scene gets the documented defaults") {
    const SceneDesc sc = parse_scene(kMinimal, "dir/min.json");
    CHECK(sc.name == "min");
    CHECK(sc.width == 640);
    CHECK(sc.height == 400);
    CHECK(sc.geometry.type == GeometryType::InfinitePlane);
    CHECK(sc.texture.type == TextureType::Checker);
    CHECK(sc.texture.size == 1024);
    CHECK(sc.swrap == Wrap::Periodic);
    CHECK(!sc.normal_map);
    CHECK(!sc.environment);
    REQUIRE(sc.runs.size() == default_runs().size());
    REQUIRE(sc.runs.size() == 9);
    CHECK(sc.runs[6].label() == "auto:ewa");
    CHECK(sc.runs[7].label() == "trilinear storage=half");
    CHECK(sc.runs[8].label() == "trilinear storage=uint8srgb");
}

TEST_CASE("scene_file: every key is read, comments are allowed, runs keep their settings") {
    const std::string text = R"(// a comment
{
  "name": "t", /* another */
  "image": {"width": 32, "height": 24},
  "camera": {"position": [0, 2, -1], "look_at": [0, 0, 5], "vfov_deg": 45},
  "geometry": {"type": "tilted_plane", "point": [0, 0, 0], "normal": [0, 1, 0.2],
               "period": 2, "texture_rotation_deg": 30},
  "texture": {"type": "noise", "size": 64, "band": [2, 16], "waves": 8, "seed": 5},
  "texture_options": {"swrap": "mirror", "twrap": "clamp"},
  "background": [0.1, 0.2, 0.3],
  "truth": {"samples": 64, "seed": 9},
  "timing": {"repeat": 3},
  "runs": ["ewa", {"filter": "aniso", "norm": "svd", "anisotropic": 8, "lod_bias": 0.5,
                   "threads": 2, "isa": "scalar", "mipmap": false}]
})";
    const SceneDesc sc = parse_scene(text, "t.json");
    CHECK(sc.width == 32);
    REQUIRE(sc.camera.look_at);
    CHECK((*sc.camera.look_at)[2] == 5);
    CHECK(sc.geometry.type == GeometryType::TiltedPlane);
    CHECK(sc.geometry.period == 2);
    CHECK(sc.texture.type == TextureType::Noise);
    CHECK(sc.texture.band[1] == 16);
    CHECK(sc.swrap == Wrap::Mirror);
    CHECK(sc.twrap == Wrap::Clamp);
    CHECK(sc.background == std::vector<float>{0.1f, 0.2f, 0.3f, 1.0f});
    CHECK(sc.truth_samples == 64);
    CHECK(sc.truth_seed == 9);
    CHECK(sc.repeat == 3);
    REQUIRE(sc.runs.size() == 2);
    CHECK(sc.runs[0].opt.filter == Filter::EWA);
    const RunSpec& r = sc.runs[1];
    CHECK(r.opt.filter == Filter::Aniso);
    CHECK(r.opt.norm == LevelNorm::Svd);
    CHECK(r.opt.anisotropic == 8);
    CHECK(r.opt.lod_bias == 0.5f);
    CHECK(!r.opt.mipmap);
    CHECK(r.threads == 2);
    CHECK(r.isa == Isa::Scalar);
    CHECK(r.label() == "aniso norm=svd a=8 bias=0.5 nomip isa=scalar t=2");
}

TEST_CASE("scene_file: errors name the file, the line, the key path and the value") {
    struct Case {
        const char* text;
        std::vector<std::string> expect;
    };
    const Case cases[] = {
        // Syntax: nlohmann's byte offset as line:column.
        {"{\n  \"geometry\": {\"type\": \"sphere\",}\n}", {"x.json:2:", "syntax error"}},
        {"", {"x.json:", "syntax error"}},
        // A number too large for a double: the parser's range error, as an Error.
        {"{\"image\": {\"width\": 1E400}}", {"x.json:", "JSON error", "number overflow"}},
        // Unknown key (a typo), with the known ones listed.
        {"{\"geometry\": {\"type\": \"infinite_plane\"},\n \"texture\": {\"type\": \"checker\"},\n"
         " \"camera\": {\"fov\": 40}}",
         {"x.json:3:", "camera.fov", "unknown key", "vfov_deg"}},
        // A bad filter in the second run, on line 4.
        {"{\"geometry\": {\"type\": \"infinite_plane\"},\n \"texture\": {\"type\": \"checker\"},\n"
         " \"runs\": [\"ewa\",\n   {\"filter\": \"ewaa\"}]}",
         {"x.json:4:", "runs[1].filter", "'ewaa'", "not a filter"}},
        {"{\"geometry\": {\"type\": \"infinite_plane\"}, \"texture\": {\"type\": \"checker\"},\n"
         " \"runs\": [\"bilinear\", \"nearest\"]}",
         {"x.json:2:", "runs[1]", "'nearest'"}},
        // Wrong type, out of range, wrong length.
        {"{\"image\": {\"width\": \"640\"}, \"geometry\": {\"type\": \"infinite_plane\"}, "
         "\"texture\": {\"type\": \"checker\"}}",
         {"x.json:1:", "image.width", "expected an integer", "\"640\""}},
        {"{\"geometry\": {\"type\": \"infinite_plane\"}, \"texture\": {\"type\": \"checker\"},\n\n"
         " \"truth\": {\"samples\": 0}}",
         {"x.json:3:", "truth.samples", "0 is out of range"}},
        {"{\"camera\": {\"position\": [0, 1]}, \"geometry\": {\"type\": \"infinite_plane\"}, "
         "\"texture\": {\"type\": \"checker\"}}",
         {"camera.position", "array of 3 numbers"}},
        {"{\"camera\": {\"position\": [0, \"a\", 1]}, \"geometry\": {\"type\": "
         "\"infinite_plane\"}, \"texture\": {\"type\": \"checker\"}}",
         {"camera.position[1]", "finite number"}},
        // Missing and contradictory keys, bad enumerations, a missing file.
        {"{\"texture\": {\"type\": \"checker\"}}", {"missing required key 'geometry'"}},
        {"{\"geometry\": {}, \"texture\": {\"type\": \"checker\"}}",
         {"geometry", "missing required key 'type'"}},
        {"{\"geometry\": {\"type\": \"cube\"}, \"texture\": {\"type\": \"checker\"}}",
         {"geometry.type", "'cube'", "sphere"}},
        {"{\"geometry\": {\"type\": \"sphere\", \"period\": 2}, \"texture\": {\"type\": "
         "\"checker\"}}",
         {"geometry.period", "unknown key for geometry type sphere"}},
        {"{\"camera\": {\"look_at\": [0, 0, 1], \"pitch_deg\": 10}, \"geometry\": {\"type\": "
         "\"infinite_plane\"}, \"texture\": {\"type\": \"checker\"}}",
         {"camera.look_at", "not both"}},
        {"{\"geometry\": {\"type\": \"infinite_plane\"}, \"texture\": {\"type\": \"checker\"},\n"
         " \"texture_options\": {\"wrap\": \"repeatt\"}}",
         {"x.json:2:", "texture_options.wrap", "'repeatt'", "periodic"}},
        {"{\"geometry\": {\"type\": \"infinite_plane\"}, \"texture\": {\"type\": \"file\", "
         "\"path\": \"nope.exr\"}}",
         {"texture.path", "'nope.exr'", "no such file"}},
        {"{\"geometry\": {\"type\": \"infinite_plane\"}, \"texture\": {\"type\": \"noise\", "
         "\"size\": 64, \"band\": [4, 40]}}",
         {"texture.band", "size / 2 = 32"}},
        {"{\"geometry\": {\"type\": \"infinite_plane\"}, \"texture\": {\"type\": \"checker\"}, "
         "\"runs\": []}",
         {"runs", "non-empty array"}},
        {"[1, 2]", {"x.json", "expected an object"}},
    };
    for (const Case& c : cases) {
        const std::string e = error_of(c.text);
        INFO(c.text);
        INFO(e);
        for (const std::string& want : c.expect) CHECK(e.find(want) != std::string::npos);
    }
}

TEST_CASE("scene_file: normal maps and environments are validated key by key") {
    const std::string lean = std::string(kMinimal).substr(0, std::string(kMinimal).size() - 1) +
                             ",\n \"normal_map\": {\"type\": \"bumps\", \"seed\": 8}}";
    const SceneDesc sc = parse_scene(lean, "l.json");
    REQUIRE(sc.normal_map);
    CHECK(sc.normal_map->seed == 8);
    const std::string env = std::string(kMinimal).substr(0, std::string(kMinimal).size() - 1) +
                            ", \"environment\": {\"type\": \"octahedral\"}}";
    CHECK(error_of(env).find("environment.type: 'octahedral'") != std::string::npos);
    // LEAN runs on the ground plane only.
    const std::string sphere_lean =
        R"({"geometry": {"type": "sphere"}, "texture": {"type": "checker"},
        "normal_map": {"type": "bumps"}})";
    CHECK(error_of(sphere_lean).find("normal_map: LEAN shading runs on the ground plane") !=
          std::string::npos);
    const std::string bad_nm = std::string(kMinimal).substr(0, std::string(kMinimal).size() - 1) +
                               ", \"normal_map\": {\"type\": \"bumps\", \"roughnes\": 0.1}}";
    CHECK(error_of(bad_nm).find("normal_map.roughnes: unknown key") != std::string::npos);
}

TEST_CASE("scene_file: every shipped scene parses, and the ground plane is the built-in one") {
    const std::vector<std::string> files = shipped_scenes();
    CHECK(files.size() >= 8);
    bool have_lean = false, have_env = false, have_white_noise = false, have_mirror = false;
    for (const std::string& f : files) {
        INFO(f);
        SceneDesc sc;
        CHECK_NOTHROW(sc = load_scene(f));
        have_lean |= bool(sc.normal_map);
        have_env |= bool(sc.environment);
        have_white_noise |= sc.texture.type == TextureType::WhiteNoise;
        have_mirror |= sc.swrap == Wrap::Mirror && sc.twrap == Wrap::Mirror &&
                       sc.geometry.texture_rotation_deg != 0;
    }
    CHECK(have_lean);
    CHECK(have_env);
    CHECK(have_white_noise);  // broadband content, where probe spacing shows
    CHECK(have_mirror);       // rotated footprints across mirrored tiles
    const SceneDesc file = load_scene(std::string(BATCHTEX_SCENES_DIR) + "/ground_plane.json");
    const SceneDesc builtin = builtin_scene();
    CHECK(file.key() == builtin.key());
    REQUIRE(file.runs.size() == builtin.runs.size());
    for (size_t i = 0; i < file.runs.size(); ++i)
        CHECK(file.runs[i].label() == builtin.runs[i].label());
    CHECK_THROWS_WITH_AS(load_scene("/nonexistent/scene.json"),
                         doctest::Contains("/nonexistent/scene.json"), Error);
}

TEST_CASE("scene_file: the built-in plane geometry is the GroundPlane scene") {
    const SceneDesc sc = builtin_scene();
    const GroundPlane gp;
    const auto geo = make_geometry(sc, gp.texture().width, gp.texture().height);
    test::Rng rng(4);
    for (int i = 0; i < 2000; ++i) {
        const double x = rng.uniform(0, sc.width), y = rng.uniform(0, sc.height);
        double s0, t0, s1, t1, d0[4], d1[4];
        const bool h0 = gp.map(x, y, s0, t0), h1 = geo->map(x, y, s1, t1);
        REQUIRE(h0 == h1);
        if (!h0) continue;
        CHECK(s1 == doctest::Approx(s0).epsilon(1e-9));
        CHECK(t1 == doctest::Approx(t0).epsilon(1e-9));
        REQUIRE(gp.derivatives(x, y, d0));
        REQUIRE(geo->derivatives(x, y, d1));
        for (int k = 0; k < 4; ++k)
            CHECK(d1[k] == doctest::Approx(d0[k]).epsilon(1e-8).scale(1e-12));
    }
}

TEST_CASE("scene_file: every geometry's derivatives match finite differences of its map") {
    std::vector<SceneDesc> scenes;
    SceneDesc plane = builtin_scene();
    plane.geometry.texture_rotation_deg = 30;
    scenes.push_back(plane);
    SceneDesc tilted = parse_scene(R"({"camera": {"position": [0, 1, 0], "look_at": [0.6, 1, 10]},
        "geometry": {"type": "tilted_plane", "point": [1, 0, 0], "normal": [-1, 0.1, 0.05],
                     "period": 3, "texture_rotation_deg": 45},
        "texture": {"type": "checker"}})",
                                   "tilted");
    scenes.push_back(tilted);
    SceneDesc sphere =
        parse_scene(R"({"camera": {"position": [0, 1.6, 0], "look_at": [0, 1, 4], "vfov_deg": 40},
        "geometry": {"type": "sphere", "center": [0, 1, 4], "radius": 1.2, "repeats": [4, 2]},
        "texture": {"type": "checker"}})",
                    "sphere");
    scenes.push_back(sphere);
    SceneDesc quad = parse_scene(R"({"geometry": {"type": "screen_quad", "texels_per_pixel": 2.5,
        "texture_rotation_deg": 20}, "texture": {"type": "checker"}})",
                                 "quad");
    scenes.push_back(quad);
    for (const SceneDesc& sc : scenes) {
        INFO(geometry_name(sc.geometry.type));
        const auto geo = make_geometry(sc, 1024, 1024);
        test::Rng rng(7);
        int checked = 0;
        for (int it = 0; it < 3000; ++it) {
            const double x = rng.uniform(0, sc.width), y = rng.uniform(0, sc.height);
            double d[4], s0, t0, s1, t1, s2, t2, s3, t3;
            if (!geo->derivatives(x, y, d)) continue;
            const double h = 1e-4;
            if (!geo->map(x - h, y, s0, t0) || !geo->map(x + h, y, s1, t1) ||
                !geo->map(x, y - h, s2, t2) || !geo->map(x, y + h, s3, t3))
                continue;
            // Skip the sphere's seam (s jumps by a whole repeat there).
            if (std::abs(s1 - s0) > 0.5 || std::abs(s3 - s2) > 0.5) continue;
            const double fd[4] = {(s1 - s0) / (2 * h), (t1 - t0) / (2 * h), (s3 - s2) / (2 * h),
                                  (t3 - t2) / (2 * h)};
            const double scale = std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2]) + std::abs(d[3]);
            for (int k = 0; k < 4; ++k)
                CHECK(fd[k] == doctest::Approx(d[k]).epsilon(1e-5).scale(scale));
            double dist;
            CHECK(geo->distance(x, y, dist));
            CHECK(dist > 0);
            ++checked;
        }
        CHECK(checked > 500);
    }
}

TEST_CASE("scene_file: the procedural textures are what they say") {
    // The zone plate: 1 at the centre, frequency rising outward; mean near 0.5.
    const Image z = zone_plate_texture(256, 0.5);
    CHECK(z.texel(128, 128)[0] == doctest::Approx(1.0).epsilon(1e-3));
    CHECK(z.texel(128, 128)[3] == 1.0f);
    // Noise tiles: its integer frequencies make it periodic, so the wrap is seamless (the
    // step across the seam is like any other step).
    const Image n = noise_texture(128, 2, 20, 16, 3);
    double seam = 0, inner = 0;
    for (int y = 0; y < 128; ++y) {
        seam += std::abs(n.texel(0, y)[0] - n.texel(127, y)[0]);
        inner += std::abs(n.texel(64, y)[0] - n.texel(63, y)[0]);
    }
    CHECK(seam < 3 * inner);
    CHECK(noise_texture(128, 2, 20, 16, 3).texels == n.texels);  // deterministic per seed
    CHECK(noise_texture(128, 2, 20, 16, 4).texels != n.texels);
    CHECK_THROWS_AS(noise_texture(64, 2, 40, 16, 3), Error);  // past Nyquist
    CHECK_THROWS_AS(zone_plate_texture(1, 0.5), Error);
    // White noise: texels in [0, 1), mean 1/2, variance 1/12, neighbours uncorrelated.
    const Image wn = white_noise_texture(128, 5);
    double sum = 0, sum2 = 0, lag = 0;
    const size_t count = size_t(128) * 128;
    for (int y = 0; y < 128; ++y)
        for (int x = 0; x < 128; ++x) {
            const double v = wn.texel(x, y)[1] - 0.5;
            CHECK((wn.texel(x, y)[1] >= 0.0f && wn.texel(x, y)[1] < 1.0f));
            sum += v, sum2 += v * v, lag += v * (wn.texel((x + 1) % 128, y)[1] - 0.5);
        }
    CHECK(std::abs(sum / count) < 0.01);
    CHECK(sum2 / count == doctest::Approx(1.0 / 12).epsilon(0.05));
    CHECK(std::abs(lag / count) < 0.05 / 12);  // correlation under 0.05
    CHECK(wn.texel(3, 7)[3] == 1.0f);
    CHECK(white_noise_texture(128, 5).texels == wn.texels);
    CHECK(white_noise_texture(128, 6).texels != wn.texels);
}

TEST_CASE("scene_file: a run's storage format is read, and a bad one is named") {
    const SceneDesc sc = parse_scene(
        R"({"geometry": {"type": "infinite_plane"}, "texture": {"type": "checker"},
            "runs": [{"filter": "trilinear", "storage": "half"},
                     {"filter": "ewa", "storage": "uint8srgb"}, "aniso"]})",
        "s.json");
    REQUIRE(sc.runs.size() == 3);
    CHECK(sc.runs[0].storage == "half");
    CHECK(sc.runs[1].label() == "ewa storage=uint8srgb");
    CHECK(sc.runs[2].storage.empty());
    const std::string e = error_of(
        R"({"geometry": {"type": "infinite_plane"}, "texture": {"type": "checker"},
            "runs": [{"filter": "bilinear", "storage": "int8"}]})");
    CHECK_MESSAGE(e.find("runs[0].storage: 'int8' is not one of") != std::string::npos, e);
}
