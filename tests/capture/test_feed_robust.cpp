// Feed robustness: a server restarted mid-recording, damaged session logs, raw logs that
// cannot be written, unwritable outputs, server bounds (client cap, partial and oversized
// requests, descriptor exhaustion, stalled readers), --wait-client and --rate.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "capture/recorder.h"
#include "capture/session_log.h"
#include "capture/vicon_client.h"
#include "capture/vicon_frames.h"
#include "capture/vicon_server.h"
#include "capture/vicon_wire.h"
#include "core/error.h"
#include "replay/c3d.h"
#include "tests/support/test_support.h"

namespace mofrag::capture {
namespace {

constexpr int kMarkers = 6;

// Marker i of take frame k (0-based) is at (i, k, -i k / 2) mm, occluded where (k + i) % 7 == 0:
// every frame has measured markers, so an all-occluded frame in a recording is a gap.
Take ramp_take(std::int64_t frames, double rate) {
    std::vector<std::string> names;
    for (int i = 0; i < kMarkers; ++i) names.push_back(std::string("P").append(std::to_string(i)));
    Take t;
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = rate;
    for (std::int64_t k = 0; k < frames; ++k) {
        MarkerFrame f(kMarkers);
        f.index = k + 1;
        for (int i = 0; i < kMarkers; ++i)
            if ((k + i) % 7 != 0) f.set(i, Eigen::Vector3d(i, static_cast<double>(k), -0.5 * i * static_cast<double>(k)));
        t.frames.push_back(f);
    }
    return t;
}

// The take frame a recorded frame holds (from its own data, checked in full), or -1 if it
// is an all-occluded frame.
std::int64_t take_frame_of(const MarkerFrame& f) {
    std::int64_t k = -1;
    for (int i = 0; i < f.size(); ++i)
        if (f.valid(i)) k = std::llround(f.P(i, 1));
    if (k < 0) return -1;
    for (int i = 0; i < kMarkers; ++i) {
        EXPECT_EQ(f.valid(i), (k + i) % 7 != 0) << "take frame " << k << " marker " << i;
        if (f.valid(i)) {
            EXPECT_NEAR(f.P(i, 0), i, 1e-3);
            EXPECT_NEAR(f.P(i, 2), -0.5 * i * static_cast<double>(k), 1e-2);
        }
    }
    return k;
}

ServerOptions quiet_server(int port = 0) {
    ServerOptions o;
    o.port = port;
    o.log = [](const std::string&) {};
    return o;
}

replay::C3dReadOptions lenient() {
    replay::C3dReadOptions o;
    o.warn = [](const std::string&) {};
    return o;
}

pid_t spawn(const std::vector<std::string>& args, const std::filesystem::path& out, const std::filesystem::path& err,
            rlim_t fsize_limit = RLIM_INFINITY) {
    const pid_t pid = fork();
    if (pid == 0) {
        const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(o, 1);
        dup2(e, 2);
        if (fsize_limit != RLIM_INFINITY) {
            ::signal(SIGXFSZ, SIG_IGN);  // writes past the limit then fail with EFBIG
            rlimit r{fsize_limit, fsize_limit};
            ::setrlimit(RLIMIT_FSIZE, &r);
        }
        std::vector<char*> argv;
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        execv(argv[0], argv.data());
        _exit(127);
    }
    return pid;
}

int wait_exit(pid_t pid) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int raw_connect(int port, int rcvbuf = 0) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

// A raw client that the server has served its first packet header to (3 s at most).
bool served_header(int fd) {
    if (fd < 0) return false;
    char hdr[8];
    timeval tv{3, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    return ::recv(fd, hdr, sizeof hdr, MSG_WAITALL) == 8;
}

// Reads until EOF or `timeout_s`; returns the bytes read, or -1 if the peer did not close.
long read_to_eof(int fd, double timeout_s) {
    timeval tv{0, 100000};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    long total = 0;
    char buf[4096];
    while (std::chrono::steady_clock::now() < until) {
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n == 0) return total;
        if (n > 0) total += n;
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return total;
    }
    return -1;
}

int free_port() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);
    return ntohs(a.sin_port);
}

// --- 1. a server restarted on the same port mid-recording --------------------------------

