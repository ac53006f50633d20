#include <simffd/binding.hpp>

#include <algorithm>
#include <cmath>

#include <simffd/error.hpp>
#include <simffd/models.hpp>
#include <simffd/tets.hpp>

namespace simffd {

std::size_t proxy_face_count(const Lattice& l, Model model) {
    return model_definition(model).face_count(l);
}

FaceBins bin_triangles(const MeshView& mesh, const Lattice& l, Model model) {
    const ModelDefinition& definition = model_definition(model);
    const std::size_t faces = definition.face_count(l);
    const std::size_t tris = mesh.triangle_count();
    std::vector<long> face(tris, -1);
    std::vector<float> area(tris, 0.0f);
    FaceBins bins;
    bins.offsets.assign(faces + 1, 0);
    for (std::size_t t = 0; t < tris; ++t) {
        glm::vec3 a = mesh.position(mesh.indices[3 * t]), b = mesh.position(mesh.indices[3 * t + 1]),
                  c = mesh.position(mesh.indices[3 * t + 2]);
        glm::vec3 n = glm::cross(b - a, c - a);
        float len = glm::length(n);
        if (!(len > 0.0f)) continue;  // zero-area triangles carry no weight
        face[t] = definition.face_of_triangle(l, (a + b + c) / 3.0f, n / len);
        area[t] = 0.5f * len;
        if (face[t] >= 0) ++bins.offsets[std::size_t(face[t]) + 1];
    }
    for (std::size_t f = 0; f < faces; ++f) bins.offsets[f + 1] += bins.offsets[f];
    bins.triangles.resize(bins.offsets[faces]);
    bins.areas.resize(bins.offsets[faces]);
    bins.corners.resize(bins.offsets[faces]);
    std::vector<std::uint32_t> fill(bins.offsets.begin(), bins.offsets.end() - 1);
    for (std::size_t t = 0; t < tris; ++t) {  // ascending triangle order within each face
        if (face[t] < 0) continue;
        std::uint32_t slot = fill[std::size_t(face[t])]++;
        bins.triangles[slot] = std::uint32_t(t);
        bins.areas[slot] = area[t];
        bins.corners[slot] = {mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]};
    }
    build_average_blocks(bins);
    return bins;
}

void build_average_blocks(FaceBins& bins) {
    const std::size_t faces = bins.face_count();
    bins.block_starts.clear();
    bins.block_offsets.assign(faces + 1, 0);
    for (std::size_t f = 0; f < faces; ++f) {
        for (std::uint32_t e = bins.offsets[f]; e < bins.offsets[f + 1];
             e = std::min(bins.offsets[f + 1], (e / kAverageBlock + 1) * kAverageBlock))
            bins.block_starts.push_back(e);
        bins.block_offsets[f + 1] = std::uint32_t(bins.block_starts.size());
    }
    bins.block_starts.push_back(faces ? bins.offsets[faces] : 0);
    bins.block_faces.resize(bins.block_count());
    bins.face_refs.assign(faces, glm::uvec2(0));
    for (std::size_t f = 0; f < faces; ++f) {
        for (std::uint32_t b = bins.block_offsets[f]; b < bins.block_offsets[f + 1]; ++b)
            bins.block_faces[b] = std::uint32_t(f);
        if (bins.offsets[f] == bins.offsets[f + 1]) continue;
        const std::uint32_t e = bins.offsets[f];
        bins.face_refs[f] = {e < bins.corners.size() ? bins.corners[e].x : 0u, bins.triangles[e]};
    }

    const std::size_t blocks = bins.block_count();
    bins.block_vertex_offsets.assign(blocks + 1, 0);
    bins.block_vertices.clear();
    bins.block_vertex_weights.clear();
    bins.block_areas.assign(blocks, 0.0f);
    if (bins.corners.size() != bins.triangles.size()) return;  // no vertex indices: per triangle only
    std::vector<std::pair<std::uint32_t, std::uint32_t>> corners;  // (vertex, entry)
    for (std::size_t b = 0; b < blocks; ++b) {
        const std::uint32_t begin = bins.block_starts[b], end = bins.block_starts[b + 1];
        // Σ A over the block with the per-triangle lane split and tree (fields.cpp).
        float lanes[kAverageLanes] = {};
        for (std::uint32_t e = begin; e < end; ++e)
            lanes[(e - begin) % kAverageLanes] = lanes[(e - begin) % kAverageLanes] + bins.areas[e];
        for (std::uint32_t s = kAverageLanes / 2; s > 0; s /= 2)
            for (std::uint32_t i = 0; i < s; ++i) lanes[i] = lanes[i] + lanes[i + s];
        bins.block_areas[b] = lanes[0];
        // w_v = Σ A_t/3 over the block's triangles at v, added in entry order.
        corners.clear();
        for (std::uint32_t e = begin; e < end; ++e)
            for (int c = 0; c < 3; ++c) corners.push_back({bins.corners[e][c], e});
        std::sort(corners.begin(), corners.end());
        for (std::size_t i = 0; i < corners.size();) {
            const std::uint32_t v = corners[i].first;
            float w = 0.0f;
            for (; i < corners.size() && corners[i].first == v; ++i)
                w = w + bins.areas[corners[i].second] / 3.0f;
            bins.block_vertices.push_back(v);
            bins.block_vertex_weights.push_back(w);
        }
        bins.block_vertex_offsets[b + 1] = std::uint32_t(bins.block_vertices.size());
    }
}

