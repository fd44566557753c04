#pragma once
// Between mofrag's types and Vicon DataStream packets: a take's frames → frame packets (server
// side) and decoded packets → MarkerFrames (client side).
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "capture/vicon_wire.h"
#include "core/marker_frame.h"
#include "core/marker_layout.h"
#include "core/take.h"
#include "core/timecode.h"

namespace mofrag::capture {

/// True for a C3D label that names an unlabelled trajectory (empty, or Vicon's "*N").
bool is_unlabeled_name(const std::string& name);

/// Wire timecode of an SMPTE timecode, and back (std::nullopt for the "none" standard).
wire::WireTimecode to_wire(const Timecode& tc);
std::optional<Timecode> from_wire(const wire::WireTimecode& tc);

/// The object types a mofrag server advertises in ObjectEnums (ascending).
const std::vector<std::uint32_t>& served_object_types();
/// Appends the server's first packet (ObjectEnums only).
void encode_object_enums_packet(std::vector<std::uint8_t>& out);

/// Builds frame packets for a take: labelled markers as subject `subject` (marker id = row),
/// unlabelled ones (is_unlabeled_name) in UnlabeledRecons, occluded samples left out.
class TakeFrameEncoder {
public:
    /// serve_rate_hz: nominal rate put in StreamInfo (> 0). The take must have ≥ 1 frame.
    TakeFrameEncoder(const Take& take, const std::string& subject, double serve_rate_hz);
    /// Frame id on the wire for global tick n ≥ 0 (first_frame - 1 + n, so the SDK's
    /// GetFrameNumber equals the C3D frame number on the first pass).
    std::uint32_t frame_id(std::int64_t n) const;
    /// Appends the packet of global tick n (take frame n mod #frames) to `out`.
    void encode(std::int64_t n, std::vector<std::uint8_t>& out);
    std::int64_t frame_count() const { return take_.frame_count(); }

private:
    const Take& take_;
    wire::ServerPacket packet_;  // static objects filled once; dynamic ones per frame
    std::vector<int> labeled_rows_, unlabeled_rows_;
};

/// Turns decoded frame packets into MarkerFrames. The layout comes from SubjectInfo: marker
/// names as sent when there is one subject, "Subject:Marker" when there are several; it only
/// grows (new names are appended). Not thread-safe.
class FrameAssembler {
public:
    /// Fills `out` from a frame packet: index = frame number (frameId + 1, as the SDK reports
    /// it), timecode, source time = index / rate (or the receive time when the rate is
    /// unknown), receive time as given. Reuses `out`'s storage when its size already matches.
    /// Returns false if `p` is not a frame packet (no FrameInfo).
    bool assemble(const wire::ServerPacket& p, double receive_time_s, MarkerFrame& out);
    const MarkerLayout& layout() const { return layout_; }
    /// Rate from the last StreamInfo, Hz (0 until one arrives).
    double rate_hz() const { return rate_hz_; }
    /// Unlabelled points in the last frame.
    int unlabeled_count() const { return unlabeled_; }
    /// Labelled records whose (subject, marker) ids were not in SubjectInfo (cumulative).
    std::uint64_t unknown_records() const { return unknown_records_; }

private:
    void update_subjects(const wire::ServerPacket& p);
    MarkerLayout layout_;
    double rate_hz_ = 0;
    int unlabeled_ = 0;
    std::uint64_t unknown_records_ = 0;
    std::vector<wire::WireSubject> subjects_;  // last SubjectInfo set seen
    std::unordered_map<std::uint64_t, int> rows_;  // (subjectId << 32 | markerId) → row
};

}  // namespace mofrag::capture
