# The paw4d Python package's pytest suites (Debian python3-pytest), one CTest test per file:
# "python/<file>" runs `python3 -m pytest tests/python/<file>` against build/python.
file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(test_file ${python_tests})
  get_filename_component(name ${test_file} NAME_WE)
  add_test(NAME python/${name}
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test_file}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python/${name} PROPERTIES TIMEOUT 900 LABELS "python"
      ENVIRONMENT "PYTHONPATH=${PAW4D_PYTHON_PACKAGE_DIR};PYTHONDONTWRITEBYTECODE=1;PAW4D_SOURCE_DIR=${PROJECT_SOURCE_DIR};PAW4D_BINARY_DIR=${PROJECT_BINARY_DIR};PAW4D_PYTHON_INSTALL_DIR=${PAW4D_PYTHON_INSTALL_DIR}")
endforeach()
