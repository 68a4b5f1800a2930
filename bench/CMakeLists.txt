file(GLOB LFSIM_BENCH_SOURCES CONFIGURE_DEPENDS *.cpp)
if(LFSIM_BENCH_SOURCES)
  # bench_calib.cpp writes its datasets with the test-only image synthesiser
  # (tests/calib/synth.h), so its two sources are compiled in here.
  add_executable(lfsim_bench ${LFSIM_BENCH_SOURCES}
    ${CMAKE_CURRENT_SOURCE_DIR}/../tests/calib/synth.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/../tests/calib/synth_dataset.cpp)
  target_include_directories(lfsim_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../tests/calib)
  target_link_libraries(lfsim_bench PRIVATE lfsim_sim lfsim_render lfsim_calib lfsim_scenes lfsim_core
    apriltag::apriltag opencv_core opencv_imgcodecs embree TBB::tbb benchmark::benchmark)
endif()
