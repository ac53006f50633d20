#include "highlight_field.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include <simffd/error.hpp>
#include <simffd/tets.hpp>

namespace simffd::app {

Mesh make_highlight_mesh(std::size_t target_vertices) {
    if (target_vertices > kMaxProceduralVertices) throw Error("highlight mesh: too many vertices");
    const int rings = std::max(8, int(std::sqrt(double(target_vertices) / 2.0)));
    const int segments = 2 * rings;
    const float pi = 3.14159265358979f;
    Mesh m;
    // Poles as single vertices; rings 1 .. rings-1 of `segments` vertices each.
    auto point = [&](float theta, float phi) {
        const float r = 2.0f * (1.0f + 0.12f * std::cos(4.0f * phi) * std::sin(theta) * std::sin(theta));
        return glm::vec3(r * std::sin(theta) * std::cos(phi), r * std::sin(theta) * std::sin(phi),
                         2.0f + 2.0f * std::cos(theta));
    };
    m.positions.push_back(point(0.0f, 0.0f));
    for (int i = 1; i < rings; ++i)
        for (int j = 0; j < segments; ++j)
            m.positions.push_back(point(pi * float(i) / float(rings), 2.0f * pi * float(j) / float(segments)));
    m.positions.push_back(point(pi, 0.0f));
    const auto ring = [&](int i, int j) { return std::uint32_t(1 + (i - 1) * segments + (j % segments)); };
    const std::uint32_t south = std::uint32_t(m.positions.size() - 1);
    for (int j = 0; j < segments; ++j) {
        m.indices.insert(m.indices.end(), {0u, ring(1, j), ring(1, j + 1)});
        m.indices.insert(m.indices.end(), {south, ring(rings - 1, j + 1), ring(rings - 1, j)});
    }
    for (int i = 1; i + 1 < rings; ++i)
        for (int j = 0; j < segments; ++j) {
            m.indices.insert(m.indices.end(), {ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
            m.indices.insert(m.indices.end(), {ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
        }
    compute_vertex_normals(m);
    return m;
}

namespace {

}  // namespace

std::vector<float> curvature_magnitude(const Mesh& m, std::vector<double>* vertex_areas,
                                       std::vector<std::uint32_t>* welded_to) {
    // Vertices split at a seam (normals, UVs: most files have them) are one point of the
    // surface: weld them by exact position, or each side of a seam would see a boundary.
    const std::size_t n = m.positions.size();
    std::vector<std::uint32_t> weld(n);
    {
        std::map<std::array<float, 3>, std::uint32_t> first;
        for (std::size_t v = 0; v < n; ++v) {
            const glm::vec3 p = m.positions[v];
            weld[v] = first.try_emplace({p.x, p.y, p.z}, std::uint32_t(v)).first->second;
        }
    }
    std::vector<glm::dvec3> laplace(n, glm::dvec3(0.0));
    std::vector<double> area(n, 0.0);
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        const std::uint32_t v[3] = {weld[m.indices[t]], weld[m.indices[t + 1]], weld[m.indices[t + 2]]};
        const glm::dvec3 p[3] = {m.positions[v[0]], m.positions[v[1]], m.positions[v[2]]};
        const double a = 0.5 * glm::length(glm::cross(p[1] - p[0], p[2] - p[0]));
        if (!(a > 0.0)) continue;  // degenerate: no angle to take a cotangent of
        for (int c = 0; c < 3; ++c) {
            area[v[c]] += a / 3.0;
            // The corner c's cotangent weighs the opposite edge (b, d); capped so that a
            // sliver does not swamp its neighbours.
            const int b = (c + 1) % 3, d = (c + 2) % 3;
            const double cot = std::clamp(glm::dot(p[b] - p[c], p[d] - p[c]) / (2.0 * a), -1e3, 1e3);
            laplace[v[b]] += cot * (p[d] - p[b]);
            laplace[v[d]] += cot * (p[b] - p[d]);
        }
    }
    std::vector<float> h(n, 0.0f);
    for (std::size_t v = 0; v < n; ++v) {  // Δp = 2H·n: |H| = |Σ cot·(p_j − p_i)| / (4 A_i)
        const std::uint32_t w = weld[v];
        if (area[w] > 0.0) h[v] = float(glm::length(laplace[w]) / (4.0 * area[w]));
    }
    if (vertex_areas) {  // each welded point's area once, on its first vertex
        vertex_areas->assign(n, 0.0);
        for (std::size_t v = 0; v < n; ++v)
            if (weld[v] == v) (*vertex_areas)[v] = area[v];
    }
    if (welded_to) *welded_to = std::move(weld);
    return h;
}

namespace {

std::vector<float> read_field_file(const std::string& path, std::size_t count) {
    std::ifstream in(path);
    if (!in) throw Error("--field: cannot open '" + path + "' (expected height, curvature or a file)");
    std::vector<float> values;
    std::string line;
    while (std::getline(in, line)) {
        line = line.substr(0, line.find('#'));
        std::istringstream words(line);
        std::string word;
        while (words >> word) {
            char* end = nullptr;
            const float v = std::strtof(word.c_str(), &end);
            if (end != word.c_str() + word.size())
                throw Error("--field " + path + ": value " + std::to_string(values.size()) + " ('" + word +
                            "') is not a number");
            if (!std::isfinite(v))
                throw Error("--field " + path + ": value " + std::to_string(values.size()) + " is not finite");
            values.push_back(v);
        }
    }
    if (values.size() != count)
        throw Error("--field " + path + ": " + std::to_string(values.size()) + " values for a mesh of " +
                    std::to_string(count) + " vertices (one per vertex, in the mesh's order)");
    return values;
}

}  // namespace

HighlightField load_highlight_field(const std::string& spec, const Mesh& mesh) {
    HighlightField f;
    f.name = spec;
    if (spec == "height") {
        for (const glm::vec3& p : mesh.positions) f.values.push_back(p.z);
    } else if (spec == "curvature") {
        // The cotangent estimate is heavy-tailed on real meshes (slivers, creases): shown by
        // its rank by area, the fraction of the surface that is flatter, so that the
        // averaging (by area) sees half the surface as high and half as low.
        std::vector<double> area;
        std::vector<std::uint32_t> weld;
        const std::vector<float> h = curvature_magnitude(mesh, &area, &weld);
        std::vector<std::uint32_t> order(h.size());
        for (std::uint32_t v = 0; v < order.size(); ++v) order[v] = v;
        std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return h[a] < h[b]; });
        double total = 0, below = 0;
        for (double a : area) total += a;
        f.values.resize(h.size());
        for (std::uint32_t v : order) {
            f.values[v] = total > 0 ? float((below + 0.5 * area[v]) / total) : 0.5f;
            below += area[v];
        }
        // Welded copies (area 0 here) take their point's value.
        for (std::size_t v = 0; v < h.size(); ++v) f.values[v] = f.values[weld[v]];
    } else {
        f.values = read_field_file(spec, mesh.positions.size());
    }
    if (f.values.empty()) throw Error("--field: the mesh has no vertices");
    std::vector<float> sorted = f.values;
    std::sort(sorted.begin(), sorted.end());
    f.min = sorted.front(), f.max = sorted.back();
    const auto at = [&](double q) { return sorted[std::size_t(q * double(sorted.size() - 1) + 0.5)]; };
    f.low = at(0.01), f.high = at(0.99);
    if (!(f.high > f.low)) {  // (near) constant: centred, so the model leaves it neutral
        const float pad = std::max(1.0f, std::abs(f.low));
        f.low -= pad, f.high += pad;
    }
    return f;
}

std::uint32_t highlight_color(float t) {
    static const glm::vec3 stops[] = {{0.267f, 0.005f, 0.329f}, {0.230f, 0.322f, 0.546f},
                                      {0.128f, 0.567f, 0.551f}, {0.369f, 0.789f, 0.383f},
                                      {0.993f, 0.906f, 0.144f}};
    const float x = std::clamp(std::isfinite(t) ? t : 0.0f, 0.0f, 1.0f) * 4.0f;
    const int i = std::min(int(x), 3);
    const glm::uvec3 u = glm::uvec3(glm::mix(stops[i], stops[i + 1], x - float(i)) * 255.0f + 0.5f);
    return u.x | (u.y << 8) | (u.z << 16) | 0xff000000u;
}

nlohmann::json highlight_report(const HighlightField& field, const Lattice& lattice,
                                std::span<const glm::vec3> rest, std::span<const glm::vec3> relaxed,
                                std::span<const glm::vec4> face_values) {
    nlohmann::json j{{"field", field.name}, {"min", field.min}, {"max", field.max},
                     {"low", field.low}, {"high", field.high}, {"volume_ratio_high_low", nullptr}};
    if (face_values.size() != lattice.cell_count() || relaxed.size() != rest.size()) return j;
    const std::vector<float> v0 = tet_volumes(lattice, rest), v1 = tet_volumes(lattice, relaxed);
    std::vector<std::pair<float, double>> cells;  // (field mean, volume change), surface only
    for (std::size_t c = 0; c < lattice.cell_count(); ++c) {
        if (!(face_values[c].z > 0.0f)) continue;
        double r0 = 0, r1 = 0;
        for (std::size_t t = 5 * c; t < 5 * c + 5; ++t) r0 += v0[t], r1 += v1[t];
        cells.emplace_back(face_values[c].x, r1 / r0);
    }
    std::sort(cells.begin(), cells.end());
    const std::size_t quarter = cells.size() / 4;
    double sum[2] = {0, 0}, count[2] = {0, 0};
    for (std::size_t i = 0; i < quarter; ++i) {
        sum[0] += cells[i].second, count[0] += 1;
        sum[1] += cells[cells.size() - 1 - i].second, count[1] += 1;
    }
    if (quarter > 0) {
        j["volume_ratio_high_low"] = (sum[1] / count[1]) / (sum[0] / count[0]);
        j["volume_change_high"] = sum[1] / count[1];
        j["volume_change_low"] = sum[0] / count[0];
    }
    return j;
}

}  // namespace simffd::app
