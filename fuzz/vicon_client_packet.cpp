// Fuzzes what a feed client does with bytes from the network: split the stream into packets,
// decode each one and assemble frames from it.
#include <cstddef>
#include <cstdint>

#include "capture/vicon_frames.h"
#include "capture/vicon_wire.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace mofrag::capture;
    static FrameAssembler assembler;  // keeps state across inputs, as a long session does
    wire::ServerPacket packet;
    mofrag::MarkerFrame frame;
    std::size_t off = 0;
    while (size - off >= wire::kHeaderBytes) {
        std::uint32_t len = 0;
        if (!wire::packet_length(data + off, 1u << 24, &len).ok()) break;
        if (size - off - wire::kHeaderBytes < len) break;
        const std::size_t whole = wire::kHeaderBytes + len;
        if (wire::decode_server_packet(data + off, whole, packet).ok()) assembler.assemble(packet, 0.0, frame);
        off += whole;
    }
    // The whole input as one packet too (exercises the length check).
    wire::decode_server_packet(data, size, packet);
    return 0;
}
