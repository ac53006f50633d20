// The end of a run: summary.json and the report on stderr, from what the loop gathered.
#pragma once

#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <simffd/vulkan.hpp>

#include "run.hpp"
#include "scene.hpp"

namespace simffd::app {

struct Timers {
    double burn = 0, deform = 0, render = 0, readback = 0, verify = 0, png = 0, meshes = 0, animation = 0,
           video = 0, plots = 0;
};

struct RunTotals {
    Timers timers;
    double total_ms = 0;
    std::string backend, device;
    std::size_t vertices = 0, triangles = 0, lattice_vertices = 0;
    glm::ivec3 cells{1};
    double simulated_seconds = 0;
    bool ignited = false;             // some vertex reached the ignition temperature
    std::size_t validation_messages = 0;
    vk::StageTimings gpu_sum;
    int gpu_steps = 0;
    bool verified = false, verify_ok = true;
    StageErrors worst;
    float camera_azimuth_deg = 0;     // as used: the scene's + the mesh heading
    nlohmann::json outputs = nlohmann::json::object();  // per output file: written / note
    std::vector<std::string> notes;   // optional outputs not made, and why
    nlohmann::json highlight;         // Model::highlight: highlight_report(); null otherwise
    std::vector<float> cell_risk;     // metal: the fracture risk per cell at the end
};

nlohmann::json make_summary(const Scene& scene, const RunResult& result, const RunTotals& totals);
void print_report(const Scene& scene, const RunResult& result, const RunTotals& totals, const std::string& out);

}  // namespace simffd::app
