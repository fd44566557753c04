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
    : output_lock_(replay::OutputLock::acquire(path, "raw session log")), path_(path), lock_(new Lock) {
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
        const int e = errno;
        ::close(fd_);
        delete lock_;
        throw IoError(path, std::string("cannot write session log header: ") + std::strerror(e));
    }
    size_ = h.size();
    buffer_.reserve(1 << 16);
}

SessionLogWriter::~SessionLogWriter() {
    if (fd_ >= 0) ::close(fd_);
    delete lock_;
}

std::uint64_t SessionLogWriter::records() const {
    std::lock_guard g(lock_->m);
    return records_;
}

std::uint64_t SessionLogWriter::failures() const {
    std::lock_guard g(lock_->m);
    return failures_;
}

std::string SessionLogWriter::error() const {
    std::lock_guard g(lock_->m);
    return error_;
}

void SessionLogWriter::append(LogRecordKind kind, double time_s, const std::uint8_t* data,
                              std::size_t size) noexcept {
    std::lock_guard g(lock_->m);
    if (!error_.empty()) {
        ++failures_;  // the log already failed: it stays a clean prefix
        return;
    }
    if (size > kMaxRecord || !std::isfinite(time_s)) {
        ++failures_;
        return;
    }
    try {
        buffer_.clear();
        put<std::uint32_t>(buffer_, kRecordMagic);
        put<std::uint8_t>(buffer_, static_cast<std::uint8_t>(kind));
        put<double>(buffer_, time_s);
        put<std::uint32_t>(buffer_, static_cast<std::uint32_t>(size));
        put_bytes(buffer_, data, size);
    } catch (...) {
        ++failures_;
        error_ = "out of memory";
        return;
    }
    // One write(2) per record: after a kill -9 the file ends with whole records, plus at most
    // one partial record that the reader skips.
    if (write_all(fd_, buffer_.data(), buffer_.size())) {
        ++records_;
        size_ += buffer_.size();
        return;
    }
    const int e = errno;
    ++failures_;
    // A short write (full disk, file size limit) leaves part of a record: cut it off.
    [[maybe_unused]] const int r = ::ftruncate(fd_, static_cast<off_t>(size_));
    error_ = std::string(std::strerror(e != 0 ? e : EIO)) + " after " + std::to_string(records_) + " records (" +
             std::to_string(size_) + " bytes)";
}

namespace {

// A record header at `off` that could be real: tag, kind, finite time, length within the data.
bool sane_header(const std::uint8_t* b, std::size_t n, std::size_t off, std::uint32_t* len_out) {
    if (n - off < kRecordHeader) return false;
    std::uint32_t magic = 0, len = 0;
    std::uint8_t kind = 0;
    double t = 0;
    std::memcpy(&magic, b + off, 4);
    std::memcpy(&kind, b + off + 4, 1);
    std::memcpy(&t, b + off + 5, 8);
    std::memcpy(&len, b + off + 13, 4);
    if (magic != kRecordMagic || kind < 1 || kind > 3 || !std::isfinite(t) || len > kMaxRecord) return false;
    if (n - off - kRecordHeader < len) return false;
    *len_out = len;
    return true;
}

// Where reading may resume after damage at `from`: the next offset whose header is sane and
// is followed by the end of the data, a cut-short tail, or another sane header (one random
// match of the 4-byte tag inside packet bytes is not enough). n if there is none.
std::size_t resync_offset(const std::uint8_t* b, std::size_t n, std::size_t from) {
    static constexpr std::uint8_t tag[4] = {0x4D, 0x4C, 0x46, 0x52};  // kRecordMagic, little-endian
    for (std::size_t off = from; off + 4 <= n; ++off) {
        const void* hit = std::memchr(b + off, tag[0], n - off);
        if (!hit) return n;
        off = static_cast<std::size_t>(static_cast<const std::uint8_t*>(hit) - b);
        if (n - off < 4 || std::memcmp(b + off, tag, 4) != 0) continue;
        std::uint32_t len = 0, next_len = 0;
        if (!sane_header(b, n, off, &len)) continue;
        const std::size_t next = off + kRecordHeader + len;
        if (next == n || n - next < kRecordHeader || sane_header(b, n, next, &next_len)) return off;
    }
    return n;
}

}  // namespace

SessionLog read_session_log_bytes(const std::uint8_t* b, std::size_t n, const std::string& path,
                                  const SessionLogReadOptions& options) {
    auto get = [&](std::size_t off, auto& v) { std::memcpy(&v, b + off, sizeof v); };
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
    log.feed.assign(reinterpret_cast<const char*>(b) + 28, feed_len);
    std::size_t off = header_bytes;
    // Skips damage at `off` (resync) or throws (strict); false when nothing valid follows.
    auto damaged = [&](std::size_t at, const std::string& what) {
        if (!options.resync) throw FormatError(path, static_cast<std::int64_t>(at), what);
        const std::size_t next = resync_offset(b, n, off + 1);
        if (log.first_damage_offset < 0) log.first_damage_offset = static_cast<std::int64_t>(off);
        ++log.damaged_stretches;
        log.skipped_bytes += next - off;
        off = next;
    };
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
        if (magic != kRecordMagic) {
            damaged(off, "bad record tag");
            continue;
        }
        if (kind < 1 || kind > 3) {
            damaged(off + 4, "unknown record kind " + std::to_string(kind));
            continue;
        }
        if (!std::isfinite(t)) {
            damaged(off + 5, "non-finite record time");
            continue;
        }
        if (len > kMaxRecord) {
            damaged(off + 13, "record too long");
            continue;
        }
        if (n - off - kRecordHeader < len) {
            // A killed writer cuts the last record short; a damaged length in the middle of
            // the log is told apart by a valid record further on.
            if (options.resync && resync_offset(b, n, off + 1) < n) {
                damaged(off + 13, "record runs past the end of the file");
                continue;
            }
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

SessionLog read_session_log(const std::filesystem::path& path, const SessionLogReadOptions& options) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path, "cannot open session log");
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw IoError(path, "cannot read session log");
    return read_session_log_bytes(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), path.string(),
                                  options);
}

}  // namespace mofrag::capture
