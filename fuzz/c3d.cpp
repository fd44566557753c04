// libFuzzer target for the C3D reader: any input must give a Take or a mofrag::Error,
// never a crash, hang, leak or oversized allocation. Both lenient and strict modes run.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "replay/c3d.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string bytes(reinterpret_cast<const char*>(data), size);
    for (bool strict : {false, true}) {
        mofrag::replay::C3dReadOptions options;
        options.strict = strict;
        options.warn = [](const std::string&) {};
        try {
            const mofrag::Take take = mofrag::replay::read_c3d_bytes(bytes, "fuzz.c3d", options);
            // Re-writing what was read must work or fail cleanly too.
            if (!strict && take.rate_hz > 0 && take.frame_count() < 2000) (void)mofrag::replay::write_c3d_bytes(take);
        } catch (const mofrag::Error&) {
        }
    }
    return 0;
}
