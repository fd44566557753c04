pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
find_package(tinyobjloader REQUIRED)
mofrag_module(replay PUBLIC mofrag::core nlohmann_json::nlohmann_json PRIVATE PkgConfig::SNDFILE tinyobjloader::tinyobjloader_double)
