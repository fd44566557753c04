// Live Link Face packets checked by a decoder written here from the packet description
// (docs/puppet-outputs.md), not by the encoder's own code, over real UDP on 127.0.0.1.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "core/error.h"
#include "replay/live_link_csv.h"
#include "stream/play.h"
#include "stream/live_link_packet.h"
#include "stream/udp_out.h"
#include "tests/stream/udp_receiver.h"
#include "tests/support/test_support.h"

using namespace mofrag;
namespace fs = std::filesystem;

namespace {

// What Unreal's Live Link source reads from a version 6 packet.
struct Decoded {
    int version = -1;
    std::string device_id, subject;
    std::int32_t frame = 0;
    float sub_frame = 0;
    std::int32_t rate_num = 0, rate_den = 0;
    int count = 0;
    std::vector<float> values;
    std::size_t bytes_left = 0;
    std::string error;
};

Decoded decode(const std::vector<std::uint8_t>& b) {
    Decoded d;
    std::size_t at = 0;
    auto need = [&](std::size_t n) {
        if (at + n > b.size()) throw std::runtime_error("packet ends at byte " + std::to_string(b.size()));
    };
    auto u8 = [&] {
        need(1);
        return b[at++];
    };
    auto be32 = [&] {
        need(4);
        const std::uint32_t v = (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) |
                                (std::uint32_t{b[at + 2]} << 8) | std::uint32_t{b[at + 3]};
        at += 4;
        return v;
    };
    auto f32 = [&] {
        const std::uint32_t v = be32();
        float f;
        std::memcpy(&f, &v, 4);
        return f;
    };
    auto str = [&] {
        const auto n = static_cast<std::int32_t>(be32());
        if (n < 0) throw std::runtime_error("negative string length");
        need(static_cast<std::size_t>(n));
        std::string s(b.begin() + static_cast<long>(at), b.begin() + static_cast<long>(at) + n);
        at += static_cast<std::size_t>(n);
        return s;
    };
    try {
        d.version = u8();
        d.device_id = str();
        d.subject = str();
        d.frame = static_cast<std::int32_t>(be32());
        d.sub_frame = f32();
        d.rate_num = static_cast<std::int32_t>(be32());
        d.rate_den = static_cast<std::int32_t>(be32());
        d.count = u8();
        for (int i = 0; i < d.count; ++i) d.values.push_back(f32());
        d.bytes_left = b.size() - at;
    } catch (const std::exception& e) {
        d.error = e.what();
    }
    return d;
}

FaceWeights known_frame() {
    FaceWeights w;
    w.frame = 4321;
    for (int i = 0; i < kArkitShapeCount; ++i) w.shapes[static_cast<size_t>(i)] = static_cast<float>(i) / 64.0f;
    w.head_ypr_rad = {0.25, -0.125, 0.0625};
    w.left_eye_ypr_rad = {0.5, 0.375, -0.25};
    w.right_eye_ypr_rad = {-0.5, 0.75, 0.125};
    w.head_translation_mm = {1, 2, 3};  // not carried by Live Link packets
    w.time_s = 150.5 / 60.0;            // frame 150 and half a frame at 60 fps
    return w;
}

}  // namespace

TEST(LiveLinkPacket, ReadBackByAnIndependentDecoderOverUdp) {
    test::UdpReceiver rx;
    stream::LiveLinkIdentity id;
    id.device_id = "0123ABCD-4567-89EF-0123-456789ABCDEF";
    id.subject = "Actor1";
    stream::LiveLinkSender sender({"127.0.0.1", static_cast<std::uint16_t>(rx.port())}, id);
    sender.send(known_frame());
    const auto packet = rx.receive();
    ASSERT_TRUE(packet) << "no datagram arrived on 127.0.0.1:" << rx.port();
    const Decoded d = decode(*packet);
    ASSERT_EQ(d.error, "");
    EXPECT_EQ(d.version, 6);
    EXPECT_EQ(d.device_id, id.device_id);
    EXPECT_EQ(d.subject, "Actor1");
    EXPECT_EQ(d.frame, 150);
    EXPECT_NEAR(d.sub_frame, 0.5f, 1e-4);
    EXPECT_EQ(d.rate_num, 60);
    EXPECT_EQ(d.rate_den, 1);
    ASSERT_EQ(d.count, 61);
    EXPECT_EQ(d.bytes_left, 0u);
    for (int i = 0; i < kArkitShapeCount; ++i) EXPECT_EQ(d.values[static_cast<size_t>(i)], static_cast<float>(i) / 64.0f) << i;
    const float angles[9] = {0.25f, -0.125f, 0.0625f, 0.5f, 0.375f, -0.25f, -0.5f, 0.75f, 0.125f};
    for (int k = 0; k < 9; ++k) EXPECT_EQ(d.values[static_cast<size_t>(52 + k)], angles[k]) << kLiveLinkAngleNames[static_cast<size_t>(k)];
    // A 36-character device id makes the low byte of its length '$' (0x24): what the app sends.
    EXPECT_EQ((*packet)[4], '$');
    EXPECT_EQ(packet->size(), 1u + 4 + 36 + 4 + 6 + 16 + 1 + 61 * 4);
    const auto s = sender.stats();
    EXPECT_EQ(s.frames, 1);
    EXPECT_EQ(s.datagrams, 1);
    EXPECT_EQ(s.errors, 0);
    EXPECT_EQ(s.bytes, static_cast<std::int64_t>(packet->size()));
}

