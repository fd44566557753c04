// Fuzzes what the feed server does with bytes from a client: split into packets and decode
// every request.
#include <cstddef>
#include <cstdint>

#include "capture/vicon_wire.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace mofrag::capture;
    wire::ClientPacket req;
    std::size_t off = 0;
    while (size - off >= wire::kHeaderBytes) {
        std::uint32_t len = 0;
        if (!wire::packet_length(data + off, 1u << 20, &len).ok()) break;
        if (size - off - wire::kHeaderBytes < len) break;
        const std::size_t whole = wire::kHeaderBytes + len;
        wire::decode_client_packet(data + off, whole, req);
        off += whole;
    }
    wire::decode_client_packet(data, size, req);
    return 0;
}
