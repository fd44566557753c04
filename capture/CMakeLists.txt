# Asio is header-only (libasio-dev); standalone mode, no Boost.
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
mofrag_module(capture PUBLIC mofrag::core mofrag::replay PRIVATE nlohmann_json::nlohmann_json)
target_include_directories(mofrag_capture SYSTEM PRIVATE ${ASIO_INCLUDE_DIR})
target_compile_definitions(mofrag_capture PRIVATE ASIO_STANDALONE ASIO_NO_DEPRECATED)
