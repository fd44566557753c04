// libFuzzer target: the TextGrid reader must turn any bytes into a TextGrid or a FormatError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "replay/textgrid.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string bytes(reinterpret_cast<const char*>(data), size);
    try {
        const auto grid = mofrag::replay::parse_textgrid(bytes, "fuzz.TextGrid");
        for (const auto& tier : grid.tiers) {
            (void)mofrag::replay::labelled_segments(tier);
            for (const auto& s : tier.intervals)
                if (!(s.end_s >= s.start_s)) __builtin_trap();  // the reader promises ordered intervals
        }
        (void)grid.tier("phones");
    } catch (const mofrag::FormatError&) {
        // expected for bad input
    }
    return 0;
}
