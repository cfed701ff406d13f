// Running a scene: only the stages it calls for, each timed; rows timed and scored.
#include "report/scene_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sys/stat.h>
#include <unistd.h>

#include "batchtex/footprint.h"
#include "batchtex/sampler.h"

#include "base/timer.h"
#include "plan/planner.h"
#include "report/truth.h"

namespace batchtex {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

uint64_t fnv1a(const void* data, size_t bytes, uint64_t h = 1469598103934665603ull) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
    return h;
}

std::string hex(uint64_t v) {
    char b[20];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
    return b;
}

void progress_bar(const char* what, const std::string& label, int done, int total) {
    const int bar = 30 * done / total;
    std::fprintf(stderr, "\r%s %-18.18s [%.*s%*s] %d/%d", what, label.c_str(), bar,
                 "##############################", 30 - bar, "", done, total);
    if (done == total) std::fputs("\r\033[K", stderr);
    std::fflush(stderr);
}

}  // namespace

void SceneRecord::add(const std::string& stage, double secs, const std::string& detail) {
    for (StageTime& s : stages)
        if (s.name == stage) {
            s.seconds += secs;
            if (!detail.empty()) s.detail = detail;
            return;
        }
    stages.push_back({stage, secs, detail});
}

double SceneRecord::seconds(const std::string& stage) const {
    for (const StageTime& s : stages)
        if (s.name == stage) return s.seconds;
    return 0;
}

bool SceneRecord::has(const std::string& stage) const {
    for (const StageTime& s : stages)
        if (s.name == stage) return true;
    return false;
}

struct PreparedScene::Impl {
    SceneDesc desc;
    MipPyramid tex;
    std::unique_ptr<GeometryMapping> mapping;
    RequestArrays all, hits;
    std::vector<uint8_t> cls, band;
    double band_limit[kNumBands] = {0, 0, 0};
    uint64_t texel_hash = 0;
};

PreparedScene::PreparedScene(const SceneDesc& desc, SceneRecord& rec)
    : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.desc = desc;
    const TextureDesc& td = desc.texture;
    auto t0 = Clock::now();
    if (td.type == TextureType::File) {
        LoadOptions lo;
        lo.linearize_srgb = td.linearize_srgb;
        m.tex = load_texture(td.path, lo);
        rec.add("load", since(t0), "file " + td.path + " (levels from the file, or built on load)");
    } else {
        const Image base = procedural_texture(td);
        rec.add("load", since(t0),
                std::string("procedural ") + texture_type_name(td.type) + " " +
                    std::to_string(td.size) + "x" + std::to_string(td.size));
        t0 = Clock::now();
        m.tex = MipPyramid(base);
        rec.add("pyramid", since(t0), std::to_string(m.tex.nlevels()) + " levels");
    }
    const ImageView l0 = m.tex.level(0);
    // The texels as held (float bytes for a float texture; the file's format when kept).
    m.texel_hash = fnv1a(l0.raw, l0.size() * texel_format_size(l0.format));

    t0 = Clock::now();
    const std::string where = desc.file.empty() ? std::string("scene ") + desc.name : desc.file;
    try {
        m.mapping = make_geometry(desc, m.tex.width(), m.tex.height());
    } catch (const Error& e) {
        throw Error(where + ": " + e.what());
    }
    std::vector<float> bg = desc.background;
    if (bg.empty())
        for (double v : m.tex.mean()) bg.push_back(float(v));
    bg.resize(size_t(m.tex.nchannels()), bg.empty() ? 0.0f : bg.back());
    m.mapping->set_background(bg);
    m.all = m.mapping->requests(desc.swrap, desc.twrap);
    m.hits = compact_hits(m.all);
    if (m.hits.size() == 0)
        throw Error(where + ": no pixel sees the " + geometry_name(desc.geometry.type) +
                    " (check camera and geometry)");

    // Footprint classes and distance bands of the hits (for the error split).
    const size_t n = m.hits.size();
    m.cls.resize(n);
    m.band.assign(n, 0);
    std::vector<double> dist(n);
    for (size_t i = 0; i < n; ++i) {
        const FootprintEllipse e =
            footprint_ellipse(texel_jacobian(m.hits.dsdx[i], m.hits.dtdx[i], m.hits.dsdy[i],
                                             m.hits.dtdy[i], m.tex.width(), m.tex.height()));
        m.cls[i] = e.major <= 1.0f ? 0 : e.major > kAnisotropicRatio * e.minor ? 2 : 1;
        const size_t p = m.hits.pixel[i];
        const double x = double(p % size_t(m.all.width)) + 0.5,
                     y = double(p / size_t(m.all.width)) + 0.5;
        if (!m.mapping->distance(x, y, dist[i])) dist[i] = 0;
    }
    if (n) {
        std::vector<double> sorted = dist;
        std::sort(sorted.begin(), sorted.end());
        const double lim[2] = {sorted[(n - 1) / 3], sorted[(2 * (n - 1)) / 3]};
        for (size_t i = 0; i < n; ++i)
            m.band[i] = dist[i] <= lim[0] ? 0 : dist[i] <= lim[1] ? 1 : 2;
        m.band_limit[0] = lim[0];
        m.band_limit[1] = lim[1];
        m.band_limit[2] = sorted.back();
    }
    rec.add("requests", since(t0),
            std::string(geometry_name(desc.geometry.type)) + ", " + std::to_string(n) + " of " +
                std::to_string(m.all.size()) + " pixels hit");
    // A normal map's moment maps and an environment's distribution would be built here,
    // and only here (rec.moment_maps_built / rec.env_distribution_built).
}