TEST(FeedRestart, RecordKeepsEveryFrameOfBothServersAndMarksTheOutage) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("feedrestart");
    // First server: a long take, stopped mid-way. Both wait for the client, so the client
    // has each one's frames from take frame 0 on.
    ServerOptions so = quiet_server();
    so.wait_client = true;
    auto a = std::make_unique<ViconServer>(take_script(ramp_take(5000, 200), "Rig"), so);
    a->start();
    const int port = a->port();
    const auto out = dir / "restart.c3d";
    const pid_t pid = spawn({bin.string(), "record", "--feed", "127.0.0.1:" + std::to_string(port), "--out",
                             out.string(), "--idle", "2", "--json"},
                            dir / "out.json", dir / "err.txt");
    for (int i = 0; i < 200 && !a->started(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_TRUE(a->started());
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    a->stop();
    const auto sent_a = a->stats().packets_sent;
    a.reset();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    // The restarted server numbers from the take's first frame again.
    ServerOptions so2 = quiet_server(port);
    so2.wait_client = true;
    const std::int64_t frames_b = 300;
    ViconServer b(take_script(ramp_take(frames_b, 200), "Rig"), so2);
    b.start();
    ASSERT_TRUE(b.wait(20));
    ASSERT_TRUE(b.drain(5));
    const int code = wait_exit(pid);
    b.stop();
    ASSERT_EQ(code, 0) << test::read_file(dir / "err.txt");
    ASSERT_GT(sent_a, 20u);

    const auto j = nlohmann::json::parse(test::read_file(dir / "out.json"));
    const Take back = replay::read_c3d(out, lenient());
    EXPECT_NEAR(back.rate_hz, 200, 1e-6);
    // The file: take frames 0.. of the first server, ≥ 1 occluded outage frame, then every
    // frame of the restarted server, 0..frames_b-1, in order. A recorder that falls behind the
    // feed (a loaded machine) may lose frames to its full queue: each stands in the file as an
    // occluded frame at its place and is counted in frames_lost, never silently missing.
    std::vector<std::int64_t> ks;
    for (const auto& f : back.frames) ks.push_back(take_frame_of(f));
    const std::uint64_t lost = j.value("frames_lost", std::uint64_t{0});
    std::uint64_t holes = 0;  // occluded frames inside a segment
    std::size_t at = 0;
    while (at < ks.size() && (ks[at] == static_cast<std::int64_t>(at) || (ks[at] < 0 && holes < lost))) {
        if (ks[at] < 0) ++holes;
        ++at;
    }
    // Occluded frames at the end of the first segment belong to the outage.
    while (at > 0 && ks[at - 1] < 0) --at, --holes;
    const std::size_t first_segment = at;
    EXPECT_GT(first_segment, 20u);
    EXPECT_LE(first_segment, sent_a);
    std::size_t outage = 0;
    while (at < ks.size() && ks[at] < 0) ++at, ++outage;
    EXPECT_GE(outage, 1u) << "the outage must be marked";
    const std::size_t second_start = at;
    for (std::int64_t k = 0; k < frames_b; ++k, ++at) {
        ASSERT_LT(at, ks.size()) << "second segment ends early at take frame " << k;
        if (ks[at] < 0 && holes < lost) {
            ++holes;
            continue;
        }
        ASSERT_EQ(ks[at], k) << "file frame " << at << " (second segment from file frame " << second_start << ")";
    }
    EXPECT_EQ(at, ks.size());
    EXPECT_LE(holes, lost);
    EXPECT_EQ(j.value("file_frames", std::size_t{0}), ks.size());
    EXPECT_EQ(j.value("outage_frames", std::int64_t{-1}), static_cast<std::int64_t>(outage));
    EXPECT_EQ(j.value("segments", 0), 2);
    EXPECT_GT(j.value("outage_s", 0.0), 0);
}

// --- 2. a damaged record in the middle of a session log ----------------------------------

// A session log of `n` frame packets of ramp_take, 1/200 s apart; byte offsets of each record.
std::vector<std::size_t> write_log(const std::filesystem::path& path, int n) {
    const Take take = ramp_take(n, 200);
    TakeFrameEncoder enc(take, "Rig", 200);
    std::vector<std::size_t> offsets;
    SessionLogWriter w(path, "127.0.0.1:801");
    std::size_t off = 8 + 4 + 4 + 8 + 4 + std::strlen("127.0.0.1:801");
    const std::string where = "127.0.0.1:801";
    offsets.push_back(off);
    w.append(LogRecordKind::Connected, 0, reinterpret_cast<const std::uint8_t*>(where.data()), where.size());
    off += 17 + where.size();
    std::vector<std::uint8_t> p;
    for (int k = 0; k < n; ++k) {
        p.clear();
        enc.encode(k, p);
        offsets.push_back(off);
        w.append(LogRecordKind::Packet, 0.01 + k / 200.0, p.data(), p.size());
        off += 17 + p.size();
    }
    offsets.push_back(off);  // end
    EXPECT_EQ(std::filesystem::file_size(path), off);
    return offsets;
}

TEST(SessionLogResync, ADamagedRecordIsSkippedAndTheRestKept) {
    const auto dir = test::temp_dir("mflresync");
    const auto path = dir / "s.mfl";
    const int n = 100;
    const auto offsets = write_log(path, n);
    // Damage the tag of packet record 50 (record 51 after the Connected one) and its length
    // and time: nothing of it can be trusted.
    std::string bytes = test::read_file(path);
    const std::size_t bad = offsets[51];
    for (std::size_t i = 0; i < 17; ++i) bytes[bad + i] = static_cast<char>(0xA5);
    test::write_file(path, bytes);

    EXPECT_THROW(read_session_log(path), FormatError);  // strict by default
    SessionLogReadOptions ro;
    ro.resync = true;
    const SessionLog log = read_session_log(path, ro);
    EXPECT_FALSE(log.truncated);
    EXPECT_EQ(log.records.size(), static_cast<std::size_t>(n));  // n + 1 written, one damaged
    EXPECT_EQ(log.damaged_stretches, 1u);
    EXPECT_EQ(log.skipped_bytes, offsets[52] - offsets[51]);
    EXPECT_EQ(log.first_damage_offset, static_cast<std::int64_t>(bad));
    // Times of the kept packets: all but packet 50's.
    std::vector<double> times;
    for (const auto& r : log.records)
        if (r.kind == LogRecordKind::Packet) times.push_back(r.time_s);
    ASSERT_EQ(times.size(), static_cast<std::size_t>(n - 1));
    for (int k = 0, i = 0; k < n; ++k) {
        if (k == 50) continue;
        EXPECT_DOUBLE_EQ(times[static_cast<std::size_t>(i++)], 0.01 + k / 200.0);
    }

    // Damage in the length field only (a record claiming to run past the end of the file).
    write_log(path, n);
    std::string b2 = test::read_file(path);
    const std::uint32_t huge = 200u << 20;
    std::memcpy(b2.data() + offsets[31] + 13, &huge, 4);
    test::write_file(path, b2);
    const SessionLog log2 = read_session_log(path, ro);
    EXPECT_FALSE(log2.truncated);
    EXPECT_EQ(log2.records.size(), static_cast<std::size_t>(n));
    EXPECT_EQ(log2.skipped_bytes, offsets[32] - offsets[31]);
}

TEST(SessionLogResync, ReplayConvertsWhatIsLeftAndSaysWhatWasSkipped) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("mflreplay");
    const auto path = dir / "s.mfl";
    const int n = 100;
    const auto offsets = write_log(path, n);
    std::string bytes = test::read_file(path);
    bytes[offsets[41]] = 'X';  // one bad record tag
    test::write_file(path, bytes);
    const auto out = dir / "s.c3d";
    const auto r = test::run_command(bin.string() + " replay '" + path.string() + "' --out '" + out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find(std::to_string(offsets[42] - offsets[41]) + " bytes"), std::string::npos) << r.err;
    const Take back = replay::read_c3d(out, lenient());
    ASSERT_EQ(back.frame_count(), n);  // the lost packet's frame is an occluded gap
    EXPECT_EQ(back.first_frame, 1);
    for (int k = 0; k < n; ++k) EXPECT_EQ(take_frame_of(back.frames[static_cast<std::size_t>(k)]), k == 40 ? -1 : k);
}

