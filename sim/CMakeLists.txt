file(GLOB LFSIM_SIM_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(lfsim_sim ${LFSIM_SIM_SOURCES})
target_include_directories(lfsim_sim PUBLIC include PRIVATE src)
target_link_libraries(lfsim_sim
  PUBLIC lfsim_core lfsim_formats lfsim_scenes lfsim_render
  PRIVATE yaml-cpp TBB::tbb)
target_compile_definitions(lfsim_sim PUBLIC LFSIM_RIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/rigs")
target_compile_definitions(lfsim_sim PRIVATE LFSIM_VERSION="${PROJECT_VERSION}")
