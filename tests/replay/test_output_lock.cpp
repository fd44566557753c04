// OutputLock: one writer per output across processes, released by the kernel when the holder
// exits or is killed, its lock file removed on release.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/error.h"
#include "replay/output_lock.h"
#include "tests/support/test_support.h"

namespace mofrag::replay {
namespace {

namespace fs = std::filesystem;

// A child process that takes the lock on `out`, says so on a pipe, then waits to be killed
// (exit_at_once: exits without releasing instead). Returns its pid once it holds the lock, or
// -1 if it could not take it.
pid_t child_holding(const fs::path& out, bool exit_at_once) {
    int p[2];
    if (::pipe(p) != 0) return -1;
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::close(p[0]);
        char c = 'n';
        try {
            OutputLock l = OutputLock::acquire(out, "take");
            c = 'y';
            [[maybe_unused]] auto w = ::write(p[1], &c, 1);
            if (exit_at_once) ::_exit(0);  // no destructor: only the kernel lets go
            for (;;) ::pause();
        } catch (...) {
        }
        [[maybe_unused]] auto w = ::write(p[1], &c, 1);
        ::_exit(1);
    }
    ::close(p[1]);
    char c = 'n';
    const bool got = ::read(p[0], &c, 1) == 1 && c == 'y';
    ::close(p[0]);
    if (!got) {
        ::waitpid(pid, nullptr, 0);
        return -1;
    }
    return pid;
}

TEST(OutputLock, ASecondProcessIsRefusedUntilTheHolderIsKilled) {
    const fs::path out = test::temp_dir("outlock") / "take.c3d";
    const pid_t holder = child_holding(out, false);
    ASSERT_GT(holder, 0);
    EXPECT_TRUE(fs::exists(output_lock_path(out, false)));
    try {
        OutputLock l = OutputLock::acquire(out, "take");
        ADD_FAILURE() << "a second writer must be refused";
    } catch (const IoError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("being written by another mofrag process"), std::string::npos) << m;
        EXPECT_NE(m.find("pid " + std::to_string(holder)), std::string::npos) << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
    ::kill(holder, SIGKILL);
    ::waitpid(holder, nullptr, 0);
    // The lock file is still there (nobody removed it) but nobody holds it.
    OutputLock l = OutputLock::acquire(out, "take");
    EXPECT_TRUE(l.held());
    EXPECT_EQ(l.lock_path(), output_lock_path(out, false));
    l.release();
    EXPECT_FALSE(l.held());
    EXPECT_FALSE(fs::exists(output_lock_path(out, false))) << "release removes the lock file";
}

TEST(OutputLock, AHolderThatExitsWithoutReleasingLetsGo) {
    const fs::path out = test::temp_dir("outlock_exit") / "take.mfl";
    const pid_t holder = child_holding(out, true);
    ASSERT_GT(holder, 0);
    ::waitpid(holder, nullptr, 0);
    {
        OutputLock l = OutputLock::acquire(out, "raw session log");
        EXPECT_TRUE(l.held());
        // A second lock in this process is a second writer too.
        EXPECT_THROW(OutputLock::acquire(out, "raw session log"), IoError);
    }
    EXPECT_FALSE(fs::exists(output_lock_path(out, false))) << "the destructor releases and removes";
}

TEST(OutputLock, AFolderIsLockedInsideIt) {
    const fs::path dir = test::temp_dir("outlock_dir");
    OutputLock l = OutputLock::acquire(dir, "corpus", true);
    EXPECT_EQ(l.lock_path(), dir / ".mofrag.lock");
    EXPECT_TRUE(fs::exists(dir / ".mofrag.lock"));
    // Another process is refused.
    const pid_t pid = ::fork();
    if (pid == 0) {
        try {
            OutputLock other = OutputLock::acquire(dir, "corpus", true);
        } catch (const IoError&) {
            ::_exit(3);
        }
        ::_exit(0);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 3) << "another process must be refused";
    {
        // The same process writing the folder through another part (a session adding to the
        // corpus in its folder) shares the lock; it stays held until the last holder lets go.
        OutputLock again = OutputLock::acquire(dir, "session", true);
        EXPECT_TRUE(again.held());
    }
    EXPECT_TRUE(fs::exists(dir / ".mofrag.lock")) << "the first holder still holds it";
    l.release();
    EXPECT_FALSE(fs::exists(dir / ".mofrag.lock"));
}

}  // namespace
}  // namespace mofrag::replay
