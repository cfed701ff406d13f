// The hard-input table (tests/hard_inputs_table.h) on every filter x wrap mode x code path
// (the scalar reference and every SIMD ISA the CPU has), and the doc page generated from it.
//
// Each row runs inside a batch: once between two normal requests and once among the other
// rows of its texture, so a hard lane never leaks into its neighbours. Every path must give
// the row's documented result, and the SIMD paths the scalar reference's result within the
// tolerance of test::kernel_tolerance (point bit-exact; ewa 2e-5, the others 4e-6, times
// 1 + |ref|; NaN where the reference is NaN, +-Inf where it is +-Inf).
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "hard_inputs_table.h"
#include "test_util.h"

using namespace batchtex;
using namespace batchtex::hard;

namespace {

bool close(float a, float ref, float tol) {
    if (std::isnan(ref)) return std::isnan(a);
    if (std::isinf(ref)) return a == ref;
    return std::abs(double(a) - ref) <= tol * (1.0 + std::abs(double(ref)));
}

TextureOpt options(Filter f, Wrap w) {
    TextureOpt o;
    o.filter = f;
    o.swrap = o.twrap = w;
    o.fill = kFill;
    return o;
}

// Results of reqs on one path: out[i] holds request i's channels.
std::vector<std::vector<float>> run(const MipPyramid& tex, const TextureOpt& o,
                                    const std::vector<Req>& reqs, Isa isa) {
    const size_t n = reqs.size();
    std::vector<float> s(n), t(n), a(n), b(n), c(n), d(n);
    for (size_t i = 0; i < n; ++i) {
        s[i] = reqs[i].s, t[i] = reqs[i].t, a[i] = reqs[i].dsdx, b[i] = reqs[i].dtdx;
        c[i] = reqs[i].dsdy, d[i] = reqs[i].dtdy;
    }
    const int nc = tex.nchannels();
    std::vector<float> out(size_t(nc) * n);
    SampleConfig cfg;
    cfg.threads = 1;
    cfg.isa = isa;
    sample(tex, o, {s.data(), t.data(), a.data(), b.data(), c.data(), d.data(), n}, nc, out.data(),
           cfg);
    std::vector<std::vector<float>> r(n, std::vector<float>(nc));
    for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < nc; ++k) r[i][k] = out[size_t(k) * n + i];
    return r;
}

std::vector<Isa> paths() {
    std::vector<Isa> p = supported_isas();  // Scalar first
    return p;
}

