# lightfield: light slabs (planes, build, storage), camera-plane index,
# novel-view rendering and evaluation (docs/lightfield.md). On core, formats
# and render (docs/design.md); calib stays free of it and it of calib.
file(GLOB LFSIM_LIGHTFIELD_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(lfsim_lightfield ${LFSIM_LIGHTFIELD_SOURCES})
target_include_directories(lfsim_lightfield PUBLIC include PRIVATE src)
target_link_libraries(lfsim_lightfield
  PUBLIC lfsim_core lfsim_formats
  PRIVATE lfsim_render lfsim_plot opencv_core opencv_imgproc opencv_imgcodecs TBB::tbb flann::flann_cpp lz4)
target_compile_definitions(lfsim_lightfield PRIVATE LFSIM_VERSION="${PROJECT_VERSION}")
# The quadrilinear kernel's SIMD version (Highway, runtime dispatch) must
# round every multiply and add on its own to equal the scalar kernel bit for
# bit: no contraction into fused multiply-adds in either.
target_link_libraries(lfsim_lightfield PRIVATE hwy::hwy)
set_source_files_properties(src/render.cpp src/render_simd.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# Highway leaves AVX-512 with VBMI (Ice Lake, Zen 4) out unless asked: its
# byte permutes decode sRGB faster than gathers.
set_source_files_properties(src/render_simd.cpp PROPERTIES COMPILE_DEFINITIONS HWY_WANT_AVX3_DL)
# The light-field emitter (src/emitters) registers itself in render's plugin
# registry through a static object nothing refers to (render/registry.h):
# like render's plugins it lives in an archive that executables link whole,
# through lfsim_lightfield_plugins.
add_library(lfsim_lightfield_emitter_archive STATIC src/emitters/lightfield.cpp)
target_link_libraries(lfsim_lightfield_emitter_archive PRIVATE lfsim_lightfield lfsim_render)
add_library(lfsim_lightfield_plugins INTERFACE)
target_link_libraries(lfsim_lightfield_plugins INTERFACE
  "$<LINK_LIBRARY:WHOLE_ARCHIVE,lfsim_lightfield_emitter_archive>" lfsim_lightfield)