PreparedScene::~PreparedScene() = default;
PreparedScene::PreparedScene(PreparedScene&&) noexcept = default;

const SceneDesc& PreparedScene::desc() const noexcept {
    return impl_->desc;
}
const MipPyramid& PreparedScene::texture() const noexcept {
    return impl_->tex;
}
const GeometryMapping& PreparedScene::mapping() const noexcept {
    return *impl_->mapping;
}
const RequestArrays& PreparedScene::all() const noexcept {
    return impl_->all;
}
const RequestArrays& PreparedScene::hits() const noexcept {
    return impl_->hits;
}
const std::vector<uint8_t>& PreparedScene::footprint_class() const noexcept {
    return impl_->cls;
}
const std::vector<uint8_t>& PreparedScene::band() const noexcept {
    return impl_->band;
}
double PreparedScene::band_limit(int b) const noexcept {
    return impl_->band_limit[b];
}
int PreparedScene::compared_channels() const noexcept {
    return std::min(3, impl_->tex.nchannels());
}

std::string PreparedScene::truth_key() const {
    return impl_->desc.key() + " texels:" + hex(impl_->texel_hash);
}

TextureOpt PreparedScene::texture_opt(const RunSpec& run) const {
    TextureOpt o = run.opt;
    o.swrap = impl_->desc.swrap;
    o.twrap = impl_->desc.twrap;
    return o;
}

std::string truth_cache_file(const PreparedScene& sc, const std::string& cache_dir) {
    const std::string k = sc.truth_key();
    return cache_dir + "/truth-" + hex(fnv1a(k.data(), k.size())) + ".exr";
}

Image scene_truth(const PreparedScene& sc, const std::string& cache_dir, bool progress,
                  SceneRecord& rec) {
    const auto t0 = Clock::now();
    const SceneDesc& d = sc.desc();
    const int nc = sc.texture().nchannels();
    const std::string file = cache_dir.empty() ? "" : truth_cache_file(sc, cache_dir);
    struct stat st;
    if (!file.empty() && ::stat(file.c_str(), &st) == 0) {
        try {
            Image img = load_image(file, LoadOptions{false, false});
            if (img.width == d.width && img.height == d.height && img.nchannels == nc) {
                rec.truth_cached = true;
                rec.add("truth", since(t0), "from the cache " + file);
                return img;
            }
        } catch (const Error&) {
            // A broken cache file is rendered again below.
        }
    }
    TruthOptions topt;
    topt.samples = d.truth_samples;
    topt.seed = d.truth_seed;
    topt.swrap = d.swrap;
    topt.twrap = d.twrap;
    topt.threads = 0;
    topt.progress = progress;
    std::function<float(float)> shade;
    if (d.shading) shade = *d.shading;
    Image truth = render_truth(sc.mapping(), sc.texture(), topt, shade);
    if (!file.empty()) write_image(file, truth);
    rec.truth_rendered = true;
    rec.add(
        "truth", since(t0),
        "rendered, " + std::to_string(d.truth_samples) + " subsamples/pixel" +
            (d.shading ? std::string(", each shaded (") + d.shading->name() + ")" : std::string()) +
            (file.empty() ? "" : ", cached as " + file));
    return truth;
}

ErrorBreakdown score(const PreparedScene& sc, const Image& img, const Image& truth) {
    const RequestArrays& all = sc.all();
    const RequestArrays& hits = sc.hits();
    const int nc = sc.compared_channels();
    ErrorBreakdown e;
    e.all = compare_images(img, truth, nc, all.hit.data());
    std::vector<unsigned char> mask(all.size());
    for (int k = 0; k < kNumClasses + kNumBands; ++k) {
        std::fill(mask.begin(), mask.end(), 0);
        const std::vector<uint8_t>& which = k < kNumClasses ? sc.footprint_class() : sc.band();
        const int v = k < kNumClasses ? k : k - kNumClasses;
        for (size_t i = 0; i < hits.size(); ++i)
            if (which[i] == v) mask[hits.pixel[i]] = 1;
        (k < kNumClasses ? e.by_class[k] : e.by_band[v]) =
            compare_images(img, truth, nc, mask.data());
    }
    return e;
}

