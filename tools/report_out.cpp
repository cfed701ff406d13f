// The files of `batchtex report`.
#include "report_out.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <unistd.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "report/metrics.h"
#include "report/scene_file.h"
#include "report/scene_run.h"

namespace batchtex::cli {

namespace {

std::string fmt(const char* f, double v) {
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

// A stochastic row's variance, "-" for deterministic rows.
std::string variance(const RowResult& r) {
    return r.variance >= 0 ? fmt("%.3g", r.variance) : "-";
}

// RMSE of a split, "-" where the split is empty.
std::string split(const ErrorStats& e) {
    return e.pixels ? fmt("%.5f", e.rmse) : "-";
}

std::string html_escape(const std::string& s) {
    std::string o;
    for (char c : s) {
        if (c == '<')
            o += "&lt;";
        else if (c == '>')
            o += "&gt;";
        else if (c == '&')
            o += "&amp;";
        else if (c == '"')
            o += "&quot;";
        else
            o += c;
    }
    return o;
}

std::string csv_field(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string o = "\"";
    for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
    return o + "\"";
}

std::string read_first(const std::string& file, const std::string& key) {
    std::ifstream in(file);
    std::string line;
    while (std::getline(in, line))
        if (line.rfind(key, 0) == 0) {
            std::string v = line.substr(line.find_first_of(":=") + 1);
            while (!v.empty() && (v[0] == ' ' || v[0] == '\t')) v.erase(0, 1);
            if (!v.empty() && v.front() == '"') v = v.substr(1, v.size() - 2);
            return v;
        }
    return "";
}

std::ofstream open_out(const std::string& file) {
    std::ofstream out(file);
    if (!out) throw Error("cannot write '" + file + "'");
    return out;
}

// Per-pixel error: RMS over the compared channels.
std::vector<float> error_map(const Image& img, const Image& truth, int nc) {
    std::vector<float> e(size_t(img.width) * img.height);
    for (size_t p = 0; p < e.size(); ++p) {
        double s = 0;
        for (int c = 0; c < nc; ++c) {
            const double d =
                double(img.texels[p * img.nchannels + c]) - truth.texels[p * truth.nchannels + c];
            s += d * d;
        }
        e[p] = float(std::sqrt(s / nc));
    }
    return e;
}

}  // namespace

// One row's image and heatmap (defined after write_images).
static void write_row_images(const Report& rep, const RowResult& r, const std::vector<float>& map,
                             float scale);

std::string machine_description() {
    std::string cpu = read_first("/proc/cpuinfo", "model name");
    std::string os = read_first("/etc/os-release", "PRETTY_NAME");
    const long cores = ::sysconf(_SC_NPROCESSORS_ONLN);
    // The load average: timings on a shared machine are only as good as its idleness.
    std::string load;
    std::ifstream("/proc/loadavg") >> load;
    return (cpu.empty() ? std::string("unknown CPU") : cpu) + ", " + std::to_string(cores) +
           " cores, " + (os.empty() ? std::string("unknown OS") : os) +
           (load.empty() ? std::string() : ", load average " + load + " at the start");
}

std::string row_slug(const RowResult& r) {
    std::string s = r.engine + "-";
    for (char c : r.label) {
        if (c == ' ')
            s += '_';
        else if (c == ':')
            s += '-';
        else if (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')
            s += c;
    }
    return s;
}

std::string rows_table_text(const Report& rep) {
    std::ostringstream o;
    char b[512];
    std::snprintf(b, sizeof b, "%-8s %-30s %10s %9s %7s %8s | %9s %9s %9s | %9s %9s %9s | %9s\n",
                  "engine", "row", "ns/sample", "RMSE", "PSNR", "max err", kClassNames[0],
                  kClassNames[1], "aniso", kBandNames[0], kBandNames[1], kBandNames[2], "variance");
    o << b;
    for (const RowResult& r : rep.rows) {
        const ErrorBreakdown& e = r.error;
        std::snprintf(
            b, sizeof b, "%-8s %-30s %10.1f %9.5f %7.2f %8.4f | %9s %9s %9s | %9s %9s %9s | %9s\n",
            r.engine.c_str(), r.label.c_str(), r.ns_per_sample, e.all.rmse, e.all.psnr,
            e.all.max_abs, split(e.by_class[0]).c_str(), split(e.by_class[1]).c_str(),
            split(e.by_class[2]).c_str(), split(e.by_band[0]).c_str(), split(e.by_band[1]).c_str(),
            split(e.by_band[2]).c_str(), variance(r).c_str());
        o << b;
    }
    return o.str();
}

std::string rows_table_markdown(const Report& rep) {
    std::ostringstream o;
    o << "| engine | row | ns/sample | RMSE | PSNR | max err | RMSE magnified | RMSE isotropic | "
         "RMSE anisotropic | RMSE near | RMSE mid | RMSE far | variance |\n"
         "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const RowResult& r : rep.rows) {
        const ErrorBreakdown& e = r.error;
        o << "| " << r.engine << " | " << r.label << " | " << fmt("%.1f", r.ns_per_sample) << " | "
          << fmt("%.5f", e.all.rmse) << " | " << fmt("%.2f", e.all.psnr) << " | "
          << fmt("%.4f", e.all.max_abs);
        for (const ErrorStats& s : e.by_class) o << " | " << split(s);
        for (const ErrorStats& s : e.by_band) o << " | " << split(s);
        o << " | " << variance(r) << " |\n";
    }
    return o.str();
}

std::string stages_text(const Report& rep) {
    std::ostringstream o;
    // The pipeline's order, whatever order the stages ran in.
    const char* order[] = {
        "load",     "pyramid",       "normal map", "moment maps", "env load", "env distribution",
        "requests", "truth",         "oiio setup", "planning",    "lighting", "sampling",
        "variance", "shaded levels", "lean scene", "shading",     "output"};
    std::vector<StageTime> st = rep.record.stages;
    auto rank = [&](const std::string& n) {
        for (size_t i = 0; i < std::size(order); ++i)
            if (n == order[i]) return i;
        return std::size(order);
    };
    std::stable_sort(st.begin(), st.end(), [&](const StageTime& a, const StageTime& b) {
        return rank(a.name) < rank(b.name);
    });
    for (const StageTime& s : st)
        o << "  " << s.name << std::string(s.name.size() < 17 ? 17 - s.name.size() : 1, ' ')
          << fmt("%8.3f s", s.seconds) << (s.detail.empty() ? "" : "  " + s.detail) << "\n";
    const SceneDesc& d = rep.scene->desc();
    if (!rep.record.moment_maps_built)
        o << "  not built: LEAN moment maps (" << (d.normal_map ? "normal_map" : "no normal_map")
          << ")\n";
    if (!rep.record.env_distribution_built)
        o << "  not built: environment distribution ("
          << (d.environment ? "environment" : "no environment") << ")\n";
    return o.str();
}

void write_csv(const Report& rep, const std::string& file) {
    std::ofstream out = open_out(file);
    out << "scene,filter,settings,ns_per_sample,rmse,psnr,max_abs,engine";
    for (const char* c : kClassNames) out << ",rmse_" << c;
    for (const char* b : kBandNames) out << ",rmse_" << b;
    out << ",variance\n";
    auto num = [](const ErrorStats& e) { return e.pixels ? fmt("%.6f", e.rmse) : std::string(); };
    for (const RowResult& r : rep.rows) {
        out << csv_field(rep.scene->desc().name) << "," << csv_field(r.label) << ","
            << csv_field(r.settings) << "," << fmt("%.3f", r.ns_per_sample) << ","
            << fmt("%.6f", r.error.all.rmse) << "," << fmt("%.3f", r.error.all.psnr) << ","
            << fmt("%.6f", r.error.all.max_abs) << "," << r.engine;
        for (const ErrorStats& s : r.error.by_class) out << "," << num(s);
        for (const ErrorStats& s : r.error.by_band) out << "," << num(s);
        out << "," << (r.variance >= 0 ? fmt("%.6g", r.variance) : std::string()) << "\n";
    }
    if (!out) throw Error("cannot write '" + file + "'");
}

void write_markdown(const Report& rep, const std::string& file) {
    const SceneDesc& d = rep.scene->desc();
    std::ofstream out = open_out(file);
    out << "# batchtex report: " << d.name << "\n\n"
        << "- scene: " << (d.file.empty() ? "built-in ground plane" : d.file) << ", " << d.width
        << "x" << d.height << ", " << geometry_name(d.geometry.type) << ", texture "
        << texture_type_name(d.texture.type) << " " << rep.scene->texture().width() << "x"
        << rep.scene->texture().height() << " (" << rep.scene->texture().nchannels() << " ch, "
        << rep.scene->texture().nlevels() << " levels), wrap " << wrap_name(d.swrap) << "/"
        << wrap_name(d.twrap) << "\n"
        << "- textured pixels: " << rep.scene->hits().size() << "\n"
        << "- truth: " << d.truth_samples
        << " jittered subsamples per pixel, Gaussian sigma 0.5 px, radius 1.5 px"
        << (d.normal_map
                ? " (the LEAN scene's shading truth: base-level normals shaded per subsample)"
            : d.environment
                ? " (albedo and env-background truths; the albedo lit by a reference irradiance of "
                  "32x the samples at each pixel centre)"
            : d.shading
                ? std::string(" of the shaded texture (every subsample's bilinear texel value "
                              "shaded, ") +
                      d.shading->name() +
                      "; rows shade their texture values, stochastic "
                      "rows each draw before averaging)"
                : std::string())
        << "\n"
        << "- timing: median of " << d.repeat
        << " runs after one warm-up, in process; one-thread rows "
           "by the thread's CPU time (robust to other load on a shared machine), rows on more "
           "threads (t=N) by wall time\n"
        << "- machine: " << rep.machine << "\n"
        << "- footprint classes: magnified = major semi-axis <= 1 texel, anisotropic = major > 4 "
           "minor, "
           "isotropic = the rest; "
           "distance bands: thirds of the textured pixels by distance (near <= "
        << fmt("%.3g", rep.scene->band_limit(0))
        << ", mid <= " << fmt("%.3g", rep.scene->band_limit(1))
        << ", far <= " << fmt("%.3g", rep.scene->band_limit(2)) << " world units)\n\n"
        << rows_table_markdown(rep) << "\n";
    if (!rep.dominance.empty()) out << "**" << rep.dominance << "**\n\n";
    out << "## What was computed\n\n```\n" << stages_text(rep) << "```\n\n";
    if (rep.plot_written)
        out << "![Pareto plot](pareto.png)\n";
    else
        out << "No Pareto plot: " << rep.plot_note << "\n";
    if (rep.convergence_written)
        out << "\n![Stochastic filtering: RMSE against time](convergence.png)\n";
    out << "\nImages: truth.png, <row>.png, heat-<row>.png; all on one page in index.html.\n";
}

void write_images(const Report& rep) {
    const int nc = rep.scene->compared_channels();
    write_image(rep.dir + "/truth.png", *rep.truth);
    // One colour scale for every heatmap, so the maps compare: the median over the rows of
    // each row's 99.5th percentile of per-pixel error (the worst rows saturate).
    std::vector<std::vector<float>> maps;
    std::vector<float> p995;
    for (const RowResult& r : rep.rows) {
        maps.push_back(error_map(r.image, *rep.truth, nc));
        std::vector<float> s = maps.back();
        const size_t k = std::min(s.size() - 1, size_t(0.995 * double(s.size())));
        std::nth_element(s.begin(), s.begin() + k, s.end());
        p995.push_back(s[k]);
    }
    float scale = 1;
    if (!p995.empty()) {
        std::nth_element(p995.begin(), p995.begin() + p995.size() / 2, p995.end());
        scale = p995[p995.size() / 2];
    }
    if (!(scale > 0)) scale = 1;
    // PNG encoding dominates: the rows go to every core, each file written by one thread.
    std::atomic<size_t> next{0};
    std::mutex fail_mutex;
    std::string failure;
    auto worker = [&] {
        for (size_t i; (i = next++) < rep.rows.size();) {
            try {
                write_row_images(rep, rep.rows[i], maps[i], scale);
            } catch (const std::exception& e) {
                std::lock_guard<std::mutex> lock(fail_mutex);
                if (failure.empty()) failure = e.what();
            }
        }
    };
    std::vector<std::thread> pool;
    const unsigned nt = std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
    for (unsigned t = 1; t < nt; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
    if (!failure.empty()) throw Error(failure);
    std::ofstream(rep.dir + "/heat-scale.txt") << scale << "\n";
}

static void write_row_images(const Report& rep, const RowResult& r, const std::vector<float>& map,
                             float scale) {
    {
        const std::string slug = row_slug(r);
        write_image(rep.dir + "/" + slug + ".png", r.image);
        const int w = r.image.width, h = r.image.height;
        OIIO::ImageBuf err(OIIO::ImageSpec(w, h, 1, OIIO::TypeDesc::FLOAT));
        std::vector<float> v = map;
        for (float& x : v) x = std::min(1.0f, x / scale);
        err.set_pixels(err.roi(), OIIO::TypeDesc::FLOAT, v.data());
        // OIIO's named maps hold display (sRGB-encoded) values, as matplotlib's do: they
        // are written as they are.
        OIIO::ImageBuf heat = OIIO::ImageBufAlgo::color_map(err, 0, "inferno");
        heat.specmod().attribute("oiio:ColorSpace", "sRGB");
        const std::string f = rep.dir + "/heat-" + slug + ".png";
        if (heat.has_error() || !heat.write(f, OIIO::TypeDesc::UINT8))
            throw Error("cannot write heatmap '" + f + "': " + heat.geterror());
    }
}

void write_plot(Report& rep) {
    const std::string dat = rep.dir + "/pareto.dat", gp = rep.dir + "/pareto.gp";
    bool has_oiio = false;
    {
        std::ofstream out = open_out(dat);
        for (const char* engine : {"batchtex", "oiio"}) {
            out << "# " << engine << ": ns_per_sample rmse label\n";
            int n = 0;
            for (const RowResult& r : rep.rows)
                if (r.engine == engine) {
                    out << fmt("%.4f", r.ns_per_sample) << " " << fmt("%.6g", r.error.all.rmse)
                        << " \"" << r.label << "\"\n";
                    ++n;
                }
            if (!n) out << "nan nan \"\"\n";
            if (std::string(engine) == "oiio") has_oiio = n > 0;
            out << "\n\n";
            out << "# " << engine << " Pareto front\n";
            const std::vector<size_t> front = pareto_front(rep.rows, engine);
            for (size_t i : front)
                out << fmt("%.4f", rep.rows[i].ns_per_sample) << " "
                    << fmt("%.6g", rep.rows[i].error.all.rmse) << "\n";
            if (front.empty()) out << "nan nan\n";
            out << "\n\n";
        }
    }
    double tmin = 1e300, tmax = 0, emin = 1e300, emax = 0;
    for (const RowResult& r : rep.rows) {
        if (r.ns_per_sample > 0)
            tmin = std::min(tmin, r.ns_per_sample), tmax = std::max(tmax, r.ns_per_sample);
        if (r.error.all.rmse > 0)
            emin = std::min(emin, r.error.all.rmse), emax = std::max(emax, r.error.all.rmse);
    }
    if (!(tmax > 0)) tmin = 1, tmax = 10;
    if (!(emax > 0)) emin = 1e-3, emax = 1;
    {
        std::ofstream out = open_out(gp);
        out << "# gnuplot script of batchtex report: gnuplot pareto.gp (in this folder)\n"
               "set terminal pngcairo size 1100,760 font ',10'\n"
               "set output 'pareto.png'\n"
               "set title \""
            << rep.scene->desc().name
            << ": error against time (lower left is better)\"\n"
               "set logscale xy\n"
               "set xlabel 'ns/sample (median, one thread unless the row says t=N)'\n"
               "set ylabel 'RMSE against the supersampled truth'\n"
               "set grid xtics ytics mxtics mytics lc rgb '#dddddd'\n"
               "set key top right\n"
               "set termoption noenhanced\n"
               "set xrange ["
            << fmt("%g", tmin / 1.5) << ":" << fmt("%g", tmax * 4)
            << "]\n"
               "set yrange ["
            << fmt("%g", emin / 1.5) << ":" << fmt("%g", emax * 2)
            << "]\n"
               "plot 'pareto.dat' index 1 using 1:2 with steps lw 2 lc rgb '#1f77b4' title "
               "'batchtex Pareto front', \\\n"
               "     'pareto.dat' index 0 using 1:2 with points pt 7 ps 1.3 lc rgb '#1f77b4' title "
               "'batchtex', \\\n"
               "     'pareto.dat' index 0 using 1:2:3 with labels offset char 0.7,0.6 left font "
               "',8' tc rgb '#1f4f8f' notitle";
        if (has_oiio)
            out << ", \\\n"
                   "     'pareto.dat' index 3 using 1:2 with steps lw 2 dt 2 lc rgb '#d62728' "
                   "title 'OIIO Pareto front', \\\n"
                   "     'pareto.dat' index 2 using 1:2 with points pt 5 ps 1.3 lc rgb '#d62728' "
                   "title 'OIIO TextureSystem', \\\n"
                   "     'pareto.dat' index 2 using 1:2:3 with labels offset char 0.7,-0.7 left "
                   "font ',8' tc rgb '#a01010' notitle";
        out << "\n";
    }
    if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) {
        rep.plot_note =
            "gnuplot is not installed (apt-get install gnuplot-nox); pareto.dat and "
            "pareto.gp are written";
        return;
    }
    const std::string cmd = "cd '" + rep.dir + "' && gnuplot pareto.gp 2> pareto.log";
    if (std::system(cmd.c_str()) != 0) {
        rep.plot_note = "gnuplot failed (see " + rep.dir + "/pareto.log)";
        return;
    }
    rep.plot_written = true;
}

namespace {

// The filter a row belongs to: "trilinear" for "trilinear" and "stochastic trilinear, 4 spp".
std::string row_group(const RowResult& r) {
    if (r.limit) return r.label.substr(std::string("limit ").size());
    if (r.stochastic == 0) return r.label;
    const std::string l = r.label.substr(std::string("stochastic ").size());
    return l.substr(0, l.find(','));
}

// gnuplot on a script in the report folder; "" or why no picture was made.
std::string run_gnuplot(const std::string& dir, const std::string& script) {
    if (std::system("command -v gnuplot > /dev/null 2>&1") != 0)
        return "gnuplot is not installed (apt-get install gnuplot-nox); the .dat and .gp files "
               "are written";
    const std::string log = script.substr(0, script.rfind('.')) + ".log";
    const std::string cmd = "cd '" + dir + "' && gnuplot " + script + " 2> " + log;
    if (std::system(cmd.c_str()) != 0) return "gnuplot failed (see " + dir + "/" + log + ")";
    return "";
}

}  // namespace

void write_convergence_plot(Report& rep) {
    std::vector<std::string> groups;
    for (const RowResult& r : rep.rows)
        if (r.stochastic > 0 &&
            std::find(groups.begin(), groups.end(), row_group(r)) == groups.end())
            groups.push_back(row_group(r));
    if (groups.empty()) {
        rep.convergence_note = "no stochastic rows";
        return;
    }
    double tmin = 1e300, tmax = 0, emin = 1e300, emax = 0;
    for (const RowResult& r : rep.rows) {
        if (r.engine != "batchtex") continue;
        if (r.ns_per_sample > 0)
            tmin = std::min(tmin, r.ns_per_sample), tmax = std::max(tmax, r.ns_per_sample);
        if (r.error.all.rmse > 0)
            emin = std::min(emin, r.error.all.rmse), emax = std::max(emax, r.error.all.rmse);
    }
    if (!(tmax > 0)) tmin = 1, tmax = 10;
    if (!(emax > 0)) emin = 1e-3, emax = 1;
    const double x0 = tmin / 1.5, x1 = tmax * 3;
    // Per group: index 3g the stochastic rows by K, 3g + 1 the exact row and 3g + 2 the
    // limit row (shaded scenes) as levels across the time axis.
    {
        std::ofstream out = open_out(rep.dir + "/convergence.dat");
        for (const std::string& g : groups) {
            std::vector<const RowResult*> st;
            for (const RowResult& r : rep.rows)
                if (r.stochastic > 0 && row_group(r) == g) st.push_back(&r);
            std::sort(st.begin(), st.end(), [](const RowResult* a, const RowResult* b) {
                return a->stochastic < b->stochastic;
            });
            out << "# stochastic " << g << ": ns_per_pixel rmse \"K spp\"\n";
            for (const RowResult* r : st)
                out << fmt("%.4f", r->ns_per_sample) << " " << fmt("%.6g", r->error.all.rmse)
                    << " \"" << r->stochastic << " spp\"\n";
            for (bool limit : {false, true}) {
                out << "\n\n# " << (limit ? "limit " : "exact ") << g
                    << ": ns_per_pixel rmse, and the time axis' ends\n";
                bool any = false;
                for (const RowResult& r : rep.rows)
                    if (r.engine == "batchtex" && r.stochastic == 0 && r.limit == limit &&
                        row_group(r) == g) {
                        out << fmt("%.4f", r.ns_per_sample) << " " << fmt("%.6g", r.error.all.rmse)
                            << " " << fmt("%g", x0) << " " << fmt("%g", x1) << "\n";
                        any = true;
                        break;
                    }
                if (!any) out << "nan nan nan nan\n";
            }
            out << "\n\n";
        }
    }
    {
        static const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c",
                                               "#9467bd", "#ff7f0e", "#8c564b"};
        std::ofstream out = open_out(rep.dir + "/convergence.gp");
        out << "# gnuplot script of batchtex report: gnuplot convergence.gp (in this folder)\n"
               "set terminal pngcairo size 1100,760 font ',10'\n"
               "set output 'convergence.png'\n"
               "set title \""
            << rep.scene->desc().name
            << (rep.scene->desc().shading
                    ? std::string(", shaded (") + rep.scene->desc().shading->name() + ")"
                    : std::string())
            << ": error against time, stochastic filtering (K spp) and exact filtering\"\n"
               "set logscale xy\n"
               "set xlabel 'ns per pixel (median, one thread unless the row says t=N)'\n"
               "set ylabel 'RMSE against the supersampled truth'\n"
               "set grid xtics ytics mxtics mytics lc rgb '#dddddd'\n"
               "set key top right\n"
               "set termoption noenhanced\n"
               "set xrange ["
            << fmt("%g", x0) << ":" << fmt("%g", x1) << "]\nset yrange [" << fmt("%g", emin / 1.5)
            << ":" << fmt("%g", emax * 2) << "]\nplot ";
        for (size_t g = 0; g < groups.size(); ++g) {
            const char* c = kColours[g % std::size(kColours)];
            const size_t i = 3 * g;
            out << (g ? ", \\\n     " : "") << "'convergence.dat' index " << i
                << " using 1:2 with linespoints pt 7 ps 1.2 lw 2 lc rgb '" << c
                << "' title 'stochastic " << groups[g] << "', \\\n     'convergence.dat' index "
                << i << " using 1:2:3 with labels offset char 0.6,0.6 left font ',8' tc rgb '" << c
                << "' notitle, \\\n     'convergence.dat' index " << i + 1
                << " using 3:2:($4-$3):(0) with vectors nohead dt 2 lw 1.5 lc rgb '" << c
                << "' title 'exact " << groups[g] << "', \\\n     'convergence.dat' index " << i + 1
                << " using 1:2 with points pt 5 ps 1.3 lc rgb '" << c << "' notitle";
            if (rep.scene->desc().shading)
                out << ", \\\n     'convergence.dat' index " << i + 2
                    << " using 3:2:($4-$3):(0) with vectors nohead dt 3 lw 1 lc rgb '" << c
                    << "' title 'limit of stochastic " << groups[g] << " (K -> infinity)'";
        }
        out << "\n";
    }
    rep.convergence_note = run_gnuplot(rep.dir, "convergence.gp");
    rep.convergence_written = rep.convergence_note.empty();
}

void write_html(const Report& rep, const std::string& file) {
    const SceneDesc& d = rep.scene->desc();
    std::ofstream out = open_out(file);
    out << "<!doctype html>\n<html><head><meta charset='utf-8'><title>batchtex report: "
        << html_escape(d.name)
        << "</title>\n<style>body{font-family:sans-serif;margin:1.5em}"
           "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #ccc;padding:2px "
           "6px;"
           "text-align:right}td:nth-child(-n+2){text-align:left}"
           ".grid{display:flex;flex-wrap:wrap;gap:12px}figure{margin:0}figcaption{font-size:85%}"
           "img.r{max-width:420px;image-rendering:pixelated}pre{background:#f6f6f6;padding:6px}"
           "</style></head><body>\n<h1>batchtex report: "
        << html_escape(d.name) << "</h1>\n<p>"
        << html_escape(d.file.empty() ? "built-in ground plane" : d.file) << ", " << d.width << "x"
        << d.height << ", " << rep.scene->hits().size() << " textured pixels; truth "
        << d.truth_samples << " subsamples/pixel; median of " << d.repeat
        << " timed runs.<br>Machine: " << html_escape(rep.machine) << "</p>\n";
    if (!rep.dominance.empty()) out << "<p><b>" << html_escape(rep.dominance) << "</b></p>\n";
    out << "<table><tr><th>engine</th><th>row</th><th>ns/sample</th><th>RMSE</th><th>PSNR</"
           "th><th>max "
           "err</th>";
    for (const char* c : kClassNames) out << "<th>RMSE " << c << "</th>";
    for (const char* b : kBandNames) out << "<th>RMSE " << b << "</th>";
    out << "<th>variance</th></tr>\n";
    for (const RowResult& r : rep.rows) {
        out << "<tr><td>" << r.engine << "</td><td title='" << html_escape(r.settings) << "'>"
            << html_escape(r.label) << "</td><td>" << fmt("%.1f", r.ns_per_sample) << "</td><td>"
            << fmt("%.5f", r.error.all.rmse) << "</td><td>" << fmt("%.2f", r.error.all.psnr)
            << "</td><td>" << fmt("%.4f", r.error.all.max_abs) << "</td>";
        for (const ErrorStats& s : r.error.by_class) out << "<td>" << split(s) << "</td>";
        for (const ErrorStats& s : r.error.by_band) out << "<td>" << split(s) << "</td>";
        out << "<td>" << variance(r) << "</td></tr>\n";
    }
    out << "</table>\n<h2>Error against time</h2>\n";
    if (rep.plot_written)
        out << "<img src='pareto.png' alt='Pareto plot'>\n";
    else
        out << "<p>No plot: " << html_escape(rep.plot_note) << "</p>\n";
    if (rep.convergence_written)
        out << "<h2>Stochastic filtering: convergence</h2>\n<img src='convergence.png' "
               "alt='convergence plot'>\n";
    out << "<h2>What was computed</h2>\n<pre>" << html_escape(stages_text(rep)) << "</pre>\n"
        << "<h2>Images</h2>\n<p>Heatmaps: per-pixel RMS error over RGB, inferno, one scale for all "
           "rows (black 0, yellow "
        << html_escape(read_first(rep.dir + "/heat-scale.txt", ""))
        << "and above; see heat-scale.txt).</p>\n"
        << "<div class='grid'><figure><img class='r' "
           "src='truth.png'><figcaption>truth</figcaption></figure></div>\n";
    for (const RowResult& r : rep.rows) {
        const std::string s = row_slug(r);
        out << "<h3>" << r.engine << " " << html_escape(r.label) << "</h3><div class='grid'>"
            << "<figure><img class='r' src='" << s
            << ".png'><figcaption>rendered</figcaption></figure>"
            << "<figure><img class='r' src='heat-" << s << ".png'><figcaption>error, RMSE "
            << fmt("%.5f", r.error.all.rmse) << "</figcaption></figure></div>\n";
    }
    out << "</body></html>\n";
}

}  // namespace batchtex::cli
