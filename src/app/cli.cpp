#include "cli.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <simffd/error.hpp>
#include <simffd/version.hpp>

#include "progress.hpp"
#include "run.hpp"
#include "scene.hpp"

namespace simffd::app {

namespace {

// A bad option or combination of options: exit code 2.
struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

int usage_error(const std::string& message) {
    std::fprintf(stderr, "simffd: %s\nRun with --help for more information.\n", message.c_str());
    return 2;
}

}  // namespace

int run_cli(int argc, char** argv) {
    CLI::App app{"simffd — simulation-guided free-form deformation: burn a match or a sheet "
                 "of paper, deform it with simffd, render it headless."};
    app.set_version_flag("--version", std::string("simffd ") + version_string());
    app.require_subcommand(1);

    // ---- run ----
    // Validators see the text as typed, so their messages can quote it. CLI::PositiveNumber
    // lets "nan" and "inf" through, and CLI::Range calls 2.5 "not in range" of an integer.
    // number_in: a finite number v with lo < v <= hi, also as a float (the options are
    // floats: 1e-50 is not > 0); `range` names the interval in messages.
    const auto number_in = [](double lo, double hi, const std::string& range) {
        return CLI::Validator(
            [=](std::string& text) -> std::string {
                char* end = nullptr;
                const double v = std::strtod(text.c_str(), &end);
                if (text.empty() || *end != '\0' || !std::isfinite(v))
                    return "expected a finite number, got '" + text + "'";
                if (!(v > lo && v <= hi && float(v) > float(lo)))
                    return "must be in " + range + ", got '" + text + "'";
                return {};
            },
            range);
    };
    const auto integer_in = [](long long lo, long long hi) {
        const std::string range = std::to_string(lo) + ".." + std::to_string(hi);
        return CLI::Validator(
            [=](std::string& text) -> std::string {
                long long v = 0;
                const char* first = text.data() + (text.size() > 1 && text[0] == '+' ? 1 : 0);
                const char* last = text.data() + text.size();
                const auto [ptr, ec] = std::from_chars(first, last, v);
                if (text.empty() || ptr != last || ec == std::errc::invalid_argument)
                    return "expected an integer, got '" + text + "'";
                if (ec == std::errc::result_out_of_range || v < lo || v > hi)
                    return "must be in " + range + ", got '" + text + "'";
                return {};
            },
            range);
    };
    const CLI::Validator finite_positive = number_in(0.0, 3.4e38, "(0, 3.4e38]");
    const CLI::Validator not_empty(
        [](std::string& text) -> std::string { return text.empty() ? "must not be empty" : ""; }, "");
    CLI::App* run = app.add_subcommand("run", "Run a scene: match, sheet, highlight, metal, SCENE.json, or --mesh FILE");
    std::string target, mesh_file, model, backend, field;
    std::optional<std::string> out;
    std::optional<int> frames, width, height, substeps, contact_columns, contact_frames;
    std::optional<float> dt, tolerance;
    std::optional<std::uint32_t> seed;
    std::optional<std::size_t> vertices;
    std::vector<float> ignite;
    bool verify = false, export_meshes = false, no_render = false, quiet = false;
    run->add_option("scene", target, "match | sheet | highlight | metal | path to a scene .json");
    run->add_option("--mesh", mesh_file, "Mesh file to burn (OBJ, PLY, STL, OFF, glTF, ...)")->check(not_empty);
    run->add_option("--model", model, "Deformation model for --mesh")->check(CLI::IsMember({"match", "sheet", "highlight", "metal"}));
    run->add_option("--field", field, "The highlight model's field: height | curvature | FILE (one float per vertex)")
        ->check(not_empty);
    run->add_option("--frames", frames, "Frames to simulate and render")->check(integer_in(1, 100000));
    run->add_option("--dt", dt, "Simulated seconds per frame")->check(number_in(0.0, 60.0, "(0, 60] s"));
    run->add_option("--substeps", substeps, "Burn + deform steps per frame")->check(integer_in(1, 1000));
    run->add_option("--out", out, "Output directory (default out/)")->check(not_empty);
    run->add_option("--backend", backend, "Deformer backend (default vulkan)")
        ->check(CLI::IsMember({"vulkan", "cpu"}));
    run->add_flag("--verify", verify,
                  "Recompute every step on the CPU reference and fail if the max GPU-CPU error of any "
                  "stage exceeds the tolerance");
    run->add_option("--verify-tolerance", tolerance, "Max relative GPU-CPU error per stage (default 1e-3)")
        ->check(finite_positive);
    run->add_flag("--export-meshes", export_meshes, "Write DIR/meshes/frame_NNNN.obj");
    run->add_flag("--no-render", no_render, "No PNG frames or contact sheet (no Vulkan needed with --backend cpu)");
    run->add_option("--width", width, "Image width in pixels")->check(integer_in(16, 8192));
    run->add_option("--height", height, "Image height in pixels")->check(integer_in(16, 8192));
    run->add_option("--ignite", ignite, "Light the object at world point X,Y,Z (snapped onto the surface; metal: a fixed torch there)")
        ->expected(3)->delimiter(',');
    run->add_option("--seed", seed, "Seed of the fuel variation and the sheet's random fold axes")
        ->check(integer_in(0, 4294967295LL));
    run->add_option("--vertices", vertices, "Target vertex count of the built-in mesh")
        ->check(integer_in(16, 4000000));
    run->add_option("--contact-columns", contact_columns, "Columns of contact_sheet.png")->check(integer_in(1, 64));
    run->add_option("--contact-frames", contact_frames, "Frames shown in contact_sheet.png")->check(integer_in(1, 1024));
    run->add_flag("--quiet,-q", quiet, "No progress bar or summary on stderr");

    // ---- scene ----
    CLI::App* scene_cmd = app.add_subcommand("scene", "Print a built-in scene as JSON (a starting point for SCENE.json)");
    std::string scene_name;
    scene_cmd->add_option("name", scene_name, "match | sheet | highlight | metal")
        ->required()
        ->check(CLI::IsMember({"match", "sheet", "highlight", "metal"}));

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help and --version print to stdout and exit 0. A usage error is one line in the
        // documented form, and CLI11's own codes (105, 109, ...) become the documented 2.
        if (e.get_exit_code() == 0) return app.exit(e);
        return usage_error(e.what());
    }

