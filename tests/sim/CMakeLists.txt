# test_sim: the synthetic actor; sim_rig_snapshot: a software-rendered picture of a rig pose.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(srcs)
  mofrag_test(test_sim SOURCES ${srcs} LIBS mofrag::sim)
endif()
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(sim_rig_snapshot rig_snapshot.cpp)
target_link_libraries(sim_rig_snapshot PRIVATE mofrag::sim opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(sim_rig_snapshot SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
