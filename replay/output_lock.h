#pragma once
// One writer per output: a file, a raw log, a session folder or a corpus that one mofrag process
// is writing is refused to every other mofrag process until the first lets go (or dies).
#include <filesystem>
#include <string>

namespace mofrag::replay {

/// Holds an exclusive advisory lock (flock) on a lock file beside an output: `PATH.lock` for a
/// file, `DIR/.mofrag.lock` for a folder. The kernel drops the lock when the process exits or
/// crashes, so a stale lock file never blocks a later run. Released (and the lock file
/// removed) on destruction. Move-only. Within one process a folder may be acquired again (a
/// session adding to a corpus in its own folder): the holders share one lock, released with the
/// last of them. A file is never acquired twice.
class OutputLock {
public:
    OutputLock() = default;
    /// Locks `output` (need not exist yet). `what` names it in the error ("take", "corpus").
    /// Throws IoError "… is being written by another mofrag process (pid N)" when another
    /// process holds it, or when the lock file cannot be created.
    static OutputLock acquire(const std::filesystem::path& output, const std::string& what,
                              bool is_folder = false);
    OutputLock(OutputLock&& other) noexcept;
    OutputLock& operator=(OutputLock&& other) noexcept;
    OutputLock(const OutputLock&) = delete;
    OutputLock& operator=(const OutputLock&) = delete;
    ~OutputLock();
    bool held() const { return fd_ >= 0; }
    /// The lock file's path (empty when not held).
    const std::filesystem::path& lock_path() const { return lock_path_; }
    void release() noexcept;

private:
    int fd_ = -1;
    std::filesystem::path lock_path_;
    std::string key_;  ///< the lock file's canonical path, in this process's table of held locks
};

/// The lock file that guards `output`.
std::filesystem::path output_lock_path(const std::filesystem::path& output, bool is_folder);

}  // namespace mofrag::replay
