// The feed subcommands as real processes: `mofrag record` killed with SIGKILL mid-take (the
// partial file must hold every frame older than 1 s), stopped with SIGTERM (clean file),
// `mofrag monitor --json`, `mofrag serve --port 0`, `mofrag replay`.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "capture/vicon_client.h"
#include "capture/vicon_server.h"
#include "replay/c3d.h"
#include "tests/support/test_support.h"

namespace mofrag::capture {
namespace {

using clock_type = std::chrono::steady_clock;

Take ramp_take(std::int64_t frames, int markers, double rate) {
    std::vector<std::string> names;
    for (int i = 0; i < markers; ++i) names.push_back(std::string("P").append(std::to_string(i)));
    Take t;
    t.layout = MarkerLayout::from_names(names);
    t.rate_hz = rate;
    for (std::int64_t k = 0; k < frames; ++k) {
        MarkerFrame f(markers);
        f.index = k + 1;
        for (int i = 0; i < markers; ++i)
            if ((k + i) % 7 != 0) f.set(i, Eigen::Vector3d(i, static_cast<double>(k), -static_cast<double>(i) * k * 0.5));
        t.frames.push_back(f);
    }
    return t;
}

ServerOptions quiet_server() {
    ServerOptions o;
    o.port = 0;
    o.log = [](const std::string&) {};
    return o;
}

pid_t spawn(const std::vector<std::string>& args, const std::filesystem::path& out_file) {
    const pid_t pid = fork();
    if (pid == 0) {
        const int fd = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(fd, 1);
        dup2(fd, 2);
        std::vector<char*> argv;
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        execv(argv[0], argv.data());
        _exit(127);
    }
    return pid;
}

replay::C3dReadOptions lenient() {
    replay::C3dReadOptions o;
    o.warn = [](const std::string&) {};
    return o;
}

TEST(FeedCli, RecordKilledWithSigkillKeepsEveryFrameOlderThanOneSecond) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const int markers = 20;
    const std::int64_t frames = 100000;
    ServerOptions so = quiet_server();
    std::mutex m;
    std::map<std::int64_t, clock_type::time_point> sent;  // frame number → time it went out
    so.on_frame = [&](std::int64_t n, double, double) {
        std::lock_guard lock(m);
        sent[n + 1] = clock_type::now();
    };
    ViconServer server(take_script(ramp_take(frames, markers, 200), "Rig", 200), so);
    server.start();
    const auto dir = test::temp_dir("feedkill");
    const auto out = dir / "killed.c3d";
    const pid_t pid = spawn({bin.string(), "record", "--feed", "127.0.0.1:" + std::to_string(server.port()), "--out",
                             out.string()},
                            dir / "log.txt");
    ASSERT_GT(pid, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    const auto killed_at = clock_type::now();
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status));
    server.stop();
    ASSERT_TRUE(std::filesystem::exists(out));
    const Take back = replay::read_c3d(out, lenient());
    ASSERT_GT(back.frame_count(), 0);
    // Every frame sent more than 1 s before the kill, from the file's first frame on, is there.
    std::int64_t must = 0;
    {
        std::lock_guard lock(m);
        for (const auto& [num, t] : sent)
            if (num >= back.first_frame && killed_at - t > std::chrono::milliseconds(1000)) {
                must = std::max(must, num);
            }
    }
    ASSERT_GT(must, back.first_frame + 50) << "recorder produced too little to judge";
    const std::int64_t last_in_file = back.first_frame + back.frame_count() - 1;
    EXPECT_GE(last_in_file, must);
    for (std::int64_t j = 0; j < back.frame_count(); ++j) {
        const std::int64_t k = back.first_frame + j - 1;
        const MarkerFrame& f = back.frames[static_cast<std::size_t>(j)];
        for (int i = 0; i < markers; ++i) {
            ASSERT_EQ(f.valid(i), (k + i) % 7 != 0) << "frame " << k << " marker " << i;
            if (f.valid(i)) {
                ASSERT_NEAR(f.P(i, 1), static_cast<double>(k), 1e-3);
            }
        }
    }
}

