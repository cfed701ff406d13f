#include "cli.h"

#include <algorithm>
#include <sys/stat.h>

namespace batchtex::cli {

Args::Args(const std::vector<std::string>& argv, const std::vector<std::string>& value_opts,
           const std::vector<std::string>& flag_opts) {
    auto known = [](const std::vector<std::string>& v, const std::string& n) {
        return std::find(v.begin(), v.end(), n) != v.end();
    };
    for (size_t i = 0; i < argv.size(); ++i) {
        const std::string& a = argv[i];
        if (a.size() < 2 || a[0] != '-' || (a[1] >= '0' && a[1] <= '9')) {
            positional_.push_back(a);
            continue;
        }
        std::string name = a.substr(a[1] == '-' ? 2 : 1);
        std::string value;
        const size_t eq = name.find('=');
        const bool inline_value = eq != std::string::npos;
        if (inline_value) value = name.substr(eq + 1), name = name.substr(0, eq);
        if (known(flag_opts, name)) {
            values_[name] = "1";
        } else if (known(value_opts, name)) {
            if (!inline_value) {
                if (i + 1 >= argv.size()) throw Error("option " + a + " needs a value");
                value = argv[++i];
            }
            values_[name] = value;
        } else {
            throw Error("unknown option '" + a + "'");
        }
    }
}

std::string Args::get(const std::string& name, const std::string& def) const {
    auto it = values_.find(name);
    return it == values_.end() ? def : it->second;
}

int Args::get_int(const std::string& name, int def) const {
    if (!has(name)) return def;
    const std::string v = get(name, "");
    size_t pos = 0;
    int r = 0;
    try {
        r = std::stoi(v, &pos);
    } catch (...) {
        pos = 0;
    }
    if (pos != v.size() || v.empty()) throw Error("--" + name + ": '" + v + "' is not an integer");
    return r;
}

double Args::get_double(const std::string& name, double def) const {
    if (!has(name)) return def;
    const std::string v = get(name, "");
    size_t pos = 0;
    double r = 0;
    try {
        r = std::stod(v, &pos);
    } catch (...) {
        pos = 0;
    }
    if (pos != v.size() || v.empty()) throw Error("--" + name + ": '" + v + "' is not a number");
    return r;
}

std::string code_path(const MipPyramid& tex, const SampleConfig& config) {
    const Isa isa = resolved_isa(tex, config);
    if (isa == Isa::Scalar) return "scalar reference";
    return std::string(isa_name(isa)) + " kernels (" +
           (config.hw_gather && isa != Isa::SSE4 ? "gathers" : "loads") + ")";
}

bool file_exists(const std::string& path) {
    struct stat st;
    return ::stat(path.c_str(), &st) == 0;
}

void make_dir(const std::string& dir) {
    if (::mkdir(dir.c_str(), 0755) != 0 && !file_exists(dir))
        throw Error("cannot create directory '" + dir + "'");
}

}  // namespace batchtex::cli
