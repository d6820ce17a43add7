# Every tests/<folder>/<name>_test.cc becomes the CTest test "<folder>/<name>_test", linked
# against the library of that module folder (tests/leaderboard -> paw4d::board). Extra
# dependencies or labels: tests/<folder>/CMakeLists.txt may call paw4d_add_test itself for the
# tests it lists in PAW4D_CUSTOM_TESTS (set with PARENT_SCOPE).
get_property(paw4d_folders GLOBAL PROPERTY PAW4D_FOLDERS)
foreach(folder ${paw4d_folders})
  set(dir ${CMAKE_CURRENT_SOURCE_DIR}/${folder})
  if(NOT IS_DIRECTORY ${dir})
    continue()
  endif()
  get_property(library GLOBAL PROPERTY PAW4D_LIBRARY_OF_${folder})
  set(PAW4D_CUSTOM_TESTS "")
  if(EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${folder})
  endif()
  file(GLOB test_sources CONFIGURE_DEPENDS ${dir}/*_test.cc)
  foreach(source ${test_sources})
    get_filename_component(file_name ${source} NAME_WE)
    string(REGEX REPLACE "_test$" "" name ${file_name})
    if(NOT name IN_LIST PAW4D_CUSTOM_TESTS)
      paw4d_add_test(${folder} ${name} SOURCES ${source} DEPS ${library})
    endif()
  endforeach()
endforeach()

# The Python package's tests (tests/python), when the package is built.
if(TARGET paw4d_python)
  add_subdirectory(python)
endif()

# The installed toolkit is usable from another CMake project (find_package(paw4d)).
add_test(NAME install/find_package_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/find_package_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(install/find_package_test PROPERTIES TIMEOUT 600 LABELS install)