// --- 3. the raw log cannot be written -----------------------------------------------------

TEST(RecordRaw, AFileSizeLimitFailsTheRecordingLoudly) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    ServerOptions so = quiet_server();
    so.loop = true;
    ViconServer server(take_script(ramp_take(400, 1000), "Rig"), so);
    server.start();
    const auto dir = test::temp_dir("rawlimit");
    // Raw packets are several times larger than C3D frames: the limit stops the raw log only.
    const pid_t pid = spawn({bin.string(), "record", "--feed", "127.0.0.1:" + std::to_string(server.port()), "--out",
                             (dir / "t.c3d").string(), "--raw", (dir / "t.mfl").string(), "--frames", "1200"},
                            dir / "out.txt", dir / "err.txt", 150000);
    const int code = wait_exit(pid);
    server.stop();
    const std::string err = test::read_file(dir / "err.txt");
    EXPECT_EQ(code, 1) << err;
    EXPECT_NE(err.find("t.mfl"), std::string::npos) << err;
    // What was written is whole records.
    const SessionLog log = read_session_log(dir / "t.mfl");
    EXPECT_FALSE(log.truncated);
    EXPECT_GT(log.records.size(), 10u);
}

// --- 4. an output that cannot be written is reported before connecting ------------------------

TEST(RecordOutputs, AMissingFolderIsReportedBeforeConnecting) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("recout");
    const std::string feed = "127.0.0.1:" + std::to_string(free_port());  // nobody listens
    for (const std::string& opts : {"--out '" + (dir / "no/such/t.c3d").string() + "'",
                                   "--out '" + (dir / "t.c3d").string() + "' --raw '" + (dir / "nope/t.mfl").string() + "'"}) {
        const auto r = test::run_command(bin.string() + " record --feed " + feed + " " + opts + " --seconds 2");
        EXPECT_EQ(r.exit_code, 1) << opts;
        EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
        EXPECT_EQ(r.err.find("no frames received"), std::string::npos) << r.err;
        EXPECT_FALSE(std::filesystem::exists(dir / "t.c3d"));
    }
}

// --- 5. server bounds ----------------------------------------------------------------------

TEST(ServerBounds, ClientsPastTheCapAreRefusedWithOneLogLine) {
    std::mutex m;
    std::vector<std::string> lines;
    ServerOptions so = quiet_server();
    so.loop = true;
    so.log = [&](const std::string& l) {
        std::lock_guard lock(m);
        lines.push_back(l);
    };
    ViconServer server(take_script(ramp_take(50, 100), "Rig"), so);
    server.start();
    // The default cap (64) is served: each connection gets its ObjectEnums packet.
    std::vector<int> held;
    for (int i = 0; i < 64; ++i) {
        held.push_back(raw_connect(server.port()));
        ASSERT_TRUE(served_header(held.back())) << "client " << i;
    }
    // The next ones are closed at once, with no data.
    for (int i = 0; i < 10; ++i) {
        const int fd = raw_connect(server.port());
        ASSERT_GE(fd, 0);
        EXPECT_EQ(read_to_eof(fd, 3), 0) << "refused client " << i;
        ::close(fd);
    }
    for (int fd : held) ::close(fd);
    {
        std::lock_guard lock(m);
        int refused = 0;
        for (const auto& l : lines) refused += l.find("refused") != std::string::npos ? 1 : 0;
        EXPECT_EQ(refused, 1);  // rate-limited
    }
    // Once they are gone a client is served again.
    ClientOptions co;
    co.port = server.port();
    co.log = [](const std::string&) {};
    co.next_timeout_s = 3;
    ViconClient client(co);
    client.start();
    EXPECT_TRUE(client.next().has_value());
    client.stop();
    server.stop();
}

