#pragma once
// The real facial take bound to a mesh with `mofrag bind`'s defaults (the binary, as a user
// runs it), and the take read back, for the tests that drive a face with it.
#include <filesystem>
#include <memory>
#include <string>

#include "core/take.h"
#include "live/faces.h"
#include "replay/c3d.h"
#include "tests/support/test_support.h"

namespace mofrag::test {

struct BoundRealTake {
    std::filesystem::path dir;                         ///< a fresh folder; the binding is dir/b.json
    std::shared_ptr<const deform::FaceBinding> face;   ///< null when bind failed (see error)
    Take take;
    std::string error;                                 ///< bind's stderr when it failed
};

inline BoundRealTake bind_real_take(const std::filesystem::path& take, const std::filesystem::path& mesh, const std::string& tag) {
    BoundRealTake b;
    b.dir = temp_dir(tag);
    const auto r = run_command(mofrag_binary().string() + " bind --mesh " + mesh.string() + " --markers " + take.string() +
                               " --out " + (b.dir / "b.json").string());
    if (r.exit_code != 0) {
        b.error = r.err;
        return b;
    }
    b.face = live::load_face("none", std::nullopt, std::nullopt, b.dir / "b.json");
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    b.take = replay::read_c3d(take, ro);
    return b;
}

}  // namespace mofrag::test
