pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
find_package(tinyobjloader REQUIRED)
mofrag_module(replay PUBLIC mofrag::core PRIVATE nlohmann_json::nlohmann_json PkgConfig::SNDFILE tinyobjloader::tinyobjloader_double)
