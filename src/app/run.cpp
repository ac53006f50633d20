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
#include <regex>

#include <simffd/error.hpp>
#include <simffd/version.hpp>
#include <simffd/vulkan.hpp>

#include "image.hpp"
#include "mesh_io.hpp"
#include "renderer.hpp"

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

// Stale outputs of an earlier run must not mix with this one's.
void remove_stale(const fs::path& dir, const std::regex& pattern) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return;
    for (auto& e : fs::directory_iterator(dir, ec))
        if (e.is_regular_file() && std::regex_match(e.path().filename().string(), pattern))
            fs::remove(e.path(), ec);
}

std::string frame_name(int f, const char* ext) {
    char name[64];
    std::snprintf(name, sizeof name, "frame_%04d.%s", f, ext);
    return name;
}

struct Timers {
    double burn = 0, deform = 0, render = 0, readback = 0, verify = 0, png = 0, meshes = 0;
};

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
    Timers timers;

    // ---- inputs -------------------------------------------------------------------------
    const Mesh mesh = scene_mesh(scene);
    const MeshView view = mesh.view();
    validate_mesh(view);
    const std::size_t nv = mesh.positions.size();

    DeformerSettings settings = scene.deformer;
    settings.model = scene.model;
    validate_settings(settings);
    const glm::mat4& to_world = settings.object_to_world;

    std::vector<glm::vec3> world(nv), world_rest(nv), world_normals(nv);
    Bounds bounds;
    for (std::size_t v = 0; v < nv; ++v) {
        world_rest[v] = transform_point(to_world, mesh.positions[v]);
        bounds.add(world_rest[v]);
    }
    world = world_rest;

    burn::Ignition ignition = scene.ignition.ignition;
    if (scene.ignition.auto_point)
        ignition.point = transform_point(
            to_world, scene.model == Model::match ? burn::match_ignition_point(view)
                                                  : burn::sheet_ignition_point(view));
    burn::BurnSim sim(view, scene.burn, ignition, run.seed);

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
    const std::string device = context ? context->device_name() : "none (CPU only)";

    std::unique_ptr<Renderer> renderer;
    if (run.render) {
        renderer = std::make_unique<Renderer>(context, run.width, run.height,
                                              std::span<const std::uint32_t>(mesh.indices), nv);
        const CameraSettings& c = scene.camera;
        const glm::vec3 center = 0.5f * (bounds.lo + bounds.hi);
        const float radius = std::max(0.5f * glm::length(bounds.hi - bounds.lo), 1e-6f) * c.margin;
        renderer->set_camera(look_at_sphere(center + c.target_offset * radius, radius,
                                            c.azimuth_deg, c.elevation_deg, c.fov_deg,
                                            float(run.width) / float(run.height)));
    }

    std::unique_ptr<vk::VulkanDeformer> gpu;
    std::unique_ptr<CpuDeformer> cpu;
    if (use_vulkan) {
        gpu = std::make_unique<vk::VulkanDeformer>(context, view, settings);
        if (renderer) gpu->set_output(renderer->vertex_target());
    }
    if (!use_vulkan || run.verify) cpu = std::make_unique<CpuDeformer>(view, settings);
    const Deformer& primary = gpu ? static_cast<const Deformer&>(*gpu) : *cpu;
    const Lattice& lattice = primary.binding().lattice;
    const std::vector<glm::vec3>& rest_lattice = primary.binding().rest_lattice;

    // ---- outputs ------------------------------------------------------------------------
    const fs::path out = run.out;
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw Error("cannot create output directory '" + out.string() + "': " + ec.message());
    // Temporary files of a run that was killed mid-write (write_file_atomic's NAME.tmpN).
    remove_stale(out, std::regex(R"((summary\.json|contact_sheet\.png)\.tmp\d+)"));
    remove_stale(out / "frames", std::regex(R"(frame_\d{4,}\.png\.tmp\d+)"));
    remove_stale(out / "meshes", std::regex(R"(frame_\d{4,}\.obj\.tmp\d+)"));
    if (run.render) {
        fs::create_directories(out / "frames", ec);
        if (ec) throw Error("cannot create '" + (out / "frames").string() + "'");
        remove_stale(out / "frames", std::regex(R"(frame_\d{4,}\.png)"));
    }
    if (run.export_meshes) {
        fs::create_directories(out / "meshes", ec);
        if (ec) throw Error("cannot create '" + (out / "meshes").string() + "'");
        remove_stale(out / "meshes", std::regex(R"(frame_\d{4,}\.obj)"));
    }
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

    // ---- the loop -----------------------------------------------------------------------
    RunResult result;
    result.device = device;
    StageData gpu_stages;
    StageErrors worst;
    vk::StageTimings gpu_time_sum;
    int gpu_steps = 0;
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
                gpu_time_sum.average_ms += gt.average_ms;
                gpu_time_sum.deform_ms += gt.deform_ms;
                gpu_time_sum.relax_ms += gt.relax_ms;
                gpu_time_sum.apply_ms += gt.apply_ms;
                gpu_time_sum.total_ms += gt.total_ms;
                ++gpu_steps;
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
            auto colors = renderer->colors();
            for (std::size_t i = 0; i < nv; ++i)
                colors[i] = burn_color(base[i], sim.temperature()[i], sim.fuel()[i],
                                       scene.burn.initial_fuel, sim.charred()[i] != 0,
                                       sim.pyrolysis_rate()[i]);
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
        rec.max_lift = -std::numeric_limits<float>::max();
        for (std::size_t v = 0; v < nv; ++v) rec.max_lift = std::max(rec.max_lift, world[v].z - world_rest[v].z);
        if (st.lattice_relaxed.size() == rest_lattice.size()) {
            auto lat = [&](std::size_t i, bool rest) {
                return transform_point(to_world, rest ? rest_lattice[i] : st.lattice_relaxed[i]);
            };
            if (scene.model == Model::match) {
                const int n = lattice.cells.z;
                const bool free_is_start = settings.match.anchor == Anchor::end;
                const int tip = free_is_start ? 0 : n, prev = free_is_start ? 1 : n - 1;
                auto slice = [&](int k, bool rest) {
                    glm::vec3 c(0.0f);
                    for (int j = 0; j <= lattice.cells.y; ++j)
                        for (int i = 0; i <= lattice.cells.x; ++i) c += lat(lattice.vertex_index(i, j, k), rest);
                    return c / float((lattice.cells.x + 1) * (lattice.cells.y + 1));
                };
                glm::vec3 d = slice(tip, false) - slice(prev, false);
                glm::vec3 axis = slice(tip, true) - slice(prev, true);
                glm::vec3 horizontal = glm::normalize(glm::vec3(axis.x, axis.y, 0.0f) + glm::vec3(1e-12f));
                rec.tip_angle_deg = glm::degrees(std::atan2(d.z, glm::dot(d, horizontal)));
                rec.tip_lift = slice(tip, false).z - slice(tip, true).z;
            } else {
                float lift = -std::numeric_limits<float>::max();
                for (int k : {0, lattice.cells.z})
                    for (int j : {0, lattice.cells.y})
                        for (int i : {0, lattice.cells.x}) {
                            std::size_t idx = lattice.vertex_index(i, j, k);
                            lift = std::max(lift, lat(idx, false).z - lat(idx, true).z);
                        }
                rec.tip_lift = lift;
            }
        }
        result.frames.push_back(rec);

        if (renderer) {
            auto t = Clock::now();
            write_png((out / "frames" / frame_name(f, "png")).string(), frame_image);
            if (std::find(contact_indices.begin(), contact_indices.end(), f) != contact_indices.end())
                thumbnails.push_back(downsample2(frame_image));
            timers.png += ms_since(t);
        }
        if (run.export_meshes) {
            auto t = Clock::now();
            write_file_atomic((out / "meshes" / frame_name(f, "obj")).string(),
                              obj_text(world, world_normals, mesh.indices));
            timers.meshes += ms_since(t);
        }
        if (hooks.progress) hooks.progress(f + 1, run.frames);
    }

    if (renderer && !thumbnails.empty()) {
        auto t = Clock::now();
        write_png((out / "contact_sheet.png").string(), contact_sheet(thumbnails, run.contact_columns));
        timers.png += ms_since(t);
    }

    // ---- summary ------------------------------------------------------------------------
    result.verify = worst;
    const bool verify_ok = !(gpu && cpu) || worst.max() <= run.verify_tolerance;
    if (context) validation_messages = std::max(validation_messages, context->validation_message_count());
    const double total_ms = ms_since(t_start);

    json per_frame = json::array();
    std::size_t max_inverted = 0;
    float worst_stretch = 1.0f;
    for (const FrameRecord& r : result.frames) {
        per_frame.push_back({{"frame", r.frame},
                             {"time", r.time},
                             {"tip_angle_deg", r.tip_angle_deg},
                             {"tip_lift", r.tip_lift},
                             {"max_lift", r.max_lift},
                             {"max_stretch", r.max_stretch},
                             {"inverted_tets", r.inverted_tets},
                             {"max_temperature", r.max_temperature},
                             {"burning_fraction", r.burning_fraction},
                             {"charred_fraction", r.charred_fraction}});
        max_inverted = std::max(max_inverted, r.inverted_tets);
        worst_stretch = std::max(worst_stretch, r.max_stretch);
    }
    const FrameRecord& last = result.frames.back();
    const double steps = double(run.frames) * run.substeps;
    json gpu_json = nullptr;
    if (gpu_steps > 0)
        gpu_json = {{"average", gpu_time_sum.average_ms / gpu_steps},
                    {"deform", gpu_time_sum.deform_ms / gpu_steps},
                    {"relax", gpu_time_sum.relax_ms / gpu_steps},
                    {"apply", gpu_time_sum.apply_ms / gpu_steps},
                    {"total", gpu_time_sum.total_ms / gpu_steps}};
    json& sj = result.summary;
    sj["simffd_version"] = version_string();
    sj["scene"] = scene_to_json(scene);
    sj["device"] = device;
    sj["backend"] = run.backend;
    sj["mesh"] = {{"vertices", nv},
                  {"triangles", mesh.indices.size() / 3},
                  {"source", scene.mesh.file.empty() ? "builtin" : scene.mesh.file}};
    sj["lattice"] = {{"cells", {lattice.cells.x, lattice.cells.y, lattice.cells.z}},
                     {"vertices", lattice.vertex_count()}};
    sj["frames"] = run.frames;
    sj["steps"] = steps;
    sj["simulated_seconds"] = sim.time();
    sj["timings_ms"] = {
        {"total", total_ms},
        {"burn", timers.burn},
        {"deform", timers.deform},
        {"render", timers.render},
        {"readback", timers.readback},
        {"verify_cpu", timers.verify},
        {"png", timers.png},
        {"meshes", timers.meshes},
        {"gpu_per_step", gpu_json}};
    sj["verify"] = {{"enabled", bool(gpu && cpu)},
                    {"tolerance", run.verify_tolerance},
                    {"max_error", (gpu && cpu) ? worst.to_json() : json(nullptr)},
                    {"passed", verify_ok}};
    sj["inverted_tets"] = {{"max", max_inverted}, {"final", last.inverted_tets}};
    sj["worst_stretch"] = worst_stretch;
    sj["validation_messages"] = validation_messages;
    sj["final"] = {{"tip_angle_deg", last.tip_angle_deg},
                   {"tip_lift", last.tip_lift},
                   {"max_lift", last.max_lift},
                   {"charred_fraction", last.charred_fraction}};
    sj["per_frame"] = per_frame;
    write_file_atomic((out / "summary.json").string(), sj.dump(2) + "\n");

    if (!hooks.quiet) {
        std::fprintf(stderr,
                     "simffd: %d frames (%s, %s backend, %zu vertices) in %.2f s\n"
                     "  per frame: burn %.1f ms, deform %.1f ms, render %.1f ms, png %.1f ms\n",
                     run.frames, device.c_str(), run.backend.c_str(), nv, total_ms / 1000.0,
                     timers.burn / run.frames, timers.deform / run.frames,
                     timers.render / run.frames, timers.png / run.frames);
        if (gpu_steps > 0)
            std::fprintf(stderr,
                         "  device per step: average %.3f, deform %.3f, relax %.3f, apply %.3f ms\n",
                         gpu_time_sum.average_ms / gpu_steps, gpu_time_sum.deform_ms / gpu_steps,
                         gpu_time_sum.relax_ms / gpu_steps, gpu_time_sum.apply_ms / gpu_steps);
        std::fprintf(stderr, "  final tip angle %.1f deg, max lift %.3f, worst stretch %.3f, inverted tets %zu\n",
                     last.tip_angle_deg, last.max_lift, worst_stretch, max_inverted);
        if (gpu && cpu)
            std::fprintf(stderr,
                         "  verify (max rel. GPU-CPU error): faces %.2e drive %.2e state %.2e lattice %.2e "
                         "relaxed %.2e positions %.2e normals %.2e -> %s (tolerance %.1e)\n",
                         worst.face_values, worst.drive, worst.state, worst.lattice_deformed,
                         worst.lattice_relaxed, worst.positions, worst.normals,
                         verify_ok ? "ok" : "FAILED", run.verify_tolerance);
        std::fprintf(stderr, "  output: %s\n", out.string().c_str());
    }
    result.exit_code = verify_ok ? 0 : 3;
    return result;
}

}  // namespace simffd::app