TEST(ServerBounds, OversizedAndUnfinishedRequestsAreDropped) {
    ViconServer server(take_script(ramp_take(50, 100), "Rig"), [] {
        ServerOptions o = quiet_server();
        o.loop = true;
        return o;
    }());
    server.start();
    // A request announcing 100 kB (real requests are tens of bytes): dropped at its header.
    const int big = raw_connect(server.port());
    const std::uint8_t hdr[] = {0x01, 0x00, 0x2B, 0x1A, 0xA0, 0x86, 0x01, 0x00};  // length 100000
    ASSERT_EQ(::send(big, hdr, sizeof hdr, MSG_NOSIGNAL), 8);
    EXPECT_GE(read_to_eof(big, 3), 0) << "an oversized request must drop the connection";
    ::close(big);
    // A slow client that never finishes its request: dropped by the request timeout (5 s).
    const int slow = raw_connect(server.port());
    const std::uint8_t part[] = {0x01, 0x00, 0x2B, 0x1A, 40, 0, 0, 0, 0x12, 0x86};
    ASSERT_EQ(::send(slow, part, sizeof part, MSG_NOSIGNAL), static_cast<ssize_t>(sizeof part));
    EXPECT_GE(read_to_eof(slow, 12), 0) << "a request left unfinished must drop the connection";
    ::close(slow);
    server.stop();
}

TEST(ServerBounds, IdleAndStalledClientsAreDroppedAndNamed) {
    std::mutex m;
    std::vector<std::string> lines;
    ServerOptions so = quiet_server();
    so.loop = true;
    so.idle_timeout_s = 0.5;
    so.send_timeout_s = 0.5;
    so.log = [&](const std::string& l) {
        std::lock_guard lock(m);
        lines.push_back(l);
    };
    // Big packets at a high rate fill a non-reader's socket buffers quickly.
    Take big = ramp_take(200, 2000);
    ViconServer server(take_script(big, "Rig"), so);
    server.start();
    const int idle = raw_connect(server.port());  // never asks for anything
    const int stall = raw_connect(server.port(), 2048);
    wire::ClientPacket req;
    req.streaming = true;
    std::vector<std::uint8_t> push;
    wire::encode_client_packet(req, push);
    ASSERT_EQ(::send(stall, push.data(), push.size(), 0), static_cast<ssize_t>(push.size()));
    EXPECT_GE(read_to_eof(idle, 10), 0);
    for (int i = 0; i < 300 && server.stats().stalled == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const auto s = server.stats();
    ::close(idle);
    ::close(stall);
    server.stop();
    EXPECT_EQ(s.idle_timeouts, 1u);
    EXPECT_EQ(s.stalled, 1u);
    std::lock_guard lock(m);
    int stalled = 0, disconnected = 0;
    for (const auto& l : lines) {
        stalled += l.find("stalled") != std::string::npos ? 1 : 0;
        disconnected += l.find("disconnected") != std::string::npos ? 1 : 0;
    }
    std::string all;
    for (const auto& l : lines) all += l + "\n";
    EXPECT_EQ(stalled, 1) << all;
    EXPECT_EQ(disconnected, 0) << all;
}

TEST(ServerBounds, OutOfDescriptorsIsLoggedOnceAndTheServerRecovers) {
#if defined(__SANITIZE_ADDRESS__)
    // The sanitizer runtimes open files (/proc/self/maps) to check and report; with every
    // descriptor taken they report type errors that are not there. The release suite runs it.
    GTEST_SKIP() << "needs every file descriptor, which the sanitizer runtime itself uses";
#endif
    std::mutex m;
    std::vector<std::string> lines;
    ServerOptions so = quiet_server();
    so.loop = true;
    so.log = [&](const std::string& l) {
        std::lock_guard lock(m);
        lines.push_back(l);
    };
    ViconServer server(take_script(ramp_take(50, 100), "Rig"), so);
    server.start();
    // Sockets made first; then every other descriptor is taken but three: room for one
    // connection (socket + eventfd) and no more.
    std::vector<int> fds;
    for (int i = 0; i < 12; ++i) fds.push_back(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
    rlimit old{};
    ::getrlimit(RLIMIT_NOFILE, &old);
    rlimit low = old;
    low.rlim_cur = 512;
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
    std::vector<int> fill;
    for (int fd; (fd = ::dup(0)) >= 0;) fill.push_back(fd);
    ASSERT_GE(fill.size(), 3u);
    for (int i = 0; i < 3; ++i) {
        ::close(fill.back());
        fill.pop_back();
    }
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(server.port()));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    for (int fd : fds) ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    for (int fd : fds) ::close(fd);
    for (int fd : fill) ::close(fd);
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &old), 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    ClientOptions co;
    co.port = server.port();
    co.log = [](const std::string&) {};
    co.next_timeout_s = 3;
    ViconClient client(co);
    client.start();
    EXPECT_TRUE(client.next().has_value()) << "the server must accept again";
    client.stop();
    server.stop();
    std::lock_guard lock(m);
    int starved = 0;
    std::string all;
    for (const auto& l : lines) {
        starved += l.find("cannot accept") != std::string::npos ? 1 : 0;
        all += l + "\n";
    }
    EXPECT_EQ(starved, 1) << all;
}

// --- 6. serve --wait-client, --rate -------------------------------------------------------------

struct Served {
    pid_t pid = -1;
    int port = 0;
};