std::string show(const std::vector<float>& v) {
    std::ostringstream o;
    o.precision(9);
    for (size_t i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v[i];
    return o.str();
}

struct Range {
    float lo = kInf, hi = -kInf;
};
Range texel_range(const MipPyramid& tex) {
    Range r;
    const ImageView b = tex.level(0);
    for (size_t i = 0; i < b.size(); ++i)
        if (std::isfinite(b.data[i]))
            r.lo = std::min(r.lo, b.data[i]), r.hi = std::max(r.hi, b.data[i]);
    return r;
}

// Checks got against the row's outcome; "" when it holds, else what is wrong.
std::string check_outcome(const Outcome& e, Filter f, const std::vector<float>& got,
                          const MipPyramid& tex, const Req& r, const std::vector<float>& like) {
    const float tol = test::kernel_tolerance(f);
    const Range range = texel_range(tex);
    for (size_t c = 0; c < got.size(); ++c) {
        const float v = got[c];
        bool ok = true;
        switch (e.kind) {
            case Expect::Fill:
                ok = v == kFill;
                break;
            case Expect::Zero:
                ok = v == 0.0f;
                break;
            case Expect::Same:
            case Expect::SameClean:
                ok = close(v, like[c], tol);
                break;
            case Expect::Mean:
                ok = close(v, float(tex.mean()[c]), std::max(tol, 1e-5f));
                break;
            case Expect::Texel: {
                const ImageView lv = tex.level(e.level);
                const int x = std::min(lv.width - 1, int(std::floor(r.s * lv.width)));
                const int y = std::min(lv.height - 1, int(std::floor(r.t * lv.height)));
                ok = close(v, lv.texel(x, y)[c], std::max(tol, 1e-6f));
                break;
            }
            case Expect::InRange:
            case Expect::InRange0: {
                const float lo = e.kind == Expect::InRange0 ? std::min(0.0f, range.lo) : range.lo;
                const float slack = f == Filter::Bicubic ? 0.3f * (range.hi - lo) : 1e-6f + tol;
                ok = std::isfinite(v) && v >= lo - slack && v <= range.hi + slack;
                break;
            }
            case Expect::NaN:
                ok = std::isnan(v);
                break;
            case Expect::Inf:
                ok = v == kInf;
                break;
        }
        if (!ok) {
            std::ostringstream o;
            o << "channel " << c << " is " << v;
            if (e.kind == Expect::Same || e.kind == Expect::SameClean)
                o << ", expected " << show(like);
            if (e.kind == Expect::Mean) o << ", mean " << tex.mean()[c];
            return o.str();
        }
    }
    return {};
}

const char* expect_name(Expect e) {
    switch (e) {
        case Expect::Fill:
            return "fill";
        case Expect::Zero:
            return "zero";
        case Expect::Same:
            return "same";
        case Expect::SameClean:
            return "same-clean";
        case Expect::Mean:
            return "mean";
        case Expect::Texel:
            return "texel";
        case Expect::InRange:
            return "in-range";
        case Expect::InRange0:
            return "in-range-0";
        case Expect::NaN:
            return "nan";
        case Expect::Inf:
            return "inf";
    }
    return "?";
}

std::string doc_page() {
    std::ostringstream o;
    const auto& table = rows();
    const size_t npaths =
        4;  // scalar, sse4, avx2, avx512 (the CI machine's; fewer on a CPU without them)
    o << "# Hard inputs\n\n"
      << "<!-- Generated from tests/hard_inputs_table.h by the test \"hard inputs: "
         "tests/hard_inputs.md is\n"
      << "     generated from the table\"; regenerate with BATCHTEX_UPDATE_DOCS=1 batchtex_tests "
         "-tc='hard inputs: tests/hard_inputs.md*'. -->\n\n"
      << "Every row is one request with one documented result. `tests/hard_input_table_test.cpp` "
         "runs each\n"
      << "row on every filter (" << std::size(kAllFilters) << "), wrap mode ("
      << std::size(kAllWraps)
      << ") and code path (the scalar reference and each SIMD ISA the CPU has: " << npaths
      << " on an AVX-512 machine), inside a batch next to normal requests and next to the other "
         "rows: "
      << table.size() << " rows, "
      << table.size() * std::size(kAllFilters) * std::size(kAllWraps) * npaths
      << " checks. Each path must give the stated result, and the SIMD paths must give the scalar\n"
      << "reference's result within the kernels' tolerance (point bit-exact; ewa 2e-5, the others "
         "4e-6, times\n"
      << "1 + |ref|; NaN and Inf exactly). `fill` is `TextureOpt::fill` (-1 in the test). \"In "
         "range\"\n"
      << "means finite and within the texture's texel range (bicubic, Catmull-Rom: 0.3 of the "
         "range wider).\n"
      << "\"The same as X\" is X's result on the same path, within the tolerance.\n\n"
      << "The cost bound is the row's ns/sample relative to the `normal` row (64x48 texture), on "
         "the worst\n"
      << "filter and path (scalar or the best ISA, one thread, 16384 copies of the request), as "
         "measured by\n"
      << "`batchtex_bench --benchmark_filter='^hard/' --benchmark_min_time=0.05`, which prints "
         "each ratio against\n"
      << "its bound. It is a benchmark figure, not a timed test: each bound is 1.5x the worst "
         "ratio of two such\n"
      << "runs on the project's 2-core AVX-512 VM (rounded up to 0.5, at least 1.5x), so a row "
         "past its bound\n"
      << "in the benchmark's summary flags a regression. The 64x48 texture is cache-resident: the "
         "ratios\n"
      << "measure arithmetic and loop counts, not memory traffic.\n\n"
      << "Textures: 64x48 RGB random; 75x37 grey (odd levels 75x37 37x18 18x9 9x4 4x2 2x1 1x1); "
         "1x1 (0.2, 0.9);\n"
      << "1x23, 17x1 and 4096x1 grey; the 64x48 one with texel (40, 30) NaN or +Inf in every "
         "channel.\n\n"
      << "| # | name | texture | input | result | cost bound |\n|---|---|---|---|---|---|\n";
    int i = 0;
    for (const Row& r : table) {
        char bound[32];
        std::snprintf(bound, sizeof bound, "%.1fx", double(r.cost_bound));
        o << "| " << ++i << " | `" << r.name << "` | " << tex_name(r.tex) << " | " << r.input
          << " | " << r.result << " | " << bound << " |\n";
    }
    return o.str();
}

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream o;
    o << f.rdbuf();
    return o.str();
}

}  // namespace

