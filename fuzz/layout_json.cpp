// libFuzzer target for the layout JSON reader (and validate_layout against a small mesh):
// any input must give a MarkerLayout or a mofrag::Error, never a crash, hang or leak. The
// reader takes a path, so each input goes through a temp file.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/error.h"
#include "replay/layout_json.h"

namespace {
std::string temp_path() {
    return "/tmp/mofrag_fuzz_layout_" + std::to_string(::getpid()) + ".json";
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::string path = temp_path();
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return 0;
    std::fwrite(data, 1, size, f);
    std::fclose(f);
    try {
        const mofrag::MarkerLayout layout = mofrag::replay::read_layout_json(path);
        mofrag::Mesh mesh;
        mesh.V = Eigen::MatrixXd::Zero(8, 3);
        try {
            mofrag::replay::validate_layout(layout, mesh, path);
        } catch (const mofrag::FormatError&) {
        }
        // What was read must write back and re-read to the same names.
        mofrag::replay::write_layout_json(path, layout);
        if (mofrag::replay::read_layout_json(path).names() != layout.names()) __builtin_trap();
    } catch (const mofrag::Error&) {
    }
    return 0;
}