Served serve(const std::vector<std::string>& extra, const std::filesystem::path& dir) {
    const auto bin = test::mofrag_binary();
    const auto take = dir / "t.c3d";
    replay::write_c3d(take, ramp_take(300, 100));
    std::vector<std::string> args = {bin.string(), "serve", take.string(), "--port", "0"};
    args.insert(args.end(), extra.begin(), extra.end());
    Served s;
    s.pid = spawn(args, dir / "serve.txt", dir / "serve.err");
    for (int i = 0; i < 100 && s.port == 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        std::ifstream in(dir / "serve.txt");
        std::string line;
        if (std::getline(in, line)) {
            const auto at = line.find("127.0.0.1:");
            if (at != std::string::npos) s.port = std::atoi(line.c_str() + at + 10);
        }
    }
    return s;
}

TEST(ServeCli, RateChangesThePaceNotTheRecordedRate) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    for (const bool restamp : {false, true}) {
        const auto dir = test::temp_dir("serverate");
        std::vector<std::string> extra = {"--rate", "400", "--loop"};
        if (restamp) extra.push_back("--restamp");
        const Served s = serve(extra, dir);
        ASSERT_GT(s.port, 0) << test::read_file(dir / "serve.err");
        const auto out = dir / "r.c3d";
        const auto r = test::run_command(bin.string() + " record --feed 127.0.0.1:" + std::to_string(s.port) +
                                         " --out '" + out.string() + "' --frames 200");
        ::kill(s.pid, SIGTERM);
        wait_exit(s.pid);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const Take back = replay::read_c3d(out, lenient());
        EXPECT_NEAR(back.rate_hz, restamp ? 400 : 100, 1e-3) << (restamp ? "--restamp" : "the take's own rate");
    }
}

TEST(ServeCli, WaitClientStartsTheTakeForTheFirstClient) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("servewait");
    const Served s = serve({"--rate", "400", "--wait-client"}, dir);
    ASSERT_GT(s.port, 0) << test::read_file(dir / "serve.err");
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // > the take's 0.75 s
    const auto out = dir / "w.c3d";
    const auto r = test::run_command(bin.string() + " record --feed 127.0.0.1:" + std::to_string(s.port) + " --out '" +
                                     out.string() + "' --idle 1");
    EXPECT_EQ(wait_exit(s.pid), 0);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const Take back = replay::read_c3d(out, lenient());
    ASSERT_EQ(back.frame_count(), 300);
    EXPECT_EQ(back.first_frame, 1);
    for (int k = 0; k < 300; ++k) EXPECT_EQ(take_frame_of(back.frames[static_cast<std::size_t>(k)]), k);
}

// --- 7. one writer per output ---------------------------------------------------------------

