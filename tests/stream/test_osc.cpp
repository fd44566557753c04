// OSC bundles and messages as liblo's oscdump (Debian liblo-tools) receives and prints them.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <sstream>
#include <thread>

#include "stream/udp_out.h"
#include "tests/stream/udp_receiver.h"
#include "tests/support/test_support.h"

using namespace mofrag;

namespace {

// A free UDP port on 127.0.0.1 (bound, read, released).
int free_port() {
    test::UdpReceiver probe;
    return probe.port();
}

// `oscdump -L PORT` in the background, printing to a file; stopped when destroyed.
struct OscDump {
    explicit OscDump(int port) : out(test::temp_dir("oscdump") / "dump.txt") {
        pid = ::fork();
        if (pid == 0) {
            const std::string p = std::to_string(port);
            if (!std::freopen(out.c_str(), "w", stdout)) _exit(126);
            execlp("oscdump", "oscdump", "-L", p.c_str(), static_cast<char*>(nullptr));
            _exit(127);
        }
    }
    ~OscDump() {
        if (pid > 0) {
            ::kill(pid, SIGTERM);
            ::waitpid(pid, nullptr, 0);
        }
    }
    std::string text() const { return test::read_file(out); }
    std::filesystem::path out;
    pid_t pid = -1;
};

// address → the values printed after its type tags, from oscdump's lines
// "SECONDS.FRACTION /address types v1 v2 …".
std::multimap<std::string, std::vector<double>> parse_dump(const std::string& text) {
    std::multimap<std::string, std::vector<double>> out;
    std::istringstream lines(text);
    std::string line;
    while (std::getline(lines, line)) {
        std::istringstream f(line);
        std::string stamp, address, types;
        if (!(f >> stamp >> address >> types)) continue;
        std::vector<double> v;
        double x;
        while (f >> x) v.push_back(x);
        out.emplace(address, v);
    }
    return out;
}

FaceWeights frame_with_values() {
    FaceWeights w;
    w.frame = 77;
    for (int i = 0; i < kArkitShapeCount; ++i) w.shapes[static_cast<size_t>(i)] = static_cast<float>(i) / 100.0f;
    w.head_ypr_rad = {0.1, -0.2, 0.3};
    w.head_translation_mm = {4.5, -6.0, 7.25};
    w.left_eye_ypr_rad = {0.01, 0.02, 0.03};
    w.right_eye_ypr_rad = {-0.01, -0.02, -0.03};
    return w;
}

// Sends the frame until oscdump has printed `lines` lines (it needs a moment to bind its port).
std::string dump_of(bool bundle, int lines) {
    const int port = free_port();
    OscDump dump(port);
    stream::OscSender sender({"127.0.0.1", static_cast<std::uint16_t>(port)}, bundle);
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    std::string text;
    while (std::chrono::steady_clock::now() < until) {
        sender.send(frame_with_values());
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        text = dump.text();
        if (std::count(text.begin(), text.end(), '\n') >= lines) break;
    }
    return text;
}

void expect_frame(const std::multimap<std::string, std::vector<double>>& m) {
    ASSERT_FALSE(m.empty()) << "oscdump printed nothing (is liblo-tools installed?)";
    for (int i = 0; i < kArkitShapeCount; ++i) {
        const std::string a = "/mofrag/face/" + std::string(kArkitShapeNames[static_cast<size_t>(i)]);
        const auto it = m.find(a);
        ASSERT_NE(it, m.end()) << a;
        ASSERT_EQ(it->second.size(), 1u) << a;
        EXPECT_NEAR(it->second[0], i / 100.0, 1e-6) << a;
    }
    auto three = [&](const std::string& a, double x, double y, double z) {
        const auto it = m.find(a);
        ASSERT_NE(it, m.end()) << a;
        ASSERT_EQ(it->second.size(), 3u) << a;
        EXPECT_NEAR(it->second[0], x, 1e-6) << a;
        EXPECT_NEAR(it->second[1], y, 1e-6) << a;
        EXPECT_NEAR(it->second[2], z, 1e-6) << a;
    };
    three("/mofrag/head/rotation", 0.1, -0.2, 0.3);
    three("/mofrag/head/translation", 4.5, -6.0, 7.25);
    three("/mofrag/eye/left", 0.01, 0.02, 0.03);
    three("/mofrag/eye/right", -0.01, -0.02, -0.03);
    const auto f = m.find("/mofrag/frame");
    ASSERT_NE(f, m.end());
    EXPECT_EQ(f->second, std::vector<double>{77});
}

}  // namespace

TEST(Osc, OneBundlePerFrameAsOscdumpReadsIt) {
    const std::string text = dump_of(true, stream::kOscMessagesPerFrame);
    expect_frame(parse_dump(text));
    // oscdump prints every message of a bundle with one time stamp (its arrival, for a bundle
    // due "immediately"): the first frame's 57 messages share the first line's stamp.
    const std::string stamp = text.substr(0, text.find(' '));
    std::istringstream lines(text);
    std::string line;
    int same = 0;
    while (std::getline(lines, line) && line.rfind(stamp + " ", 0) == 0) ++same;
    EXPECT_EQ(same % stream::kOscMessagesPerFrame, 0) << text.substr(0, 400);
    EXPECT_GE(same, stream::kOscMessagesPerFrame);
}

TEST(Osc, OneDatagramPerMessageAsOscdumpReadsIt) {
    const std::string text = dump_of(false, stream::kOscMessagesPerFrame);
    expect_frame(parse_dump(text));
    EXPECT_NE(text.find(" /mofrag/face/JawOpen f 0.170000"), std::string::npos) << text.substr(0, 400);
}

TEST(Osc, CountsEveryDatagram) {
    test::UdpReceiver rx;
    stream::OscSender messages({"127.0.0.1", static_cast<std::uint16_t>(rx.port())}, false);
    messages.send(frame_with_values());
    const auto s = messages.stats();
    EXPECT_EQ(s.frames, 1);
    EXPECT_EQ(s.datagrams, stream::kOscMessagesPerFrame);
    EXPECT_EQ(s.errors, 0);
    int got = 0;
    while (rx.receive(500)) ++got;
    EXPECT_EQ(got, stream::kOscMessagesPerFrame);
}