TEST(LiveLinkPacket, NonFiniteValuesGoOutAsZero) {
    FaceWeights w = known_frame();
    w.shapes[17] = std::numeric_limits<float>::quiet_NaN();
    w.head_ypr_rad[1] = std::numeric_limits<double>::infinity();
    stream::LiveLinkIdentity id;
    id.device_id = stream::random_device_id();
    std::vector<std::uint8_t> buf(stream::live_link_packet_size(id));
    ASSERT_EQ(stream::write_live_link_packet(w, id, buf), buf.size());
    const Decoded d = decode(buf);
    ASSERT_EQ(d.error, "");
    EXPECT_EQ(d.values[17], 0.0f);
    EXPECT_EQ(d.values[53], 0.0f);
    EXPECT_EQ(d.values[52], 0.25f);
    EXPECT_EQ(d.device_id.size(), 36u);
    // A buffer one byte short is refused rather than overrun.
    buf.pop_back();
    EXPECT_EQ(stream::write_live_link_packet(w, id, buf), 0u);
}

TEST(LiveLinkPacket, FrameTimesOnTheRateGiveThoseFrameNumbers) {
    // Times read from timecodes are k / rate in floating point, a hair below the frame for
    // some k: each must still be frame k with a sub-frame of (almost) 0, never k − 1 and 0.999.
    stream::LiveLinkIdentity id;
    id.device_id = "d";
    std::vector<std::uint8_t> buf(stream::live_link_packet_size(id));
    FaceWeights w;
    for (int k = 0; k < 2000; ++k) {
        w.time_s = k / 60.0;
        ASSERT_EQ(stream::write_live_link_packet(w, id, buf), buf.size());
        const Decoded d = decode(buf);
        EXPECT_EQ(d.frame, k);
        EXPECT_LT(d.sub_frame, 1e-3) << k;
        if (d.frame != k) break;
    }
}

TEST(LiveLinkPacket, FrameRatesAsLiveLinkFractions) {
    EXPECT_EQ(stream::live_link_rate(60), std::make_pair(60, 1));
    EXPECT_EQ(stream::live_link_rate(29.97), std::make_pair(30000, 1001));
    EXPECT_EQ(stream::live_link_rate(59.94), std::make_pair(60000, 1001));
    EXPECT_EQ(stream::live_link_rate(12.5), std::make_pair(12500, 1000));
}

TEST(Endpoint, HostAndPortOrAOneLineReason) {
    const auto e = stream::parse_endpoint("studio-pc:11111", "--live-link");
    EXPECT_EQ(e.host, "studio-pc");
    EXPECT_EQ(e.port, 11111);
    const auto v6 = stream::parse_endpoint("[::1]:9000", "--osc");
    EXPECT_EQ(v6.host, "::1");
    EXPECT_EQ(v6.port, 9000);
    for (const char* bad : {"localhost", ":9000", "localhost:0", "localhost:65536", "localhost:90x", "localhost:"}) {
        try {
            stream::parse_endpoint(bad, "--osc");
            ADD_FAILURE() << bad << " was accepted";
        } catch (const UsageError& err) {
            EXPECT_EQ(std::string(err.what()).rfind("--osc: ", 0), 0u) << err.what();
        }
    }
    EXPECT_THROW(stream::LiveLinkSender({"no-such-host.invalid", 11111}, {.device_id = "d"}), Error);
}

