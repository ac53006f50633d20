#include <simffd/models.hpp>

#include <string>

#include <simffd/error.hpp>

namespace simffd {

// Each defined beside its model's formulas.
const ModelDefinition& match_model_definition();
const ModelDefinition& sheet_model_definition();
const ModelDefinition& lattice_model_definition();
const ModelDefinition& highlight_model_definition();
const ModelDefinition& metal_model_definition();

const ModelDefinition& model_definition(Model model) {
    // The one registry: one line per model, in enum order.
    static const ModelDefinition* const registry[] = {
        &match_model_definition(), &sheet_model_definition(), &lattice_model_definition(),
        &highlight_model_definition(), &metal_model_definition()};
    const auto index = static_cast<std::size_t>(model);
    if (index >= std::size(registry) || registry[index]->model != model)
        throw Error("unknown model " + std::to_string(static_cast<int>(model)));
    return *registry[index];
}

}  // namespace simffd
