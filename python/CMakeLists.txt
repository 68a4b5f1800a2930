# `import lfsim` (docs/python.md): the module lands in <build>/python, which
# PYTHONPATH can name; `cmake --install` puts it in LFSIM_PYTHON_INSTALL_DIR.
# NO_EXTRAS: no link-time optimisation and no strip: the module only
# forwards to the libraries, and LTO's serial link only adds build time.
pybind11_add_module(lfsim_python NO_EXTRAS lfsim_python.cpp)
set_target_properties(lfsim_python PROPERTIES OUTPUT_NAME lfsim LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(lfsim_python PRIVATE lfsim_app_gate lfsim_core lfsim_formats lfsim_scenes lfsim_render lfsim_sim
  lfsim_calib lfsim_lightfield lfsim_lightfield_plugins)
target_compile_definitions(lfsim_python PRIVATE LFSIM_VERSION="${PROJECT_VERSION}")
# Debian's layout for a prefix of /usr/local: /usr/local/lib/python3/dist-packages.
set(LFSIM_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
  "Where `cmake --install` puts the Python module, relative to the prefix (or absolute)")
install(TARGETS lfsim_python LIBRARY DESTINATION ${LFSIM_PYTHON_INSTALL_DIR})

# tests/python (pytest) with this module: one ctest test per file.
if(LFSIM_BUILD_TESTS)
  file(GLOB LFSIM_PYTHON_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/python/test_*.py)
  foreach(test_file ${LFSIM_PYTHON_TESTS})
    get_filename_component(name ${test_file} NAME_WE)
    add_test(NAME Python.${name}
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test_file}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/tests/python)
    set_tests_properties(Python.${name} PROPERTIES
      ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1" TIMEOUT 600)
  endforeach()
endif()
