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
#include <simffd/models.hpp>
#include <simffd/tets.hpp>
#include <simffd/version.hpp>
#include <simffd/vulkan.hpp>

#include "colors.hpp"
#include "frame_metrics.hpp"
#include "gltf_export.hpp"
#include "highlight_field.hpp"
#include "image.hpp"
#include "mesh_io.hpp"
#include "metal_view.hpp"
#include "output_dir.hpp"
#include "plots.hpp"
#include "renderer.hpp"
#include "run_report.hpp"

namespace simffd::app {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The contact sheet's pixel budget (64 Mpx: 256 MB of RGBA), shared by all its tiles.
constexpr std::size_t kContactSheetPixels = std::size_t(64) << 20;

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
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

Mesh scene_mesh(const Scene& s) {
    const bool builtin = s.mesh.file.empty();
    Mesh mesh = builtin ? Mesh{} : load_mesh(s.mesh.file, import_limits_from_environment());
    // Per model: the built-in mesh, or the longest extent and centre a file is scaled to.
    const auto fit = [&](float longest, glm::vec3 center) {
        if (!s.mesh.normalize) return;
        normalize_mesh(mesh, longest, center);
        compute_vertex_normals(mesh);
    };
    switch (s.model) {
        case Model::match:
            if (builtin) return make_matchstick(s.mesh.target_vertices);
            fit(5.0f, {2.5f, 0.0f, 0.0f});
            return mesh;
        case Model::sheet:
            if (builtin) return make_sheet(s.mesh.target_vertices);
            fit(8.0f, {4.0f, 3.0f, 0.0f});
            return mesh;
        case Model::highlight:
            if (builtin) return make_highlight_mesh(s.mesh.target_vertices);
            fit(4.0f, {0.0f, 0.0f, 2.0f});
            return mesh;
        case Model::metal:
            if (builtin) return make_bar(s.mesh.target_vertices);
            fit(10.0f, {5.0f, 0.0f, 0.0f});
            return mesh;
        default:
            throw Error(std::string("no scene mesh for the ") + model_definition(s.model).name + " model");
    }
}

namespace {

// One run, by job: the constructor loads the inputs and sets up the devices, step_frame()
// advances burn + deformer by one frame (with verification), record_frame() measures and
// writes the frame, finish() writes the rest of the set and the summary and swaps it in.
class SceneRun {
public:
    SceneRun(const Scene& scene, const RunHooks& hooks);
    void step_frame();
    void record_frame(int f);
    RunResult finish();

private:
    void load_inputs();
    void make_devices();
    void plan_outputs();
    void accumulate(const vk::StageTimings& t);

    const Scene& scene_;
    const RunSettings& run_;
    const RunHooks& hooks_;
    const Clock::time_point t_start_ = Clock::now();
    RunTotals totals_;
    Timers& timers_ = totals_.timers;
    // Locked and staged before any work: a second run on the same DIR fails at once.
    OutputDir out_dir_;
    const fs::path out_ = out_dir_.staging();

    // Inputs.
    Mesh mesh_;
    std::size_t nv_ = 0;
    DeformerSettings settings_;
    std::vector<glm::vec3> world_, world_rest_, world_normals_, rest_normals_, base_;
    Bounds bounds_;
    std::unique_ptr<burn::BurnSim> sim_;  // null for Model::highlight: a static field instead
    std::optional<HighlightField> field_;
    double time_ = 0;  // simulated seconds
    // The normals stage on the GPU's own inputs (its positions, or its lattice for cof(F)
    // normals): a normal is a difference of positions across an edge, so end to end it
    // would magnify the positions' rounding by size/edge (1e4 on CAD meshes with slivers).
    double normals_stage_error();
    std::vector<glm::vec3> verify_positions_, verify_normals_;
    // How burnt away each vertex is, 0 intact … 1 gone: holes in the renderer and the
    // exported meshes: BurnSim::burnt_away(), copied every frame.
    std::vector<float> burnt_;

