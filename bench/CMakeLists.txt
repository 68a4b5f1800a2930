file(GLOB LFSIM_BENCH_SOURCES CONFIGURE_DEPENDS *.cpp)
if(LFSIM_BENCH_SOURCES)
  # bench_calib.cpp writes its datasets with the test-only image synthesiser
  # (tests/support/synth_dataset.h), a library of its own that the tests
  # define when they are built.
  if(NOT TARGET lfsim_test_support)
    add_subdirectory(${PROJECT_SOURCE_DIR}/tests/support ${PROJECT_BINARY_DIR}/tests/support)
  endif()
  add_executable(lfsim_bench ${LFSIM_BENCH_SOURCES})
  target_link_libraries(lfsim_bench PRIVATE lfsim_test_support lfsim_lightfield lfsim_formats lfsim_sim lfsim_render lfsim_calib lfsim_scenes
    lfsim_core apriltag::apriltag opencv_core opencv_imgcodecs embree TBB::tbb benchmark::benchmark)
endif()
