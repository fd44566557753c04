#include "hardware/devices.h"

#include <fcntl.h>
#include <libusb.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

namespace mofrag::hardware {

namespace {

std::string fourcc(std::uint32_t f) {
    std::string s(4, ' ');
    for (int k = 0; k < 4; ++k) s[static_cast<size_t>(k)] = static_cast<char>((f >> (8 * k)) & 0xff);
    return s;
}

int xioctl(int fd, unsigned long request, void* arg) {
    int r;
    do r = ::ioctl(fd, request, arg);
    while (r < 0 && errno == EINTR);
    return r;
}

std::vector<std::string> frame_sizes(int fd, std::uint32_t pixelformat) {
    std::vector<std::string> out;
    v4l2_frmsizeenum fs{};
    fs.pixel_format = pixelformat;
    for (fs.index = 0; xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &fs) == 0; ++fs.index) {
        if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
            out.push_back(std::to_string(fs.discrete.width) + "x" + std::to_string(fs.discrete.height));
        } else {
            out.push_back(std::to_string(fs.stepwise.min_width) + "x" + std::to_string(fs.stepwise.min_height) + "-" +
                          std::to_string(fs.stepwise.max_width) + "x" + std::to_string(fs.stepwise.max_height));
            break;
        }
    }
    return out;
}

}  // namespace

std::vector<VideoDevice> list_video_devices() {
    namespace fs = std::filesystem;
    std::vector<VideoDevice> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/dev", ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind("video", 0) != 0) continue;
        VideoDevice d;
        d.path = e.path().string();
        const int fd = ::open(d.path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
        if (fd < 0) {
            d.error = std::strerror(errno);
            if (errno == EACCES) d.error += " (add the user to the 'video' group)";
            out.push_back(std::move(d));
            continue;
        }
        v4l2_capability cap{};
        if (xioctl(fd, VIDIOC_QUERYCAP, &cap) < 0) {
            d.error = std::string("not a V4L2 device: ") + std::strerror(errno);
        } else {
            d.card = reinterpret_cast<const char*>(cap.card);
            d.driver = reinterpret_cast<const char*>(cap.driver);
            d.bus = reinterpret_cast<const char*>(cap.bus_info);
            const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
            d.capture = (caps & V4L2_CAP_VIDEO_CAPTURE) != 0;
            v4l2_fmtdesc f{};
            f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            for (f.index = 0; d.capture && xioctl(fd, VIDIOC_ENUM_FMT, &f) == 0; ++f.index)
                d.formats.push_back({fourcc(f.pixelformat), reinterpret_cast<const char*>(f.description),
                                     frame_sizes(fd, f.pixelformat)});
        }
        ::close(fd);
        out.push_back(std::move(d));
    }
    std::sort(out.begin(), out.end(), [](const VideoDevice& a, const VideoDevice& b) { return a.path < b.path; });
    return out;
}

std::vector<UsbHidDevice> list_usb_hid_devices(std::string* error) {
    std::vector<UsbHidDevice> out;
    libusb_context* ctx = nullptr;
    if (const int r = libusb_init(&ctx); r != 0) {
        if (error) *error = std::string("USB: libusb could not start (") + libusb_strerror(r) + "): no USB bus on this machine?";
        return out;
    }
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx, &list);
    if (n < 0 && error) *error = std::string("USB: cannot list devices: ") + libusb_strerror(static_cast<int>(n));
    for (ssize_t k = 0; k < n; ++k) {
        libusb_device* dev = list[k];
        libusb_device_descriptor dd{};
        if (libusb_get_device_descriptor(dev, &dd) != 0) continue;
        libusb_config_descriptor* cfg = nullptr;
        if (libusb_get_active_config_descriptor(dev, &cfg) != 0 || !cfg) continue;
        bool hid = false, keyboard = false;
        for (int i = 0; i < cfg->bNumInterfaces; ++i)
            for (int a = 0; a < cfg->interface[i].num_altsetting; ++a) {
                const libusb_interface_descriptor& id = cfg->interface[i].altsetting[a];
                if (id.bInterfaceClass == LIBUSB_CLASS_HID) {
                    hid = true;
                    keyboard = keyboard || (id.bInterfaceSubClass == 1 && id.bInterfaceProtocol == 1);
                }
            }
        libusb_free_config_descriptor(cfg);
        if (!hid) continue;
        UsbHidDevice d;
        d.vendor = dd.idVendor;
        d.product = dd.idProduct;
        d.bus = libusb_get_bus_number(dev);
        d.address = libusb_get_device_address(dev);
        d.keyboard = keyboard;
        libusb_device_handle* h = nullptr;
        if (libusb_open(dev, &h) == 0) {
            unsigned char buf[256];
            if (dd.iManufacturer && libusb_get_string_descriptor_ascii(h, dd.iManufacturer, buf, sizeof buf) > 0)
                d.manufacturer = reinterpret_cast<const char*>(buf);
            if (dd.iProduct && libusb_get_string_descriptor_ascii(h, dd.iProduct, buf, sizeof buf) > 0)
                d.name = reinterpret_cast<const char*>(buf);
            libusb_close(h);
        }
        out.push_back(std::move(d));
    }
    if (list) libusb_free_device_list(list, 1);
    libusb_exit(ctx);
    return out;
}

}  // namespace mofrag::hardware
