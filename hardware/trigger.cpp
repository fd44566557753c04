#include "hardware/trigger.h"

#include <libusb.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include "core/error.h"

namespace mofrag::hardware {

namespace {

std::string hex_id(const TriggerSpec& s) {
    char b[16];
    std::snprintf(b, sizeof b, "%04x:%04x", s.vendor, s.product);
    return b;
}

struct Endpoint {
    int interface = -1;
    unsigned char address = 0;
    int packet = 64;
};

/// The first HID interface with an interrupt IN endpoint.
Endpoint find_endpoint(libusb_device* dev) {
    Endpoint e;
    libusb_config_descriptor* cfg = nullptr;
    if (libusb_get_active_config_descriptor(dev, &cfg) != 0 || !cfg) return e;
    for (int i = 0; i < cfg->bNumInterfaces && e.interface < 0; ++i) {
        const libusb_interface_descriptor& id = cfg->interface[i].altsetting[0];
        if (id.bInterfaceClass != LIBUSB_CLASS_HID) continue;
        for (int k = 0; k < id.bNumEndpoints; ++k) {
            const libusb_endpoint_descriptor& ep = id.endpoint[k];
            if ((ep.bmAttributes & 3) == LIBUSB_TRANSFER_TYPE_INTERRUPT && (ep.bEndpointAddress & LIBUSB_ENDPOINT_IN)) {
                e.interface = id.bInterfaceNumber;
                e.address = ep.bEndpointAddress;
                e.packet = std::max<int>(8, ep.wMaxPacketSize);
                break;
            }
        }
    }
    libusb_free_config_descriptor(cfg);
    return e;
}

}  // namespace

std::string udev_rule(const TriggerSpec& s) {
    char b[160];
    std::snprintf(b, sizeof b,
                  "SUBSYSTEM==\"usb\", ATTRS{idVendor}==\"%04x\", ATTRS{idProduct}==\"%04x\", MODE=\"0660\", GROUP=\"plugdev\"",
                  s.vendor, s.product);
    return b;
}

struct UsbTrigger::Impl {
    TriggerSpec spec;
    ButtonMap map;
    ReportDecoder decoder;
    libusb_context* ctx = nullptr;
    libusb_device_handle* handle = nullptr;
    Endpoint ep;
    std::atomic<bool> stop{false};
    std::mutex mutex;
    std::vector<TriggerAction> actions;
    std::vector<std::string> messages;
    std::thread reader;

    Impl(const TriggerSpec& s, ButtonMap m) : spec(s), map(std::move(m)), decoder(map) {}

    /// Opens the device; an empty string, or why not (one line).
    std::string open() {
        libusb_device** list = nullptr;
        const ssize_t n = libusb_get_device_list(ctx, &list);
        libusb_device* found = nullptr;
        for (ssize_t k = 0; k < n && !found; ++k) {
            libusb_device_descriptor dd{};
            if (libusb_get_device_descriptor(list[k], &dd) == 0 && dd.idVendor == spec.vendor && dd.idProduct == spec.product)
                found = list[k];
        }
        std::string why;
        if (!found) {
            why = "no such USB device is connected (`mofrag devices` lists the HID devices)";
        } else if (ep = find_endpoint(found); ep.interface < 0) {
            why = "it has no HID interface with an interrupt input";
        } else if (const int r = libusb_open(found, &handle); r != 0) {
            handle = nullptr;
            why = r == LIBUSB_ERROR_ACCESS ? "permission denied; add the udev rule '" + udev_rule(spec) +
                                                 "' (e.g. to /etc/udev/rules.d/70-mofrag-trigger.rules) and replug it"
                                           : std::string("cannot open it: ") + libusb_strerror(r);
        } else {
            libusb_set_auto_detach_kernel_driver(handle, 1);  // detached while claimed, reattached on release
            if (const int c = libusb_claim_interface(handle, ep.interface); c != 0) {
                why = c == LIBUSB_ERROR_BUSY ? "busy: another program has claimed it"
                                             : std::string("cannot claim its interface: ") + libusb_strerror(c);
                libusb_close(handle);
                handle = nullptr;
            }
        }
        if (list) libusb_free_device_list(list, 1);
        return why;
    }

    void close() {
        if (!handle) return;
        libusb_release_interface(handle, ep.interface);
        libusb_close(handle);
        handle = nullptr;
    }

    void say(const std::string& line) {
        std::lock_guard lock(mutex);
        messages.push_back(line);
    }

    void run() {
        std::vector<unsigned char> buf(static_cast<size_t>(ep.packet));
        const std::string id = hex_id(spec);
        while (!stop) {
            if (!handle) {
                std::this_thread::sleep_for(std::chrono::milliseconds(500));
                if (open().empty()) say("trigger " + id + ": back");
                continue;
            }
            int got = 0;
            const int r = libusb_interrupt_transfer(handle, ep.address, buf.data(), static_cast<int>(buf.size()), &got, 200);
            if (r == LIBUSB_ERROR_TIMEOUT) continue;
            if (r != 0) {
                close();
                decoder = ReportDecoder(map);
                say("trigger " + id + ": unplugged or failed (" + libusb_strerror(r) + "); waiting for it");
                continue;
            }
            std::vector<ButtonEvent> events;
            if (!decoder.feed(std::span<const std::uint8_t>(buf.data(), static_cast<size_t>(got)), &events)) continue;
            const auto a = actions_for(map, events);
            if (a.empty()) continue;
            std::lock_guard lock(mutex);
            actions.insert(actions.end(), a.begin(), a.end());
        }
    }
};

UsbTrigger::UsbTrigger(const TriggerSpec& spec, ButtonMap map)
    : impl_(std::make_unique<Impl>(spec, std::move(map))), id_(hex_id(spec)) {
    if (const int r = libusb_init(&impl_->ctx); r != 0) {
        impl_->ctx = nullptr;
        throw Error("trigger " + id_ + ": no USB on this machine (libusb: " + libusb_strerror(r) + ")");
    }
    if (const std::string why = impl_->open(); !why.empty()) {
        libusb_exit(impl_->ctx);
        impl_->ctx = nullptr;
        throw Error("trigger " + id_ + ": " + why);
    }
    impl_->reader = std::thread([this] { impl_->run(); });
}

UsbTrigger::~UsbTrigger() {
    if (!impl_) return;
    impl_->stop = true;
    if (impl_->reader.joinable()) impl_->reader.join();
    impl_->close();
    if (impl_->ctx) libusb_exit(impl_->ctx);
}

std::vector<TriggerAction> UsbTrigger::poll() {
    std::lock_guard lock(impl_->mutex);
    std::vector<TriggerAction> out;
    out.swap(impl_->actions);
    return out;
}

std::vector<std::string> UsbTrigger::messages() {
    std::lock_guard lock(impl_->mutex);
    std::vector<std::string> out;
    out.swap(impl_->messages);
    return out;
}

std::shared_ptr<UsbTrigger> open_trigger(const std::string& spec_text) {
    const TriggerSpec spec = parse_trigger_spec(spec_text);
    return std::make_shared<UsbTrigger>(spec, spec.map_path.empty() ? default_pedal_map() : read_button_map(spec.map_path));
}

std::function<std::vector<TakeCommand>()> trigger_commands(std::shared_ptr<UsbTrigger> trigger,
                                                          std::function<void(const std::string&)> note) {
    return [trigger = std::move(trigger), note = std::move(note)] {
        for (const std::string& m : trigger->messages())
            if (note) note(m);
        return trigger->poll();
    };
}

}  // namespace mofrag::hardware