namespace {

std::string mofrag_stream(const std::string& args) { return test::mofrag_binary().string() + " stream " + args; }

fs::path weights_csv(int frames, double rate_hz) {
    std::vector<FaceWeights> w(static_cast<size_t>(frames));
    for (int i = 0; i < frames; ++i) {
        w[static_cast<size_t>(i)].time_s = i / rate_hz;
        w[static_cast<size_t>(i)].shapes[17] = static_cast<float>(i) / static_cast<float>(frames);  // JawOpen
    }
    const fs::path p = test::temp_dir("stream") / "w.csv";
    replay::write_live_link_csv(p, w, rate_hz);
    return p;
}

}  // namespace

TEST(StreamCommand, PlaysEveryFrameInOrderToLiveLink) {
    test::UdpReceiver rx;
    const fs::path csv = weights_csv(12, 100);
    const auto r = test::run_command(mofrag_stream(csv.string() + " --rate 100 --subject Face1 --live-link 127.0.0.1:" + std::to_string(rx.port())));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("12 frames"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("12 datagrams"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("0 send errors"), std::string::npos) << r.out;
    for (int i = 0; i < 12; ++i) {
        const auto p = rx.receive(2000);
        ASSERT_TRUE(p) << "datagram " << i << " missing";
        const Decoded d = decode(*p);
        ASSERT_EQ(d.error, "");
        EXPECT_EQ(d.subject, "Face1");
        EXPECT_EQ(d.frame, i);
        EXPECT_EQ(d.rate_num, 100);
        EXPECT_NEAR(d.values[17], i / 12.0, 1e-6);
    }
    EXPECT_FALSE(rx.receive(200)) << "more datagrams than frames";
}

// --json prints one object through the project's JSON writer: a file name that is not UTF-8
// (a Latin-1 'é') comes out as U+FFFD instead of failing the command after the play.
TEST(StreamCommand, JsonSummaryWithANameThatIsNotUtf8) {
    test::UdpReceiver rx;
    const fs::path good = weights_csv(5, 100);
    const fs::path latin1 = good.parent_path() / "caf\xe9.csv";
    fs::copy_file(good, latin1);
    const auto r = test::run_command(mofrag_stream("'" + latin1.string() + "' --rate 100 --json --live-link 127.0.0.1:" +
                                                   std::to_string(rx.port())));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["frames"], 5);
    EXPECT_EQ(j["csv"], (good.parent_path() / "caf\xef\xbf\xbd.csv").string());
    ASSERT_EQ(j["outputs"].size(), 1u);
    EXPECT_EQ(j["outputs"][0]["datagrams"], 5);
    EXPECT_EQ(j["outputs"][0]["errors"], 0);
    EXPECT_TRUE(j["latency_ms"].contains("p99"));
}

TEST(StreamCommand, BadPortAndUnknownHostAreOneLineErrors) {
    const fs::path csv = weights_csv(2, 60);
    auto r = test::run_command(mofrag_stream(csv.string() + " --live-link 127.0.0.1:70000"));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(r.err, "mofrag: --live-link: port '70000' is not a number from 1 to 65535\n");
    r = test::run_command(mofrag_stream(csv.string() + " --osc 127.0.0.1"));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(r.err, "mofrag: --osc: '127.0.0.1' is not HOST:PORT\n");
    r = test::run_command(mofrag_stream(csv.string() + " --osc no-such-host.invalid:9000"));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(r.err.rfind("mofrag: --osc: unknown host 'no-such-host.invalid'", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    r = test::run_command(mofrag_stream(csv.string()));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(r.err, "mofrag: give --live-link HOST:PORT, --osc HOST:PORT or both\n");
}

TEST(PlayWeights, LoopKeepsFrameTimesRisingUntilStopped) {
    test::UdpReceiver rx;
    stream::LiveLinkIdentity id;
    id.device_id = "dev";
    id.rate_numerator = 200;
    stream::LiveLinkSender sender({"127.0.0.1", static_cast<std::uint16_t>(rx.port())}, id);
    std::vector<FaceWeights> frames(4);
    for (int i = 0; i < 4; ++i) frames[static_cast<size_t>(i)].time_s = 10 + i / 200.0;  // a take that starts at 10 s
    stream::FaceOutput* outputs[] = {&sender};
    stream::PlayOptions options;
    options.loop = true;
    const auto s = stream::play_weights(frames, options, outputs, [&] { return sender.stats().frames >= 10; });
    EXPECT_TRUE(s.stopped);
    EXPECT_EQ(s.frames, 10);
    EXPECT_EQ(s.passes, 3);
    EXPECT_EQ(s.latency.frames, 10);
    for (int i = 0; i < 10; ++i) {
        const auto p = rx.receive(2000);
        ASSERT_TRUE(p);
        EXPECT_EQ(decode(*p).frame, 2000 + i) << i;  // 10 s at 200 fps, then one frame after another
    }
}
