# The paw4d Python package (pybind11 over the toolkit's libraries), for the interpreter given by
# Python_EXECUTABLE (default: Debian's /usr/bin/python3, the one with numpy/scipy).
#   build tree:   PYTHONPATH=<build>/python python3 -c "import paw4d"
#   installed:    cmake --install <build> [--component python] puts paw4d/ into <prefix>/${PAW4D_PYTHON_INSTALL_DIR}
#                 (/usr/local/lib/python3.X/dist-packages on Debian: on sys.path as is).
if(NOT Python_EXECUTABLE AND PAW4D_SYSTEM_PYTHON)
  set(Python_EXECUTABLE ${PAW4D_SYSTEM_PYTHON} CACHE FILEPATH "Interpreter the paw4d Python package is built for")
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "pybind11 or the Python headers not found: the paw4d Python package is skipped "
                 "(scripts/install-deps.sh installs pybind11-dev python3-pybind11)")
  return()
endif()

pybind11_add_module(paw4d_python MODULE NO_EXTRAS
    src/module.cc src/convert.cc src/errors.cc src/kernels.cc src/io.cc src/evaluate.cc)
target_link_libraries(paw4d_python PRIVATE paw4d::eval paw4d::formats paw4d::geometry paw4d::core TBB::tbb opencv_imgproc)
target_include_directories(paw4d_python PRIVATE ${PROJECT_SOURCE_DIR})
paw4d_target_defaults(paw4d_python)
set(package_dir ${PROJECT_BINARY_DIR}/python/paw4d)
set_target_properties(paw4d_python PROPERTIES OUTPUT_NAME _paw4d LIBRARY_OUTPUT_DIRECTORY ${package_dir})

# The pure-Python modules, stubs and marker are copied next to the extension (configure_file
# re-runs when a source changes, so `make` keeps build/python/paw4d current).
file(GLOB package_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/paw4d/*.py ${CMAKE_CURRENT_SOURCE_DIR}/paw4d/*.pyi
     ${CMAKE_CURRENT_SOURCE_DIR}/paw4d/py.typed)
foreach(file ${package_files})
  get_filename_component(name ${file} NAME)
  configure_file(${file} ${package_dir}/${name} COPYONLY)
endforeach()
set(PAW4D_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "PYTHONPATH of the built paw4d package")

execute_process(
    COMMAND ${Python_EXECUTABLE} -c
        "import sysconfig, sys; p = sysconfig.get_path('platlib'); b = sys.prefix + '/local' if p.startswith(sys.prefix + '/local/') else sys.prefix; import os; print(os.path.relpath(p, b))"
    OUTPUT_VARIABLE default_python_dir OUTPUT_STRIP_TRAILING_WHITESPACE)
set(PAW4D_PYTHON_INSTALL_DIR ${default_python_dir} CACHE STRING
    "Where `cmake --install` puts the paw4d package, relative to CMAKE_INSTALL_PREFIX")
install(TARGETS paw4d_python LIBRARY DESTINATION ${PAW4D_PYTHON_INSTALL_DIR}/paw4d COMPONENT python)
install(FILES ${package_files} DESTINATION ${PAW4D_PYTHON_INSTALL_DIR}/paw4d COMPONENT python)
