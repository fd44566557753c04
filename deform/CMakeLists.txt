find_package(OpenCV REQUIRED COMPONENTS core imgproc flann)
mofrag_module(deform PUBLIC mofrag::core PRIVATE mofrag::geometry ${OpenCV_LIBS})
if(OpenMP_CXX_FOUND)
  target_link_libraries(mofrag_deform PRIVATE OpenMP::OpenMP_CXX)
endif()
# Lets the per-vertex reconstruction loop vectorise (sqrt without errno).
target_compile_options(mofrag_deform PRIVATE -fno-math-errno)
