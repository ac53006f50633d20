// Helpers shared by the sheet tests (test_sheet.cpp, test_sheet_models.cpp).
#pragma once

#include <functional>

#include "test_util.hpp"

namespace simffd_test {

using namespace simffd;

inline SheetParams params(FoldAxisPolicy p, int nx, int ny) {
    SheetParams sp;
    sp.cells_x = nx;
    sp.cells_y = ny;
    sp.axis_policy = p;
    return sp;
}

struct SheetRun {
    Mesh mesh = make_sheet(3000);
    DeformerSettings settings;
    Lattice lattice;
    std::vector<glm::vec3> rest_lattice;
    SheetRun() {
        settings.model = Model::sheet;
        settings.sheet.cells_x = 8;
        settings.sheet.cells_y = 6;
        settings.threads = 1;
        lattice = fit_sheet_lattice(mesh.view(), 8, 6, settings.padding);
    }
    // Displacement along the lattice normal e_z.
    float lift(glm::vec3 moved, glm::vec3 rest) const { return glm::dot(moved - rest, lattice.frame.z); }
    // Lattice grid coordinates of a rest point, relative to the sheet's centre.
    glm::vec2 from_centre(glm::vec3 p) const {
        glm::vec3 g = lattice.to_grid(p);
        return {g.x - 0.5f * float(lattice.cells.x), g.y - 0.5f * float(lattice.cells.y)};
    }
    // Per-triangle fields from the triangle's centroid and whether it faces +e_z.
    StageData run(const std::function<float(glm::vec3, bool)>& T, float P, int steps = 1, float dt = 0.5f) {
        CpuDeformer d(mesh.view(), settings);
        EXPECT_TRUE(bit_equal(d.binding().lattice.frame.z, lattice.frame.z));
        EXPECT_TRUE(bit_equal(d.binding().lattice.frame.origin, lattice.frame.origin));
        MeshView v = mesh.view();
        std::vector<float> t(v.triangle_count()), p(v.triangle_count(), P);
        for (std::size_t i = 0; i < t.size(); ++i)
            t[i] = T(tri_centroid(v, i), glm::dot(tri_normal_raw(v, i), lattice.frame.z) > 0);
        StageData s;
        for (int i = 0; i < steps; ++i) d.step({t.data(), p.data(), t.size(), FieldDomain::per_triangle}, dt);
        d.read_stages(s);
        rest_lattice = d.binding().rest_lattice;
        return s;
    }
};

}  // namespace simffd_test
