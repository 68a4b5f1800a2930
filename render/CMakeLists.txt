file(GLOB_RECURSE LFSIM_RENDER_SOURCES CONFIGURE_DEPENDS src/*.cpp)
find_package(ZLIB REQUIRED)  # serialized meshes
# The code lives in a static archive; lfsim_render is what other targets link.
add_library(lfsim_render_archive STATIC ${LFSIM_RENDER_SOURCES})
target_include_directories(lfsim_render_archive PUBLIC include PRIVATE src)
target_link_libraries(lfsim_render_archive
  PUBLIC lfsim_core lfsim_scenes embree TBB::tbb
  PRIVATE OpenImageIO::OpenImageIO ZLIB::ZLIB)
# Each plugin file registers itself through a static object nothing refers
# to (registry.h, LFSIM_EXPORT_PLUGIN), which the linker would drop from a
# static archive: every executable links the archive whole.
add_library(lfsim_render INTERFACE)
target_link_libraries(lfsim_render INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,lfsim_render_archive>")
# The batched path tracer's kernels (src/path_wavefront_kernels.cpp):
# Highway's vector types and run-time dispatch between SSE4, AVX2 and
# AVX-512.
target_link_libraries(lfsim_render_archive PRIVATE hwy::hwy)
# The aov pass's kernels (src/aov_kernels.cpp) are exact: no fused
# multiply-adds on the targets that have them.
set_source_files_properties(src/aov_kernels.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
