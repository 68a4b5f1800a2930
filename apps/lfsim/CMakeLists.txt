# What the command line and the Python module share: the light-field gate
# (lightfield_gate.h) and verify's other inputs (verify_inputs.h).
add_library(lfsim_app_gate STATIC lightfield_gate.cpp verify_inputs.cpp)
target_include_directories(lfsim_app_gate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lfsim_app_gate PUBLIC lfsim_calib lfsim_lightfield lfsim_formats lfsim_core)
add_executable(lfsim main.cpp lightfield_cli.cpp bench_lightfield_cli.cpp bench_lightfield_study1.cpp
  bench_lightfield_study2.cpp)
target_link_libraries(lfsim PRIVATE lfsim_app_gate lfsim_core lfsim_scenes lfsim_render lfsim_sim lfsim_calib lfsim_lightfield lfsim_lightfield_plugins lfsim_report CLI11::CLI11)
target_compile_definitions(lfsim PRIVATE LFSIM_VERSION="${PROJECT_VERSION}")
