#include "live/loopback.h"

#include <chrono>
#include <thread>

#include "capture/vicon_server.h"
#include "core/error.h"

namespace mofrag::live {

LoopbackReport run_loopback(const Take& take, PlayerOptions options, double seconds) {
    capture::ServerOptions so;
    so.port = 0;
    so.loop = true;
    so.log = [](const std::string&) {};
    capture::ViconServer server(capture::take_script(take, "face"), so);
    server.start();
    std::atomic<std::int64_t> states{0};
    Player player("127.0.0.1", server.port(), std::move(options),
                  [&states](std::shared_ptr<const ViewState>) { states.fetch_add(1); });
    player.start();
    // The measured time starts once the face is built and the frames queued meanwhile are
    // through (neither is the live path); a slow machine takes a while over the backlog.
    const auto t0 = std::chrono::steady_clock::now();
    while (!player.caught_up() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    player.stop();
    server.stop();
    LoopbackReport r;
    r.run = player.report();
    r.published = player.publish_latency();
    r.states = states.load();
    r.build_ms = player.mean_build_ms();
    r.face_note = player.face_note();
    if (r.run.frames == 0) throw Error("no frames arrived over the loopback feed");
    return r;
}

}  // namespace mofrag::live
