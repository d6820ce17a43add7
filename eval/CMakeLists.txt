# paw4d::eval: metrics, alignment, protocol, results, and the paw4d-eval command.
# OpenVDB (voxel IoU3D) and TBB are private: nothing outside eval sees them.
if(NOT TARGET OpenVDB::openvdb)
  message(FATAL_ERROR "paw4d::eval needs OpenVDB (Debian: libopenvdb-dev); see scripts/install-deps.sh")
endif()
paw4d_add_library(eval
  SOURCES kdtree.cc chamfer.cc winding.cc iou3d.cc alignment.cc icp.cc image_metrics.cc
          prediction.cc evaluate.cc
  PUBLIC_DEPS paw4d::core
  PRIVATE_DEPS OpenVDB::openvdb TBB::tbb opencv_imgproc)
paw4d_add_executable(paw4d-eval SOURCES main.cc DEPS paw4d::eval)
