# Asio is header-only (libasio-dev); standalone mode, no Boost.
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
# Audio capture goes straight to ALSA's C library (libasound2-dev).
pkg_check_modules(ALSA REQUIRED IMPORTED_TARGET alsa)
mofrag_module(capture PUBLIC mofrag::core mofrag::replay PRIVATE nlohmann_json::nlohmann_json PkgConfig::ALSA)
target_include_directories(mofrag_capture SYSTEM PRIVATE ${ASIO_INCLUDE_DIR})
target_compile_definitions(mofrag_capture PRIVATE ASIO_STANDALONE ASIO_NO_DEPRECATED)
