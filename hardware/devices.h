#pragma once
// The capture stage's devices on this machine: V4L2 video devices with their formats, and
// USB HID devices (pedals, button boxes, trigger boxes).
#include <cstdint>
#include <string>
#include <vector>

namespace mofrag::hardware {

/// One pixel format of a video device and the frame sizes it offers.
struct VideoFormat {
    std::string fourcc;               ///< "MJPG", "YUYV", …
    std::string description;          ///< the driver's name for it
    std::vector<std::string> sizes;   ///< "1280x720", … (discrete sizes; a range as "WxH-WxH")
};

struct VideoDevice {
    std::string path;                 ///< /dev/videoN
    std::string card, driver, bus;    ///< VIDIOC_QUERYCAP
    bool capture = false;             ///< has a video capture stream
    std::vector<VideoFormat> formats; ///< capture formats
    std::string error;                ///< why it could not be queried; empty when it was
};

/// Every /dev/video* node, in name order, queried with VIDIOC_QUERYCAP / ENUM_FMT /
/// ENUM_FRAMESIZES. A node that cannot be opened is listed with its error.
std::vector<VideoDevice> list_video_devices();

struct UsbHidDevice {
    std::uint16_t vendor = 0, product = 0;
    int bus = 0, address = 0;
    std::string manufacturer, name;   ///< string descriptors, when readable
    bool keyboard = false;            ///< an interface with the boot keyboard protocol
};

/// USB devices with a HID interface. `*error` (if given) receives why the USB bus could not be
/// read (libusb could not start: no USB on the machine); the list is empty then.
std::vector<UsbHidDevice> list_usb_hid_devices(std::string* error = nullptr);

}  // namespace mofrag::hardware
