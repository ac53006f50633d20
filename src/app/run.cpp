#include "run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <span>

#include <simffd/error.hpp>
#include <simffd/version.hpp>
#include <simffd/vulkan.hpp>

#include "frame_metrics.hpp"
#include "gltf_export.hpp"
#include "image.hpp"
#include "mesh_io.hpp"
#include "output_dir.hpp"
#include "plots.hpp"
#include "renderer.hpp"
#include "run_report.hpp"

namespace simffd::app {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// ---- verification -----------------------------------------------------------------------
template <class V>
double rel_error(const std::vector<V>& gpu, const std::vector<V>& cpu) {
    if (gpu.size() != cpu.size()) return std::numeric_limits<double>::infinity();
    double diff = 0, scale = 0;
    for (std::size_t i = 0; i < cpu.size(); ++i)
        for (int c = 0; c < V::length(); ++c) {
            double a = gpu[i][c], b = cpu[i][c];
            if (std::isnan(a) != std::isnan(b)) return std::numeric_limits<double>::infinity();
            if (std::isnan(b)) continue;
            diff = std::max(diff, std::abs(a - b));
            scale = std::max(scale, std::abs(b));
        }
    return diff / std::max(scale, 1e-6);
}

// ---- colours from the burn state --------------------------------------------------------
std::uint32_t pack(glm::vec3 c) {
    glm::uvec3 u = glm::uvec3(glm::clamp(c, 0.0f, 1.0f) * 255.0f + 0.5f);
    return u.x | (u.y << 8) | (u.z << 16) | 0xff000000u;
}
float smoothstep(float a, float b, float x) {
    float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

VertexColor burn_color(glm::vec3 base, float T, float fuel, float initial_fuel, bool charred,
                       float rate) {
    const glm::vec3 scorched(0.36f, 0.2f, 0.09f), char_black(0.045f, 0.04f, 0.035f);
    float burnt = charred ? 1.0f
                          : smoothstep(0.1f, 0.8f, 1.0f - fuel / std::max(initial_fuel, 1e-6f));
    glm::vec3 albedo = glm::mix(base, scorched, 0.7f * smoothstep(420.0f, 620.0f, T));
    albedo = glm::mix(albedo, char_black, burnt);
    // Glow: dark red → orange → yellow with temperature; embers glow less than flaming wood.
    float g = smoothstep(650.0f, 1120.0f, T);
    glm::vec3 ramp = g < 0.6f ? glm::mix(glm::vec3(0.45f, 0.02f, 0.0f), glm::vec3(1.0f, 0.32f, 0.02f), g / 0.6f)
                              : glm::mix(glm::vec3(1.0f, 0.32f, 0.02f), glm::vec3(1.0f, 0.8f, 0.35f), (g - 0.6f) / 0.4f);
    float strength = g * (rate > 0.0f ? 1.0f : 0.6f);
    return {pack(albedo), pack(ramp * strength)};
}

struct Bounds {
    glm::vec3 lo{std::numeric_limits<float>::max()}, hi{-std::numeric_limits<float>::max()};
    void add(glm::vec3 p) { lo = glm::min(lo, p), hi = glm::max(hi, p); }
};

glm::vec3 transform_point(const glm::mat4& m, glm::vec3 p) { return glm::vec3(m * glm::vec4(p, 1.0f)); }

std::string frame_name(int f, const char* ext) {
    char name[64];
    std::snprintf(name, sizeof name, "frame_%04d.%s", f, ext);
    return name;
}


}  // namespace

double StageErrors::max() const {
    return std::max({face_values, drive, state, lattice_deformed, lattice_relaxed, positions, normals});
}

json StageErrors::to_json() const {
    return {{"face_values", face_values},
            {"drive", drive},
            {"state", state},
            {"lattice_deformed", lattice_deformed},
            {"lattice_relaxed", lattice_relaxed},
            {"positions", positions},
            {"normals", normals}};
}

StageErrors compare_stages(const StageData& g, const StageData& c) {
    StageErrors e;
    e.face_values = rel_error(g.face_values, c.face_values);
    e.drive = rel_error(g.drive, c.drive);
    e.state = rel_error(g.state, c.state);
    e.lattice_deformed = rel_error(g.lattice_deformed, c.lattice_deformed);
    e.lattice_relaxed = rel_error(g.lattice_relaxed, c.lattice_relaxed);
    e.positions = rel_error(g.positions, c.positions);
    e.normals = rel_error(g.normals, c.normals);
    return e;
}

Mesh scene_mesh(const Scene& s) {
    if (s.mesh.file.empty())
        return s.model == Model::match ? make_matchstick(s.mesh.target_vertices)
                                       : make_sheet(s.mesh.target_vertices);
    Mesh mesh = load_mesh(s.mesh.file, import_limits_from_environment());
    if (s.mesh.normalize) {
        if (s.model == Model::match)
            normalize_mesh(mesh, 5.0f, {2.5f, 0.0f, 0.0f});
        else
            normalize_mesh(mesh, 8.0f, {4.0f, 3.0f, 0.0f});
        compute_vertex_normals(mesh);
    }
    return mesh;
}

RunResult run_scene(const Scene& scene, const RunHooks& hooks) {
    validate_scene(scene);
    const RunSettings& run = scene.run;
    const auto t_start = Clock::now();
    RunTotals totals;
    Timers& timers = totals.timers;

    // The output set is built aside and swapped in at the end; the lock makes a second run
    // on the same DIR fail now, before any work.
    OutputDir out_dir(run.out);
    const fs::path out = out_dir.staging();

    // ---- inputs -------------------------------------------------------------------------
    const Mesh mesh = scene_mesh(scene);
    const MeshView view = mesh.view();
    validate_mesh(view);
    const std::size_t nv = mesh.positions.size();

    DeformerSettings settings = scene.deformer;
    settings.model = scene.model;
    validate_settings(settings);
    const glm::mat4& to_world = settings.object_to_world;

    std::vector<glm::vec3> world(nv), world_rest(nv), world_normals(nv), rest_normals(nv);
    const glm::mat3 normal_matrix = glm::transpose(glm::inverse(glm::mat3(to_world)));
    Bounds bounds;
    for (std::size_t v = 0; v < nv; ++v) {
        world_rest[v] = transform_point(to_world, mesh.positions[v]);
        if (v < mesh.normals.size()) {
            const glm::vec3 n = normal_matrix * mesh.normals[v];
            rest_normals[v] = glm::length(n) > 0.0f ? glm::normalize(n) : n;
        }
        bounds.add(world_rest[v]);
    }
    world = world_rest;

    burn::Ignition ignition = scene.ignition.ignition;
    if (scene.ignition.auto_point)
        ignition.point = transform_point(
            to_world, scene.model == Model::match ? burn::match_ignition_point(view)
                                                  : burn::sheet_ignition_point(view));
    burn::BurnSim sim(view, scene.burn, ignition, run.seed);
    // How burnt away each vertex is, 0 intact … 1 gone: holes in the renderer and the
    // exported meshes. TODO(lead, issue 13.3): fill from BurnSim::burnt_away() once the burn
    // branch is merged — see the line marked BURNT_AWAY in the loop. Until then all 0.
    std::vector<float> burnt(nv, 0.0f);

    // Base colours: wood with a red head on the built-in match, paper on the sheet.
    std::vector<glm::vec3> base(nv);
    {
        Bounds rb;
        for (auto& p : mesh.positions) rb.add(p);
        const bool builtin_match = scene.model == Model::match && scene.mesh.file.empty();
        for (std::size_t v = 0; v < nv; ++v) {
            if (scene.model == Model::sheet)
                base[v] = {0.93f, 0.91f, 0.85f};
            else if (builtin_match && mesh.positions[v].x > rb.lo.x + 0.88f * (rb.hi.x - rb.lo.x))
                base[v] = {0.55f, 0.09f, 0.07f};
            else
                base[v] = {0.82f, 0.64f, 0.40f};
        }
    }

    // ---- devices ------------------------------------------------------------------------
    const bool use_vulkan = run.backend == "vulkan";
    std::shared_ptr<vk::Context> context;
    std::size_t validation_messages = 0;
    if (use_vulkan || run.render) {
        vk::ContextOptions options;
        const char* env = std::getenv("SIMFFD_VALIDATION");
        options.validation = env && std::string(env) == "1";
        options.on_validation_message = [&validation_messages](const std::string& m) {
            ++validation_messages;
            std::fprintf(stderr, "simffd: validation: %s\n", m.c_str());
        };
        context = vk::Context::create_headless(options);
    }
    totals.device = context ? context->device_name() : "none (CPU only)";

    std::unique_ptr<vk::VulkanDeformer> gpu;
    std::unique_ptr<CpuDeformer> cpu;
    if (use_vulkan) gpu = std::make_unique<vk::VulkanDeformer>(context, view, settings);
    if (!use_vulkan || run.verify) cpu = std::make_unique<CpuDeformer>(view, settings);
    const Deformer& primary = gpu ? static_cast<const Deformer&>(*gpu) : *cpu;
    const Lattice& lattice = primary.binding().lattice;
    FrameMetrics metrics(scene.model, lattice, primary.binding().rest_lattice, to_world, world_rest,
                         settings.match.anchor == Anchor::end);

    // The camera's azimuth is measured from the mesh's main axis (FrameMetrics::heading_deg),
    // so the match's bending plane faces the camera however the mesh lies.
    const CameraSettings& cam = scene.camera;
    totals.camera_azimuth_deg = cam.azimuth_deg + metrics.heading_deg();
    std::unique_ptr<Renderer> renderer;
    if (run.render) {
        renderer = std::make_unique<Renderer>(context, run.width, run.height,
                                              std::span<const std::uint32_t>(mesh.indices), nv);
        const glm::vec3 center = 0.5f * (bounds.lo + bounds.hi);
        const float radius = std::max(0.5f * glm::length(bounds.hi - bounds.lo), 1e-6f) * cam.margin;
        renderer->set_camera(look_at_sphere(center + cam.target_offset * radius, radius, totals.camera_azimuth_deg,
                                            cam.elevation_deg, cam.fov_deg, float(run.width) / float(run.height)));
        if (gpu) gpu->set_output(renderer->vertex_target());
    }

    // ---- outputs ------------------------------------------------------------------------
    auto make_dir = [&](const fs::path& p) {
        std::error_code ec;
        fs::create_directories(p, ec);
        if (ec) throw Error("cannot create '" + p.string() + "': " + ec.message());
    };
    if (run.render) make_dir(out / "frames");
    if (run.export_meshes) make_dir(out / "meshes");
    std::vector<int> contact_indices;
    {
        int n = std::min(run.contact_frames, run.frames);
        for (int i = 0; i < n; ++i)
            contact_indices.push_back(n == 1 ? run.frames - 1
                                             : int(std::lround(double(i) * (run.frames - 1) / (n - 1))));
        contact_indices.erase(std::unique(contact_indices.begin(), contact_indices.end()),
                              contact_indices.end());
    }
    std::vector<Image> thumbnails;
    constexpr double kFps = 24.0;  // playback rate of animation.glb and animation.mp4
    AnimationExport animation(world_rest, rest_normals, mesh.indices, run.frames, kFps);
    std::vector<VertexColor> colors(nv);
    std::vector<std::uint32_t> export_colors(nv);

    // ---- the loop -----------------------------------------------------------------------
    RunResult result;
    result.device = totals.device;
    StageData gpu_stages;
    StageErrors& worst = totals.worst;
    const float h = run.dt / float(run.substeps);
    Image frame_image;

    auto read_gpu_vertices = [&] {
        std::span<const float> v = renderer->vertices();
        for (std::size_t i = 0; i < nv; ++i) {
            world[i] = {v[6 * i], v[6 * i + 1], v[6 * i + 2]};
            world_normals[i] = {v[6 * i + 3], v[6 * i + 4], v[6 * i + 5]};
        }
    };

    for (int f = 0; f < run.frames; ++f) {
        for (int s = 0; s < run.substeps; ++s) {
            const bool last_substep = s == run.substeps - 1;
            auto t = Clock::now();
            sim.step(world, h);
            timers.burn += ms_since(t);
            const FieldsView fields = sim.fields();

            // The deformer moves the mesh; with a renderer, the Vulkan backend's apply stage
            // writes straight into the renderer's vertex buffer.
            t = Clock::now();
            if (gpu) {
                gpu->step(fields, h);
                const vk::StageTimings gt = gpu->timings();
                totals.gpu_sum.average_ms += gt.average_ms;
                totals.gpu_sum.deform_ms += gt.deform_ms;
                totals.gpu_sum.relax_ms += gt.relax_ms;
                totals.gpu_sum.apply_ms += gt.apply_ms;
                totals.gpu_sum.total_ms += gt.total_ms;
                ++totals.gpu_steps;
            } else {
                cpu->step(fields, h);
            }
            timers.deform += ms_since(t);

            // Deformed world positions for the next burn step (paper §6 coupling).
            t = Clock::now();
            if (gpu && (cpu || last_substep || !renderer)) gpu->read_stages(gpu_stages);
            if (gpu && renderer) {
                read_gpu_vertices();
            } else {
                const StageData& st = gpu ? gpu_stages : cpu->stages();
                world = st.positions;
                world_normals = st.normals;
            }
            timers.readback += ms_since(t);

            if (gpu && cpu) {
                t = Clock::now();
                cpu->step(fields, h);
                StageErrors e = compare_stages(gpu_stages, cpu->stages());
                worst.face_values = std::max(worst.face_values, e.face_values);
                worst.drive = std::max(worst.drive, e.drive);
                worst.state = std::max(worst.state, e.state);
                worst.lattice_deformed = std::max(worst.lattice_deformed, e.lattice_deformed);
                worst.lattice_relaxed = std::max(worst.lattice_relaxed, e.lattice_relaxed);
                worst.positions = std::max(worst.positions, e.positions);
                worst.normals = std::max(worst.normals, e.normals);
                timers.verify += ms_since(t);
            }
        }
        // BURNT_AWAY: std::copy(sim.burnt_away().begin(), sim.burnt_away().end(), burnt.begin());

        for (std::size_t i = 0; i < nv; ++i)
            colors[i] = burn_color(base[i], sim.temperature()[i], sim.fuel()[i], scene.burn.initial_fuel,
                                   sim.charred()[i] != 0, sim.pyrolysis_rate()[i]);
        if (renderer) {
            auto t = Clock::now();
            if (!gpu) {  // CPU backend: upload its positions to the same vertex buffer
                std::span<float> v = renderer->vertices();
                for (std::size_t i = 0; i < nv; ++i) {
                    v[6 * i] = world[i].x, v[6 * i + 1] = world[i].y, v[6 * i + 2] = world[i].z;
                    v[6 * i + 3] = world_normals[i].x, v[6 * i + 4] = world_normals[i].y;
                    v[6 * i + 5] = world_normals[i].z;
                }
            }
            std::copy(colors.begin(), colors.end(), renderer->colors().begin());
            std::copy(burnt.begin(), burnt.end(), renderer->burnt().begin());
            renderer->render(nullptr, frame_image);
            timers.render += ms_since(t);
        }

        // ---- per-frame metrics and files ----
        const StageData& st = gpu ? gpu_stages : cpu->stages();
        const StepStats stats = primary.stats();
        FrameRecord rec;
        rec.frame = f;
        rec.time = sim.time();
        rec.max_stretch = stats.max_stretch_after;
        rec.inverted_tets = stats.inverted_tets;
        rec.max_temperature = sim.stats().max_temperature;
        rec.burning_fraction = sim.stats().burning_fraction;
        rec.charred_fraction = sim.stats().charred_fraction;
        metrics.measure(world, st.lattice_relaxed, rec);
        result.frames.push_back(rec);

        if (renderer) {
            auto t = Clock::now();
            write_png((out / "frames" / frame_name(f, "png")).string(), frame_image);
            if (std::find(contact_indices.begin(), contact_indices.end(), f) != contact_indices.end()) {
                thumbnails.push_back(downsample2(frame_image));
                char text[64];
                std::snprintf(text, sizeof text, "frame %d  t = %.2f s", f, rec.time);
                label(thumbnails.back(), text, thumbnails.back().width >= 200 ? 2 : 1);
            }
            timers.png += ms_since(t);
        }
        if (run.export_meshes) {
            auto t = Clock::now();
            write_file_atomic((out / "meshes" / frame_name(f, "obj")).string(),
                              obj_text(world, world_normals, kept_triangles(mesh.indices, burnt)));
            timers.meshes += ms_since(t);
        }
        if (animation.wants(f)) {
            auto t = Clock::now();
            for (std::size_t i = 0; i < nv; ++i)
                export_colors[i] = export_color(colors[i].albedo, colors[i].emission, burnt[i]);
            animation.add_frame(f, world, export_colors, burnt);
            timers.animation += ms_since(t);
        }
        if (hooks.progress) hooks.progress(f + 1, run.frames);
    }

    // ---- the rest of the set ------------------------------------------------------------
    auto note = [&](const std::string& what, const std::string& text) {
        totals.outputs[what] = {{"written", false}, {"note", text}};
        totals.notes.push_back(text);
        std::fprintf(stderr, "simffd: note: %s\n", text.c_str());
    };
    auto written = [&](const std::string& what) { totals.outputs[what] = {{"written", true}}; };
    if (renderer && !thumbnails.empty()) {
        auto t = Clock::now();
        write_png((out / "contact_sheet.png").string(), contact_sheet(thumbnails, run.contact_columns));
        timers.png += ms_since(t);
        written("contact_sheet.png");
    }
    {
        auto t = Clock::now();
        const nlohmann::json info = animation.info();
        animation.write((out / "animation.glb").string());
        totals.outputs["animation.glb"] = info;
        totals.outputs["animation.glb"]["written"] = true;
        timers.animation += ms_since(t);
    }
    write_file_atomic((out / "per_frame.csv").string(), per_frame_csv(result.frames));
    write_file_atomic((out / "plots.gp").string(), gnuplot_script(scene.model == Model::match));
    written("per_frame.csv");
    {
        auto t = Clock::now();
        const ToolResult plots = draw_plots(out);
        if (plots.ran) written("plots.png"); else note("plots.png", plots.note);
        timers.plots += ms_since(t);
    }
    if (renderer) {
        auto t = Clock::now();
        const ToolResult video = encode_video(out, kFps);
        if (video.ran) written("animation.mp4"); else note("animation.mp4", video.note);
        timers.video += ms_since(t);
    }

    // ---- summary ------------------------------------------------------------------------
    result.verify = worst;
    totals.verified = gpu && cpu;
    totals.verify_ok = !totals.verified || worst.max() <= run.verify_tolerance;
    if (context) validation_messages = std::max(validation_messages, context->validation_message_count());
    totals.validation_messages = validation_messages;
    totals.backend = run.backend;
    totals.vertices = nv;
    totals.triangles = mesh.indices.size() / 3;
    totals.cells = lattice.cells;
    totals.lattice_vertices = lattice.vertex_count();
    totals.simulated_seconds = sim.time();
    totals.total_ms = ms_since(t_start);
    result.summary = make_summary(scene, result, totals);
    write_file_atomic((out / "summary.json").string(), result.summary.dump(2) + "\n");
    out_dir.commit();

    if (!hooks.quiet) print_report(scene, result, totals, out_dir.final_dir().string());
    result.exit_code = totals.verify_ok ? 0 : 3;
    return result;
}

}  // namespace simffd::app