TEST(FeedCli, RecordStoppedWithSigtermFinalisesTheFile) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    ServerOptions so = quiet_server();
    so.loop = true;
    ViconServer server(take_script(ramp_take(400, 8, 400), "Rig", 400), so);
    server.start();
    const auto dir = test::temp_dir("feedterm");
    const auto out = dir / "term.c3d";
    const auto raw = dir / "term.mfl";
    const pid_t pid = spawn({bin.string(), "record", "--feed", "127.0.0.1:" + std::to_string(server.port()), "--out",
                             out.string(), "--raw", raw.string(), "--json"},
                            dir / "log.txt");
    std::this_thread::sleep_for(std::chrono::milliseconds(1200));
    ASSERT_EQ(::kill(pid, SIGTERM), 0);
    int status = 0;
    ::waitpid(pid, &status, 0);
    server.stop();
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
    replay::C3dReadOptions strict;
    strict.strict = true;
    const Take back = replay::read_c3d(out, strict);  // a finalised file passes the strict reader
    EXPECT_GT(back.frame_count(), 100);
    EXPECT_NEAR(back.rate_hz, 400, 1e-3);
    EXPECT_EQ(back.marker_count(), 8);

    // The raw session converts to the same take.
    const auto conv = dir / "conv.c3d";
    const auto r = test::run_command(bin.string() + " replay '" + raw.string() + "' --out '" + conv.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const Take again = replay::read_c3d(conv, strict);
    ASSERT_GE(again.frame_count(), back.frame_count());
    EXPECT_EQ(again.first_frame, back.first_frame);
    for (std::int64_t j = 0; j < back.frame_count(); ++j) {
        EXPECT_EQ(again.frames[static_cast<std::size_t>(j)].state, back.frames[static_cast<std::size_t>(j)].state);
        EXPECT_TRUE(again.frames[static_cast<std::size_t>(j)].P.isApprox(back.frames[static_cast<std::size_t>(j)].P));
    }
}

TEST(FeedCli, MonitorJsonSummary) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    ServerOptions so = quiet_server();
    so.loop = true;
    ViconServer server(take_script(ramp_take(70, 7, 500), "Rig", 500), so);
    server.start();
    for (const char* mode : {"push", "pull", "prefetch"}) {
        const auto r = test::run_command(bin.string() + " monitor --feed 127.0.0.1:" + std::to_string(server.port()) +
                                         " --mode " + mode + " --frames 140 --json");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_EQ(j["frames"].get<int>(), 140) << mode;
        EXPECT_NEAR(j["source_rate_hz"].get<double>(), 500, 1e-6);
        EXPECT_EQ(j["duplicates"].get<int>(), 0);
        EXPECT_EQ(j["last_frame"].get<int>() - j["first_frame"].get<int>() + 1,
                  140 + j["dropped"].get<int>());
        // Marker Pi is occluded where (k + i) % 7 == 0: 1/7 of any 140 consecutive frames.
        const auto& occ = j["occluded_percent"];
        ASSERT_EQ(occ.size(), 7u);
        if (j["dropped"].get<int>() == 0) {
            for (int i = 0; i < 7; ++i) EXPECT_NEAR(occ[std::string("P").append(std::to_string(i))].get<double>(), 100.0 / 7, 1e-9);
        }
    }
    server.stop();
}

