// The scene runner behind `batchtex report`: only the stages a scene calls for, the truth
// cache, the error split and the Pareto front.
#include <cmath>
#include <cstdio>
#include <string>
#include <sys/stat.h>

#include <doctest/doctest.h>

#include "report/metrics.h"
#include "report/scene_file.h"
#include "report/scene_run.h"
#include "report/truth.h"
#include "test_util.h"

using namespace batchtex;

namespace {

SceneDesc small_scene() {
    SceneDesc sc = parse_scene(R"({
      "image": {"width": 64, "height": 40},
      "geometry": {"type": "infinite_plane", "magnification": 2},
      "texture": {"type": "checker", "size": 128, "checks": 8, "line_width": 1},
      "truth": {"samples": 16},
      "timing": {"repeat": 1},
      "runs": ["bilinear", "ewa"]
    })",
                               "small.json");
    return sc;
}

std::string fresh_dir(const char* name) {
    const std::string d = std::string(BATCHTEX_TEST_TMP) + "/" + name;
    ::mkdir(d.c_str(), 0755);
    return d;
}

}  // namespace

TEST_CASE("scene_run: a scene without normal map or environment builds neither") {
    SceneRecord rec;
    const PreparedScene sc(small_scene(), rec);
    CHECK(!rec.moment_maps_built);
    CHECK(!rec.env_distribution_built);
    CHECK(rec.has("load"));
    CHECK(rec.has("pyramid"));
    CHECK(rec.has("requests"));
    CHECK(!rec.has("moment maps"));
    CHECK(!rec.has("env distribution"));
    CHECK(!rec.has("truth"));  // not asked for yet
    CHECK(rec.rows.empty());   // nothing sampled yet
    CHECK(sc.hits().size() == sc.all().hit_count());
    CHECK(sc.hits().size() > 0);
}

TEST_CASE(
    "scene_run: a normal map builds moment maps, an environment its distribution, each only its "
    "own") {
    SceneRecord rl;
    const SceneDesc lean = parse_scene(R"({"image": {"width": 40, "height": 24},
        "geometry": {"type": "infinite_plane", "magnification": 2},
        "texture": {"type": "checker", "size": 32, "checks": 4},
        "normal_map": {"type": "bumps", "size": 32}, "truth": {"samples": 4}, "runs": ["trilinear"]})",
                                       "lean.json");
    const PreparedScene sl(lean, rl);
    CHECK(!rl.moment_maps_built);  // not before the LEAN rows ask for them
    const LeanRows lr = run_lean_rows(sl, 1, false, rl);
    CHECK(rl.moment_maps_built);
    CHECK(!rl.env_distribution_built);
    CHECK(rl.has("moment maps"));
    CHECK(!rl.has("env distribution"));
    REQUIRE(lr.rows.size() == 2);
    CHECK(lr.rows[0].label == "naive trilinear");
    CHECK(lr.rows[1].label == "lean trilinear");
    CHECK(lr.truth.width == 40);
    CHECK(std::isfinite(lr.rows[1].error.all.rmse));

    SceneRecord re;
    const SceneDesc ibl = parse_scene(R"({"image": {"width": 32, "height": 32},
        "camera": {"position": [0, 1, 0], "look_at": [0, 1, 4]},
        "geometry": {"type": "sphere", "center": [0, 1, 4], "radius": 1},
        "texture": {"type": "checker", "size": 32, "checks": 4},
        "environment": {"type": "sky", "width": 32, "samples": 2}, "truth": {"samples": 4},
        "timing": {"repeat": 1}, "runs": ["bilinear", "ewa"]})",
                                      "ibl.json");
    const PreparedScene se(ibl, re);
    const std::string dir = fresh_dir("ibl_cache");
    const IblRows ir = run_ibl_rows(se, dir, false, re);
    CHECK(re.env_distribution_built);
    CHECK(!re.moment_maps_built);
    CHECK(re.has("env distribution"));
    CHECK(!re.has("moment maps"));
    REQUIRE(ir.rows.size() == 2);
    CHECK(re.rows == std::vector<std::string>{"batchtex ibl bilinear", "batchtex ibl ewa"});
    CHECK(ir.truth.width == 32);
    CHECK(std::isfinite(ir.rows[1].error.all.rmse));
    // The second run reads the cached truth (or the first did, from an earlier test run);
    // both see the same truth.
    SceneRecord re2;
    const IblRows ir2 = run_ibl_rows(se, dir, false, re2);
    CHECK(re2.truth_cached);
    CHECK(ir2.truth.texels == ir.truth.texels);
}

