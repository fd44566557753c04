// libFuzzer target for the OBJ reader: any input must give a Mesh or a mofrag::Error, never
// a crash, hang or leak. The reader takes a path, so each input goes through a temp file.
// Both lenient and strict modes run, with and without triangulation.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/error.h"
#include "replay/obj.h"

namespace {
std::string temp_path() {
    return "/tmp/mofrag_fuzz_obj_" + std::to_string(::getpid()) + ".obj";
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::string path = temp_path();
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return 0;
    std::fwrite(data, 1, size, f);
    std::fclose(f);
    for (bool strict : {false, true})
        for (bool triangulate : {true, false}) {
            mofrag::replay::ObjReadOptions options;
            options.strict = strict;
            options.triangulate = triangulate;
            options.warn = [](const std::string&) {};
            try {
                const mofrag::Mesh mesh = mofrag::replay::read_obj(path, options);
                // Every face must index a vertex of the mesh.
                if (mesh.F.size() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.vertex_count())) __builtin_trap();
            } catch (const mofrag::Error&) {
            }
        }
    return 0;
}