// A server that names its markers in Latin-1 (a C3D of an old system served as it is):
// monitor and record --json print valid JSON and the recording has UTF-8 labels.
TEST(FeedCli, Latin1MarkerNamesBecomeUtf8) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    Take t = ramp_take(200, 3, 200);
    t.layout = MarkerLayout::from_names({"L\xe8vreSup", "Menton", "Sourcil\xe9"});
    ServerOptions so = quiet_server();
    so.loop = true;
    ViconServer server(take_script(t, "Acteur", 200), so);
    server.start();
    const std::string feed = " --feed 127.0.0.1:" + std::to_string(server.port());
    const auto m = test::run_command(bin.string() + " monitor" + feed + " --frames 50 --json");
    ASSERT_EQ(m.exit_code, 0) << m.err;
    const auto j = nlohmann::json::parse(m.out);  // throws on bytes that are not UTF-8
    EXPECT_TRUE(j["occluded_percent"].contains("L\xc3\xa8vreSup")) << m.out;
    EXPECT_TRUE(j["occluded_percent"].contains("Sourcil\xc3\xa9")) << m.out;

    const auto dir = test::temp_dir("latin1feed");
    const auto out = dir / "latin1.c3d";
    const auto r = test::run_command(bin.string() + " record" + feed + " --frames 50 --json --out '" + out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(nlohmann::json::accept(r.out)) << r.out;
    server.stop();
    const Take back = replay::read_c3d(out, lenient());
    ASSERT_EQ(back.marker_count(), 3);
    EXPECT_NE(back.layout[0].name.find("L\xc3\xa8vreSup"), std::string::npos) << back.layout[0].name;
}

TEST(FeedCli, ServePrintsItsEphemeralPort) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("feedserve");
    const auto take_path = dir / "t.c3d";
    replay::write_c3d(take_path, ramp_take(300, 5, 100));
    const pid_t pid = spawn({bin.string(), "serve", take_path.string(), "--port", "0", "--rate", "300", "--subject",
                             "Rig"},
                            dir / "serve.txt");
    int port = 0;
    for (int i = 0; i < 100 && port == 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        std::ifstream in(dir / "serve.txt");
        std::string line;
        if (std::getline(in, line)) {
            const auto at = line.find("127.0.0.1:");
            if (at != std::string::npos) port = std::atoi(line.c_str() + at + 10);
        }
    }
    ASSERT_GT(port, 0);
    ClientOptions co;
    co.port = port;
    co.log = [](const std::string&) {};
    co.next_timeout_s = 2;
    ViconClient client(co);
    client.start();
    int n = 0;
    std::int64_t last = -1;
    while (auto f = client.next()) {
        if (last >= 0) {
            EXPECT_EQ(f->index, last + 1);
        }
        last = f->index;
        ++n;
        if (client.layout().size() > 0) {
            EXPECT_EQ(client.layout()[0].name, "P0");
        }
    }
    client.stop();
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    EXPECT_GT(n, 100);
    EXPECT_EQ(last, 300);  // the take's last frame number
}

// `serve --frames A:B` serves exactly those frames, with their own frame numbers.
TEST(FeedCli, ServeFramesServesExactlyTheRange) {
    const auto bin = test::mofrag_binary();
    ASSERT_TRUE(std::filesystem::exists(bin)) << bin;
    const auto dir = test::temp_dir("feedserve_frames");
    const auto take_path = dir / "t.c3d";
    replay::write_c3d(take_path, ramp_take(300, 5, 100));
    const test::ServedTake served(take_path, "--frames 110:119");
    ASSERT_GT(served.port, 0);
    ClientOptions co;
    co.port = served.port;
    co.log = [](const std::string&) {};
    co.next_timeout_s = 2;
    ViconClient client(co);
    client.start();
    std::vector<std::int64_t> got;
    while (auto f = client.next()) {
        got.push_back(f->index);
        const std::int64_t row = f->index - 1;  // ramp_take: marker i at y = row, hidden when (row + i) % 7 == 0
        for (int i = 0; i < f->size(); ++i) {
            EXPECT_EQ(f->valid(i), (row + i) % 7 != 0) << "frame " << f->index << " marker " << i;
            if (f->valid(i)) {
                EXPECT_EQ(f->P(i, 1), static_cast<double>(row));
            }
        }
    }
    client.stop();
    std::vector<std::int64_t> want;
    for (std::int64_t n = 110; n <= 119; ++n) want.push_back(n);
    EXPECT_EQ(got, want);
    const auto bad = test::run_command("'" + bin.string() + "' serve '" + take_path.string() + "' --frames 290:310");
    EXPECT_EQ(bad.exit_code, 2) << bad.err;
    EXPECT_NE(bad.err.find("--frames 310 is outside the take (frames 1..300)"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace mofrag::capture
