# formats: typed readers and writers of dataset.json, truth.json,
# calibration.json and verification.json (docs/design.md "Files between
# modules"). The only code that parses or writes them; depends on core only.
file(GLOB LFSIM_FORMATS_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(lfsim_formats ${LFSIM_FORMATS_SOURCES})
target_include_directories(lfsim_formats PUBLIC include PRIVATE src)
target_link_libraries(lfsim_formats PUBLIC lfsim_core PRIVATE TBB::tbb)
