# paw4d::recon: differentiable rendering, losses and the ORMA fitting engine; paw4d-recon.
file(GLOB recon_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM recon_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
paw4d_add_library(recon
  SOURCES ${recon_sources}
  PUBLIC_DEPS paw4d::core paw4d::model
  PRIVATE_DEPS TBB::tbb opencv_imgproc opencv_imgcodecs paw4d::geometry paw4d::formats)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  paw4d_add_executable(paw4d-recon SOURCES main.cc DEPS paw4d::recon)
endif()
