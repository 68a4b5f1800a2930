# plot: gnuplot-drawn figures (SVG for the report, PNG for verify). On core
# only, so that calib can draw its verification plots without the renderer.
file(GLOB LFSIM_PLOT_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(lfsim_plot ${LFSIM_PLOT_SOURCES})
target_include_directories(lfsim_plot PUBLIC include PRIVATE src)
target_link_libraries(lfsim_plot PUBLIC lfsim_core)
