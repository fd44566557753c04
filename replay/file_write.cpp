#include "replay/file_write.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "core/error.h"

namespace mofrag::replay {

namespace fs = std::filesystem;

void write_file_bytes(const fs::path& path, std::string_view bytes) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw IoError(path, std::string("cannot create: ") + std::strerror(errno));
    int error = 0;
    size_t done = 0;
    while (done < bytes.size() && error == 0) {
        const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0)
            error = w < 0 ? errno : ENOSPC;
        else
            done += static_cast<size_t>(w);
    }
    if (error == 0 && ::fsync(fd) != 0) error = errno;
    if (::close(fd) != 0 && error == 0) error = errno;
    if (error != 0) {
        std::error_code ec;
        fs::remove(path, ec);
        throw IoError(path, std::string("write failed: ") + std::strerror(error));
    }
}

void replace_file_bytes(const fs::path& path, std::string_view bytes) {
    const fs::path tmp = path.string() + ".tmp";
    write_file_bytes(tmp, bytes);
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) {
        fs::remove(tmp, ec);
        throw IoError(path, "cannot replace: " + ec.message());
    }
}

}  // namespace mofrag::replay
