#pragma once
#include <gtest/gtest.h>

#include <filesystem>
#include <optional>
#include <string>

namespace mofrag::test {

/// Root of the third-party data ($MOFRAG_SHARED_DATA, else the configured default).
std::filesystem::path shared_data_root();
/// shared_data_root()/rel if it exists.
std::optional<std::filesystem::path> shared_data(const std::string& rel);
/// The build directory (holds the mofrag executable).
std::filesystem::path build_dir();
/// The source tree (its tests/data holds the test data kept in the repository).
std::filesystem::path source_dir();
/// Path of the mofrag executable of this build.
std::filesystem::path mofrag_binary();
/// A fresh, empty directory under the system temp dir, removed at process exit.
std::filesystem::path temp_dir(const std::string& tag = "t");

/// Whole contents of a file (empty if it cannot be opened).
std::string read_file(const std::filesystem::path& p);
/// Writes `bytes` to a file, replacing it.
void write_file(const std::filesystem::path& p, const std::string& bytes);

/// Result of running a command through /bin/sh.
struct CommandResult {
    int exit_code = -1;
    std::string out;  ///< stdout
    std::string err;  ///< stderr
};
/// Runs `command` (shell syntax) and captures both streams.
CommandResult run_command(const std::string& command);

/// `mofrag serve TAKE --port 0 --wait-client EXTRA` in the background, over real loopback
/// TCP: the port it bound (0 if it never said within 10 s), stopped (SIGTERM) when destroyed.
struct ServedTake {
    explicit ServedTake(const std::filesystem::path& take, const std::string& extra = "");
    ~ServedTake();
    ServedTake(const ServedTake&) = delete;
    ServedTake& operator=(const ServedTake&) = delete;
    /// "127.0.0.1:PORT".
    std::string feed() const { return "127.0.0.1:" + std::to_string(port); }
    int pid = -1;
    int port = 0;
};

}  // namespace mofrag::test

/// Declares `var` as the path of shared data file `rel`, or skips the test with a clear message.
#define MOFRAG_SHARED_DATA_OR_SKIP(var, rel)                                                   \
    auto var##_opt = ::mofrag::test::shared_data(rel);                                         \
    if (!var##_opt)                                                                            \
        GTEST_SKIP() << "shared test data not found: " << (::mofrag::test::shared_data_root() / (rel)) \
                     << " (set MOFRAG_SHARED_DATA)";                                           \
    const std::filesystem::path var = *var##_opt
