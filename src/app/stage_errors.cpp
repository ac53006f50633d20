#include "stage_errors.hpp"

#include <algorithm>

namespace simffd::app {

double StageErrors::max() const {
    return std::max({face_values, drive, state, lattice_deformed, lattice_relaxed, positions, normals});
}

nlohmann::json StageErrors::to_json() const {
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
    e.face_values = relative_error(g.face_values, c.face_values);
    e.drive = relative_error(g.drive, c.drive);
    e.state = relative_error(g.state, c.state);
    e.lattice_deformed = relative_error(g.lattice_deformed, c.lattice_deformed);
    e.lattice_relaxed = relative_error(g.lattice_relaxed, c.lattice_relaxed);
    e.positions = relative_error(g.positions, c.positions);
    e.normals = relative_error(g.normals, c.normals);
    return e;
}

}  // namespace simffd::app
