# Asio is header-only (libasio-dev); standalone mode, no Boost.
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
mofrag_module(stream PUBLIC mofrag::core)
target_include_directories(mofrag_stream SYSTEM PRIVATE ${ASIO_INCLUDE_DIR})
target_compile_definitions(mofrag_stream PRIVATE ASIO_STANDALONE ASIO_NO_DEPRECATED)
