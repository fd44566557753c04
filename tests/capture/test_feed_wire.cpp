// Wire codec: hand-built byte layouts from the protocol fact sheet, round trips, and hostile
// input (every truncation, NaN, oversized counts) that must fail cleanly.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <vector>

#include "capture/vicon_frames.h"
#include "capture/vicon_wire.h"

namespace mofrag::capture {
namespace {

using Bytes = std::vector<std::uint8_t>;

// Minimal independent little-endian builder (not the codec's Writer).
struct Build {
    Bytes b;
    template <class T>
    Build& put(T v) {
        const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
        b.insert(b.end(), p, p + sizeof v);
        return *this;
    }
    Build& str(const std::string& s) {
        put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
        b.insert(b.end(), s.begin(), s.end());
        return *this;
    }
};

Bytes object(std::uint32_t type, const Bytes& payload) {
    Build o;
    o.put<std::uint32_t>(type).put<std::uint32_t>(static_cast<std::uint32_t>(payload.size()));
    o.b.insert(o.b.end(), payload.begin(), payload.end());
    return o.b;
}

Bytes packet(const std::vector<Bytes>& objects) {
    Bytes body;
    for (const auto& o : objects) body.insert(body.end(), o.begin(), o.end());
    Build p;
    p.put<std::uint32_t>(0x1A2B0001u).put<std::uint32_t>(static_cast<std::uint32_t>(body.size()));
    p.b.insert(p.b.end(), body.begin(), body.end());
    return p.b;
}

Bytes labeled_record(std::uint32_t subject, std::uint32_t marker, double x, double y, double z) {
    Build r;
    r.put(subject).put(marker).put(0.0).put(x).put(y).put(z);
    for (int i = 0; i < 9; ++i) r.put(0.0);
    r.put<std::uint32_t>(7);
    return r.b;
}

// A frame packet laid out by hand from the fact sheet (§3, §5).
Bytes hand_frame() {
    Build si;  // StreamInfo: 120 Hz = 1 125 000 ticks
    si.put<std::int64_t>(1125000);
    Build subj;  // one subject, no segments, two markers, no attachments
    subj.put<std::uint32_t>(3).str("Face").put<std::uint32_t>(0);
    subj.put<std::uint32_t>(2).put<std::uint32_t>(10).str("LipUp").put<std::uint32_t>(11).str("Chin");
    subj.put<std::uint32_t>(0);
    Build fi;
    fi.put<std::uint32_t>(41);
    Build tc;  // 10:20:30:12 sub 1/4, wire standard 1 (NTSC), user bits 0xAB, field 1
    tc.put<std::uint8_t>(10).put<std::uint8_t>(20).put<std::uint8_t>(30).put<std::uint8_t>(12);
    tc.put<std::uint16_t>(1).put<std::uint16_t>(4).put<std::uint32_t>(1).put<std::uint32_t>(0xAB).put<std::uint8_t>(1);
    Build lr;  // only Chin is visible
    lr.put<std::uint32_t>(1);
    auto rec = labeled_record(3, 11, 1.5, -2.25, 300.125);
    lr.b.insert(lr.b.end(), rec.begin(), rec.end());
    Build ur;
    ur.put<std::uint32_t>(0);
    return packet({object(1, si.b), object(2, subj.b), object(5, fi.b), object(23, tc.b), object(4242, {1, 2, 3}),
                   object(6, lr.b), object(7, ur.b)});
}

TEST(FeedWire, DecodesHandBuiltFramePacket) {
    const Bytes p = hand_frame();
    wire::ServerPacket sp;
    const auto st = wire::decode_server_packet(p.data(), p.size(), sp);
    ASSERT_TRUE(st.ok()) << st.message();
    ASSERT_TRUE(sp.frame_period_ticks);
    EXPECT_EQ(*sp.frame_period_ticks, 1125000);
    ASSERT_EQ(sp.subject_count, 1u);
    EXPECT_EQ(sp.subjects[0].name, "Face");
    ASSERT_EQ(sp.subjects[0].markers.size(), 2u);
    EXPECT_EQ(sp.subjects[0].markers[1].name, "Chin");
    EXPECT_EQ(sp.unknown_objects, 1);
    ASSERT_EQ(sp.labeled.size(), 1u);
    EXPECT_EQ(sp.labeled[0].trajectory_id, 7u);

    FrameAssembler a;
    MarkerFrame f;
    ASSERT_TRUE(a.assemble(sp, 5.0, f));
    EXPECT_DOUBLE_EQ(a.rate_hz(), 120.0);
    EXPECT_EQ(f.index, 42);  // frameId + 1, as the SDK's GetFrameNumber
    ASSERT_EQ(a.layout().names(), (std::vector<std::string>{"LipUp", "Chin"}));
    EXPECT_FALSE(f.valid(0));
    ASSERT_TRUE(f.valid(1));
    EXPECT_EQ(f.P(1, 0), 1.5);
    EXPECT_EQ(f.P(1, 1), -2.25);
    EXPECT_EQ(f.P(1, 2), 300.125);
    ASSERT_TRUE(f.timecode);
    EXPECT_EQ(f.timecode->hours, 10);
    EXPECT_EQ(f.timecode->frames, 12);
    EXPECT_EQ(f.timecode->subframe, 1);
    EXPECT_EQ(f.timecode->subframes_per_frame, 4);
    EXPECT_EQ(f.timecode->standard, TimecodeStandard::NTSC);  // wire 1 = NTSC
    EXPECT_EQ(f.timecode->user_bits, 0xABu);
    EXPECT_TRUE(f.timecode->field_flag);
}

TEST(FeedWire, EncoderMatchesHandLayoutSizes) {
    // Record sizes from the fact sheet: labelled 116 bytes, unlabelled 108, timecode 17.
    wire::ServerPacket p;
    p.has_labeled = true;
    p.labeled.resize(3);
    p.has_unlabeled = true;
    p.unlabeled.resize(2);
    p.timecode = wire::WireTimecode{};
    Bytes out;
    wire::encode_server_packet(p, out);
    const std::size_t expect = 8 + (8 + 17) + (8 + 4 + 3 * 116) + (8 + 4 + 2 * 108);
    EXPECT_EQ(out.size(), expect);
    std::uint32_t tag = 0, len = 0;
    std::memcpy(&tag, out.data(), 4);
    std::memcpy(&len, out.data() + 4, 4);
    EXPECT_EQ(tag, 0x1A2B0001u);
    EXPECT_EQ(len, expect - 8);
    // "No timecode" goes out as standard 0xFFFFFFFF (wire order: ..., standard, userBits, field).
    std::uint32_t standard = 0;
    std::memcpy(&standard, out.data() + 8 + 8 + 8, 4);
    EXPECT_EQ(standard, 0xFFFFFFFFu);
}

TEST(FeedWire, ServerPacketRoundTrip) {
    wire::ServerPacket p;
    p.has_object_enums = true;
    p.object_enums = {1, 2, 5, 100004};
    p.has_contents = true;
    p.frame_period_ticks = 1350000;
    p.axis_orientation = 1;
    p.subjects.resize(2);
    p.subject_count = 2;
    p.subjects[0].subject_id = 4;
    p.subjects[0].name = "A";
    p.subjects[0].segments.push_back({0, 1, {1, 2, 3, 4, 5, 6}, "root"});
    p.subjects[0].markers = {{0, "m0"}, {9, "m9"}};
    p.subjects[0].attachments = {{9, 1}};
    p.subjects[1].subject_id = 5;
    p.subjects[1].name = "B";
    p.frame_id = 1234;
    p.hardware_frame = 99;
    p.timecode = wire::WireTimecode{1, 2, 3, 4, 0, 1, 0, 0, 0};
    p.has_latency = true;
    p.latency = {{"Tracker", 0.004}};
    p.has_frame_rates = true;
    p.frame_rates = {{"Camera", 240.0}};
    p.has_labeled = true;
    p.labeled.resize(1);
    p.labeled[0].subject_id = 4;
    p.labeled[0].marker_id = 9;
    p.labeled[0].position[2] = -7.5;
    p.has_unlabeled = true;
    p.unlabeled.resize(1);
    p.unlabeled[0].position[0] = 3;
    p.ping = 77;
    Bytes out;
    wire::encode_server_packet(p, out);
    wire::ServerPacket q;
    ASSERT_TRUE(wire::decode_server_packet(out.data(), out.size(), q).ok());
    EXPECT_EQ(q.object_enums, p.object_enums);
    EXPECT_TRUE(q.has_contents);
    EXPECT_EQ(q.frame_period_ticks, p.frame_period_ticks);
    EXPECT_EQ(q.axis_orientation, p.axis_orientation);
    ASSERT_EQ(q.subject_count, 2u);
    EXPECT_EQ(q.subjects[0].segments[0].name, "root");
    EXPECT_EQ(q.subjects[0].segments[0].bounds[5], 6.f);
    EXPECT_EQ(q.subjects[0].markers[1].marker_id, 9u);
    EXPECT_EQ(q.subjects[0].attachments, p.subjects[0].attachments);
    EXPECT_EQ(q.subjects[1].name, "B");
    EXPECT_EQ(q.frame_id, p.frame_id);
    EXPECT_EQ(q.hardware_frame, p.hardware_frame);
    EXPECT_EQ(q.timecode, p.timecode);
    EXPECT_EQ(q.latency, p.latency);
    EXPECT_EQ(q.frame_rates, p.frame_rates);
    ASSERT_EQ(q.labeled.size(), 1u);
    EXPECT_EQ(q.labeled[0].position[2], -7.5);
    ASSERT_EQ(q.unlabeled.size(), 1u);
    EXPECT_EQ(q.unlabeled[0].position[0], 3);
    EXPECT_EQ(q.ping, p.ping);
}

TEST(FeedWire, DecodesHandBuiltClientRequests) {
    Build enums;
    enums.put<std::uint32_t>(3).put<std::uint32_t>(1).put<std::uint32_t>(5).put<std::uint32_t>(6);
    Build credit;
    credit.put<std::uint32_t>(2);
    Build ping;
    ping.put<std::uint64_t>(0x1122334455667788ull);
    const Bytes p = packet({object(100001, enums.b), object(100002, {0}), object(100002, {0}),
                            object(100008, credit.b), object(42, ping.b), object(100003, {}),
                            object(100007, {0, 0, 0, 0})});
    wire::ClientPacket c;
    ASSERT_TRUE(wire::decode_client_packet(p.data(), p.size(), c).ok());
    EXPECT_EQ(c.object_enums, (std::vector<std::uint32_t>{1, 5, 6}));
    EXPECT_EQ(c.pull_requests, 2);
    EXPECT_EQ(c.streaming, false);
    EXPECT_EQ(c.next_frame_credit, 2u);
    ASSERT_EQ(c.pings.size(), 1u);
    EXPECT_EQ(c.pings[0], 0x1122334455667788ull);
    EXPECT_EQ(c.ignored_objects, 2);

    const Bytes push = packet({object(100002, {1})});
    ASSERT_TRUE(wire::decode_client_packet(push.data(), push.size(), c).ok());
    EXPECT_EQ(c.streaming, true);
    EXPECT_EQ(c.pull_requests, 0);
}

TEST(FeedWire, EveryTruncationFailsCleanly) {
    const Bytes p = hand_frame();
    // Cuts that fall exactly between objects leave a valid, shorter packet: skip those.
    std::set<std::size_t> boundaries;
    for (std::size_t at = 8; at + 8 <= p.size();) {
        boundaries.insert(at);
        std::uint32_t len = 0;
        std::memcpy(&len, p.data() + at + 4, 4);
        at += 8 + len;
    }
    wire::ServerPacket sp;
    for (std::size_t n = 0; n < p.size(); ++n) {
        if (boundaries.count(n)) continue;
        Bytes cut(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(n));
        // Keep the header's length consistent with the cut, so the object walk itself is tested.
        if (n >= 8) {
            const auto len = static_cast<std::uint32_t>(n - 8);
            std::memcpy(cut.data() + 4, &len, 4);
        }
        const auto st = wire::decode_server_packet(cut.data(), cut.size(), sp);
        EXPECT_FALSE(st.ok()) << "prefix of " << n << " bytes decoded";
    }
}

TEST(FeedWire, RejectsHostileValues) {
    wire::ServerPacket sp;
    // A NaN position costs that one sample: the packet decodes with the other records.
    Build lr;
    lr.put<std::uint32_t>(3);
    for (const auto& rec : {labeled_record(1, 1, std::numeric_limits<double>::quiet_NaN(), 0, 0),
                            labeled_record(1, 2, 4, 5, 6), labeled_record(1, 3, 0, 0, -std::numeric_limits<double>::infinity())})
        lr.b.insert(lr.b.end(), rec.begin(), rec.end());
    Bytes p = packet({object(6, lr.b)});
    ASSERT_TRUE(wire::decode_server_packet(p.data(), p.size(), sp).ok());
    ASSERT_EQ(sp.labeled.size(), 1u);
    EXPECT_EQ(sp.labeled[0].marker_id, 2u);
    EXPECT_EQ(sp.labeled[0].position[2], 6.0);
    EXPECT_EQ(sp.nonfinite_samples, 2);
    // Infinite latency.
    Build lat;
    lat.put<std::uint32_t>(1).str("x").put(std::numeric_limits<double>::infinity());
    p = packet({object(26, lat.b)});
    EXPECT_EQ(wire::decode_server_packet(p.data(), p.size(), sp).error, wire::WireError::NonFinite);
    // A count far larger than the bytes behind it.
    Build big;
    big.put<std::uint32_t>(0xFFFFFFFFu);
    p = packet({object(6, big.b)});
    EXPECT_EQ(wire::decode_server_packet(p.data(), p.size(), sp).error, wire::WireError::TooMany);
    // A string longer than its object.
    Build s;
    s.put<std::uint32_t>(1).put<std::uint32_t>(1000).put<std::uint8_t>('a');
    p = packet({object(2, s.b)});
    EXPECT_EQ(wire::decode_server_packet(p.data(), p.size(), sp).error, wire::WireError::Truncated);
    // FrameInfo 0xFFFFFFFF means "no frame".
    Build fi;
    fi.put<std::uint32_t>(0xFFFFFFFFu);
    p = packet({object(5, fi.b)});
    EXPECT_EQ(wire::decode_server_packet(p.data(), p.size(), sp).error, wire::WireError::BadValue);
    // Bad tag; length disagreeing with the buffer.
    p = packet({});
    p[0] ^= 0xFF;
    EXPECT_EQ(wire::decode_server_packet(p.data(), p.size(), sp).error, wire::WireError::BadTag);
    p = packet({object(5, Build{}.put<std::uint32_t>(1).b)});
    p.push_back(0);
    EXPECT_EQ(wire::decode_server_packet(p.data(), p.size(), sp).error, wire::WireError::BadLength);
    // A bool that is neither 0 nor 1 in a request.
    p = packet({object(100002, {7})});
    wire::ClientPacket c;
    EXPECT_EQ(wire::decode_client_packet(p.data(), p.size(), c).error, wire::WireError::BadValue);
    std::uint32_t len = 0;
    Build hdr;
    hdr.put<std::uint32_t>(0x1A2B0001u).put<std::uint32_t>(1u << 30);
    EXPECT_FALSE(wire::packet_length(hdr.b.data(), 1 << 20, &len).ok());
}

TEST(FeedWire, TimecodeStandardsMapBetweenApiAndWire) {
    // API (None 0, PAL 1 … ATSC 6) = wire + 1; "none" is 0xFFFFFFFF on the wire.
    EXPECT_EQ(wire::wire_standard_from_api(0), 0xFFFFFFFFu);
    EXPECT_EQ(wire::wire_standard_from_api(1), 0u);
    EXPECT_EQ(wire::wire_standard_from_api(6), 5u);
    EXPECT_EQ(wire::api_standard_from_wire(0), 1);
    EXPECT_EQ(wire::api_standard_from_wire(5), 6);
    EXPECT_EQ(wire::api_standard_from_wire(6), 0);
    EXPECT_EQ(wire::api_standard_from_wire(0xFFFFFFFFu), 0);
    Timecode tc;
    tc.hours = 1, tc.minutes = 2, tc.seconds = 3, tc.frames = 4;
    tc.standard = TimecodeStandard::PAL;
    EXPECT_EQ(from_wire(to_wire(tc)), tc);
    EXPECT_FALSE(from_wire(wire::WireTimecode{}));
}

}  // namespace
}  // namespace mofrag::capture
