// libFuzzer target for the session-log (.mfl) reader: any input must give a SessionLog or a
// mofrag::Error, never a crash, hang, leak or oversized allocation. Strict and resynchronising
// reads both run; what the resynchronising read keeps must add up with what it skipped.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "capture/session_log.h"
#include "core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    for (bool resync : {false, true}) {
        mofrag::capture::SessionLogReadOptions options;
        options.resync = resync;
        try {
            const auto log = mofrag::capture::read_session_log_bytes(data, size, "fuzz.mfl", options);
            std::size_t kept = 0;
            for (const auto& r : log.records) kept += 17 + r.bytes.size();
            // Header, whole records and skipped stretches never account for more than the input.
            if (kept + log.skipped_bytes > size) std::abort();
            if (!resync && log.skipped_bytes != 0) std::abort();
        } catch (const mofrag::Error&) {
        }
    }
    return 0;
}
