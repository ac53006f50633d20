// libFuzzer target for mesh-file loading: the first byte picks a format (OBJ, PLY, STL,
// OFF, glTF), the rest is the file. Loading must return a valid mesh or throw
// simffd::Error — never crash, hang or exhaust memory.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <unistd.h>

#include <simffd/error.hpp>
#include <simffd/mesh.hpp>

#include "mesh_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    static const char* const kExtensions[] = {".obj", ".ply", ".stl", ".off", ".gltf"};
    const std::string path = "/tmp/simffd_fuzz_mesh_" + std::to_string(getpid()) + kExtensions[data[0] % 5];
    {
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(data + 1), std::streamsize(size - 1));
    }
    try {
        // The import runs in a child process: a short deadline keeps fuzzing fast, and a hang
        // or crash inside assimp must come back as simffd::Error.
        const simffd::Mesh mesh = simffd::app::load_mesh(path, {5.0, std::size_t(2) << 30});
        simffd::validate_mesh(mesh.view());  // what load_mesh returns must be usable
    } catch (const simffd::Error&) {
    }
    std::remove(path.c_str());
    return 0;
}
