#pragma once
// Vicon DataStream (CGStream) wire codec: packets of typed objects, little-endian, no padding.
// A packet is `UInt32 0x1A2B0001, UInt32 L, L bytes of objects`; an object is
// `UInt32 type, UInt32 len, len bytes`. Decoding is bounds-checked against the object's own
// end (stricter than the SDK), never throws, and rejects non-finite floating-point values (a
// marker sample with one is left out and counted; anywhere else it fails the packet).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace mofrag::capture::wire {

/// Tag that starts every packet (both directions).
inline constexpr std::uint32_t kPacketTag = 0x1A2B0001u;
/// Bytes of a packet header (tag + length) and of an object header (type + length).
inline constexpr std::size_t kHeaderBytes = 8;
/// Frame id value the SDK treats as "no frame"; never sent.
inline constexpr std::uint32_t kNoFrame = 0xFFFFFFFFu;
/// Timecode standard on the wire meaning "no timecode".
inline constexpr std::uint32_t kNoTimecodeStandard = 0xFFFFFFFFu;
/// The SDK's tick rate for StreamInfo frame periods, Hz.
inline constexpr double kTicksPerSecond = 135'000'000.0;

/// Object type numbers used by mofrag (a subset of the SDK's list).
namespace type {
inline constexpr std::uint32_t StreamInfo = 1;
inline constexpr std::uint32_t SubjectInfo = 2;
inline constexpr std::uint32_t FrameInfo = 5;
inline constexpr std::uint32_t LabeledRecons = 6;
inline constexpr std::uint32_t UnlabeledRecons = 7;
inline constexpr std::uint32_t Timecode = 23;
inline constexpr std::uint32_t LatencyInfo = 26;
inline constexpr std::uint32_t SubjectHealth = 29;
inline constexpr std::uint32_t ApexHaptics = 35;
inline constexpr std::uint32_t HardwareFrameInfo = 36;
inline constexpr std::uint32_t ApplicationInfo = 37;
inline constexpr std::uint32_t FrameRateInfo = 39;
inline constexpr std::uint32_t ObjectQuality = 40;
inline constexpr std::uint32_t Ping = 42;
inline constexpr std::uint32_t ObjectEnums = 100001;
inline constexpr std::uint32_t RequestFrame = 100002;
inline constexpr std::uint32_t KeepAlive = 100003;
inline constexpr std::uint32_t Contents = 100004;
inline constexpr std::uint32_t StartMulticastSender = 100005;
inline constexpr std::uint32_t StopMulticastSender = 100006;
inline constexpr std::uint32_t Filter = 100007;
inline constexpr std::uint32_t RequestNextFrame = 100008;
}  // namespace type

/// Why a packet could not be decoded.
enum class WireError : std::uint8_t {
    None = 0,
    Truncated,    ///< a field or object runs past the end of its object or packet
    BadTag,       ///< packet tag is not 0x1A2B0001
    BadLength,    ///< packet length disagrees with the bytes given, or exceeds the limit
    TooMany,      ///< an element count cannot fit in the bytes that remain
    NonFinite,    ///< a NaN or infinite floating-point value
    BadValue,     ///< a field out of its legal range (bool not 0/1, frame id 0xFFFFFFFF, …)
};

/// Short lower-case name of an error ("truncated", "bad tag", …).
const char* error_name(WireError e);

/// Result of decoding: `ok()` or an error with the byte offset (from the packet start) where
/// it was found. A tiny stand-in for std::expected<void, …>.
struct Status {
    WireError error = WireError::None;
    std::size_t offset = 0;
    bool ok() const { return error == WireError::None; }
    /// "truncated at byte 132" style message.
    std::string message() const;
};

/// Timecode exactly as on the wire (wire standard numbering: 0 PAL … 5 ATSC, else none).
struct WireTimecode {
    std::uint8_t hours = 0, minutes = 0, seconds = 0, frames = 0;
    std::uint16_t subframe = 0, subframes_per_frame = 0;
    std::uint32_t standard = kNoTimecodeStandard;
    std::uint32_t user_bits = 0;
    std::uint8_t field_flag = 0;
    bool operator==(const WireTimecode&) const = default;
};

/// Segment of a subject (bounds: 6 floats as on the wire).
struct WireSegment {
    std::uint32_t parent_id = 0, segment_id = 0;
    float bounds[6] = {0, 0, 0, 0, 0, 0};
    std::string name;
};

/// Marker of a subject: id (server's choice, unique within the subject) and exact name.
struct WireMarker {
    std::uint32_t marker_id = 0;
    std::string name;
};

/// One SubjectInfo object.
struct WireSubject {
    std::uint32_t subject_id = 0;
    std::string name;
    std::vector<WireSegment> segments;
    std::vector<WireMarker> markers;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> attachments;  ///< (markerId, segmentId)
};

