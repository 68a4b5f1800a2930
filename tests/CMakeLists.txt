include(GoogleTest)
# OFF: the test executables build without the lfsim binary (their tests that run
# it then fail); scripts/sanitize.sh uses it to test one module without the rest.
option(LFSIM_TESTS_NEED_BINARY "Each test executable depends on the lfsim binary" ON)
add_subdirectory(support)
# One test executable per module folder; each file is a translation unit.
function(lfsim_test_dir dir)
  file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(test_${dir} ${srcs})
  target_link_libraries(test_${dir} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_include_directories(test_${dir} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
  target_compile_definitions(test_${dir} PRIVATE
    LFSIM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    LFSIM_BINARY="$<TARGET_FILE:lfsim>")
  if(LFSIM_TESTS_NEED_BINARY)
    add_dependencies(test_${dir} lfsim)
  endif()
  # Suites named *Slow run for minutes: ctest label `slow` (ctest -LE slow leaves them out).
  gtest_discover_tests(test_${dir} TEST_FILTER "-*Slow.*" DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
  gtest_discover_tests(test_${dir} TEST_FILTER "*Slow.*" DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS slow)
endfunction()

lfsim_test_dir(core lfsim_core opencv_core opencv_calib3d opencv_aruco)
lfsim_test_dir(formats lfsim_formats lfsim_core)
lfsim_test_dir(plot lfsim_plot lfsim_core pugixml::pugixml)
lfsim_test_dir(scenes lfsim_scenes opencv_core opencv_aruco)
lfsim_test_dir(render lfsim_render lfsim_scenes lfsim_core opencv_core opencv_calib3d opencv_imgproc opencv_imgcodecs
  apriltag::apriltag)
lfsim_test_dir(sim lfsim_sim lfsim_render lfsim_scenes lfsim_core opencv_core opencv_calib3d opencv_imgproc opencv_aruco yaml-cpp
  apriltag::apriltag)
lfsim_test_dir(lightfield lfsim_lightfield_plugins lfsim_lightfield lfsim_plot lfsim_formats lfsim_render lfsim_core opencv_core opencv_imgproc opencv_imgcodecs TBB::tbb)
lfsim_test_dir(report lfsim_report lfsim_plot lfsim_sim lfsim_lightfield lfsim_render lfsim_scenes lfsim_calib
  lfsim_formats lfsim_core pugixml::pugixml opencv_core opencv_imgproc opencv_imgcodecs)
# path_batched_test (render) and simd_kernel_test (lightfield) run their SIMD
# kernels on each Highway target in turn.
target_link_libraries(test_render PRIVATE hwy::hwy)
target_link_libraries(test_lightfield PRIVATE hwy::hwy)
# calib unit tests: no renderer, no lfsim binary (images come from the test
# synthesiser, tests/support/synth.h), so `ninja test_calib` builds only core,
# scenes, calib and the support library.
file(GLOB calib_srcs CONFIGURE_DEPENDS calib/*.cpp)
add_executable(test_calib ${calib_srcs})
target_link_libraries(test_calib PRIVATE lfsim_test_support lfsim_calib lfsim_scenes lfsim_core opencv_core
  opencv_calib3d opencv_imgproc opencv_imgcodecs opencv_aruco apriltag::apriltag Ceres::ceres TBB::tbb GTest::gtest
  GTest::gtest_main)
target_include_directories(test_calib PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_compile_definitions(test_calib PRIVATE LFSIM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
gtest_discover_tests(test_calib DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
