// simffd — simulation-guided free-form deformation (Melek & Keyser), umbrella header of the
// CPU library (simffd::core). The Vulkan backend is <simffd/vulkan.hpp> (simffd::vulkan).
#pragma once

#include <simffd/binding.hpp>
#include <simffd/deformer.hpp>
#include <simffd/error.hpp>
#include <simffd/fields.hpp>
#include <simffd/inverse.hpp>
#include <simffd/lattice.hpp>
#include <simffd/match.hpp>
#include <simffd/mesh.hpp>
#include <simffd/normals.hpp>
#include <simffd/relax.hpp>
#include <simffd/sheet.hpp>
#include <simffd/tets.hpp>
#include <simffd/version.hpp>
