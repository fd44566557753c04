find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
mofrag_module(bind PUBLIC mofrag::core mofrag::replay mofrag::deform PRIVATE mofrag::geometry nlohmann_json::nlohmann_json
              ${OpenCV_LIBS})
if(OpenMP_CXX_FOUND)
  target_link_libraries(mofrag_bind PRIVATE OpenMP::OpenMP_CXX)
endif()
