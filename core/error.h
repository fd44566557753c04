#pragma once
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace mofrag {

/// Base of every error mofrag reports to a user. `what()` is the full one-line message.
class Error : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// A file whose contents break its format. Prints as `PATH: byte OFFSET: DETAIL`
/// (the offset part is left out when offset < 0).
class FormatError : public Error {
public:
    FormatError(const std::filesystem::path& path, std::int64_t offset, const std::string& detail);
    FormatError(const std::filesystem::path& path, const std::string& detail);
    const std::filesystem::path& path() const { return path_; }
    std::int64_t offset() const { return offset_; }

private:
    std::filesystem::path path_;
    std::int64_t offset_ = -1;
};

/// A file or device that cannot be opened, read or written. Prints as `PATH: DETAIL`.
class IoError : public Error {
public:
    IoError(const std::filesystem::path& path, const std::string& detail);
};

/// A bad command line or option combination; subcommands exit 2 on it.
class UsageError : public Error {
public:
    explicit UsageError(const std::string& detail) : Error(detail) {}
};

[[noreturn]] void assertion_failed(const char* expr, const char* file, int line, const char* msg);

}  // namespace mofrag

/// Internal invariant (a bug if it fails): aborts with file and line. Never for external data.
#define MOFRAG_ASSERT(expr)                                                              \
    do {                                                                                 \
        if (!(expr)) ::mofrag::assertion_failed(#expr, __FILE__, __LINE__, nullptr);     \
    } while (0)
#define MOFRAG_ASSERT_MSG(expr, msg)                                                     \
    do {                                                                                 \
        if (!(expr)) ::mofrag::assertion_failed(#expr, __FILE__, __LINE__, (msg));       \
    } while (0)
