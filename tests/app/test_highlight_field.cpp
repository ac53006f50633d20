// The highlight run's field (src/app/highlight_field.cpp): the built-ins measure what they
// say (height is z, the curvature of a sphere of radius R is 1/R), a field file parses
// and its bad input is a clear Error (wrong count, NaN, not a number, missing), and the
// CLI takes --field only for the highlight model.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <simffd/error.hpp>

#include "app_test_util.hpp"
#include "highlight_field.hpp"
#include "scene.hpp"

namespace {

namespace fs = std::filesystem;
using namespace simffd;
using namespace simffd::app;

std::string error_of(const std::string& spec, const Mesh& mesh) {
    try {
        load_highlight_field(spec, mesh);
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no simffd::Error for " << spec;
    return "";
}

TEST(HighlightField, HeightIsZAndItsRangeIsMapped) {
    const Mesh m = make_highlight_mesh(2000);
    const HighlightField f = load_highlight_field("height", m);
    ASSERT_EQ(f.values.size(), m.positions.size());
    for (std::size_t v = 0; v < m.positions.size(); ++v) EXPECT_EQ(f.values[v], m.positions[v].z);
    EXPECT_FLOAT_EQ(f.min, 0.0f);  // the built-in sphere spans z in [0, 4]
    EXPECT_FLOAT_EQ(f.max, 4.0f);
    EXPECT_GE(f.low, f.min);
    EXPECT_LE(f.high, f.max);
    EXPECT_LT(f.low, 0.1f);
    EXPECT_GT(f.high, 3.9f);
}

TEST(HighlightField, CurvatureOfASphereIsOneOverItsRadius) {
    // A plain UV sphere of radius 2.
    Mesh m;
    const int rings = 40, segments = 80;
    const float pi = 3.14159265f, r = 2.0f;
    for (int i = 0; i <= rings; ++i)
        for (int j = 0; j < segments; ++j) {
            const float t = pi * float(i) / float(rings), p = 2.0f * pi * float(j) / float(segments);
            m.positions.push_back(r * glm::vec3(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)));
        }
    const auto at = [&](int i, int j) { return std::uint32_t(i * segments + (j % segments)); };
    for (int i = 0; i < rings; ++i)
        for (int j = 0; j < segments; ++j)
            m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    const std::vector<float> h = curvature_magnitude(m);
    // Away from the poles (where the rings' vertices coincide): |H| = 1/R within 3%.
    for (int i = 5; i <= rings - 5; ++i)
        for (int j = 0; j < segments; ++j) EXPECT_NEAR(h[at(i, j)], 1.0f / r, 0.03f / r) << i << " " << j;
    // The field is its rank by area: near 0 at the flattest vertex, near 1 at the most
    // curved, and half the surface's area below ½.
    const Mesh ridged = make_highlight_mesh(4000);
    const std::vector<float> hr = curvature_magnitude(ridged);
    const HighlightField f = load_highlight_field("curvature", ridged);
    const auto flattest = std::min_element(hr.begin(), hr.end()) - hr.begin();
    const auto sharpest = std::max_element(hr.begin(), hr.end()) - hr.begin();
    EXPECT_LT(f.values[std::size_t(flattest)], 0.01f);
    EXPECT_GT(f.values[std::size_t(sharpest)], 0.99f);
    for (std::size_t v = 0; v < hr.size(); ++v)  // ranks keep the order
        for (std::size_t u : {std::size_t(flattest), std::size_t(sharpest)})
            if (hr[v] < hr[u]) EXPECT_LE(f.values[v], f.values[u]);
    std::vector<double> area;
    curvature_magnitude(ridged, &area);
    double low = 0, total = 0;
    for (std::size_t v = 0; v < area.size(); ++v) total += area[v], low += f.values[v] < 0.5f ? area[v] : 0.0;
    EXPECT_NEAR(low / total, 0.5, 0.02);
}

TEST(HighlightField, FileParsesAndBadInputIsAClearError) {
    test::TempDir dir("highlight_field");
    Mesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    m.indices = {0, 1, 2, 0, 1, 3};
    const auto write = [&](const std::string& name, const std::string& text) {
        const fs::path p = dir.path() / name;
        std::ofstream(p) << text;
        return p.string();
    };
    const HighlightField f = load_highlight_field(write("ok.txt", "# a comment\n1.5 2\n-3e0  # tail\n4\n"), m);
    EXPECT_EQ(f.values, (std::vector<float>{1.5f, 2.0f, -3.0f, 4.0f}));
    EXPECT_FLOAT_EQ(f.min, -3.0f);
    EXPECT_FLOAT_EQ(f.max, 4.0f);
    // A constant field: a range centred on it (neutral in the model).
    const HighlightField c = load_highlight_field(write("constant.txt", "7 7 7 7"), m);
    EXPECT_FLOAT_EQ(0.5f * (c.low + c.high), 7.0f);
    EXPECT_GT(c.high, c.low);

    EXPECT_NE(error_of(write("short.txt", "1 2 3"), m).find("3 values for a mesh of 4 vertices"), std::string::npos);
    EXPECT_NE(error_of(write("long.txt", "1 2 3 4 5"), m).find("5 values"), std::string::npos);
    EXPECT_NE(error_of(write("nan.txt", "1 nan 3 4"), m).find("value 1 is not finite"), std::string::npos);
    EXPECT_NE(error_of(write("inf.txt", "1 2 inf 4"), m).find("value 2 is not finite"), std::string::npos);
    EXPECT_NE(error_of(write("word.txt", "1 2 x3 4"), m).find("value 2 ('x3') is not a number"), std::string::npos);
    EXPECT_NE(error_of((dir.path() / "missing.txt").string(), m).find("cannot open"), std::string::npos);
}

TEST(HighlightField, RampGoesFromDarkToBright) {
    const auto luminance = [](std::uint32_t c) {
        return 0.2126f * float(c & 0xff) + 0.7152f * float((c >> 8) & 0xff) + 0.0722f * float((c >> 16) & 0xff);
    };
    float previous = -1.0f;
    for (int i = 0; i <= 20; ++i) {
        const float l = luminance(highlight_color(float(i) / 20.0f));
        EXPECT_GT(l, previous) << i;  // a monotone ramp: brighter means higher
        previous = l;
    }
    EXPECT_EQ(highlight_color(std::nanf("")), highlight_color(0.0f));
}

TEST(HighlightField, SceneRoundTripsAndFieldNeedsTheHighlightModel) {
    const Scene s = builtin_scene("highlight");
    EXPECT_EQ(s.model, Model::highlight);
    const Scene back = scene_from_json(scene_to_json(s));
    EXPECT_EQ(back.field, "height");
    EXPECT_EQ(back.deformer.highlight.gain, s.deformer.highlight.gain);
    EXPECT_EQ(back.deformer.highlight.keep_bounds, s.deformer.highlight.keep_bounds);
    // --field with another model is a usage error (exit 2).
    test::TempDir dir("highlight_cli");
    EXPECT_EQ(test::cli({"run", "match", "--field", "height", "--out", (dir.path() / "o").string(), "-q"}), 2);
}

}  // namespace
