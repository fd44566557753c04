#include "replay/output_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "core/error.h"

namespace mofrag::replay {

namespace fs = std::filesystem;

fs::path output_lock_path(const fs::path& output, bool is_folder) {
    return is_folder ? output / ".mofrag.lock" : fs::path(output.string() + ".lock");
}

namespace {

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
        OutputLock l;
        l.fd_ = fd;
        l.lock_path_ = lock;
        return l;
    }
    throw IoError(lock, "cannot lock: the lock file keeps being replaced");
}

OutputLock::OutputLock(OutputLock&& other) noexcept : fd_(other.fd_), lock_path_(std::move(other.lock_path_)) {
    other.fd_ = -1;
    other.lock_path_.clear();
}

OutputLock& OutputLock::operator=(OutputLock&& other) noexcept {
    if (this != &other) {
        release();
        fd_ = other.fd_;
        lock_path_ = std::move(other.lock_path_);
        other.fd_ = -1;
        other.lock_path_.clear();
    }
    return *this;
}

OutputLock::~OutputLock() { release(); }

void OutputLock::release() noexcept {
    if (fd_ < 0) return;
    // Unlink while still holding it: a process waiting on the old inode re-checks and retries.
    ::unlink(lock_path_.c_str());
    ::close(fd_);
    fd_ = -1;
    lock_path_.clear();
}

}  // namespace mofrag::replay
