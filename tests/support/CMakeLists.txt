# lfsim_test_support: the test-only image synthesiser (synth.h) and the
# dataset writer built on it (synth_dataset.h), independent of lfsim's
# renderer. Linked by test_calib and by lfsim_bench (bench_calib.cpp writes
# its datasets with it); it needs no renderer, so neither pulls Embree in.
add_library(lfsim_test_support STATIC synth.cpp synth_dataset.cpp)
target_include_directories(lfsim_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lfsim_test_support
  PUBLIC lfsim_calib lfsim_formats lfsim_core
  PRIVATE lfsim_scenes opencv_imgcodecs)
