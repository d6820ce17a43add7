# paw4d::recon: differentiable rendering, losses, the ORMA fitting engine and pipeline; paw4d-recon.
# Every reconstruct/*.cc except main.cc and cmd_*.cc is the library; paw4d-recon is main.cc plus
# the cmd_*.cc command files (each defines one Add<Name>Command of commands.h).
file(GLOB recon_all CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
file(GLOB recon_commands CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
set(recon_sources ${recon_all})
list(REMOVE_ITEM recon_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cc ${recon_commands})
paw4d_add_library(recon
  SOURCES ${recon_sources}
  PUBLIC_DEPS paw4d::core paw4d::formats paw4d::model
  PRIVATE_DEPS TBB::tbb opencv_imgproc opencv_imgcodecs paw4d::geometry)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  paw4d_add_executable(paw4d-recon SOURCES main.cc ${recon_commands} DEPS paw4d::recon)
endif()
