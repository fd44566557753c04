#pragma once
// A USB HID pedal, button box or trigger box read through libusb on a thread of its own: its
// interrupt IN endpoint, the kernel's HID driver detached while it is open and reattached
// after. Unplugging does not end anything: the reader says so, waits for the device and
// carries on when it is back.
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "hardware/hid.h"

namespace mofrag::hardware {

/// The udev rule that gives the users of group plugdev access to the device.
std::string udev_rule(const TriggerSpec& spec);

class UsbTrigger {
public:
    /// Opens the device at once. Throws mofrag::Error with one line naming the device and
    /// why it cannot be used: no USB on the machine, no such device connected, permission
    /// (with the udev rule to add), busy (claimed by another program), no interrupt input.
    UsbTrigger(const TriggerSpec& spec, ButtonMap map);
    ~UsbTrigger();
    UsbTrigger(const UsbTrigger&) = delete;
    UsbTrigger& operator=(const UsbTrigger&) = delete;

    /// The actions of the presses since the last call, in order. Never blocks.
    std::vector<TriggerAction> poll();
    /// Lines about the device since the last call ("unplugged", "back"). Never blocks.
    std::vector<std::string> messages();
    /// "VVVV:PPPP".
    const std::string& id() const { return id_; }

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::string id_;
};

/// Opens the pedal or button box `spec_text` (VID:PID[:MAP.json], parse_trigger_spec) with its
/// map, else default_pedal_map(); throws (one line naming the device and the reason) without it.
std::shared_ptr<UsbTrigger> open_trigger(const std::string& spec_text);

/// The commands of a pedal, polled (never blocking) by `record`, `view --feed` and `session`:
/// its presses since the last call, in order; its notes ("unplugged", "back") go to `note`.
std::function<std::vector<TakeCommand>()> trigger_commands(std::shared_ptr<UsbTrigger> trigger,
                                                          std::function<void(const std::string&)> note);

}  // namespace mofrag::hardware