TEST_CASE("hard inputs: every row of the table on every filter, wrap mode and path") {
    const auto& table = rows();
    REQUIRE(table.size() >= 40);
    const MipPyramid clean = make_texture(Tex::Random);
    std::map<Tex, std::vector<const Row*>> by_tex;
    for (const Row& r : table) by_tex[r.tex].push_back(&r);
    std::vector<std::string> failures;
    size_t checks = 0;
    for (const auto& [kind, trows] : by_tex) {
        const MipPyramid tex = make_texture(kind);
        std::vector<Req> reqs;  // normal, row 0, normal, row 1, ..., normal, then every row again
        for (const Row* r : trows) {
            reqs.push_back(kNormal);
            reqs.push_back(resolve(r->r, tex));
        }
        reqs.push_back(kNormal);
        for (const Row* r : trows) reqs.push_back(resolve(r->r, tex));
        const size_t m = trows.size();
        for (Filter f : kAllFilters)
            for (Wrap w : kAllWraps) {
                const TextureOpt o = options(f, w);
                std::vector<std::vector<float>> ref;
                for (Isa isa : paths()) {
                    const auto got = run(tex, o, reqs, isa);
                    for (size_t k = 0; k < m; ++k) {
                        const Row& row = *trows[k];
                        const Req r = resolve(row.r, tex);
                        const std::vector<float>& a = got[2 * k + 1];
                        const std::vector<float>& b = got[2 * m + 1 + k];
                        const std::string where = std::string(row.name) + " " + filter_name(f) +
                                                  " " + wrap_name(w) + " " + isa_name(isa) + ": ";
                        ++checks;
                        // Identical wherever it sits in a batch.
                        for (size_t c = 0; c < a.size(); ++c)
                            if (!(a[c] == b[c] || (std::isnan(a[c]) && std::isnan(b[c]))))
                                failures.push_back(where + "depends on its neighbours: " + show(a) +
                                                   " vs " + show(b));
                        const Outcome e = row.expect(f, w);
                        std::vector<float> like;
                        if (e.kind == Expect::Same) like = run(tex, o, {e.like}, isa)[0];
                        if (e.kind == Expect::SameClean) like = run(clean, o, {r}, isa)[0];
                        const std::string bad = check_outcome(e, f, a, tex, r, like);
                        if (!bad.empty())
                            failures.push_back(where + "expected " + expect_name(e.kind) + ": " +
                                               bad + " (got " + show(a) + ")");
                        // The SIMD paths against the scalar reference.
                        if (isa == Isa::Scalar) {
                            ref.push_back(a);
                        } else {
                            for (size_t c = 0; c < a.size(); ++c)
                                if (!close(a[c], ref[k][c], test::kernel_tolerance(f)))
                                    failures.push_back(
                                        where + "differs from the scalar reference: " + show(a) +
                                        " vs " + show(ref[k]));
                        }
                    }
                }
            }
    }
    MESSAGE(table.size() << " rows, " << checks << " row x filter x wrap x path checks, "
                         << failures.size() << " failures");
    for (size_t i = 0; i < failures.size() && i < 100000; ++i) FAIL_CHECK(failures[i]);
    CHECK(failures.empty());
}

TEST_CASE("hard inputs: tests/hard_inputs.md is generated from the table") {
    const std::string path = std::string(BATCHTEX_SOURCE_DIR) + "/tests/hard_inputs.md";
    const std::string page = doc_page();
    if (const char* u = std::getenv("BATCHTEX_UPDATE_DOCS"); u && std::string(u) == "1") {
        std::ofstream(path, std::ios::binary) << page;
        MESSAGE("wrote " << path);
    }
    const bool in_sync = read_file(path) == page;
    CHECK_MESSAGE(in_sync, path << " is out of date: run BATCHTEX_UPDATE_DOCS=1 "
                                << "batchtex_tests -tc='hard inputs: tests/hard_inputs.md*'");
}

TEST_CASE("hard inputs: row names are unique and every row's outcome is defined") {
    std::map<std::string, int> seen;
    for (const Row& r : rows()) {
        CHECK_MESSAGE(++seen[r.name] == 1, r.name);
        CHECK(r.cost_bound >= 1.0f);
        for (Filter f : kAllFilters)
            for (Wrap w : kAllWraps) (void)r.expect(f, w);
    }
}
