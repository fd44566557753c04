#include "tests/support/test_support.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <vector>
#include <thread>
#include <chrono>
#include <csignal>

namespace mofrag::test {

namespace fs = std::filesystem;

fs::path shared_data_root() {
    if (const char* e = std::getenv("MOFRAG_SHARED_DATA"); e && *e) return e;
    return MOFRAG_DEFAULT_SHARED_DATA;
}

std::optional<fs::path> shared_data(const std::string& rel) {
    fs::path p = shared_data_root() / rel;
    if (fs::exists(p)) return p;
    return std::nullopt;
}

fs::path build_dir() {
    if (const char* e = std::getenv("MOFRAG_BUILD_DIR"); e && *e) return e;
    return MOFRAG_DEFAULT_BUILD_DIR;
}

fs::path source_dir() { return MOFRAG_SOURCE_DIR; }

fs::path mofrag_binary() { return build_dir() / "mofrag"; }

namespace {
std::mutex g_mutex;
std::vector<fs::path> g_dirs;
void cleanup() {
    if (std::getenv("MOFRAG_KEEP_TEMP")) return;
    std::error_code ec;
    for (auto& d : g_dirs) fs::remove_all(d, ec);
}
}  // namespace

fs::path temp_dir(const std::string& tag) {
    std::lock_guard lock(g_mutex);
    static bool registered = false;
    if (!registered) {
        std::atexit(cleanup);
        registered = true;
    }
    std::random_device rd;
    for (int attempt = 0; attempt < 100; ++attempt) {
        fs::path p = fs::temp_directory_path() /
                     ("mofrag-" + tag + "-" + std::to_string(getpid()) + "-" + std::to_string(rd() % 1000000));
        if (fs::create_directory(p)) {
            g_dirs.push_back(p);
            return p;
        }
    }
    throw std::runtime_error("cannot create a temporary directory");
}

std::string read_file(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void write_file(const fs::path& p, const std::string& bytes) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out << bytes;
}

CommandResult run_command(const std::string& command) {
    fs::path d = temp_dir("cmd");
    const fs::path out = d / "out", err = d / "err";
    const std::string full = "(" + command + ") >'" + out.string() + "' 2>'" + err.string() + "'";
    const int status = std::system(full.c_str());
    CommandResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = read_file(out);
    r.err = read_file(err);
    return r;
}

ServedTake::ServedTake(const fs::path& take, const std::string& extra) {
    const auto log = temp_dir("serve") / "serve.log";
    const auto r = run_command(mofrag_binary().string() + " serve '" + take.string() + "' --port 0 --wait-client " + extra +
                               " > '" + log.string() + "' 2>&1 & echo $!");
    pid = std::atoi(r.out.c_str());
    for (int i = 0; i < 200 && port == 0 && pid > 0; ++i) {
        const std::string text = read_file(log);
        const auto at = text.find("127.0.0.1:");
        if (at != std::string::npos) port = std::atoi(text.c_str() + at + 10);
        if (port == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
}

ServedTake::~ServedTake() {
    if (pid > 0) {
        kill(pid, SIGTERM);
        waitpid(pid, nullptr, 0);
    }
}

}  // namespace mofrag::test