int line_count(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

TEST(RecordOutputs, ASecondRecordOfTheSameOutputIsRefusedAndTheFirstStaysWhole) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("recsame");
    replay::write_c3d(dir / "served.c3d", ramp_take(400, 200));
    test::ServedTake served(dir / "served.c3d", "--loop");
    ASSERT_GT(served.port, 0);
    const auto out = dir / "same.c3d";
    const std::int64_t frames = 800;
    const pid_t first = spawn({bin.string(), "record", "--feed", served.feed(), "--out", out.string(), "--frames",
                               std::to_string(frames), "--json"},
                              dir / "first.json", dir / "first.err");
    // The first is recording once its file exists (created at its first frame).
    for (int i = 0; i < 1000 && !std::filesystem::exists(out); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_TRUE(std::filesystem::exists(out)) << test::read_file(dir / "first.err");
    const auto second = test::run_command("timeout 60 " + bin.string() + " record --feed " + served.feed() + " --out '" +
                                          out.string() + "' --frames 100 --json");
    const int code = wait_exit(first);
    EXPECT_EQ(second.exit_code, 1) << second.out << second.err;
    EXPECT_EQ(line_count(second.err), 1) << second.err;
    EXPECT_EQ(second.err.rfind("mofrag: ", 0), 0u) << second.err;
    EXPECT_NE(second.err.find("being written by another mofrag process"), std::string::npos) << second.err;
    EXPECT_EQ(second.out, "") << "no summary of a recording that never ran";
    ASSERT_EQ(code, 0) << test::read_file(dir / "first.err");
    EXPECT_FALSE(std::filesystem::exists(out.string() + ".lock")) << "released at exit";
    // The first's file is its own: the frame count it reported, every frame its take frame.
    const auto j = nlohmann::json::parse(test::read_file(dir / "first.json"));
    const Take back = replay::read_c3d(out, lenient());
    EXPECT_EQ(back.frame_count(), j.value("file_frames", std::int64_t{-1}));
    EXPECT_EQ(j.value("frames", std::int64_t{-1}), frames);  // received; the file adds gap frames
    EXPECT_GE(back.frame_count(), frames);
    ASSERT_GT(back.frame_count(), 0);
    const std::int64_t k0 = take_frame_of(back.frames.front());
    ASSERT_GE(k0, 0);
    for (std::int64_t f = 0; f < back.frame_count(); ++f) {
        const std::int64_t k = take_frame_of(back.frames[static_cast<std::size_t>(f)]);
        if (k >= 0) {
            EXPECT_EQ(k, (k0 + f) % 400) << "file frame " << f;  // gaps (-1) sit at their own frame
        }
    }
}

// --- 8. a feed whose marker set grows ---------------------------------------------------------

// 17 markers, M0–M9 from the start, M10 and M11 from frame 150, N0–N4 from frame 250, at
// 200 Hz. Marker i of frame k is at (10 i + 1, k, i k / 4) mm, occluded where (k + i) % 11 == 0.
constexpr int kGrowFrames = 330;
std::vector<std::string> grow_names() {
    std::vector<std::string> n;
    for (int i = 0; i < 12; ++i) n.push_back("M" + std::to_string(i));
    for (int i = 0; i < 5; ++i) n.push_back("N" + std::to_string(i));
    return n;
}
int grow_visible(int k) { return k < 150 ? 10 : k < 250 ? 12 : 17; }
bool grow_valid(int k, int i) { return i < grow_visible(k) && (k + i) % 11 != 0; }
Eigen::Vector3d grow_position(int k, int i) { return {10.0 * i + 1, static_cast<double>(k), 0.25 * i * k}; }

std::vector<TimedPacket> growing_feed() {
    const auto names = grow_names();
    std::vector<TimedPacket> packets;
    for (int k = 0; k < kGrowFrames; ++k) {
        wire::ServerPacket p;
        p.frame_period_ticks = static_cast<std::int64_t>(std::llround(wire::kTicksPerSecond / 200));
        p.subject_count = 1;
        p.subjects.resize(1);
        p.subjects[0].subject_id = 1;
        p.subjects[0].name = "Face";
        for (int i = 0; i < grow_visible(k); ++i)
            p.subjects[0].markers.push_back({static_cast<std::uint32_t>(i), names[static_cast<std::size_t>(i)]});
        p.frame_id = static_cast<std::uint32_t>(k);
        p.has_labeled = true;
        for (int i = 0; i < grow_visible(k); ++i) {
            if (!grow_valid(k, i)) continue;
            wire::LabeledRecon r;
            r.subject_id = 1;
            r.marker_id = static_cast<std::uint32_t>(i);
            const Eigen::Vector3d x = grow_position(k, i);
            for (int a = 0; a < 3; ++a) r.position[a] = x[a];
            p.labeled.push_back(r);
        }
        TimedPacket t;
        t.time_s = k / 200.0;
        wire::encode_server_packet(p, t.bytes);
        packets.push_back(std::move(t));
    }
    return packets;
}

// Every marker's every sample is in the take, as served.
void expect_grown_take(const Take& t, const std::string& what) {
    ASSERT_EQ(t.layout.names(), grow_names()) << what;
    ASSERT_EQ(t.frame_count(), kGrowFrames) << what;
    EXPECT_EQ(t.first_frame, 1) << what;
    int bad = 0;
    std::int64_t late_samples = 0;
    for (int k = 0; k < kGrowFrames; ++k) {
        const MarkerFrame& f = t.frames[static_cast<std::size_t>(k)];
        for (int i = 0; i < 17; ++i) {
            const bool want = grow_valid(k, i);
            if (f.valid(i) != want) {
                if (++bad < 5) ADD_FAILURE() << what << ": frame " << k << " marker " << i << " valid " << f.valid(i);
                continue;
            }
            if (!want) continue;
            if (i >= 10) ++late_samples;
            const Eigen::Vector3d x = grow_position(k, i);
            if ((f.P.row(i).transpose() - x).norm() > 1e-3 && ++bad < 5)
                ADD_FAILURE() << what << ": frame " << k << " marker " << i << " at " << f.P.row(i);
        }
    }
    EXPECT_EQ(bad, 0) << what;
    EXPECT_GT(late_samples, 500) << what;  // M10, M11 (180 frames), N0–N4 (80 frames), less occlusion
}

TEST(GrowingLayout, RecordAndReplayKeepMarkersThatAppearMidFeed) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("grow");
    ServerOptions so = quiet_server();
    so.wait_client = true;
    ViconServer server(packet_script(growing_feed()), so);
    server.start();
    const auto out = dir / "grow.c3d", raw = dir / "grow.mfl";
    const pid_t pid = spawn({bin.string(), "record", "--feed", "127.0.0.1:" + std::to_string(server.port()), "--out",
                             out.string(), "--raw", raw.string(), "--idle", "1", "--json"},
                            dir / "out.json", dir / "err.txt");
    ASSERT_TRUE(server.wait(30));
    ASSERT_TRUE(server.drain(5));
    const int code = wait_exit(pid);
    server.stop();
    ASSERT_EQ(code, 0) << test::read_file(dir / "err.txt");
    const auto j = nlohmann::json::parse(test::read_file(dir / "out.json"));
    EXPECT_EQ(j["occluded_percent"].size(), 17u);
    EXPECT_EQ(j.value("file_frames", 0), kGrowFrames);
    expect_grown_take(replay::read_c3d(out, lenient()), "record");
    EXPECT_FALSE(std::filesystem::exists(out.string() + ".tmp"));

    const auto conv = dir / "conv.c3d";
    const auto r = test::run_command(bin.string() + " replay '" + raw.string() + "' --out '" + conv.string() + "' --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto jr = nlohmann::json::parse(r.out);
    EXPECT_EQ(jr.value("markers", 0), 17);
    expect_grown_take(replay::read_c3d(conv, lenient()), "replay --out");
}

// --- 9. a bad sample on the wire ----------------------------------------------------------------

TEST(FeedSamples, ANonFiniteCoordinateCostsThatSampleNotTheConnection) {
    const int lfd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    ASSERT_EQ(::bind(lfd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ASSERT_EQ(::listen(lfd, 4), 0);
    socklen_t len = sizeof a;
    ::getsockname(lfd, reinterpret_cast<sockaddr*>(&a), &len);
    const int port = ntohs(a.sin_port);
    constexpr int kFrames = 6;
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    // A hand-rolled server: ObjectEnums, then frames of markers A, B, C at (i, k, 1); frame 2
    // has a NaN x for B, frame 4 an infinite z for C.
    std::atomic<int> accepted{0};
    std::atomic<bool> done{false};
    std::thread srv([&] {
        const int fd = ::accept(lfd, nullptr, nullptr);
        if (fd < 0) return;
        ++accepted;
        std::vector<std::uint8_t> b;
        encode_object_enums_packet(b);
        for (int k = 0; k < kFrames; ++k) {
            wire::ServerPacket p;
            p.frame_period_ticks = static_cast<std::int64_t>(std::llround(wire::kTicksPerSecond / 100));
            p.subject_count = 1;
            p.subjects.resize(1);
            p.subjects[0].subject_id = 1;
            p.subjects[0].name = "S";
            p.subjects[0].markers = {{0, "A"}, {1, "B"}, {2, "C"}};
            p.frame_id = static_cast<std::uint32_t>(k);
            p.has_labeled = true;
            for (int i = 0; i < 3; ++i) {
                wire::LabeledRecon r;
                r.subject_id = 1;
                r.marker_id = static_cast<std::uint32_t>(i);
                r.position[0] = (k == 2 && i == 1) ? nan : i;
                r.position[1] = k;
                r.position[2] = (k == 4 && i == 2) ? inf : 1;
                p.labeled.push_back(r);
            }
            wire::encode_server_packet(p, b);
        }
        [[maybe_unused]] const ssize_t sent = ::send(fd, b.data(), b.size(), MSG_NOSIGNAL);
        while (!done.load()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        ::close(fd);
    });
    std::mutex m;
    std::vector<std::string> lines;
    ClientOptions co;
    co.port = port;
    co.next_timeout_s = 0.2;
    co.log = [&](const std::string& l) {
        std::lock_guard lock(m);
        lines.push_back(l);
    };
    ViconClient client(co);
    client.start();
    std::vector<MarkerFrame> got;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (static_cast<int>(got.size()) < kFrames && std::chrono::steady_clock::now() < until)
        if (auto f = client.next()) got.push_back(*f);
    const ClientStats st = client.stats();
    client.stop();
    done = true;
    srv.join();
    ::close(lfd);
    ASSERT_EQ(static_cast<int>(got.size()), kFrames) << "every frame arrives on the one connection";
    for (int k = 0; k < kFrames; ++k) {
        const MarkerFrame& f = got[static_cast<std::size_t>(k)];
        EXPECT_EQ(f.index, k + 1);
        ASSERT_EQ(f.size(), 3);
        for (int i = 0; i < 3; ++i) {
            const bool bad = (k == 2 && i == 1) || (k == 4 && i == 2);
            EXPECT_EQ(f.valid(i), !bad) << "frame " << k << " marker " << i;
            if (!bad) {
                EXPECT_EQ(f.P(i, 0), i);
                EXPECT_EQ(f.P(i, 1), k);
                EXPECT_EQ(f.P(i, 2), 1);
            }
        }
    }
    EXPECT_EQ(st.malformed_samples, 2u);
    EXPECT_EQ(st.malformed, 0u);
    EXPECT_EQ(st.connects, 1u);
    EXPECT_EQ(accepted.load(), 1);
    std::lock_guard lock(m);
    EXPECT_EQ(lines.size(), 1u) << "one line for the bad samples";
}

// --- 10. no feed at the address ---------------------------------------------------------------

TEST(FeedUnreachable, MonitorAndRecordSayHostPortAndWhyAndExit1) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("nofeed");
    const std::string dead = "127.0.0.1:" + std::to_string(free_port());  // nobody listens
    struct Case {
        std::string args, where, why;
    };
    const std::vector<Case> cases = {
        {"monitor --feed " + dead, dead, "connection refused"},
        {"record --feed " + dead + " --out '" + (dir / "a.c3d").string() + "'", dead, "connection refused"},
        {"monitor --feed no-such-host.invalid:801", "no-such-host.invalid:801", "unknown host"},
        {"record --feed no-such-host.invalid --out '" + (dir / "b.c3d").string() + "'", "no-such-host.invalid:801",
         "unknown host"},
    };
    for (const auto& c : cases) {
        const auto t0 = std::chrono::steady_clock::now();
        const auto r = test::run_command("timeout 60 " + bin.string() + " " + c.args);
        const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        EXPECT_EQ(r.exit_code, 1) << c.args << "\n" << r.err;
        EXPECT_EQ(line_count(r.err), 1) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find(c.where), std::string::npos) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find(c.why), std::string::npos) << c.args << "\n" << r.err;
        EXPECT_EQ(r.out.find("-1..-1"), std::string::npos) << c.args << "\n" << r.out;
        EXPECT_LT(took, 30) << c.args;  // a bound that keeps a hang from passing, not a timing
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "a.c3d"));
}