    // Devices.
    std::shared_ptr<vk::Context> context_;
    std::size_t validation_messages_ = 0;
    std::unique_ptr<vk::VulkanDeformer> gpu_;
    std::unique_ptr<CpuDeformer> cpu_;
    const Deformer* primary_ = nullptr;
    std::unique_ptr<FrameMetrics> metrics_;
    std::unique_ptr<MetalView> metal_;  // Model::metal: fracture risk and colours
    std::unique_ptr<Renderer> renderer_;
    StageData gpu_stages_;

    // Outputs.
    static constexpr double kFps = 24.0;  // playback rate of animation.glb and animation.mp4
    std::vector<int> contact_indices_;
    std::vector<Image> thumbnails_;
    std::unique_ptr<AnimationExport> animation_;
    std::vector<VertexColor> colors_;
    std::vector<std::uint32_t> export_colors_;
    Image frame_image_;
    RunResult result_;
};

SceneRun::SceneRun(const Scene& scene, const RunHooks& hooks)
    : scene_(scene), run_(scene.run), hooks_(hooks), out_dir_(scene.run.out) {
    load_inputs();
    make_devices();
    plan_outputs();
}

void SceneRun::load_inputs() {
    mesh_ = scene_mesh(scene_);
    const MeshView view = mesh_.view();
    validate_mesh(view);
    nv_ = mesh_.positions.size();

    settings_ = scene_.deformer;
    settings_.model = scene_.model;
    validate_settings(settings_);
    const glm::mat4& to_world = settings_.object_to_world;

    world_rest_.resize(nv_);
    rest_normals_.assign(nv_, glm::vec3(0.0f));
    world_normals_.resize(nv_);
    const glm::mat3 normal_matrix = glm::transpose(glm::inverse(glm::mat3(to_world)));
    for (std::size_t v = 0; v < nv_; ++v) {
        world_rest_[v] = transform_point(to_world, mesh_.positions[v]);
        if (v < mesh_.normals.size()) {
            const glm::vec3 n = normal_matrix * mesh_.normals[v];
            rest_normals_[v] = glm::length(n) > 0.0f ? glm::normalize(n) : n;
        }
        bounds_.add(world_rest_[v]);
    }
    world_ = world_rest_;

    burnt_.assign(nv_, 0.0f);
    base_.resize(nv_);
    if (scene_.model == Model::highlight) {  // no fire: the field, mapped onto the proxy
        field_ = load_highlight_field(scene_.field, mesh_);
        settings_.highlight.low = field_->low, settings_.highlight.high = field_->high;
        for (std::size_t v = 0; v < nv_; ++v)
            colors_.push_back({highlight_color((field_->values[v] - field_->low) / (field_->high - field_->low)),
                               0xff000000u});
        return;
    }
    // The igniter sits on the mesh: the whole free end of a match, the sheet's corner, or the
    // given world point snapped onto the surface (a point in empty space lights nothing);
    // heating only, it is a torch at its world point (burn.hpp).
    burn::Ignition ignition = scene_.ignition.ignition;
    if (scene_.burn.heating_only) {
        ignition.vertices.clear();  // a torch: a world point whose Gaussian reaches the surface
    } else if (scene_.ignition.auto_point) {
        ignition = burn::auto_ignition(view, bends_as_chain(scene_.model), ignition);  // a bar: its end
    } else {
        MeshView world_view = view;
        world_view.positions = &world_rest_[0].x;
        world_view.position_stride = sizeof(glm::vec3);
        const glm::vec3 given = ignition.point;
        ignition.point = burn::nearest_surface_point(world_view, given);
        ignition.vertices.clear();
        if (glm::length(ignition.point - given) > ignition.radius && !hooks_.quiet)
            std::fprintf(stderr, "simffd: warning: ignition point (%g, %g, %g) is %g from the surface; lit at the nearest surface point (%g, %g, %g)\n",
                         given.x, given.y, given.z, glm::length(ignition.point - given), ignition.point.x,
                         ignition.point.y, ignition.point.z);
    }
    sim_ = std::make_unique<burn::BurnSim>(view, scene_.burn, ignition, run_.seed);

    // Base colours: wood with a red head on the built-in match, paper on the sheet.
    Bounds rb;
    for (auto& p : mesh_.positions) rb.add(p);
    const bool builtin_match = scene_.model == Model::match && scene_.mesh.file.empty();
    for (std::size_t v = 0; v < nv_; ++v) {
        if (scene_.model == Model::metal)
            base_[v] = {0.56f, 0.58f, 0.62f};  // colours come from MetalView
        else if (scene_.model == Model::sheet)
            base_[v] = {0.93f, 0.91f, 0.85f};
        else if (builtin_match && mesh_.positions[v].x > rb.lo.x + 0.88f * (rb.hi.x - rb.lo.x))
            base_[v] = {0.55f, 0.09f, 0.07f};
        else
            base_[v] = {0.82f, 0.64f, 0.40f};
    }
}

void SceneRun::make_devices() {
    const bool use_vulkan = run_.backend == "vulkan";
    if (use_vulkan || run_.render) {
        vk::ContextOptions options;
        const char* env = std::getenv("SIMFFD_VALIDATION");
        options.validation = env && std::string(env) == "1";
        options.on_validation_message = [this](const std::string& m) {
            ++validation_messages_;
            std::fprintf(stderr, "simffd: validation: %s\n", m.c_str());
        };
        context_ = vk::Context::create_headless(options);
    }
    totals_.device = context_ ? context_->device_name() : "none (CPU only)";

    const MeshView view = mesh_.view();
    if (use_vulkan) gpu_ = std::make_unique<vk::VulkanDeformer>(context_, view, settings_);
    if (!use_vulkan || run_.verify) cpu_ = std::make_unique<CpuDeformer>(view, settings_);
    primary_ = gpu_ ? static_cast<const Deformer*>(gpu_.get()) : cpu_.get();
    Anchor held = settings_.match.anchor;  // the chain's held end; the sheet has none
    switch (scene_.model) {
        case Model::match: case Model::sheet: case Model::highlight: break;
        case Model::metal: held = settings_.metal.anchor; break;
        default: throw Error("run: unknown model");
    }
    metrics_ = std::make_unique<FrameMetrics>(scene_.model, primary_->binding().lattice,
                                              primary_->binding().rest_lattice, settings_.object_to_world,
                                              world_rest_, held == Anchor::end);
    if (scene_.model == Model::metal) {
        metal_ = std::make_unique<MetalView>(primary_->binding(), mesh_.positions, settings_.metal);
        if (metal_->carries_no_moment()) {
            const std::string text =
                "metal: gravity is along the bar, so no cell carries a bending moment and it cannot sag; lay the "
                "bar's long axis across gravity (deformer.metal.gravity, object space; a --mesh file is scaled and "
                "centred, not rotated)";
            totals_.notes.push_back(text);
            std::fprintf(stderr, "simffd: warning: %s\n", text.c_str());
        }
    }

    // The camera's azimuth is measured from the mesh's main axis (FrameMetrics::heading_deg),
    // so the match's bending plane faces the camera however the mesh lies.
    const CameraSettings& cam = scene_.camera;
    totals_.camera_azimuth_deg = cam.azimuth_deg + metrics_->heading_deg();
    if (!run_.render) return;
    renderer_ = std::make_unique<Renderer>(context_, run_.width, run_.height,
                                           std::span<const std::uint32_t>(mesh_.indices), nv_);
    const glm::vec3 center = 0.5f * (bounds_.lo + bounds_.hi);
    const float radius = std::max(0.5f * glm::length(bounds_.hi - bounds_.lo), 1e-6f) * cam.margin;
    renderer_->set_camera(look_at_sphere(center + cam.target_offset * radius, radius, totals_.camera_azimuth_deg,
                                         cam.elevation_deg, cam.fov_deg, float(run_.width) / float(run_.height)));
    if (gpu_) gpu_->set_output(renderer_->vertex_target());
}

void SceneRun::plan_outputs() {
    auto make_dir = [&](const fs::path& p) {
        std::error_code ec;
        fs::create_directories(p, ec);
        if (ec) throw Error("cannot create '" + p.string() + "': " + ec.message());
    };
    if (run_.render) make_dir(out_ / "frames");
    if (run_.export_meshes) make_dir(out_ / "meshes");
    const int n = std::min(run_.contact_frames, run_.frames);
    for (int i = 0; i < n; ++i)
        contact_indices_.push_back(n == 1 ? run_.frames - 1 : int(std::lround(double(i) * (run_.frames - 1) / (n - 1))));
    contact_indices_.erase(std::unique(contact_indices_.begin(), contact_indices_.end()), contact_indices_.end());
    animation_ = std::make_unique<AnimationExport>(world_rest_, rest_normals_, mesh_.indices, run_.frames, kFps);
    colors_.resize(nv_);  // the highlight's field colours are set already
    export_colors_.resize(nv_);
    result_.device = totals_.device;
}

void SceneRun::accumulate(const vk::StageTimings& gt) {
    vk::StageTimings& sum = totals_.gpu_sum;
    sum.average_ms += gt.average_ms;
    sum.deform_ms += gt.deform_ms;
    sum.relax_ms += gt.relax_ms;
    sum.apply_ms += gt.apply_ms;
    sum.total_ms += gt.total_ms;
    ++totals_.gpu_steps;
}

void SceneRun::step_frame() {
    const float h = run_.dt / float(run_.substeps);
    StageErrors& worst = totals_.worst;
    for (int s = 0; s < run_.substeps; ++s) {
        const bool last_substep = s == run_.substeps - 1;
        auto t = Clock::now();
        FieldsView fields;
        if (sim_) {
            sim_->step(world_, h);
            fields = sim_->fields();
        } else {  // the static field in the temperature channel (simffd/highlight.hpp)
            fields = {field_->values.data(), field_->values.data(), nv_, FieldDomain::per_vertex};
        }
        time_ += h;
        timers_.burn += ms_since(t);

        // The deformer moves the mesh; with a renderer, the Vulkan backend's apply stage
        // writes straight into the renderer's vertex buffer.
        t = Clock::now();
        if (gpu_) {
            gpu_->step(fields, h);
            accumulate(gpu_->timings());
        } else {
            cpu_->step(fields, h);
        }
        timers_.deform += ms_since(t);

        // Deformed world positions for the next burn step (paper §6 coupling).
        t = Clock::now();
        if (gpu_ && (cpu_ || last_substep || !renderer_)) gpu_->read_stages(gpu_stages_);
        if (gpu_ && renderer_) {
            std::span<const float> v = renderer_->vertices();
            for (std::size_t i = 0; i < nv_; ++i) {
                world_[i] = {v[6 * i], v[6 * i + 1], v[6 * i + 2]};
                world_normals_[i] = {v[6 * i + 3], v[6 * i + 4], v[6 * i + 5]};
            }
        } else {
            const StageData& st = gpu_ ? gpu_stages_ : cpu_->stages();
            world_ = st.positions;
            world_normals_ = st.normals;
        }
        timers_.readback += ms_since(t);

        if (gpu_ && cpu_) {
            t = Clock::now();
            cpu_->step(fields, h);
            StageErrors e = compare_stages(gpu_stages_, cpu_->stages());
            e.normals = normals_stage_error();
            worst.face_values = std::max(worst.face_values, e.face_values);
            worst.drive = std::max(worst.drive, e.drive);
            worst.state = std::max(worst.state, e.state);
            worst.lattice_deformed = std::max(worst.lattice_deformed, e.lattice_deformed);
            worst.lattice_relaxed = std::max(worst.lattice_relaxed, e.lattice_relaxed);
            worst.positions = std::max(worst.positions, e.positions);
            worst.normals = std::max(worst.normals, e.normals);
            timers_.verify += ms_since(t);
        }
    }
    if (sim_) {
        std::copy(sim_->burnt_away().begin(), sim_->burnt_away().end(), burnt_.begin());
        const burn::BurnSim& sim = *sim_;
        if (metal_) {
            metal_->update((gpu_ ? gpu_stages_ : cpu_->stages()).face_values);
            metal_->colors(sim.temperature(), colors_);
        } else {
            for (std::size_t i = 0; i < nv_; ++i)
                colors_[i] = burn_color(base_[i], sim.temperature()[i], sim.fuel()[i],
                                        scene_.burn.initial_fuel, sim.charred()[i] != 0,
                                        sim.pyrolysis_rate()[i]);
        }
    }
    if (!renderer_) return;
    auto t = Clock::now();
    if (!gpu_) {  // CPU backend: upload its positions to the same vertex buffer
        std::span<float> v = renderer_->vertices();
        for (std::size_t i = 0; i < nv_; ++i)
            for (int c = 0; c < 3; ++c) v[6 * i + c] = world_[i][c], v[6 * i + 3 + c] = world_normals_[i][c];
    }
    std::copy(colors_.begin(), colors_.end(), renderer_->colors().begin());
    std::copy(burnt_.begin(), burnt_.end(), renderer_->burnt().begin());
    renderer_->render(nullptr, frame_image_);
    timers_.render += ms_since(t);
}

void SceneRun::record_frame(int f) {
    const StageData& st = gpu_ ? gpu_stages_ : cpu_->stages();
    const StepStats stats = primary_->stats();
    FrameRecord rec;
    rec.frame = f;
    rec.time = sim_ ? sim_->time() : time_;
    rec.max_stretch = stats.max_stretch_after;
    rec.inverted_tets = stats.inverted_tets;
    if (sim_) {
        rec.max_temperature = sim_->stats().max_temperature;
        rec.burning_fraction = sim_->stats().burning_fraction;
        rec.charred_fraction = sim_->stats().charred_fraction;
    }
    metrics_->measure(world_, st.lattice_relaxed, rec);
    if (metal_) rec.max_risk = metal_->max_risk();
    result_.frames.push_back(rec);

    if (renderer_) {
        auto t = Clock::now();
        write_png((out_ / "frames" / frame_name(f, "png")).string(), frame_image_);
        if (std::find(contact_indices_.begin(), contact_indices_.end(), f) != contact_indices_.end()) {
            // Tiles are halved until all of them fit the contact sheet's budget, so that
            // 8192² frames × 1024 tiles never hold tens of gigabytes.
            Image tile = downsample2(frame_image_);
            while (tile.width > 32 && double(tile.width) * tile.height * double(contact_indices_.size()) >
                                          double(kContactSheetPixels))
                tile = downsample2(tile);
            // One label size for the whole sheet: large tiles get scale 2, the rest scale 1.
            const int scale = tile.width >= 480 ? 2 : 1;
            char text[64];
            std::snprintf(text, sizeof text, "frame %d  t = %.2f s", f, rec.time);
            if ((text_width(text) + 3) * scale > tile.width)  // a small tile: the short form
                std::snprintf(text, sizeof text, "%d %.1fs", f, rec.time);
            label(tile, text, scale);
            thumbnails_.push_back(std::move(tile));
        }
        timers_.png += ms_since(t);
    }
    if (run_.export_meshes) {
        auto t = Clock::now();
        write_file_atomic((out_ / "meshes" / frame_name(f, "obj")).string(),
                          obj_text(world_, world_normals_, kept_triangles(mesh_.indices, burnt_)));
        timers_.meshes += ms_since(t);
    }
    if (animation_->wants(f)) {
        auto t = Clock::now();
        for (std::size_t i = 0; i < nv_; ++i)
            export_colors_[i] = export_color(colors_[i].albedo, colors_[i].emission, burnt_[i]);
        animation_->add_frame(f, world_, export_colors_, burnt_);
        timers_.animation += ms_since(t);
    }
}

RunResult SceneRun::finish() {
    auto note = [&](const std::string& what, const std::string& text) {
        totals_.outputs[what] = {{"written", false}, {"note", text}};
        totals_.notes.push_back(text);
        std::fprintf(stderr, "simffd: note: %s\n", text.c_str());
    };
    auto written = [&](const std::string& what) { totals_.outputs[what] = {{"written", true}}; };
    if (renderer_ && !thumbnails_.empty()) {
        auto t = Clock::now();
        write_png((out_ / "contact_sheet.png").string(), contact_sheet(thumbnails_, run_.contact_columns));
        timers_.png += ms_since(t);
        written("contact_sheet.png");
    }
    {
        auto t = Clock::now();
        nlohmann::json info = animation_->info();
        animation_->write((out_ / "animation.glb").string());
        animation_.reset();  // frees the stored frames
        info["written"] = true;
        totals_.outputs["animation.glb"] = info;
        timers_.animation += ms_since(t);
    }
    write_file_atomic((out_ / "per_frame.csv").string(), per_frame_csv(result_.frames));
    write_file_atomic((out_ / "plots.gp").string(), gnuplot_script(bends_as_chain(scene_.model)));
    written("per_frame.csv");
    {
        auto t = Clock::now();
        const ToolResult plots = draw_plots(out_);
        if (plots.ran) written("plots.png"); else note("plots.png", plots.note);
        timers_.plots += ms_since(t);
    }
    if (renderer_) {
        auto t = Clock::now();
        const ToolResult video = encode_video(out_, kFps);
        if (video.ran) written("animation.mp4"); else note("animation.mp4", video.note);
        timers_.video += ms_since(t);
    }

    result_.verify = totals_.worst;
    totals_.verified = gpu_ && cpu_;
    totals_.verify_ok = !totals_.verified || totals_.worst.max() <= run_.verify_tolerance;
    if (context_) validation_messages_ = std::max(validation_messages_, context_->validation_message_count());
    totals_.validation_messages = validation_messages_;
    totals_.backend = run_.backend;
    totals_.vertices = nv_;
    totals_.triangles = mesh_.indices.size() / 3;
    totals_.cells = primary_->binding().lattice.cells;
    totals_.lattice_vertices = primary_->binding().lattice.vertex_count();
    totals_.simulated_seconds = sim_ ? sim_->time() : time_;
    totals_.ignited = sim_ && sim_->ever_ignited();
    if (metal_) totals_.cell_risk = metal_->risk();
    if (field_) {
        const StageData& st = gpu_ ? gpu_stages_ : cpu_->stages();
        totals_.highlight = highlight_report(*field_, primary_->binding().lattice,
                                             primary_->binding().rest_lattice, st.lattice_relaxed, st.face_values);
    } else if (!totals_.ignited) {
        totals_.notes.push_back("nothing ignited: no vertex ever reached the ignition temperature");
        std::fprintf(stderr, "simffd: warning: nothing ignited (no vertex reached %g K); see ignition in the scene or --ignite\n",
                     double(scene_.burn.ignition_temperature));
    }
    totals_.total_ms = ms_since(t_start_);
    result_.summary = make_summary(scene_, result_, totals_);
    write_file_atomic((out_ / "summary.json").string(), result_.summary.dump(2) + "\n");
    out_dir_.commit();

    if (!hooks_.quiet) print_report(scene_, result_, totals_, out_dir_.final_dir().string());
    result_.exit_code = totals_.verify_ok ? 0 : 3;
    return std::move(result_);
}

}  // namespace

RunResult run_scene(const Scene& scene, const RunHooks& hooks) {
    validate_scene(scene);
    SceneRun r(scene, hooks);
    for (int f = 0; f < scene.run.frames; ++f) {
        r.step_frame();
        r.record_frame(f);
        if (hooks.progress) hooks.progress(f + 1, scene.run.frames);
    }
    return r.finish();
}

double SceneRun::normals_stage_error() {
    const MeshView rest = cpu_->rest_mesh();
    verify_normals_.resize(nv_);
    if (settings_.normals == NormalMode::smooth) {
        smooth_normals(cpu_->binding().corners, gpu_stages_.positions, rest, settings_.object_to_world,
                       verify_normals_, settings_.threads);
    } else {
        verify_positions_.resize(nv_);
        VertexOutput out;
        out.positions = &verify_positions_[0].x;
        out.normals = &verify_normals_[0].x;
        apply_deformation(cpu_->binding().lattice, gpu_stages_.lattice_relaxed, rest, out,
                          settings_.object_to_world, settings_.threads);
    }
    return relative_error(gpu_stages_.normals, verify_normals_);
}

}  // namespace simffd::app
