pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(LIBV4L2 REQUIRED IMPORTED_TARGET libv4l2)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
mofrag_module(hardware PUBLIC mofrag::core mofrag::replay PRIVATE nlohmann_json::nlohmann_json PkgConfig::LIBUSB PkgConfig::LIBV4L2
              ${OpenCV_LIBS})
target_include_directories(mofrag_hardware SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
