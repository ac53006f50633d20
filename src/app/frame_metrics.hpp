// What one frame of a run measures (summary.json's per_frame[], per_frame.csv), and the
// camera heading that shows the bending plane. Everything is relative to the rest pose and
// scale-free where it can be, so the numbers mean the same on any mesh (issue 11.5).
#pragma once

#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/lattice.hpp>

#include "run.hpp"

namespace simffd::app {

// True for the models that bend a 1×1×N chain from a held end (match, metal: tip angle and
// lift of the free end), false for the lattices measured at their corners (sheet, lattice);
// simffd::Error for a value that is no model.
bool bends_as_chain(Model model);

class FrameMetrics {
public:
    // rest: world-space rest vertices; rest_lattice: object-space rest lattice vertices.
    FrameMetrics(Model model, const Lattice& lattice, std::span<const glm::vec3> rest_lattice,
                 const glm::mat4& object_to_world, std::span<const glm::vec3> rest, bool free_end_is_start);

    // Fills the geometric fields of `rec` (tip angle and lift, max lift, displacements,
    // lattice change since the previous call) from this frame's world vertices and the
    // object-space relaxed lattice (empty: lattice fields left as they are).
    void measure(std::span<const glm::vec3> world, std::span<const glm::vec3> lattice_relaxed, FrameRecord& rec);

    // Horizontal heading (degrees about +z) of the object's main in-plane axis: the
    // match's long axis, the sheet's lattice x axis; 0 when that axis is (near) vertical.
    // The camera's azimuth is measured from it, so −90° faces the match's bending plane
    // whatever way the mesh lies.
    float heading_deg() const { return heading_deg_; }
    float diagonal() const { return diagonal_; }

private:
    glm::vec3 lat(std::span<const glm::vec3> l, std::size_t i) const;
    glm::vec3 slice(std::span<const glm::vec3> l, int k) const;

    Model model_;
    Lattice lattice_;
    std::vector<glm::vec3> rest_lattice_;
    glm::mat4 to_world_;
    std::span<const glm::vec3> rest_;
    float diagonal_ = 1, lattice_diagonal_ = 1, heading_deg_ = 0;
    int tip_ = 0, prev_ = 0;
    std::vector<glm::vec3> previous_lattice_;  // world space, the last frame's
};

}  // namespace simffd::app