std::uint32_t FaceBins::max_block_vertices() const {
    std::uint32_t most = 0;
    for (std::size_t b = 0; b + 1 < block_vertex_offsets.size(); ++b)
        most = std::max(most, block_vertex_offsets[b + 1] - block_vertex_offsets[b]);
    return most;
}

std::uint32_t FaceBins::max_face_blocks() const {
    std::uint32_t most = 0;
    for (std::size_t f = 0; f + 1 < block_offsets.size(); ++f)
        most = std::max(most, block_offsets[f + 1] - block_offsets[f]);
    return most;
}

Springs build_springs(const Lattice& l) {
    std::vector<glm::uvec2> edges;
    edges.reserve(l.cell_count() * 18);
    for (int k = 0; k < l.cells.z; ++k)
        for (int j = 0; j < l.cells.y; ++j)
            for (int i = 0; i < l.cells.x; ++i)
                for (int t = 0; t < kTetsPerCell; ++t) {
                    glm::uvec4 v = tet_vertices(l, {i, j, k}, t);
                    for (int a = 0; a < 4; ++a)
                        for (int b = a + 1; b < 4; ++b)
                            edges.push_back({std::min(v[a], v[b]), std::max(v[a], v[b])});
                }
    auto less = [](glm::uvec2 p, glm::uvec2 q) { return p.x != q.x ? p.x < q.x : p.y < q.y; };
    std::sort(edges.begin(), edges.end(), less);
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());

    const std::vector<glm::vec3> rest = l.rest_vertices();
    Springs s;
    s.edges = edges;
    s.edge_rest_lengths.reserve(edges.size());
    for (auto e : edges) s.edge_rest_lengths.push_back(glm::length(rest[e.y] - rest[e.x]));

    const std::size_t n = rest.size();
    s.offsets.assign(n + 1, 0);
    for (auto e : edges) {
        ++s.offsets[e.x + 1];
        ++s.offsets[e.y + 1];
    }
    for (std::size_t v = 0; v < n; ++v) s.offsets[v + 1] += s.offsets[v];
    std::vector<std::pair<std::uint32_t, float>> adjacency(s.offsets[n]);
    std::vector<std::uint32_t> fill(s.offsets.begin(), s.offsets.end() - 1);
    for (std::size_t e = 0; e < edges.size(); ++e) {
        adjacency[fill[edges[e].x]++] = {edges[e].y, s.edge_rest_lengths[e]};
        adjacency[fill[edges[e].y]++] = {edges[e].x, s.edge_rest_lengths[e]};
    }
    s.neighbours.resize(adjacency.size());
    s.rest_lengths.resize(adjacency.size());
    for (std::size_t v = 0; v < n; ++v) {
        std::sort(adjacency.begin() + s.offsets[v], adjacency.begin() + s.offsets[v + 1]);
        for (std::uint32_t a = s.offsets[v]; a < s.offsets[v + 1]; ++a) {
            s.neighbours[a] = adjacency[a].first;
            s.rest_lengths[a] = adjacency[a].second;
        }
    }
    return s;
}

}  // namespace simffd
