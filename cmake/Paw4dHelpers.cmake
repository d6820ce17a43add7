# Helpers that give every module the same warnings, sanitizers, naming and install rules.
include(GNUInstallDirs)

# -Wshadow=local and -Wno-restrict are GCC spellings; clang (the fuzz build) does not know them.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(PAW4D_WARNINGS -Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor -Wcast-align
      -Woverloaded-virtual -Wimplicit-fallthrough -Wno-restrict)
else()
  set(PAW4D_WARNINGS -Wall -Wextra -Wpedantic -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual
      -Wimplicit-fallthrough)
endif()
if(PAW4D_WERROR)
  list(APPEND PAW4D_WARNINGS -Werror)
endif()

if(PAW4D_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PAW4D_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # Coverage for libFuzzer in every library; the fuzz_<name> binaries add -fsanitize=fuzzer.
  set(PAW4D_SANITIZER_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
      -fno-omit-frame-pointer -gline-tables-only)
elseif(PAW4D_SANITIZE STREQUAL "address")
  set(PAW4D_SANITIZER_FLAGS -fsanitize=address -fno-omit-frame-pointer)
elseif(PAW4D_SANITIZE STREQUAL "undefined")
  set(PAW4D_SANITIZER_FLAGS -fsanitize=undefined -fno-sanitize-recover=undefined)
elseif(NOT PAW4D_SANITIZE STREQUAL "")
  message(FATAL_ERROR "PAW4D_SANITIZE must be 'address', 'undefined' or empty, not '${PAW4D_SANITIZE}'")
endif()

function(paw4d_target_defaults target)
  target_compile_options(${target} PRIVATE ${PAW4D_WARNINGS} ${PAW4D_SANITIZER_FLAGS})
  target_link_options(${target} PRIVATE ${PAW4D_SANITIZER_FLAGS})
endfunction()

# paw4d_add_library(<module> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates paw4d_<module> with the alias paw4d::<module>; headers are included as
# "<module>/<header>.h" from the source tree and from <prefix>/include/paw4d once installed.
function(paw4d_add_library module)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target paw4d_${module})
  add_library(${target} ${ARG_SOURCES})
  add_library(paw4d::${module} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${module} OUTPUT_NAME paw4d_${module})
  target_include_directories(${target} PUBLIC
      $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/paw4d>)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  paw4d_target_defaults(${target})
  set_property(GLOBAL APPEND PROPERTY PAW4D_LIBRARIES ${target})
  set_property(GLOBAL APPEND PROPERTY PAW4D_MODULES ${module})
  # Tests mirror the module folders (tests/<folder>/): remember which library a folder holds.
  get_filename_component(folder ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  set_property(GLOBAL APPEND PROPERTY PAW4D_FOLDERS ${folder})
  set_property(GLOBAL PROPERTY PAW4D_LIBRARY_OF_${folder} paw4d::${module})
endfunction()

# paw4d_add_executable(<name> SOURCES ... DEPS ...): a command-line tool, installed to bin/.
function(paw4d_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} paw4d_cli)
  paw4d_target_defaults(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  set_property(GLOBAL APPEND PROPERTY PAW4D_EXECUTABLES ${name})
endfunction()

# paw4d_add_test(<folder> <name> SOURCES ... [DEPS ...] [LABELS ...])
# Registers the GoogleTest binary as the CTest test "<folder>/<name>_test" (folder = the module
# folder, e.g. dataset_gen, leaderboard).
function(paw4d_add_test module name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  set(target ${module}_${name}_test)
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} paw4d_cli GTest::gtest GTest::gtest_main)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  paw4d_target_defaults(${target})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  add_test(NAME ${module}/${name}_test COMMAND ${target})
  set_tests_properties(${module}/${name}_test PROPERTIES
      TIMEOUT ${ARG_TIMEOUT} LABELS "${module};${ARG_LABELS}"
      ENVIRONMENT "PAW4D_SOURCE_DIR=${PROJECT_SOURCE_DIR};PAW4D_BINARY_DIR=${PROJECT_BINARY_DIR};PAW4D_SYSTEM_PYTHON=${PAW4D_SYSTEM_PYTHON};PAW4D_BLENDER=${PAW4D_BLENDER}")
endfunction()
