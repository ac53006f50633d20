#include "run_report.hpp"

#include <algorithm>
#include <cstdio>

#include <simffd/version.hpp>

namespace simffd::app {

using nlohmann::json;

json make_summary(const Scene& scene, const RunResult& result, const RunTotals& t) {
    const RunSettings& run = scene.run;
    json per_frame = json::array();
    std::size_t max_inverted = 0;
    float worst_stretch = 1.0f, max_lift = 0, max_disp = 0, max_change = 0, max_angle = 0, max_risk = 0;
    for (const FrameRecord& r : result.frames) {
        per_frame.push_back({{"frame", r.frame},
                             {"time", r.time},
                             {"tip_angle_deg", r.tip_angle_deg},
                             {"tip_lift", r.tip_lift},
                             {"max_lift", r.max_lift},
                             {"max_displacement", r.max_displacement},
                             {"mean_displacement", r.mean_displacement},
                             {"max_stretch", r.max_stretch},
                             {"inverted_tets", r.inverted_tets},
                             {"max_temperature", r.max_temperature},
                             {"burning_fraction", r.burning_fraction},
                             {"charred_fraction", r.charred_fraction},
                             {"lattice_change", r.lattice_change},
                             {"max_risk", r.max_risk},
                             {"mean_lift", r.mean_lift}});
        max_inverted = std::max(max_inverted, r.inverted_tets);
        worst_stretch = std::max(worst_stretch, r.max_stretch);
        max_lift = std::max(max_lift, r.max_lift);
        max_disp = std::max(max_disp, r.max_displacement);
        max_change = std::max(max_change, r.lattice_change);
        if (std::abs(r.tip_angle_deg) > std::abs(max_angle)) max_angle = r.tip_angle_deg;
        max_risk = std::max(max_risk, r.max_risk);
    }
    const FrameRecord& last = result.frames.back();
    const int gs = t.gpu_steps;
    json gpu_json = nullptr;
    if (gs > 0)
        gpu_json = {{"average", t.gpu_sum.average_ms / gs},
                    {"deform", t.gpu_sum.deform_ms / gs},
                    {"relax", t.gpu_sum.relax_ms / gs},
                    {"apply", t.gpu_sum.apply_ms / gs},
                    {"total", t.gpu_sum.total_ms / gs}};
    json sj;
    sj["simffd_version"] = version_string();
    sj["scene"] = scene_to_json(scene);
    sj["device"] = t.device;
    sj["backend"] = run.backend;
    sj["mesh"] = {{"vertices", t.vertices},
                  {"triangles", t.triangles},
                  {"source", scene.mesh.file.empty() ? "builtin" : scene.mesh.file}};
    sj["lattice"] = {{"cells", {t.cells.x, t.cells.y, t.cells.z}}, {"vertices", t.lattice_vertices}};
    sj["frames"] = run.frames;
    sj["steps"] = double(run.frames) * run.substeps;
    sj["simulated_seconds"] = t.simulated_seconds;
    const Timers& tm = t.timers;
    sj["timings_ms"] = {{"total", t.total_ms}, {"burn", tm.burn},         {"deform", tm.deform},
                        {"render", tm.render}, {"readback", tm.readback}, {"verify_cpu", tm.verify},
                        {"png", tm.png},       {"meshes", tm.meshes},     {"animation", tm.animation},
                        {"video", tm.video},   {"plots", tm.plots},       {"gpu_per_step", gpu_json}};
    sj["verify"] = {{"enabled", t.verified},
                    {"tolerance", run.verify_tolerance},
                    {"max_error", t.verified ? t.worst.to_json() : json(nullptr)},
                    {"passed", t.verify_ok}};
    sj["inverted_tets"] = {{"max", max_inverted}, {"final", last.inverted_tets}};
    sj["worst_stretch"] = worst_stretch;
    sj["validation_messages"] = t.validation_messages;
    sj["camera"] = {{"azimuth_deg", t.camera_azimuth_deg}, {"elevation_deg", scene.camera.elevation_deg}};
    sj["final"] = {{"tip_angle_deg", last.tip_angle_deg},
                   {"tip_lift", last.tip_lift},
                   {"max_lift", last.max_lift},
                   {"max_displacement", last.max_displacement},
                   {"mean_displacement", last.mean_displacement},
                   {"mean_lift", last.mean_lift},
                   {"charred_fraction", last.charred_fraction}};
    sj["extremes"] = {{"tip_angle_deg", max_angle},
                      {"max_lift", max_lift},
                      {"max_displacement", max_disp},
                      {"lattice_change", max_change},
                      {"max_risk", max_risk}};
    sj["outputs"] = t.outputs;
    sj["notes"] = t.notes;
    sj["ignited"] = t.ignited;
    if (!t.highlight.is_null()) sj["highlight"] = t.highlight;
    // Metal: moment / yield moment per cell (> 1: bending plastically), from the held end.
    sj["fracture_risk"] = t.cell_risk.empty() ? json(nullptr)
                                              : json{{"per_cell", t.cell_risk}, {"max", last.max_risk}};
    sj["per_frame"] = per_frame;
    return sj;
}

void print_report(const Scene& scene, const RunResult& result, const RunTotals& t, const std::string& out) {
    const RunSettings& run = scene.run;
    const Timers& tm = t.timers;
    const FrameRecord& last = result.frames.back();
    std::size_t max_inverted = 0;
    float worst_stretch = 1.0f;
    for (const FrameRecord& r : result.frames)
        max_inverted = std::max(max_inverted, r.inverted_tets), worst_stretch = std::max(worst_stretch, r.max_stretch);
    std::fprintf(stderr,
                 "simffd: %d frames (%s, %s backend, %zu vertices) in %.2f s\n"
                 "  per frame: burn %.1f ms, deform %.1f ms, render %.1f ms, png %.1f ms\n",
                 run.frames, t.device.c_str(), run.backend.c_str(), t.vertices, t.total_ms / 1000.0,
                 tm.burn / run.frames, tm.deform / run.frames, tm.render / run.frames, tm.png / run.frames);
    if (t.gpu_steps > 0)
        std::fprintf(stderr, "  device per step: average %.3f, deform %.3f, relax %.3f, apply %.3f ms\n",
                     t.gpu_sum.average_ms / t.gpu_steps, t.gpu_sum.deform_ms / t.gpu_steps,
                     t.gpu_sum.relax_ms / t.gpu_steps, t.gpu_sum.apply_ms / t.gpu_steps);
    std::fprintf(stderr,
                 "  final tip angle %.1f deg, max lift %.3f, max displacement %.1f%% of the diagonal, "
                 "worst stretch %.3f, inverted tets %zu\n",
                 last.tip_angle_deg, last.max_lift, 100.0 * last.max_displacement, worst_stretch, max_inverted);
    if (t.verified) {
        const StageErrors& w = t.worst;
        std::fprintf(stderr,
                     "  verify (max rel. GPU-CPU error): faces %.2e drive %.2e state %.2e lattice %.2e "
                     "relaxed %.2e positions %.2e normals %.2e -> %s (tolerance %.1e)\n",
                     w.face_values, w.drive, w.state, w.lattice_deformed, w.lattice_relaxed, w.positions, w.normals,
                     t.verify_ok ? "ok" : "FAILED", run.verify_tolerance);
    }
    if (t.highlight.contains("volume_ratio_high_low") && t.highlight["volume_ratio_high_low"].is_number())
        std::fprintf(stderr, "  highlight: field %s, volume ratio high/low %.2f\n",
                     t.highlight["field"].get<std::string>().c_str(),
                     t.highlight["volume_ratio_high_low"].get<double>());
    std::fprintf(stderr, "  output: %s\n", out.c_str());
}

}  // namespace simffd::app
