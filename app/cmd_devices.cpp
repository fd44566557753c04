// mofrag devices: the video devices (V4L2, with their formats) and USB HID devices (pedals,
// button boxes) on this machine.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "hardware/devices.h"

namespace mofrag::app {

namespace {

std::string hex4(unsigned v) {
    char b[8];
    std::snprintf(b, sizeof b, "%04x", v & 0xffff);
    return b;
}

int run_devices(bool json) {
    const auto video = hardware::list_video_devices();
    std::string usb_error;
    const auto hid = hardware::list_usb_hid_devices(&usb_error);
    if (json) {
        nlohmann::json jv = nlohmann::json::array(), jh = nlohmann::json::array();
        for (const auto& d : video) {
            nlohmann::json formats = nlohmann::json::array();
            for (const auto& f : d.formats) formats.push_back({{"fourcc", f.fourcc}, {"description", f.description}, {"sizes", f.sizes}});
            jv.push_back({{"path", d.path}, {"card", d.card}, {"driver", d.driver}, {"bus", d.bus}, {"capture", d.capture},
                          {"formats", formats}, {"error", d.error}});
        }
        for (const auto& d : hid)
            jh.push_back({{"id", hex4(d.vendor) + ":" + hex4(d.product)}, {"bus", d.bus}, {"address", d.address},
                          {"manufacturer", d.manufacturer}, {"name", d.name}, {"keyboard", d.keyboard}});
        nlohmann::json j{{"video", jv}, {"usb_hid", jh}};
        if (!usb_error.empty()) j["usb_error"] = usb_error;
        std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
        return 0;
    }
    if (video.empty()) std::printf("video: no /dev/video* devices\n");
    for (const auto& d : video) {
        if (!d.error.empty()) {
            std::printf("%s: %s\n", d.path.c_str(), d.error.c_str());
            continue;
        }
        std::printf("%s: %s (%s, %s)%s\n", d.path.c_str(), d.card.c_str(), d.driver.c_str(), d.bus.c_str(),
                    d.capture ? "" : " - no capture stream");
        for (const auto& f : d.formats) {
            std::string sizes;
            for (const auto& s : f.sizes) sizes += " " + s;
            std::printf("  %s %s:%s\n", f.fourcc.c_str(), f.description.c_str(), sizes.c_str());
        }
    }
    if (!usb_error.empty()) std::printf("%s\n", usb_error.c_str());
    else if (hid.empty()) std::printf("usb: no HID devices\n");
    for (const auto& d : hid)
        std::printf("usb %s:%s bus %d address %d: %s %s%s\n", hex4(d.vendor).c_str(), hex4(d.product).c_str(), d.bus,
                    d.address, d.manufacturer.c_str(), d.name.c_str(), d.keyboard ? " (keyboard)" : "");
    return 0;
}

}  // namespace

void add_devices_command(CLI::App& app, Run& run) {
    auto* sub = app.add_subcommand("devices", "List video devices (V4L2, with formats) and USB HID devices (pedals, button boxes)");
    auto json = std::make_shared<bool>(false);
    sub->add_flag("--json", *json, "Print the lists as JSON");
    sub->callback([&run, json] { run = [json] { return run_devices(*json); }; });
}

}  // namespace mofrag::app
