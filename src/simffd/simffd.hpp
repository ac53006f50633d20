// simffd — simulation-guided free-form deformation (Melek & Keyser), umbrella header of the
// CPU library (simffd::core). The Vulkan backend is <simffd/vulkan.hpp> (simffd::vulkan).
//
// Thread safety: the core library keeps no global mutable state (set_apply_simd's switch
// is atomic), so every free function is reentrant: concurrent calls are safe when each
// writes its own outputs. Each class states its own rule (Deformer, CpuDeformer,
// InverseMap; plain structs are data); the Vulkan backend's rule is in its header.
#pragma once

#include <simffd/binding.hpp>
#include <simffd/deformer.hpp>
#include <simffd/error.hpp>
#include <simffd/fields.hpp>
#include <simffd/highlight.hpp>
#include <simffd/inverse.hpp>
#include <simffd/lattice.hpp>
#include <simffd/match.hpp>
#include <simffd/metal.hpp>
#include <simffd/models.hpp>
#include <simffd/mesh.hpp>
#include <simffd/normals.hpp>
#include <simffd/relax.hpp>
#include <simffd/sheet.hpp>
#include <simffd/tets.hpp>
#include <simffd/version.hpp>
