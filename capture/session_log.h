#pragma once
// Raw session logs (.mfl): every packet a client received, with its local receive time, so a
// live session (jitter, drops and all) can be replayed exactly. Format in docs/feed.md:
//   header:  "MOFRAGSL" | u32 version (1) | u32 header bytes | f64 unix start time (s) |
//            u32 n | n bytes feed address
//   records: u32 0x52464C4D ("MLFR") | u8 kind | f64 time (s since start) | u32 n | n bytes
// All little-endian. Each record is written with a single write(2) on an O_APPEND file, so
// a killed process leaves whole records plus at most one cut-short record at the end.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "replay/output_lock.h"

namespace mofrag::capture {

/// Kinds of session log records.
enum class LogRecordKind : std::uint8_t {
    Packet = 1,        ///< bytes: one whole server→client packet, header included
    Connected = 2,     ///< bytes: "host:port"
    Disconnected = 3,  ///< bytes: reason text (may be empty)
};

/// One record as read back.
struct LogRecord {
    LogRecordKind kind = LogRecordKind::Packet;
    double time_s = 0;  ///< local receive time, seconds since the log was opened
    std::vector<std::uint8_t> bytes;
};

/// A whole session log.
struct SessionLog {
    std::uint32_t version = 1;
    double start_unix_s = 0;  ///< wall-clock time when the log was opened
    std::string feed;         ///< address the client connected to
    std::vector<LogRecord> records;
    bool truncated = false;   ///< the last record was cut short (a killed writer) and skipped
    /// Damage skipped by a resynchronising read (SessionLogReadOptions::resync): stretches of
    /// bytes between whole records that did not parse as records, their total length, and
    /// the offset of the first one (-1: none).
    std::uint64_t damaged_stretches = 0;
    std::uint64_t skipped_bytes = 0;
    std::int64_t first_damage_offset = -1;
};

/// How to read a session log.
struct SessionLogReadOptions {
    /// false (strict): a damaged record throws FormatError. true: skip to the next valid
    /// record tag (one whose header is sane and which is followed by another sane record or
    /// the end of the file) and count what was skipped in SessionLog.
    bool resync = false;
};

/// Appends records to a session log. Thread-safe (one lock per record).
class SessionLogWriter {
public:
    /// Takes `path` for this process (replay::OutputLock, held until destruction: another
    /// mofrag process writing it makes this throw IoError before anything is written), then
    /// creates (truncates) it and writes the header. Throws IoError.
    SessionLogWriter(const std::filesystem::path& path, const std::string& feed);
    ~SessionLogWriter();
    SessionLogWriter(const SessionLogWriter&) = delete;
    SessionLogWriter& operator=(const SessionLogWriter&) = delete;
    /// Appends one record; never throws. A failed write is counted in failures(); the file
    /// is cut back to its last whole record and nothing more is written (so the log stays a
    /// clean prefix of the session), every later append counting as a failure too.
    void append(LogRecordKind kind, double time_s, const std::uint8_t* data, std::size_t size) noexcept;
    std::uint64_t records() const;
    std::uint64_t failures() const;
    /// Why the first failed append failed ("" while none has).
    std::string error() const;

private:
    replay::OutputLock output_lock_;
    int fd_ = -1;
    std::filesystem::path path_;
    std::vector<std::uint8_t> buffer_;
    std::uint64_t records_ = 0, failures_ = 0;
    std::uint64_t size_ = 0;  // bytes of whole records and header on disk
    std::string error_;
    struct Lock;
    Lock* lock_;
};

/// Reads a session log. A cut-short final record sets `truncated` (lenient); other damage
/// throws FormatError with the byte offset, or is skipped and counted with options.resync.
/// Throws IoError if unreadable.
SessionLog read_session_log(const std::filesystem::path& path, const SessionLogReadOptions& options = {});
/// The same from bytes in memory; `name` is the path given in errors.
SessionLog read_session_log_bytes(const std::uint8_t* data, std::size_t size, const std::string& name,
                                  const SessionLogReadOptions& options = {});

}  // namespace mofrag::capture
