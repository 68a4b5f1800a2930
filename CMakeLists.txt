cmake_minimum_required(VERSION 3.25)
project(lfsim VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
# Bit-identical output across runs needs IEEE arithmetic: no -ffast-math anywhere.
# -fno-math-errno changes no result (nothing here reads errno after maths; IEEE
# sqrt is exact): GCC then emits sqrtsd without a fallback call to the library.
# -Wno-restrict: GCC 12 reports a false positive inside libstdc++ string code.
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-restrict -fno-fast-math -fno-math-errno)

option(LFSIM_BUILD_TESTS "Build the test suite" ON)
option(LFSIM_BUILD_BENCH "Build the benchmarks" ON)
# libFuzzer harnesses (fuzz/, docs/testing.md, "Fuzzing"; scripts/fuzz.sh configures
# build-fuzz with clang): every library under AddressSanitizer and UBSan with
# libFuzzer's coverage; no tests, no benchmarks.
option(LFSIM_FUZZ "Build the libFuzzer harnesses instead of the tests (clang only)" OFF)
if(LFSIM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LFSIM_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)")
  endif()
  set(LFSIM_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(LFSIM_BUILD_BENCH OFF CACHE BOOL "" FORCE)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -Wno-unknown-warning-option)
  add_link_options(-fsanitize=address,undefined)
endif()

# Precompiled headers (the end of this file says which; CMake adds
# -Winvalid-pch, which says when GCC refuses one). A header included through
# one loses its system-header status, so GCC 12's false positives in
# libstdc++'s string code (-Wstringop-overflow, -Wstringop-overread and
# -Warray-bounds, as -Wrestrict above) would show in our files.
option(LFSIM_PCH "Precompile the common system headers" ON)
if(LFSIM_FUZZ)
  set(LFSIM_PCH OFF)
endif()
if(LFSIM_PCH)
  add_compile_options(-Wno-stringop-overflow -Wno-stringop-overread -Wno-array-bounds)
endif()

# Dependencies: Debian 12 packages only (scripts/install-deps.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc calib3d imgcodecs aruco)
find_package(Ceres 2.1 REQUIRED)
find_package(apriltag 3.3 REQUIRED)
find_package(embree 3.13 REQUIRED)
find_package(OpenImageIO 2.4 REQUIRED)
find_package(flann 1.9 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(pugixml 1.13 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(yaml-cpp 0.7 REQUIRED)
find_package(Threads REQUIRED)
find_package(hwy 1.0 REQUIRED)

# The Python module (python/, docs/python.md): built when Python's development
# files, numpy and pybind11 are found (Debian's python3-dev, python3-numpy,
# pybind11-dev). A Python extension is a shared object, so every library it
# links is compiled position-independent; -fno-semantic-interposition keeps
# the compiler free to inline within the libraries as it does without.
option(LFSIM_PYTHON "Build the Python module when Python and pybind11 are found" ON)
if(LFSIM_PYTHON AND NOT LFSIM_FUZZ)
  find_package(Python3 3.9 COMPONENTS Interpreter Development.Module NumPy)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG QUIET)
  if(Python3_FOUND AND Python3_NumPy_FOUND AND pybind11_FOUND)
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
    add_compile_options(-fno-semantic-interposition)
  else()
    message(STATUS "lfsim: no Python module (needs Python 3 development files, numpy and pybind11: "
                   "scripts/install-deps.sh installs them)")
    set(LFSIM_PYTHON OFF)
  endif()
else()
  set(LFSIM_PYTHON OFF)
endif()

set(LFSIM_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(LFSIM_SCENE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/scenes/data)

# Modules, in dependency order (docs/design.md: dependencies point down, never back up).
add_subdirectory(core)
add_subdirectory(plot)
add_subdirectory(formats)
add_subdirectory(scenes)
add_subdirectory(render)
add_subdirectory(sim)
add_subdirectory(calib)
add_subdirectory(lightfield)
add_subdirectory(report)
add_subdirectory(apps/lfsim)

if(LFSIM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
# After enable_testing(): the module's pytest tests are ctest tests.
if(LFSIM_PYTHON)
  add_subdirectory(python)
endif()
if(LFSIM_FUZZ OR LFSIM_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()
if(LFSIM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Precompiled headers: the system headers that most translation units include,
# parsed once per kind of target instead of once per file. GCC uses one only
# with the code-model flags it was made with (-fPIC for libraries, -fPIE for
# executables) and where every macro defined when it was made is defined the
# same way, so each is made by a target without compile definitions of its
# own: lfsim_core for the libraries, two empty programs for the executables
# (the tests' with GoogleTest). The Highway kernels re-include themselves once
# per SIMD target and are left out. ccache caches such compiles only with
# CCACHE_SLOPPINESS=pch_defines,time_macros.
if(LFSIM_PCH)
  set(lfsim_pch_headers <algorithm> <array> <cmath> <cstdint> <filesystem> <fstream> <functional> <map>
    <memory> <optional> <random> <set> <sstream> <string> <unordered_map> <vector>
    <Eigen/Core> <Eigen/Geometry> <opencv2/core.hpp> <nlohmann/json.hpp>)
  target_precompile_headers(lfsim_core PRIVATE ${lfsim_pch_headers})
  foreach(t lfsim_plot lfsim_formats lfsim_scenes lfsim_render_archive lfsim_sim lfsim_calib lfsim_lightfield
      lfsim_lightfield_emitter_archive lfsim_report lfsim_app_gate)
    target_precompile_headers(${t} REUSE_FROM lfsim_core)
  endforeach()
  add_executable(lfsim_pch_programs EXCLUDE_FROM_ALL cmake/pch_owner.cpp)
  target_link_libraries(lfsim_pch_programs PRIVATE Eigen3::Eigen opencv_core nlohmann_json::nlohmann_json)
  target_precompile_headers(lfsim_pch_programs PRIVATE ${lfsim_pch_headers})
  set(programs lfsim)
  if(TARGET lfsim_bench)
    list(APPEND programs lfsim_bench)
  endif()
  if(LFSIM_BUILD_TESTS)
    get_directory_property(fuzz_targets DIRECTORY fuzz BUILDSYSTEM_TARGETS)
    list(FILTER fuzz_targets INCLUDE REGEX "^fuzz_regression_")
    list(APPEND programs ${fuzz_targets})
  endif()
  foreach(t ${programs})
    target_precompile_headers(${t} REUSE_FROM lfsim_pch_programs)
  endforeach()
  if(LFSIM_BUILD_TESTS)
    target_precompile_headers(lfsim_test_support REUSE_FROM lfsim_core)
    add_executable(lfsim_pch_tests EXCLUDE_FROM_ALL cmake/pch_owner.cpp)
    target_link_libraries(lfsim_pch_tests PRIVATE Eigen3::Eigen opencv_core nlohmann_json::nlohmann_json GTest::gtest)
    target_precompile_headers(lfsim_pch_tests PRIVATE ${lfsim_pch_headers} <gtest/gtest.h>)
    foreach(t test_core test_formats test_plot test_scenes test_render test_sim test_lightfield test_report test_calib)
      if(TARGET ${t})
        target_precompile_headers(${t} REUSE_FROM lfsim_pch_tests)
      endif()
    endforeach()
  endif()
  set_source_files_properties(render/src/aov_kernels.cpp render/src/path_wavefront_kernels.cpp
    lightfield/src/render_simd.cpp DIRECTORY render lightfield PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endif()
