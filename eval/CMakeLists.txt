# paw4d::eval: metrics, alignment, protocol, results, and the paw4d-eval command.
# TBB is private: nothing outside eval sees it. (IoU3D counts exact per-row occupancy runs;
# OpenVDB grids, used at first, cost more than the whole exact ray path: docs/metrics.md.)
paw4d_add_library(eval
  SOURCES kdtree.cc chamfer.cc winding.cc iou3d.cc alignment.cc icp.cc image_metrics.cc
          prediction.cc evaluate.cc
  PUBLIC_DEPS paw4d::core
  PRIVATE_DEPS TBB::tbb opencv_imgproc)
paw4d_add_executable(paw4d-eval SOURCES main.cc DEPS paw4d::eval)