// A refused connect says at once that nothing listens there: it is the answer, not a wait.
// Even with a feed timeout of an hour, monitor and record on a dead port exit 1 with one line.
TEST(FeedUnreachable, ARefusedPortFailsAtOnceWhateverTheFeedTimeout) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("refused");
    const std::string dead = "127.0.0.1:" + std::to_string(free_port());  // nobody listens
    for (const std::string& args : {"monitor --feed " + dead + " --feed-timeout 3600",
                                    "record --feed " + dead + " --feed-timeout 3600 --out '" + (dir / "a.c3d").string() + "'"}) {
        // `timeout` kills a client that waits (exit 124); it must end by itself first.
        const auto r = test::run_command("timeout 30 " + bin.string() + " " + args);
        EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.err;
        EXPECT_EQ(line_count(r.err), 1) << args << "\n" << r.err;
        EXPECT_NE(r.err.find("mofrag: "), std::string::npos) << args << "\n" << r.err;
        EXPECT_NE(r.err.find(dead + ": connection refused"), std::string::npos) << args << "\n" << r.err;
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "a.c3d"));
}

// The client itself: a refused first connect ends it with the reason after one attempt (no
// back-off retries), while a client told to keep trying (feed timeout 0) still waits for a
// server that comes up later.
TEST(FeedUnreachable, ARefusedFirstConnectIsNotRetriedUnlessToldToKeepTrying) {
    const int port = free_port();
    ClientOptions co;
    co.port = port;
    co.feed_timeout_s = 3600;
    co.backoff_initial_s = 0.01;
    co.next_timeout_s = 0.05;
    co.log = [](const std::string&) {};
    {
        ViconClient client(co);
        client.start();
        // wait_ready returns as soon as the client ends; 30 s only bounds a broken build.
        EXPECT_FALSE(client.wait_ready(30));
        EXPECT_TRUE(client.finished());
        EXPECT_EQ(client.failure(), "127.0.0.1:" + std::to_string(port) + ": connection refused");
        EXPECT_EQ(client.stats().connect_attempts, 1u);
        EXPECT_EQ(client.stats().connects, 0u);
    }
    // Keep trying: the server starts after the client and is found.
    co.feed_timeout_s = 0;
    ViconClient client(co);
    client.start();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    EXPECT_FALSE(client.finished());
    ServerOptions so = quiet_server();
    so.port = port;
    so.loop = true;
    ViconServer server(take_script(ramp_take(50, 100), "Rig"), so);
    server.start();
    EXPECT_TRUE(client.wait_ready(30));
    client.stop();
    server.stop();
    EXPECT_GE(client.stats().connect_attempts, 2u);
    EXPECT_EQ(client.failure(), "");
}

