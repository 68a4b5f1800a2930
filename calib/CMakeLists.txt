# calib: detection, PnP, bundle adjustment, mirror facets, verification.
# Depends on core and formats only (docs/design.md): it must run on real photos without the renderer.
# libdeflate: the overlay PNGs' compression (src/png_writer.cpp) and the dataset PNGs' inflation
# (src/png_reader.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
file(GLOB LFSIM_CALIB_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(lfsim_calib ${LFSIM_CALIB_SOURCES})
target_include_directories(lfsim_calib PUBLIC include PRIVATE src)
target_link_libraries(lfsim_calib
  PUBLIC lfsim_core lfsim_formats opencv_core
  PRIVATE lfsim_plot opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_aruco apriltag::apriltag Ceres::ceres TBB::tbb
  OpenImageIO::OpenImageIO PkgConfig::LIBDEFLATE)
