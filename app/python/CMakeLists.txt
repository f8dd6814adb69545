# The Python module `artrack` (pybind11): a package folder artrack/ with the compiled
# _artrack module and __init__.py, laid out in the build tree as build/python/artrack/ so that
# PYTHONPATH=build/python imports it, and installed under ARTRACK_PYTHON_INSTALL_DIR.
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

pybind11_add_module(_artrack MODULE NO_EXTRAS module.cpp)
target_link_libraries(_artrack PRIVATE artrack_app artrack_warnings)
target_compile_definitions(_artrack PRIVATE ARTRACK_VERSION="${PROJECT_VERSION}")
# pybind11's own headers trip -Wshadow / -Wconversion; they are not ours to fix.
target_compile_options(_artrack PRIVATE -Wno-shadow -Wno-conversion)
set(ARTRACK_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/artrack)
set_target_properties(_artrack PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ARTRACK_PYTHON_PACKAGE_DIR})
add_custom_command(
  OUTPUT ${ARTRACK_PYTHON_PACKAGE_DIR}/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/artrack/__init__.py
          ${ARTRACK_PYTHON_PACKAGE_DIR}/__init__.py
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/artrack/__init__.py)
add_custom_target(artrack_python_package ALL DEPENDS ${ARTRACK_PYTHON_PACKAGE_DIR}/__init__.py)
add_dependencies(_artrack artrack_python_package)

# Debian's python3 looks in <prefix>/lib/python3.X/dist-packages (/usr/local by default).
set(ARTRACK_PYTHON_INSTALL_DIR
    "${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where `cmake --install` puts the artrack Python package, relative to the prefix")
install(TARGETS _artrack LIBRARY DESTINATION ${ARTRACK_PYTHON_INSTALL_DIR}/artrack
        COMPONENT python)
install(FILES artrack/__init__.py DESTINATION ${ARTRACK_PYTHON_INSTALL_DIR}/artrack
        COMPONENT python)