RowResult run_row(const PreparedScene& sc, const Image& truth, const std::string& engine,
                  const std::string& label, const std::string& settings, const SampleFn& fn,
                  int repeat, bool progress, SceneRecord& rec, bool one_thread) {
    const RequestArrays& hits = sc.hits();
    const int nc = sc.texture().nchannels();
    std::vector<float> result(size_t(nc) * hits.size());
    const SampleRequests req = hits.view();
    repeat = std::max(1, repeat);
    auto t0 = Clock::now();
    fn(req, result.data());  // warm-up: caches, OIIO's lazily read tiles
    std::vector<double> times;
    for (int r = 0; r < repeat; ++r) {
        if (progress) progress_bar("timing", engine + " " + label, r, repeat);
        if (one_thread) {
            const double c0 = base::thread_cpu_seconds();
            fn(req, result.data());
            times.push_back(base::thread_cpu_seconds() - c0);
        } else {
            const auto t1 = Clock::now();
            fn(req, result.data());
            times.push_back(since(t1));
        }
    }
    if (progress) progress_bar("timing", engine + " " + label, repeat, repeat);
    rec.add("sampling", since(t0),
            std::to_string(rec.rows.size() + 1) + " rows, each 1 warm-up + " +
                std::to_string(repeat) + " timed runs over " + std::to_string(hits.size()) +
                " requests");
    const double median = base::median(times);

    t0 = Clock::now();
    RowResult row;
    row.engine = engine;
    row.label = label;
    row.settings = settings;
    row.ns_per_sample = hits.size() ? median * 1e9 / double(hits.size()) : 0;
    row.image = compose_image(hits, result.data(), nc, sc.mapping().background());
    rec.add("shading", since(t0), "texture values to pixels");
    row.error = score(sc, row.image, truth);
    rec.rows.push_back(engine + " " + label);
    return row;
}

// The scene's texture held in a row's storage format, every level rounded from it.
MipPyramid stored_texture(const MipPyramid& tex, const std::string& storage) {
    std::vector<Image> levels;
    for (int l = 0; l < tex.nlevels(); ++l) levels.emplace_back(tex.level(l));
    if (storage == "uint8srgb") {
        unsigned srgb = 0;  // colour channels; alpha (2 or 4 channels: the last) stays linear
        const int colour =
            tex.nchannels() == 2 || tex.nchannels() == 4 ? tex.nchannels() - 1 : tex.nchannels();
        for (int c = 0; c < colour; ++c) srgb |= 1u << c;
        return MipPyramid::from_levels(levels, TexelFormat::UInt8, srgb);
    }
    return MipPyramid::from_levels(levels, parse_texel_format(storage));
}

RowResult run_batchtex(const PreparedScene& sc, const Image& truth, const RunSpec& run, int repeat,
                       bool progress, SceneRecord& rec) {
    const TextureOpt opt = sc.texture_opt(run);
    MipPyramid stored;
    if (!run.storage.empty()) {
        const auto t0 = Clock::now();
        stored = stored_texture(sc.texture(), run.storage);
        rec.add("storage", since(t0), "the texture held as " + run.storage + " for its row");
    }
    const MipPyramid& tex = run.storage.empty() ? sc.texture() : stored;
    SampleConfig config;
    config.threads = run.threads;
    config.isa = run.isa;
    const int nc = tex.nchannels();
    const RequestArrays& hits = sc.hits();
    if (plan::plan_pays(opt)) {
        // The planner's classification on its own (sample() repeats it inside sampling).
        std::vector<uint8_t> bucket(hits.size());
        const auto t0 = Clock::now();
        plan::classify(opt, tex.width(), tex.height(), tex.nlevels(), hits.dsdx.data(),
                       hits.dtdx.data(), hits.dsdy.data(), hits.dtdy.data(), hits.size(),
                       bucket.data());
        rec.add("planning", since(t0),
                "the planner's footprint classification, once per planned row");
    }
    const std::string settings = run.settings() + " isa_run=" + isa_name(resolved_isa(tex, config));
    const ShadingDesc* shade = sc.desc().shading ? &*sc.desc().shading : nullptr;
    std::vector<float> pass;
    // The row's texture values (shaded where the scene shades) under a draw seed.
    auto lookup = [&](uint64_t seed, const SampleRequests& req, float* result) {
        const size_t m = size_t(nc) * req.n;
        if (run.stochastic == 0) {
            sample(tex, opt, req, nc, result, config);
            if (shade)
                for (size_t i = 0; i < m; ++i) result[i] = (*shade)(result[i]);
            return;
        }
        if (!shade) {
            sample_stochastic(tex, opt, req, nc, result,
                              StochasticOpt{run.stochastic, seed, nullptr}, config);
            return;
        }
        // Filtering after shading: every draw shaded, then the K of a pixel averaged.
        pass.resize(m);
        std::fill(result, result + m, 0.0f);
        for (int k = 0; k < run.stochastic; ++k) {
            sample_stochastic(tex, opt, req, nc, pass.data(),
                              StochasticOpt{1, (seed << 16) + uint64_t(k), nullptr}, config);
            for (size_t i = 0; i < m; ++i) result[i] += (*shade)(pass[i]);
        }
        const float inv = 1.0f / float(run.stochastic);
        for (size_t i = 0; i < m; ++i) result[i] *= inv;
    };
    RowResult row = run_row(
        sc, truth, "batchtex", run.label(), settings,
        [&](const SampleRequests& req, float* result) { lookup(1, req, result); }, repeat, progress,
        rec, run.threads == 1);
    row.stochastic = run.stochastic;
    if (run.stochastic > 0) {
        // The variance of the estimate: a second run with another seed.
        const auto t0 = Clock::now();
        std::vector<float> other(size_t(nc) * hits.size());
        lookup(2, hits.view(), other.data());
        const Image img = compose_image(hits, other.data(), nc, sc.mapping().background());
        const int cc = sc.compared_channels();
        double sum = 0;
        for (size_t i = 0; i < hits.size(); ++i) {
            const size_t p = hits.pixel[i];
            for (int c = 0; c < cc; ++c) {
                const double d = double(img.texels[p * nc + c]) - row.image.texels[p * nc + c];
                sum += d * d;
            }
        }
        row.variance = hits.size() ? sum / (2.0 * double(hits.size()) * cc) : 0.0;
        rec.add("variance", since(t0), "stochastic rows: each run again with a second seed");
    }
    return row;
}