/// One labelled reconstruction (116 bytes on the wire). Position in mm.
struct LabeledRecon {
    std::uint32_t subject_id = 0, marker_id = 0;
    double radius = 0;
    double position[3] = {0, 0, 0};
    double covariance[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    std::uint32_t trajectory_id = 0;
};

/// One unlabelled reconstruction (108 bytes on the wire). Position in mm.
struct UnlabeledRecon {
    double radius = 0;
    double position[3] = {0, 0, 0};
    double covariance[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    std::uint32_t trajectory_id = 0;
};

/// Every object mofrag reads or writes in a server→client packet. Decoding reuses the
/// vectors' and strings' capacity, so a steady stream decodes without allocating.
struct ServerPacket {
    bool has_object_enums = false;
    std::vector<std::uint32_t> object_enums;              ///< set, ascending
    bool has_contents = false;
    std::optional<std::int64_t> frame_period_ticks;       ///< StreamInfo, 135 MHz ticks
    std::size_t subject_count = 0;                         ///< SubjectInfo objects in `subjects`
    std::vector<WireSubject> subjects;                     ///< first subject_count are valid
    std::optional<std::uint32_t> frame_id;                 ///< FrameInfo
    std::optional<WireTimecode> timecode;
    bool has_labeled = false;
    std::vector<LabeledRecon> labeled;
    bool has_unlabeled = false;
    std::vector<UnlabeledRecon> unlabeled;
    bool has_latency = false;
    std::vector<std::pair<std::string, double>> latency;  ///< name, seconds
    std::optional<std::uint8_t> axis_orientation;          ///< ApplicationInfo: 0 Z-up, 1 Y-up
    bool has_frame_rates = false;
    std::vector<std::pair<std::string, double>> frame_rates;  ///< FrameRateInfo map
    std::optional<std::uint32_t> hardware_frame;
    std::optional<std::uint64_t> ping;
    int unknown_objects = 0;                               ///< skipped by their length
    /// Labelled / unlabelled records left out of `labeled` / `unlabeled` for a NaN or infinite
    /// position, radius or covariance: that one sample is lost (occluded), not the packet.
    int nonfinite_samples = 0;

    /// Forgets every object (keeps capacity).
    void clear();
    /// True if the packet carries a frame (any dynamic object the SDK would turn into a frame).
    bool is_frame() const { return frame_id.has_value() || has_labeled || timecode.has_value(); }
};

/// Every object a client sends to a server, as far as a marker server cares.
struct ClientPacket {
    bool has_object_enums = false;
    std::vector<std::uint32_t> object_enums;
    int pull_requests = 0;                  ///< RequestFrame with streaming = 0
    std::optional<bool> streaming;          ///< last RequestFrame's flag in this packet
    std::uint64_t next_frame_credit = 0;    ///< sum of RequestNextFrame counts
    std::vector<std::uint64_t> pings;       ///< ids to echo, in order
    int ignored_objects = 0;                ///< Filter, KeepAlive, multicast, haptics, unknown
    void clear();
};

/// Length L of a packet from its 8-byte header, or an error (bad tag, L > max_len).
Status packet_length(const std::uint8_t* header8, std::uint32_t max_len, std::uint32_t* len);

/// Decodes one whole server→client packet (header included, exactly `size` bytes) into `out`.
Status decode_server_packet(const std::uint8_t* data, std::size_t size, ServerPacket& out) noexcept;
/// Decodes one whole client→server packet (header included) into `out`.
Status decode_client_packet(const std::uint8_t* data, std::size_t size, ClientPacket& out) noexcept;

/// Appends little-endian primitives and nested packet/object headers to a byte buffer.
class Writer {
public:
    explicit Writer(std::vector<std::uint8_t>& out) : out_(out) {}
    void u8(std::uint8_t v) { out_.push_back(v); }
    void u16(std::uint16_t v) { raw(&v, 2); }
    void u32(std::uint32_t v) { raw(&v, 4); }
    void i64(std::int64_t v) { raw(&v, 8); }
    void u64(std::uint64_t v) { raw(&v, 8); }
    void f32(float v) { raw(&v, 4); }
    void f64(double v) { raw(&v, 8); }
    void str(std::string_view s);
    /// Starts a packet; returns the position to pass to end().
    std::size_t begin_packet();
    /// Starts an object of `type`; returns the position to pass to end().
    std::size_t begin_object(std::uint32_t type);
    /// Patches the length of the packet/object started at `pos`.
    void end(std::size_t pos);

private:
    void raw(const void* p, std::size_t n);
    std::vector<std::uint8_t>& out_;
};

/// Appends a ServerPacket as one packet (objects in a fixed order; only present ones).
void encode_server_packet(const ServerPacket& p, std::vector<std::uint8_t>& out);
/// Appends a ClientPacket as one packet: ObjectEnums, then `pull_requests` RequestFrame(0),
/// RequestFrame(streaming) if set, RequestNextFrame(credit) if > 0, pings.
void encode_client_packet(const ClientPacket& p, std::vector<std::uint8_t>& out);

/// Wire timecode standard (0 PAL … 5 ATSC, 0xFFFFFFFF none) for an SMPTE standard given by
/// mofrag's TimecodeStandard numbering (None 0, PAL 1, … ATSC 6), and back (unknown → 0).
std::uint32_t wire_standard_from_api(int api_standard);
int api_standard_from_wire(std::uint32_t wire_standard);

}  // namespace mofrag::capture::wire
