// The batchtex command: argument parsing and helpers shared by the subcommands.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "batchtex/sampler.h"
#include "batchtex/types.h"

#include "base/timer.h"

namespace batchtex::cli {

/// Options given as "--name value" or "-n value" (one dash or two), flags as "--name",
/// and positional arguments. Unknown options are an Error naming them.
class Args {
  public:
    /// value_opts take a value, flag_opts do not (names without dashes).
    Args(const std::vector<std::string>& argv, const std::vector<std::string>& value_opts,
         const std::vector<std::string>& flag_opts);
    bool has(const std::string& name) const { return values_.count(name) > 0; }
    std::string get(const std::string& name, const std::string& def) const;
    int get_int(const std::string& name, int def) const;
    double get_double(const std::string& name, double def) const;
    const std::vector<std::string>& positional() const { return positional_; }

  private:
    std::map<std::string, std::string> values_;
    std::vector<std::string> positional_;
};

/// Median of repeated timings of fn(), in seconds of wall time.
template <class Fn>
double median_seconds(int repeat, Fn&& fn) {
    return base::median_seconds(repeat, false, fn);
}

/// The code path a sampling config runs, e.g. "avx512 kernels (loads)" (reported with
/// every timing).
std::string code_path(const MipPyramid& tex, const SampleConfig& config);

/// Whether a path exists; make_dir creates a directory unless it exists (Error naming it).
bool file_exists(const std::string& path);
void make_dir(const std::string& dir);

int cmd_sample(const std::vector<std::string>& argv);
int cmd_info(const std::vector<std::string>& argv);
int cmd_render(const std::vector<std::string>& argv);
int cmd_truth(const std::vector<std::string>& argv);
int cmd_report(const std::vector<std::string>& argv);
int cmd_requests(const std::vector<std::string>& argv);
int cmd_hdrmerge(const std::vector<std::string>& argv);
int cmd_lean(const std::vector<std::string>& argv);
int cmd_leadr(const std::vector<std::string>& argv);
int cmd_envconvert(const std::vector<std::string>& argv);
int cmd_envsky(const std::vector<std::string>& argv);
int cmd_envview(const std::vector<std::string>& argv);
int cmd_envsample(const std::vector<std::string>& argv);
int cmd_envpdf(const std::vector<std::string>& argv);

}  // namespace batchtex::cli
