#include "capture/session_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>

#include "core/error.h"

namespace mofrag::capture {

namespace {

constexpr char kMagic[8] = {'M', 'O', 'F', 'R', 'A', 'G', 'S', 'L'};
constexpr std::uint32_t kRecordMagic = 0x52464C4Du;
constexpr std::size_t kRecordHeader = 4 + 1 + 8 + 4;
constexpr std::uint32_t kMaxRecord = 256u << 20;

template <class T>
void put(std::vector<std::uint8_t>& b, T v) {
    const std::size_t at = b.size();
    b.resize(at + sizeof v);
    std::memcpy(b.data() + at, &v, sizeof v);
}

void put_bytes(std::vector<std::uint8_t>& b, const void* p, std::size_t n) {
    if (n == 0) return;
    const std::size_t at = b.size();
    b.resize(at + n);
    std::memcpy(b.data() + at, p, n);
}

bool write_all(int fd, const std::uint8_t* p, std::size_t n) {
    while (n > 0) {
        const ssize_t w = ::write(fd, p, n);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) return false;
        p += w;
        n -= static_cast<std::size_t>(w);
    }
    return true;
}

}  // namespace

struct SessionLogWriter::Lock {
    std::mutex m;
};

SessionLogWriter::SessionLogWriter(const std::filesystem::path& path, const std::string& feed)
    : lock_(new Lock) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) {
        delete lock_;
        throw IoError(path, std::string("cannot create session log: ") + std::strerror(errno));
    }
    std::vector<std::uint8_t> h;
    h.reserve(64 + feed.size());
    put_bytes(h, kMagic, 8);
    put<std::uint32_t>(h, 1);
    const auto header_bytes = static_cast<std::uint32_t>(8 + 4 + 4 + 8 + 4 + feed.size());
    put<std::uint32_t>(h, header_bytes);
    const double unix_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    put<double>(h, unix_s);
    put<std::uint32_t>(h, static_cast<std::uint32_t>(feed.size()));
    put_bytes(h, feed.data(), feed.size());
    if (!write_all(fd_, h.data(), h.size())) {
        ::close(fd_);
        delete lock_;
        throw IoError(path, "cannot write session log header");
    }
    buffer_.reserve(1 << 16);
}

SessionLogWriter::~SessionLogWriter() {
    if (fd_ >= 0) ::close(fd_);
    delete lock_;
}

void SessionLogWriter::append(LogRecordKind kind, double time_s, const std::uint8_t* data,
                              std::size_t size) noexcept {
    std::lock_guard g(lock_->m);
    if (size > kMaxRecord || !std::isfinite(time_s)) {
        ++failures_;
        return;
    }
    buffer_.clear();
    put<std::uint32_t>(buffer_, kRecordMagic);
    put<std::uint8_t>(buffer_, static_cast<std::uint8_t>(kind));
    put<double>(buffer_, time_s);
    put<std::uint32_t>(buffer_, static_cast<std::uint32_t>(size));
    put_bytes(buffer_, data, size);
    // One write(2) per record: after a kill -9 the file ends with whole records, plus at most
    // one partial record that the reader skips.
    if (write_all(fd_, buffer_.data(), buffer_.size()))
        ++records_;
    else
        ++failures_;
}

SessionLog read_session_log(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open session log");
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto* b = reinterpret_cast<const std::uint8_t*>(bytes.data());
    const std::size_t n = bytes.size();
    auto get = [&](std::size_t off, auto& v) {
        std::memcpy(&v, b + off, sizeof v);
    };
    if (n < 28 || std::memcmp(b, kMagic, 8) != 0)
        throw FormatError(path, 0, "not a mofrag session log (expected \"MOFRAGSL\")");
    SessionLog log;
    get(8, log.version);
    if (log.version != 1) throw FormatError(path, 8, "unsupported session log version " + std::to_string(log.version));
    std::uint32_t header_bytes = 0, feed_len = 0;
    get(12, header_bytes);
    get(16, log.start_unix_s);
    get(24, feed_len);
    if (feed_len > n - 28 || header_bytes < 28 + feed_len || header_bytes > n)
        throw FormatError(path, 12, "session log header length is inconsistent");
    log.feed.assign(bytes.data() + 28, feed_len);
    std::size_t off = header_bytes;
    while (off < n) {
        if (n - off < kRecordHeader) {
            log.truncated = true;
            break;
        }
        std::uint32_t magic = 0, len = 0;
        std::uint8_t kind = 0;
        double t = 0;
        get(off, magic);
        get(off + 4, kind);
        get(off + 5, t);
        get(off + 13, len);
        if (magic != kRecordMagic) throw FormatError(path, static_cast<std::int64_t>(off), "bad record tag");
        if (kind < 1 || kind > 3)
            throw FormatError(path, static_cast<std::int64_t>(off + 4), "unknown record kind " + std::to_string(kind));
        if (!std::isfinite(t)) throw FormatError(path, static_cast<std::int64_t>(off + 5), "non-finite record time");
        if (len > kMaxRecord) throw FormatError(path, static_cast<std::int64_t>(off + 13), "record too long");
        if (n - off - kRecordHeader < len) {
            log.truncated = true;
            break;
        }
        LogRecord r;
        r.kind = static_cast<LogRecordKind>(kind);
        r.time_s = t;
        r.bytes.assign(b + off + kRecordHeader, b + off + kRecordHeader + len);
        log.records.push_back(std::move(r));
        off += kRecordHeader + len;
    }
    return log;
}

}  // namespace mofrag::capture
