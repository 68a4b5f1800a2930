file(GLOB LFSIM_CORE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(lfsim_core ${LFSIM_CORE_SOURCES})
target_include_directories(lfsim_core PUBLIC include)
target_link_libraries(lfsim_core
  PUBLIC Eigen3::Eigen opencv_core nlohmann_json::nlohmann_json
  PRIVATE apriltag::apriltag opencv_aruco)
