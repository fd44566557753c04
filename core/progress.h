#pragma once
#include <cstdint>
#include <string>

namespace mofrag {

/// A progress bar on stderr, shown only when stderr is a terminal (silent when piped).
/// Thread-compatible, not thread-safe: call update() from one thread.
class Progress {
public:
    Progress(std::string label, std::int64_t total);
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;
    /// Sets the number of finished items (redraws at most ~10 times a second).
    void update(std::int64_t done);
    /// Marks the job finished and ends the line.
    void finish();
    /// Force display on or off (default: isatty(stderr) and not $CI).
    static void set_enabled(bool on);

private:
    std::string label_;
    std::int64_t total_;
    std::int64_t done_ = 0;
    double last_draw_ = -1;
    bool finished_ = false;
    void draw();
};

}  // namespace mofrag
