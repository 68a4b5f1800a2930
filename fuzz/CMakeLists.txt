# Fuzz harnesses, one per input kind (docs/testing.md, "Fuzzing"). Each harness file
# defines LLVMFuzzerTestOneInput and is built one of two ways:
#  - LFSIM_FUZZ (clang, its own build folder; scripts/fuzz.sh): fuzz_<name>,
#    a libFuzzer executable under AddressSanitizer and UBSan;
#  - the normal build with tests: fuzz_regression_<name>, the same harness
#    with regression_main.cpp, and the ctest case fuzz_<name>, which runs every
#    file of corpus/<name>/ (the seeds and every finding) through it once.
set(LFSIM_FUZZ_HARNESSES
  scene_xml rig_yaml dataset_json truth_json calibration_json mesh_ply mesh_obj mesh_serialized image)

function(lfsim_fuzz_target target name)
  target_sources(${target} PRIVATE fuzz_${name}.cpp)
  if(name STREQUAL "scene_xml")
    target_link_libraries(${target} PRIVATE lfsim_scenes)
  elseif(name STREQUAL "rig_yaml")
    target_link_libraries(${target} PRIVATE lfsim_sim)
  elseif(name MATCHES "_json$")
    target_link_libraries(${target} PRIVATE lfsim_formats)
  elseif(name MATCHES "^mesh_")
    target_link_libraries(${target} PRIVATE lfsim_render_archive)
  elseif(name STREQUAL "image")
    target_link_libraries(${target} PRIVATE lfsim_render_archive)
    if(LFSIM_FUZZ)
      # Only the image readers of calib: the fuzz build compiles none of its estimators.
      target_sources(${target} PRIVATE ${LFSIM_SOURCE_DIR}/calib/src/dataset.cpp)
      target_include_directories(${target} PRIVATE ${LFSIM_SOURCE_DIR}/calib/include)
      target_link_libraries(${target} PRIVATE lfsim_formats opencv_imgcodecs opencv_imgproc OpenImageIO::OpenImageIO)
    else()
      target_link_libraries(${target} PRIVATE lfsim_calib)
    endif()
  endif()
endfunction()

if(LFSIM_FUZZ)
  add_custom_target(fuzz_all)
  foreach(h ${LFSIM_FUZZ_HARNESSES})
    add_executable(fuzz_${h})
    lfsim_fuzz_target(fuzz_${h} ${h})
    target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzz_all fuzz_${h})
  endforeach()
else()
  foreach(h ${LFSIM_FUZZ_HARNESSES})
    add_executable(fuzz_regression_${h} regression_main.cpp)
    lfsim_fuzz_target(fuzz_regression_${h} ${h})
    add_test(NAME fuzz_${h} COMMAND fuzz_regression_${h} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h})
    set_tests_properties(fuzz_${h} PROPERTIES TIMEOUT 120 LABELS fuzz)
  endforeach()
endif()
