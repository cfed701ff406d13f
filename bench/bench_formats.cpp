// Texel formats: one texture as an 8-bit sRGB file would give it, held as float (the decoded
// values: the reference), half, uint16 and uint8 (linear) and as the sRGB codes (uint8
// sRGB, decoded in the kernels): bytes, time per filter on the ground plane and on 1M random
// requests, error against float; and an 8-bit .tx written with ImageBufAlgo::make_texture
// into the benchmark directory, loaded by batchtex (kept as 8-bit) and by OIIO.
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include <benchmark/benchmark.h>

#include "formats.h"
#include "report/oiio_texture.h"

namespace batchtex::bench {

namespace {

struct FormatTexture {
    std::string name;
    std::shared_ptr<const MipPyramid> tex;
};

struct FormatWorkload {
    const Workload* w;
    std::vector<FormatTexture> textures;          ///< [0]: float, the reference
    std::shared_ptr<const MipPyramid> tx8;        ///< the 8-bit .tx as batchtex loads it (half)
    std::shared_ptr<const MipPyramid> tx8_codes;  ///< the same, its sRGB codes kept (uint8)
    std::string tx8_path;
    std::unique_ptr<OiioTexture> oiio;
};

std::vector<std::unique_ptr<FormatWorkload>> g_format_workloads;

// The sRGB 8-bit codes of a linear image (alpha linear), and their decoded values.
Image srgb_codes(const Image& linear) {
    Image codes = linear;
    for (size_t i = 0; i < codes.texels.size(); ++i) {
        const float v = std::clamp(linear.texels[i], 0.0f, 1.0f);
        codes.texels[i] =
            float(int(i % 4) == 3 ? float_to_unorm8(v) : linear_to_srgb8(v)) * (1.0f / 255.0f);
    }
    return codes;
}

Image decoded(const Image& codes) {
    Image d = codes;
    const float* table = srgb8_to_linear_table();
    for (size_t i = 0; i < d.texels.size(); ++i) {
        const int code = int(std::lround(codes.texels[i] * 255.0f));
        d.texels[i] = int(i % 4) == 3 ? float(code) * (1.0f / 255.0f) : table[code];
    }
    return d;
}

// The formats of one texture given by its 8-bit sRGB codes: [0] float (the decoded values).
std::vector<FormatTexture> format_textures(const Image& codes) {
    const Image lin = decoded(codes);
    std::vector<FormatTexture> t;
    auto add = [&](const std::string& name, MipPyramid p) {
        t.push_back({name, std::make_shared<const MipPyramid>(std::move(p))});
    };
    add("float", MipPyramid(lin));
    add("half", MipPyramid(lin, TexelFormat::Half));
    add("uint16", MipPyramid(lin, TexelFormat::UInt16));
    add("uint8", MipPyramid(lin, TexelFormat::UInt8));
    add("uint8srgb", MipPyramid(lin, TexelFormat::UInt8, 0x7));
    return t;
}

// A ramp dense in the darks, where linear 8-bit bands and sRGB 8-bit does not.
std::vector<FormatTexture> ramp_textures() {
    Image lin(2048, 2048, 4);
    for (int y = 0; y < 2048; ++y)
        for (int x = 0; x < 2048; ++x)
            for (int c = 0; c < 4; ++c)
                lin.texel(x, y)[c] =
                    c == 3 ? 1.0f : float(std::pow((((x + 256 * c) % 2048) + 0.5) / 2048.0, 2.4));
    return format_textures(srgb_codes(lin));
}

// Each format's error against [0] (float) over the workload's first 200k requests, RGB:
// RMSE, max abs, and RMSE where the float result is below 0.02.
void print_errors(const std::vector<FormatTexture>& textures, const Workload& w, Isa isa) {
    const size_t n = std::min<size_t>(w.req.size(), 200000);
    SampleRequests req = w.req.view();
    req.n = n;
    std::printf("  error vs float: RMSE / max abs / RMSE where float < 0.02\n");
    for (Filter f : kAllFilters) {
        TextureOpt opt;
        opt.filter = f;
        std::vector<float> ref(4 * n), out(4 * n);
        sample(*textures[0].tex, opt, req, 4, ref.data(), SampleConfig{0, isa});
        std::printf("  %-10s", filter_name(f));
        for (size_t k = 1; k < textures.size(); ++k) {
            sample(*textures[k].tex, opt, req, 4, out.data(), SampleConfig{0, isa});
            double se = 0, mx = 0, se_dark = 0;
            size_t dark = 0;
            for (size_t i = 0; i < 3 * n; ++i) {
                const double e = double(out[i]) - ref[i];
                se += e * e;
                mx = std::max(mx, std::abs(e));
                if (ref[i] < 0.02f) se_dark += e * e, ++dark;
            }
            std::printf("  %s %.1e/%.1e/%.1e", textures[k].name.c_str(),
                        std::sqrt(se / double(3 * n)), mx,
                        dark ? std::sqrt(se_dark / double(dark)) : 0.0);
        }
        std::printf("\n");
    }
}

void bm_format(benchmark::State& st, const MipPyramid* tex, const Workload* w, Filter f, Isa isa) {
    TextureOpt opt;
    opt.filter = f;
    const SampleConfig cfg{1, isa};
    const size_t n = w->req.size();
    std::vector<float> out(4 * n);
    sample(*tex, opt, w->req.view(), 4, out.data(), cfg);
    for (auto _ : st) {
        sample(*tex, opt, w->req.view(), 4, out.data(), cfg);
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
}

void bm_oiio8(benchmark::State& st, FormatWorkload* fw, OiioMode mode) {
    const Workload* w = fw->w;
    if (!fw->oiio)
        fw->oiio = std::make_unique<OiioTexture>(fw->tx8_path, Wrap::Periodic, Wrap::Periodic);
    const size_t n = w->req.size();
    std::vector<float> out(4 * n);
    fw->oiio->sample(mode, w->req.view(), 4, out.data());
    for (auto _ : st) {
        fw->oiio->sample(mode, w->req.view(), 4, out.data());
        benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(n));
}

std::string format_name(const std::string& w, const std::string& tex, Filter f) {
    return "format/" + w + "/" + filter_name(f) + "/" + tex;
}

}  // namespace

void register_format_benchmarks(const std::vector<Workload>& workloads, const std::string& dir,
                                Isa isa) {
    for (const Workload& w : workloads) {
        if (w.name != "ground2048" && w.name != "random2048") continue;
        auto fw = std::make_unique<FormatWorkload>();
        fw->w = &w;
        const Image codes = srgb_codes(Image(w.tex->level(0)));
        fw->textures = format_textures(codes);
        // The same codes as an 8-bit .tx (maketx's API), for OIIO and batchtex alike.
        fw->tx8_path = dir + "/" + w.name + "-srgb8.tx";
        write_tx(codes, fw->tx8_path, Wrap::Periodic, Wrap::Periodic, true);
        fw->tx8 = std::make_shared<const MipPyramid>(load_texture(fw->tx8_path));
        LoadOptions codes_kept;
        codes_kept.srgb8_format = TexelFormat::UInt8;
        fw->tx8_codes = std::make_shared<const MipPyramid>(load_texture(fw->tx8_path, codes_kept));
        for (Filter f : kAllFilters) {
            for (const FormatTexture& t : fw->textures)
                benchmark::RegisterBenchmark(format_name(w.name, t.name, f).c_str(), bm_format,
                                             t.tex.get(), &w, f, isa)
                    ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark(format_name(w.name, "tx8", f).c_str(), bm_format,
                                         fw->tx8.get(), &w, f, isa)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark(format_name(w.name, "tx8u8", f).c_str(), bm_format,
                                         fw->tx8_codes.get(), &w, f, isa)
                ->Unit(benchmark::kMillisecond);
        }
        for (OiioMode m : {OiioMode::Trilinear, OiioMode::Aniso})
            benchmark::RegisterBenchmark(
                ("format/" + w.name + "/oiio_tx8/" + oiio_mode_name(m)).c_str(), bm_oiio8, fw.get(),
                m)
                ->Unit(benchmark::kMillisecond);
        g_format_workloads.push_back(std::move(fw));
    }
}

void print_format_summary(const std::function<double(const std::string&)>& ns_of, Isa isa) {
    bool ran = false;
    for (const auto& fw : g_format_workloads)
        for (Filter f : kAllFilters) ran = ran || ns_of(format_name(fw->w->name, "float", f)) > 0;
    if (!ran) return;
    std::printf("\nTexel formats: bytes of texel storage (one 2048^2 RGBA pyramid)\n");
    const FormatWorkload& first = *g_format_workloads[0];
    const double fbytes = double(first.textures[0].tex->bytes());
    for (const FormatTexture& t : first.textures)
        std::printf("  %-10s %12zu bytes  %.3f of float\n", t.name.c_str(), t.tex->bytes(),
                    double(t.tex->bytes()) / fbytes);
    std::printf("  %-10s %12zu bytes  %.3f of float (the 8-bit sRGB .tx, loaded as %s)\n", "tx8",
                first.tx8->bytes(), double(first.tx8->bytes()) / fbytes,
                texel_format_name(first.tx8->format()));
    std::printf(
        "  %-10s %12zu bytes  %.3f of float (the same, codes kept: + the %zu-byte sRGB "
        "table)\n",
        "tx8u8", first.tx8_codes->bytes(), double(first.tx8_codes->bytes()) / fbytes,
        256 * sizeof(float));
    for (const auto& fw : g_format_workloads) {
        const Workload& w = *fw->w;
        std::printf("\n%s (%zu requests, %s, 1 thread): ns/sample, ratio to float\n",
                    w.name.c_str(), w.req.size(), isa_name(isa));
        std::printf("  %-10s", "filter");
        for (const FormatTexture& t : fw->textures) std::printf(" %20s", t.name.c_str());
        std::printf(" %20s %20s\n", "tx8", "tx8u8");
        for (Filter f : kAllFilters) {
            const double base = ns_of(format_name(w.name, "float", f));
            std::printf("  %-10s", filter_name(f));
            for (const FormatTexture& t : fw->textures) {
                const double ns = ns_of(format_name(w.name, t.name, f));
                std::printf("   %8.1f (%5.2fx)  ", ns, base > 0 ? ns / base : 0.0);
            }
            for (const char* t : {"tx8", "tx8u8"}) {
                const double ns = ns_of(format_name(w.name, t, f));
                std::printf("   %8.1f (%5.2fx)  ", ns, base > 0 ? ns / base : 0.0);
            }
            std::printf("\n");
        }
        print_errors(fw->textures, w, isa);
        if (w.name == "ground2048") {
            std::printf(
                "  the same on a dark ramp (linear ((x + 0.5) / 2048)^2.4, 2048^2, from its "
                "8-bit sRGB codes):\n");
            print_errors(ramp_textures(), w, isa);
        }
        const double oiio_aniso = ns_of("format/" + w.name + "/oiio_tx8/aniso16");
        const double oiio_tri = ns_of("format/" + w.name + "/oiio_tx8/trilinear");
        std::printf("  the 8-bit .tx in OIIO: trilinear %.1f, aniso16 %.1f ns/sample\n", oiio_tri,
                    oiio_aniso);
        for (const char* t : {"tx8", "tx8u8"})
            std::printf(
                "  OIIO aniso16 over batchtex %s: trilinear %.1fx, aniso %.1fx, ewa %.1fx; "
                "OIIO trilinear over batchtex trilinear %.1fx\n",
                t, oiio_aniso / ns_of(format_name(w.name, t, Filter::Trilinear)),
                oiio_aniso / ns_of(format_name(w.name, t, Filter::Aniso)),
                oiio_aniso / ns_of(format_name(w.name, t, Filter::EWA)),
                oiio_tri / ns_of(format_name(w.name, t, Filter::Trilinear)));
    }
}

}  // namespace batchtex::bench
