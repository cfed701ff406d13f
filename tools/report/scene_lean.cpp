// The LEAN rows of a scene with a normal map: each run's filter on naive filtered normals
// and through LEAN moment maps, against a supersampled truth of the shading, through
// lean_scene.h.
#include <chrono>

#include "batchtex/lean.h"

#include "report/lean_scene.h"
#include "report/scene_run.h"

namespace batchtex {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}
}  // namespace

LeanRows run_lean_rows(const PreparedScene& sc, int repeat, bool progress, SceneRecord& rec) {
    const SceneDesc& d = sc.desc();
    if (!d.normal_map) throw Error("run_lean_rows: the scene has no normal_map");
    const NormalMapDesc& nm = *d.normal_map;
    auto t0 = Clock::now();
    const Image normals = nm.type == "file"
                              ? load_normal_map(nm.path, NormalEncoding::Auto, nm.flip_y)
                              : procedural_bump_normals(nm.size, nm.seed);
    rec.add("normal map", since(t0),
            nm.type == "file" ? "file " + nm.path
                              : "procedural bumps " + std::to_string(nm.size) + "^2");
    t0 = Clock::now();
    LeanOptions lo;
    lo.base_roughness = float(nm.roughness);
    const LeanMap moments = LeanMap::from_normals(normals, lo);
    rec.add("moment maps", since(t0),
            "LeanMap " + std::to_string(moments.width()) + "x" + std::to_string(moments.height()) +
                ", " + std::to_string(moments.moments().nlevels()) + " levels");
    rec.moment_maps_built = true;

    LeanRows out;
    for (const RunSpec& run : d.runs) {
        LeanSceneParams p;
        p.plane.width = d.width;
        p.plane.height = d.height;
        p.plane.camera_height = d.camera.position[1];
        p.plane.pitch_deg = d.camera.pitch_deg;
        p.plane.vfov_deg = d.camera.vfov_deg;
        p.plane.magnification = d.geometry.magnification;
        p.base_roughness = float(nm.roughness);
        p.f0 = float(nm.f0);
        for (int k = 0; k < 3; ++k) p.light_dir[k] = nm.light_direction[k];
        p.irradiance = float(nm.irradiance);
        p.opt = sc.texture_opt(run);
        p.config.threads = run.threads;
        p.config.isa = run.isa;
        p.repeat = repeat;
        p.samples = d.truth_samples;
        p.seed = d.truth_seed;
        p.progress = progress;
        t0 = Clock::now();
        LeanSceneResult r = render_lean_scene(normals, p);
        rec.add("lean scene", since(t0),
                "per run: naive and LEAN shading timed (median of " + std::to_string(repeat) +
                    "), the shading truth rendered (" + std::to_string(d.truth_samples) +
                    " subsamples/pixel)");
        for (int k = 0; k < 2; ++k) {
            RowResult row;
            row.engine = "batchtex";
            row.label = std::string(k ? "lean " : "naive ") + run.label();
            row.settings = run.settings() + (k ? " shading=lean" : " shading=naive-normals");
            row.ns_per_sample = k ? r.lean_ns : r.naive_ns;
            row.image = k ? r.lean : r.naive;
            row.error = score(sc, row.image, r.truth);
            rec.rows.push_back(row.engine + " " + row.label);
            out.rows.push_back(std::move(row));
        }
        if (out.truth.width == 0) out.truth = std::move(r.truth);
    }
    return out;
}

}  // namespace batchtex
