# The Python module `artrack` (pybind11): a package folder artrack/ with the compiled
# _artrack module, the Python half (__init__.py), its stubs (__init__.pyi, py.typed), the
# commands' wrappers (_commands.py) and the batch and report scripts they run (_tools/), laid
# out in the build tree as build/python/artrack/ so that PYTHONPATH=build/python imports it,
# and installed under ARTRACK_PYTHON_INSTALL_DIR (`cmake --install`) or into a wheel
# (`pip install .`: scikit-build-core, pyproject.toml, which sets SKBUILD).
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

pybind11_add_module(_artrack MODULE NO_EXTRAS module.cpp solvers.cpp overlay.cpp bindings.cpp
                    frames.cpp)
target_link_libraries(_artrack PRIVATE artrack_pipeline artrack_warnings ${CMAKE_DL_LIBS})
target_compile_definitions(_artrack PRIVATE ARTRACK_VERSION="${PROJECT_VERSION}")
# pybind11's own headers trip -Wshadow / -Wconversion; they are not ours to fix.
target_compile_options(_artrack PRIVATE -Wno-shadow -Wno-conversion)
set(ARTRACK_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/artrack)
set_target_properties(_artrack PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ARTRACK_PYTHON_PACKAGE_DIR})

# The package's files as they are in the source tree (artrack/...) and the two scripts the
# commands run, copied unchanged from scripts/ (their behaviour is the scripts').
set(ARTRACK_PYTHON_FILES __init__.py __init__.pyi py.typed _commands.py)
set(ARTRACK_PYTHON_TOOLS batch.py report.py)
set(copied "")
foreach(f ${ARTRACK_PYTHON_FILES})
  add_custom_command(
    OUTPUT ${ARTRACK_PYTHON_PACKAGE_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/artrack/${f}
            ${ARTRACK_PYTHON_PACKAGE_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/artrack/${f})
  list(APPEND copied ${ARTRACK_PYTHON_PACKAGE_DIR}/${f})
endforeach()
foreach(f ${ARTRACK_PYTHON_TOOLS})
  add_custom_command(
    OUTPUT ${ARTRACK_PYTHON_PACKAGE_DIR}/_tools/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${PROJECT_SOURCE_DIR}/scripts/${f}
            ${ARTRACK_PYTHON_PACKAGE_DIR}/_tools/${f}
    DEPENDS ${PROJECT_SOURCE_DIR}/scripts/${f})
  list(APPEND copied ${ARTRACK_PYTHON_PACKAGE_DIR}/_tools/${f})
endforeach()
add_custom_target(artrack_python_package ALL DEPENDS ${copied})
add_dependencies(_artrack artrack_python_package)

if(SKBUILD)
  # A wheel: the package at its root, the CLI among the environment's commands (artrack-batch
  # runs it) and the bundled data in the environment's share/artrack, where the CLI finds it
  # from bin/; pyproject.toml installs only this component.
  set(ARTRACK_PYTHON_INSTALL_DIR "." CACHE STRING "Where the package goes, relative to the prefix")
  install(TARGETS artrack RUNTIME DESTINATION ${SKBUILD_SCRIPTS_DIR} COMPONENT python)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/
          DESTINATION ${SKBUILD_DATA_DIR}/${CMAKE_INSTALL_DATADIR}/artrack COMPONENT python)
  # The package lands in <env>/lib/pythonX.Y/site-packages/artrack, the data in <env>/share.
  set(ARTRACK_DATA_FROM_MODULE "../../../../${CMAKE_INSTALL_DATADIR}/artrack")
else()
  # Debian's python3 looks in <prefix>/lib/python3.X/dist-packages (/usr/local by default).
  set(ARTRACK_PYTHON_INSTALL_DIR
      "${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
      CACHE STRING "Where `cmake --install` puts the artrack Python package, relative to the prefix")
  file(RELATIVE_PATH ARTRACK_DATA_FROM_MODULE "/${ARTRACK_PYTHON_INSTALL_DIR}/artrack"
       "/${CMAKE_INSTALL_DATADIR}/artrack")
endif()
# The installed module's data, relative to its own folder (pipeline/data_dir.hpp).
target_compile_definitions(_artrack PRIVATE ARTRACK_DATA_FROM_MODULE="${ARTRACK_DATA_FROM_MODULE}")
install(TARGETS _artrack LIBRARY DESTINATION ${ARTRACK_PYTHON_INSTALL_DIR}/artrack
        COMPONENT python)
list(TRANSFORM ARTRACK_PYTHON_FILES PREPEND artrack/)
install(FILES ${ARTRACK_PYTHON_FILES} DESTINATION ${ARTRACK_PYTHON_INSTALL_DIR}/artrack
        COMPONENT python)
list(TRANSFORM ARTRACK_PYTHON_TOOLS PREPEND ${PROJECT_SOURCE_DIR}/scripts/)
install(FILES ${ARTRACK_PYTHON_TOOLS} DESTINATION ${ARTRACK_PYTHON_INSTALL_DIR}/artrack/_tools
        COMPONENT python)
