# report: `lfsim report`, speed against error from the render to the light
# field. The top of the module order: it runs render, sim, calib and
# lightfield and draws with plot (docs/design.md).
file(GLOB LFSIM_REPORT_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(lfsim_report ${LFSIM_REPORT_SOURCES})
target_include_directories(lfsim_report PUBLIC include PRIVATE src)
target_link_libraries(lfsim_report
  PUBLIC lfsim_core
  PRIVATE lfsim_plot lfsim_formats lfsim_scenes lfsim_render lfsim_sim lfsim_calib lfsim_lightfield
  opencv_core opencv_imgproc opencv_imgcodecs TBB::tbb hwy::hwy)
target_compile_definitions(lfsim_report PRIVATE LFSIM_VERSION="${PROJECT_VERSION}"
  LFSIM_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
