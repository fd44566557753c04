pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
mofrag_module(hardware PUBLIC mofrag::core PRIVATE nlohmann_json::nlohmann_json PkgConfig::LIBUSB)