// A listener that completes connections (the kernel's backlog) but never sends a byte: the
// feed timeout ends the wait (a refused port ends it at once), and the line says it timed out.
TEST(FeedUnreachable, AServerThatNeverAnswersTimesOutInOneLine) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("silentfeed");
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    ASSERT_GE(fd, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ASSERT_EQ(::listen(fd, 16), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    const std::string silent = "127.0.0.1:" + std::to_string(ntohs(a.sin_port));
    for (const std::string& args : {"monitor --feed " + silent, "record --feed " + silent + " --out '" + (dir / "a.c3d").string() + "'"}) {
        const auto t0 = std::chrono::steady_clock::now();
        const auto r = test::run_command("timeout 60 " + bin.string() + " " + args);
        const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.err;
        EXPECT_EQ(line_count(r.err), 1) << args << "\n" << r.err;
        EXPECT_NE(r.err.find(silent), std::string::npos) << args << "\n" << r.err;
        EXPECT_NE(r.err.find("timed out"), std::string::npos) << args << "\n" << r.err;
        EXPECT_LT(took, 30) << args;  // a bound that keeps a hang from passing, not a timing
    }
    ::close(fd);
    EXPECT_FALSE(std::filesystem::exists(dir / "a.c3d"));
}

// --- 11. silent connections do not lock clients out --------------------------------------------

TEST(ServerBounds, ConnectionsThatNeverAskAreClosedAndARefusedClientGetsIn) {
    ServerOptions so = quiet_server();
    so.loop = true;
    so.max_clients = 8;
    ViconServer server(take_script(ramp_take(50, 100), "Rig"), so);
    server.start();
    std::vector<int> silent;
    for (int i = 0; i < 8; ++i) {
        silent.push_back(raw_connect(server.port()));
        ASSERT_TRUE(served_header(silent.back())) << "silent client " << i << " is served";
    }
    std::mutex m;
    std::vector<std::string> lines;
    ClientOptions co;
    co.port = server.port();
    co.next_timeout_s = 0.2;
    co.log = [&](const std::string& l) {
        std::lock_guard lock(m);
        lines.push_back(l);
    };
    ViconClient client(co);
    client.start();
    std::optional<MarkerFrame> f;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(25);  // idle timeout is 30 s
    while (!f && std::chrono::steady_clock::now() < until) f = client.next();
    client.stop();
    EXPECT_TRUE(f.has_value()) << "a real client must get frames while silent sockets fill the server";
    for (int fd : silent) {
        EXPECT_GE(read_to_eof(fd, 5), 0) << "a connection that never asked must be closed";
        ::close(fd);
    }
    const auto s = server.stats();
    server.stop();
    EXPECT_EQ(s.request_timeouts, 8u);
    EXPECT_GE(s.clients_refused, 1u);
    std::lock_guard lock(m);
    int closed = 0;
    std::string all;
    for (const auto& l : lines) {
        closed += l.find("closed the connection") != std::string::npos ? 1 : 0;
        all += l + "\n";
    }
    EXPECT_EQ(closed, 1) << "one line for the refusals, not one per retry:\n" << all;
}

}  // namespace
}  // namespace mofrag::capture
