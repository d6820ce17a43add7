# Every find_package of the project lives here. All come from Debian packages
# (scripts/install-deps.sh installs them).
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d)
find_package(OpenEXR REQUIRED)
find_package(assimp REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)

# Implicit modelling and voxel export (private to geometry and eval): OpenVDB level sets,
# volumeToMesh, .vdb files; CGAL Surface_mesh_simplification and Polygon_mesh_processing.
include(${CMAKE_CURRENT_LIST_DIR}/Paw4dOpenVDB.cmake)
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL 5.4 REQUIRED)

if(PAW4D_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(PAW4D_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(NOT benchmark_FOUND)
    message(STATUS "Google Benchmark not found: bench/ is skipped")
    set(PAW4D_BUILD_BENCH OFF)
  endif()
endif()

find_program(PAW4D_BLENDER blender)
find_program(PAW4D_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)

# Rebuilds are much faster with ccache; used when installed and no launcher was chosen.
find_program(PAW4D_CCACHE ccache)
if(PAW4D_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${PAW4D_CCACHE})
endif()
find_program(PAW4D_CHROMIUM NAMES chromium chromium-browser)
find_program(PAW4D_PDFLATEX pdflatex)