TEST_CASE(
    "scene_run: a scene that sees nothing, or a camera inside the sphere, is an error naming the "
    "file") {
    SceneRecord rec;
    const SceneDesc up = parse_scene(R"({"camera": {"pitch_deg": -30},
        "geometry": {"type": "infinite_plane", "period": 1}, "texture": {"type": "checker", "size": 16}})",
                                     "up.json");
    CHECK_THROWS_WITH_AS(PreparedScene(up, rec), doctest::Contains("up.json: no pixel sees"),
                         Error);
    const SceneDesc inside = parse_scene(R"({"camera": {"position": [0, 1, 0]},
        "geometry": {"type": "sphere", "center": [0, 1, 0], "radius": 3}, "texture": {"type": "checker", "size": 16}})",
                                         "in.json");
    CHECK_THROWS_WITH_AS(PreparedScene(inside, rec), doctest::Contains("in.json: camera.position"),
                         Error);
}

TEST_CASE("scene_run: only the rows asked for are sampled, each with its stages") {
    SceneRecord rec;
    const SceneDesc desc = small_scene();
    const PreparedScene sc(desc, rec);
    const Image truth = scene_truth(sc, "", false, rec);
    CHECK(rec.truth_rendered);
    for (const RunSpec& r : desc.runs) run_batchtex(sc, truth, r, 1, false, rec);
    REQUIRE(rec.rows.size() == 2);
    CHECK(rec.rows[0] == "batchtex bilinear");
    CHECK(rec.rows[1] == "batchtex ewa");
    CHECK(rec.has("sampling"));
    CHECK(rec.has("shading"));
    CHECK(rec.has("planning"));  // ewa is planned; bilinear is not
}

TEST_CASE("scene_run: the truth cache hits for the same scene and misses for a changed one") {
    const std::string dir = fresh_dir("truth_cache");
    SceneDesc desc = small_scene();
    desc.truth_seed = 12345;  // a key no other test uses
    auto truth_of = [&](const SceneDesc& d, SceneRecord& rec) {
        const PreparedScene sc(d, rec);
        std::remove(truth_cache_file(sc, dir).c_str());  // start each key fresh below
        return sc.truth_key();
    };
    SceneRecord r0;
    const std::string key = truth_of(desc, r0);

    SceneRecord r1, r2;
    const PreparedScene sc1(desc, r1);
    const Image a = scene_truth(sc1, dir, false, r1);
    CHECK(r1.truth_rendered);
    CHECK(!r1.truth_cached);
    const PreparedScene sc2(desc, r2);
    const Image b = scene_truth(sc2, dir, false, r2);
    CHECK(r2.truth_cached);
    CHECK(!r2.truth_rendered);
    CHECK(a.texels == b.texels);

    // A changed camera, texture, wrap or truth setting is another key: rendered again.
    SceneDesc moved = desc;
    moved.camera.pitch_deg = 25;
    SceneDesc retextured = desc;
    retextured.texture.checks = 4;
    SceneDesc rewrapped = desc;
    rewrapped.swrap = Wrap::Mirror;
    SceneDesc resampled = desc;
    resampled.truth_samples = 8;
    for (const SceneDesc& d : {moved, retextured, rewrapped, resampled}) {
        SceneRecord r;
        CHECK(truth_of(d, r) != key);
        const PreparedScene sc(d, r);
        const Image c = scene_truth(sc, dir, false, r);
        CHECK(r.truth_rendered);
        CHECK(c.texels != a.texels);
    }
    // A cache file of the wrong size is rendered again, not trusted.
    SceneRecord r3;
    const PreparedScene sc3(desc, r3);
    write_image(truth_cache_file(sc3, dir), Image(3, 3, 4));
    scene_truth(sc3, dir, false, r3);
    CHECK(r3.truth_rendered);
}

TEST_CASE("scene_run: the error split covers every hit once and agrees with the total") {
    SceneRecord rec;
    const PreparedScene sc(small_scene(), rec);
    const Image truth = scene_truth(sc, "", false, rec);
    RunSpec run;
    run.opt.filter = Filter::Point;
    const RowResult row = run_batchtex(sc, truth, run, 1, false, rec);
    const ErrorBreakdown& e = row.error;
    size_t by_class = 0, by_band = 0;
    double sum2_class = 0, sum2_band = 0;
    for (const ErrorStats& s : e.by_class)
        by_class += s.pixels, sum2_class += s.rmse * s.rmse * double(s.pixels);
    for (const ErrorStats& s : e.by_band)
        by_band += s.pixels, sum2_band += s.rmse * s.rmse * double(s.pixels);
    CHECK(by_class == e.all.pixels);
    CHECK(by_band == e.all.pixels);
    const double total2 = e.all.rmse * e.all.rmse * double(e.all.pixels);
    CHECK(sum2_class == doctest::Approx(total2).epsilon(1e-9));
    CHECK(sum2_band == doctest::Approx(total2).epsilon(1e-9));
    // The plane holds magnified pixels near the camera and anisotropic ones far away.
    CHECK(e.by_class[0].pixels > 0);
    CHECK(e.by_class[2].pixels > 0);
    CHECK(sc.band_limit(0) <= sc.band_limit(1));
    CHECK(sc.band_limit(1) <= sc.band_limit(2));
    CHECK(row.ns_per_sample > 0);
}