RowResult run_shaded_limit(const PreparedScene& sc, const Image& truth, const RunSpec& run,
                           int repeat, bool progress, SceneRecord& rec) {
    if (!sc.desc().shading) throw Error("run_shaded_limit: the scene has no shading");
    const auto t0 = Clock::now();
    const ShadingDesc& shade = *sc.desc().shading;
    const MipPyramid& tex = sc.texture();
    std::vector<Image> levels;
    for (int l = 0; l < tex.nlevels(); ++l) {
        levels.emplace_back(tex.level(l));
        for (float& v : levels.back().texels) v = shade(v);
    }
    const MipPyramid shaded = MipPyramid::from_levels(levels);
    rec.add("shaded levels", since(t0), "every level's texels shaded, for the limit rows");
    RunSpec exact = run;
    exact.stochastic = 0;
    const TextureOpt opt = sc.texture_opt(exact);
    SampleConfig config;
    config.threads = exact.threads;
    config.isa = exact.isa;
    const int nc = tex.nchannels();
    RowResult row = run_row(
        sc, truth, "batchtex", "limit " + exact.label(),
        exact.settings() + " on the shaded levels (the stochastic rows' limit)",
        [&](const SampleRequests& req, float* result) {
            sample(shaded, opt, req, nc, result, config);
        },
        repeat, progress, rec, exact.threads == 1);
    row.limit = true;
    return row;
}

std::vector<size_t> pareto_front(const std::vector<RowResult>& rows, const std::string& engine) {
    std::vector<size_t> front;
    auto in = [&](size_t i) { return engine.empty() || rows[i].engine == engine; };
    for (size_t i = 0; i < rows.size(); ++i) {
        if (!in(i)) continue;
        bool dominated = false;
        for (size_t j = 0; j < rows.size() && !dominated; ++j) {
            if (j == i || !in(j)) continue;
            const double ti = rows[i].ns_per_sample, tj = rows[j].ns_per_sample;
            const double ei = rows[i].error.all.rmse, ej = rows[j].error.all.rmse;
            dominated = tj <= ti && ej <= ei && (tj < ti || ej < ei);
        }
        if (!dominated) front.push_back(i);
    }
    std::sort(front.begin(), front.end(),
              [&](size_t a, size_t b) { return rows[a].ns_per_sample < rows[b].ns_per_sample; });
    return front;
}

std::vector<size_t> undominated_rows(const std::vector<RowResult>& rows, const std::string& by,
                                     const std::string& of) {
    std::vector<size_t> out;
    for (size_t i = 0; i < rows.size(); ++i) {
        if (rows[i].engine != of) continue;
        bool dominated = false;
        for (const RowResult& r : rows)
            if (r.engine == by && r.ns_per_sample < rows[i].ns_per_sample &&
                r.error.all.rmse <= rows[i].error.all.rmse)
                dominated = true;
        if (!dominated) out.push_back(i);
    }
    return out;
}

}  // namespace batchtex