    try {
        if (*scene_cmd) {
            std::cout << scene_to_json(builtin_scene(scene_name)).dump(2) << "\n";
            return 0;
        }

        if (!model.empty() && mesh_file.empty())
            throw UsageError("--model applies to --mesh only (the scene's model is its \"model\" key)");
        Scene scene;
        const auto builtin = [](const std::string& t) { return t == "match" || t == "sheet" || t == "highlight" || t == "metal"; };
        if (!mesh_file.empty()) {
            std::string m = !model.empty() ? model : (target.empty() ? "match" : target);
            if (!target.empty() && !builtin(target))
                throw UsageError("give either a scene file or --mesh, not both");
            scene = builtin_scene(m);
            scene.name = std::filesystem::path(mesh_file).stem().string();
            scene.mesh.file = mesh_file;
            // A user's mesh is rarely a thin stick: a proxy face's average mixes burning and
            // cold surface, so the paper's thresholds (both faces burning) would never engage.
            // No thresholds: a cell bends toward its hotter face by the difference alone.
            scene.deformer.match.temperature_threshold = 0.0f;
            scene.deformer.match.pyrolysis_threshold = 0.0f;
            // And the library's bend-strain limit, not the built-in matchstick's look.
            scene.deformer.match.max_bend_strain = MatchParams{}.max_bend_strain;
        } else if (builtin(target)) {
            scene = builtin_scene(target);
        } else if (!target.empty()) {
            scene = load_scene_file(target);
        } else {
            throw Error("nothing to run: give match, sheet, highlight, metal, a scene .json, or --mesh FILE (see simffd run --help)");
        }

        RunSettings& r = scene.run;
        if (frames) r.frames = *frames;
        if (dt) r.dt = *dt;
        if (substeps) r.substeps = *substeps;
        if (out) r.out = *out;
        if (!backend.empty()) r.backend = backend;
        if (verify) r.verify = true;
        if (tolerance) r.verify_tolerance = *tolerance;
        if (export_meshes) r.export_meshes = true;
        if (no_render) r.render = false;
        if (width) r.width = *width;
        if (height) r.height = *height;
        if (seed) r.seed = *seed, scene.deformer.sheet.seed = *seed;
        if (!ignite.empty()) {
            scene.ignition.auto_point = false;
            scene.ignition.ignition.point = {ignite[0], ignite[1], ignite[2]};
            scene.ignition.ignition.travel_time = 0.0f;  // a torch held there
        }
        if (vertices) scene.mesh.target_vertices = *vertices;
        if (contact_columns) r.contact_columns = *contact_columns;
        if (contact_frames) r.contact_frames = *contact_frames;
        if (!field.empty()) {
            if (scene.model != Model::highlight)
                throw UsageError("--field applies to the highlight model (run highlight, or --model highlight)");
            scene.field = field;
        }
        if (r.verify && r.backend != "vulkan")
            throw Error("--verify compares the Vulkan backend with the CPU reference: it needs --backend vulkan");

        Progress progress(!quiet, isatty(STDERR_FILENO));
        RunHooks hooks;
        hooks.quiet = quiet;
        hooks.progress = [&progress](int done, int total) { progress(done, total); };
        RunResult result = run_scene(scene, hooks);
        if (result.exit_code == 3)
            std::fprintf(stderr, "simffd: verification failed: max GPU-CPU error %.3e > tolerance %.3e\n",
                         result.verify.max(), double(scene.run.verify_tolerance));
        return result.exit_code;
    } catch (const UsageError& e) {
        return usage_error(e.what());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "simffd: error: %s\n", e.what());
        return 1;
    } catch (...) {
        std::fprintf(stderr, "simffd: error: unknown exception\n");
        return 1;
    }
}

}  // namespace simffd::app
