cmake_minimum_required(VERSION 3.20)
project(paw4d VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Benchmark and evaluation toolkit for monocular 4D reconstruction of quadrupeds")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PAW4D_BUILD_TESTS "Build the unit and integration tests" ON)
option(PAW4D_BUILD_BENCH "Build the Google Benchmark kernels in bench/" ON)
option(PAW4D_WERROR "Treat compiler warnings as errors" OFF)
set(PAW4D_SANITIZE "" CACHE STRING "Build with a sanitizer: address | undefined | (empty)")
set_property(CACHE PAW4D_SANITIZE PROPERTY STRINGS "" address undefined)
# libFuzzer targets of every reader (fuzz/, docs/reliability.md): needs clang and
# libfuzzer-14-dev; instruments every library with ASan + UBSan. `make fuzz` configures it.
option(PAW4D_FUZZ "Build the libFuzzer targets in fuzz/ (clang, ASan + UBSan)" OFF)

# A dependency cycle between module libraries is a configure-time error.
set_property(GLOBAL PROPERTY GLOBAL_DEPENDS_NO_CYCLES ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(Paw4dDependencies)
include(Paw4dHelpers)

if(PAW4D_BUILD_TESTS)
  enable_testing()
endif()

# Modules, bottom to top (see docs/architecture.md). A module only links modules above it.
add_subdirectory(core)
# The command-line framework of the tools (not a library of the installed package).
add_subdirectory(cli)
foreach(module geometry formats model eval dataset_gen baselines_io reconstruct leaderboard)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
# The Python package binds the libraries above (python/CMakeLists.txt).
option(PAW4D_BUILD_PYTHON "Build the paw4d Python package (pybind11)" ON)
if(PAW4D_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(PAW4D_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(PAW4D_BUILD_TESTS OR PAW4D_FUZZ)
  add_subdirectory(fuzz)
endif()
if(PAW4D_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

include(Paw4dInstall)
