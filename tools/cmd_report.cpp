// batchtex report [SCENE.json] [-o DIR] [--compare oiio] [-q]: every filter and setting a
// scene asks for, timed and scored against the supersampled truth.
#include <algorithm>
#include <cstdio>
#include <unistd.h>

#include "batchtex/batchtex.h"

#include "cli.h"
#include "report/oiio_texture.h"
#include "report/scene_file.h"
#include "report/scene_run.h"
#include "report/truth.h"
#include "report_out.h"

namespace batchtex::cli {

namespace {

// The OIIO TextureSystem modes as rows: the same requests, one thread, the same texels
// written as a maketx-style .tx (cached in the output folder under the texel hash).
void add_oiio_rows(const PreparedScene& sc, const Image& truth, const std::string& dir,
                   bool progress, Report& rep) {
    const SceneDesc& d = sc.desc();
    const std::string key = sc.truth_key();
    uint64_t h = 1469598103934665603ull;
    for (unsigned char c : key) h = (h ^ c) * 1099511628211ull;
    char name[64];
    std::snprintf(name, sizeof name, "/oiio-%016llx.tx", static_cast<unsigned long long>(h));
    const std::string tx = dir + name;
    const auto t0 = std::chrono::steady_clock::now();
    const bool cached = file_exists(tx);
    if (!cached) bench::write_tx(Image(sc.texture().level(0)), tx, d.swrap, d.twrap);
    const bench::OiioTexture oiio(tx, d.swrap, d.twrap);
    rep.record.add("oiio setup",
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                   (cached ? "cached " : "wrote ") + tx + ", opened in a private TextureSystem");
    const int nc = sc.texture().nchannels();
    for (bench::OiioMode mode : bench::kAllOiioModes) {
        rep.rows.push_back(run_row(
            sc, truth, "oiio", bench::oiio_mode_name(mode),
            "OIIO 2.4 TextureSystem, per-point texture(), 1 thread, maketx-style .tx",
            [&](const SampleRequests& req, float* result) { oiio.sample(mode, req, nc, result); },
            d.repeat, progress, rep.record, /*one_thread=*/true));
    }
}

}  // namespace

int cmd_report(const std::vector<std::string>& argv) {
    Args args(argv,
              {"o", "compare", "repeat", "samples", "seed", "threads", "isa", "width", "height",
               "texsize", "magnification"},
              {"help", "h", "q"});
    if (args.has("help") || args.has("h") || args.positional().size() > 1) {
        std::printf(
            "usage: batchtex report [SCENE.json] [-o DIR] [--compare oiio] [-q] [options]\n"
            "  Renders a scene (default: the built-in ground plane) with every filter and setting\n"
            "  it asks for, times each (ns/sample, median of repeated runs) and scores it against\n"
            "  the supersampled Gaussian truth (RMSE, PSNR, max error, and RMSE by footprint "
            "class\n"
            "  and distance band). Writes DIR/report.md, report.csv, pareto.png, index.html, each\n"
            "  row's image and error heatmap; the truth is cached in DIR by a hash of the scene.\n"
            "  Scene files: tools/scenes/*.json, schema in docs/scene-files.md.\n"
            "  -o DIR            output folder (default batchtex-report)\n"
            "  --compare oiio    add OpenImageIO TextureSystem's modes as rows\n"
            "  --repeat N        timed runs per row (default: the scene's, 5)\n"
            "  --samples N       truth subsamples per pixel (default: the scene's, 512)\n"
            "  --seed S          truth jitter seed\n"
            "  --threads N       sampling threads of every row (default: the scene's, 1)\n"
            "  --isa NAME        ISA of every row: auto|scalar|sse4|avx2|avx512\n"
            "  --width W --height H --texsize N --magnification M   override the scene\n"
            "  -q                quiet: only the table, no progress bars\n");
        return args.has("help") || args.has("h") ? 0 : 1;
    }
    const bool quiet = args.has("q");
    const bool progress = !quiet && ::isatty(2);
    const std::string dir = args.get("o", "batchtex-report");
    const std::string compare = args.get("compare", "");
    if (!compare.empty() && compare != "oiio")
        throw Error("--compare: '" + compare + "' is not a known engine (oiio)");

    SceneDesc desc = args.positional().empty() ? builtin_scene() : load_scene(args.positional()[0]);
    desc.width = args.get_int("width", desc.width);
    desc.height = args.get_int("height", desc.height);
    if (desc.width < 1 || desc.height < 1) throw Error("--width and --height must be >= 1");
    if (args.has("texsize")) {
        if (desc.texture.type == TextureType::File)
            throw Error("--texsize: the scene's texture is a file");
        desc.texture.size = args.get_int("texsize", desc.texture.size);
    }
    desc.geometry.magnification = args.get_double("magnification", desc.geometry.magnification);
    desc.truth_samples = args.get_int("samples", desc.truth_samples);
    desc.truth_seed = uint64_t(args.get_int("seed", int(desc.truth_seed)));
    desc.repeat = args.get_int("repeat", desc.repeat);
    if (desc.repeat < 1) throw Error("--repeat must be >= 1");
    for (RunSpec& r : desc.runs) {
        r.threads = args.get_int("threads", r.threads);
        if (args.has("isa")) r.isa = parse_isa(args.get("isa", "auto"));
    }
    make_dir(dir);

    Report rep;
    rep.dir = dir;
    rep.machine = machine_description();
    const PreparedScene sc(desc, rep.record);
    rep.scene = &sc;
    // A scene with a normal map is shaded (LEAN rows against a shading truth); any other
    // scene's rows are its texture lookups against the texture truth.
    const bool lean = bool(desc.normal_map), ibl = bool(desc.environment);
    if (lean && ibl)
        throw Error(desc.file +
                    ": a scene has either a normal_map or an environment, not both (yet)");
    Image truth;
    if (!lean && !ibl) truth = scene_truth(sc, dir, progress, rep.record);

    std::printf("scene %s: %dx%d, %s, %zu textured pixels, texture %s %dx%d (%d ch, %d levels)%s\n",
                desc.name.c_str(), desc.width, desc.height, geometry_name(desc.geometry.type),
                sc.hits().size(), texture_type_name(desc.texture.type), sc.texture().width(),
                sc.texture().height(), sc.texture().nchannels(), sc.texture().nlevels(),
                lean  ? ", LEAN-shaded normal map"
                : ibl ? ", lit by its environment"
                      : "");
    std::printf(
        "truth: %d subsamples/pixel (%s); timing: median of %d runs (thread CPU time; wall time "
        "for rows on more threads); machine: %s\n\n",
        desc.truth_samples,
        lean                      ? "shading truth, rendered per run"
        : ibl                     ? "albedo and background truths"
        : rep.record.truth_cached ? "cached"
                                  : "rendered",
        desc.repeat, rep.machine.c_str());
    std::fflush(stdout);

    if (lean) {
        LeanRows lr = run_lean_rows(sc, desc.repeat, progress, rep.record);
        rep.rows = std::move(lr.rows);
        truth = std::move(lr.truth);
        if (compare == "oiio")
            std::printf(
                "(--compare oiio: OIIO has no LEAN shading; no OIIO rows for this scene)\n");
    } else if (ibl) {
        IblRows ir = run_ibl_rows(sc, dir, progress, rep.record);
        rep.rows = std::move(ir.rows);
        truth = std::move(ir.truth);
        if (compare == "oiio")
            std::printf("(--compare oiio: not for lit scenes; no OIIO rows for this scene)\n");
    } else {
        for (const RunSpec& run : desc.runs)
            rep.rows.push_back(run_batchtex(sc, truth, run, desc.repeat, progress, rep.record));
        // A shaded scene: where its stochastic rows tend as K grows, once per filter.
        if (desc.shading) {
            std::vector<std::string> done;
            for (RunSpec run : desc.runs) {
                if (run.stochastic == 0) continue;
                run.stochastic = 0;
                if (std::find(done.begin(), done.end(), run.label()) != done.end()) continue;
                done.push_back(run.label());
                rep.rows.push_back(
                    run_shaded_limit(sc, truth, run, desc.repeat, progress, rep.record));
            }
        }
        if (compare == "oiio") add_oiio_rows(sc, truth, dir, progress, rep);
    }
    rep.truth = &truth;

    if (compare == "oiio" && !lean && !ibl) {
        const std::vector<size_t> left = undominated_rows(rep.rows, "batchtex", "oiio");
        if (left.empty()) {
            rep.dominance =
                "Pareto dominance holds: for every OIIO mode some batchtex row is faster "
                "and at most as wrong";
        } else {
            rep.dominance =
                "Pareto dominance does NOT hold: no batchtex row is faster and at most as "
                "wrong than";
            for (size_t i : left) rep.dominance += " oiio " + rep.rows[i].label;
        }
    }
    std::printf("%s", rows_table_text(rep).c_str());
    if (!rep.dominance.empty()) std::printf("\n%s\n", rep.dominance.c_str());

    const auto t0 = std::chrono::steady_clock::now();
    write_images(rep);
    write_plot(rep);
    write_convergence_plot(rep);
    write_csv(rep, dir + "/report.csv");
    rep.record.add("output",
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                   "images, heatmaps, plot, csv, markdown, html");
    write_markdown(rep, dir + "/report.md");
    write_html(rep, dir + "/index.html");
    if (!quiet) {
        std::printf("\ncomputed:\n%s", stages_text(rep).c_str());
        if (!rep.plot_written) std::printf("no Pareto plot: %s\n", rep.plot_note.c_str());
        std::printf(
            "wrote "
            "%s/{report.md,report.csv,index.html,pareto.png,truth.png,<row>.png,heat-<row>.png}\n",
            dir.c_str());
    }
    return 0;
}

}  // namespace batchtex::cli
