// The files of `batchtex report`: report.md, report.csv, the Pareto plot, heatmaps,
// images and index.html.
#pragma once

#include <string>
#include <vector>

#include "report/scene_run.h"

namespace batchtex::cli {

/// Everything one report shows.
struct Report {
    const PreparedScene* scene = nullptr;
    const Image* truth = nullptr;
    std::vector<RowResult> rows;
    SceneRecord record;
    std::string dir;
    std::string machine;    ///< CPU, cores, OS
    std::string dominance;  ///< the Pareto-dominance line ("" without OIIO rows)
    bool plot_written = false;
    std::string plot_note;             ///< why there is no plot, if there is none
    bool convergence_written = false;  ///< convergence.png (scenes with stochastic rows)
    std::string convergence_note;
};

/// "AMD EPYC ... , 2 cores, Debian GNU/Linux 12 (bookworm)".
std::string machine_description();

/// A file-name-safe slug of a row ("batchtex-aniso_a4").
std::string row_slug(const RowResult& r);

/// The rows table as fixed-width text (stdout) or markdown.
std::string rows_table_text(const Report& rep);
std::string rows_table_markdown(const Report& rep);
/// The stages: what was computed, how long each took, what was not computed and why.
std::string stages_text(const Report& rep);

void write_csv(const Report& rep, const std::string& file);
void write_markdown(const Report& rep, const std::string& file);
/// Each row's image and error heatmap (inferno, one scale for all rows) and the truth.
void write_images(const Report& rep);
/// pareto.dat, pareto.gp and, when gnuplot runs, pareto.png. Sets plot_written / plot_note.
void write_plot(Report& rep);
/// With stochastic rows: convergence.dat, convergence.gp and, when gnuplot runs,
/// convergence.png: RMSE against ns per pixel of each stochastic filter as K grows, beside
/// the exact rows of the same filters (a dashed level: more time does not lower them).
/// Sets convergence_written / convergence_note.
void write_convergence_plot(Report& rep);
void write_html(const Report& rep, const std::string& file);

}  // namespace batchtex::cli
