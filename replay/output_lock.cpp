#include "replay/output_lock.h"

#include <fcntl.h>
#include <pthread.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>
#include <string>

#include "core/error.h"

namespace mofrag::replay {

namespace fs = std::filesystem;

fs::path output_lock_path(const fs::path& output, bool is_folder) {
    return is_folder ? output / ".mofrag.lock" : fs::path(output.string() + ".lock");
}

namespace {

// Locks this process holds, by lock file. A second acquire of the same folder in the same
// process (a session adding to a corpus in its own folder) shares the first one's lock, since
// flock would refuse a second open file description even in the same process; a second writer
// of the same file is refused.
struct Held {
    int fd = -1;
    int count = 0;
};
std::mutex& held_mutex() {
    static std::mutex m;
    return m;
}
std::map<std::string, Held>& held_table() {
    static std::map<std::string, Held> h;
    return h;
}
// A forked child is another process: it must not count its parent's locks as its own (it would
// share them, and a release there would remove the parent's lock file). It forgets them and
// closes its copies of their descriptors; the parent's locks stay held.
void forget_in_child() noexcept {
    for (auto& [key, h] : held_table()) ::close(h.fd);
    held_table().clear();
    held_mutex().unlock();
}
std::map<std::string, Held>& held_locks() {
    static const bool registered = [] {
        ::pthread_atfork([] { held_mutex().lock(); }, [] { held_mutex().unlock(); }, forget_in_child);
        return true;
    }();
    (void)registered;
    return held_table();
}
std::string held_key(const fs::path& lock) {
    std::error_code ec;
    const fs::path c = fs::weakly_canonical(lock, ec);
    return ec ? fs::absolute(lock).lexically_normal().string() : c.string();
}

std::string holder_of(int fd) {
    char buf[32] = {};
    const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
    std::string s = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s.empty() ? std::string() : " (pid " + s + ")";
}

}  // namespace

OutputLock OutputLock::acquire(const fs::path& output, const std::string& what, bool is_folder) {
    const fs::path lock = output_lock_path(output, is_folder);
    const std::string key = held_key(lock);
    std::lock_guard<std::mutex> guard(held_mutex());
    auto it = held_locks().find(key);
    if (it != held_locks().end() && !is_folder)
        throw IoError(output, what + " is being written by this mofrag process already; choose another output");
    if (it != held_locks().end()) {
        ++it->second.count;
        OutputLock l;
        l.fd_ = it->second.fd;
        l.lock_path_ = lock;
        l.key_ = key;
        return l;
    }
    // Another process may remove the lock file between our open and our flock (it releases and
    // unlinks); then the inode we locked is no longer the one at `lock`, so try again.
    for (int attempt = 0; attempt < 100; ++attempt) {
        const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0)
            throw IoError(lock, "cannot create the lock file for " + what + " " + output.string() + ": " +
                                    std::strerror(errno));
        if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
            const int e = errno;
            const std::string who = holder_of(fd);
            ::close(fd);
            if (e == EWOULDBLOCK)
                throw IoError(output, what + " is being written by another mofrag process" + who +
                                          "; wait for it to finish or choose another output");
            throw IoError(lock, std::string("cannot lock: ") + std::strerror(e));
        }
        struct stat held{}, now{};
        if (::fstat(fd, &held) != 0 || ::stat(lock.c_str(), &now) != 0 || held.st_ino != now.st_ino ||
            held.st_dev != now.st_dev) {
            ::close(fd);
            continue;
        }
        const std::string pid = std::to_string(::getpid()) + "\n";
        if (::ftruncate(fd, 0) == 0) {
            [[maybe_unused]] const ssize_t w = ::pwrite(fd, pid.data(), pid.size(), 0);
        }
        held_locks()[key] = Held{fd, 1};
        OutputLock l;
        l.fd_ = fd;
        l.lock_path_ = lock;
        l.key_ = key;
        return l;
    }
    throw IoError(lock, "cannot lock: the lock file keeps being replaced");
}

OutputLock::OutputLock(OutputLock&& other) noexcept
    : fd_(other.fd_), lock_path_(std::move(other.lock_path_)), key_(std::move(other.key_)) {
    other.fd_ = -1;
    other.lock_path_.clear();
    other.key_.clear();
}

OutputLock& OutputLock::operator=(OutputLock&& other) noexcept {
    if (this != &other) {
        release();
        fd_ = other.fd_;
        lock_path_ = std::move(other.lock_path_);
        key_ = std::move(other.key_);
        other.fd_ = -1;
        other.lock_path_.clear();
        other.key_.clear();
    }
    return *this;
}

OutputLock::~OutputLock() { release(); }

void OutputLock::release() noexcept {
    if (fd_ < 0) return;
    std::lock_guard<std::mutex> guard(held_mutex());
    auto it = held_locks().find(key_);
    // Not in the table: this is a forked child whose copy was already closed; the lock and its
    // file are the parent's.
    if (it != held_locks().end() && --it->second.count <= 0) {
        held_locks().erase(it);
        // Unlink while still holding it: a process waiting on the old inode re-checks and retries.
        ::unlink(lock_path_.c_str());
        ::close(fd_);
    }
    fd_ = -1;
    lock_path_.clear();
    key_.clear();
}

}  // namespace mofrag::replay
