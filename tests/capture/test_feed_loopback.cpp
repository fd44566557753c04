// Server ↔ client over real TCP sockets on 127.0.0.1 (ephemeral ports): every stream mode,
// positions, occlusion, frame numbers, timecode, drops → gaps, session logs, hostile peers.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <set>
#include <thread>

#include "capture/recorder.h"
#include "capture/session_log.h"
#include "capture/vicon_client.h"
#include "capture/vicon_frames.h"
#include "capture/vicon_server.h"
#include "replay/c3d.h"
#include "tests/support/test_support.h"

namespace mofrag::capture {
namespace {

// A generated take: marker i moves on its own circle, occluded on a known pattern, plus one
// unlabelled point ("*9"). Ground truth is the closed form below.
double truth(int i, std::int64_t k, int axis) {
    const double t = static_cast<double>(k) * 0.01;
    switch (axis) {
        case 0: return 100.0 * i + 20.0 * std::cos(t + i);
        case 1: return -50.0 + 15.0 * std::sin(2 * t + i);
        default: return 1000.0 + 0.125 * static_cast<double>(k) + i;
    }
}
bool occluded(int i, std::int64_t k) { return (k + 3 * i) % 11 == 0 || (i == 2 && k >= 40 && k < 60); }

constexpr int kLabelled = 6;

Take generated_take(std::int64_t frames, double rate = 25) {
    std::vector<std::string> names;
    for (int i = 0; i < kLabelled; ++i) names.push_back(std::string("M").append(std::to_string(i)));
    names.push_back("*9");
    Take t;
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = rate;
    t.first_frame = 1;
    Timecode tc;
    tc.hours = 1, tc.minutes = 2, tc.seconds = 3, tc.frames = 4;
    tc.standard = TimecodeStandard::PAL;
    t.start_timecode = tc;
    for (std::int64_t k = 0; k < frames; ++k) {
        MarkerFrame f(t.marker_count());
        f.index = k + 1;
        for (int i = 0; i < t.marker_count(); ++i)
            if (!occluded(i, k)) f.set(i, Eigen::Vector3d(truth(i, k, 0), truth(i, k, 1), truth(i, k, 2)));
        t.frames.push_back(f);
    }
    return t;
}

// PAL timecode of take frame k at 25 Hz from 01:02:03:04: one timecode frame per capture frame.
Timecode expected_timecode(std::int64_t k) {
    const std::int64_t total = ((1 * 60 + 2) * 60 + 3) * 25 + 4 + k;
    Timecode tc;
    tc.frames = static_cast<int>(total % 25);
    tc.seconds = static_cast<int>(total / 25 % 60);
    tc.minutes = static_cast<int>(total / 25 / 60 % 60);
    tc.hours = static_cast<int>(total / 25 / 3600);
    tc.standard = TimecodeStandard::PAL;
    return tc;
}

ClientOptions client_options(int port, StreamMode mode) {
    ClientOptions o;
    o.host = "127.0.0.1";
    o.port = port;
    o.mode = mode;
    o.next_timeout_s = 2.0;
    o.log = [](const std::string&) {};
    return o;
}

ServerOptions server_options() {
    ServerOptions o;
    o.port = 0;
    o.log = [](const std::string&) {};
    return o;
}

// Collects frames until `count` were received or the source ends.
std::vector<MarkerFrame> collect(ViconClient& c, std::size_t count, MarkerLayout* layout = nullptr) {
    std::vector<MarkerFrame> out;
    while (out.size() < count) {
        auto f = c.next();
        if (!f) break;  // nothing for next_timeout_s: the source has ended
        out.push_back(std::move(*f));
    }
    if (layout) *layout = c.layout();
    return out;
}

class FeedModes : public ::testing::TestWithParam<StreamMode> {};

TEST_P(FeedModes, ReceivesTheTakeExactly) {
    const std::int64_t frames = 240;
    ServerOptions so = server_options();
    // The take says 25 Hz (timecode counts at that rate); it is served at 400 Hz to stay fast
    // and announced at its own rate.
    ViconServer server(take_script(generated_take(frames), "Face", 400), so);
    ClientOptions co = client_options(0, GetParam());
    server.start();
    co.port = server.port();
    ViconClient client(co);
    client.start();
    MarkerLayout layout;
    auto got = collect(client, static_cast<std::size_t>(frames), &layout);
    client.stop();
    server.stop();

    ASSERT_GT(got.size(), 100u);
    ASSERT_EQ(layout.size(), kLabelled);  // "*9" goes to the unlabelled set
    for (int i = 0; i < kLabelled; ++i) EXPECT_EQ(layout[i].name, std::string("M").append(std::to_string(i)));
    EXPECT_NEAR(client.rate_hz(), 25.0, 1e-6);  // the take's own rate, whatever the pace
    const auto s = client.stats();
    EXPECT_EQ(s.duplicates, 0u);
    EXPECT_EQ(s.out_of_order, 0u);
    // Push delivers every frame in order; a pull gets the newest frame, so on a busy machine
    // it may skip some (never repeat or reorder them).
    std::uint64_t skipped = 0;
    for (std::size_t j = 1; j < got.size(); ++j) {
        ASSERT_GT(got[j].index, got[j - 1].index) << "at " << j;
        skipped += static_cast<std::uint64_t>(got[j].index - got[j - 1].index - 1);
    }
    if (GetParam() == StreamMode::ServerPush) {
        // Every frame the server pushed reached the client; the only ones missing are those a
        // consumer slower than the 400 Hz feed let the client's queue drop, and each is counted.
        EXPECT_EQ(s.dropped, 0u);
        EXPECT_LE(skipped, s.queue_overflows);
    }
    for (const auto& f : got) {
        const std::int64_t k = f.index - 1;  // C3D frame numbers start at 1
        ASSERT_GE(k, 0);
        ASSERT_LT(k, frames);
        ASSERT_EQ(f.size(), kLabelled);
        for (int i = 0; i < kLabelled; ++i) {
            ASSERT_EQ(f.valid(i), !occluded(i, k)) << "marker " << i << " frame " << k;
            if (!f.valid(i)) continue;
            for (int a = 0; a < 3; ++a) ASSERT_NEAR(f.P(i, a), truth(i, k, a), 1e-9);
        }
        ASSERT_TRUE(f.timecode);
        EXPECT_EQ(*f.timecode, expected_timecode(k)) << f.timecode->to_string();
    }
    EXPECT_EQ(got.back().index, frames);  // through to the take's last frame
}

INSTANTIATE_TEST_SUITE_P(AllModes, FeedModes,
                         ::testing::Values(StreamMode::ServerPush, StreamMode::ClientPull,
                                           StreamMode::ClientPullPreFetch),
                         [](const auto& info) { return std::string(mode_name(info.param)); });

TEST(FeedLoopback, RealFacialTakeInEveryMode) {
    MOFRAG_SHARED_DATA_OR_SKIP(path, "c3d/sample_29__Facial-Sing.c3d");
    const Take take = replay::read_c3d(path);
    ASSERT_GT(take.frame_count(), 10);
    ASSERT_NEAR(take.rate_hz, 100.0, 1e-9);
    const std::int64_t n = std::min<std::int64_t>(take.frame_count(), 300);
    Take part = take;
    part.frames.resize(static_cast<std::size_t>(n));
    for (StreamMode mode : {StreamMode::ServerPush, StreamMode::ClientPull, StreamMode::ClientPullPreFetch}) {
        ViconServer server(take_script(part, "Singer", 500), server_options());
        server.start();
        ViconClient client(client_options(server.port(), mode));
        client.start();
        MarkerLayout layout;
        auto got = collect(client, static_cast<std::size_t>(n), &layout);
        client.stop();
        server.stop();
        ASSERT_GT(got.size(), static_cast<std::size_t>(n / 2)) << mode_name(mode);
        // Labelled markers of the file, by name.
        std::vector<int> rows;
        for (int i = 0; i < layout.size(); ++i) {
            auto r = take.layout.index_of(layout[i].name);
            ASSERT_TRUE(r) << layout[i].name;
            rows.push_back(*r);
        }
        int labelled = 0;
        for (int i = 0; i < take.marker_count(); ++i) labelled += is_unlabeled_name(take.layout[i].name) ? 0 : 1;
        EXPECT_EQ(layout.size(), labelled);
        for (std::size_t j = 0; j < got.size(); ++j) {
            const auto& f = got[j];
            if (j > 0) {
                // Consecutive when pushed; a pull may skip frames on a busy machine.
                if (mode == StreamMode::ServerPush) {
                    ASSERT_EQ(f.index, got[j - 1].index + 1) << mode_name(mode);
                } else {
                    ASSERT_GT(f.index, got[j - 1].index) << mode_name(mode);
                }
            }
            const std::int64_t k = f.index - take.first_frame;
            ASSERT_GE(k, 0);
            ASSERT_LT(k, n);
            const MarkerFrame& src = take.frames[static_cast<std::size_t>(k)];
            for (int i = 0; i < layout.size(); ++i) {
                ASSERT_EQ(f.valid(i), src.valid(rows[static_cast<std::size_t>(i)])) << layout[i].name << " @" << k;
                if (!f.valid(i)) continue;
                for (int a = 0; a < 3; ++a)
                    ASSERT_NEAR(f.P(i, a), src.P(rows[static_cast<std::size_t>(i)], a),
                                1e-6 * std::max(1.0, std::abs(src.P(rows[static_cast<std::size_t>(i)], a))));
            }
        }
    }
}

TEST(FeedLoopback, DropsAreCountedAndRecordedAsGaps) {
    const std::int64_t frames = 1000;
    ServerOptions so = server_options();
    so.drop_probability = 0.1;
    so.seed = 12345;
    so.queue_frames = 100000;  // a starved machine must not turn queue overflows into "drops"
    std::mutex m;
    std::set<std::int64_t> sent_ticks;
    so.on_frame = [&](std::int64_t n, double, double) {
        std::lock_guard lock(m);
        sent_ticks.insert(n);
    };
    ViconServer server(take_script(generated_take(frames), "Face", 1000), so);
    server.start();
    ViconClient client(client_options(server.port(), StreamMode::ServerPush));
    client.start();
    const auto dir = test::temp_dir("feeddrop");
    Recorder rec(dir / "drop.c3d");
    std::vector<MarkerFrame> got;
    while (true) {
        auto f = client.next();
        if (!f) break;  // the server ran out of frames
        rec.append(*f, client.layout(), client.rate_hz());
        got.push_back(std::move(*f));
    }
    rec.close();
    client.stop();
    server.stop();
    ASSERT_GT(got.size(), 500u);
    const auto s = client.stats();
    const auto span = static_cast<double>(got.back().index - got.front().index + 1);
    const double drop_rate = static_cast<double>(s.dropped) / span;
    EXPECT_GT(drop_rate, 0.05);
    EXPECT_LT(drop_rate, 0.15);
    EXPECT_EQ(s.duplicates, 0u);
    // The file has one frame per frame number from the first to the last received.
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take back = replay::read_c3d(dir / "drop.c3d", ro);
    ASSERT_EQ(back.frame_count(), static_cast<std::int64_t>(span));
    EXPECT_EQ(back.first_frame, got.front().index);
    EXPECT_EQ(rec.stats().gap_frames, static_cast<std::int64_t>(s.dropped));
    std::int64_t gaps = 0;
    for (std::int64_t j = 0; j < back.frame_count(); ++j) {
        const std::int64_t tick = got.front().index - 1 + j;  // frame number → server tick
        const MarkerFrame& f = back.frames[static_cast<std::size_t>(j)];
        const bool was_sent = sent_ticks.count(tick) > 0;
        if (!was_sent) {
            ++gaps;
            EXPECT_EQ(f.valid_count(), 0) << "dropped tick " << tick << " must be an occluded gap";
            continue;
        }
        const std::int64_t k = tick % frames;
        for (int i = 0; i < kLabelled; ++i) {
            const int r = *back.layout.index_of(std::string("M").append(std::to_string(i)));
            ASSERT_EQ(f.valid(r), !occluded(i, k));
            if (f.valid(r)) {
                EXPECT_NEAR(f.P(r, 0), truth(i, k, 0), 1e-3);  // C3D stores float
            }
        }
    }
    EXPECT_EQ(gaps, static_cast<std::int64_t>(s.dropped));
}

TEST(FeedLoopback, ManyClientsAndAStalledOne) {
    ServerOptions so = server_options();
    so.queue_frames = 64;
    ViconServer server(take_script(generated_take(300), "Face", 400), so);
    server.start();
    // A client that asks for a push stream and never reads.
    const int stall = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(server.port()));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    ASSERT_EQ(::connect(stall, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    const std::uint8_t push[] = {0x01, 0x00, 0x2B, 0x1A, 9, 0, 0, 0, 0x12, 0x86, 0x01, 0x00, 1, 0, 0, 0, 1};
    ASSERT_EQ(::send(stall, push, sizeof push, 0), static_cast<ssize_t>(sizeof push));
    std::vector<std::unique_ptr<ViconClient>> clients;
    const StreamMode modes[] = {StreamMode::ServerPush, StreamMode::ClientPull, StreamMode::ClientPullPreFetch};
    for (int i = 0; i < 6; ++i) {
        clients.push_back(std::make_unique<ViconClient>(client_options(server.port(), modes[i % 3])));
        clients.back()->start();
    }
    std::vector<std::vector<MarkerFrame>> got(clients.size());
    std::vector<std::thread> readers;
    for (std::size_t i = 0; i < clients.size(); ++i)
        readers.emplace_back([&, i] { got[i] = collect(*clients[i], 300); });
    for (auto& t : readers) t.join();
    for (std::size_t i = 0; i < clients.size(); ++i) {
        EXPECT_GT(got[i].size(), 150u) << "client " << i;
        for (std::size_t j = 1; j < got[i].size(); ++j) ASSERT_EQ(got[i][j].index, got[i][j - 1].index + 1);
    }
    ::close(stall);
    for (auto& c : clients) c->stop();
    EXPECT_GE(server.stats().clients_accepted, 7u);
    server.stop();
}

TEST(FeedLoopback, MalformedRequestDropsOnlyThatConnection) {
    std::vector<std::string> lines;
    std::mutex m;
    ServerOptions so = server_options();
    so.loop = true;
    so.log = [&](const std::string& l) {
        std::lock_guard lock(m);
        lines.push_back(l);
    };
    ViconServer server(take_script(generated_take(50), "Face", 500), so);
    server.start();
    auto hostile = [&](const std::vector<std::uint8_t>& bytes) {
        const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<std::uint16_t>(server.port()));
        inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
        EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
        ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
        // The server closes: read until EOF (ObjectEnums first, then nothing).
        char buf[4096];
        timeval tv{3, 0};
        ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        while (::recv(fd, buf, sizeof buf, 0) > 0) {
        }
        ::close(fd);
    };
    hostile({'G', 'E', 'T', ' ', '/', ' ', 'H', 'T', 'T', 'P'});                        // wrong tag
    hostile({0x01, 0x00, 0x2B, 0x1A, 0xFF, 0xFF, 0xFF, 0x7F});                           // huge length
    hostile({0x01, 0x00, 0x2B, 0x1A, 12, 0, 0, 0, 0x12, 0x86, 0x01, 0x00, 200, 0, 0, 0,  // object past end
             1, 2, 3, 4});
    // A well-behaved client is unaffected.
    ViconClient client(client_options(server.port(), StreamMode::ServerPush));
    client.start();
    auto got = collect(client, 50);
    client.stop();
    EXPECT_EQ(got.size(), 50u);
    const auto s = server.stats();
    server.stop();
    EXPECT_EQ(s.malformed_requests, 3u);
    std::lock_guard lock(m);
    int logged = 0;
    for (const auto& l : lines) logged += l.find("malformed") != std::string::npos ? 1 : 0;
    EXPECT_EQ(logged, 3);
}

TEST(FeedLoopback, ReconnectsAfterForcedDisconnectAndMarksTheGap) {
    ServerOptions so = server_options();
    so.loop = true;
    so.disconnect_every_s = 0.3;
    ViconServer server(take_script(generated_take(100), "Face", 500), so);
    server.start();
    ClientOptions co = client_options(server.port(), StreamMode::ServerPush);
    co.backoff_initial_s = 0.02;
    ViconClient client(co);
    client.start();
    std::vector<MarkerFrame> got;
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(1000)) {
        auto f = client.next();
        if (f) got.push_back(std::move(*f));
    }
    client.stop();
    server.stop();
    const auto s = client.stats();
    EXPECT_GE(s.connects, 2u);
    EXPECT_EQ(s.duplicates, 0u);
    EXPECT_EQ(s.out_of_order, 0u);
    bool reconnect_gap = false;
    for (const auto& g : client.gaps()) reconnect_gap |= g.reconnect;
    EXPECT_TRUE(reconnect_gap || s.gaps == 0);  // a gap across a reconnect is flagged as such
    for (std::size_t j = 1; j < got.size(); ++j) ASSERT_GT(got[j].index, got[j - 1].index);
}

TEST(FeedLoopback, SessionLogReplaysTheSameFrames) {
    const auto dir = test::temp_dir("feedlog");
    // Queues that cannot overflow: the test compares every frame, even on a starved machine.
    ServerOptions roomy = server_options();
    roomy.queue_frames = 100000;
    ViconServer server(take_script(generated_take(120), "Face", 500), roomy);
    server.start();
    std::vector<MarkerFrame> live;
    {
        SessionLogWriter log(dir / "s.mfl", "127.0.0.1:" + std::to_string(server.port()));
        ClientOptions co = client_options(server.port(), StreamMode::ServerPush);
        co.session_log = &log;
        co.ping_every_s = 0;
        ViconClient client(co);
        client.start();
        live = collect(client, 120);
        client.stop();
    }
    server.stop();
    ASSERT_GT(live.size(), 50u);
    const SessionLog log = read_session_log(dir / "s.mfl");
    EXPECT_FALSE(log.truncated);
    ASSERT_GE(log.records.size(), live.size() + 1);
    EXPECT_EQ(log.records.front().kind, LogRecordKind::Connected);
    // Decoding the logged packets gives the live frames, with the same receive times.
    FrameAssembler a;
    wire::ServerPacket p;
    MarkerFrame f;
    std::size_t j = 0;
    for (const auto& r : log.records) {
        if (r.kind != LogRecordKind::Packet) continue;
        ASSERT_TRUE(wire::decode_server_packet(r.bytes.data(), r.bytes.size(), p).ok());
        if (!a.assemble(p, r.time_s, f)) continue;
        ASSERT_LT(j, live.size());
        EXPECT_EQ(f.index, live[j].index);
        EXPECT_EQ(f.receive_time_s, live[j].receive_time_s);
        EXPECT_EQ(f.state, live[j].state);
        ++j;
    }
    EXPECT_EQ(j, live.size());

    // A cut-short log (killed writer) reads leniently up to the last whole record.
    const auto size = std::filesystem::file_size(dir / "s.mfl");
    std::filesystem::resize_file(dir / "s.mfl", size - 5);
    const SessionLog cut = read_session_log(dir / "s.mfl");
    EXPECT_TRUE(cut.truncated);
    EXPECT_EQ(cut.records.size(), log.records.size() - 1);

    // Re-serving the logged packets gives the same frame numbers again.
    std::vector<TimedPacket> packets;
    for (const auto& r : log.records) {
        if (r.kind != LogRecordKind::Packet) continue;
        wire::decode_server_packet(r.bytes.data(), r.bytes.size(), p);
        if (p.frame_id) {
            packets.push_back({r.time_s, r.bytes});
        }
    }
    ViconServer again(packet_script(packets), roomy);
    again.start();
    ViconClient c2(client_options(again.port(), StreamMode::ServerPush));
    c2.start();
    auto replayed = collect(c2, live.size());
    c2.stop();
    again.stop();
    ASSERT_FALSE(replayed.empty());
    const std::int64_t offset = replayed.front().index - live.front().index;
    EXPECT_GE(offset, 0);
    for (std::size_t i = 0; i < replayed.size(); ++i) {
        const std::size_t li = i + static_cast<std::size_t>(offset);
        if (li >= live.size()) break;
        EXPECT_EQ(replayed[i].index, live[li].index);
        EXPECT_EQ(replayed[i].P, live[li].P);
    }
}

}  // namespace
}  // namespace mofrag::capture
