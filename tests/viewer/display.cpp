#include "display.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>

extern char** environ;

namespace mofrag::test {

namespace {
pid_t g_xvfb = -1;
void stop_xvfb() {
    if (g_xvfb > 0) {
        kill(g_xvfb, SIGTERM);
        waitpid(g_xvfb, nullptr, 0);
    }
}
}  // namespace

bool ensure_display(std::string* why) {
    static std::once_flag once;
    static bool ok = false;
    static std::string reason;
    std::call_once(once, [] {
        const char* d = std::getenv("DISPLAY");
        if (d && *d) {
            ok = true;
            return;
        }
        // -displayfd makes Xvfb pick a free display number and write it to the pipe.
        int fds[2];
        if (pipe(fds) != 0) {
            reason = "DISPLAY is unset and no pipe for Xvfb";
            return;
        }
        std::string fd = std::to_string(fds[1]);
        const char* argv[] = {"Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "1280x1024x24", "-nolisten", "tcp", nullptr};
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_addclose(&fa, fds[0]);
        posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
        int rc = posix_spawnp(&g_xvfb, "Xvfb", &fa, nullptr, const_cast<char**>(argv), environ);
        posix_spawn_file_actions_destroy(&fa);
        close(fds[1]);
        if (rc != 0) {
            close(fds[0]);
            g_xvfb = -1;
            reason = "DISPLAY is unset and Xvfb could not be started (install xvfb or run under xvfb-run -a)";
            return;
        }
        std::string num;
        char c;
        while (read(fds[0], &c, 1) == 1 && c != '\n') num += c;
        close(fds[0]);
        if (num.empty()) {
            reason = "DISPLAY is unset and Xvfb did not report a display";
            stop_xvfb();
            g_xvfb = -1;
            return;
        }
        setenv("DISPLAY", (":" + num).c_str(), 1);
        std::atexit(stop_xvfb);
        ok = true;
    });
    if (!ok && why) *why = reason;
    return ok;
}

}  // namespace mofrag::test
