// Scenes and their JSON: round trips, partial files, errors that name the key.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <simffd/error.hpp>

#include "app_test_util.hpp"
#include "image.hpp"
#include "scene.hpp"

namespace {

using namespace simffd;
using namespace simffd::app;
using nlohmann::json;

TEST(Scene, BuiltinScenesRoundTripThroughJson) {
    for (const char* name : {"match", "sheet", "metal"}) {
        Scene s = builtin_scene(name);
        json j = scene_to_json(s);
        Scene back = scene_from_json(json::parse(j.dump()));
        EXPECT_EQ(scene_to_json(back), j) << name;
    }
}

TEST(Scene, EveryValueSurvivesARoundTrip) {
    Scene s = builtin_scene("sheet");
    s.name = "custom";
    s.mesh.file = "x.obj";
    s.deformer.sheet.axis_policy = FoldAxisPolicy::random;
    s.deformer.sheet.window = FoldWindow::gaussian;
    s.deformer.sheet.seed = 42;
    s.deformer.match.anchor = Anchor::middle;
    s.deformer.object_to_world[3] = glm::vec4(1.0f, 2.0f, 3.0f, 1.0f);
    s.burn.plume_rise = 2.25f;
    s.ignition.auto_point = false;
    s.ignition.ignition.point = {1.0f, 2.0f, 3.0f};
    s.camera.target_offset = {0.5f, 0.0f, -0.25f};
    s.run.frames = 10;
    s.run.backend = "cpu";
    s.run.export_meshes = true;
    json j = scene_to_json(s);
    Scene back = scene_from_json(j);
    EXPECT_EQ(scene_to_json(back), j);
    EXPECT_EQ(back.deformer.sheet.axis_policy, FoldAxisPolicy::random);
    EXPECT_EQ(back.deformer.object_to_world[3].y, 2.0f);
    EXPECT_EQ(back.ignition.ignition.point.z, 3.0f);
}

TEST(Scene, PartialFileStartsFromTheBuiltinOfItsModel) {
    Scene s = scene_from_json(json::parse(R"({"model": "sheet", "run": {"frames": 5}})"));
    EXPECT_EQ(s.model, Model::sheet);
    EXPECT_EQ(s.run.frames, 5);
    EXPECT_EQ(s.deformer.sheet.max_fold, builtin_scene("sheet").deformer.sheet.max_fold);
}

// The message scene_from_json throws for `text`, or "no error".
std::string scene_error(const char* text) {
    try {
        scene_from_json(json::parse(text));
    } catch (const Error& e) {
        return std::string(e.what());
    }
    return std::string("no error");
}

TEST(Scene, ErrorsNameTheKey) {
    EXPECT_NE(scene_error(R"({"burn": {"plume_radiuss": 1}})").find("burn.plume_radiuss"), std::string::npos);
    EXPECT_NE(scene_error(R"({"run": {"frames": "ten"}})").find("run.frames"), std::string::npos);
    EXPECT_NE(scene_error(R"({"model": "cube"})").find("model"), std::string::npos);
    EXPECT_NE(scene_error(R"({"deformer": {"match": {"anchor": "left"}}})").find("deformer.match.anchor"),
              std::string::npos);
    EXPECT_NE(scene_error(R"({"run": {"frames": 0}})").find("run.frames"), std::string::npos);
    EXPECT_NE(scene_error(R"([1, 2])").find("object"), std::string::npos);
}

// Model and burn settings that do not go together are refused, naming the keys: a metal bar
// that burns like wood, and ignition.auto (the end of a bar, a sheet's corner) with a torch
// that is a world point (burn.heating_only), which would silently ignore it.
TEST(Scene, ModelAndBurnCombinationsAreChecked) {
    const std::string burns = scene_error(R"({"model": "metal", "burn": {"heating_only": false}})");
    EXPECT_NE(burns.find("model metal needs burn.heating_only true"), std::string::npos) << burns;
    for (const char* text : {R"({"model": "metal", "ignition": {"auto": true}})",
                             R"({"model": "match", "burn": {"heating_only": true}})",
                             R"({"model": "sheet", "burn": {"heating_only": true}, "ignition": {"auto": true}})"}) {
        const std::string m = scene_error(text);
        EXPECT_NE(m.find("ignition.auto must be false with burn.heating_only"), std::string::npos) << text << ": " << m;
    }
    EXPECT_EQ(scene_error(R"({"model": "metal"})"), "no error");
    EXPECT_EQ(scene_error(R"({"model": "match", "burn": {"heating_only": true}, "ignition": {"auto": false}})"),
              "no error");
    Scene s = builtin_scene("metal");
    s.burn.heating_only = false;
    EXPECT_THROW(validate_scene(s), Error);
    // The CLI refuses it before any output (exit 1).
    auto dir = test::temp_dir("scene_combinations");
    std::ofstream(dir / "burning_metal.json") << R"({"model": "metal", "burn": {"heating_only": false}})";
    EXPECT_EQ(test::cli({"run", (dir / "burning_metal.json").string(), "-q", "--out", (dir / "o").string()}), 1);
    EXPECT_FALSE(std::filesystem::exists(dir / "o"));
}

TEST(Scene, FloatsArePrintedShortest) {
    const std::string text = scene_to_json(builtin_scene("match")).dump();
    EXPECT_NE(text.find("\"char_fuel\":0.02,"), std::string::npos) << text;
    EXPECT_NE(text.find("\"ambient_temperature\":293.15,"), std::string::npos) << text;
    EXPECT_EQ(text.find("0.0199999"), std::string::npos) << text;
    EXPECT_EQ(text.find("99999"), std::string::npos) << text;
}

TEST(Scene, FloatsSurviveTheTextBitForBit) {
    // Shortest is not lossy: awkward floats come back as the same float.
    for (float v : {0.1f, 1.0f / 3.0f, 293.15f, 1e-38f, 1.17549435e-38f, 3.4028235e38f,
                    std::nextafter(0.02f, 1.0f), std::nextafter(0.02f, 0.0f), 16777217.0f}) {
        Scene s = builtin_scene("match");
        s.burn.emitter_cell = v;
        s.camera.target_offset = {v, -v, 0.5f * v};
        s.deformer.object_to_world[3][1] = v;
        const Scene back = scene_from_json(json::parse(scene_to_json(s).dump()));
        EXPECT_EQ(back.burn.emitter_cell, v);
        EXPECT_EQ(back.camera.target_offset, s.camera.target_offset);
        EXPECT_EQ(back.deformer.object_to_world[3][1], v);
    }
}

// The reader and the writer walk one field list: every key the writer prints is read (a
// wrong type there is an error naming that key), and nothing else is accepted.
TEST(Scene, EveryWrittenKeyIsReadAndChecked) {
    const json full = scene_to_json(builtin_scene("sheet"));
    int leaves = 0;
    const json flat = full.flatten();
    for (const auto& item : flat.items()) {
        // flatten() splits arrays into elements: check the array itself.
        std::string pointer = item.key();
        const auto last = pointer.rfind('/');
        if (std::isdigit(static_cast<unsigned char>(pointer[last + 1]))) pointer.resize(last);
        json j = full;
        j[json::json_pointer(pointer)] = json::object({{"nested", 1}});
        std::string path = pointer.substr(1);
        std::replace(path.begin(), path.end(), '/', '.');
        std::string message = "(no error)";
        try {
            scene_from_json(j);
        } catch (const Error& e) {
            message = e.what();
        }
        EXPECT_NE(message.find(path), std::string::npos) << path << ": " << message;
        ++leaves;
    }
    EXPECT_GT(leaves, 90);
    for (const char* object : {"", "/mesh", "/deformer", "/deformer/frame", "/deformer/match",
                               "/deformer/sheet", "/deformer/relax", "/burn", "/ignition", "/camera", "/run",
                               "/deformer/metal"}) {
        json j = full;
        j[json::json_pointer(std::string(object) + "/no_such_key")] = 1;
        EXPECT_THROW(scene_from_json(j), Error) << object;
    }
}

TEST(Scene, CliPrintsBuiltinScenesAndRejectsBadScenes) {
    auto dir = test::temp_dir("scene_cli");
    std::string cmd = std::string(SIMFFD_CLI_PATH) + " scene sheet > " + (dir / "s.json").string();
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    Scene s = load_scene_file((dir / "s.json").string());
    EXPECT_EQ(scene_to_json(s), scene_to_json(builtin_scene("sheet")));

    std::ofstream(dir / "bad.json") << "{ not json";
    EXPECT_EQ(test::cli({"run", (dir / "bad.json").string(), "-q"}), 1);
    std::ofstream(dir / "typo.json") << R"({"run": {"framez": 3}})";
    EXPECT_EQ(test::cli({"run", (dir / "typo.json").string(), "-q"}), 1);
    EXPECT_EQ(test::cli({"run", (dir / "missing.json").string(), "-q"}), 1);
    EXPECT_NE(test::cli({"run", "match", "--frames", "-3"}), 0);
    EXPECT_NE(test::cli({"run"}), 0);
    EXPECT_NE(test::cli({"bogus"}), 0);
}

TEST(Image, AtomicWriteLeavesNoTemporaryFiles) {
    auto dir = test::temp_dir("atomic");
    Image im;
    im.width = 8, im.height = 4;
    im.rgba.assign(8 * 4 * 4, 200);
    write_png((dir / "a.png").string(), im);
    write_png((dir / "a.png").string(), im);  // replaces
    int files = 0;
    for (auto& e : std::filesystem::directory_iterator(dir)) {
        ++files;
        EXPECT_EQ(e.path().filename(), "a.png");
    }
    EXPECT_EQ(files, 1);
    EXPECT_THROW(write_png((dir / "no" / "such" / "dir.png").string(), im), Error);
    Image tiles[3] = {im, im, im};
    Image sheet = contact_sheet(tiles, 2, 1);
    EXPECT_EQ(sheet.width, 2 * 8 + 3);
    EXPECT_EQ(sheet.height, 2 * 4 + 3);
}

}  // namespace
