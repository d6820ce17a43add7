# paw4d::core: errors, logging, progress, camera, mesh, images, .anime, npy/npz, JSON
# manifests, atomic writes, hashing, CPU rasteriser. Depends on nothing of ours.
find_package(Git QUIET)
set(PAW4D_GIT_HASH "unknown")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE git_hash OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE git_rc)
  if(git_rc EQUAL 0 AND git_hash)
    set(PAW4D_GIT_HASH ${git_hash})
  endif()
endif()
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.cc.in ${CMAKE_CURRENT_BINARY_DIR}/version.cc @ONLY)

file(GLOB core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
paw4d_add_library(core
  SOURCES ${core_sources} ${CMAKE_CURRENT_BINARY_DIR}/version.cc
  PUBLIC_DEPS Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json opencv_core Threads::Threads
  PRIVATE_DEPS TBB::tbb opencv_imgproc opencv_imgcodecs OpenEXR::OpenEXR assimp::assimp OpenSSL::Crypto PkgConfig::LIBZIP)