TEST_CASE("scene_run: the Pareto front and the dominance check") {
    auto row = [](const char* engine, const char* label, double ns, double rmse) {
        RowResult r;
        r.engine = engine;
        r.label = label;
        r.ns_per_sample = ns;
        r.error.all.rmse = rmse;
        return r;
    };
    std::vector<RowResult> rows = {row("batchtex", "a", 1, 0.1),   row("batchtex", "b", 2, 0.05),
                                   row("batchtex", "c", 3, 0.07),  // dominated by b
                                   row("batchtex", "d", 10, 0.01), row("oiio", "x", 5, 0.05),
                                   row("oiio", "y", 50, 0.005)};
    const std::vector<size_t> front = pareto_front(rows, "batchtex");
    CHECK(front == std::vector<size_t>{0, 1, 3});
    CHECK(pareto_front(rows, "oiio") == std::vector<size_t>{4, 5});
    // x is dominated by b (faster, as wrong); y by nothing (d is faster but more wrong).
    CHECK(undominated_rows(rows, "batchtex", "oiio") == std::vector<size_t>{5});
    rows.push_back(row("batchtex", "e", 40, 0.004));
    CHECK(undominated_rows(rows, "batchtex", "oiio").empty());
}

TEST_CASE("scene_run: batchtex report writes every output, one csv row per filter and setting") {
    const std::string dir = fresh_dir("report_cli");
    const std::string scene = dir + "/tiny.json";
    {
        std::FILE* f = std::fopen(scene.c_str(), "w");
        REQUIRE(f);
        std::fputs(R"({"image": {"width": 48, "height": 32},
          "geometry": {"type": "infinite_plane", "magnification": 2},
          "texture": {"type": "checker", "size": 64, "checks": 8},
          "truth": {"samples": 8}, "timing": {"repeat": 1},
          "runs": ["bilinear", {"filter": "aniso", "anisotropic": 4}]})",
                   f);
        std::fclose(f);
    }
    const std::string out = dir + "/out";
    // stderr to a file: no progress bars even without -q.
    const std::string cmd = std::string(BATCHTEX_CLI) + " report " + scene + " -o " + out +
                            " --compare oiio > " + dir + "/stdout.txt 2> " + dir + "/stderr.txt";
    REQUIRE(std::system(cmd.c_str()) == 0);
    auto read = [](const std::string& f) {
        std::FILE* fp = std::fopen(f.c_str(), "r");
        std::string s;
        if (!fp) return s;
        char buf[4096];
        for (size_t n; (n = std::fread(buf, 1, sizeof buf, fp)) > 0;) s.append(buf, n);
        std::fclose(fp);
        return s;
    };
    const std::string csv = read(out + "/report.csv");
    REQUIRE(!csv.empty());
    CHECK(csv.rfind("scene,filter,settings,ns_per_sample,rmse,psnr,max_abs,engine", 0) == 0);
    size_t lines = 0, oiio = 0, batchtex = 0;
    for (size_t p = 0; (p = csv.find('\n', p)) != std::string::npos; ++p) ++lines;
    for (size_t p = 0; (p = csv.find(",oiio,", p)) != std::string::npos; ++p) ++oiio;
    for (size_t p = 0; (p = csv.find(",batchtex,", p)) != std::string::npos; ++p) ++batchtex;
    CHECK(lines == 1 + 2 + 7);  // header, the two runs, OIIO's seven modes
    CHECK(batchtex == 2);
    CHECK(oiio == 7);
    CHECK(csv.find("tiny,aniso a=4,") != std::string::npos);
    const std::string md = read(out + "/report.md");
    CHECK(md.find("| batchtex | bilinear |") != std::string::npos);
    CHECK(md.find("Pareto dominance") != std::string::npos);
    CHECK(md.find("not built: LEAN moment maps (no normal_map)") != std::string::npos);
    const std::string html = read(out + "/index.html");
    CHECK(html.find("heat-batchtex-aniso_a4.png") != std::string::npos);
    for (const char* f : {"truth.png", "batchtex-bilinear.png", "heat-batchtex-bilinear.png",
                          "oiio-trilinear.png", "pareto.dat", "pareto.gp"}) {
        INFO(f);
        CHECK(!read(out + "/" + f).empty());
    }
    // The plot exists exactly when gnuplot does; otherwise the report says why.
    if (std::system("command -v gnuplot > /dev/null 2>&1") == 0)
        CHECK(!read(out + "/pareto.png").empty());
    else
        CHECK(md.find("No Pareto plot: gnuplot is not installed") != std::string::npos);
    CHECK(read(dir + "/stderr.txt").find('#') == std::string::npos);
    const std::string text = read(dir + "/stdout.txt");
    CHECK(text.find("computed:") != std::string::npos);
    CHECK(text.find("Pareto dominance") != std::string::npos);
}
